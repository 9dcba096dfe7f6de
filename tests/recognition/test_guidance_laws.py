"""covariance_scaled and velocity guidance laws: closed forms, saturation, per-set caching."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.plugins import SetpointSet, get_registry


def law(name, **kw):
    return get_registry().create("guidance", name, **kw)


def line_set(cov=None):
    x = np.linspace(0, 0.05, 51)
    p = np.column_stack([x, np.zeros_like(x), np.full_like(x, 0.1)])
    v = np.tile([0.02, 0.0, 0.0], (51, 1))
    return SetpointSet(p, v, cov)


def test_covariance_scaled_without_spread_is_proportional():
    sp = line_set(np.zeros((51, 3, 3)))
    a = law("covariance_scaled", stiffness_n_m=200.0, max_force_n=10.0)
    b = law("proportional", stiffness_n_m=200.0, max_force_n=10.0)
    x = np.array([0.0203, 0.004, 0.097])
    np.testing.assert_allclose(a.tick(0.0, x, np.zeros(3), sp), b.tick(0.0, x, np.zeros(3), sp), atol=1e-12)


def test_covariance_scaled_yields_along_the_spread():
    # Closed form: gain K s^2 / (sigma_k^2 + s^2) per principal axis.
    cov = np.tile(np.diag([0.0, 0.003 ** 2, 0.0]), (51, 1, 1))
    a = law("covariance_scaled", stiffness_n_m=200.0, sigma_ref_m=0.002, max_force_n=10.0)
    f = a.tick(0.0, np.array([0.02, -0.004, 0.102]), np.zeros(3), line_set(cov))
    np.testing.assert_allclose(f, [0.0, 200 * 0.004 * 4 / 13, -200 * 0.002], atol=1e-12)


def test_velocity_law_closed_forms():
    v = law("velocity", damping_n_s_m=10.0, convergence_1_s=20.0, max_force_n=10.0)
    sp = line_set()
    # On the path, moving along it: no force.
    np.testing.assert_allclose(v.tick(0.0, np.array([0.02, 0.0, 0.1]), np.array([0.03, 0, 0]), sp), 0.0, atol=1e-12)
    # At rest 3 mm beside the path: B k_c (s* - x).
    np.testing.assert_allclose(v.tick(0.0, np.array([0.02, 0.003, 0.1]), np.zeros(3), sp),
                               [0.0, -10.0 * 20.0 * 0.003, 0.0], atol=1e-12)
    # Moving sideways is damped.
    f = v.tick(0.0, np.array([0.02, 0.0, 0.1]), np.array([0.0, 0.05, 0.0]), sp)
    assert f[1] < 0 and abs(f[0] - 10.0 * 0.05) < 1e-12


@pytest.mark.parametrize("name", ["covariance_scaled", "velocity", "proportional"])
def test_force_never_exceeds_the_device_maximum(name):
    rng = np.random.default_rng(7)
    g = law(name, max_force_n=2.0)
    sp = line_set(np.tile(np.eye(3) * 1e-6, (51, 1, 1)))
    g.reset(sp)
    for _ in range(200):
        x = rng.normal(0, 0.05, 3)
        f = g.tick(0.0, x, rng.normal(0, 0.5, 3), sp)
        assert np.linalg.norm(f) <= 2.0 + 1e-12
