"""Segments: the end-to-end wall time of a campaign that is interrupted and resumed."""

from __future__ import annotations

import json

import pytest

from skilltransfer.experiments import Campaign, LocalExecutor, grid, run_campaign
from skilltransfer.experiments._segments import (
    HEARTBEAT_S, SEGMENTS, SegmentLog, read_jsonl, summarise_segments,
)

TOY = "skilltransfer.experiments.examples:noisy_quadratic"


class _Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_segment_events_heartbeat_and_wall_time(tmp_path):
    clock = _Clock()
    log = SegmentLog(tmp_path, {"kind": "local", "workers": 2}, to_run=5, skipped=3, clock=clock)
    for dt in (10.0, 10.0, 15.0, 1.0, 1.0):  # a heartbeat once HEARTBEAT_S (30 s) has passed
        clock.t += dt
        log.run_finished()
    clock.t += 4.0
    log.close()
    ev = read_jsonl(tmp_path / SEGMENTS)
    assert [e["event"] for e in ev] == ["start", "progress", "end"]
    assert ev[1]["done"] == 3 and ev[1]["t_unix"] == 1035.0 and ev[2]["done"] == 5
    assert ev[0]["to_run"] == 5 and ev[0]["skipped"] == 3 and ev[0]["host"]["cores"] >= 1
    assert ev[0]["utc"] == "1970-01-01T00:16:40+00:00"
    s = summarise_segments(ev)
    assert s["wall_s"] == pytest.approx(41.0) and s["runs"] == 5 and s["segments"][0]["ended"]
    assert s["runs_per_s"] == pytest.approx(5 / 41.0)
    # the next call on the same folder is segment 2
    assert SegmentLog(tmp_path, {}, 1, 8, clock=clock).index == 2


def test_killed_segment_counts_up_to_its_last_heartbeat(tmp_path):
    clock = _Clock()
    log = SegmentLog(tmp_path, {"kind": "ray"}, to_run=100, skipped=0, clock=clock)
    for _ in range(10):
        clock.t += HEARTBEAT_S / 3
        log.run_finished()
    # killed here: no end event, the file is left as a SIGKILL would leave it
    with open(tmp_path / SEGMENTS, "a") as f:
        f.write('{"segment": 1, "event": "progr')  # a torn last line
    clock.t += 500.0
    log2 = SegmentLog(tmp_path, {"kind": "ray"}, to_run=90, skipped=10, clock=clock)
    clock.t += 20.0
    log2.run_finished()
    log2.close(interrupted="KeyboardInterrupt")
    s = summarise_segments(read_jsonl(tmp_path / SEGMENTS))
    first, second = s["segments"]
    assert not first["ended"] and first["runs"] == 9 and first["wall_s"] == pytest.approx(90.0)
    assert second["ended"] and second["interrupted"] == "KeyboardInterrupt" and second["wall_s"] == pytest.approx(20.0)
    assert s["wall_s"] == pytest.approx(110.0) and s["runs"] == 10 and s["n_segments"] == 2


def test_a_torn_journal_line_does_not_swallow_the_next_record(tmp_path):
    from skilltransfer.experiments import read_journal
    from skilltransfer.experiments._segments import AppendOnlyJsonl

    (tmp_path / "runs.jsonl").write_text('{"run_id": "a"}\n{"run_id": "b", "y"')  # killed mid-write
    j = AppendOnlyJsonl(tmp_path / "runs.jsonl")
    j.append({"run_id": "c"})
    j.close()
    assert [r["run_id"] for r in read_journal(tmp_path / "runs.jsonl")] == ["a", "c"]


def test_resumed_campaign_sums_its_segments(tmp_path):
    runs = grid({"x": [0.0, 1.0, 2.0, 3.0], "fail": [False]}, seeds=[1, 2])
    first = run_campaign(Campaign("toy", TOY, runs[:5]), tmp_path, executor=LocalExecutor(1), progress=False)
    res = run_campaign(Campaign("toy", TOY, runs), tmp_path, executor=LocalExecutor(1), progress=False)
    seg = res.summary["segments"]
    assert seg["n_segments"] == 2 and [g["runs"] for g in seg["segments"]] == [5, 3]
    assert all(g["ended"] and g["executor"] == "local" for g in seg["segments"])
    assert seg["wall_s"] == pytest.approx(first.summary["segments"]["wall_s"] + seg["segments"][1]["wall_s"])
    assert json.loads((tmp_path / "summary.json").read_text())["segments"]["runs"] == 8
    # nothing left to do: no new segment
    again = run_campaign(Campaign("toy", TOY, runs), tmp_path, executor=LocalExecutor(1), progress=False)
    assert again.summary["segments"]["n_segments"] == 2


def test_interrupted_campaign_records_its_end(tmp_path, monkeypatch):
    runs = grid({"x": [0.0, 1.0, 2.0], "fail": [False]}, seeds=[1])

    class Boom:
        def describe(self):
            return {"kind": "boom"}

        def map(self, function, todo, *, preload=()):
            from skilltransfer.experiments import execute_run
            yield execute_run(function, todo[0].run_id, todo[0].params, todo[0].seed)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(Campaign("toy", TOY, runs), tmp_path, executor=Boom(), progress=False)
    ev = read_jsonl(tmp_path / SEGMENTS)
    assert [e["event"] for e in ev] == ["start", "end"]
    assert ev[-1]["interrupted"] == "KeyboardInterrupt" and ev[-1]["done"] == 1
    res = run_campaign(Campaign("toy", TOY, runs), tmp_path, executor=LocalExecutor(1), progress=False)
    assert res.skipped == 1 and res.summary["segments"]["runs"] == 3
