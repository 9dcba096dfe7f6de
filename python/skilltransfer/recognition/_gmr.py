"""Gaussian mixture regression over the pseudo-time (CHMM paper, Section II-F).

"The ideal setpoint trajectory T_sp of each PM is derived using Gaussian Mixture Regression
(GMR) using its encoded CHMM." The states of the 4-D CHMM are the mixture components (weights:
their mean occupancy); conditioning each on the pseudo-time ``t`` gives

    h_i(t) = w_i N(t; mu_t,i, s_tt,i) / sum_j w_j N(t; mu_t,j, s_tt,j)
    x(t)   = sum_i h_i(t) (mu_x,i + S_xt,i s_tt,i^-1 (t - mu_t,i))
    S(t)   = sum_i h_i(t) (S_xx,i - S_xt,i s_tt,i^-1 S_tx,i + m_i m_i^T) - x x^T

(the law of total covariance over components), where ``m_i`` is component i's conditional mean.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ._chmm import GaussianCHMM

__all__ = ["gmr"]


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
