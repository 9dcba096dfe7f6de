"""Lid-driven cavity: a steady state needs converged pressure steps and a minimum simulated time;
long runs show progress and the stability-bound time step; an impossible budget is refused."""

from __future__ import annotations

import pytest
from skilltransfer.cli import main
from skilltransfer.errors import InvalidInputError
from skilltransfer.fluid import lid_driven_cavity


def test_unconverged_pressure_steps_are_never_steady():
    # SOR with an unreachable tolerance never converges; the change criterion alone (a huge
    # tolerance) would call the first step steady, as it did before.
    res = lid_driven_cavity(100, 16, t_end=1.5, steady_tol=1e9, sor_tol=1e-15, sor_max_iter=30)
    assert res.sor_unconverged_steps == res.steps > 0
    assert not res.steady and res.t_end == pytest.approx(1.5)


def test_no_steady_state_before_the_minimum_time():
    res = lid_driven_cavity(100, 16, t_end=5.0, steady_tol=1e9)
    assert res.steady
    assert 1.0 <= res.t_end < 1.2  # declared at the first converged step past one lid passage
    res = lid_driven_cavity(100, 16, t_end=5.0, steady_tol=1e9, min_time=2.5)
    assert res.steady and 2.5 <= res.t_end < 2.7


def test_impossible_budget_is_refused_up_front_with_the_estimate(capsys, tmp_path):
    # Re = 0.001 on 64x64: the diffusive bound dt = tau * Re h^2 / 4 = 3.05e-8 s (closed form),
    # so t_end = 30 needs 30 / dt = 983,040,000 steps.
    with pytest.raises(InvalidInputError, match=r"dt = 3\.05e-08 s, so t_end = 30 needs at least ([\d,]+) steps") as e:
        lid_driven_cavity(0.001, 64)
    import re

    steps = int(re.search(r"at least ([\d,]+) steps", str(e.value)).group(1).replace(",", ""))
    assert abs(steps - 30 / (0.5 * 0.001 / 64**2 / 4)) <= 1
    assert main(["fluid", "cavity", "--re", "0.001", "--grid", "64", "--out", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err
    assert "needs at least" in err and "budget" in err and not (tmp_path / "c.json").exists()
    # Re = 1e9: t_end defaults to Re/10 = 1e8, which no budget covers.
    with pytest.raises(InvalidInputError, match="needs at least"):
        lid_driven_cavity(1e9, 64)


def test_wall_time_budget():
    with pytest.raises(InvalidInputError, match=r"take about \d+ s, more than the budget of 0\.001 s"):
        lid_driven_cavity(100, 32, t_end=30.0, max_wall_s=0.001)


def test_progress_reports_the_stability_bound_time_step(capsys, tmp_path):
    seen = []
    res = lid_driven_cavity(100, 16, t_end=2.0, steady_tol=0.0, progress=seen.append, progress_every_s=0.0)
    assert len(seen) >= 2 and seen[-1]["t"] == pytest.approx(res.t_end)
    assert seen[-1]["steps"] == res.steps and seen[-1]["dt"] > 0 and seen[-1]["steps_estimate"] <= res.steps
    assert main(["fluid", "cavity", "--re", "100", "--grid", "16", "--t-end", "0.5",
                 "--out", str(tmp_path / "c.json")]) == 0
    err = capsys.readouterr().err
    assert "(stability bound)" in err and "NOT steady" in err
