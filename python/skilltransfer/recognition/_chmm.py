"""Continuous HMMs with full-covariance Gaussian emissions (CHMM paper, Section II-B, eqs. 1-4).

A primitive movement is one left-to-right CHMM ``lambda = (pi, A, mu, Sigma)`` (eq. 1) over
4-D observations: position (x, y, z) [m] and the pseudo-time ``t_l = l / (L - 1)`` (eq. 3).
Training is Baum-Welch (eq. 2) by ``hmmlearn``; what hmmlearn lacks is written here: the
left-to-right initialisation from the pseudo-time, the exact Gaussian marginal over position
(the pseudo-time "is not used when evaluating the real-time trajectories") and a log-space
Forward pass on precomputed precision factors, which the windowed evaluation needs at 1 kHz.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..validation import check_array
from ..errors import InvalidInputError, NotConvergedError

__all__ = ["GaussianCHMM", "fit_chmm", "left_right_init", "with_pseudo_time", "FitInfo"]

_log = logging.getLogger(__name__)
_LOG2PI = math.log(2.0 * math.pi)


def with_pseudo_time(points: np.ndarray) -> np.ndarray:
    """Append the pseudo-time column ``t_l = l / (L - 1)`` (eq. 3) to ``points`` (L, 3)."""
    p = check_array(points, "points", ndim=2)
    if len(p) < 2:
        raise InvalidInputError(f"points: need at least 2 points for a pseudo-time, got {len(p)}")
    return np.column_stack([p, np.linspace(0.0, 1.0, len(p))])


@dataclass(frozen=True, eq=False)
class GaussianCHMM:
    """``lambda = (pi, A, mu, Sigma)`` (eq. 1) with Gaussian emissions.

    Parameters
    ----------
    startprob : ndarray, shape (N,)
    transmat : ndarray, shape (N, N)
        Rows sum to one.
    means : ndarray, shape (N, D)
    covars : ndarray, shape (N, D, D)
        Symmetric positive definite.
    occupancy : ndarray, shape (N,), optional
        Mean posterior state occupancy over the training data: the initial distribution of a
        window that starts somewhere inside the movement (windowed evaluation, eq. 10) and the
        component weights of the regression. Uniform when not given.
    """

    startprob: np.ndarray
    transmat: np.ndarray
    means: np.ndarray
    covars: np.ndarray
    occupancy: np.ndarray | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        pi = check_array(self.startprob, "startprob", ndim=1)
        n = len(pi)
        A = check_array(self.transmat, "transmat", shape=(n, n))
        mu = check_array(self.means, "means", ndim=2)
        if mu.shape[0] != n:
            raise InvalidInputError(f"means: expected {n} rows (states), got {mu.shape[0]}")
        d = mu.shape[1]
        S = check_array(self.covars, "covars", shape=(n, d, d))
        occ = np.full(n, 1.0 / n) if self.occupancy is None else check_array(
            self.occupancy, "occupancy", shape=(n,))
        for name, v in (("startprob", pi), ("occupancy", occ)):
            if np.any(v < 0) or abs(v.sum() - 1.0) > 1e-6:
                raise InvalidInputError(f"{name}: must be a probability vector, got {v}")
        if np.any(A < 0) or np.any(np.abs(A.sum(axis=1) - 1.0) > 1e-6):
            raise InvalidInputError("transmat: rows must be probability vectors")
        if not np.allclose(S, np.swapaxes(S, 1, 2), atol=1e-12, rtol=1e-9):
            raise InvalidInputError("covars: must be symmetric")
        try:
            L = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            raise InvalidInputError("covars: every state covariance must be positive definite") from None
        for name, v in (("startprob", pi), ("transmat", A), ("means", mu), ("covars", S),
                        ("occupancy", occ)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        # Precision factor W with W^T W = Sigma^-1: the quadratic form is |W (x - mu)|^2.
        Linv = np.linalg.inv(L)
        self._cache["W"] = Linv
        self._cache["logc"] = -0.5 * d * _LOG2PI - np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        with np.errstate(divide="ignore"):
            self._cache["log_pi"] = np.log(pi)
            self._cache["log_A"] = np.log(A)
            self._cache["log_occ"] = np.log(occ)

    # -- shape -------------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return int(self.startprob.shape[0])

    @property
    def n_dims(self) -> int:
        return int(self.means.shape[1])

    @property
    def precision_factor(self) -> np.ndarray:
        """W, shape (N, D, D), with ``W[i]^T W[i] = inv(covars[i])`` (lower triangular inverse)."""
        return self._cache["W"]

    @property
    def log_norm(self) -> np.ndarray:
        """log of each state's Gaussian normalising constant, shape (N,)."""
        return self._cache["logc"]

    @property
    def log_transmat(self) -> np.ndarray:
        return self._cache["log_A"]

    @property
    def log_startprob(self) -> np.ndarray:
        return self._cache["log_pi"]

    @property
    def log_occupancy(self) -> np.ndarray:
        return self._cache["log_occ"]

    # -- evaluation --------------------------------------------------------------------------
    def log_emission(self, X: np.ndarray) -> np.ndarray:
        """log N(x_t; mu_i, Sigma_i), shape (T, N), for observations X (T, D)."""
        X = np.asarray(X, dtype=float)
        diff = X[:, None, :] - self.means[None, :, :]  # (T, N, D)
        z = np.einsum("nij,tnj->tni", self._cache["W"], diff)
        return self._cache["logc"][None, :] - 0.5 * np.einsum("tni,tni->tn", z, z)

    def loglik(self, X: np.ndarray, *, start: str = "startprob") -> float:
        """log P(X | lambda) by the Forward algorithm in log space (eq. 4).

        Parameters
        ----------
        X : ndarray, shape (T, D)
            Observations, ``D == n_dims``.
        start : {"startprob", "occupancy"}
            Initial state distribution: the model's ``pi`` (a whole movement, eq. 8) or the
            mean state occupancy (a window cut from inside the movement, eq. 10).
        """
        X = check_array(X, "X", ndim=2)
        if X.shape[1] != self.n_dims or len(X) == 0:
            raise InvalidInputError(f"X: expected shape (T>=1, {self.n_dims}), got {X.shape}")
        logb = self.log_emission(X)
        log_a = (self.log_startprob if start == "startprob" else self.log_occupancy) + logb[0]
        log_A = self.log_transmat
        for t in range(1, len(X)):
            m = log_a.max()
            # alpha_t(j) = b_j(x_t) sum_i alpha_{t-1}(i) a_ij, in log space with the max factored out
            with np.errstate(divide="ignore"):
                log_a = m + np.log(np.exp(log_a - m) @ np.exp(log_A)) + logb[t]
        m = log_a.max()
        return float(m + math.log(np.exp(log_a - m).sum()))

    def marginal(self, dims: Sequence[int] = (0, 1, 2)) -> "GaussianCHMM":
        """The CHMM of the observation components ``dims`` (exact Gaussian marginal)."""
        idx = np.asarray(dims, dtype=int)
        if idx.ndim != 1 or len(idx) == 0 or idx.min() < 0 or idx.max() >= self.n_dims:
            raise InvalidInputError(f"dims: expected indices in [0, {self.n_dims}), got {list(dims)}")
        return GaussianCHMM(self.startprob.copy(), self.transmat.copy(),
                            self.means[:, idx].copy(), self.covars[:, idx][:, :, idx].copy(),
                            self.occupancy.copy())

    def with_observation_noise(self, std: float, dims: int = 3) -> "GaussianCHMM":
        """The CHMM of observations disturbed by isotropic Gaussian noise of ``std`` on the
        first ``dims`` components: each state's covariance plus ``std**2`` on those components
        (the convolution of every emission with the noise; ``std=0`` returns ``self``)."""
        s = float(std)
        if not (s >= 0.0 and math.isfinite(s)):
            raise InvalidInputError(f"std: expected a finite value >= 0, got {std!r}")
        if s == 0.0:
            return self
        if not 0 < int(dims) <= self.n_dims:
            raise InvalidInputError(f"dims: expected 1..{self.n_dims}, got {dims!r}")
        add = np.zeros((self.n_dims, self.n_dims))
        add[np.arange(int(dims)), np.arange(int(dims))] = s * s
        return GaussianCHMM(self.startprob.copy(), self.transmat.copy(), self.means.copy(),
                            self.covars + add[None], self.occupancy.copy())

    # -- hmmlearn bridge ---------------------------------------------------------------------
    def to_hmmlearn(self, *, start: str = "startprob"):
        """An ``hmmlearn.hmm.GaussianHMM`` with the same parameters (full covariances)."""
        from hmmlearn.hmm import GaussianHMM

        m = GaussianHMM(n_components=self.n_states, covariance_type="full", init_params="")
        m.n_features = self.n_dims
        m.startprob_ = (self.startprob if start == "startprob" else self.occupancy).copy()
        m.transmat_ = self.transmat.copy()
        m.means_ = self.means.copy()
        m.covars_ = self.covars.copy()
        return m

    @classmethod
    def from_hmmlearn(cls, model, occupancy: np.ndarray | None = None) -> "GaussianCHMM":
        """Parameters of a fitted full-covariance ``hmmlearn`` GaussianHMM."""
        if getattr(model, "covariance_type", None) != "full":
            raise InvalidInputError("model: expected a GaussianHMM with covariance_type='full'")
        S = np.asarray(model.covars_, dtype=float)
        return cls(np.asarray(model.startprob_, float), np.asarray(model.transmat_, float),
                   np.asarray(model.means_, float), 0.5 * (S + np.swapaxes(S, 1, 2)), occupancy)

    # -- storage -----------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """Parameter arrays by name (for the task library's NPZ)."""
        return {"startprob": np.array(self.startprob), "transmat": np.array(self.transmat),
                "means": np.array(self.means), "covars": np.array(self.covars),
                "occupancy": np.array(self.occupancy)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "GaussianCHMM":
        return cls(arrays["startprob"], arrays["transmat"], arrays["means"], arrays["covars"],
                   arrays["occupancy"])


def left_right_init(sequences: Sequence[np.ndarray], n_states: int = 3,
                    reg_covar: float = 1e-8) -> GaussianCHMM:
    """Left-to-right initial model: sequence chunks of equal pseudo-time give the states.

    Each primitive movement is "a short line or arc", so its states follow each other in time:
    state ``i`` starts from the mean and covariance of the ``i``-th equal share of every
    sequence, the transition matrix only allows staying or stepping to the next state (with the
    expected stay of ``L / N`` samples), and the chain starts in the first state.
    """
    if n_states < 1:
        raise InvalidInputError(f"n_states: must be >= 1, got {n_states}")
    seqs = [check_array(s, f"sequences[{i}]", ndim=2) for i, s in enumerate(sequences)]
    if not seqs:
        raise InvalidInputError("sequences: need at least one training sequence")
    d = seqs[0].shape[1]
    chunks: list[list[np.ndarray]] = [[] for _ in range(n_states)]
    for i, s in enumerate(seqs):
        if s.shape[1] != d or len(s) < n_states:
            raise InvalidInputError(f"sequences[{i}]: expected shape (>= {n_states}, {d}), got {s.shape}")
        for k, part in enumerate(np.array_split(s, n_states)):
            chunks[k].append(part)
    means = np.empty((n_states, d))
    covars = np.empty((n_states, d, d))
    for k in range(n_states):
        x = np.concatenate(chunks[k])
        means[k] = x.mean(axis=0)
        c = np.cov(x, rowvar=False, bias=True).reshape(d, d) if len(x) > 1 else np.zeros((d, d))
        covars[k] = c + reg_covar * np.eye(d)
    mean_len = float(np.mean([len(s) for s in seqs]))
    stay = min(max(1.0 - n_states / mean_len, 0.05), 0.99)
    A = np.zeros((n_states, n_states))
    for k in range(n_states - 1):
        A[k, k], A[k, k + 1] = stay, 1.0 - stay
    A[-1, -1] = 1.0
    pi = np.zeros(n_states)
    pi[0] = 1.0
    return GaussianCHMM(pi, A, means, covars)


@dataclass(frozen=True)
class FitInfo:
    """What Baum-Welch did: iterations, final total log-likelihood, converged flag, history."""

    n_iter: int
    loglik: float
    converged: bool
    history: tuple[float, ...]


def fit_chmm(sequences: Sequence[np.ndarray], n_states: int = 3, *, init: GaussianCHMM | None = None,
             n_iter: int = 100, tol: float = 1e-4, min_covar: float = 1e-8,
             require_convergence: bool = False) -> tuple[GaussianCHMM, FitInfo]:
    """Baum-Welch training (eq. 2) of one primitive movement from several demonstrations.

    Parameters
    ----------
    sequences : sequence of ndarray, each (L_j, D)
        Resampled observations (position + pseudo-time) of each demonstration.
    n_states : int
        States per primitive movement (the paper's three).
    init : GaussianCHMM, optional
        Initial parameters (default: :func:`left_right_init`). Zero transitions stay zero under
        Baum-Welch, so the left-to-right topology is kept.
    n_iter, tol : int, float
        hmmlearn's iteration limit and log-likelihood gain threshold.
    min_covar : float
        Covariance prior ``min_covar * I`` of each M step [m^2] (hmmlearn's defaults, 1e-3 and
        1e-2, would mean centimetres of spread on millimetre-scale movements).
    require_convergence : bool
        Raise :class:`NotConvergedError` when the iteration limit is hit first.

    Returns
    -------
    (GaussianCHMM, FitInfo)
    """
    from hmmlearn.hmm import GaussianHMM

    seqs = [check_array(s, f"sequences[{i}]", ndim=2) for i, s in enumerate(sequences)]
    model0 = init if init is not None else left_right_init(seqs, n_states)
    X = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    # hmmlearn's default covariance prior (1e-2 added to every entry of the scatter matrix)
    # would swamp millimetre-scale data; a prior of min_covar * I keeps the M step a
    # maximum-likelihood one up to a floor of min_covar / (state occupancy).
    prior = np.broadcast_to(min_covar * np.eye(model0.n_dims), (model0.n_states, model0.n_dims, model0.n_dims)).copy()
    hmm = GaussianHMM(n_components=model0.n_states, covariance_type="full", n_iter=n_iter,
                      tol=tol, min_covar=min_covar, covars_prior=prior, covars_weight=1,
                      init_params="", params="stmc", implementation="log")
    hmm.n_features = model0.n_dims
    hmm.startprob_ = model0.startprob.copy()
    hmm.transmat_ = model0.transmat.copy()
    hmm.means_ = model0.means.copy()
    hmm.covars_ = model0.covars.copy()
    # The matrices are 4 x 4: a multi-threaded BLAS only adds thread start-up and contention
    # (measured 10-100x slower on a loaded 2-core machine), so Baum-Welch runs single-threaded.
    from threadpoolctl import threadpool_limits

    # hmmlearn logs "Model is not converging" for decreases at round-off level (1e-6 relative);
    # the history is returned in FitInfo instead.
    hlog = logging.getLogger("hmmlearn.base")
    level = hlog.level
    hlog.setLevel(logging.ERROR)
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            hmm.fit(X, lengths)
            post = hmm.predict_proba(X, lengths)
            total = float(hmm.score(X, lengths))
    finally:
        hlog.setLevel(level)
    mon = hmm.monitor_
    if require_convergence and not mon.converged:
        raise NotConvergedError(f"Baum-Welch: not converged after {n_iter} iterations "
                                f"(last gain {np.diff(list(mon.history))[-1:]})")
    occ = post.mean(axis=0)
    occ = occ / occ.sum()
    hist = tuple(float(v) for v in mon.history)
    model = GaussianCHMM.from_hmmlearn(hmm, occupancy=occ)
    _log.debug("Baum-Welch: %d iterations, loglik %.6g", mon.iter, hist[-1] if hist else float("nan"))
    return model, FitInfo(int(mon.iter), total, bool(mon.converged), hist)
