"""The composition LP (eq. (3)) and the hand-over weights."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.primitives import compose_velocity, hand_over_weights


def test_lp_reproduces_desired_velocity_with_nonnegative_coefficients():
    G = np.array([[0.04, 0.002], [-0.05, 0.001], [0.001, 0.03], [-0.002, -0.035]])
    for g in ([0.02, 0.01], [-0.03, 0.02], [0.0, -0.05], [0.01, 0.0]):
        c = compose_velocity(G, np.array(g), 4.0)
        assert c.feasible
        assert np.all(c.coefficients >= 0)
        assert np.allclose(G.T @ c.coefficients, g, atol=1e-12)
        on = c.coefficients > 0
        assert np.allclose(c.durations_s[on], 4.0 / c.coefficients[on])
        assert np.all(np.isinf(c.durations_s[~on]))


def test_pure_direction_uses_one_primitive():
    G = np.array([[0.04, 0.0], [-0.04, 0.0], [0.0, 0.04], [0.0, -0.04]])
    c = compose_velocity(G, np.array([0.02, 0.0]), 4.0)
    assert np.allclose(c.coefficients, [0.5, 0, 0, 0])


def test_infeasible_point_is_reported():
    G = np.array([[0.04, 0.0], [0.0, 0.04]])  # only x+ and y+: the cone is one quadrant
    c = compose_velocity(G, np.array([-0.02, 0.01]), 4.0)
    assert not c.feasible
    assert c.artificial.sum() == pytest.approx(0.02, abs=1e-12)
    assert np.allclose(c.residual, [-0.02, 0.0], atol=1e-12)


def test_hand_over_weights_partition_of_unity():
    knots = np.array([0.0, 1.0, 2.5, 4.0])
    t = np.linspace(-0.5, 4.5, 201)
    W = hand_over_weights(t, knots)
    assert np.allclose(W.sum(axis=1), 1.0)
    for i, tk in enumerate(knots):
        assert np.allclose(hand_over_weights(np.array([tk]), knots)[0], np.eye(len(knots))[i])
    # Smooth hand-over: zero slope at the knots.
    h = 1e-6
    d = (hand_over_weights(knots[1:3] + h, knots) - hand_over_weights(knots[1:3] - h, knots)) / (2 * h)
    assert np.abs(d).max() < 1e-4
