"""Agreement of segmentations: interval overlap and boundary errors.

Used wherever a method's segments are scored against annotated ones (tasklet spans against
JIGSAWS gestures, recognised primitives against their labels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError

__all__ = ["BoundaryErrors", "interval_iou", "boundary_errors"]


def _interval(x: tuple[float, float] | np.ndarray, name: str) -> tuple[float, float]:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)) or a[1] < a[0]:
        raise InvalidInputError(f"{name}: expected a finite interval (start, end) with start <= end, got {x!r}")
    return float(a[0]), float(a[1])


def interval_iou(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Intersection over union of two time intervals ``(start, end)`` [s].

    0 for disjoint intervals, 1 for identical ones; two empty intervals at the same instant
    count as identical.
    """
    a0, a1 = _interval(a, "a")
    b0, b1 = _interval(b, "b")
    inter = max(0.0, min(a1, b1) - max(a0, b0))
    union = max(a1, b1) - min(a0, b0)
    if union <= 0.0:
        return 1.0 if (a0, a1) == (b0, b1) else 0.0
    return inter / union


@dataclass(frozen=True)
class BoundaryErrors:
    """Absolute start and end errors [s] of a predicted interval against the true one."""

    start_s: float
    end_s: float

    @property
    def mean_s(self) -> float:
        return 0.5 * (self.start_s + self.end_s)


def boundary_errors(pred: tuple[float, float], truth: tuple[float, float]) -> BoundaryErrors:
    """|start_pred - start_true| and |end_pred - end_true| [s]."""
    p0, p1 = _interval(pred, "pred")
    t0, t1 = _interval(truth, "truth")
    return BoundaryErrors(abs(p0 - t0), abs(p1 - t1))
