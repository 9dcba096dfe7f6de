"""Task frames: the insertion frame (eqs. 8-10) and the worktable transformation (eqs. 16-17)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import check_array, check_points
from ..errors import InvalidInputError
from ._pca import principal_axes

__all__ = ["InsertionFrame", "insertion_frame", "to_worktable", "frame_from_normal"]


@dataclass(frozen=True)
class InsertionFrame:
    """The hole task frame recovered from insertion data.

    Attributes
    ----------
    R : ndarray, shape (3, 3)
        Columns: two lateral axes and the insertion axis (pointing *out of* the hole, so depth is
        negative ``ᵗx_3``); the V of eq. (8) reordered.
    origin : ndarray, shape (3,)
        Hole entry point: the insertion line at the contact height [m].
    sigma_v : float
        Mean lateral deviation of eq. (10) [m] over the depth range.
    """

    R: np.ndarray
    origin: np.ndarray
    sigma_v: float

    def to_task(self, points: np.ndarray) -> np.ndarray:
        """ᵗx_i = Vᵀ (x_i - origin), eq. (8) with the origin at the hole entry."""
        return (np.asarray(points, dtype=float) - self.origin) @ self.R


def frame_from_normal(normal: np.ndarray, x_axis_hint: np.ndarray | None = None) -> np.ndarray:
    """A right-handed rotation whose third column is ``normal`` and first is close to the hint."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    h = np.array([1.0, 0.0, 0.0]) if x_axis_hint is None else np.asarray(x_axis_hint, dtype=float)
    h = h - np.dot(h, n) * n
    if np.linalg.norm(h) < 1e-9:
        h = np.array([0.0, 1.0, 0.0]) - n[1] * n
    x = h / np.linalg.norm(h)
    return np.column_stack([x, np.cross(n, x), n])


def insertion_frame(points: np.ndarray, contact_point: np.ndarray, depth_min_m: float,
                    depth_max_m: float, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> InsertionFrame:
    """Insertion task frame from points inside a hole, eqs. (8)-(10).

    The axis is the PCA line of the points whose depth below ``contact_point`` lies in
    (``depth_min_m``, ``depth_max_m``) (D_CH < D < H: below the chamfer, inside the hole),
    eqs. (3)-(5); the data are expressed in that frame, ᵗx_i = V x_i (eq. 8); the lateral
    deviations sigma_vi = ᵗx_i - x̄ (eq. 9) are averaged into sigma_v (eq. 10).

    Raises
    ------
    InvalidInputError
        Fewer than 3 points in the depth range, or a bad range.
    """
    X = check_points(points, "insertion points", dim=3, min_points=3)
    c = check_array(contact_point, "contact_point", shape=(3,))
    if not (0.0 <= depth_min_m < depth_max_m):
        raise InvalidInputError(f"depth range: need 0 <= depth_min_m < depth_max_m, got "
                                f"{depth_min_m}, {depth_max_m}")
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    depth = (c - X) @ up
    sel = X[(depth > depth_min_m) & (depth < depth_max_m)]
    if len(sel) < 3:
        raise InvalidInputError(f"insertion points: {len(sel)} points between depths {depth_min_m} "
                                f"and {depth_max_m} m; need at least 3")
    pa = principal_axes(sel, "insertion points")
    axis = pa.V[:, 0] if np.dot(pa.V[:, 0], up) > 0 else -pa.V[:, 0]
    R = frame_from_normal(axis, pa.V[:, 1])
    # Entry point: the axis line at the contact height.
    mu = np.dot(c - pa.mean, axis)
    origin = pa.mean + mu * axis
    tx = (sel - origin) @ R                     # eq. (8)
    sigma = tx - tx.mean(axis=0)                # eq. (9)
    sigma_v = float(np.mean(np.linalg.norm(sigma[:, :2], axis=1)))   # eq. (10), lateral part
    return InsertionFrame(R, origin, sigma_v)


def to_worktable(points: np.ndarray, R_d: np.ndarray, R_wt: np.ndarray, x_c: np.ndarray,
                 centre_demo: np.ndarray | None = None) -> np.ndarray:
    """Demonstration data into the robot worktable frame, eqs. (16)-(17).

    ᵗx_i = ᵈRᵀ x_i (eq. 16, the demonstration's task-aligned frame; ``centre_demo`` is
    subtracted first when given, which makes the crank centre the task origin), then
    ʷᵗx_i = ʷᵗR ᵗx_i + ᵈx_c (eq. 17 written with ʷᵗR mapping task to worktable axes; the
    paper's ʷᵗRᵀ is the same matrix seen from the other side).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Demonstration positions (motion-capture frame) [m].
    R_d : ndarray, shape (3, 3)
        Task axes in the demonstration frame (columns), e.g. the circle frame of the demo.
    R_wt : ndarray, shape (3, 3)
        The same task axes in the robot worktable frame (from the direct teaching model).
    x_c : ndarray, shape (3,)
        Crank centre in the worktable frame (direct teaching model) [m].
    """
    X = check_points(points, "points", dim=3)
    tx = X - (0.0 if centre_demo is None else np.asarray(centre_demo, dtype=float))
    tx = tx @ np.asarray(R_d, dtype=float)          # eq. (16): rows ᵈRᵀ x_i
    return tx @ np.asarray(R_wt, dtype=float).T + np.asarray(x_c, dtype=float)   # eq. (17)
