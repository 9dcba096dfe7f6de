"""Force-controlled movement tasklet (knot-tying paper, "Feature extraction": force-controlled).

"As for the linear motion, the start and end point of the primitive is stored in the
task-specific knowledge base. In addition, the maximum force vector is stored during the
movement. This will be used later to control the instantiation of this tasklet." In the knot
this is the third gripper keeping the loose end of the thread tensioned.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from skilltransfer import ArmRecording
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Conditions, Tasklet
from skilltransfer.plugins.tasklet import feature_array
from skilltransfer.timing import minimum_jerk, sample_clock
from skilltransfer.validation import check_array, check_positive

#: Samples of the normalised force profile kept as a feature.
PROFILE_SAMPLES = 32


class ForceTasklet(Tasklet):
    """Linear motion under force control, limited by the demonstrated maximum force.

    Parameters
    ----------
    min_force_N : float
        A primitive whose largest force magnitude stays below this [N] is no force-controlled
        movement and is rejected.

    Features: ``start``, ``end`` (3,) [m] in the task frame, ``duration_s``, ``max_force``
    (3,) [N] (the force vector of largest magnitude, task frame), ``max_force_N`` (its
    magnitude) and ``force_profile`` (32,), the force magnitude over normalised time divided by
    its maximum.

    Instantiation moves along the line with a minimum-jerk time law and emits a ``force`` stream:
    the commanded force set-point, the demonstrated profile along the max-force direction,
    clipped so that its magnitude never exceeds ``max_force_N`` (the force limit). Conditions
    ``start`` and ``goal`` (world frame) replace the learned end points.
    """

    name = "force"
    generator = "minimum-jerk line + force limit"
    conditions_supported = frozenset({"start", "goal"})

    def __init__(self, min_force_N: float = 0.2) -> None:
        self.min_force_N = check_positive(min_force_N, "min_force_N")

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        if primitive.n_samples < 2:
            raise InvalidInputError("force tasklet: primitive needs at least 2 samples")
        if primitive.force is None or primitive.force.shape[0] < 2:
            raise InvalidInputError("force tasklet: the primitive has no force stream")
        p = primitive.position if primitive.dim == 3 else np.column_stack(
            [primitive.position, np.zeros(primitive.n_samples)])
        F = primitive.force
        ft = primitive.force_time if primitive.force_time is not None else primitive.time
        mag = np.linalg.norm(F, axis=1)
        i = int(np.argmax(mag))
        if mag[i] < self.min_force_N:
            raise InvalidInputError(
                f"force tasklet: largest force {mag[i]:.3f} N is below min_force_N = "
                f"{self.min_force_N} N; this is no force-controlled movement")
        tau = (ft - ft[0]) / max(ft[-1] - ft[0], 1e-12)
        profile = np.interp(np.linspace(0, 1, PROFILE_SAMPLES), tau, mag) / mag[i]
        return {"start": p[0].copy(), "end": p[-1].copy(), "duration_s": primitive.duration,
                "max_force": F[i].copy(), "max_force_N": float(mag[i]), "force_profile": profile}

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float, *,
                    conditions: Conditions | None = None, reference: ArmRecording | None = None) -> ArmRecording:
        start = feature_array(features, "start", shape=(3,))
        end = feature_array(features, "end", shape=(3,))
        fmax = feature_array(features, "max_force", shape=(3,))
        norm = float(np.linalg.norm(fmax))
        # The limit is the (mean) demonstrated peak magnitude; the direction that of max_force.
        limit = float(features.get("max_force_N", norm))
        if not np.isfinite(limit) or limit < 0:
            raise InvalidInputError(f"features.max_force_N: expected a finite value >= 0, got {limit!r}")
        profile = check_array(features.get("force_profile", np.ones(PROFILE_SAMPLES)),
                              "features.force_profile", ndim=1)
        duration = check_positive(features.get("duration_s"), "features.duration_s")
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        t = sample_clock(duration, check_positive(rate_hz, "rate_hz"))
        s = minimum_jerk(t / duration)
        R = T[:3, :3]
        a, b = start @ R.T + T[:3, 3], end @ R.T + T[:3, 3]
        if conditions is not None:
            a = a if conditions.start is None else conditions.start
            b = b if conditions.goal is None else conditions.goal
        direction = fmax / norm if norm > 0 else np.zeros(3)
        mag = np.interp(t / duration, np.linspace(0, 1, len(profile)), profile) * limit
        f_task = np.clip(mag, 0.0, limit)[:, None] * direction
        return ArmRecording(time=t, position=a + s[:, None] * (b - a), force=f_task @ R.T)
