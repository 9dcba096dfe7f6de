"""Executors of campaign runs: a local process pool (default) and Ray.

Both run every run in a process that has run nothing else (local: a fork of a clean
``forkserver`` per run; Ray: ``max_calls=1`` workers), because some libraries keep global
random state (OMPL's seed can only be set before its first random number): a run's result then
depends on its parameters and seed only, not on which worker ran what before it, and the same
seeds give the same results on either executor.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Iterator, Sequence
from typing import Any

from ..errors import InvalidInputError
from ._campaign import RunSpec, execute_run

__all__ = ["LocalExecutor", "RayExecutor", "make_executor"]


def _call(args: tuple) -> dict:
    function, run_id, params, seed = args
    return execute_run(function, run_id, params, seed)


class LocalExecutor:
    """Process pool on this machine.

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
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["skilltransfer.experiments._campaign", *preload])
        args = [(function, r.run_id, dict(r.params), r.seed) for r in runs]
        with ctx.Pool(min(self.workers, len(runs)), maxtasksperchild=1) as pool:
            yield from pool.imap_unordered(_call, args, chunksize=1)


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
        task = ray.remote(max_calls=1, num_cpus=1)(execute_run)
        pending = [task.remote(function, r.run_id, dict(r.params), r.seed) for r in runs]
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
