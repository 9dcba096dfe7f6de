"""LASA segmentation job: load shapes, segment each demonstration, plot, summarise.

A small real pipeline exercising the loaders, the plugin registry and the output conventions
(PNG plus machine-readable JSON, atomic writes, progress on stderr).
"""

from __future__ import annotations

import json
import pathlib
import sys
import time
from typing import Sequence

import numpy as np

from .._atomic import atomic_open, atomic_write_text
from .._plotting import new_figure
from ..datasets import lasa
from ..plugins import get_registry

DEFAULT_SHAPES = ("Angle", "GShape", "NShape", "WShape")


def run_lasa_segmentation(
    out_dir: pathlib.Path | str,
    shapes: Sequence[str] = DEFAULT_SHAPES,
    segmenter: str = "velocity_threshold",
    segmenter_params: dict | None = None,
    progress: bool = True,
) -> dict:
    """Segment every demonstration of ``shapes`` and write ``summary.json`` and ``segments.png``.

    Parameters
    ----------
    out_dir : path-like
        Output folder (created).
    shapes : sequence of str
        LASA shape names.
    segmenter : str
        Name of a registered segmenter plugin.
    segmenter_params : dict, optional
        Constructor parameters of the segmenter; the default suits LASA's speeds (tens of mm/s).

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params = segmenter_params if segmenter_params is not None else {"min_speed_m_s": 0.015, "min_path_length_m": 0.005}
    seg = get_registry().create("segmenters", segmenter, **params)
    t0 = time.perf_counter()
    summary: dict = {"job": "lasa_segmentation", "segmenter": segmenter, "params": params, "shapes": {}}
    fig = new_figure(figsize=(4 * len(shapes), 4))
    axes = fig.subplots(1, len(shapes), squeeze=False)
    for k, name in enumerate(shapes):
        if progress:
            print(f"[{k + 1}/{len(shapes)}] segmenting LASA shape {name}", file=sys.stderr, flush=True)
        demos = lasa(name)
        entries = []
        ax = axes[0, k]
        for i, demo in enumerate(demos):
            arm = demo["hand"]
            segments = seg.segment(arm)
            covered = sum(s.n_samples for s in segments) / arm.n_samples
            entries.append({"demo": i, "samples": arm.n_samples, "duration_s": arm.duration,
                            "path_length_m": arm.path_length(), "segments": len(segments),
                            "covered_fraction": covered,
                            "segment_bounds_s": [[s.t_start, s.t_end] for s in segments]})
            p = arm.position * 1e3
            colour = f"C{i}"
            ax.plot(p[:, 0], p[:, 1], color="0.8", lw=1)
            for s in segments:
                ax.plot(p[s.start:s.stop, 0], p[s.start:s.stop, 1], color=colour, lw=1.5)
                ax.plot(*p[[s.start, s.stop - 1]].T, "o", color=colour, ms=3)
        ax.set_title(f"{name}: {np.mean([e['segments'] for e in entries]):.1f} segments/demo")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_aspect("equal")
        summary["shapes"][name] = {"demos": entries,
                                   "mean_segments": float(np.mean([e["segments"] for e in entries])),
                                   "mean_covered_fraction": float(np.mean([e["covered_fraction"] for e in entries]))}
    fig.suptitle(f"LASA demonstrations segmented by '{segmenter}' (colour: demonstration; dots: segment ends; grey: below threshold)")
    fig.tight_layout()
    with atomic_open(out / "segments.png", "wb") as fh:
        fig.savefig(fh, format="png", dpi=100)
    summary["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2))
    if progress:
        print(f"wrote {out / 'summary.json'} and {out / 'segments.png'}", file=sys.stderr)
    return summary
