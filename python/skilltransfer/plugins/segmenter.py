"""The ``segmenters`` kind: cut recordings into segments."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

from ..demonstration import ArmRecording, Demonstration
from ..labels import LabelTrack
from .kinds import plugin_kind

__all__ = ["Segment", "Segmenter"]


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


@plugin_kind("segmenters", group="skilltransfer.segmenters")
class Segmenter(ABC):
    """Cuts recordings into segments.

    Contract:

    - Parameters go to the constructor (SI units, named with their unit); a bad parameter raises
      :class:`~skilltransfer.errors.InvalidInputError` there.
    - :meth:`fit` trains a learned segmenter on demonstrations and returns ``self``; segmenters
      that learn nothing inherit the default, which only returns ``self``. A segmenter that
      needs training raises :class:`~skilltransfer.errors.InvalidInputError` from
      :meth:`segment` when it was not fitted.
    - :meth:`segment` takes one :class:`~skilltransfer.ArmRecording` and returns non-overlapping
      :class:`Segment` objects sorted by ``start``, indices on the arm's pose clock. A recording
      that yields no segment returns an empty list rather than raising.
    - :meth:`segment_demonstration` segments every arm of a demonstration: the default calls
      :meth:`segment` per arm; segmenters that need both hands' context override it.
    - :meth:`to_label_track` turns segments into a :class:`~skilltransfer.labels.LabelTrack`
      so the result can be stored with the demonstration (``demo.with_labels(...)``).
    """

    name: ClassVar[str] = ""

    def fit(self, demonstrations: Sequence[Demonstration]) -> "Segmenter":
        """Learn from ``demonstrations`` (default: nothing to learn); returns ``self``."""
        return self

    @abstractmethod
    def segment(self, arm: ArmRecording) -> list[Segment]:
        """Segments of ``arm``, sorted and non-overlapping."""

    def segment_demonstration(self, demo: Demonstration) -> dict[str, list[Segment]]:
        """Segments of every arm of ``demo``, by arm name."""
        return {name: self.segment(arm) for name, arm in demo.arms.items()}

    def to_label_track(self, segments: Sequence[Segment], arm: ArmRecording,
                       name: str | None = None) -> LabelTrack:
        """``segments`` of ``arm`` as a label track (named after the segmenter by default)."""
        return LabelTrack.from_segments(segments, arm.time, name=name or self.name or "segments")
