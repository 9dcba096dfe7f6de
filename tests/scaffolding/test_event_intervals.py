"""Events with a start and an end, debounced grippers, two-handed events, and the template's
event matches (another arm, min_hold_s, at = "end", search = "last", optional), on recordings
whose events are known by construction."""

from __future__ import annotations

import numpy as np
import pytest
from skilltransfer import ArmRecording, Demonstration
from skilltransfer.scaffolding import (
    DemonstrationRejected,
    Event,
    EventConfig,
    decompose,
    detect_arm_events,
    detect_events,
    parse_template,
)
from skilltransfer.scaffolding._overrides import template_with
from skilltransfer.errors import InvalidInputError

RATE = 30.0


def _arm(name, closed_spans, duration=12.0, flicker=()):
    """An arm at rest with a gripper angle: 0.5 rad open, -1.0 closed within ``closed_spans``;
    ``flicker``: instants where the angle jumps to the other level for one sample."""
    t = np.arange(0, duration, 1 / RATE)
    closed = np.zeros(t.size, bool)
    for a, b in closed_spans:
        closed |= (t >= a) & (t < b)
    for f in flicker:
        i = int(round(f * RATE))
        closed[i] = ~closed[i]
    ang = np.where(closed, -1.0, 0.5) + np.random.default_rng(7).normal(0, 0.01, t.size)
    pos = np.column_stack([0.001 * np.sin(t), np.zeros_like(t), np.zeros_like(t)])
    return ArmRecording(time=t, position=pos, gripper_angle=ang, name=name)


def test_event_start_end_and_validation():
    e = Event("pause", 1.0, "left", 0.5, t_end=1.5)
    assert (e.t_start, e.t_end, e.duration) == (1.0, 1.5, 0.5)
    assert e.anchor("start") == 1.0 and e.anchor("end") == 1.5
    assert Event("gripper_close", 2.0, "left", 1.0).t_end == 2.0  # an instant by default
    with pytest.raises(InvalidInputError, match="before its start"):
        Event("pause", 2.0, "left", 0.5, t_end=1.0)
    assert e.as_dict()["t_end"] == 1.5


def test_gripper_events_last_until_the_next_change():
    arm = _arm("left", [(2.0, 5.0), (8.0, 9.0)])
    ev = [e for e in detect_arm_events(arm) if e.type.startswith("gripper")]
    got = [(e.type, round(e.time, 2), round(e.t_end, 2)) for e in ev]
    dt = 1 / RATE
    assert got == [("gripper_close", 2.0, 5.0), ("gripper_open", 5.0, 8.0),
                   ("gripper_close", 8.0, 9.0), ("gripper_open", 9.0, round(12.0 - dt, 2))]


def test_hysteresis_in_time_removes_flickers():
    arm = _arm("left", [(2.0, 6.0)], flicker=(3.0, 7.5))
    raw = [e for e in detect_arm_events(arm) if e.type.startswith("gripper")]
    assert len(raw) == 6  # each one-sample flicker is two changes
    ev = [e for e in detect_arm_events(arm, EventConfig(gripper_min_s=0.2)) if e.type.startswith("gripper")]
    assert [(e.type, round(e.time, 2)) for e in ev] == [("gripper_close", 2.0), ("gripper_open", 6.0)]


def _two_hands():
    # right holds 1-4 and 5-11; left 3-4.5 and 6-7 and 8-11.
    return Demonstration({"left": _arm("left", [(3.0, 4.5), (6.0, 7.0), (8.0, 11.0)]),
                          "right": _arm("right", [(1.0, 4.0), (5.0, 11.0)])})


def test_hands_closed_and_open_on_both_arms():
    ev = detect_events(_two_hands(), EventConfig(gripper_min_s=0.2))
    hc = sorted({(round(e.time, 2), round(e.t_end, 2)) for e in ev if e.type == "hands_closed"})
    assert hc == [(3.0, 4.0), (6.0, 7.0), (8.0, 11.0)]
    assert {e.arm for e in ev if e.type == "hands_closed"} == {"left", "right"}
    ho = sorted({round(e.time, 2) for e in ev if e.type == "hands_open"})
    assert ho == [4.5, 11.0]  # both open between 4.5 and 5, and from 11 s to the end


TEMPLATE = """
[task]
name = "t"
arms = ["left", "right"]
[events]
gripper_min_s = 0.2
[[arms.right]]
id = "reach"
type = "linear"
label = "A"
start_event = { type = "gripper_close", arm = "left", search = "last", optional = true }
end_event = { type = "hands_closed", min_hold_s = 0.8 }
[[arms.right]]
id = "hold"
type = "linear"
label = "B"
end_event = { type = "gripper_open", arm = "left" }
[[arms.left]]
id = "dwell"
type = "linear"
wait_for = ["hold"]
start_event = "gripper_open"
end_event = { type = "gripper_open", at = "end" }
"""


