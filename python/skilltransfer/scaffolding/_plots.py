"""Figures of the knot job: detected events (Figs. 6/10), segmentation (Fig. 13), instantiation."""

from __future__ import annotations

import pathlib
from collections.abc import Mapping

import numpy as np

from .._atomic import atomic_open
from .._plotting import new_figure
from ..demonstration import Demonstration
from ._decomposition import Decomposition
from ._events import Event, filtered_speed

EVENT_STYLE = {
    "movement_cluster": ("tab:green", "o"),
    "gripper_close": ("tab:red", "v"),
    "gripper_open": ("tab:orange", "^"),
    "force_onset": ("tab:purple", ">"),
    "force_release": ("tab:brown", "<"),
    "pause": ("tab:cyan", "s"),
    "hands_closed": ("tab:pink", "D"),
    "hands_open": ("tab:olive", "d"),
}


def _save(fig, path: pathlib.Path) -> None:
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=90)


def plot_events(demo: Demonstration, smoothed: Demonstration, events: list[Event], path: pathlib.Path,
                title: str = "") -> None:
    """Speed of every arm with its detected events, and the left path raw vs smoothed in 3-D."""
    from matplotlib.lines import Line2D

    arms = demo.arm_names
    fig = new_figure(figsize=(15, 3.0 * len(arms)))
    gs = fig.add_gridspec(len(arms), 2, width_ratios=[1.6, 1])
    for r, name in enumerate(arms):
        ax = fig.add_subplot(gs[r, 0])
        arm = demo[name]
        ax.plot(arm.time, arm.speed() * 1e3, color="0.8", lw=0.6, label="raw speed")
        ax.plot(arm.time, filtered_speed(arm, 0.05) * 1e3, color="k", lw=1.0, label="filtered speed")
        if arm.gripper_closed is not None:
            gt = arm.gripper_time if arm.gripper_time is not None else arm.time
            ax.fill_between(gt, 0, ax.get_ylim()[1] * 0.05, where=arm.gripper_closed, color="tab:red",
                            alpha=0.4, step="post", label="gripper closed")
        if arm.force is not None and np.linalg.norm(arm.force, axis=1).max() > 0.5:
            ax2 = ax.twinx()
            ft = arm.force_time if arm.force_time is not None else arm.time
            ax2.plot(ft, np.linalg.norm(arm.force, axis=1), color="tab:purple", lw=0.7, alpha=0.7)
            ax2.set_ylabel("|F| [N]", color="tab:purple")
        top = ax.get_ylim()[1]
        for e in events:
            if e.arm != name:
                continue
            c, m = EVENT_STYLE.get(e.type, ("k", "x"))
            if e.type == "pause":  # an interval event: shade rest from its start to its end
                ax.axvspan(e.time, e.t_end, color=c, alpha=0.15, lw=0)
            ax.axvline(e.time, color=c, lw=0.8, alpha=0.8)
            ax.plot([e.time], [top * 0.92], marker=m, color=c, ms=7, ls="none")
        ax.set_ylabel(f"{name}\nspeed [mm/s]")
        if r == 0:
            handles = [Line2D([], [], color=c, marker=m, ls="none", label=k) for k, (c, m) in EVENT_STYLE.items()]
            ax.legend(handles=handles, ncol=6, fontsize=7, loc="upper left", bbox_to_anchor=(0, 1.25))
    ax.set_xlabel("time [s]")
    ax3 = fig.add_subplot(gs[:, 1], projection="3d")
    arm, sm = demo["left"] if "left" in demo.arms else demo[arms[0]], None
    sm = smoothed[arm.name]
    p, q = arm.position * 1e3, sm.position * 1e3
    ax3.plot(*p.T, color="0.6", lw=0.6, label="recorded (tremor)")
    ax3.plot(*q.T, color="tab:blue", lw=1.2, label="event-aware spline")
    for e in events:
        if e.arm != arm.name or e.type == "pause":
            continue
        c, m = EVENT_STYLE.get(e.type, ("k", "x"))
        i = int(np.clip(np.searchsorted(sm.time, e.time), 0, sm.n_samples - 1))
        ax3.scatter(*q[i], color=c, marker=m, s=50, depthshade=False)
    ax3.set_title(f"{arm.name} tip: events as breakpoints (Fig. 6)")
    ax3.set_xlabel("x [mm]")
    ax3.set_ylabel("y [mm]")
    ax3.set_zlabel("z [mm]")
    ax3.legend(fontsize=8)
    fig.suptitle(title or "Detected events (Fig. 10)")
    fig.tight_layout()
    _save(fig, path)


