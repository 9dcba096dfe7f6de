"""Velocity/path-length threshold segmentation (CHMM paper, section III-A).

"A segment is defined as any continuous sequence of end-effector data points, which satisfy
the following two criteria: the velocity remains above a low speed threshold and the path
length travelled is above a low distance threshold."
"""

from __future__ import annotations

import numpy as np

from skilltransfer import ArmRecording
from skilltransfer.validation import check_positive
from skilltransfer.plugins import Segment, Segmenter


class VelocityThresholdSegmenter(Segmenter):
    """Runs of samples whose speed stays above ``min_speed_m_s`` and whose path is long enough.

    Parameters
    ----------
    min_speed_m_s : float
        Speed threshold [m/s]; a sample belongs to a movement while its speed is above it.
    min_path_length_m : float
        Runs whose travelled path is shorter [m] are dropped (small twitches).
    min_samples : int
        Runs with fewer samples are dropped (very short movements).
    smoothing_samples : int
        Speed averaged over this many trailing samples (causal, so that a live stream segmented
        sample by sample gives the same runs; 1 = raw speed). Real recordings (JIGSAWS) need a
        few samples to keep hand tremor from splitting movements.
    """

    name = "velocity_threshold"

    def __init__(self, min_speed_m_s: float = 0.005, min_path_length_m: float = 0.002,
                 min_samples: int = 3, smoothing_samples: int = 1) -> None:
        self.min_speed_m_s = check_positive(min_speed_m_s, "min_speed_m_s")
        self.min_path_length_m = check_positive(min_path_length_m, "min_path_length_m", allow_zero=True)
        if int(min_samples) < 1:
            from skilltransfer.errors import InvalidInputError

            raise InvalidInputError(f"min_samples: must be >= 1, got {min_samples!r}")
        self.min_samples = int(min_samples)
        if int(smoothing_samples) < 1:
            from skilltransfer.errors import InvalidInputError

            raise InvalidInputError(f"smoothing_samples: must be >= 1, got {smoothing_samples!r}")
        self.smoothing_samples = int(smoothing_samples)

    def smoothed_speed(self, arm: ArmRecording) -> np.ndarray:
        """Speed [m/s] averaged over the trailing ``smoothing_samples`` samples."""
        v = arm.speed()
        w = self.smoothing_samples
        if w == 1:
            return v
        c = np.concatenate(([0.0], np.cumsum(v)))
        idx = np.arange(1, len(v) + 1)
        lo = np.maximum(idx - w, 0)
        return (c[idx] - c[lo]) / (idx - lo)

    def segment(self, arm: ArmRecording) -> list[Segment]:
        moving = self.smoothed_speed(arm) > self.min_speed_m_s
        # Edges of the runs of True: +1 where a run starts, -1 one past where it ends.
        edges = np.diff(np.concatenate(([0], moving.astype(np.int8), [0])))
        starts = np.flatnonzero(edges == 1)
        stops = np.flatnonzero(edges == -1)
        step = np.linalg.norm(np.diff(arm.position, axis=0), axis=1)
        cum = np.concatenate(([0.0], np.cumsum(step)))
        out: list[Segment] = []
        for a, b in zip(starts, stops):
            length = float(cum[b - 1] - cum[a])
            if b - a < self.min_samples or length < self.min_path_length_m:
                continue
            dur = float(arm.time[b - 1] - arm.time[a])
            out.append(Segment(int(a), int(b), float(arm.time[a]), float(arm.time[b - 1]), "movement",
                               {"path_length_m": length,
                                "mean_speed_m_s": length / dur if dur > 0 else 0.0}))
        return out
