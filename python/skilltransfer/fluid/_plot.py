"""PNG plots: velocity field with streamlines, demonstrated path and particle path."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .._atomic import atomic_write_bytes
from .._plotting import new_figure, png_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_instantiation", "plot_cavity", "plot_instantiations"]


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    atomic_write_bytes(path, png_bytes(fig, dpi=110, bbox_inches="tight"))


def _field(ax, inst) -> None:
    g = inst.grid
    nx, ny = g["shape"]
    d, o = g["cell_size"], g["origin"]
    x = o[0] + (np.arange(nx) + 0.5) * d
    y = o[1] + (np.arange(ny) + 0.5) * d
    U, V = g["u"].T, g["v"].T
    speed = np.hypot(U, V)
    ax.imshow(speed, origin="lower", extent=(o[0], o[0] + nx * d, o[1], o[1] + ny * d), cmap="Blues", alpha=0.6)
    if speed.max() > 0:
        ax.streamplot(x, y, U, V, color="0.45", density=1.1, linewidth=0.6, arrowsize=0.6)
    if g["obstacles"].any():
        ax.contourf(x, y, g["obstacles"].T.astype(float), levels=[0.5, 1.5], colors=["0.2"], alpha=0.8)


def plot_instantiations(items: Sequence[Any], path: str | os.PathLike[str], title: str = "") -> None:
    """One panel per instantiation: final flow speed and streamlines, demo and particle paths."""
    n = len(items)
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    fig = new_figure(figsize=(4.2 * cols, 4.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, inst in zip(axes.ravel(), items):
        _field(ax, inst)
        ax.plot(inst.demo_points[:, 0], inst.demo_points[:, 1], "k--", lw=1.2, label="demonstration")
        ax.plot(inst.position[:, 0], inst.position[:, 1], "r-", lw=1.4, label="particle")
        ax.plot(*inst.demo_points[-1], "ko", ms=4)
        m = inst.metrics
        ax.set_title(f"max dev {m['max_deviation_m'] * 1e3:.2f} mm, end {m['end_point_error_m'] * 1e3:.2f} mm"
                     + (" VORTEX" if m["vortex_captured"] else ""), fontsize=8)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title)
    _save(fig, path)


def plot_instantiation(inst: Any, path: str | os.PathLike[str], title: str = "") -> None:
    """Velocity field (final state) with streamlines, demonstrated path and particle path."""
    plot_instantiations([inst], path, title)


def plot_cavity(result: Any, path: str | os.PathLike[str]) -> None:
    """Centre-line profiles against Ghia et al. (1982) and the final streamlines."""
    from ._cavity import GHIA_RE, ghia_table

    fig = new_figure(figsize=(10, 4.5))
    a1, a2 = fig.subplots(1, 2)
    a1.plot(result.u, result.y, "b-", label="u(0.5, y)")
    a1.plot(result.v, result.x, "g-", label="v(x, 0.5) vs x")
    if int(result.re) == result.re and int(result.re) in GHIA_RE:
        t = ghia_table(int(result.re))
        a1.plot(t["u"], t["y"], "bo", ms=4, mfc="none", label="Ghia u")
        a1.plot(t["v"], t["x"], "gs", ms=4, mfc="none", label="Ghia v")
    a1.set_xlabel("velocity")
    a1.set_ylabel("y (u) / x (v)")
    a1.legend(fontsize=8)
    a1.set_title(f"Re = {result.re:g}, {result.grid}x{result.grid}")
    s = result.solver
    n = result.grid
    c = (np.arange(n) + 0.5) / n
    U, V = np.asarray(s.u_centres()).T, np.asarray(s.v_centres()).T
    a2.streamplot(c, c, U, V, density=1.4, linewidth=0.6, color=np.hypot(U, V), cmap="viridis")
    a2.set_aspect("equal")
    a2.set_xlim(0, 1)
    a2.set_ylim(0, 1)
    a2.set_title("streamlines")
    _save(fig, path)
