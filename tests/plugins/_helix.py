"""A helix tasklet, written as a new plugin author would: from the README's Plugins section and
docs/plugins.md, using only public API. It is a test plugin: tests/plugins/test_contract.py
checks it like every registered plugin, tests/plugins/test_helix.py learns and instantiates it.

What writing it from the README alone required finding out (now in the Tasklet docstring and
docs/plugins.md): the primitive's clock is the demonstration's (``time[0]`` is not 0), its
positions are in the task frame and always 3-D; ``instantiate`` must return a clock from 0 in
the world frame and accept ``conditions=`` and ``reference=``; the default merge averages angles
and unit vectors component-wise (an override is needed, rotations via
``skilltransfer.rotations.nearest_rotation``); an outlier is rejected with ``FeatureOutlier``;
``generator`` is what the knowledge base records; and ``skilltransfer.validation`` /
``skilltransfer.timing`` exist so that nothing has to be re-implemented.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from skilltransfer import ArmRecording
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Conditions, FeatureOutlier, Tasklet
from skilltransfer.plugins.tasklet import feature_array, feature_scalar
from skilltransfer.rotations import nearest_rotation
from skilltransfer.timing import minimum_jerk, sample_clock
from skilltransfer.validation import check_array, check_positive


def helix_axis(points: np.ndarray) -> np.ndarray:
    """Axis direction of a helix through ``points`` (n, 3).

    Every tangent of a helix makes the same angle with its axis a, so (t_i - mean t) . a = 0:
    a is the direction of least spread of the centred unit tangents.
    """
    d = np.diff(points, axis=0)
    n = np.linalg.norm(d, axis=1)
    d = d[n > 1e-12] / n[n > 1e-12, None]
    if len(d) < 3:
        raise InvalidInputError("helix: primitive does not move")
    _, s, Vt = np.linalg.svd(d - d.mean(axis=0))
    if s[1] < 1e-6 * max(s[0], 1e-300):
        raise InvalidInputError("helix: the primitive's direction never turns (a straight line)")
    return Vt[2]


class HelixTasklet(Tasklet):
    """A helical movement: centre on the axis, frame (e1 to the start, e2, axis), radius, pitch,
    swept angle and duration.

    Parameters
    ----------
    max_rms_m : float
        Largest RMS distance of the primitive from the fitted helix [m].
    max_radius_ratio : float
        ``merge_features`` rejects a demonstration whose radius differs from the median of the
        others by more than this factor (an outlier).
    """

    name = "helix"
    generator = "minimum-jerk helix"
    conditions_supported = frozenset({"start"})

    def __init__(self, max_rms_m: float = 0.001, max_radius_ratio: float = 1.5) -> None:
        self.max_rms_m = check_positive(max_rms_m, "max_rms_m")
        self.max_radius_ratio = check_positive(max_radius_ratio, "max_radius_ratio")

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        p = primitive.position
        if len(p) < 8:
            raise InvalidInputError(f"helix: primitive needs at least 8 samples, got {len(p)}")
        a = helix_axis(p)
        # In-plane basis perpendicular to the axis; circle fit (Kåsa) of the projection.
        u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(a, u)
        c0 = p.mean(axis=0)
        xy = np.column_stack([(p - c0) @ u, (p - c0) @ v])
        A = np.column_stack([xy, np.ones(len(xy))])
        (D, E, F), *_ = np.linalg.lstsq(A, -(xy**2).sum(axis=1), rcond=None)
        cxy = np.array([-D / 2, -E / 2])
        r2 = cxy @ cxy - F
        if not np.isfinite(r2) or r2 <= 0:
            raise InvalidInputError("helix: the projection onto the axis plane is no circle")
        radius = float(np.sqrt(r2))
        on_axis = c0 + cxy[0] * u + cxy[1] * v
        ang = np.unwrap(np.arctan2(xy[:, 1] - cxy[1], xy[:, 0] - cxy[0]))
        if ang[-1] < ang[0]:  # orient the axis so the helix turns positively about it
            a, v, ang = -a, -v, -ang
        h = (p - on_axis) @ a
        pitch, h0 = np.polyfit(ang - ang[0], h, 1)  # height = h0 + pitch * (angle - start)
        centre = on_axis + h0 * a  # on the axis, level with the start
        e1 = np.cos(ang[0]) * u + np.sin(ang[0]) * v
        e2 = np.cross(a, e1)
        model = self._points(centre, np.stack([e1, e2, a]), radius, float(pitch), ang - ang[0])
        rms = float(np.sqrt(np.mean(np.sum((model - p) ** 2, axis=1))))
        if rms > self.max_rms_m:
            raise InvalidInputError(f"helix: RMS distance {rms * 1e3:.2f} mm from the fitted helix exceeds "
                                    f"max_rms_m = {self.max_rms_m * 1e3:.2f} mm")
        return {"centre": centre, "frame": np.stack([e1, e2, a]), "radius_m": radius,
                "pitch_m_per_rad": float(pitch), "sweep_rad": float(ang[-1] - ang[0]),
                "duration_s": primitive.duration, "rms_m": rms}

    @staticmethod
    def _points(centre: np.ndarray, frame: np.ndarray, radius: float, pitch: float,
                angle: np.ndarray) -> np.ndarray:
        return (centre + radius * (np.cos(angle)[:, None] * frame[0] + np.sin(angle)[:, None] * frame[1])
                + (pitch * angle)[:, None] * frame[2])

    def merge_features(self, features: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        radii = np.array([f["radius_m"] for f in features])
        if len(radii) >= 3:
            for i, r in enumerate(radii):
                med = float(np.median(np.delete(radii, i)))
                if not 1 / self.max_radius_ratio <= r / med <= self.max_radius_ratio:
                    raise FeatureOutlier(i, f"helix radius {r * 1e3:.1f} mm, the others' median "
                                            f"{med * 1e3:.1f} mm")
        out = super().merge_features(features)
        out["frame"] = nearest_rotation(out["frame"].T).T  # rows e1, e2, axis stay orthonormal
        return out

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float, *,
                    conditions: Conditions | None = None, reference: ArmRecording | None = None) -> ArmRecording:
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        rate = check_positive(rate_hz, "rate_hz")
        duration = feature_scalar(features, "duration_s", positive=True)
        frame = feature_array(features, "frame", shape=(3, 3))
        centre = feature_array(features, "centre", shape=(3,))
        radius = feature_scalar(features, "radius_m", positive=True)
        pitch = feature_scalar(features, "pitch_m_per_rad")
        sweep = feature_scalar(features, "sweep_rad")
        t = sample_clock(duration, rate)
        p_task = self._points(centre, frame, radius, pitch, sweep * minimum_jerk(t / duration))
        p = p_task @ T[:3, :3].T + T[:3, 3]
        if conditions is not None and conditions.start is not None:
            p = p + (conditions.start - p[0])  # the same helix, moved to start there
        return ArmRecording(time=t, position=p)
