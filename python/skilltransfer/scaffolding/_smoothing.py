"""Event-aware smoothing by spline approximation (knot-tying paper, Fig. 6).

Naive low-pass filtering removes tremor but also blunts the edges that carry the task (the
thread pick-up edge of Fig. 5: a millimetre lost there and the robot misses the thread). The
paper therefore approximates the trajectory by a spline whose breakpoints are the detected
events. Here: a least-squares cubic B-spline per coordinate whose knots are

- spaced ``knot_spacing_s`` apart away from events (wider than a tremor period, so 8–12 Hz
  tremor cannot be represented and is averaged out),
- ``dense_spacing_s`` apart within ``dense_halfwidth_s`` of each event (the "cones"), and
- repeated ``corner_multiplicity`` times at the event itself, so the spline may have a corner
  there (multiplicity 3 makes a cubic only C0 at the knot): a sharp edge survives.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import make_lsq_spline

from ..validation import check_positive
from ..demonstration import ArmRecording, Demonstration
from ..errors import InvalidInputError
from ._events import Event

__all__ = ["BREAKPOINT_EVENTS", "SmoothingConfig", "smooth_arm", "smooth_demonstration", "smoothing_knots"]

_DEGREE = 3
#: Event types used as breakpoints by :func:`smooth_demonstration`.
BREAKPOINT_EVENTS = ("movement_cluster", "gripper_close", "gripper_open")


@dataclass(frozen=True)
class SmoothingConfig:
    """Knot placement of the event-aware spline (seconds).

    Parameters
    ----------
    knot_spacing_s : float
        Knot spacing away from events [s]; 0.15 s is longer than a tremor period (0.08–0.125 s).
    dense_spacing_s : float
        Knot spacing near events [s] (at least two samples apart is enforced).
    dense_halfwidth_s : float
        Half width of the dense zone around each event [s].
    corner_multiplicity : int
        How often the event time itself is repeated as a knot (1..3).
    min_strength : float
        Movement clusters weaker than this are not used as breakpoints.
    """

    knot_spacing_s: float = 0.15
    dense_spacing_s: float = 0.04
    dense_halfwidth_s: float = 0.08
    corner_multiplicity: int = 3
    min_strength: float = 0.0

    def __post_init__(self) -> None:
        for k in ("knot_spacing_s", "dense_spacing_s", "dense_halfwidth_s"):
            check_positive(getattr(self, k), f"SmoothingConfig.{k}")
        if not 1 <= int(self.corner_multiplicity) <= _DEGREE:
            raise InvalidInputError(
                f"SmoothingConfig.corner_multiplicity: must be 1..{_DEGREE}, got {self.corner_multiplicity!r}")


def smoothing_knots(t: np.ndarray, breakpoints_s: Sequence[float],
                    config: SmoothingConfig | None = None) -> np.ndarray:
    """Full knot vector (with the boundary knots repeated degree+1 times) for samples ``t``.

    Interior knots keep at least two samples between distinct knots and at least
    degree+1 samples from the ends, so the least-squares problem stays well posed
    (Schoenberg–Whitney conditions).
    """
    cfg = config or SmoothingConfig()
    t0, t1 = float(t[0]), float(t[-1])
    dt = float(np.median(np.diff(t)))
    dense = max(cfg.dense_spacing_s, 2.5 * dt)
    coarse = max(cfg.knot_spacing_s, dense)
    margin = (_DEGREE + 1) * dt
    bps = []
    for b in sorted(b for b in breakpoints_s if t0 + margin < b < t1 - margin):
        if not bps or b - bps[-1] >= 3 * dt:  # two corners need samples between them
            bps.append(b)
    # Coarse knots, skipping the dense zones.
    cand = list(np.arange(t0 + coarse, t1 - margin, coarse))
    cand = [c for c in cand if all(abs(c - b) > cfg.dense_halfwidth_s + 0.5 * dense for b in bps)]
    for b in bps:
        cand.extend(b + k * dense for k in range(-int(cfg.dense_halfwidth_s / dense),
                                                 int(cfg.dense_halfwidth_s / dense) + 1) if k != 0)
    cand = sorted(c for c in cand if t0 + margin < c < t1 - margin)
    # Thin out knots closer than 2 samples (the breakpoints themselves always stay).
    interior: list[float] = []
    for c in cand:
        if all(abs(c - b) >= 2 * dt for b in bps) and (not interior or c - interior[-1] >= 2 * dt):
            interior.append(c)
    simple = np.array(interior)
    multiple = np.repeat(np.array(bps, dtype=float), int(cfg.corner_multiplicity))
    knots = np.sort(np.concatenate([simple, multiple]))
    return np.concatenate([[t0] * (_DEGREE + 1), knots, [t1] * (_DEGREE + 1)])


def _fit(t: np.ndarray, y: np.ndarray, knots: np.ndarray) -> np.ndarray | None:
    try:
        spl = make_lsq_spline(t, y, knots, k=_DEGREE, axis=0)
    except (ValueError, np.linalg.LinAlgError):
        return None
    out = spl(t)
    return out if np.all(np.isfinite(out)) else None


def smooth_arm(arm: ArmRecording, breakpoints_s: Iterable[float],
               config: SmoothingConfig | None = None) -> ArmRecording:
    """The arm with its positions replaced by the event-aware spline approximation.

    Parameters
    ----------
    arm : ArmRecording
        The recording; only ``position`` is smoothed, the other streams are kept.
    breakpoints_s : iterable of float
        Event times [s] to keep as breakpoints.
    config : SmoothingConfig, optional

    Returns
    -------
    ArmRecording
        Same clock, smoothed positions. Recordings too short for a cubic spline (fewer than
        eight samples) are returned unchanged.
    """
    cfg = config or SmoothingConfig()
    t = arm.time
    if t.size < 2 * (_DEGREE + 1):
        return arm
    bps = sorted({float(b) for b in breakpoints_s})
    knots = smoothing_knots(t, bps, cfg)
    y = _fit(t, arm.position, knots)
    if y is None:
        # Degenerate sampling around a breakpoint: fall back to simple breakpoints, then none.
        y = _fit(t, arm.position, smoothing_knots(t, bps, replace(cfg, corner_multiplicity=1)))
    if y is None:
        y = _fit(t, arm.position, smoothing_knots(t, [], cfg))
    if y is None:
        return arm
    return replace(arm, position=y)


def smooth_demonstration(demo: Demonstration, events: Sequence[Event],
                         config: SmoothingConfig | None = None) -> Demonstration:
    """Every arm smoothed with its own events as breakpoints.

    The events that mark geometric features become breakpoints: movement clusters (where the
    operator slowed down to be precise) and gripper events (grasps such as the thread pick-up).
    Pauses and force events say nothing about the path's shape and would only let tremor
    through the dense knots around them.
    """
    cfg = config or SmoothingConfig()
    arms = {}
    for name, arm in demo.arms.items():
        bps: list[float] = []
        for e in events:
            if e.arm != name or e.type not in BREAKPOINT_EVENTS:
                continue
            if e.type == "movement_cluster" and e.strength < cfg.min_strength:
                continue
            bps.append(e.time)
        arms[name] = smooth_arm(arm, bps, cfg)
    return Demonstration(arms, demo.metadata)
