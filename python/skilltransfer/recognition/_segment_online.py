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
        self._cum_prev: tuple | None = None

    @property
    def moving(self) -> bool:
        """True while a run is open (as of the last classified sample, one behind the input)."""
        return self._run_start is not None

    def _classify(self, i: int, speed: float, t_i: float, x_i: tuple) -> list[SegmentEvent]:
        self._speeds.append(speed)
        sm = sum(self._speeds) / len(self._speeds)
        out: list[SegmentEvent] = []
        if sm > self.min_speed_m_s:
            if self._run_start is None:
                self._run_start, self._run_t0, self._run_len = i, t_i, 0.0
                out.append(SegmentEvent("start", i, i + 1, t_i, t_i, False, 0.0))
            else:
                p = self._cum_prev
                d0, d1, d2 = x_i[0] - p[0], x_i[1] - p[1], x_i[2] - p[2]
                self._run_len += math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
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
        # Plain floats: numpy's per-call overhead on 3-vectors would dominate a 1 kHz tick.
        x = tuple((position if type(position) is np.ndarray and position.dtype == np.float64
                   else np.asarray(position, dtype=float)).reshape(3).tolist())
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
        a, b, c, den = hs * hs, hd * hd - hs * hs, hd * hd, hs * hd * (hd + hs)
        g0 = (a * x2[0] + b * x1[0] - c * x0[0]) / den
        g1 = (a * x2[1] + b * x1[1] - c * x0[1]) / den
        g2 = (a * x2[2] + b * x1[2] - c * x0[2]) / den
        return self._classify(n - 2, math.sqrt(g0 * g0 + g1 * g1 + g2 * g2), t1, x1)

    def _one_sided(self, a: int, b: int) -> float:
        h = self._t[b] - self._t[a]
        xa, xb = self._x[a], self._x[b]
        d0, d1, d2 = (xb[0] - xa[0]) / h, (xb[1] - xa[1]) / h, (xb[2] - xa[2]) / h
        return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)

    def finish(self) -> list[SegmentEvent]:
        """End of stream: classify the last sample (one-sided difference) and close any run."""
        if self._n < 2:
            return []
        k = len(self._t)
        out = self._classify(self._n - 1, self._one_sided(k - 2, k - 1), self._t[-1], self._x[-1])
        if self._run_start is not None:
            out.append(self._close(self._n))
        return out
