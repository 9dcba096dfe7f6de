"""Clearance fast path against python-fcl and against brute-force geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from skilltransfer.errors import InvalidInputError
from skilltransfer.sim import (
    TROCAR_POINTS, WORKSPACE_BOX, ClearanceChecker, ClearanceMonitor, ForbiddenZone, default_zones,
)

ARMS = ("left", "right", "assistant", "endoscope")


def _ellipsoid_point_distance(p, c, e):
    """Brute force: minimise |p - surface(u, v)| from several starts (independent of the C++)."""
    def f(uv):
        s = np.array([np.cos(uv[0]) * np.cos(uv[1]), np.sin(uv[0]) * np.cos(uv[1]), np.sin(uv[1])])
        return np.linalg.norm(p - (c + e * s))
    starts = [(u, v) for u in np.linspace(0, 2 * np.pi, 4, endpoint=False) for v in (-0.8, 0.8)]
    d = min(minimize(f, s0, method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-15}).fun
            for s0 in starts)
    inside = np.sum(((p - c) / e) ** 2) < 1
    return -d if inside else d


def _random_ticks(n, seed=7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        tips = rng.uniform(WORKSPACE_BOX[0], WORKSPACE_BOX[1], size=(4, 3))
        dirs = tips - np.array([TROCAR_POINTS[a] for a in ARMS])
        yield tips, dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def test_point_distance_to_ellipsoid_matches_brute_force_inside_and_out():
    c, e = np.array([0.0, 0.0, 0.04]), np.array([0.06, 0.05, 0.04])
    chk = ClearanceChecker([ForbiddenZone("organ", "ellipsoid", c, e)._core])
    rng = np.random.default_rng(7)
    for _ in range(12):
        p = c + rng.uniform(-0.1, 0.1, size=3)
        d, n = chk.point_distance(0, p)
        assert d == pytest.approx(_ellipsoid_point_distance(p, c, e), abs=1e-8)
        assert np.linalg.norm(n) == pytest.approx(1.0)
        # Moving along the normal changes the distance at unit rate.
        d2, _ = chk.point_distance(0, p + 1e-6 * n)
        assert (d2 - d) / 1e-6 == pytest.approx(1.0, abs=1e-4)


def test_segment_distance_to_ellipsoid_matches_brute_force():
    c, e = np.array([0.0, 0.0, 0.04]), np.array([0.06, 0.05, 0.04])
    chk = ClearanceChecker([ForbiddenZone("organ", "ellipsoid", c, e)._core])
    for tips, dirs in _random_ticks(1):
        for tip, d in zip(tips, dirs):
            a, b = tip - 0.4 * d, tip
            got, t = chk.segment_distance(0, a, b)
            ref = minimize_scalar(lambda s: _ellipsoid_point_distance(a + s * (b - a), c, e),
                                  bounds=(0, 1), method="bounded", options={"xatol": 1e-10})
            assert got == pytest.approx(min(ref.fun, _ellipsoid_point_distance(b, c, e)), abs=1e-8)


@pytest.mark.parametrize("shape,size", [("sphere", (0.03, 0, 0)), ("box", (0.04, 0.03, 0.02)),
                                        ("capsule", (0.03, 0.01, 0)), ("ellipsoid", (0.05, 0.03, 0.02))])
def test_segment_distance_matches_dense_sampling(shape, size):
    rng = np.random.default_rng(11)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    z = ForbiddenZone("z", shape, (0.0, 0.0, 0.05), size, R_world_zone=R)
    chk = ClearanceChecker([z._core])
    for _ in range(20):
        a, b = rng.uniform(-0.12, 0.12, size=(2, 3)) + [0, 0, 0.05]
        got, _ = chk.segment_distance(0, a, b)
        s = np.linspace(0, 1, 4001)
        dense = min(chk.point_distance(0, a + si * (b - a))[0] for si in s[::40])
        assert got <= dense + 1e-12
        # Refine the dense minimum locally; the search must match it.
        i = int(np.argmin([chk.point_distance(0, a + si * (b - a))[0] for si in s]))
        fine = min(chk.point_distance(0, a + si * (b - a))[0]
                   for si in np.linspace(s[max(i - 1, 0)], s[min(i + 1, 4000)], 2001))
        # The box distance has kinks; the sampling step is ~5e-8 m.
        assert fine - 1e-7 <= got <= fine + 1e-12


def test_fast_path_agrees_with_python_fcl():
    zones = default_zones(extra=[ForbiddenZone("flap", "sphere", (0.0, 0.03, 0.11), (0.015, 0, 0))])
    fast, ref = ClearanceMonitor(zones), ClearanceMonitor(zones, backend="fcl_pairwise")
    worst_zone = worst_pair = 0.0
    for tips, dirs in _random_ticks(40):
        a, b = fast(tips, dirs), ref(tips, dirs)
        worst_zone = max(worst_zone, np.abs(a.zone - b.zone).max())
        off = ~np.eye(4, dtype=bool)
        worst_pair = max(worst_pair, np.abs(a.pair[off] - b.pair[off]).max())
    # FCL's GJK stops at ~1e-4 m for ellipsoids/boxes; capsule pairs are closed form in both.
    assert worst_zone < 5e-4
    assert worst_pair < 1e-5


def test_penetration_is_negative_in_both_backends():
    zones = default_zones()
    tips = np.array([[0.0, 0.0, 0.07]])  # 1 cm inside the organ top
    dirs = np.array([[0.0, 0.0, -1.0]])
    for backend in ("fast", "fcl", "fcl_pairwise"):
        c = ClearanceMonitor(zones, backend=backend)(tips, dirs)
        assert c.zone[0, 0] == pytest.approx(-0.01 - 0.0015, abs=5e-4)


def test_zone_validation():
    with pytest.raises(InvalidInputError, match="shape"):
        ForbiddenZone("x", "torus", (0, 0, 0), (1, 1, 1))
    with pytest.raises(InvalidInputError):
        ForbiddenZone("x", "sphere", (0, 0, 0), (-1, 0, 0))
    with pytest.raises(InvalidInputError, match="unique"):
        default_zones(extra=[ForbiddenZone("organ", "sphere", (0, 0, 0), (0.01, 0, 0))])
