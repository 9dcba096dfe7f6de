"""ProMP reproduction of LASA shapes, leave one demonstration out.

For each held-out demonstration a planar ProMP is trained on the other six (phase = normalised
time), conditioned exactly on the held-out start (phase 0) and goal (phase 1), and its mean is
played over the held-out demonstration's duration (temporal scaling: the duration is a task
parameter like start and goal; its speed profile is not used). Measured over the 30 shapes
(docs/promp.md): mean RMSE 5.8 % of the shape's size; with cov_reg = 1e-9 it was 7.9 %, and
10.8 % when also played over the training demonstrations' mean duration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import InvalidInputError
from ..primitives import ProMP, ViaPoint

__all__ = ["ProMPReproduction", "promp_lasa_method", "shape_size"]


@dataclass
class ProMPReproduction:
    """What the method returns (the interface of ``reproduce lasa``)."""

    time: np.ndarray
    position: np.ndarray
    metrics: dict[str, Any] = field(default_factory=dict)


def shape_size(demos: Sequence[Any]) -> float:
    """Size of a LASA shape: the larger side of the bounding box of all its demonstrations [m]."""
    P = np.vstack([d.arms["hand"].position[:, :2] for d in demos])
    return float(np.max(P.max(axis=0) - P.min(axis=0)))


def promp_lasa_method(demos: Sequence[Any], n_basis: int = 25, rate_hz: float = 150.0, cov_reg: float = 1e-5,
                      use_duration: bool = True) -> Callable[[np.ndarray, np.ndarray], ProMPReproduction]:
    """A reproduction method for :func:`skilltransfer.fluid._lasa.reproduce_shape`.

    The returned callable recognises which demonstration it is given (by its positions) and
    trains on the others.
    """
    arms = [d.arms["hand"] for d in demos]
    if len(arms) < 2:
        raise InvalidInputError(f"leave-one-out needs >= 2 demonstrations, got {len(arms)}")
    size = shape_size(demos)

    def method(position: np.ndarray, time: np.ndarray) -> ProMPReproduction:
        held = [k for k, a in enumerate(arms) if a.position.shape == np.shape(position)
                and np.array_equal(a.position, position)]
        if not held:
            raise InvalidInputError("promp: the demonstration to reproduce is not one of the shape's")
        k = held[0]
        train = [a for j, a in enumerate(arms) if j != k]
        pm = ProMP(2, n_basis=n_basis, cov_reg=cov_reg).fit([a.position[:, :2] for a in train],
                                                           [a.time for a in train])
        start, goal = np.asarray(position)[0, :2], np.asarray(position)[-1, :2]
        cond = pm.condition_points([ViaPoint(0.0, start), ViaPoint(1.0, goal)])
        tt = np.asarray(time, dtype=float)
        duration = float(tt[-1] - tt[0]) if use_duration else pm.duration_
        t = np.arange(0.0, duration + 1e-9, 1.0 / rate_hz)
        if duration - t[-1] > 1e-9:  # end exactly at the goal
            t = np.append(t, duration)
        pos = cond.mean(t / duration)
        return ProMPReproduction(t, pos, {"held_out": k, "shape_size_m": size})

    return method
