"""The ``primitives`` plugin kind: movement primitives that learn from demonstrations.

A primitive is a distribution over trajectories of ``n_dims`` dimensions parameterised by the
phase z in [0, 1] and executed over a duration; the built-in ``promp`` (``skilltransfer_std``)
is the ProMP of :mod:`skilltransfer.primitives`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, Sequence

import numpy as np

from .kinds import plugin_kind

__all__ = ["Primitive"]


@plugin_kind("primitives", group="skilltransfer.primitives")
class Primitive(ABC):
    """Contract of a movement primitive.

    - Constructor: parameters only (``n_dims`` first), in SI units; a bad one raises
      :class:`~skilltransfer.errors.InvalidInputError`.
    - :meth:`fit` learns from demonstrations (each (k_i, n_dims), with optional time stamps) and
      returns ``self``.
    - :meth:`condition` returns a *new* primitive that passes through ``value`` at ``phase``
      (position, or velocity with ``derivative=1``), on all dimensions or a subset ``dims``.
    - :meth:`mean` and :meth:`var` give position (``derivative=0``) or velocity [units/s]
      (``derivative=1``) statistics at any phases, shape (k, n_dims).
    - :meth:`with_duration` rescales time (velocities scale inversely), :meth:`sample` draws
      trajectories (n, k, n_dims).
    """

    name: ClassVar[str] = ""

    @abstractmethod
    def fit(self, trajectories: Sequence[np.ndarray], times: Sequence[np.ndarray] | None = None) -> Primitive:
        """Learn from demonstrations; returns self."""

    @abstractmethod
    def condition(self, phase: float, value: np.ndarray, *, derivative: int = 0,
                  dims: Sequence[int] | None = None, cov: np.ndarray | None = None) -> Primitive:
        """The primitive conditioned on one observation (a new object)."""

    @abstractmethod
    def mean(self, phase: float | np.ndarray, derivative: int = 0) -> np.ndarray:
        """Mean position or velocity, shape (k, n_dims)."""

    @abstractmethod
    def var(self, phase: float | np.ndarray, derivative: int = 0) -> np.ndarray:
        """Variance of position or velocity, shape (k, n_dims)."""

    @abstractmethod
    def with_duration(self, duration: float) -> Primitive:
        """The same primitive executed in ``duration`` [s]."""

    @abstractmethod
    def sample(self, phase: np.ndarray, n_samples: int, rng: np.random.Generator) -> np.ndarray:
        """Trajectories drawn from the primitive, shape (n_samples, k, n_dims)."""
