"""Force-threshold segmentation of constrained and free motion (HEXA paper, eqs. 6-7).

Eq. (6): the force stream (1 kHz) is sampled on the pose clock (50 Hz). Eq. (7): the constrained
section runs from c1 = min(i) to c2 = max(i) over the samples with |F_i| >= F_min; everything
else is free motion.
"""

from __future__ import annotations

import numpy as np

from skilltransfer import ArmRecording
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Segment, Segmenter
from skilltransfer.validation import check_positive


class ForceThresholdSegmenter(Segmenter):
    """Free / constrained / free segments from the contact force magnitude.

    Without a force stream the recording is one free segment over the span where it moves
    (none if it rests).

    Parameters
    ----------
    min_force_n : float
        F_min of eq. (7) [N].
    mode : {"span", "runs"}
        ``span`` (the paper): one constrained segment from the first to the last sample at or
        above the threshold, c1..c2. ``runs``: every run of samples at or above it (for
        recordings with several contacts).
    min_samples : int
        Runs shorter than this are ignored (force spikes) in ``runs`` mode and when finding
        c1 and c2.
    """

    name = "force_threshold"
    #: Without a force stream nothing is known about contact: the span in which the arm moves
    #: faster than this [m/s] is one "free" segment, and a recording at rest has none.
    moving_speed_m_s = 1e-3

    def __init__(self, min_force_n: float = 0.5, mode: str = "span", min_samples: int = 3) -> None:
        self.min_force_n = check_positive(min_force_n, "min_force_n")
        if mode not in ("span", "runs"):
            raise InvalidInputError(f"mode: expected 'span' or 'runs', got {mode!r}")
        self.mode = mode
        if int(min_samples) < 1:
            raise InvalidInputError(f"min_samples: must be >= 1, got {min_samples!r}")
        self.min_samples = int(min_samples)

    def _without_force(self, arm: ArmRecording) -> list[Segment]:
        moving = np.flatnonzero(arm.speed() > self.moving_speed_m_s)
        if len(moving) == 0:
            return []
        a, b = int(moving[0]), int(moving[-1]) + 1
        return [Segment(a, b, float(arm.time[a]), float(arm.time[b - 1]), "free", {"force": "absent"})]

    def segment(self, arm: ArmRecording) -> list[Segment]:
        """Free and constrained segments (eq. 7); an arm without force is free wherever it moves."""
        if arm.force is None:
            return self._without_force(arm)
        synced = arm.synchronised("pose")                  # eq. (6): force on the pose clock
        mag = np.linalg.norm(synced.force, axis=1)
        on = mag >= self.min_force_n
        edges = np.diff(np.concatenate(([0], on.astype(np.int8), [0])))
        runs = [(a, b) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))
                if b - a >= self.min_samples]
        t = arm.time
        n = arm.n_samples

        def seg(a: int, b: int, label: str) -> Segment:
            f = mag[a:b]
            return Segment(int(a), int(b), float(t[a]), float(t[b - 1]), label,
                           {"peak_force_n": float(f.max()), "mean_force_n": float(f.mean())})

        if not runs:
            return [seg(0, n, "free")]
        if self.mode == "span":
            runs = [(runs[0][0], runs[-1][1])]             # eq. (7): c1 = min(i), c2 = max(i)
        out: list[Segment] = []
        pos = 0
        for a, b in runs:
            if a > pos:
                out.append(seg(pos, a, "free"))
            out.append(seg(a, b, "constrained"))
            pos = b
        if pos < n:
            out.append(seg(pos, n, "free"))
        return out
