"""Timing harness: medians of repeated runs, candidate and reference interleaved."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass
class Benchmark:
    """A named measurement.

    Parameters
    ----------
    name : str
        ``topic.what`` (e.g. ``fluid.mac_step_64``).
    run : callable
        The candidate; called with the value ``setup`` returned (or nothing).
    reference : callable, optional
        The same work done by a reference implementation; the table shows the speed-up
        ``median(reference) / median(run)``.
    setup : callable, optional
        Builds inputs once, outside the timing.
    work : float
        Units of work per call (steps, targets, ...) to print a rate.
    unit : str
        Name of that unit.
    target : str
        What the issue asks for, printed beside the result (e.g. ``ratio >= 30``).
    """

    name: str
    run: Callable[..., Any]
    reference: Callable[..., Any] | None = None
    setup: Callable[[], Any] | None = None
    work: float = 1.0
    unit: str = "call"
    target: str = ""
    reference_name: str = "reference"


@dataclass
class Result:
    name: str
    median_s: float
    times_s: list[float]
    ref_median_s: float | None
    work: float
    unit: str
    target: str
    reference_name: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        return None if self.ref_median_s is None else self.ref_median_s / self.median_s

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "median_s": self.median_s, "times_s": self.times_s,
            "reference": self.reference_name, "reference_median_s": self.ref_median_s,
            "ratio": self.ratio, "rate_per_s": self.work / self.median_s, "unit": self.unit,
            "target": self.target, "extra": self.extra,
        }


def _time_once(fn: Callable[..., Any], arg: Any, stats: list | None = None) -> float:
    t0 = time.perf_counter()
    out = fn() if arg is None else fn(arg)
    dt = time.perf_counter() - t0
    if stats is not None and isinstance(out, dict):
        stats.append(out)
    return dt


def _median_stats(stats: list[dict]) -> dict[str, float]:
    """Per key, the median over runs of the numbers a callable returned (e.g. percentiles)."""
    keys = [k for k in stats[0] if isinstance(stats[0][k], (int, float))] if stats else []
    return {k: statistics.median(float(s[k]) for s in stats) for k in keys}


def measure(b: Benchmark, repeat: int = 5) -> Result:
    """Median wall time of ``b.run`` (and of ``b.reference``) over ``repeat`` interleaved runs."""
    arg = b.setup() if b.setup else None
    # One untimed call each to warm caches and lazy imports.
    _time_once(b.run, arg)
    if b.reference:
        _time_once(b.reference, arg)
    times, ref_times = [], []
    stats: list[dict] = []
    ref_stats: list[dict] = []
    for _ in range(repeat):
        times.append(_time_once(b.run, arg, stats))
        if b.reference:
            ref_times.append(_time_once(b.reference, arg, ref_stats))
    # A callable that returns a dict of numbers (say tick percentiles) has their medians kept.
    extra = {k: v for k, v in (("run", _median_stats(stats)), ("reference", _median_stats(ref_stats))) if v}
    return Result(b.name, statistics.median(times), times,
                  statistics.median(ref_times) if ref_times else None, b.work, b.unit, b.target,
                  b.reference_name, extra)


def _fmt_time(s: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def format_table(results: list[Result]) -> str:
    """A plain-text table: name, median, rate, reference median, ratio, target."""
    rows = [("benchmark", "median", "rate", "reference", "ref median", "ratio", "target")]
    for r in results:
        rows.append((
            r.name, _fmt_time(r.median_s), f"{r.work / r.median_s:.3g} {r.unit}/s",
            r.reference_name if r.ref_median_s is not None else "-",
            _fmt_time(r.ref_median_s) if r.ref_median_s is not None else "-",
            f"{r.ratio:.1f}x" if r.ratio is not None else "-", r.target or "-",
        ))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
