"""Normalised Gaussian basis functions over the phase z in [0, 1] (ProMP paper, Paraschos 2013).

phi_j(z) = b_j(z) / sum_k b_k(z),  b_j(z) = exp(-(z - c_j)^2 / (2 h)),
c_j = linspace(0, 1, n), h = -1 / (8 n^2 ln(overlap)).

The width rule and centres are those of dfki-ric's ``movement_primitives`` so the two can be
compared number for number (tests); ``overlap`` is the activation of a neighbour at a centre's
half-spacing and sets how smooth the primitive is.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GaussianBasis"]


class GaussianBasis:
    """Normalised Gaussian basis over phase, with its phase derivative.

    Parameters
    ----------
    n_basis : int
        Number of basis functions per dimension (>= 2).
    overlap : float
        In (0, 1); larger is wider.
    """

    def __init__(self, n_basis: int = 10, overlap: float = 0.7) -> None:
        from ..errors import InvalidInputError

        if int(n_basis) != n_basis or n_basis < 2:
            raise InvalidInputError(f"n_basis must be an integer >= 2, got {n_basis!r}")
        if not 0.0 < overlap < 1.0:
            raise InvalidInputError(f"overlap must be in (0, 1), got {overlap!r}")
        self.n_basis = int(n_basis)
        self.overlap = float(overlap)
        self.centers = np.linspace(0.0, 1.0, self.n_basis)
        self.h = -1.0 / (8.0 * self.n_basis**2 * np.log(self.overlap))

    def __repr__(self) -> str:
        return f"GaussianBasis(n_basis={self.n_basis}, overlap={self.overlap})"

    def __call__(self, z: np.ndarray) -> np.ndarray:
        """Activations, shape (len(z), n_basis); each row sums to one."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        b = np.exp(-((z[:, None] - self.centers[None, :]) ** 2) / (2.0 * self.h))
        return b / b.sum(axis=1, keepdims=True)

    def derivative(self, z: np.ndarray) -> np.ndarray:
        """d phi / dz, shape (len(z), n_basis) (quotient rule on the normalisation)."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        b = np.exp(-((z[:, None] - self.centers[None, :]) ** 2) / (2.0 * self.h))
        db = b * (self.centers[None, :] - z[:, None]) / self.h
        s = b.sum(axis=1, keepdims=True)
        ds = db.sum(axis=1, keepdims=True)
        return (db * s - b * ds) / s**2
