"""Constrained lateral vs vertical motion by the windowed deviation test (eqs. 11-14)."""

from __future__ import annotations

import numpy as np

from ..validation import check_points, check_positive
from ..errors import InvalidInputError

__all__ = ["windowed_deviation", "classify_constrained_motion", "LATERAL", "VERTICAL", "STATIC"]

LATERAL = "lateral"     # eq. (13): cranking
VERTICAL = "vertical"   # eq. (14): insertion / extraction
STATIC = "static"       # neither test fires


def windowed_deviation(task_points: np.ndarray, window: int) -> np.ndarray:
    """Sum of squared deviations per axis over consecutive windows, eqs. (11)-(12).

    For the window i = k_e .. k_e + l (``window = l + 1`` samples), eq. (11) gives the mean x̄_j
    and eq. (12) the sum of |x_ji^2 - x̄_j^2|. We evaluate eq. (12) on coordinates taken
    relative to the window's first sample, and subtract the window mean before squaring, which
    makes the statistic independent of where the task-frame origin lies:
    ΣΔx_j = Σ_i (x_ji - x̄_j)^2 (the literal form equals this when x̄_j = 0).

    Parameters
    ----------
    task_points : ndarray, shape (n, 3)
        Positions in the task frame ᵗx (eq. 8) [m].
    window : int
        Samples per window (l + 1), >= 2.

    Returns
    -------
    ndarray, shape (n_windows, 3)
        ΣΔᵗx_1, ΣΔᵗx_2, ΣΔᵗx_3 per window [m^2]; window w covers samples
        ``w * window .. (w + 1) * window - 1``.
    """
    X = check_points(task_points, "task_points", dim=3, min_points=1)
    if int(window) < 2:
        raise InvalidInputError(f"window: must be >= 2 samples, got {window!r}")
    w = int(window)
    n = (len(X) // w) * w
    if n == 0:
        return np.zeros((0, 3))
    blocks = X[:n].reshape(-1, w, 3)
    mean = blocks.mean(axis=1, keepdims=True)        # eq. (11)
    return np.abs((blocks - mean) ** 2).sum(axis=1)   # eq. (12), centred


def classify_constrained_motion(task_points: np.ndarray, window: int, W: float, W_z: float) -> list[str]:
    """Label each window lateral (eq. 13), vertical (eq. 14) or static.

    (13): (ΣΔᵗx_1 >= W or ΣΔᵗx_2 >= W) and ΣΔᵗx_3 <= W_z  -> constrained lateral motion
    (14): (ΣΔᵗx_1 <  W or ΣΔᵗx_2 <  W) and ΣΔᵗx_3 >  W_z  -> constrained vertical motion

    Parameters
    ----------
    task_points : ndarray, shape (n, 3)
        Constrained-segment positions in the insertion frame [m].
    window : int
        Samples per window.
    W, W_z : float
        Thresholds [m^2]; the paper sets them from sigma_v (e.g. ``window * (k sigma_v)^2``).
    """
    check_positive(W, "W")
    check_positive(W_z, "W_z")
    d = windowed_deviation(task_points, window)
    out = []
    for dx, dy, dz in d:
        if (dx >= W or dy >= W) and dz <= W_z:
            out.append(LATERAL)
        elif (dx < W or dy < W) and dz > W_z:
            out.append(VERTICAL)
        else:
            out.append(STATIC)
    return out
