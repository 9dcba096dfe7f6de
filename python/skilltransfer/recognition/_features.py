"""Extra observation dimensions of the CHMMs besides the position: gripper angle, tool axis.

A movement's extra signals are taken at its equidistant position points: each resampled point
lies on a segment of the raw polyline (Algorithm 1 intersects the polyline with spheres), and
the signals are interpolated linearly there, so that position and extras stay aligned however
the movement is resampled. Live guidance keeps using the position marginal; the extras only
enter the evidence of finished movements (clustered tasks), offline and online alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..demonstration import ArmRecording
from ..errors import InvalidInputError
from ._resample import resample_to_count

__all__ = ["FEATURES", "arm_features", "check_features", "resample_with_features"]

#: Extra observation names and their dimension: ``gripper`` the gripper opening angle [rad];
#: ``axis`` the tool's z axis (third column of the tip rotation), a unit vector.
FEATURES: dict[str, int] = {"gripper": 1, "axis": 3}


def check_features(features: Sequence[str]) -> tuple[str, ...]:
    """Validated tuple of feature names (order kept, no repeats)."""
    out = tuple(str(f) for f in features)
    bad = [f for f in out if f not in FEATURES]
    if bad or len(set(out)) != len(out):
        raise InvalidInputError(f"features: expected distinct names from {sorted(FEATURES)}, got {list(out)}")
    return out


def n_extra(features: Sequence[str]) -> int:
    return sum(FEATURES[f] for f in features)


def arm_features(rec: ArmRecording, features: Sequence[str]) -> np.ndarray:
    """The arm's extra signals on its pose clock, shape (n, sum of dims); (n, 0) without any."""
    cols = []
    n = len(rec.time)
    for f in features:
        if f == "gripper":
            if rec.gripper_angle is None:
                raise InvalidInputError(f"arm {rec.name!r}: feature 'gripper' needs gripper_angle")
            g = np.asarray(rec.gripper_angle, float)
            gt = rec.gripper_time
            if gt is not None and (len(gt) != n or not np.array_equal(np.asarray(gt), np.asarray(rec.time))):
                g = np.interp(rec.time, gt, g)
            cols.append(g.reshape(n, 1))
        elif f == "axis":
            if rec.orientation is None:
                raise InvalidInputError(f"arm {rec.name!r}: feature 'axis' needs orientation")
            cols.append(np.asarray(rec.orientation, float)[:, :, 2])
        else:
            check_features([f])
    return np.column_stack(cols) if cols else np.zeros((n, 0))


def resample_with_features(points: np.ndarray, extras: np.ndarray, n_points: int
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`resample_to_count` of ``points`` and ``extras`` interpolated at the same points.

    Each resampled point is located on the first raw segment at or after the previous point's
    segment that contains it (the resampling walks the polyline forward), and the extras are
    interpolated linearly along that segment.
    """
    p = np.asarray(points, float)
    e = np.asarray(extras, float)
    if e.ndim != 2 or len(e) != len(p):
        raise InvalidInputError(f"extras: expected shape ({len(p)}, k), got {e.shape}")
    q = resample_to_count(p, n_points)
    a, d = p[:-1], np.diff(p, axis=0)
    dd = np.einsum("ij,ij->i", d, d)
    scale = max(float(np.abs(p).max()), 1e-12)
    out = np.empty((len(q), e.shape[1]))
    seg = 0
    for j, x in enumerate(q):
        lam = np.where(dd > 0, np.einsum("ij,ij->i", x - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
        lam = np.clip(lam, 0.0, 1.0)
        dist = np.linalg.norm(a + lam[:, None] * d - x, axis=1)
        on = np.flatnonzero(dist[seg:] <= 1e-9 * scale)
        i = seg + int(on[0]) if len(on) else int(np.argmin(dist))
        out[j] = e[i] + lam[i] * (e[i + 1] - e[i])
        seg = i
    return q, out
