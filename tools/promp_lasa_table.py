"""The LASA table of docs/promp.md: ProMP leave one demonstration out on all 30 shapes, with each
shape's settings chosen on the other 29 (leave one shape out), next to the fluid method.

    nice -n 10 .venv/bin/python tools/promp_lasa_table.py --out out/promp_lasa.json [--no-fluid]

Prints the markdown table; writes every shape's ``reproduce_shape`` summary and the candidate
scores to the JSON (atomic). About 2 min for the ProMP part on an idle 2-core machine, plus the
fluid runs.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from dataclasses import asdict

import numpy as np

from skilltransfer._atomic import atomic_write_text
from skilltransfer.datasets import lasa, lasa_names
from skilltransfer.fluid._lasa import fluid_method, reproduce_shape
from skilltransfer.pipelines.promp_lasa import DEFAULT_GRID, leave_one_shape_out, loo_scores, promp_lasa_method


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, required=True)
    ap.add_argument("--no-fluid", action="store_true", help="skip the fluid column")
    args = ap.parse_args(argv)
    names = lasa_names()
    S = np.empty((len(names), len(DEFAULT_GRID)))
    for i, nm in enumerate(names):
        S[i] = loo_scores(lasa(nm))
        print(f"  scores {i + 1}/{len(names)} {nm}", file=sys.stderr, flush=True)
    chosen = leave_one_shape_out(S)
    rows, doc = [], {"grid": [asdict(c) for c in DEFAULT_GRID], "scores_pct": S.tolist(), "shapes": {}}
    for i, nm in enumerate(names):
        demos = lasa(nm)
        cfg = DEFAULT_GRID[chosen[i]]
        summary, _ = reproduce_shape(demos, promp_lasa_method(demos, config=cfg))
        entry = {"config": asdict(cfg), "promp": summary}
        if not args.no_fluid:
            entry["fluid"] = reproduce_shape(demos, fluid_method)[0]
        doc["shapes"][nm] = entry
        m = summary["mean"]
        fl = f"{entry['fluid']['mean']['rmse_pct_of_size']:.2f}" if "fluid" in entry else "–"
        rows.append((nm, m["extent_m"] * 1e3, fl, m["rmse_m"] * 1e3, m["rmse_pct_of_size"], m["dtw_m"] * 1e3,
                     m["swept_area_m2"] * 1e6, f"{cfg.n_basis} / {cfg.cov_reg:g} / {'yes' if cfg.start_velocity else 'no'}"))
        print(f"  {nm}: {m['rmse_pct_of_size']:.2f} %", file=sys.stderr, flush=True)
    atomic_write_text(args.out, json.dumps(doc, indent=1))
    print("| shape | extent mm | fluid RMSE % (own demo) | ProMP LOO RMSE mm | ProMP LOO RMSE % | DTW mm | "
          "swept area mm² | basis / cov_reg / start velocity |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:.1f} | {r[2]} | {r[3]:.2f} | {r[4]:.2f} | {r[5]:.0f} | {r[6]:.1f} | {r[7]} |")
    pct = np.array([r[4] for r in rows])
    fl = [float(r[2]) for r in rows if r[2] != "–"]
    print(f"| **mean** | {np.mean([r[1] for r in rows]):.1f} | {np.mean(fl):.2f} | {np.mean([r[3] for r in rows]):.2f} | "
          f"{pct.mean():.2f} | {np.mean([r[5] for r in rows]):.0f} | {np.mean([r[6] for r in rows]):.1f} | |"
          if fl else f"| **mean** | | | | {pct.mean():.2f} | | | |")
    print(f"\nProMP: {int((pct <= 4).sum())} of {len(pct)} shapes within 4 %; worst {names[int(np.argmax(pct))]} "
          f"{pct.max():.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
