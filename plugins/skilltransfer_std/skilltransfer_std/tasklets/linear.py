"""Linear movement tasklet (knot-tying paper, "Feature extraction": linear movement).

"If a linear motion primitive was detected in the demonstration, it suffices to store the start
and end point of the underlying trajectory." The duration is kept too, so the instantiated
motion takes as long as the demonstrated one.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from skilltransfer import ArmRecording
from skilltransfer.validation import check_array, check_positive
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Tasklet

from skilltransfer.timing import minimum_jerk, sample_clock


class LinearTasklet(Tasklet):
    """Straight-line motion from the primitive's start to its end point.

    Features: ``start`` and ``end`` (3,) [m] in the task frame, ``duration_s``.
    Instantiation follows a minimum-jerk time law along the line, so velocity is zero at both
    ends as for a human reaching movement.
    """

    name = "linear"

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        if primitive.n_samples < 2:
            raise InvalidInputError("linear tasklet: primitive needs at least 2 samples")
        p = _as3d(primitive.position)
        return {"start": p[0].copy(), "end": p[-1].copy(), "duration_s": primitive.duration}

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray,
                    rate_hz: float) -> ArmRecording:
        start = check_array(features["start"], "features.start", shape=(3,))
        end = check_array(features["end"], "features.end", shape=(3,))
        duration = check_positive(features["duration_s"], "features.duration_s")
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        t = sample_clock(duration, check_positive(rate_hz, "rate_hz"))
        s = minimum_jerk(t / duration)
        p_task = start + s[:, None] * (end - start)
        p_world = p_task @ T[:3, :3].T + T[:3, 3]
        return ArmRecording(time=t, position=p_world)


def _as3d(p: np.ndarray) -> np.ndarray:
    return p if p.shape[1] == 3 else np.column_stack([p, np.zeros(len(p))])
