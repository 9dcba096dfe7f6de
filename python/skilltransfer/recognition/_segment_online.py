"""Velocity/path-length segmentation of a live stream, sample by sample.

Gives exactly the runs of the built-in ``velocity_threshold`` segmenter on the same samples:
the speed of sample ``i`` is numpy's second-order gradient (so it is known once sample ``i + 1``
has arrived: a one-sample lag), averaged over the trailing ``smoothing_samples`` samples; a run
of samples above ``min_speed_m_s`` is a movement when it has at least ``min_samples`` samples
and travels at least ``min_path_length_m``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["OnlineSegmenter", "SegmentEvent"]


@dataclass(frozen=True)
class SegmentEvent:
    """``kind`` is "start" (a run began at sample ``start``) or "end" (run ``[start, stop)``
    finished; ``accepted`` says whether it passed the sample-count and path-length tests)."""

    kind: str
    start: int
    stop: int
    t_start: float
    t_end: float
    accepted: bool
    length_m: float


class OnlineSegmenter:
    """Causal twin of ``VelocityThresholdSegmenter`` for one arm."""

    def __init__(self, min_speed_m_s: float = 0.01, min_path_length_m: float = 0.01,
                 min_samples: int = 4, smoothing_samples: int = 1) -> None:
        self.min_speed_m_s = float(min_speed_m_s)
        self.min_path_length_m = float(min_path_length_m)
        self.min_samples = int(min_samples)
        self.smoothing_samples = int(smoothing_samples)
        self.reset()

    def reset(self) -> None:
        self._t: deque = deque(maxlen=3)
        self._x: deque = deque(maxlen=3)
        self._speeds: deque = deque(maxlen=self.smoothing_samples)
        self._n = 0  # samples received
        self._run_start: int | None = None
        self._run_t0 = 0.0
        self._run_len = 0.0
        self._last_t = 0.0
        self._cum_prev: np.ndarray | None = None

    @property
    def moving(self) -> bool:
        """True while a run is open (as of the last classified sample, one behind the input)."""
        return self._run_start is not None

    def _classify(self, i: int, speed: float, t_i: float, x_i: np.ndarray) -> list[SegmentEvent]:
        self._speeds.append(speed)
        sm = sum(self._speeds) / len(self._speeds)
        out: list[SegmentEvent] = []
        if sm > self.min_speed_m_s:
            if self._run_start is None:
                self._run_start, self._run_t0, self._run_len = i, t_i, 0.0
                out.append(SegmentEvent("start", i, i + 1, t_i, t_i, False, 0.0))
            else:
                self._run_len += float(np.linalg.norm(x_i - self._cum_prev))
        elif self._run_start is not None:
            out.append(self._close(i))
        self._cum_prev = x_i
        self._last_t = t_i
        return out

    def _close(self, stop: int) -> SegmentEvent:
        a = self._run_start
        ok = stop - a >= self.min_samples and self._run_len >= self.min_path_length_m
        ev = SegmentEvent("end", a, stop, self._run_t0, self._last_t, ok, self._run_len)
        self._run_start = None
        return ev

    def push(self, t_s: float, position: np.ndarray) -> list[SegmentEvent]:
        """Feed sample ``n`` (time [s], position (3,) [m]); returns the events it causes."""
        x = np.asarray(position, dtype=float)
        self._t.append(float(t_s))
        self._x.append(x)
        self._n += 1
        n = self._n
        if n == 1:
            return []
        if n == 2:  # sample 0: one-sided difference
            return self._classify(0, self._one_sided(0, 1), self._t[0], self._x[0])
        # sample n-2 from its neighbours (numpy.gradient's non-uniform second-order formula)
        t0, t1, t2 = self._t
        x0, x1, x2 = self._x
        hs, hd = t1 - t0, t2 - t1
        g = (hs * hs * x2 + (hd * hd - hs * hs) * x1 - hd * hd * x0) / (hs * hd * (hd + hs))
        return self._classify(n - 2, math.sqrt(float(g @ g)), t1, x1)

    def _one_sided(self, a: int, b: int) -> float:
        ta, tb = self._t[a], self._t[b]
        d = (self._x[b] - self._x[a]) / (tb - ta)
        return math.sqrt(float(d @ d))

    def finish(self) -> list[SegmentEvent]:
        """End of stream: classify the last sample (one-sided difference) and close any run."""
        if self._n < 2:
            return []
        k = len(self._t)
        out = self._classify(self._n - 1, self._one_sided(k - 2, k - 1), self._t[-1], self._x[-1])
        if self._run_start is not None:
            out.append(self._close(self._n))
        return out
