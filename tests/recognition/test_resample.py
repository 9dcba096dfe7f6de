"""Algorithm 1 (equidistant resampling): closed forms, and online == offline."""

from __future__ import annotations

import numpy as np
import pytest

from skilltransfer.errors import InvalidInputError
from skilltransfer.recognition import OnlineResampler, resample_equidistant, resample_to_count


def test_straight_line_gives_multiples_of_r():
    # Closed form: on a straight line the k-th point lies at k R from the start.
    p = np.column_stack([np.linspace(0, 0.1, 7) ** 1.5 / 0.1 ** 0.5, np.zeros(7), np.zeros(7)])
    q = resample_equidistant(p, 0.012)
    k = np.arange(len(q))
    np.testing.assert_allclose(q[:, 0], 0.012 * k, atol=1e-15)
    assert len(q) == int(0.1 // 0.012) + 1


def test_circle_points_are_chords_of_length_r_on_the_circle():
    # Closed form: points on a circle at chord R are spaced by the angle 2 asin(R / 2r).
    th = np.linspace(0, np.pi, 200)
    r = 0.03
    p = np.column_stack([r * np.cos(th), r * np.sin(th), np.full_like(th, 0.1)])
    q = resample_equidistant(p, 0.004)
    np.testing.assert_allclose(np.linalg.norm(np.diff(q, axis=0), axis=1), 0.004, rtol=1e-12)
    # Points lie on the polyline, which is within the sagitta of the circle.
    sag = r * (1 - np.cos(np.pi / 199 / 2))
    assert np.all(np.abs(np.linalg.norm(q[:, :2], axis=1) - r) <= sag + 1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_online_equals_offline_on_a_random_walk(seed):
    rng = np.random.default_rng(seed)
    # Mixed speeds: tiny steps (many samples per sphere) and big jumps (many points per step).
    steps = rng.normal(0, 1, (300, 3)) * rng.choice([0.0002, 0.003, 0.02], size=(300, 1))
    p = np.cumsum(steps, axis=0)
    off = resample_equidistant(p, 0.005)
    r = OnlineResampler(0.005)
    on = np.concatenate([r.push(x) for x in p])
    assert on.shape == off.shape
    np.testing.assert_array_equal(on, off)
    np.testing.assert_allclose(np.linalg.norm(np.diff(on, axis=0), axis=1), 0.005, rtol=1e-9)


def test_resample_to_count_gives_exact_count_and_equal_spacing():
    th = np.linspace(0, 2.5, 97)
    p = np.column_stack([np.cos(th), np.sin(th), th]) * 0.02
    q = resample_to_count(p, 20)
    assert q.shape == (20, 3)
    d = np.linalg.norm(np.diff(q, axis=0), axis=1)
    np.testing.assert_allclose(d, d[0], rtol=1e-9)


def test_resample_to_count_spans_the_whole_movement():
    # The paper's fixed-count resampling encodes the whole movement: the first point is its
    # start and the last its end (the old bisection stopped at the first spacing with the right
    # count, leaving out up to one spacing at the end).
    th = np.linspace(0, 2.5, 97)
    p = np.column_stack([np.cos(th), np.sin(th), th]) * 0.02
    for n in (5, 13, 20, 40):
        q = resample_to_count(p, n)
        d = np.linalg.norm(np.diff(q, axis=0), axis=1)
        assert q.shape == (n, 3)
        np.testing.assert_allclose(d, d[0], rtol=1e-9)
        np.testing.assert_array_equal(q[0], p[0])
        assert np.linalg.norm(q[-1] - p[-1]) <= 1e-4 * d[0]
    # A straight line sampled evenly: the n points are the closed form start + k L/(n-1).
    line = np.linspace([0.0, 0.0, 0.0], [0.03, 0.04, 0.0], 51)
    np.testing.assert_allclose(resample_to_count(line, 11), np.linspace(line[0], line[-1], 11),
                               atol=1e-4 * 0.005)


def test_resample_to_count_holds_paths_that_double_back():
    # A zig-zag whose chords are far shorter than its arcs: the initial bracket span / (4 n)
    # gives too few points and must be lowered.
    x = np.tile([0.0, 0.01], 100)
    p = np.column_stack([x, np.linspace(0.0, 0.02, 200), np.zeros(200)])
    q = resample_to_count(p, 20)
    d = np.linalg.norm(np.diff(q, axis=0), axis=1)
    assert q.shape == (20, 3)
    np.testing.assert_allclose(d, d[0], rtol=1e-9)


def test_bad_input_names_the_field():
    with pytest.raises(InvalidInputError, match="radius_m"):
        resample_equidistant(np.zeros((3, 3)), 0.0)
    with pytest.raises(InvalidInputError, match="position"):
        OnlineResampler(0.01).push([0.0, np.nan, 0.0])
    with pytest.raises(InvalidInputError, match="does not move"):
        resample_to_count(np.zeros((5, 3)), 4)
