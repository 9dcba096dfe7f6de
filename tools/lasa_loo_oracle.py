"""A hindsight bound for LASA leave-one-out: how close do the *other six* demonstrations come?

For each held-out demonstration, every other demonstration of the shape is put on its clock
(normalised time) and shifted linearly so that it starts at the held-out start and ends at its
goal (what conditioning on start and goal does to a single sample). The best of the six, chosen
knowing the answer, is a prediction no start/goal-conditioned method can be sure to beat; the
mean of the six is the naive prediction. Both in % of the held-out demonstration's extent, the
``rmse_pct_of_size`` of ``reproduce lasa`` (docs/promp.md, "Why 4 % is out of reach").

    .venv/bin/python tools/lasa_loo_oracle.py
"""

from __future__ import annotations

import numpy as np

from skilltransfer.datasets import lasa, lasa_names
from skilltransfer.fluid._lasa import extent
from skilltransfer.metrics import rmse


def shape_bounds(name: str) -> tuple[float, float]:
    """(best single other demonstration, mean of the others) in % of extent, averaged over folds."""
    arms = [d.arms["hand"] for d in lasa(name)]
    best, mean = [], []
    for k, held in enumerate(arms):
        u = (held.time - held.time[0]) / (held.time[-1] - held.time[0])
        p = held.position[:, :2]
        cands = []
        for j, other in enumerate(arms):
            if j == k:
                continue
            v = (other.time - other.time[0]) / (other.time[-1] - other.time[0])
            q = np.column_stack([np.interp(u, v, other.position[:, i]) for i in range(2)])
            q += np.outer(1.0 - u, p[0] - q[0]) + np.outer(u, p[-1] - q[-1])
            cands.append(q)
        size = extent(held.position)
        best.append(100.0 * min(rmse(q, p) for q in cands) / size)
        mean.append(100.0 * rmse(np.mean(cands, axis=0), p) / size)
    return float(np.mean(best)), float(np.mean(mean))


def main() -> int:
    rows = [(n, *shape_bounds(n)) for n in lasa_names()]
    print("| shape | best other demo % (hindsight) | mean of the others % |\n|---|---|---|")
    for n, b, m in rows:
        print(f"| {n} | {b:.2f} | {m:.2f} |")
    print(f"\nbest other demo <= 4 %: {sum(b <= 4 for _, b, _ in rows)} of {len(rows)}; "
          f"mean of the others <= 4 %: {sum(m <= 4 for _, _, m in rows)} of {len(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
