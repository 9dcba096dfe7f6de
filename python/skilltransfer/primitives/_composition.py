"""Composition of primitives' velocities at a conditioning point (soft-arm paper, Sec. III-E).

The desired planar velocity g_d = (a_d, b_d) is written as a non-negative combination
g_d = sum_n l_n g_n of the velocities g_n = (a_n, b_n) of the four primitives (x+, x-, y+, y-)
conditioned through the point (eq. (2)). As in the paper (eq. (3)) the system is solved as the
linear programme with two artificial variables l_1, l_2:

    minimise c^T L,  c = [0, 0, 0, 0, 1, 1],  subject to  A_eq L = b_eq,  L >= 0,
    A_eq = [[a_x+, a_x-, a_y+, a_y-, 1, 0], [b_x+, b_x-, b_y+, b_y-, 0, 1]],  b_eq = [a_d, b_d].

(Rows with a negative right-hand side are multiplied by -1 first, as the phase-1 simplex
requires b_eq >= 0 for the artificial variables to give a feasible start.) The programme is
solved by scipy's HiGHS. A solution whose artificial variables stay positive means g_d lies
outside the cone of the primitives' velocities: the point is infeasible and reported as such,
with the residual; nothing is silently clipped. Durations follow as d_n = d_ref / l_n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from ..errors import InvalidInputError

__all__ = ["Composition", "compose_velocity"]


@dataclass(frozen=True)
class Composition:
    """The result of the LP at one conditioning point.

    Attributes
    ----------
    coefficients : ndarray, shape (n,)
        l_n >= 0 for each primitive.
    artificial : ndarray, shape (2,)
        Values of the artificial variables (0 when feasible).
    feasible : bool
        True when sum(artificial) <= tol * max(|g_d|, tiny).
    residual : ndarray, shape (2,)
        g_d - sum l_n g_n.
    durations_s : ndarray, shape (n,)
        d_ref / l_n (inf where l_n = 0: the primitive is not activated).
    """

    coefficients: np.ndarray
    artificial: np.ndarray
    feasible: bool
    residual: np.ndarray
    durations_s: np.ndarray


def compose_velocity(velocities: np.ndarray, desired: np.ndarray, d_ref_s: float,
                     tol: float = 1e-9) -> Composition:
    """Solve the paper's LP (eq. (3)) for the coefficients l_n.

    Parameters
    ----------
    velocities : ndarray, shape (n, 2)
        g_n, planar velocities of the primitives at the point at duration d_ref [m/s].
    desired : ndarray, shape (2,)
        g_d [m/s].
    d_ref_s : float
        Reference duration [s].
    tol : float
        Relative tolerance on the artificial variables for feasibility.

    Returns
    -------
    Composition
    """
    G = np.asarray(velocities, dtype=float)
    g = np.asarray(desired, dtype=float).reshape(-1)
    if G.ndim != 2 or G.shape[1] != 2 or g.shape != (2,):
        raise InvalidInputError(f"velocities must be (n, 2) and desired (2,), got {G.shape} and {g.shape}")
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(g))):
        raise InvalidInputError("velocities and desired velocity must be finite")
    if not d_ref_s > 0:
        raise InvalidInputError(f"d_ref_s must be > 0, got {d_ref_s!r}")
    n = len(G)
    A = np.hstack([G.T, np.eye(2)])
    b = g.copy()
    sign = np.where(b < 0, -1.0, 1.0)
    A[:, :n] *= sign[:, None]
    b *= sign
    c = np.concatenate([np.zeros(n), np.ones(2)])
    res = linprog(c, A_eq=A, b_eq=b, bounds=[(0, None)] * (n + 2), method="highs")
    if res.status != 0:  # pragma: no cover - the LP is always feasible (artificial start)
        raise InvalidInputError(f"composition LP failed: {res.message}")
    x = np.maximum(res.x, 0.0)
    l, art = x[:n], x[n:]
    scale = max(float(np.linalg.norm(g)), 1e-12)
    resid = g - G.T @ l
    with np.errstate(divide="ignore"):
        dur = np.where(l > 0, d_ref_s / np.where(l > 0, l, 1.0), np.inf)
    return Composition(l, art, bool(art.sum() <= tol * scale + 1e-15), resid, dur)
