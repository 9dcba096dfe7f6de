"""Soft-arm PCC model: closed forms of constant-curvature arcs and the tendon formula."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.errors import InvalidInputError
from skilltransfer.kinematics import SoftArm, SoftArmGeometry


def test_straight_when_tendons_pull_equally():
    arm = SoftArm()
    assert np.allclose(arm.tip(np.full(6, 0.004)), [0.0, 0.0, -0.5], atol=1e-12)


def test_single_module_arc_closed_form():
    """Pull one tendon of module 1 only (module 2 has zero length): circular arc of angle theta."""
    g = SoftArmGeometry(module_length_m=(0.3, 1e-12), tendon_radius_m=(0.02, 0.02))
    arm = SoftArm(g)
    u = np.array([0.006, 0.0, 0.0, 0, 0, 0])
    theta = 2.0 / (3.0 * 0.02) * 0.006  # bending toward tendon 0 (+x)
    L = 0.3
    expected = np.array([L * (1 - np.cos(theta)) / theta, 0.0, -L * np.sin(theta) / theta])
    assert np.allclose(arm.tip(u), expected, atol=1e-12)
    # Backbone points lie on the circle of radius L / theta through the base.
    pts = arm.backbone(u, 30)[:31]
    centre = np.array([L / theta, 0.0, 0.0])
    assert np.allclose(np.linalg.norm(pts - centre, axis=1), L / theta, atol=1e-9)


def test_bending_formula_inverts_pulls_from_bending(rng):
    arm = SoftArm()
    beta = rng.normal(0, 0.3, (20, 2, 2))
    u = arm.pulls_from_bending(beta)
    assert np.all(u >= 0.002 - 1e-15)
    assert np.allclose(arm.bending(u), beta, atol=1e-12)


def test_tip_xy_driver_and_slack_bias():
    arm = SoftArm()
    xy = np.array([[0.08, 0.05], [-0.06, -0.08], [0.0, 0.0]])
    u = arm.pulls_for_tip_xy(xy)
    assert np.allclose(arm.tip(u)[:, :2], xy, atol=1e-9)
    loose = SoftArm(slack_m=[0.003, 0, 0, 0, 0, 0], bias_m=[0, 0, 0, 0, 0.001, 0])
    assert np.allclose(loose.effective_pull(np.full(6, 0.002)), [0, 0.002, 0.002, 0.002, 0.003, 0.002])
    assert np.linalg.norm(loose.tip(u) - arm.tip(u), axis=1).max() > 0.005  # loose cables matter


def test_bad_input_named():
    with pytest.raises(InvalidInputError, match="slack_m"):
        SoftArm(slack_m=[-1, 0, 0, 0, 0, 0])
    with pytest.raises(InvalidInputError, match="last axis 6"):
        SoftArm().tip(np.zeros(5))
