"""Abstract base classes: the contracts every plugin of a kind fulfils."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from ..demonstration import ArmRecording
from .tasklet import Tasklet

__all__ = ["Segment", "Segmenter", "Tasklet", "GuidanceLaw"]


@dataclass(frozen=True)
class Segment:
    """A run of samples ``[start, stop)`` of one arm's pose clock.

    Attributes
    ----------
    start, stop : int
        Sample indices; ``stop`` is exclusive.
    t_start, t_end : float
        Time of the first and last sample [s].
    label : str
        What the segmenter found (``"movement"``, ``"constrained"``, ``"free"``, ...).
    info : dict
        Segmenter-specific numbers (path length [m], mean speed [m/s], ...).
    """

    start: int
    stop: int
    t_start: float
    t_end: float
    label: str = "movement"
    info: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return self.stop - self.start


class Segmenter(ABC):
    """Cuts one arm's recording into segments.

    Contract: ``segment`` takes an :class:`~skilltransfer.ArmRecording` and returns
    non-overlapping :class:`Segment` objects sorted by ``start``. Parameters go to the
    constructor (in SI units, named with their unit); a bad parameter raises
    :class:`~skilltransfer.errors.InvalidInputError` there. A recording that yields no
    segment returns an empty list rather than raising.
    """

    name: ClassVar[str] = ""

    @abstractmethod
    def segment(self, arm: ArmRecording) -> list[Segment]:
        """Segments of ``arm``, sorted and non-overlapping."""


class GuidanceLaw(ABC):
    """Computes a guidance force from the tool position and the learned setpoints.

    Contract: :meth:`force` takes positions, shape (n, 3) [m] (or (3,)), and setpoints, shape
    (m, 3) [m], and returns forces [N] of the same shape as ``position``. Gains and limits go to
    the constructor in SI units (N/m, N).
    """

    name: ClassVar[str] = ""

    @abstractmethod
    def force(self, position: np.ndarray, setpoints: np.ndarray) -> np.ndarray:
        """Guidance force [N] for each position."""
