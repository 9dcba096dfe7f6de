"""Change Point Test, conditioning points, and the segmenter plugins."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer import ArmRecording
from skilltransfer.primitives import change_point_test, conditioning_points, insert_intermediate
from skilltransfer.primitives._segmentation import nearest_border_point, resample_arclength


def _square_path(rng, noise=0.0005):
    corners = np.array([[0, 0], [0.1, 0], [0.1, 0.08], [0.0, 0.08], [0.0, 0.02]])
    P, _, _ = resample_arclength(corners, 0.001)
    return P + noise * rng.standard_normal(P.shape), corners


def test_cpt_finds_the_corners_and_nothing_on_straight_pieces(rng):
    P, corners = _square_path(rng)
    res = change_point_test(P, q=8, alpha=0.01, seed=1)
    found = P[res["indices"]]
    assert len(found) == 3
    for c in corners[1:4]:
        assert np.min(np.linalg.norm(found - c, axis=1)) < 0.006
    line = np.stack([np.linspace(0, 0.2, 300), np.zeros(300)], 1) + 0.0005 * rng.standard_normal((300, 2))
    assert len(change_point_test(line, seed=2)["indices"]) == 0


def test_permutation_p_values_are_uniform_under_the_null(rng):
    """On an isotropic random walk every point is exchangeable: P(p <= alpha) ~ alpha."""
    steps = rng.standard_normal((2000, 2))
    walk = np.cumsum(steps, axis=0)
    res = change_point_test(walk, q=5, alpha=0.05, n_permutations=99, spacing=None, seed=3)
    p = res["p_value"][5:-5]
    assert abs(np.mean(p <= 0.1) - 0.1) < 0.04


def test_intermediate_and_corner_points():
    pts, ins = insert_intermediate(np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.03]]), 0.04)
    assert ins.tolist() == [False, True, True, False, False]
    assert np.allclose(pts[1], [0.1 / 3, 0.0])
    lo, hi = np.array([-0.08, -0.08]), np.array([0.08, 0.08])
    assert np.allclose(nearest_border_point(np.array([0.05, 0.01]), lo, hi), [0.08, 0.01])
    t = np.linspace(0, 5, 251)
    xy = np.stack([np.linspace(-0.06, 0.06, 251), np.zeros(251)], 1)
    cps = conditioning_points(xy, t, np.array([], int), 0.05, lo, hi)
    assert cps.kind[0] == "corner_start" and cps.kind[-1] == "corner_end"
    assert np.allclose(cps.xy[0], [-0.08, 0.0]) and np.allclose(cps.xy[-1], [0.08, 0.0])
    assert np.all(np.diff(cps.time) > 0)
    assert np.max(np.linalg.norm(np.diff(cps.xy[1:-1], axis=0), axis=1)) <= 0.05 + 1e-12
    assert np.allclose(cps.velocity[1:-1], [0.024, 0.0], atol=1e-9)


@pytest.mark.parametrize("name", ["change_point", "ruptures_pelt", "ruptures_binseg"])
def test_segmenter_plugins_cut_the_square_at_its_corners(rng, name):
    from skilltransfer.plugins import get

    P, corners = _square_path(rng)
    t = np.arange(len(P)) * 0.02
    arm = ArmRecording(time=t, position=np.hstack([P, np.zeros((len(P), 1))]))
    seg = get("segmenters", name)()
    segments = seg.segment(arm)
    assert len(segments) == 4
    inner = np.array([P[s.start] for s in segments[1:]])
    for c in corners[1:4]:
        assert np.min(np.linalg.norm(inner - c, axis=1)) < 0.008
    assert segments[0].start == 0 and segments[-1].stop == len(P)


def test_change_point_segmenter_h_max(rng):
    from skilltransfer.plugins import get

    P, _ = _square_path(rng)
    arm = ArmRecording(time=np.arange(len(P)) * 0.02, position=P)
    segs = get("segmenters", "change_point")(h_max_m=0.03).segment(arm)
    assert all(s.info["length_m"] <= 0.03 + 0.003 for s in segs)
    assert any(s.info["start_kind"] == "intermediate" for s in segs)
