"""Executors of campaign runs: a local process pool (default) and Ray.

Both run every run in a process that has run nothing else: a fork of a clean, warm
``forkserver`` (one per local pool; on Ray, one per Ray worker, started by the worker's first
run and reused by every later one), because some libraries keep global random state (OMPL's
seed can only be set before its first random number): a run's result then depends on its
parameters and seed only, not on which worker ran what before it, and the same seeds give the
same results on either executor. The forkserver imports the campaign's ``preload`` modules
once, so a run pays for a fork, not for a fresh interpreter importing pybullet, OMPL and
python-fcl and rebuilding its caches (which ``max_calls=1`` Ray workers did: 2.47 s of CPU
per safety run against 1.5 s on the local pool).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from collections.abc import Iterator, Sequence
from typing import Any

from ..errors import InvalidInputError
from ._campaign import RunSpec, execute_run, run_record

__all__ = ["ForkSlot", "LocalExecutor", "RayExecutor", "make_executor", "run_in_fresh_fork"]


def _call(args: tuple) -> dict:
    function, run_id, params, seed = args
    return execute_run(function, run_id, params, seed)


class ForkSlot:
    """One run at a time, each in a new fork of this process's warm ``forkserver``.

    A slot is a one-process pool that replaces its process after every run. A run that kills
    its process (a segfault in a native library, ``os._exit``) twice, in two new pools, becomes an
    error record of that run (a slot runs one run at a time, so the culprit is known);
    ``multiprocessing.Pool`` would wait for that run's result forever.

    Parameters
    ----------
    preload : sequence of str
        Modules the forkserver imports once. A process has one forkserver, shared by its slots:
        the first slot to start it decides the preload. Preloading only saves time (runs are
        deterministic), so a later campaign with another preload gives the same results.
    """

    def __init__(self, preload: Sequence[str] = ()) -> None:
        self.preload = tuple(preload)
        self._pool: ProcessPoolExecutor | None = None

    def run(self, function: str, run_id: str, params: dict, seed: int) -> dict:
        """The run's record (never raises)."""
        # A process that dies is given one more try in a new pool: a run that kills its process
        # does so again (runs are deterministic), a broken pool that was not the run's doing
        # does not.
        error: BaseException | None = None
        for _ in range(2):
            if self._pool is None:
                ctx = mp.get_context("forkserver")
                ctx.set_forkserver_preload(["skilltransfer.experiments._campaign", *self.preload])
                self._pool = ProcessPoolExecutor(1, mp_context=ctx, max_tasks_per_child=1)
            try:
                return self._pool.submit(_call, (function, run_id, dict(params), seed)).result()
            except BrokenProcessPool as exc:
                self.close()
                error = exc
        rec = run_record(run_id, params, seed)
        rec.update({"status": "error", "error": f"BrokenProcessPool: the run's process died twice ({error})"[:500],
                    "wall_s": 0.0, "cpu_s": 0.0})
        return rec

    def close(self) -> None:
        if self._pool is not None:
            # wait=True: with max_tasks_per_child, shutdown(wait=False) races the pool's manager
            # thread, which replaces the exited worker while shutdown clears the process table
            # (CPython gh-119592, "TypeError: object of type 'NoneType' has no len()" in
            # _adjust_process_count; 2 of 15 runs of test_campaign's failure test here). A slot
            # runs one run at a time and closes between runs, so there is nothing to wait for
            # but that thread and an idle worker.
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


#: The Ray worker's slot: created by the worker's first run, reused by every later one.
_RAY_SLOT: ForkSlot | None = None


def run_in_fresh_fork(function: str, run_id: str, params: dict, seed: int,
                      preload: Sequence[str] = ()) -> dict:
    """The Ray task body: one run in a new fork of this worker's warm forkserver."""
    global _RAY_SLOT
    if _RAY_SLOT is None:
        _RAY_SLOT = ForkSlot(preload)
    return _RAY_SLOT.run(function, run_id, params, seed)


class LocalExecutor:
    """Process pool on this machine: ``workers`` :class:`ForkSlot` s fed by as many threads.

    Parameters
    ----------
    workers : int, optional
        Processes (default: every core, ``os.cpu_count()``).
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise InvalidInputError(f"workers: expected >= 1, got {workers}")

    def describe(self) -> dict[str, Any]:
        return {"kind": "local", "workers": self.workers}

    def map(self, function: str, runs: Sequence[RunSpec], *, preload: Sequence[str] = ()) -> Iterator[dict]:
        """Yield one record per run as runs finish (in completion order)."""
        if not runs:
            return
        todo: queue.SimpleQueue = queue.SimpleQueue()
        for r in runs:
            todo.put(r)
        done: queue.SimpleQueue = queue.SimpleQueue()
        stop = threading.Event()

        def feed() -> None:
            slot = ForkSlot(preload)
            try:
                while not stop.is_set():
                    try:
                        r = todo.get_nowait()
                    except queue.Empty:
                        return
                    done.put(slot.run(function, r.run_id, dict(r.params), r.seed))
            except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
                done.put(exc)
            finally:
                slot.close()
                done.put(None)

        threads = [threading.Thread(target=feed, daemon=True) for _ in range(min(self.workers, len(runs)))]
        for t in threads:
            t.start()
        running = len(threads)
        try:
            while running:
                item = done.get()
                if item is None:
                    running -= 1
                elif isinstance(item, BaseException):
                    raise item
                else:
                    yield item
        finally:
            stop.set()  # an interrupted campaign (Ctrl-C) starts no new run


class RayExecutor:
    """Ray tasks, on a local Ray instance or an existing cluster.

    Parameters
    ----------
    address : str, optional
        Cluster address (``"ray://head:10001"`` or ``"auto"``); default: start a local instance
        (or use the one this process already initialised).
    num_cpus : int, optional
        CPUs of a local instance (default: every core).
    """

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise InvalidInputError("executor 'ray': Ray is not installed; pip install 'skilltransfer[distributed]'") from None
        self._ray = ray
        self.address = address
        self.num_cpus = num_cpus

    def describe(self) -> dict[str, Any]:
        ray = self._ray
        info: dict[str, Any] = {"kind": "ray", "address": self.address or "local"}
        if ray.is_initialized():
            info["cluster_cpus"] = ray.cluster_resources().get("CPU")
        return info

    def _init(self) -> None:
        ray = self._ray
        if ray.is_initialized():
            return
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if self.address:
            ray.init(address=self.address, **kw)
        else:
            ray.init(num_cpus=self.num_cpus, **kw)

    def map(self, function: str, runs: Sequence[RunSpec], *, preload: Sequence[str] = ()) -> Iterator[dict]:
        if not runs:
            return
        self._init()
        ray = self._ray
        task = ray.remote(num_cpus=1)(run_in_fresh_fork)
        pre = tuple(preload)
        pending = [task.remote(function, r.run_id, dict(r.params), r.seed, pre) for r in runs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)


def make_executor(kind: str = "local", *, workers: int | None = None, address: str | None = None):
    """``"local"`` -> :class:`LocalExecutor`, ``"ray"`` -> :class:`RayExecutor`."""
    if kind == "local":
        if address:
            raise InvalidInputError("--address: only with --executor ray")
        return LocalExecutor(workers)
    if kind == "ray":
        return RayExecutor(address=address, num_cpus=workers)
    raise InvalidInputError(f"executor: expected 'local' or 'ray', got {kind!r}")
