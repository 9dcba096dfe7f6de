"""GMR over the pseudo-time against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.recognition import GaussianCHMM, gmr


def test_single_state_is_the_conditional_gaussian():
    rng = np.random.default_rng(4)
    B = rng.normal(0, 1, (4, 4))
    S = B @ B.T + 0.1 * np.eye(4)
    mu = rng.normal(0, 1, 4)
    m = GaussianCHMM(np.ones(1), np.ones((1, 1)), mu[None], S[None])
    t = np.linspace(0, 1, 5)
    mean, cov = gmr(m, t)
    expect = mu[:3] + np.outer(t - mu[3], S[:3, 3] / S[3, 3])
    np.testing.assert_allclose(mean, expect, atol=1e-12)
    np.testing.assert_allclose(cov[2], S[:3, :3] - np.outer(S[:3, 3], S[3, :3]) / S[3, 3], atol=1e-12)


def test_separated_states_give_their_means_at_their_times():
    mu = np.array([[0.0, 0, 0, 0.1], [0.01, 0.02, 0, 0.5], [0.03, 0, 0.01, 0.9]])
    S = np.tile(np.diag([1e-6, 1e-6, 1e-6, 1e-4]), (3, 1, 1))
    m = GaussianCHMM(np.array([1.0, 0, 0]), np.eye(3), mu, S)
    mean, cov = gmr(m, mu[:, 3])
    np.testing.assert_allclose(mean, mu[:, :3], atol=1e-9)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
