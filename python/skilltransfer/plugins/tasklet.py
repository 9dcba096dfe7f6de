"""The ``tasklets`` kind: atoms of a task template (knot-tying paper, "Decomposition")."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from ..demonstration import ArmRecording
from .kinds import plugin_kind

__all__ = ["Tasklet"]


@plugin_kind("tasklets", group="skilltransfer.tasklets")
class Tasklet(ABC):
    """One atom of a task template (knot-tying paper, "Decomposition", Fig. 8).

    Contract:

    - :meth:`extract_features` takes the primitive (the slice of an arm's recording that the
      decomposition matched to this tasklet) and returns the features the tasklet keeps in the
      knowledge base: a dict of JSON scalars/lists and numpy arrays, in SI units, expressed in
      the task frame. Synchronised tasklets also receive ``reference``: the features of the
      primitive they follow. A primitive that is no instance of the tasklet raises
      :class:`~skilltransfer.errors.InvalidInputError` whose message says why (the caller then
      rejects the demonstration).
    - :meth:`merge_features` combines the features of several accepted demonstrations.
    - :meth:`instantiate` turns features into a trajectory in a new environment: ``T_world_task``
      (4x4) places the task frame, ``rate_hz`` is the controller rate; it returns an
      :class:`~skilltransfer.ArmRecording` sampled at that rate (with a ``force`` stream where
      the tasklet controls force).
    - Synchronised tasklets (``needs_reference = True``) receive in :meth:`extract_features` the
      reference's features plus ``"recording"``: the reference primitive itself (task frame),
      so both can be resampled point for point; and :meth:`instantiate` is called with the
      keyword ``reference=``: the reference's instantiated trajectory (world frame, same clock
      as the result should have). Tasklets without a reference are never passed it.
    """

    name: ClassVar[str] = ""
    #: True for tasklets that follow another arm's primitive (``reference`` is required).
    needs_reference: ClassVar[bool] = False

    @abstractmethod
    def extract_features(
        self, primitive: ArmRecording, reference: Mapping[str, Any] | None = None
    ) -> dict[str, Any]:
        """Features of ``primitive`` (see the class docstring)."""

    def merge_features(self, features: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        """Mean of each numeric feature over demonstrations, plus its spread as ``<key>_std``.

        Non-numeric features are taken from the first demonstration.
        """
        if not features:
            raise ValueError("merge_features: need at least one feature set")
        out: dict[str, Any] = {}
        for key, first in features[0].items():
            values = [f[key] for f in features]
            try:
                arr = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                out[key] = first
                continue
            out[key] = arr.mean(axis=0)
            out[f"{key}_std"] = arr.std(axis=0)
        return out

    @abstractmethod
    def instantiate(
        self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float
    ) -> ArmRecording:
        """Trajectory that carries out the tasklet with ``features`` (see the class docstring)."""
