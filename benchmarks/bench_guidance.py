"""CHMM guidance: one haptic tick, and the windowed Forward against hmmlearn's ``score``.

Library: 5 tasks x 5 primitives x 3 states (the issue's size), primitives alternating between
the arms. ``guidance.tick`` runs :meth:`TaskRecognizer.step` in the guidance state on a 1 kHz
stream moving at 5 cm/s (a new equidistant point every 2 mm): online segmentation, Algorithm 1,
windowed recognition over all 25 primitives whenever a point is completed, closest setpoint,
proportional force. ``python benchmarks/bench_guidance.py`` prints p50 and p99 over 20 000
ticks (target p99 < 100 µs), with the C++ tick parts and with the Python reference path;
``benchmarks/run.py guidance`` times both interleaved (the ratio) and prints their percentiles. ``guidance.windowed_forward`` scores 200 two-point windows under
all 25 position CHMMs: the batched log-space Forward against hmmlearn's ``score`` called per
model and window (target ratio >= 20).
"""

from __future__ import annotations

import logging
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from benchmarks._harness import Benchmark  # noqa: E402

N_TASKS, N_PRIMS, N_STATES = 5, 5, 3
N_WINDOWS = 200


def make_library(seed: int = 7):
    from skilltransfer.recognition import GaussianCHMM, PrimitiveModel, TaskLibrary, TaskModel, gmr

    rng = np.random.default_rng(seed)
    tasks = {}
    for k in range(N_TASKS):
        prims = []
        for i in range(N_PRIMS):
            a, b = rng.uniform(-0.04, 0.04, 3), rng.uniform(-0.04, 0.04, 3)
            t = np.array([1 / 6, 0.5, 5 / 6])
            mu = np.column_stack([a + np.outer(t, b - a), t])
            S = np.tile(np.diag([4e-6, 4e-6, 4e-6, 0.01]), (N_STATES, 1, 1))
            A = np.array([[0.9, 0.1, 0], [0, 0.9, 0.1], [0, 0, 1.0]])
            m = GaussianCHMM(np.array([1.0, 0, 0]), A, mu, S, np.full(3, 1 / 3))
            sp, spc = gmr(m, np.linspace(0, 1, 50))
            prims.append(PrimitiveModel("left" if i % 2 == 0 else "right", m, sp, spc, -50.0, -50.0,
                                        float(np.linalg.norm(b - a))))
        tasks[f"task{k}"] = TaskModel(f"task{k}", tuple(prims), 20, 0.002)
    return TaskLibrary(tasks)


def _tick_setup(backend: str = "auto"):
    from skilltransfer.plugins import get_registry
    from skilltransfer.recognition import RecognitionState, TaskRecognizer

    logging.getLogger("skilltransfer.recognition").setLevel(logging.WARNING)
    lib = make_library()
    rec = TaskRecognizer(lib, get_registry().create("guidance", "proportional"), backend=backend)
    rec._change(RecognitionState.GUIDANCE, "benchmark", "task0", 0)
    n = 20_000
    t = np.arange(n) / 1000.0
    s = 0.05 * t  # 5 cm/s along a slow circle, well inside every primitive's reach
    left = np.column_stack([0.03 * np.cos(s / 0.03), 0.03 * np.sin(s / 0.03), 0.002 * np.sin(t)])
    right = np.tile([0.01, 0.0, 0.0], (n, 1))
    return rec, t, left, right


def tick_percentiles(n: int = 20_000, backend: str = "auto") -> dict[str, float]:
    """p50 and p99 [µs] of one TaskRecognizer.step over ``n`` ticks (see the module docstring).

    ``backend``: the recognizer's numeric tick parts, ``"cpp"`` or the ``"python"`` reference.
    """
    import time

    rec, t, left, right = _tick_setup(backend)
    dts = np.empty(n)
    cpu = np.empty(n)
    clock = time.perf_counter
    tclock = time.thread_time
    for i in range(n):
        pos = {"left": left[i], "right": right[i]}
        c0 = tclock()
        t0 = clock()
        rec.step(t[i], pos)
        dts[i] = clock() - t0
        cpu[i] = tclock() - c0
    # Wall time includes pre-emption by other processes on a shared machine; the thread's CPU
    # time does not (it is what the tick costs a real-time thread that owns its core).
    return {"p50_us": float(np.percentile(dts, 50) * 1e6), "p99_us": float(np.percentile(dts, 99) * 1e6),
            "cpu_p50_us": float(np.percentile(cpu, 50) * 1e6),
            "cpu_p99_us": float(np.percentile(cpu, 99) * 1e6),
            "max_us": float(dts.max() * 1e6), "ticks": n}


def _window_setup():
    from skilltransfer.recognition import ModelBank

    lib = make_library()
    models = [p.position_chmm for task in lib for p in task.primitives]
    pts = np.random.default_rng(3).uniform(-0.04, 0.04, (N_WINDOWS + 1, 3))
    refs = [m.to_hmmlearn(start="occupancy") for m in models]
    return ModelBank(models), pts, refs


def _windowed(arg):
    bank, pts, _ = arg
    return bank.score_windows(pts, window=2)


def _hmmlearn(arg):
    _, pts, refs = arg
    return [[r.score(pts[i:i + 2]) for r in refs] for i in range(N_WINDOWS)]


BENCHMARKS = [
    Benchmark("guidance.windowed_forward", _windowed, reference=_hmmlearn, setup=_window_setup,
              work=N_WINDOWS * N_TASKS * N_PRIMS, unit="window-models", target="ratio >= 20",
              reference_name="hmmlearn score"),
    Benchmark("guidance.tick_20k", lambda: tick_percentiles(backend="cpp"), work=20_000, unit="ticks",
              reference=lambda: tick_percentiles(backend="python"), reference_name="python tick",
              target="p99 < 100 us (percentiles below)"),
]

if __name__ == "__main__":
    from benchmarks._harness import format_table, measure

    print("cpp:", tick_percentiles(backend="cpp"))
    print("python:", tick_percentiles(backend="python"))
    print(format_table([measure(BENCHMARKS[0], repeat=5)]))