def test_template_matches_other_arm_hold_end_and_last():
    tpl = parse_template(TEMPLATE, tasklet_types=["linear"])
    assert tpl["reach"].label == "A" and tpl["reach"].end_match.min_hold_s == 0.8
    demo = _two_hands()
    ev = detect_events(demo, tpl.events)
    dec = decompose(tpl, demo, ev, trim_rest=False)
    p = {k: (round(v.t_start, 2), round(v.t_end, 2)) for k, v in dec.primitives.items()}
    # reach: the hands-closed at 3.0 lasts 1.0 s but the one at 6.0 only 1.0 s too... both
    # >= 0.8: the first (3.0) ends it; it starts at the left's last close before that: none
    # strictly before 3.0 -> optional -> the arm's free time (0).
    assert p["reach"] == (0.0, 3.0)
    assert p["hold"] == (3.0, 4.5)            # ends when the left gripper opens
    assert p["dwell"] == (4.5, 6.0)           # the left's open state, start to end (a dwell)
    # With a longer hold the hand-over is the one at 8.0, and 'search last' starts the reach
    # at the left's latest close before it (6.0).
    tpl2 = template_with(tpl, {"reach.end_event.min_hold_s": 1.5})
    dec2 = decompose(tpl2, demo, detect_events(demo, tpl2.events), trim_rest=False)
    assert (round(dec2.primitives["reach"].t_start, 2), round(dec2.primitives["reach"].t_end, 2)) == (6.0, 8.0)


def test_rejection_names_out_of_order_events():
    tpl = parse_template(TEMPLATE.replace('min_hold_s = 0.8', 'min_hold_s = 5.0'), tasklet_types=["linear"])
    demo = _two_hands()
    with pytest.raises(DemonstrationRejected) as exc:
        decompose(tpl, demo, detect_events(demo, tpl.events), trim_rest=False)
    assert exc.value.tasklet == "reach"
    assert "'hands_closed' event on arm 'right' lasting >= 5 s" in exc.value.reason
    # An event that exists, but only before the tasklet may start, is reported as out of
    # order: the right gripper is open for 1 s only at 4-5 s, before the hand-over at 8 s.
    tpl3 = parse_template(TEMPLATE.replace('min_hold_s = 0.8', 'min_hold_s = 2.5').replace(
        'end_event = { type = "gripper_open", arm = "left" }',
        'end_event = { type = "gripper_open", arm = "right", min_hold_s = 0.99 }'), tasklet_types=["linear"])
    with pytest.raises(DemonstrationRejected) as exc:
        decompose(tpl3, demo, detect_events(demo, tpl3.events), trim_rest=False)
    assert exc.value.tasklet == "hold"
    assert "the last one came earlier, at t=4.00 s (out of order)" in exc.value.reason


@pytest.mark.parametrize("bad, msg", [
    ('end_event = { type = "grip" }', "no detector produces"),
    ('end_event = { type = "pause", arm = "third" }', "not an arm of the task"),
    ('end_event = { type = "pause", at = "middle" }', "at must be"),
    ('end_event = { type = "pause", min_hold_s = -1 }', "min_hold_s must be"),
    ('end_event = { type = "pause", search = "last" }', "only start_event"),
    ('end_event = { type = "pause", colour = 1 }', "unknown key"),
    ('end_event = "pause"\nlabel = 3', "label must be"),
])
def test_bad_event_matches_are_template_errors(bad, msg):
    from skilltransfer.scaffolding import TemplateError

    text = f'[task]\nname = "t"\narms = ["left", "right"]\n[[arms.left]]\nid = "a"\ntype = "linear"\n{bad}\n'
    with pytest.raises(TemplateError, match=msg):
        parse_template(text, tasklet_types=["linear"])


def test_overrides_round_trip_through_toml():
    tpl = parse_template(TEMPLATE, tasklet_types=["linear"])
    t2 = template_with(tpl, {"events.gripper_min_s": 0.3, "hold.min_duration_s": 0.5,
                             "reach.start_event.optional": False})
    assert t2.events.gripper_min_s == 0.3 and t2["hold"].min_duration_s == 0.5
    assert t2["reach"].start_match.optional is False and t2["reach"].start_match.arm == "left"
    assert [s.as_dict() for s in parse_template(t2.source, tasklet_types=["linear"]).tasklets] == \
        [s.as_dict() for s in t2.tasklets]
    from skilltransfer.scaffolding import TemplateError

    with pytest.raises(TemplateError, match="tasklets are"):
        template_with(tpl, {"nope.min_duration_s": 1.0})


def test_relative_speed_thresholds_follow_the_arm():
    arm = _arm("left", [])
    cfg = EventConfig(pause_speed_m_s=0.001, speed_reference_m_s=0.002)
    from skilltransfer.scaffolding import filtered_speed

    med = float(np.median(filtered_speed(arm, cfg.speed_sigma_s)))
    assert cfg.for_arm(arm).pause_speed_m_s == pytest.approx(0.001 * med / 0.002)
    assert EventConfig().for_arm(arm) == EventConfig()  # absolute by default
