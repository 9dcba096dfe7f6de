"""Leave-one-surgeon-out task recognition on JIGSAWS kinematics (CHMM recognizer).

For every surgeon S of the data: train one task per JIGSAWS task (knot tying, needle passing,
suturing) on the trials of the other surgeons, then classify each trial of S as a whole and
online (replayed sample by sample; how early in the trial the task is identified). Writes
``report.json`` with per-trial results, full-trial accuracy and the share of trials identified
correctly within the first third, and ``online.png`` (identification time per trial).
"""

from __future__ import annotations

import json
import pathlib
import re
import sys
import tarfile
import tempfile
import time
from collections.abc import Sequence

import numpy as np

from .._atomic import atomic_open, atomic_write_text
from ..errors import InvalidInputError

__all__ = ["JIGSAWS_TASKS", "find_trials", "run_loso"]

JIGSAWS_TASKS = ("Knot_Tying", "Needle_Passing", "Suturing")
_TRIAL = re.compile(r"^(Knot_Tying|Needle_Passing|Suturing)_([A-Z])(\d{3})$")


def find_trials(root: str | pathlib.Path) -> dict[str, list[tuple[str, pathlib.Path]]]:
    """Kinematics files under ``root`` (unpacked dataset layout): task -> [(surgeon, path)]."""
    out: dict[str, list[tuple[str, pathlib.Path]]] = {t: [] for t in JIGSAWS_TASKS}
    for p in sorted(pathlib.Path(root).glob("*/kinematics/AllGestures/*.txt")):
        m = _TRIAL.match(p.stem)
        if m:
            out[m.group(1)].append((m.group(2), p))
    return out


def unpack(archives: Sequence[pathlib.Path], into: pathlib.Path) -> pathlib.Path:
    """Extract the dataset archives (``*.tar.xz``) into ``into`` (never into the repository)."""
    for a in archives:
        with tarfile.open(a, "r:xz") as tf:
            tf.extractall(into, filter="data")
    return into


def run_loso(data: str | pathlib.Path, out_dir: str | pathlib.Path, *, params: dict | None = None,
             surgeons: Sequence[str] | None = None, online: bool = True, progress: bool = True) -> dict:
    """Leave-one-surgeon-out evaluation; ``data`` is an unpacked folder or one with ``*.tar.xz``."""
    from ..io import load_demonstration
    from ..plugins import get

    data = pathlib.Path(data)
    tmp = None
    if list(data.glob("*.tar.xz")) and not list(data.glob("*/kinematics")):
        tmp = tempfile.TemporaryDirectory(prefix="jigsaws_")
        data = unpack(sorted(data.glob("*.tar.xz")), pathlib.Path(tmp.name))
    trials = find_trials(data)
    if not any(trials.values()):
        raise InvalidInputError(f"{data}: no JIGSAWS kinematics found (expected */kinematics/AllGestures/*.txt)")
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    demos = {(t, s, p.stem): load_demonstration(p) for t, lst in trials.items() for s, p in lst}
    all_s = sorted({s for _, s, _ in demos})
    cls = get("recognizers", "chmm")
    params = dict(params or {})
    rows = []
    t0 = time.perf_counter()
    for held in (surgeons or all_s):
        rec = cls(**params)
        for task in JIGSAWS_TASKS:
            train = [d for (t, s, _), d in demos.items() if t == task and s != held]
            if train:
                rec.fit(task, train)
        for (task, s, name), d in demos.items():
            if s != held:
                continue
            res = rec.classify_online(d) if online else rec.classify(d)
            row = {"trial": name, "surgeon": s, "task": task, "predicted": res.task,
                   "correct": res.task == task, "duration_s": float(d.duration)}
            if online:
                row.update(identified_task=res.identified_task, identified_at_s=res.identified_at_s,
                           identified_fraction=(None if res.identified_at_s is None
                                                else res.identified_at_s / d.duration))
            rows.append(row)
            if progress:
                print(f"loso: held out {held}: {name} -> {res.task}"
                      + (f", online {res.identified_task} at {res.identified_at_s}" if online else ""),
                      file=sys.stderr)
    n = len(rows)
    report = {"job": "recognition_loso", "params": params, "surgeons": all_s, "n_trials": n,
              "full_accuracy": sum(r["correct"] for r in rows) / n, "trials": rows,
              "elapsed_s": time.perf_counter() - t0}
    if online:
        ok = [r for r in rows if r["identified_task"] == r["task"]
              and r["identified_fraction"] is not None and r["identified_fraction"] <= 1 / 3]
        fr = [r["identified_fraction"] for r in rows if r["identified_task"] == r["task"]]
        report["online_within_first_third"] = len(ok) / n
        report["online_correct"] = sum(r["identified_task"] == r["task"] for r in rows) / n
        report["online_fraction_median"] = float(np.median(fr)) if fr else None
        _plot(out, rows)
    atomic_write_text(out / "report.json", json.dumps(report, indent=1) + "\n")
    if tmp is not None:
        tmp.cleanup()
    return report


def _plot(out: pathlib.Path, rows: list[dict]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.5))
    ax = fig.add_subplot(1, 1, 1)
    for i, r in enumerate(rows):
        f = r["identified_fraction"]
        ok = r["identified_task"] == r["task"]
        ax.bar(i, f if f is not None else 1.0, color="tab:green" if ok else "tab:red")
    ax.axhline(1 / 3, color="k", ls="--", lw=0.8)
    ax.set_xlabel("held-out trial")
    ax.set_ylabel("identified at (share of trial)")
    ax.set_title("online identification (green: correct task)")
    with atomic_open(out / "online.png") as fh:
        fig.savefig(fh, format="png", dpi=110)
