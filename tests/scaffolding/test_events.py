"""Event detectors against recordings whose events are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest
from skilltransfer import ArmRecording, Demonstration
from skilltransfer.errors import InvalidInputError
from skilltransfer.scaffolding import (
    DEMO_DETECTORS,
    DETECTORS,
    EVENT_TYPES,
    EventConfig,
    detect_arm_events,
    detect_events,
)


def mj(tau):
    tau = np.clip(tau, 0, 1)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def two_reaches(rate=50.0, tremor_m=0.0, seed=7):
    """Two minimum-jerk reaches 0-2 s and 2.5-4.5 s: speed zero at t=2 (end of the first)."""
    t = np.arange(0, 5.0, 1 / rate)
    x = 0.03 * mj(t / 2.0) + 0.02 * mj((t - 2.5) / 2.0)
    p = np.column_stack([x, 0.5 * x, np.zeros_like(x)])
    rng = np.random.default_rng(seed)
    p += tremor_m * np.sin(2 * np.pi * 10 * t[:, None] + rng.uniform(0, 6, 3))
    return ArmRecording(time=t, position=p, name="left")


def test_every_detector_type_is_documented():
    produced = {k for _, kinds in (*DETECTORS.values(), *DEMO_DETECTORS.values()) for k in kinds}
    assert produced == set(EVENT_TYPES)


@pytest.mark.parametrize("tremor_m", [0.0, 0.0005])
def test_movement_clusters_at_the_slow_downs(tremor_m):
    ev = [e for e in detect_arm_events(two_reaches(tremor_m=tremor_m)) if e.type == "movement_cluster"]
    # The first reach comes to rest at t = 2 s (its speed profile's slow tail reaches the floor
    # a little earlier); the second at 4.5 s, which the padded end of the recording exposes.
    assert len(ev) == 2
    assert 1.7 <= ev[0].time <= 2.05
    assert 4.2 <= ev[1].time <= 4.55
    assert all(0.9 <= e.strength <= 1.0 for e in ev)
    assert all(e.arm == "left" for e in ev)


def test_tremor_at_rest_is_no_movement_cluster():
    t = np.arange(0, 4, 0.02)
    p = 0.0005 * np.sin(2 * np.pi * 10 * t)[:, None] * np.ones(3)
    ev = detect_arm_events(ArmRecording(time=t, position=p))
    assert not [e for e in ev if e.type == "movement_cluster"]
    # ... but a pause: the 10 Hz tremor is filtered out of the speed cue.
    pauses = [e for e in ev if e.type == "pause"]
    assert len(pauses) == 1 and pauses[0].strength == pytest.approx(t[-1] - t[0], abs=0.2)


def test_pause_between_reaches_has_its_duration():
    ev = [e for e in detect_arm_events(two_reaches()) if e.type == "pause"]
    mid = [e for e in ev if 1.5 < e.time < 2.5]
    assert len(mid) == 1
    # At rest from ~2.0 until the second reach gets going after 2.5 s.
    assert 0.4 <= mid[0].strength <= 0.9
    assert mid[0].t_end > 2.5
    assert mid[0].duration == pytest.approx(mid[0].strength)


def test_gripper_from_boolean_and_from_noisy_angle():
    rng = np.random.default_rng(7)
    t = np.arange(0, 4, 0.02)
    closed = (t >= 1.0) & (t < 3.0)
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)), gripper_closed=closed)
    ev = [(e.type, e.time) for e in detect_arm_events(arm) if e.type.startswith("gripper")]
    assert ev == [("gripper_close", pytest.approx(1.0)), ("gripper_open", pytest.approx(3.0))]
    # Angle 0.8 rad open / 0.05 closed with noise large enough to chatter a plain threshold.
    ang = np.where(closed, 0.05, 0.8) + rng.normal(0, 0.03, len(t))
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)), gripper_angle=ang)
    ev = [e for e in detect_arm_events(arm) if e.type.startswith("gripper")]
    assert [e.type for e in ev] == ["gripper_close", "gripper_open"]
    assert ev[0].time == pytest.approx(1.0, abs=0.021) and ev[1].time == pytest.approx(3.0, abs=0.021)
    assert ev[0].strength == pytest.approx(0.75, abs=0.1)


def test_constant_gripper_angle_gives_no_events():
    t = np.arange(0, 2, 0.02)
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)), gripper_angle=np.full(len(t), 0.3))
    assert not [e for e in detect_arm_events(arm) if e.type.startswith("gripper")]


def test_force_onset_and_release_on_the_ramps():
    rng = np.random.default_rng(7)
    t = np.arange(0, 2, 0.02)
    tf = np.arange(0, 2, 0.001)
    # 0 -> 2 N ramp over 0.5..0.6 s, hold, down over 1.5..1.6 s; noise 0.03 N.
    mag = 2.0 * np.clip((tf - 0.5) / 0.1, 0, 1) * np.clip((1.6 - tf) / 0.1, 0, 1)
    F = mag[:, None] * np.array([0.0, 0.6, 0.8]) + rng.normal(0, 0.03, (len(tf), 3))
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)), force=F, force_time=tf)
    ev = [e for e in detect_arm_events(arm) if e.type.startswith("force")]
    assert [e.type for e in ev] == ["force_onset", "force_release"]
    # Onset where |F| reaches 25 % of its peak (0.525 s); release where it falls below half of that.
    assert ev[0].time == pytest.approx(0.525, abs=0.01)
    assert ev[1].time == pytest.approx(1.6 - 0.0125, abs=0.01)
    assert ev[0].strength == pytest.approx(2.0, rel=0.05)


def test_force_noise_only_gives_no_events():
    rng = np.random.default_rng(7)
    t = np.arange(0, 2, 0.02)
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)), force=rng.normal(0, 0.03, (len(t), 3)))
    assert not [e for e in detect_arm_events(arm) if e.type.startswith("force")]


def test_detect_events_sorts_over_arms_and_names_them():
    a = two_reaches()
    demo = Demonstration({"left": a, "right": two_reaches(seed=3)})
    ev = detect_events(demo)
    assert [e.time for e in ev] == sorted(e.time for e in ev)
    assert {e.arm for e in ev} == {"left", "right"}


@pytest.mark.parametrize("kw", [{"speed_sigma_s": 0}, {"cluster_min_strength": 1.5}, {"pause_min_s": -1}])
def test_config_validation(kw):
    with pytest.raises(InvalidInputError):
        EventConfig(**kw)


def test_config_from_mapping_rejects_unknown_keys():
    with pytest.raises(InvalidInputError, match="unknown setting"):
        EventConfig.from_mapping({"speed_sigma": 0.1})


def test_steering_law_narrow_passage_is_a_movement_cluster():
    """Eqs. (1)-(2): moving along a path of width W(s) at ds/dT = W(s)/b. A passage that narrows
    to 5 % of the width at s0 = 60 mm makes the operator slow down there: a movement cluster
    at the time T(s0) = b * integral_0^s0 ds / W(s)."""
    b = 0.5  # [s]: ds/dT = W/b, 20 mm/s where the path is 10 mm wide
    s = np.linspace(0.0, 0.1, 20001)
    W = 0.01 * (1 - 0.95 * np.exp(-(((s - 0.06) / 0.004) ** 2)))
    T = np.concatenate([[0.0], np.cumsum(b * np.diff(s) / (0.5 * (W[1:] + W[:-1])))])
    t = np.arange(0.0, T[-1], 0.02)
    arc = np.interp(t, T, s)
    p = np.column_stack([arc, 0.2 * arc, np.zeros_like(arc)])
    ev = [e for e in detect_arm_events(ArmRecording(time=t, position=p)) if e.type == "movement_cluster"]
    t_s0 = float(np.interp(0.06, s, T))
    mid = [e for e in ev if 0.5 < e.time < T[-1] - 0.5]
    assert len(mid) == 1
    assert abs(mid[0].info["t_min"] - t_s0) < 0.05
    assert mid[0].strength > 0.8
