"""Trajectory metrics against closed forms and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.metrics import distance_to_polyline, dtw_distance, rmse, swept_error_area
from skilltransfer.metrics._trajectory import _distance_to_polyline_numpy, total_turning


def _dtw_brute(a, b):
    n, m = len(a), len(b)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            D[i, j] = np.linalg.norm(a[i - 1] - b[j - 1]) + min(D[i - 1, j], D[i, j - 1], D[i - 1, j - 1])
    return D[n, m]


def test_dtw_matches_brute_force(rng):
    a, b = rng.normal(size=(23, 2)), rng.normal(size=(31, 2))
    assert dtw_distance(a, b) == pytest.approx(_dtw_brute(a, b), rel=1e-12)
    assert dtw_distance(a, a) == 0.0
    # A time-warped copy costs nothing: repeat samples.
    assert dtw_distance(a, np.repeat(a, 3, axis=0)) == pytest.approx(0.0)


def test_swept_area_of_parallel_offset_lines():
    x = np.column_stack([np.linspace(0, 2, 101), np.zeros(101)])
    y = x + [0.0, 0.25]
    assert swept_error_area(x, y) == pytest.approx(2 * 0.25)
    assert swept_error_area(x, x) == 0.0


def test_rmse_and_distance_to_polyline():
    a = np.zeros((4, 2))
    b = np.array([[3.0, 4.0]] * 4)
    assert rmse(a, b) == 5.0
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    d = distance_to_polyline(np.array([[0.5, 0.2], [2.0, 0.5], [-1.0, 0.0]]), poly)
    np.testing.assert_allclose(d, [0.2, 1.0, 1.0])


@pytest.mark.parametrize("dim, n_poly", [(2, 1), (2, 2), (2, 300), (3, 57)])
def test_distance_to_polyline_matches_numpy_reference(dim, n_poly):
    rng = np.random.default_rng(7)
    poly = np.cumsum(rng.normal(size=(n_poly, dim)), axis=0)
    if n_poly > 2:
        poly[5] = poly[4]  # a zero-length segment
    pts = rng.normal(scale=3.0, size=(400, dim))
    d = distance_to_polyline(pts, poly)
    np.testing.assert_allclose(d, _distance_to_polyline_numpy(pts, poly), rtol=1e-12, atol=1e-12)
    # Brute force: the minimum over densely sampled segment points is an upper bound that
    # comes within the sampling step.
    if n_poly >= 2:
        s = np.linspace(0, 1, 201)[:, None, None]
        dense = (poly[:-1][None] + s * (poly[1:] - poly[:-1])[None]).reshape(-1, dim)
        brute = np.array([np.min(np.linalg.norm(p - dense, axis=1)) for p in pts[:40]])
        step = np.max(np.linalg.norm(np.diff(poly, axis=0), axis=1)) / 200
        assert np.all(d[:40] <= brute + 1e-12) and np.all(brute - d[:40] <= step)


def test_distance_to_polyline_rejects_bad_input():
    with pytest.raises(ValueError, match="dimensions differ"):
        distance_to_polyline(np.zeros((3, 2)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        distance_to_polyline(np.array([[np.nan, 0.0]]), np.zeros((4, 2)))


def test_total_turning_of_a_circle_is_two_pi():
    t = np.linspace(0, 2 * np.pi, 400)
    c = np.column_stack([np.cos(t), np.sin(t)])
    assert total_turning(c, 0.01) == pytest.approx(2 * np.pi, abs=0.05)
    assert total_turning(c[::-1], 0.01) == pytest.approx(-2 * np.pi, abs=0.05)
