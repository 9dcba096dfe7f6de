"""The guidance study job on a small scale: report layout, recognition engaged, plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skilltransfer.cli import main
from skilltransfer.pipelines.guidance_study import METRICS, run_guidance_study


def test_small_study_writes_report_and_plots(tmp_path):
    rep = run_guidance_study(tmp_path, n_users=2, tasks=("peg_transfer",), rate_hz=100.0,
                             progress=False)
    assert json.loads((tmp_path / "report.json").read_text())["tasks"].keys() == {"peg_transfer"}
    table = rep["tasks"]["peg_transfer"]["metrics"]
    assert set(table) == set(METRICS)
    for m in METRICS:
        assert 0 <= table[m]["improved"] <= 2 and 0.0 < table[m]["p_wilcoxon"] <= 1.0
    # Every guided run was engaged by the recogniser, on the right task.
    assert all(r["engaged"] and r["task"] == "peg_transfer" for r in rep["tasks"]["peg_transfer"]["recognition"])
    # Guidance pulls toward the setpoints: the RMS error falls for both users.
    assert table["rms_error_m"]["improved"] == 2
    assert (tmp_path / "trajectories_peg_transfer.png").stat().st_size > 1000
    assert (tmp_path / "metrics_peg_transfer.png").stat().st_size > 1000


def test_study_cli_rejects_a_single_user(tmp_path, capsys):
    assert main(["guidance", "study", "--out", str(tmp_path), "--users", "1"]) == 2
    assert "--users" in capsys.readouterr().err


def test_guidance_follows_every_primitive_of_a_tremulous_operator():
    # user3's tremor splits a needle-passing movement into an accepted run that stops short of
    # the primitive's end and twitch-sized remainders (before the fix: guidance stuck there). Guidance must still move on to the 5th
    # primitive (and release at the end), not hold the arm on the 4th while it performs the 5th.
    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS
    from skilltransfer.pipelines._operators import make_operators, perform
    from skilltransfer.pipelines.guidance_study import DEFAULT_LAW_PARAMS, SEGMENTATION, build_library
    from skilltransfer.plugins import get_registry
    from skilltransfer.recognition import TaskRecognizer

    lib = build_library(tasks=("needle_passing",))
    op = make_operators(8, 7)[2]
    law = get_registry().create("guidance", "proportional", **DEFAULT_LAW_PARAMS["proportional"])
    run = perform(STUDY_TASKS["needle_passing"], op, TaskRecognizer(lib, law, **SEGMENTATION))
    guided = [e for e in run["events"] if e.new.value == "guidance"]
    assert [e.primitive for e in guided] == [1, 2, 3, 4]
    released = [e for e in run["events"] if "released" in e.reason]
    assert released and released[0].t_s <= run["t_end"] + 0.3


def test_study_runs_through_the_campaign_journal_and_resumes(tmp_path):
    from skilltransfer.experiments import LocalExecutor, read_journal

    kw = dict(n_users=2, tasks=("peg_transfer",), rate_hz=100.0, progress=False, plots=False,
              executor=LocalExecutor(1))
    rep = run_guidance_study(tmp_path, **kw)
    recs = read_journal(tmp_path / "campaign" / "runs.jsonl")
    assert len(recs) == 2 and {r["status"] for r in recs} == {"ok"}
    by_user = {r["user"]: r for r in recs}
    per = rep["tasks"]["peg_transfer"]["per_user"]
    for i, user in enumerate(rep["users"]):
        for m in METRICS:
            assert per["guided"][i][m] == by_user[user][f"guided.{m}"]
            assert per["unguided"][i][m] == by_user[user][f"unguided.{m}"]
    # A second call finds every run in the journal: nothing is executed again, same report.
    again = run_guidance_study(tmp_path, **kw)
    assert len(read_journal(tmp_path / "campaign" / "runs.jsonl")) == 2
    assert again["tasks"] == rep["tasks"]


def test_operator_probes_away_the_unseen_depth_error():
    # A noiseless operator whose only error is depth along the line of sight still ends every
    # movement on its goal (the primitive is not done while the needle misses the hole), and
    # pays for it in time: per primitive, the probe's Fitts time of log2(1 + e / 1 mm) bits.
    import math

    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS
    from skilltransfer.pipelines._operators import _PROBE_S, Operator, perform

    task = STUDY_TASKS["peg_transfer"]
    runs = {}
    for e in (0.0, 0.006):
        op = Operator("still", 0.0, 9.0, 0.0, (0.0, 0.0, 0.0), e, 1.0, 1)
        runs[e] = perform(task, op, None, rate_hz=200.0)
        last = task.primitives[-1]
        end = runs[e]["positions"][last.arm][int(round((runs[e]["t_end"] - 0.005) * 200))]
        assert np.linalg.norm(end - np.array(last.goal)) < 3e-4
    extra = runs[0.006]["t_end"] - runs[0.0]["t_end"]
    expect = len(task.primitives) * _PROBE_S * (math.log2(1 + 6.0) - 0.0)
    assert abs(extra - expect) < 0.05 * len(task.primitives) + 0.02 * expect


def test_guidance_holds_the_last_placement_until_the_operator_moves_on():
    # Section II-F: guidance stays on "for the remainder of the task" and is disengaged "upon
    # completion of the task". The end of the last movement is not the end of the task: the
    # operator still places the triangle on the peg with slow corrections below the
    # segmentation threshold. Before the fix, guidance was released as the last run ended, so
    # those corrections were unguided and the arms jumped when the holding forces vanished.
    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS
    from skilltransfer.pipelines._operators import make_operators, perform
    from skilltransfer.pipelines.guidance_study import DEFAULT_LAW_PARAMS, SEGMENTATION, build_library
    from skilltransfer.plugins import get_registry
    from skilltransfer.recognition import RecognitionState, TaskRecognizer

    lib = build_library(tasks=("peg_transfer",))
    law = get_registry().create("guidance", "proportional", **DEFAULT_LAW_PARAMS["proportional"])
    run = perform(STUDY_TASKS["peg_transfer"], make_operators(8, 7)[0], TaskRecognizer(lib, law, **SEGMENTATION))
    released = [e for e in run["events"] if "released" in e.reason]
    assert len(released) == 1 and released[0].t_s > run["t_end"]
    t = run["time"]
    final = (t > run["t_end"] - 0.5) & (t <= run["t_end"])  # the last placement corrections
    assert np.all(np.linalg.norm(run["forces"]["right"][final], axis=1) > 0.0)
    # Replaying the same positions gives the same machine; a next movement of the left arm
    # (3 cm at 5 cm/s) releases guidance once it has travelled the minimum path length.
    rec = TaskRecognizer(lib, get_registry().create("guidance", "proportional",
                                                    **DEFAULT_LAW_PARAMS["proportional"]), **SEGMENTATION)
    for k, tk in enumerate(t):
        rec.step(float(tk), {a: P[k] for a, P in run["positions"].items()})
    assert rec.state is RecognitionState.GUIDANCE and rec.task_done
    x = {a: P[-1].copy() for a, P in run["positions"].items()}
    dt = t[1] - t[0]
    t0 = float(t[-1])
    for k in range(1, 121):
        x["left"] = x["left"] + np.array([0.05 * dt, 0.0, 0.0])
        rec.step(t0 + k * dt, x)
        if rec.state is RecognitionState.SEARCH:
            break
    assert rec.state is RecognitionState.SEARCH and "next movement of the left arm" in rec.events[-1].reason
    travelled = 0.05 * (rec.events[-1].t_s - t0)
    assert SEGMENTATION["min_path_length_m"] <= travelled < SEGMENTATION["min_path_length_m"] + 0.006


def test_study_cli_passes_the_operator_seed(tmp_path, monkeypatch):
    import skilltransfer.pipelines.guidance_study as gs

    seen = {}

    def fake(out, **kw):
        seen.update(kw)
        return {"tasks": {}}

    monkeypatch.setattr(gs, "run_guidance_study", fake)
    assert main(["guidance", "study", "--out", str(tmp_path), "--operator-seed", "11", "--workers", "1"]) == 0
    assert seen["seed"] == 11
    assert main(["guidance", "study", "--out", str(tmp_path), "--workers", "1"]) == 0
    assert seen["seed"] == 7  # the documented study's operators


def test_demonstrations_complete_every_primitive_within_the_goal_tolerance():
    # A demonstration is a successful execution: each primitive ends where the task accepts it
    # as done (before, the ends scattered 2.5 mm per axis, 4 mm in 3-D, about the goal).
    from skilltransfer.pipelines._guidance_tasks import GOAL_TOLERANCE_M, STUDY_TASKS, demonstrate

    rng = np.random.default_rng(0)
    for task in STUDY_TASKS.values():
        for _ in range(5):
            demo = demonstrate(task, rng=rng)
            for arm in task.start:
                p = demo[arm].position
                # The positions the arm rests at (held still for the pause), after its start.
                still = np.flatnonzero(np.all(np.diff(p, axis=0) == 0, axis=1))
                rests = [p[i] for i in still if i == 0 or not np.array_equal(p[i], p[i - 1])][1:]
                goals = [np.asarray(q.goal) for q in task.primitives if q.arm == arm]
                assert len(rests) == len(goals)
                for r, g in zip(rests, goals):
                    assert np.linalg.norm(r - g) <= GOAL_TOLERANCE_M


def test_operators_off_target_by_their_bias_engage_guidance_at_the_first_attempt():
    # The operators aim 3.3 mm (per axis RMS) off the demonstrated paths. With the CHMMs as
    # trained, users 3 and 7 of the default set never engaged peg-transfer guidance in three
    # attempts once the demonstrations ended on their goals (windowed log-likelihood -13 to -315
    # against a threshold of -9): live movements are evaluated with the operators' error.
    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS
    from skilltransfer.pipelines._operators import POSITION_ERROR_STD_M, make_operators, perform
    from skilltransfer.pipelines.guidance_study import DEFAULT_LAW_PARAMS, SEGMENTATION, build_library
    from skilltransfer.plugins import get_registry
    from skilltransfer.recognition import TaskRecognizer

    assert POSITION_ERROR_STD_M == pytest.approx(0.00332, abs=1e-5)
    lib = build_library(tasks=("peg_transfer",))
    assert all(p.position_noise_m == POSITION_ERROR_STD_M for p in lib["peg_transfer"].primitives)
    for i in (2, 6):
        op = make_operators(8, 7)[i]
        law = get_registry().create("guidance", "proportional", **DEFAULT_LAW_PARAMS["proportional"])
        run = perform(STUDY_TASKS["peg_transfer"], op, TaskRecognizer(lib, law, **SEGMENTATION))
        assert [e.primitive for e in run["events"] if e.new.value == "guidance"] == [1, 2, 3], op.name


def test_an_arm_is_held_on_its_finished_primitive_until_it_moves_on():
    # Peg transfer is left, left, right, right. When the right arm's first run ends (speed
    # below the threshold while it still decelerates onto the peg), the task's next primitive is
    # the right arm's again. Guidance must keep pulling it onto the primitive it is placing, not
    # towards the next one's setpoints, until it has moved the minimum path length on.
    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS
    from skilltransfer.pipelines._operators import make_operators, perform
    from skilltransfer.pipelines.guidance_study import DEFAULT_LAW_PARAMS, SEGMENTATION, build_library
    from skilltransfer.plugins import get_registry
    from skilltransfer.recognition import TaskRecognizer

    lib = build_library(tasks=("peg_transfer",))
    law = get_registry().create("guidance", "proportional", **DEFAULT_LAW_PARAMS["proportional"])
    rec = TaskRecognizer(lib, law, **SEGMENTATION)
    run = perform(STUDY_TASKS["peg_transfer"], make_operators(8, 7)[5], rec)
    (adv,) = [e for e in run["events"] if e.new.value == "guidance" and e.primitive == 3]
    t, x, f = run["time"], run["positions"]["right"], run["forces"]["right"]
    sp2, sp3 = (lib["peg_transfer"].primitives[i].setpoints for i in (2, 3))
    moved = np.linalg.norm(x - sp2[-1], axis=1) >= SEGMENTATION["min_path_length_m"]
    after = np.flatnonzero(t > adv.t_s + 1e-9)
    held = after[: np.argmax(moved[after])]
    assert len(held) > 50  # the placement lasts a while (corrections, the probe, the pause)

    def pull(sp, k):  # the proportional law's force towards the closest point of ``sp``
        d = sp[np.argmin(np.linalg.norm(sp - x[k], axis=1))] - x[k]
        g = 600.0 * d
        return g * min(1.0, 4.0 / max(np.linalg.norm(g), 1e-12))

    # Forces are computed before the tick moves the hand: compare with the previous position.
    err_held = max(np.linalg.norm(f[k] - pull(sp2, k - 1)) for k in held)
    err_next = max(np.linalg.norm(f[k] - pull(sp3, k - 1)) for k in held)
    assert err_held < 1e-9 < 0.1 < err_next
    # Once it has moved on, guidance follows the next primitive.
    k = np.flatnonzero(moved & (t > adv.t_s))[5]
    assert np.linalg.norm(f[k] - pull(sp3, k - 1)) < 1e-9


def test_setpoints_end_where_the_demonstrator_came_to_rest():
    # The velocity run ends while the arm still decelerates (1-2 mm before the goal here); the
    # setpoints end on the mean rest position, the placement the demonstrations made.
    from skilltransfer.pipelines._guidance_tasks import STUDY_TASKS, demonstrate
    from skilltransfer.pipelines.guidance_study import SEGMENTATION
    from skilltransfer.recognition import default_segmenter, movement_segments, train_task

    task = STUDY_TASKS["needle_passing"]
    rng = np.random.default_rng(1)
    demos = [demonstrate(task, rng=rng) for _ in range(5)]
    seg = default_segmenter(**SEGMENTATION)
    model = train_task("np", demos, segmenter=seg, n_points=20)
    for k, prim in enumerate(model.primitives):
        rests, ends = [], []
        for d in demos:
            p = d[prim.arm].position
            m = movement_segments(d, seg)[k]
            # Independent: the sample the arm is held still at after the movement (the pause).
            j = m.stop + np.flatnonzero(np.all(np.diff(p[m.stop:], axis=0) == 0, axis=1))[0]
            rests.append(p[j])
            ends.append(m.points[-1])
        np.testing.assert_allclose(prim.setpoints[-1], np.mean(rests, axis=0), atol=1e-12)
        assert np.linalg.norm(np.mean(rests, axis=0) - np.mean(ends, axis=0)) > 2e-4
