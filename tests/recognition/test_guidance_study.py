"""The guidance study job on a small scale: report layout, recognition engaged, plots."""

from __future__ import annotations

import json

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
