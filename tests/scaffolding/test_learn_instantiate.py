"""Learning several demonstrations and instantiating the task at a shifted organ."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from _knot_fixture import SYNC_ROTVEC, SYNC_SCALE, SYNC_T, approach_path, make_demo
from scipy.spatial.transform import Rotation
from skilltransfer.errors import InvalidInputError
from skilltransfer.scaffolding import UnplannedSectionError, instantiate_task, learn_task, load_template

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIFT = np.array([0.03, -0.01, 0.0])


@pytest.fixture(scope="module")
def learned():
    tpl = load_template(ROOT / "examples/templates/three_instrument_knot.toml")
    demos = [make_demo(s) for s in range(6)] + [make_demo(10, variant=v) for v in ("helix", "no_grip", "unsynced")]
    return learn_task(tpl, demos)


def test_accepts_compliant_and_rejects_the_rest_with_reasons(learned):
    assert [o.accepted for o in learned.outcomes] == [True] * 6 + [False] * 3
    why = {o.name: (o.tasklet, o.reason) for o in learned.rejected}
    assert why["fixture_10_helix"][0] == "wind_loop" and "plane" in why["fixture_10_helix"][1]
    assert why["fixture_10_no_grip"][0] == "pull_through" and "gripper_close" in why["fixture_10_no_grip"][1]
    assert why["fixture_10_unsynced"][0] == "follow_right" and "imitate" in why["fixture_10_unsynced"][1]
    assert learned.knowledge_base.n_accepted == 6


def test_merged_features_are_means_with_spread(learned):
    kb = learned.knowledge_base
    starts = np.array([f["start"] for f in kb.demo_features["pull_needle"]])
    assert kb.features["pull_needle"]["start"] == pytest.approx(starts.mean(axis=0))
    assert kb.features["pull_needle"]["start_std"] == pytest.approx(starts.std(axis=0))
    # Features are in the organ frame: the needle is 10 mm in -x of the organ origin.
    assert kb.features["pull_needle"]["start"] == pytest.approx([-0.01, 0.0, 0.0], abs=1e-3)
    sync = kb.features["follow_right"]
    assert sync["scale"] == pytest.approx(SYNC_SCALE, rel=0.02)
    assert np.abs(sync["rotation"] - Rotation.from_rotvec(SYNC_ROTVEC).as_matrix()).max() < 0.02
    assert kb.features["tension"]["max_force_N"] == pytest.approx(1.5, rel=0.05)
    assert set(kb.timing) == {t.id for t in kb.template.tasklets}


@pytest.fixture(scope="module")
def instantiated(learned):
    return instantiate_task(learned.knowledge_base, {"organ": [*(np.array([0, 0, 0.08]) + SHIFT)]})


def test_output_is_a_multi_arm_trajectory_at_150_hz(instantiated):
    traj = instantiated.trajectory
    assert traj.arm_names == ["left", "right", "assistant"]
    for arm in traj.arms.values():
        assert np.allclose(np.diff(arm.time), 1 / 150.0)
        assert arm.time[0] == 0.0
    assert traj["assistant"].force is not None
    assert traj.metadata["schedule"]["approach_end"]["t_start"] >= traj.metadata["schedule"]["wind_loop"]["t_end"]


def test_primitives_move_with_the_organ(learned, instantiated):
    kb = learned.knowledge_base
    organ = np.array([0, 0, 0.08]) + SHIFT
    traj, sch = instantiated.trajectory, instantiated.schedule
    for tid in ("pull_needle", "pull_through"):
        arm = traj[sch[tid]["arm"]]
        i0 = int(round(sch[tid]["t_start"] * 150))
        i1 = int(round(sch[tid]["t_end"] * 150))
        assert arm.position[i0] == pytest.approx(kb.features[tid]["start"] + organ, abs=1e-6)
        assert arm.position[i1] == pytest.approx(kb.features[tid]["end"] + organ, abs=1e-4)
    # The approach arc: every sample of the instantiated primitive within 1 mm of the true arc
    # placed at the shifted organ.
    s = np.linspace(0, 1, 2000)
    arc = organ + np.array([approach_path(x) for x in s])
    seg = traj["right"].position[int(round(sch["approach_end"]["t_start"] * 150)):
                                 int(round(sch["approach_end"]["t_end"] * 150))]
    d = np.min(np.linalg.norm(seg[:, None] - arc[None], axis=2), axis=1)
    assert d.max() < 1e-3


def test_waits_and_synchronisation_hold(instantiated):
    sch, traj = instantiated.schedule, instantiated.trajectory
    assert sch["follow_right"]["t_start"] == sch["approach_end"]["t_start"]
    assert sch["tension"]["t_start"] >= sch["pull_needle"]["t_end"]
    for arm in ("left", "right", "assistant"):
        spans = sorted((v["t_start"], v["t_end"]) for v in sch.values() if v["arm"] == arm)
        for (a0, a1), (b0, b1) in zip(spans, spans[1:]):
            assert a1 <= b0
    # During the synchronised pair, left = learned similarity of right, sample by sample.
    i0 = int(round(sch["approach_end"]["t_start"] * 150))
    i1 = int(round(sch["approach_end"]["t_end"] * 150))
    organ = np.array([0, 0, 0.08]) + SHIFT
    R = Rotation.from_rotvec(SYNC_ROTVEC).as_matrix()
    right = traj["right"].position[i0:i1] - organ
    left = traj["left"].position[i0:i1] - organ
    assert np.abs(left - (SYNC_SCALE * right @ R.T + SYNC_T)).max() < 1e-3
    # The right arm holds still while it waits for the loop.
    r = traj["right"].position[: int(sch["wind_loop"]["t_end"] * 150)]
    assert np.ptp(r, axis=0).max() < 1e-9


def test_chunk_sections_are_continuous(instantiated):
    for arm in instantiated.trajectory.arms.values():
        step = np.linalg.norm(np.diff(arm.position, axis=0), axis=1)
        assert step.max() < 0.05 / 150 * 3  # no jumps: below 15 cm/s at 150 Hz
    kinds = {t["kind"] for t in instantiated.transitions}
    assert kinds <= {"direct", "hold"} and "direct" in kinds


def test_planner_is_used_for_chunk_sections_and_failures_are_errors(learned):
    calls = []

    def planner(a, b, arm, max_time):
        calls.append(arm)
        mid = 0.5 * (a + b) + [0, 0, 0.01]
        t = np.linspace(0, min(0.6, max_time), 30)
        s = t / t[-1]
        pts = np.where(s[:, None] < 0.5, a + 2 * s[:, None] * (mid - a), mid + (2 * s[:, None] - 1) * (b - mid))
        return t, pts

    out = instantiate_task(learned.knowledge_base, planner=planner)
    assert calls and {t["kind"] for t in out.transitions if t["kind"] != "hold"} == {"planned"}

    def broken(a, b, arm, max_time):
        raise InvalidInputError("no path")

    # No path is an error naming the section, not a silent straight line through the organ.
    with pytest.raises(UnplannedSectionError, match=r"chunk section of arm '\w+' before tasklet '\w+' .*"
                                                    r"found no path \(no path\).*--allow-unplanned") as err:
        instantiate_task(learned.knowledge_base, planner=broken)
    assert err.value.section["planner_error"] == "no path"
    # Allowed explicitly, every section is listed as unplanned.
    out = instantiate_task(learned.knowledge_base, planner=broken, allow_unplanned=True)
    moves = [t for t in out.transitions if t["kind"] != "hold"]
    assert moves and out.unplanned == moves
    assert all(t["planner_error"] == "no path" and len(t["start"]) == 3 for t in out.unplanned)
    # Without a planner the sections are direct by request, none is "unplanned".
    plain = instantiate_task(learned.knowledge_base)
    assert plain.unplanned == [] and {t["kind"] for t in plain.transitions} <= {"direct", "hold"}


def test_unknown_frame_is_an_error(learned):
    with pytest.raises(InvalidInputError, match="unknown frame 'heart'"):
        instantiate_task(learned.knowledge_base, {"heart": [0, 0, 0]})


def test_malformed_features_are_a_clean_error(learned):
    import copy

    kb = copy.deepcopy(learned.knowledge_base)
    del kb.features["pull_needle"]["end"]
    with pytest.raises(InvalidInputError, match=r"tasklet 'pull_needle': features: no 'end' \(features are \["):
        instantiate_task(kb)
