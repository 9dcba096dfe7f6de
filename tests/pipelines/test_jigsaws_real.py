"""The JIGSAWS knot-tying template on the real recordings of surgeons B-F.

The data is never part of the repository: the tests read the folder named by
``SKILLTRANSFER_JIGSAWS_DIR`` (holding ``Knot_Tying/``) or unpack
``../shared/data/jigsaws/Knot_Tying.tar.xz`` into a temporary folder, and skip otherwise. The
full figures (all 24 trials, leave one surgeon out) are measured by ``skilltransfer demo
jigsaws`` and written in docs/jigsaws.md; here a subset keeps the suite fast.
"""

from __future__ import annotations

import json
import os
import pathlib
import tarfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
ARCHIVE = ROOT.parent / "shared" / "data" / "jigsaws" / "Knot_Tying.tar.xz"
TEMPLATE = ROOT / "examples" / "templates" / "jigsaws_knot_tying.toml"
#: Two trials per surgeon: a quick but honest cross-section.
SUBSET = ("B002", "B003", "C001", "C004", "D002", "D005", "E001", "E003", "F001", "F004")


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> pathlib.Path:
    env = os.environ.get("SKILLTRANSFER_JIGSAWS_DIR")
    if env:
        p = pathlib.Path(env)
        if not (p / "Knot_Tying").is_dir():
            pytest.skip(f"SKILLTRANSFER_JIGSAWS_DIR={env} has no Knot_Tying folder")
        return p
    if not ARCHIVE.is_file():
        pytest.skip(f"no JIGSAWS data: set SKILLTRANSFER_JIGSAWS_DIR or provide {ARCHIVE}")
    out = tmp_path_factory.mktemp("jigsaws")
    with tarfile.open(ARCHIVE, "r:xz") as tar:
        tar.extractall(out, filter="data")
    return out


@pytest.fixture(scope="module")
def trials(data_dir):
    from skilltransfer.pipelines.jigsaws import load_jigsaws_folder

    demos = load_jigsaws_folder(data_dir)
    by = {d.metadata["trial"][-4:]: d for d in demos}
    return [by[k] for k in SUBSET]


def test_template_segments_real_trials_like_the_annotators(trials):
    from skilltransfer.scaffolding import load_template
    from skilltransfer.scaffolding.evaluation import evaluate_segmentation

    tpl = load_template(TEMPLATE)
    rep = evaluate_segmentation(tpl, trials)
    s = rep.summary()
    # Issue 10 targets (>= 80 % accepted, IoU >= 0.6, median boundary error <= 1 s); the
    # baseline template reached 13/24, IoU 0.09 and 4.7 s.
    assert s["acceptance"] >= 0.8, s["rejected"]
    assert s["mean_iou"] >= 0.6, s
    assert s["median_boundary_error_s"] <= 1.0, s
    # The first throw's grasps are found where the annotators put the gesture boundaries.
    assert s["per_tasklet"]["reach_tail"]["median_end_error_s"] < 0.6
    assert s["per_tasklet"]["make_loop"]["median_end_error_s"] < 0.6


def test_cli_evaluate_segmentation_writes_report_and_plots(data_dir, tmp_path, capsys):
    from skilltransfer.cli import main

    kin = data_dir / "Knot_Tying" / "kinematics" / "AllGestures"
    files = [str(kin / f"Knot_Tying_{k}.txt") for k in ("C001", "E003")]
    rc = main(["evaluate", "segmentation", str(TEMPLATE), *files, "--out", str(tmp_path / "ev"), "--quiet"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 2 and summary["accepted"] == 2
    doc = json.loads((tmp_path / "ev" / "report.json").read_text())
    assert {t["plot"] for t in doc["trials"]} == {"Knot_Tying_C001.png", "Knot_Tying_E003.png"}
    assert all((tmp_path / "ev" / t["plot"]).stat().st_size > 10_000 for t in doc["trials"])
    # A bad file is one clear line and exit 2.
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    assert main(["evaluate", "segmentation", str(TEMPLATE), str(bad), "--out", str(tmp_path / "x")]) == 2


def test_learned_knot_executes_shifted_in_the_two_arm_scene(trials):
    """Knowledge base from the accepted real trials, mapped into the scene, instantiated with
    the task frame shifted by (10, 5, 0) mm: inside the trocar limits, no collisions."""
    np = pytest.importorskip("numpy")
    sim = pytest.importorskip("skilltransfer.sim")
    from skilltransfer.pipelines.jigsaws import map_into_scene, scene_mapping, trocar_check
    from skilltransfer.scaffolding import instantiate_task, learn_task, load_template

    tpl = load_template(TEMPLATE)
    T = scene_mapping(trials)
    site = sim.organ_frame_origin(sim.ORGAN_CENTER) + [0.0, 0.0, 0.035]
    res = learn_task(tpl, [map_into_scene(d, T, site) for d in trials])
    assert len(res.accepted) >= 8
    shift = np.array([0.01, 0.005, 0.0])
    T_task = np.eye(4)
    T_task[:3, 3] = site + shift
    inst = instantiate_task(res.knowledge_base, {"task": T_task}, rate_hz=50.0)
    # Rigid: the learned start of the first reach moved with the task frame.
    f = res.knowledge_base.features["reach_suture"]
    assert np.allclose(inst.primitives["reach_suture"].position[0], np.asarray(f["start"]) + site + shift, atol=1e-9)
    check = trocar_check(inst.trajectory)
    assert check["inside"], check
    rep = sim.execute_trajectory(inst.trajectory, scene="two_arm", rate_hz=50.0,
                                 organ_position=tuple(np.asarray(sim.ORGAN_CENTER) + shift))
    assert rep["collisions"]["total"] == 0, rep["collisions"]
    assert rep["interventions"]["total"] == 0


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_segmentation_does_not_depend_on_the_motion_scaling(trials, factor):
    """All tip speeds times a factor (another master-slave scaling): the same primitives. The
    boundaries are gripper events and the one speed threshold used (the rest cut from a
    primitive's start) scales with each arm's median speed (speed_reference_m_s)."""
    from dataclasses import replace

    from skilltransfer import Demonstration
    from skilltransfer.scaffolding import decompose, detect_events, load_template

    tpl = load_template(TEMPLATE)
    for d in trials[:4]:
        base = decompose(tpl, d, detect_events(d, tpl.events)).primitives
        arms = {n: replace(a, position=a.position * factor) for n, a in d.arms.items()}
        sd = Demonstration(arms, d.metadata, d.labels, d.frames)
        got = decompose(tpl, sd, detect_events(sd, tpl.events)).primitives
        for k, p in base.items():
            assert (got[k].t_start, got[k].t_end) == pytest.approx((p.t_start, p.t_end), abs=1e-9), k
