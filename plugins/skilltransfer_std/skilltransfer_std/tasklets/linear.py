"""Linear movement tasklet (knot-tying paper, "Feature extraction": linear movement).

"If a linear motion primitive was detected in the demonstration, it suffices to store the start
and end point of the underlying trajectory." The duration is kept too, so the instantiated
motion takes as long as the demonstrated one.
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


class LinearTasklet(Tasklet):
    """Straight-line motion from the primitive's start to its end point.

    Features: ``start`` and ``end`` (3,) [m] in the task frame, ``duration_s``.
    Instantiation follows a minimum-jerk time law along the line, so velocity is zero at both
    ends as for a human reaching movement. Conditions ``start`` and ``goal`` (world frame)
    replace the learned end points.
    """

    name = "linear"
    generator = "minimum-jerk line"
    conditions_supported = frozenset({"start", "goal"})

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        if primitive.n_samples < 2:
            raise InvalidInputError("linear tasklet: primitive needs at least 2 samples")
        p = _as3d(primitive.position)
        return {"start": p[0].copy(), "end": p[-1].copy(), "duration_s": primitive.duration}

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float, *,
                    conditions: Conditions | None = None, reference: ArmRecording | None = None) -> ArmRecording:
        start = feature_array(features, "start", shape=(3,))
        end = feature_array(features, "end", shape=(3,))
        duration = check_positive(features.get("duration_s"), "features.duration_s")
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        t = sample_clock(duration, check_positive(rate_hz, "rate_hz"))
        s = minimum_jerk(t / duration)
        a = start @ T[:3, :3].T + T[:3, 3]
        b = end @ T[:3, :3].T + T[:3, 3]
        if conditions is not None:
            a = a if conditions.start is None else conditions.start
            b = b if conditions.goal is None else conditions.goal
        return ArmRecording(time=t, position=a + s[:, None] * (b - a))


def _as3d(p: np.ndarray) -> np.ndarray:
    return p if p.shape[1] == 3 else np.column_stack([p, np.zeros(len(p))])
