"""The ``recognizers`` plugin kind: which learned task is being performed?

A recognizer learns tasks from demonstrations and tells which of them a recording (or a live
stream replayed sample by sample) shows. The built-in ``chmm`` recognizer follows the CHMM
haptic-guidance paper (ordered or clustered primitive CHMMs, Forward scores, the windowed
state machine); others (DTW templates, neural classifiers) fit the same contract.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..demonstration import Demonstration
from .kinds import plugin_kind

__all__ = ["Recognizer", "Classification"]


@dataclass(frozen=True)
class Classification:
    """What a recognizer decided about one recording.

    Attributes
    ----------
    task : str
        The most likely task.
    loglik : dict
        Task name -> score (log-likelihood or the recognizer's own log-score; larger is better).
    identified_at_s : float or None
        Online only: the time into the recording [s] at which the task was identified
        (``None``: never, or offline).
    identified_task : str or None
        Online only: the task identified at that time.
    events : list of dict
        Online only: the state changes (time, old and new state, task, reason).
    """

    task: str
    loglik: Mapping[str, float]
    identified_at_s: float | None = None
    identified_task: str | None = None
    events: Sequence[Mapping[str, Any]] = field(default_factory=tuple)

    def as_json(self, online: bool = False) -> dict[str, Any]:
        """The CLI's JSON: ``{"task", "loglik"}`` plus ``"identified_at_s"`` when online."""
        out: dict[str, Any] = {"task": self.task, "loglik": {k: float(v) for k, v in self.loglik.items()}}
        if online:
            out["identified_at_s"] = self.identified_at_s
            out["identified_task"] = self.identified_task
        return out


@plugin_kind("recognizers", group="skilltransfer.recognizers")
class Recognizer(ABC):
    """Learns tasks and recognises them in recordings.

    Contract: parameters go to the constructor; :meth:`fit` adds (or replaces) one task learned
    from demonstrations and returns ``self``; :meth:`classify` scores a whole recording
    against every known task; :meth:`classify_online` replays it sample by sample and also
    reports when the task was identified. :meth:`save` / :meth:`load` store what was learned
    (versioned JSON + NPZ, never pickles). An unknown arm, too few demonstrations or an empty
    library raise :class:`~skilltransfer.errors.InvalidInputError` naming the problem.
    """

    name: ClassVar[str] = ""

    @abstractmethod
    def fit(self, task: str, demonstrations: Sequence[Demonstration]) -> "Recognizer":
        """Learn ``task`` from ``demonstrations`` (replacing a task of that name)."""

    @abstractmethod
    def classify(self, demonstration: Demonstration) -> Classification:
        """Score the whole recording against every known task."""

    @abstractmethod
    def classify_online(self, demonstration: Demonstration) -> Classification:
        """Replay the recording sample by sample; report the decision and when it was made."""

    @property
    @abstractmethod
    def task_names(self) -> list[str]:
        """Names of the known tasks."""

    @abstractmethod
    def save(self, path: str | os.PathLike[str]) -> None:
        """Store what was learned at ``path`` (``path.json`` + ``path.npz``)."""

    @classmethod
    @abstractmethod
    def load(cls, path: str | os.PathLike[str], **params: Any) -> "Recognizer":
        """A recognizer with the tasks stored at ``path``."""
