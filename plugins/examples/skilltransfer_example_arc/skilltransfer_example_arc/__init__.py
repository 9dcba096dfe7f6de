"""Example third-party tasklet: a circular arc fitted to the demonstrated primitive.

A template for your own plugin (docs/plugins.md walks through it): it uses only the public
helpers a plugin author gets (``skilltransfer.validation``, ``skilltransfer.timing``,
``skilltransfer.rotations`` and the feature readers of ``skilltransfer.plugins.tasklet``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from skilltransfer import ArmRecording
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Conditions, Tasklet
from skilltransfer.plugins.tasklet import feature_array, feature_scalar
from skilltransfer.rotations import nearest_rotation
from skilltransfer.timing import minimum_jerk, sample_clock
from skilltransfer.validation import check_array, check_points, check_positive

__all__ = ["CircularArcTasklet", "fit_circle_3d"]


def fit_circle_3d(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Least-squares circle through 3-D points.

    Returns centre (3,), unit normal (3,), radius [m] and the in-plane basis (2, 3).
    The plane comes from the SVD of the centred points; the circle from the linear (Kåsa) fit
    x² + y² + D x + E y + F = 0 in that plane. The basis is the SVD's (its signs are arbitrary).

    Raises
    ------
    InvalidInputError
        The points do not determine a circle (collinear or coincident).
    """
    points = check_points(points, "points", dim=3, min_points=3)
    c0 = points.mean(axis=0)
    _, _, Vt = np.linalg.svd(points - c0)
    basis, normal = Vt[:2], Vt[2]
    uv = (points - c0) @ basis.T
    A = np.column_stack([uv, np.ones(len(uv))])
    b = -(uv**2).sum(axis=1)
    (D, E, F), *_ = np.linalg.lstsq(A, b, rcond=None)
    centre_uv = np.array([-D / 2, -E / 2])
    r2 = centre_uv @ centre_uv - F
    if not np.isfinite(r2) or r2 <= 0:
        raise InvalidInputError("circular_arc: points do not lie on a circle")
    return c0 + centre_uv @ basis, normal, float(np.sqrt(r2)), basis


class CircularArcTasklet(Tasklet):
    """An arc of a circle: centre, radius, plane, swept angle and duration.

    Parameters
    ----------
    max_rms_error_m : float
        Largest RMS distance of the primitive from the fitted circle [m]; a larger one means the
        primitive is no arc and the demonstration is rejected.

    Features (task frame, SI): ``centre`` (3,) [m], ``radius_m``, ``basis`` (2, 3) and
    ``normal`` (3,): a right-handed frame of the arc's plane whose first axis points from the
    centre to the start and whose second is the direction of travel, so the arc starts at angle
    0 and ``sweep_rad`` > 0; ``duration_s`` and ``rms_error_m``. This canonical frame is what
    makes features of several demonstrations comparable: the SVD's basis has arbitrary signs.
    """

    name = "circular_arc"
    generator = "minimum-jerk arc"

    def __init__(self, max_rms_error_m: float = 0.002) -> None:
        self.max_rms_error_m = check_positive(max_rms_error_m, "max_rms_error_m")

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        p = primitive.position  # task frame, always 3 columns
        if len(p) < 4:
            raise InvalidInputError("circular_arc: primitive needs at least 4 samples")
        centre, _, radius, basis = fit_circle_3d(p)
        uv = (p - centre) @ basis.T
        rms = float(np.sqrt(np.mean((np.linalg.norm(uv, axis=1) - radius) ** 2)))
        if rms > self.max_rms_error_m:
            raise InvalidInputError(
                f"circular_arc: RMS distance to the fitted circle {rms * 1e3:.2f} mm exceeds "
                f"{self.max_rms_error_m * 1e3:.2f} mm; the primitive is not an arc"
            )
        angles = np.unwrap(np.arctan2(uv[:, 1], uv[:, 0]))
        sweep = float(angles[-1] - angles[0])
        # Canonical frame: e1 towards the start, e2 along the travel, n = e1 x e2.
        e1 = np.cos(angles[0]) * basis[0] + np.sin(angles[0]) * basis[1]
        e2 = np.sign(sweep or 1.0) * (-np.sin(angles[0]) * basis[0] + np.cos(angles[0]) * basis[1])
        return {"centre": centre, "radius_m": radius, "basis": np.stack([e1, e2]),
                "normal": np.cross(e1, e2), "sweep_rad": abs(sweep), "duration_s": primitive.duration,
                "rms_error_m": rms}

    def merge_features(self, features: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        out = super().merge_features(features)
        # The mean of orthonormal frames is not orthonormal: project it back onto SO(3).
        R = nearest_rotation(np.vstack([out["basis"], out["normal"]]))
        out["basis"], out["normal"] = R[:2], R[2]
        return out

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float, *,
                    conditions: Conditions | None = None, reference: ArmRecording | None = None) -> ArmRecording:
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        rate = check_positive(rate_hz, "rate_hz")
        duration = feature_scalar(features, "duration_s", positive=True)
        centre = feature_array(features, "centre", shape=(3,))
        basis = feature_array(features, "basis", shape=(2, 3))
        radius = feature_scalar(features, "radius_m", positive=True)
        sweep = feature_scalar(features, "sweep_rad")
        t = sample_clock(duration, rate)  # from 0, at rate_hz, ends exactly at duration
        ang = sweep * minimum_jerk(t / duration)
        p = centre + radius * (np.cos(ang)[:, None] * basis[0] + np.sin(ang)[:, None] * basis[1])
        return ArmRecording(time=t, position=p @ T[:3, :3].T + T[:3, 3])
