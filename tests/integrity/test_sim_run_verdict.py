"""``sim run``: the organ goes where the trajectory was instantiated, and an execution that did
not follow the trajectory is reported as a failure (exit 1 and a ``sim: FAILED`` line)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pybullet")

from skilltransfer import ArmRecording, Demonstration  # noqa: E402
from skilltransfer.cli import main  # noqa: E402
from skilltransfer.cli._sim import organ_position_from_frames  # noqa: E402
from skilltransfer.io import save_demonstration  # noqa: E402


def _into_organ(frames=None) -> Demonstration:
    """The right tip driven 2 cm into the default organ's top (the safety filter holds it back)."""
    t = np.arange(76) / 50.0
    pos = np.column_stack([np.linspace(-0.02, 0.02, t.size), np.zeros(t.size), np.linspace(0.11, 0.06, t.size)])
    return Demonstration({"right": ArmRecording(time=t, position=pos)}, {"task": "probe", "frames": frames or {}})


def _above_organ(frames=None) -> Demonstration:
    t = np.arange(51) / 50.0
    pos = np.column_stack([0.01 * np.sin(t), np.zeros(t.size), 0.11 + 0.005 * t])
    return Demonstration({"right": ArmRecording(time=t, position=pos)}, {"task": "hover", "frames": frames or {}})


def _run(tmp_path, demo, *extra):
    path = save_demonstration(demo, tmp_path / "traj.npz")
    return main(["sim", "run", str(path), "--scene", "two_arm", "--out", str(tmp_path / "out"), *extra])


def test_execution_that_did_not_follow_is_a_failure(tmp_path, capsys):
    assert _run(tmp_path, _into_organ()) == 1
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert summary["collisions"] == 0 and summary["interventions"] > 0  # kept safe ...
    assert summary["tracking_error_max_m"]["right"] > 0.01            # ... but not on the trajectory
    assert not summary["followed_trajectory"]
    line = next(ln for ln in cap.err.splitlines() if ln.startswith("sim: FAILED"))
    assert "did not follow the trajectory" in line and "tracking error up to" in line and "interventions" in line


def test_thresholds_are_settable(tmp_path, capsys):
    assert _run(tmp_path, _into_organ(), "--max-tracking-error", "100", "--max-interventions", "100000") == 0
    assert json.loads(capsys.readouterr().out)["followed_trajectory"]


def test_followed_trajectory_exits_0(tmp_path, capsys):
    assert _run(tmp_path, _above_organ()) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["failures"] == [] and "sim: OK" in cap.err


def test_organ_is_placed_from_the_trajectory_frame(tmp_path, capsys):
    # instantiate writes metadata["frames"]["organ"] as x, y, z, rx, ry, rz: the organ's top.
    frames = {"world": [0.0] * 6, "organ": [0.01, -0.005, 0.07, 0.0, 0.0, 0.0]}
    assert organ_position_from_frames(_above_organ(frames))[0] == pytest.approx((0.01, -0.005, 0.03))
    _run(tmp_path, _above_organ(frames), "--max-tracking-error", "100", "--max-interventions", "100000")
    summary = json.loads(capsys.readouterr().out)
    assert summary["organ_position"] == pytest.approx([0.01, -0.005, 0.03])
    assert summary["organ_position_from"] == "the trajectory's metadata frames"
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["organ_position"] == pytest.approx([0.01, -0.005, 0.03])  # the scene used it


def test_organ_position_option_overrides(tmp_path, capsys):
    frames = {"organ": [0.01, -0.005, 0.07]}
    _run(tmp_path, _above_organ(frames), "--organ-position", "0", "0", "0.02",
         "--max-tracking-error", "100", "--max-interventions", "100000")
    summary = json.loads(capsys.readouterr().out)
    assert summary["organ_position"] == pytest.approx([0.0, 0.0, 0.02])
    assert summary["organ_position_from"] == "--organ-position"


def test_no_organ_frame_uses_the_default_and_says_so(tmp_path, capsys):
    _run(tmp_path, _above_organ())
    cap = capsys.readouterr()
    assert json.loads(cap.out)["organ_position"] == pytest.approx([0.0, 0.0, 0.04])
    assert "scene default (no organ frame in the trajectory)" in cap.err


def test_organ_from_the_demonstration_frames():
    """Trajectories written by instantiate carry the organ as a named 4x4 frame (platform contracts)."""
    T = np.eye(4)
    T[:3, 3] = [0.03, 0.01, 0.08]
    demo = _above_organ().with_frames(organ=T)
    assert organ_position_from_frames(demo) == (pytest.approx((0.03, 0.01, 0.04)), "the trajectory's frames")
