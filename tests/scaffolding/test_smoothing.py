"""Event-aware spline smoothing (Fig. 6): tremor goes, significant edges stay."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, filtfilt
from skilltransfer import ArmRecording, Demonstration
from skilltransfer.scaffolding import (
    SmoothingConfig,
    detect_arm_events,
    smooth_arm,
    smooth_demonstration,
    smoothing_knots,
)

RATE = 50.0
T_EDGE = 2.0


def pickup_edge():
    """Reach out 20 mm to the thread and back (a sharp peak at t=2 s, slow at the tip as the
    steering law predicts) plus a drift, with 10 Hz tremor of 0.3 mm on every axis."""
    t = np.arange(0, 4, 1 / RATE)
    u = np.abs(t - T_EDGE) / 0.15
    clean = np.column_stack([-0.02 * np.exp(-u**1.2), 0.01 * t, 0.002 * np.sin(t)])
    phase = np.array([1.0, 2.0, 3.0])
    noisy = clean + 3e-4 * np.sin(2 * np.pi * 10 * t[:, None] + phase)
    return t, clean, noisy


def tremor_amplitude(t, residual):
    """Amplitude of the 10 Hz component (least-squares sine/cosine fit), largest over axes."""
    A = np.column_stack([np.sin(2 * np.pi * 10 * t), np.cos(2 * np.pi * 10 * t)])
    c, *_ = np.linalg.lstsq(A, residual, rcond=None)
    return float(np.sqrt((c**2).sum(axis=0)).max())


def edge_error(t, smoothed, clean):
    i = int(np.argmin(np.abs(t - T_EDGE)))
    return float(np.linalg.norm(smoothed[i] - clean[i]))


def test_edge_survives_and_tremor_drops():
    t, clean, noisy = pickup_edge()
    arm = ArmRecording(time=t, position=noisy, name="left")
    events = [e for e in detect_arm_events(arm) if e.type == "movement_cluster"]
    assert len(events) == 1 and abs(events[0].time - T_EDGE) <= 0.03  # the slow-down at the tip
    sm = smooth_arm(arm, [e.time for e in events]).position
    assert edge_error(t, sm, clean) < 1e-3
    a0 = tremor_amplitude(t, noisy - clean)
    assert a0 == pytest.approx(3e-4, rel=0.05)
    assert tremor_amplitude(t, sm - clean) <= 0.2 * a0


def test_naive_smoothing_loses_the_edge():
    """The same data smoothed without breakpoints (or by a low-pass filter) removes the tremor
    too, but blunts the pick-up edge by more than a millimetre: what the paper warns about."""
    t, clean, noisy = pickup_edge()
    arm = ArmRecording(time=t, position=noisy)
    plain = smooth_arm(arm, []).position
    assert edge_error(t, plain, clean) > 1e-3
    b, a = butter(2, 3.0 / (RATE / 2))
    assert edge_error(t, filtfilt(b, a, noisy, axis=0), clean) > 1e-3


def test_corner_at_a_breakpoint_is_exact():
    """A piecewise-linear path is a cubic spline with a triple knot at its corner, so the
    least-squares fit reproduces it to rounding error."""
    t = np.arange(0, 3, 0.02)
    x = np.where(t < 1.5, 0.01 * t, 0.015 - 0.02 * (t - 1.5))
    p = np.column_stack([x, 0.003 * t, np.zeros_like(t)])
    sm = smooth_arm(ArmRecording(time=t, position=p), [1.5]).position
    assert np.abs(sm - p).max() < 1e-12
    # Without the breakpoint the corner is rounded off.
    assert np.abs(smooth_arm(ArmRecording(time=t, position=p), []).position - p).max() > 1e-4


def test_knots_are_denser_near_events():
    t = np.arange(0, 6, 0.02)
    k = smoothing_knots(t, [3.0], SmoothingConfig())
    interior = k[4:-4]
    near = interior[np.abs(interior - 3.0) <= 0.1]
    far = interior[np.abs(interior - 3.0) > 0.5]
    assert (near == 3.0).sum() == 3  # the breakpoint, three times
    assert np.diff(np.unique(near)).max() < np.diff(far).min()


def test_other_streams_kept_and_short_recordings_unchanged():
    t = np.arange(0, 2, 0.02)
    arm = ArmRecording(time=t, position=np.random.default_rng(7).normal(0, 1e-3, (len(t), 3)),
                       gripper_closed=t > 1)
    sm = smooth_arm(arm, [1.0])
    assert np.array_equal(sm.gripper_closed, arm.gripper_closed) and np.array_equal(sm.time, t)
    short = ArmRecording(time=t[:5], position=arm.position[:5])
    assert smooth_arm(short, []) is short


def test_smooth_demonstration_uses_each_arms_own_events():
    t, clean, noisy = pickup_edge()
    demo = Demonstration({"left": ArmRecording(time=t, position=noisy),
                          "right": ArmRecording(time=t, position=noisy)})
    from skilltransfer.scaffolding import Event

    out = smooth_demonstration(demo, [Event("movement_cluster", T_EDGE, "left", 1.0)])
    assert edge_error(t, out["left"].position, clean) < 1e-3
    assert edge_error(t, out["right"].position, clean) > 1e-3  # no breakpoint on right


# The published figures (README "Scaffolded learning", docs/scaffolding.md table), each to half a
# unit of its last printed digit: edge error [mm] and 10 Hz tremor drop [%].
PUBLISHED = {"event-aware": (0.46, 96.9), "no breakpoints": (3.44, 89.8), "butterworth": (3.79, 90.2)}


def test_published_smoothing_figures():
    t, clean, noisy = pickup_edge()
    arm = ArmRecording(time=t, position=noisy, name="left")
    events = [e.time for e in detect_arm_events(arm) if e.type == "movement_cluster"]
    b, a = butter(2, 3.0 / (RATE / 2))
    out = {"event-aware": smooth_arm(arm, events).position, "no breakpoints": smooth_arm(arm, []).position,
           "butterworth": filtfilt(b, a, noisy, axis=0)}
    a0 = tremor_amplitude(t, noisy - clean)
    for key, (edge_mm, drop_pct) in PUBLISHED.items():
        assert edge_error(t, out[key], clean) * 1e3 == pytest.approx(edge_mm, abs=0.0051), key
        assert 100 * (1 - tremor_amplitude(t, out[key] - clean) / a0) == pytest.approx(drop_pct, abs=0.051), key