def plot_segmentation(smoothed: Demonstration, dec: Decomposition, events: list[Event], path: pathlib.Path,
                      title: str = "") -> None:
    """Per arm: the smoothed coordinates over time, primitives shaded by tasklet, chunks grey."""
    arms = list(dec.chunks)
    fig = new_figure(figsize=(14, 2.6 * len(arms)))
    axes = fig.subplots(len(arms), 1, sharex=True, squeeze=False)
    colours = {tid: f"C{i}" for i, tid in enumerate(dec.primitives)}
    for ax, name in zip(axes[:, 0], arms):
        arm = smoothed[name]
        for j, lab in enumerate("xyz"):
            ax.plot(arm.time, (arm.position[:, j] - arm.position[0, j]) * 1e3, lw=1.0, color=f"C{7 + j}",
                    label=f"{lab} - {lab}0")
        for c in dec.chunks[name]:
            if c.duration > 0:
                ax.axvspan(c.t_start, c.t_end, color="0.85", alpha=0.5, lw=0)
        for tid, p in dec.primitives.items():
            if p.arm != name:
                continue
            ax.axvspan(p.t_start, p.t_end, color=colours[tid], alpha=0.25, lw=0)
            ax.text(0.5 * (p.t_start + p.t_end), 0.96, tid, transform=ax.get_xaxis_transform(), ha="center",
                    va="top", fontsize=8, color=colours[tid], weight="bold")
        for e in events:
            if e.arm == name:
                c, m = EVENT_STYLE.get(e.type, ("k", "x"))
                ax.plot([e.time], [0], marker=m, color=c, ms=6, ls="none", transform=ax.get_xaxis_transform(),
                        clip_on=False)
        ax.set_ylabel(f"{name}\n[mm]")
        ax.legend(fontsize=7, loc="lower left")
    axes[-1, 0].set_xlabel("time [s]  (shaded: primitives P_i; grey: chunk sections X_i; markers: events)")
    fig.suptitle(title or "Segmentation into tasklets (eqs. 3-5, Fig. 13)")
    fig.tight_layout()
    _save(fig, path)


def plot_instantiation(traj: Demonstration, schedule: Mapping[str, Mapping], nominal: Mapping[str, np.ndarray],
                       organ_demo: np.ndarray, organ_new: np.ndarray, path: pathlib.Path, title: str = "") -> None:
    """The instantiated multi-arm trajectory in 3-D with the nominal primitive shapes."""
    from matplotlib.lines import Line2D

    fig = new_figure(figsize=(13, 6))
    views = [(25, -60), (80, -90)]
    arm_col = {"left": "tab:blue", "right": "tab:red", "assistant": "tab:green"}
    for k, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        for name, arm in traj.arms.items():
            col = arm_col.get(name, "k")
            ax.plot(*(arm.position * 1e3).T, color=col, lw=0.6, alpha=0.5)
            for tid, s in schedule.items():
                if s["arm"] != name:
                    continue
                m = (arm.time >= s["t_start"] - 1e-9) & (arm.time <= s["t_end"] + 1e-9)
                ax.plot(*(arm.position[m] * 1e3).T, color=col, lw=2.0)
        for tid, shape in nominal.items():
            ax.plot(*(shape * 1e3).T, "k--", lw=0.8)
        ax.scatter(*(organ_demo * 1e3), color="0.5", marker="x", s=60)
        ax.scatter(*(organ_new * 1e3), color="k", marker="*", s=90)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
    handles = [Line2D([], [], color=c, lw=2, label=f"{a} (thick: primitives)") for a, c in arm_col.items()]
    handles += [Line2D([], [], color="k", ls="--", label="ground-truth nominal shapes"),
                Line2D([], [], color="0.5", marker="x", ls="none", label="organ top (demos)"),
                Line2D([], [], color="k", marker="*", ls="none", label="organ top (new)")]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8)
    fig.suptitle(title or "Instantiated knot at the shifted organ")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    _save(fig, path)
