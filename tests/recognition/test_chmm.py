"""CHMM evaluation and training against hmmlearn and closed forms."""

from __future__ import annotations

import itertools
import logging

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from skilltransfer.errors import InvalidInputError
from skilltransfer.recognition import GaussianCHMM, ModelBank, fit_chmm, left_right_init, with_pseudo_time

hmm = pytest.importorskip("hmmlearn.hmm")
logging.getLogger("hmmlearn").setLevel(logging.ERROR)


def random_model(rng, n=3, d=4, scale=0.01):
    A = rng.uniform(0.1, 1, (n, n))
    A /= A.sum(axis=1, keepdims=True)
    pi = rng.uniform(0.1, 1, n)
    pi /= pi.sum()
    mu = rng.normal(0, scale, (n, d))
    B = rng.normal(0, scale, (n, d, d))
    S = B @ np.swapaxes(B, 1, 2) + (0.2 * scale) ** 2 * np.eye(d)
    return GaussianCHMM(pi, A, mu, S)


@pytest.mark.parametrize("seed", range(4))
def test_loglik_matches_hmmlearn_within_1e_9(seed):
    rng = np.random.default_rng(seed)
    m = random_model(rng)
    X = rng.normal(0, 0.01, (60, 4))
    ours = m.loglik(X)
    ref = m.to_hmmlearn().score(X)
    assert abs(ours - ref) <= 1e-9 * max(1.0, abs(ref))


def test_loglik_matches_sum_over_all_state_paths():
    # Independent closed form: P(X) = sum over every state path of pi A... prod N(x_t).
    rng = np.random.default_rng(3)
    m = random_model(rng, n=3, d=3)
    X = rng.normal(0, 0.01, (4, 3))
    b = np.array([[multivariate_normal(m.means[i], m.covars[i]).pdf(x) for i in range(3)] for x in X])
    total = 0.0
    for path in itertools.product(range(3), repeat=len(X)):
        p = m.startprob[path[0]] * b[0, path[0]]
        for t in range(1, len(X)):
            p *= m.transmat[path[t - 1], path[t]] * b[t, path[t]]
        total += p
    assert m.loglik(X) == pytest.approx(np.log(total), rel=1e-12)


def test_marginal_is_hmmlearn_on_the_sliced_data():
    rng = np.random.default_rng(5)
    m = random_model(rng)
    X = rng.normal(0, 0.01, (30, 4))
    ref = hmm.GaussianHMM(3, covariance_type="full", init_params="")
    ref.n_features = 3
    ref.startprob_, ref.transmat_ = m.startprob, m.transmat
    ref.means_, ref.covars_ = m.means[:, :3], m.covars[:, :3, :3]
    assert m.marginal((0, 1, 2)).loglik(X[:, :3]) == pytest.approx(ref.score(X[:, :3]), abs=1e-9)


def test_windowed_bank_matches_hmmlearn_on_the_same_windows():
    rng = np.random.default_rng(11)
    models = [random_model(rng, d=3) for _ in range(4)]
    models = [GaussianCHMM(m.startprob, m.transmat, m.means, m.covars,
                           occupancy=rng.dirichlet(np.ones(3))) for m in models]
    bank = ModelBank(models)
    pts = rng.normal(0, 0.01, (12, 3))
    got = bank.score_windows(pts, window=2)
    for k, m in enumerate(models):
        ref = m.to_hmmlearn(start="occupancy")
        for i in range(len(pts) - 1):
            assert got[i, k] == pytest.approx(ref.score(pts[i:i + 2]), abs=1e-9)


def demo_sequences(rng, n=6):
    seqs = []
    for _ in range(n):
        s = np.linspace(0, 1, 20)
        p = np.column_stack([0.05 * s, 0.02 * np.sin(np.pi * s), 0.1 + 0.0 * s])
        seqs.append(with_pseudo_time(p + rng.normal(0, 0.0008, p.shape)))
    return seqs


def test_training_from_the_same_init_converges_to_hmmlearns_likelihood():
    rng = np.random.default_rng(2)
    seqs = demo_sequences(rng)
    init = left_right_init(seqs, 3)
    model, info = fit_chmm(seqs, 3, init=init, n_iter=200, tol=1e-8)
    ref = hmm.GaussianHMM(3, covariance_type="full", n_iter=200, tol=1e-8, min_covar=1e-8,
                          covars_prior=np.tile(1e-8 * np.eye(4), (3, 1, 1)), init_params="",
                          params="stmc")
    ref.n_features = 4
    ref.startprob_, ref.transmat_ = init.startprob.copy(), init.transmat.copy()
    ref.means_, ref.covars_ = init.means.copy(), init.covars.copy()
    X = np.concatenate(seqs)
    ref.fit(X, [len(s) for s in seqs])
    ll_ref = ref.score(X, [len(s) for s in seqs])
    assert info.loglik == pytest.approx(ll_ref, rel=1e-6)
    # Our own Forward agrees with the total over the training sequences.
    assert sum(model.loglik(s) for s in seqs) == pytest.approx(info.loglik, rel=1e-9)
    # Baum-Welch never decreases the likelihood; the left-to-right zeros survive.
    assert np.all(np.diff(info.history) >= -1e-6 * abs(info.history[-1]))
    assert model.transmat[1, 0] == 0.0 and model.transmat[2, 0] == 0.0 and model.startprob[0] == 1.0


def test_invalid_parameters_are_named():
    with pytest.raises(InvalidInputError, match="transmat"):
        GaussianCHMM(np.ones(2) / 2, np.ones((2, 2)), np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1)))
    with pytest.raises(InvalidInputError, match="positive definite"):
        GaussianCHMM(np.ones(2) / 2, np.eye(2), np.zeros((2, 3)), np.zeros((2, 3, 3)))


def test_observation_noise_is_the_convolution_of_every_emission():
    # Independent check by Monte Carlo: the density of x = y + e, y ~ N(mu, S), e ~ N(0, s^2 I),
    # is E_y[N(x | y, s^2 I)]; a one-state model has no path sum to hide behind.
    rng = np.random.default_rng(5)
    m = random_model(rng, n=1, d=4, scale=0.004)
    s = 0.003
    noisy = m.marginal((0, 1, 2)).with_observation_noise(s)
    x = m.means[0, :3] + rng.normal(0, 0.004, 3)
    y = rng.multivariate_normal(m.means[0, :3], m.covars[0, :3, :3], size=400_000)
    mc = multivariate_normal(np.zeros(3), s * s * np.eye(3)).pdf(y - x).mean()
    assert noisy.loglik(x[None]) == pytest.approx(np.log(mc), abs=0.01)
    assert noisy.loglik(x[None]) < m.marginal((0, 1, 2)).loglik(m.means[:1, :3])  # flatter peak
    # Only the first ``dims`` components get the noise; zero noise is the model itself.
    full = m.with_observation_noise(s, dims=3)
    np.testing.assert_array_equal(full.covars[0, 3], m.covars[0, 3])
    np.testing.assert_allclose(np.diag(full.covars[0])[:3] - np.diag(m.covars[0])[:3], s * s)
    assert m.with_observation_noise(0.0) is m
    with pytest.raises(InvalidInputError, match="std"):
        m.with_observation_noise(-1e-3)
