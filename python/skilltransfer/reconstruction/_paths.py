"""Path concatenation and deletion with p, ṗ, p̈ continuity (eqs. 23-26) and velocity-preserving
down-sampling (HEXA paper, Section III-E-4)."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from ..validation import check_array, check_points, check_positive, check_time
from ..errors import InvalidInputError

__all__ = ["concatenate_line", "concatenate_arc", "delete_and_bridge", "downsample_preserving_velocity",
           "quintic_bridge"]


def concatenate_line(p_n: np.ndarray, n_hat: np.ndarray, mu: np.ndarray, remove: bool = False) -> np.ndarray:
    """Points added along a line from a known feature p_n, eqs. (23), (25), (26).

    q_k = mu_k n̂ (eq. 23); an added segment is p_{n+k} = p_n + q_k (eq. 25), a removed
    (retracted) one p_{n-k} = p_n - q_k (eq. 26; ``remove=True``).

    Parameters
    ----------
    p_n : ndarray, shape (3,)
    n_hat : ndarray, shape (3,)
        Direction (normalised here).
    mu : ndarray, shape (k,)
        Distances along n̂ [m].
    """
    p = check_array(p_n, "p_n", shape=(3,))
    n = check_array(n_hat, "n_hat", shape=(3,))
    n = n / np.linalg.norm(n)
    q = np.outer(np.atleast_1d(np.asarray(mu, dtype=float)), n)           # eq. (23)
    return p - q if remove else p + q                                    # eqs. (26) / (25)


def concatenate_arc(centre: np.ndarray, radius: float, normal: np.ndarray, p_n: np.ndarray,
                    dtheta: np.ndarray) -> np.ndarray:
    """Points added at Δθ_k from p_n along a curvature of radius r, eq. (24) (q_k ≡ r Δθ_k)."""
    c = check_array(centre, "centre", shape=(3,))
    n = check_array(normal, "normal", shape=(3,))
    n = n / np.linalg.norm(n)
    u = check_array(p_n, "p_n", shape=(3,)) - c
    u = u - np.dot(u, n) * n
    u /= np.linalg.norm(u)
    th = np.atleast_1d(np.asarray(dtheta, dtype=float))
    return c + radius * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * np.cross(n, u))


def quintic_bridge(t0: float, t1: float, p0: np.ndarray, v0: np.ndarray, a0: np.ndarray,
                   p1: np.ndarray, v1: np.ndarray, a1: np.ndarray):
    """The quintic in t on [t0, t1] matching p, ṗ, p̈ at both ends (the boundary conditions that
    eqs. (25)-(26) must satisfy, P ∀ {p, ṗ, p̈}). Returns a callable ``f(t, deriv=0)``."""
    T = float(t1 - t0)
    if not T > 0:
        raise InvalidInputError(f"quintic_bridge: t1 must exceed t0, got {t0}, {t1}")
    p0, v0, a0, p1, v1, a1 = (np.asarray(v, dtype=float) for v in (p0, v0, a0, p1, v1, a1))
    # Coefficients in tau = (t - t0)/T of the standard quintic Hermite.
    c0, c1, c2 = p0, v0 * T, a0 * T**2 / 2
    M = np.array([[1, 1, 1], [3, 4, 5], [6, 12, 20]], dtype=float)
    rhs = np.stack([p1 - c0 - c1 - c2, v1 * T - c1 - 2 * c2, a1 * T**2 - 2 * c2])
    c3, c4, c5 = np.linalg.solve(M, rhs.reshape(3, -1)).reshape((3,) + p0.shape)
    coef = [c0, c1, c2, c3, c4, c5]

    def f(t: np.ndarray, deriv: int = 0) -> np.ndarray:
        tau = (np.atleast_1d(np.asarray(t, dtype=float)) - t0) / T
        out = np.zeros(tau.shape + p0.shape)
        for k in range(deriv, 6):
            fac = np.prod(np.arange(k - deriv + 1, k + 1)) if deriv else 1.0
            out += fac * np.multiply.outer(tau ** (k - deriv), coef[k])
        return out / T**deriv

    return f


def _derivs(t: np.ndarray, x: np.ndarray, i: int, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p, ṗ, p̈ at sample i from a quadratic fit to the kept samples on one side only
    (``side`` -1: i-4..i, +1: i..i+4), so the deleted data cannot leak into the boundary values."""
    idx = np.arange(i - 4, i + 1) if side < 0 else np.arange(i, i + 5)
    idx = idx[(idx >= 0) & (idx < len(t))]
    if len(idx) < 3:
        return x[i], np.zeros(x.shape[1:]), np.zeros(x.shape[1:])
    c = np.polyfit(t[idx] - t[i], x[idx], 2)
    return x[i], c[1], 2 * c[0]


def delete_and_bridge(t: np.ndarray, x: np.ndarray, i0: int, i1: int) -> np.ndarray:
    """Delete samples strictly between i0 and i1 and close the gap continuously, eqs. (25)-(26).

    The deleted samples (e.g. back-and-forth cranking, chamfer jerks) are replaced by a quintic
    that matches position, velocity and acceleration of the kept data at i0 and i1 (estimated
    from the kept side of each boundary only), on the original clock. Returns the new positions (n, 3).
    """
    t = check_time(t, "t")
    X = check_points(x, "x", dim=None)
    if len(X) != len(t):
        raise InvalidInputError(f"x: {len(X)} rows, t: {len(t)} samples")
    if not (0 <= i0 < i1 < len(t)) or i1 - i0 < 2:
        raise InvalidInputError(f"delete_and_bridge: need 0 <= i0 < i1 - 1 < n - 1, got {i0}, {i1} (n={len(t)})")
    f = quintic_bridge(t[i0], t[i1], *_derivs(t, X, i0, -1), *_derivs(t, X, i1, +1))
    out = X.copy()
    out[i0 + 1:i1] = f(t[i0 + 1:i1])
    return out


def downsample_preserving_velocity(t: np.ndarray, x: np.ndarray, max_velocity_error: float,
                                   order: int = 5) -> tuple[np.ndarray, BSpline]:
    """Fewest uniformly spaced nodes whose order-O spline keeps the velocity profile.

    Following Section III-E-4 (n = O + 1 points between nodes suffice for interpolation of
    order O to keep p, ṗ and p̈), the node spacing is halved from n/(O+1) until the spline's
    velocity deviates from the data's (central differences) by at most ``max_velocity_error``
    [m/s] everywhere. Meant for reconstructed (noise-free) paths.

    Returns
    -------
    nodes : ndarray of int
        Indices of the kept samples (first and last included).
    spline : scipy.interpolate.BSpline
        Order-``order`` interpolant through the nodes; ``spline(t, 1)`` is the velocity.
    """
    t = check_time(t, "t")
    X = check_points(x, "x", dim=None)
    check_positive(max_velocity_error, "max_velocity_error")
    if len(t) < order + 1:
        raise InvalidInputError(f"x: need at least order + 1 = {order + 1} samples, got {len(t)}")
    v_ref = np.gradient(X, t, axis=0, edge_order=2)
    step = max(1, (len(t) - 1) // (order + 1))
    while True:
        nodes = np.unique(np.r_[np.arange(0, len(t), step), len(t) - 1])
        spline = make_interp_spline(t[nodes], X[nodes], k=order)
        err = np.max(np.abs(spline(t, 1) - v_ref))
        if err <= max_velocity_error or step == 1:
            return nodes, spline
        step = max(1, step // 2)
