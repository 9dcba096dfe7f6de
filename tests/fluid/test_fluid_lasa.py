"""LASA handwriting shapes reproduced by the fluid method."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skilltransfer.cli import main
from skilltransfer.datasets import lasa
from skilltransfer.fluid._lasa import reproduction_metrics

def test_metrics_of_the_demonstration_itself_are_zero():
    arm = lasa("Angle")[0].arms["hand"]
    rep = reproduction_metrics(arm.time, arm.position, arm.time - arm.time[0], arm.position)
    assert rep == {"rmse_m": 0.0, "dtw_m": 0.0, "swept_area_m2": 0.0}


def test_reproduce_cli_writes_one_entry_per_demonstration_and_the_mean(tmp_path):
    out, png = tmp_path / "m.json", tmp_path / "m.png"
    assert main(["reproduce", "lasa", "Angle", "--method", "fluid", "--out", str(out), "--plot", str(png)]) == 0
    d = json.loads(out.read_text())
    assert d["shape"] == "Angle" and d["method"] == "fluid"
    assert len(d["demonstrations"]) == 7
    for key in ("rmse_m", "dtw_m", "swept_area_m2", "max_deviation_m", "vortex_captured"):
        assert key in d["mean"]
    assert d["mean"]["rmse_m"] == pytest.approx(np.mean([r["rmse_m"] for r in d["demonstrations"]]))
    assert png.stat().st_size > 10_000


def test_reproduce_cli_unknown_shape_is_a_clean_error(tmp_path, capsys):
    assert main(["reproduce", "lasa", "NoSuchShape", "--out", str(tmp_path / "x.json")]) == 2
    assert "does not exist" in capsys.readouterr().err


# docs/fluid.md, "LASA handwriting dataset" table: means over the 7 demonstrations [mm, mm², mm].
PUBLISHED_ROWS = {  # shape: (RMSE, DTW, swept area, max deviation, end-point error)
    "Angle": (1.30, 245, 21.7, 0.45, 0.29),
    "GShape": (1.72, 347, 41.5, 0.82, 0.41),
    "Sshape": (2.02, 311, 43.8, 0.60, 0.26),
}
# Half a unit of the last printed digit, plus a hair: a change that would alter a printed
# figure fails the test.
TOL = (0.0051, 0.51, 0.051, 0.0051, 0.0051)


def _row(summary) -> tuple[float, ...]:
    m = summary["mean"]
    return (m["rmse_m"] * 1e3, m["dtw_m"] * 1e3, m["swept_area_m2"] * 1e6, m["max_deviation_m"] * 1e3,
            m["end_point_error_m"] * 1e3)


@pytest.mark.parametrize("name", sorted(PUBLISHED_ROWS))
def test_published_lasa_rows(name):
    """Three rows of the docs/fluid.md table, all 7 demonstrations each, to the printed digit."""
    from skilltransfer.fluid._lasa import fluid_method, reproduce_shape

    summary, _ = reproduce_shape(lasa(name), fluid_method)
    got = _row(summary)
    for key, g, want, tol in zip(("rmse", "dtw", "swept", "max_dev", "end"), got, PUBLISHED_ROWS[name], TOL):
        assert abs(g - want) <= tol, (name, key, round(g, 4), want)
    assert summary["mean"]["vortex_captured"] == 0


@pytest.mark.slow
def test_every_lasa_shape_matches_the_published_means():
    """All 30 shapes x 7 demonstrations: the README's LASA figures (mean RMSE 1.67 mm, DTW 317
    mm, swept area 28 mm² (28.1 in docs/fluid.md), max deviation 0.76 mm with the worst shape at
    1.5 mm (BendedLine 1.46), end-point error 0.53 mm, no vortex capture), to the printed digit."""
    from skilltransfer.datasets import lasa_names
    from skilltransfer.fluid._lasa import fluid_method, reproduce_shape

    rows, vortex = {}, 0
    for name in lasa_names():
        summary, _ = reproduce_shape(lasa(name), fluid_method)
        rows[name] = _row(summary)
        vortex += sum(int(r["vortex_captured"]) for r in summary["demonstrations"])
    assert len(rows) == 30 and vortex == 0
    mean = np.mean(list(rows.values()), axis=0)
    for key, g, want, tol in zip(("rmse", "dtw", "swept", "max_dev", "end"), mean, (1.67, 317, 28.1, 0.76, 0.53), TOL):
        assert abs(g - want) <= tol, (key, round(float(g), 4), want)
    worst = max(rows, key=lambda k: rows[k][3])
    assert worst == "BendedLine" and abs(rows[worst][3] - 1.46) <= 0.0051
