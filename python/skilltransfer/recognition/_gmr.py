"""Gaussian mixture regression over the pseudo-time (CHMM paper, Section II-F).

"The ideal setpoint trajectory T_sp of each PM is derived using Gaussian Mixture Regression
(GMR) using its encoded CHMM." The states of the 4-D CHMM are the mixture components (weights:
their mean occupancy); conditioning each on the pseudo-time ``t`` gives

    h_i(t) = w_i N(t; mu_t,i, s_tt,i) / sum_j w_j N(t; mu_t,j, s_tt,j)
    x(t)   = sum_i h_i(t) (mu_x,i + S_xt,i s_tt,i^-1 (t - mu_t,i))
    S(t)   = sum_i h_i(t) (S_xx,i - S_xt,i s_tt,i^-1 S_tx,i + m_i m_i^T) - x x^T

(the law of total covariance over components), where ``m_i`` is component i's conditional mean.

:func:`anchor_endpoints` makes a regressed trajectory start and end where the demonstrations
do. Baum-Welch states of a short primitive overlap in pseudo-time (their pseudo-time standard
deviations are 0.1-0.3 for means 0.15-0.85), so at ``t = 0`` and ``t = 1`` the responsibilities
``h_i`` still weight the middle state and the regression is pulled 1-4 mm inside the movement.
A setpoint trajectory that stops short of where every demonstration stopped (the hole, the peg)
makes guidance pull the arm away from the goal at the end of each primitive, and pull the idle
instrument (held on its last primitive) off the point where it rests.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ._chmm import GaussianCHMM

__all__ = ["anchor_endpoints", "gmr"]


def gmr(model: GaussianCHMM, t: np.ndarray, *, time_dim: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Conditional mean and covariance of the other dimensions given pseudo-time ``t``.

    Parameters
    ----------
    model : GaussianCHMM
        Trained CHMM with a pseudo-time dimension.
    t : ndarray, shape (m,)
        Pseudo-times in [0, 1].
    time_dim : int
        Index of the pseudo-time dimension (the last by default).

    Returns
    -------
    mean : ndarray, shape (m, D - 1)
    cov : ndarray, shape (m, D - 1, D - 1)
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise InvalidInputError("t: expected a finite 1-D array of pseudo-times")
    d = model.n_dims
    k = time_dim % d
    out = [i for i in range(d) if i != k]
    mu_t = model.means[:, k]  # (N,)
    s_tt = model.covars[:, k, k]  # (N,)
    mu_x = model.means[:, out]  # (N, P)
    S_xt = model.covars[:, out, k]  # (N, P)
    S_xx = model.covars[:, out][:, :, out]  # (N, P, P)
    with np.errstate(divide="ignore"):
        logw = np.log(model.occupancy)
    logp = logw[None, :] - 0.5 * (np.log(2 * np.pi * s_tt)[None, :]
                                  + (t[:, None] - mu_t[None, :]) ** 2 / s_tt[None, :])
    logp -= logp.max(axis=1, keepdims=True)
    h = np.exp(logp)
    h /= h.sum(axis=1, keepdims=True)  # (m, N)
    gain = S_xt / s_tt[:, None]  # (N, P)
    cond = mu_x[None, :, :] + gain[None, :, :] * (t[:, None, None] - mu_t[None, :, None])  # (m, N, P)
    mean = np.einsum("mn,mnp->mp", h, cond)
    S_cond = S_xx - np.einsum("np,nq->npq", gain, S_xt)  # (N, P, P)
    second = np.einsum("mn,npq->mpq", h, S_cond) + np.einsum("mn,mnp,mnq->mpq", h, cond, cond)
    cov = second - np.einsum("mp,mq->mpq", mean, mean)
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    return mean, cov


def anchor_endpoints(mean: np.ndarray, t: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Shift a regressed trajectory so that it passes through ``start`` at ``t = 0`` and ``end``
    at ``t = 1``: the offsets at the two ends are blended linearly in pseudo-time,

        x'(t) = x(t) + (1 - t) (start - x(0)) + t (end - x(1)),

    where ``x(0)`` and ``x(1)`` are the regression at the end pseudo-times (computed from
    ``mean`` by linear interpolation over ``t``). The shape between the ends is the GMR's; only a
    straight-line correction (the smallest one that is zero in its second differences) is added.

    Parameters
    ----------
    mean : ndarray, shape (m, P)
        GMR means at pseudo-times ``t``.
    t : ndarray, shape (m,)
        Increasing pseudo-times covering [0, 1] (``t[0] == 0``, ``t[-1] == 1``).
    start, end : ndarray, shape (P,)
        Where the demonstrations start and end (their mean first and last points).

    Returns
    -------
    ndarray, shape (m, P)
    """
    mean = np.asarray(mean, dtype=float)
    t = np.asarray(t, dtype=float)
    if mean.ndim != 2 or t.shape != (len(mean),):
        raise InvalidInputError(f"anchor_endpoints: mean {mean.shape} and t {t.shape} do not match")
    if len(t) < 2 or t[0] != 0.0 or t[-1] != 1.0 or np.any(np.diff(t) <= 0):
        raise InvalidInputError("anchor_endpoints: t must increase from 0 to 1")
    start = np.asarray(start, dtype=float).reshape(mean.shape[1])
    end = np.asarray(end, dtype=float).reshape(mean.shape[1])
    return mean + np.outer(1.0 - t, start - mean[0]) + np.outer(t, end - mean[-1])
