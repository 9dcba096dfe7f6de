"""Crank circle fit and projection onto the fitted circle (eqs. 15, 18-22)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..validation import check_array, check_points
from ._frames import frame_from_normal
from ._pca import principal_axes

__all__ = ["Circle", "fit_circle", "circle_angles", "project_onto_circle"]


@dataclass(frozen=True)
class Circle:
    """A circle in space.

    Attributes
    ----------
    centre : ndarray, shape (3,)
        x_c [m].
    radius : float
        r [m].
    normal : ndarray, shape (3,)
        Unit normal n̂ of the plane (eq. 15); angles are counter-clockwise about it.
    """

    centre: np.ndarray
    radius: float
    normal: np.ndarray

    def point(self, u_hat: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Eq. (22): x = r cos(theta) û + r sin(theta) n̂ × û + x_c, shape (k, 3)."""
        th = np.atleast_1d(np.asarray(theta, dtype=float))
        v_hat = np.cross(self.normal, u_hat)                      # eq. (19)
        return (self.radius * (np.cos(th)[:, None] * u_hat + np.sin(th)[:, None] * v_hat)
                + self.centre)


def fit_circle(points: np.ndarray, up: np.ndarray | None = None) -> Circle:
    """Least-squares circle through 3-D points.

    The plane normal is V(sigma_min) of the PCA, eq. (15); in that plane the centre and radius
    minimise the geometric error sum (|p_i - c| - r)^2, started from the algebraic (Kasa) fit
    and refined with :func:`scipy.optimize.least_squares`.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Points on (an arc of) the circle [m]; at least 3.
    up : ndarray, shape (3,), optional
        Orient the normal along this vector.
    """
    X = check_points(points, "circle points", dim=3, min_points=3)
    pa = principal_axes(X, "circle points")
    n = pa.V[:, 2]
    if up is not None and np.dot(n, up) < 0:
        n = -n
    R = frame_from_normal(n, pa.V[:, 0])
    q = (X - pa.mean) @ R[:, :2]
    # Kasa: x^2 + y^2 = 2 a x + 2 b y + c.
    A = np.column_stack([2 * q, np.ones(len(q))])
    sol, *_ = np.linalg.lstsq(A, (q**2).sum(1), rcond=None)
    c0 = sol[:2]
    r0 = np.sqrt(max(sol[2] + c0 @ c0, 1e-18))
    res = least_squares(lambda p: np.linalg.norm(q - p[:2], axis=1) - p[2], np.r_[c0, r0], method="lm")
    cx, cy, r = res.x
    centre = pa.mean + R[:, 0] * cx + R[:, 1] * cy
    return Circle(centre, float(abs(r)), n)


def circle_angles(points: np.ndarray, circle: Circle, x_o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative crank angle of each point, eqs. (18)-(21).

    û = (x_o - x_c)/|x_o - x_c| (eq. 18), û_i = (x_i - x_c)/|x_i - x_c| (eq. 20, after
    projecting x_i into the circle plane), θ_i = atan2((û_{i-1} × û_i)·n̂, û_iᵀ û_{i-1})
    (eq. 21: the signed angle between consecutive directions, counter-clockwise about n̂),
    summed so that back-and-forth cranking shows as a non-monotone angle.

    Returns
    -------
    theta : ndarray, shape (n,)
        Cumulative angle from û [rad].
    u_hat : ndarray, shape (3,)
        The reference direction of eq. (18).
    """
    X = check_points(points, "points", dim=3)
    x_o = check_array(x_o, "x_o", shape=(3,))
    n = circle.normal

    def in_plane(v: np.ndarray) -> np.ndarray:
        v = v - np.outer(v @ n, n) if v.ndim == 2 else v - np.dot(v, n) * n
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    u_hat = in_plane(x_o - circle.centre)                                   # eq. (18)
    u = in_plane(X - circle.centre)                                         # eq. (20)
    prev = np.vstack([u_hat, u[:-1]])
    step = np.arctan2(np.einsum("ij,j->i", np.cross(prev, u), n), np.einsum("ij,ij->i", u, prev))  # eq. (21)
    return np.cumsum(step), u_hat


def project_onto_circle(points: np.ndarray, circle: Circle, x_o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points of the cranking section replaced by points of the fitted circle, eqs. (18)-(22).

    Returns the projected points (n, 3) and their cumulative angles (n,) [rad].
    """
    theta, u_hat = circle_angles(points, circle, x_o)
    return circle.point(u_hat, theta), theta
