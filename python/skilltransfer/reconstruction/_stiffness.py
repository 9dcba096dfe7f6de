"""Stiffness estimation from perturbation data and stiffness ellipsoids (HEXA paper, Section IV-C,
Figs. 4-5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import check_array
from ..errors import InvalidInputError

__all__ = ["Perturbation", "perturbation_stiffness", "max_stiffness_per_axis", "stiffness_matrix",
           "stiffness_ellipsoid"]


@dataclass(frozen=True)
class Perturbation:
    """One perturbation of the hand: displacement along ``axis`` and the restoring force.

    Attributes
    ----------
    axis : int
        0, 1, 2 for x, y, z.
    displacement : ndarray, shape (n,)
        Displacement from the unperturbed path along the axis [m].
    force : ndarray, shape (n,)
        Measured force along the axis [N] (restoring: opposite to the displacement).
    where : ndarray, shape (3,)
        Position of the perturbation on the path [m].
    """

    axis: int
    displacement: np.ndarray
    force: np.ndarray
    where: np.ndarray


def perturbation_stiffness(displacement: np.ndarray, force: np.ndarray, degree: int = 3) -> float:
    """Stiffness of one perturbation [N/m].

    A least-squares polynomial F(x) of ``degree`` gives the global approximation of the force data
    used in the linearisation; the stiffness is obtained by integrating its slope over the
    perturbation interval, k = -(1/Δx) ∫ dF/dx dx = -(F(x_max) - F(x_min)) / (x_max - x_min)
    (positive for a restoring force).
    """
    x = check_array(displacement, "displacement", ndim=1)
    f = check_array(force, "force", ndim=1)
    if len(x) != len(f):
        raise InvalidInputError(f"force: {len(f)} samples, displacement: {len(x)}")
    if len(x) < degree + 1:
        raise InvalidInputError(f"displacement: need at least degree + 1 = {degree + 1} samples, got {len(x)}")
    lo, hi = float(x.min()), float(x.max())
    if not hi - lo > 1e-9:
        raise InvalidInputError("displacement: spans no interval (the hand was not perturbed)")
    poly = np.polynomial.Polynomial.fit(x, f, degree)
    return float(-(poly(hi) - poly(lo)) / (hi - lo))


def max_stiffness_per_axis(perturbations: list[Perturbation], degree: int = 3) -> np.ndarray:
    """The maximum stiffness per axis over all perturbations [N/m], shape (3,)."""
    k = np.full(3, np.nan)
    for p in perturbations:
        v = perturbation_stiffness(p.displacement, p.force, degree)
        k[p.axis] = v if np.isnan(k[p.axis]) else max(k[p.axis], v)
    return k


def stiffness_matrix(displacements: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Symmetric K (3, 3) [N/m] minimising sum |F_i + K dx_i|^2 (linear least squares)."""
    D = check_array(displacements, "displacements", shape=(None, 3))
    F = check_array(forces, "forces", shape=(len(D), 3))
    K, *_ = np.linalg.lstsq(D, -F, rcond=None)
    K = K.T
    return 0.5 * (K + K.T)


def stiffness_ellipsoid(K: np.ndarray, n: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Principal stiffnesses, their directions and a surface mesh of the ellipsoid (Fig. 5).

    Returns
    -------
    values : ndarray, shape (3,)
        Eigenvalues of K [N/m], decreasing.
    axes : ndarray, shape (3, 3)
        Unit eigenvectors (columns).
    surface : ndarray, shape (n, n, 3)
        Points x = axes diag(values) s over the unit sphere s (for plotting, N/m units).
    """
    K = check_array(K, "K", shape=(3, 3))
    w, V = np.linalg.eigh(0.5 * (K + K.T))
    order = np.argsort(w)[::-1]
    w, V = w[order], V[:, order]
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n))
    s = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    return w, V, (s * w) @ V.T
