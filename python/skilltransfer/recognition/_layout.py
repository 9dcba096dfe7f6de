"""Layout evidence: where the two instruments work relative to each other, so far in the trial.

Not in the paper. On real recordings (JIGSAWS) the CHMMs' per-movement evidence tells the
task of a whole trial (43/44) but not early: the first knot-tying movements look like the other
tasks' (docs/guidance.md, "Online identification"). What the movements' shapes miss is the
instruments' layout: in knot tying the tools work close together and level, in suturing and
needle passing apart, across the wound or the rings. The feature is the running mean and
standard deviation of the left-minus-right tool vector (6 values) over the samples seen so
far -- causal, independent of where the set-up puts the work, and available at every tick.

Per task, the library stores the features' sufficient statistics (count, mean, scatter) over
prefixes of its demonstrations (:data:`SAMPLE_TIMES_S`); at recognition time the tasks present
form a linear discriminant (pooled covariance, equal priors: the tasks' shares of the training
trials are not their shares in use), and its log-posterior, weighted, joins the summed CHMM
evidence. Written out (not ``sklearn``'s LDA, which the tests compare it with) because the
statistics are stored per task, in the library's JSON + NPZ, and combined for whichever tasks
a library holds; tasks are added to a library one at a time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..demonstration import Demonstration
from ..errors import InvalidInputError

__all__ = ["SAMPLE_TIMES_S", "LayoutStats", "RunningLayout", "layout_arms", "layout_feature",
           "layout_log_posterior", "layout_stats", "library_layout"]

#: Prefix lengths of each demonstration that train the discriminant [s]: the layout must be
#: told from the first seconds of a trial (the shortest JIGSAWS trial lasts 30.6 s).
SAMPLE_TIMES_S: tuple[float, ...] = (4.0, 8.0, 12.0, 16.0, 20.0, 30.0)
N_FEATURES = 6


@dataclass(frozen=True, eq=False)
class LayoutStats:
    """One task's layout features: ``n`` samples, their ``mean`` (6,) and ``scatter`` (6, 6)
    (the sum of outer products of the deviations from the mean)."""

    arms: tuple[str, str]
    n: int
    mean: np.ndarray
    scatter: np.ndarray

    def __post_init__(self) -> None:
        m = np.asarray(self.mean, float)
        s = np.asarray(self.scatter, float)
        if m.shape != (N_FEATURES,) or s.shape != (N_FEATURES, N_FEATURES) or not np.all(np.isfinite(s)):
            raise InvalidInputError(f"layout: expected mean (6,) and scatter (6, 6), got {m.shape}, {s.shape}")
        if int(self.n) < 1:
            raise InvalidInputError(f"layout: needs at least one sample, got n = {self.n}")
        object.__setattr__(self, "mean", m)
        object.__setattr__(self, "scatter", s)
        object.__setattr__(self, "arms", (str(self.arms[0]), str(self.arms[1])))

    def arrays(self) -> dict:
        return {"arms": list(self.arms), "n": int(self.n), "mean": self.mean, "scatter": self.scatter}

    @classmethod
    def from_arrays(cls, d: Mapping) -> "LayoutStats":
        return cls(tuple(d["arms"]), int(d["n"]), np.asarray(d["mean"], float), np.asarray(d["scatter"], float))


def layout_arms(arms: Sequence[str]) -> tuple[str, str] | None:
    """The (left, right) instrument pair among ``arms``: names containing ``left`` / ``right``
    that differ only there (``left``/``right``, ``psm_left``/``psm_right``), first pair found."""
    names = list(arms)
    for a in names:
        if "left" in a and a.replace("left", "right") in names:
            return a, a.replace("left", "right")
    return None


def library_layout(library) -> tuple[dict[str, LayoutStats], tuple[str, str]] | None:
    """The layout statistics per task and their instrument pair, if every task of ``library``
    has them for the same pair (else ``None``: the layout evidence is not used)."""
    stats = {t.name: t.layout for t in library}
    pairs = {s.arms if s is not None else None for s in stats.values()}
    if len(pairs) != 1 or None in pairs:
        return None
    return stats, next(iter(pairs))


def layout_feature(demo: Demonstration, arms: tuple[str, str], t_s: float) -> np.ndarray:
    """Mean and standard deviation of ``left - right`` over the samples at most ``t_s`` seconds
    into the recording (at least the first sample)."""
    left, right = demo[arms[0]], demo[arms[1]]
    if len(left.time) != len(right.time) or not np.allclose(left.time, right.time):
        raise InvalidInputError(f"layout: arms {arms[0]!r} and {arms[1]!r} are not sampled at the same times")
    k = max(int(np.searchsorted(left.time - left.time[0], t_s, side="right")), 1)
    d = np.asarray(left.position[:k], float) - np.asarray(right.position[:k], float)
    return np.concatenate([d.mean(axis=0), d.std(axis=0)])


def layout_stats(demos: Sequence[Demonstration], arms: tuple[str, str],
                 times_s: Sequence[float] = SAMPLE_TIMES_S) -> LayoutStats:
    """Sufficient statistics of the layout features of ``demos`` at the prefixes ``times_s``."""
    X = np.array([layout_feature(d, arms, t) for d in demos for t in times_s])
    if X.size == 0:
        raise InvalidInputError("layout: no demonstrations")
    mu = X.mean(axis=0)
    dev = X - mu
    return LayoutStats(arms, len(X), mu, dev.T @ dev)


def layout_log_posterior(stats: Mapping[str, LayoutStats], x: np.ndarray) -> dict[str, float]:
    """Log-posterior of each task given the layout feature ``x``: Gaussians with the tasks'
    means and their pooled covariance, equal priors (linear discriminant analysis; the same
    as ``LinearDiscriminantAnalysis(priors=equal).predict_log_proba``, tested)."""
    names = list(stats)
    n = sum(s.n for s in stats.values())
    if len(names) < 2 or n <= len(names):
        return dict.fromkeys(names, -math.log(max(len(names), 1)))
    # The maximum-likelihood pooled covariance, as scikit-learn's default ("svd") solver has it.
    cov = sum(s.scatter for s in stats.values()) / n
    # A tiny ridge keeps the solve defined if a feature never varied in training.
    cov = cov + 1e-12 * np.trace(cov) / N_FEATURES * np.eye(N_FEATURES)
    means = np.array([stats[k].mean for k in names])
    dev = np.asarray(x, float)[None, :] - means
    maha = np.einsum("ij,ij->i", dev, np.linalg.solve(cov, dev.T).T)
    logit = -0.5 * maha
    logit -= logit.max()
    lp = logit - math.log(float(np.exp(logit).sum()))
    return {k: float(v) for k, v in zip(names, lp)}


class RunningLayout:
    """The layout feature of a live stream: running sums of ``left - right``, O(1) per tick."""

    def __init__(self) -> None:
        self.n = 0
        self._s = np.zeros(3)
        self._s2 = np.zeros(3)

    def push(self, left: np.ndarray, right: np.ndarray) -> None:
        d = np.asarray(left, float) - np.asarray(right, float)
        self.n += 1
        self._s += d
        self._s2 += d * d

    def feature(self) -> np.ndarray:
        if self.n == 0:
            raise InvalidInputError("layout: no samples yet")
        m = self._s / self.n
        return np.concatenate([m, np.sqrt(np.maximum(self._s2 / self.n - m * m, 0.0))])
