"""Two-module tendon-driven soft continuum arm, piecewise constant curvature (PCC).

Model of the I-SUPPORT arm of the ProMP-library paper (Oikonomou et al.), after Webster & Jones
(2010), "Design and kinematic modeling of constant curvature continuum robots":

Geometry (defaults in :class:`SoftArmGeometry`)
    The base frame has z pointing up; the arm hangs down (-z). Module k (k = 1 proximal, 2
    distal) is an inextensible backbone of length L_k [m] that bends with constant curvature.
    Three tendons per module run parallel to the backbone at radius r_k [m], at the angles
    psi_ki = psi0_k + 2 pi i / 3 around it (module 2 is rotated by 60 deg). Each module's
    tendons act on that module only (the coupling of distal tendons through the proximal module
    is neglected).

Actuation -> configuration
    The actuation is the pull u_ki [m] of each tendon (motor angle x pulley radius), ordered
    (module 1: tendons 0, 1, 2; module 2: tendons 0, 1, 2). A loose cable first has to take up
    its slack s_ki and may carry a bias b_ki (a length offset):
    u_eff = max(u - s, 0) + b. With an inextensible backbone a tendon at angle psi shortens by
    r theta cos(phi - psi), so summing over the three tendons gives the bending vector
    theta (cos phi, sin phi) = 2 / (3 r) sum_i u_eff_i (cos psi_i, sin psi_i)
    (the common-mode pull cancels).

Configuration -> tip
    In a module's own frame (z along the backbone) the end is at
    L [(1 - cos theta) / theta cos phi, (1 - cos theta) / theta sin phi, sin theta / theta],
    rotated by R = Rz(phi) Ry(theta) Rz(-phi); the distal module starts at that frame.

Pure numpy, vectorised over batches of actuations: one forward evaluation of a (k, 6) batch is a
few numpy operations, which the execution loop calls once per control step (see the benchmark),
so a C++ version would not change any measured run time noticeably.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInputError

__all__ = ["SoftArmGeometry", "SoftArm"]


@dataclass(frozen=True)
class SoftArmGeometry:
    """Dimensions of the two-module arm.

    Attributes
    ----------
    module_length_m : tuple of float
        Backbone length of each module [m].
    tendon_radius_m : tuple of float
        Radial distance of the tendons from the backbone [m].
    tendon_offset_rad : tuple of float
        Angle psi0 of tendon 0 of each module around its backbone [rad].
    """

    module_length_m: tuple[float, float] = (0.25, 0.25)
    tendon_radius_m: tuple[float, float] = (0.04, 0.035)
    tendon_offset_rad: tuple[float, float] = (0.0, np.pi / 3)

    def tendon_directions(self, k: int) -> np.ndarray:
        """Unit vectors (3, 2) of module k's tendons in its cross-section."""
        psi = self.tendon_offset_rad[k] + 2.0 * np.pi * np.arange(3) / 3.0
        return np.stack([np.cos(psi), np.sin(psi)], axis=1)


def _rot_bend(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Rz(phi) Ry(theta) Rz(-phi), shape (k, 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(phi), np.sin(phi)
    R = np.empty(theta.shape + (3, 3))
    R[..., 0, 0] = cp * cp * c + sp * sp
    R[..., 0, 1] = cp * sp * (c - 1.0)
    R[..., 0, 2] = cp * s
    R[..., 1, 0] = cp * sp * (c - 1.0)
    R[..., 1, 1] = sp * sp * c + cp * cp
    R[..., 1, 2] = sp * s
    R[..., 2, 0] = -cp * s
    R[..., 2, 1] = -sp * s
    R[..., 2, 2] = c
    return R


def _arc_end(theta: np.ndarray, phi: np.ndarray, L: float, frac: float = 1.0) -> np.ndarray:
    """End point (k, 3) of a fraction ``frac`` of a constant-curvature arc in its own frame."""
    t = theta * frac
    small = np.abs(t) < 1e-6
    ts = np.where(small, 1.0, t)
    a = np.where(small, t / 2.0 - t**3 / 24.0, (1.0 - np.cos(ts)) / ts)  # (1 - cos t) / t
    b = np.where(small, 1.0 - t**2 / 6.0, np.sin(ts) / ts)  # sin t / t
    Lf = L * frac
    return np.stack([Lf * a * np.cos(phi), Lf * a * np.sin(phi), Lf * b], axis=-1)


@dataclass
class SoftArm:
    """The arm: geometry plus the state of its cables.

    Parameters
    ----------
    geometry : SoftArmGeometry
    slack_m : ndarray, shape (6,)
        Slack of each tendon [m] (>= 0); 0 for taut cables.
    bias_m : ndarray, shape (6,)
        Length offset of each tendon [m].
    """

    geometry: SoftArmGeometry = field(default_factory=SoftArmGeometry)
    slack_m: np.ndarray = field(default_factory=lambda: np.zeros(6))
    bias_m: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self.slack_m = np.asarray(self.slack_m, dtype=float).reshape(-1)
        self.bias_m = np.asarray(self.bias_m, dtype=float).reshape(-1)
        if self.slack_m.shape != (6,) or self.bias_m.shape != (6,):
            raise InvalidInputError(f"slack_m and bias_m need 6 values, got {self.slack_m.shape}, {self.bias_m.shape}")
        if np.any(self.slack_m < 0) or not np.all(np.isfinite(self.slack_m)) or not np.all(np.isfinite(self.bias_m)):
            raise InvalidInputError("slack_m must be finite and >= 0, bias_m finite")

    #: Names and units of the actuation stream (``JointStream`` of an ``ArmRecording``).
    actuation_names = ("m1_t0", "m1_t1", "m1_t2", "m2_t0", "m2_t1", "m2_t2")
    actuation_units = ("m",) * 6

    def _check_u(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        if u.shape[-1:] != (6,) or not np.all(np.isfinite(u)):
            raise InvalidInputError(f"actuation must be finite with last axis 6 (tendon pulls [m]), got shape {u.shape}")
        return u

    def effective_pull(self, u: np.ndarray) -> np.ndarray:
        """Pulls after slack and bias, same shape as ``u``."""
        u = self._check_u(u)
        return np.maximum(u - self.slack_m, 0.0) + self.bias_m

    def bending(self, u: np.ndarray) -> np.ndarray:
        """Bending vectors theta (cos phi, sin phi) of both modules, shape (..., 2, 2) [rad]."""
        ue = self.effective_pull(u)
        g = self.geometry
        out = []
        for k in range(2):
            E = g.tendon_directions(k)
            out.append(2.0 / (3.0 * g.tendon_radius_m[k]) * ue[..., 3 * k:3 * k + 3] @ E)
        return np.stack(out, axis=-2)

    def _frames(self, u: np.ndarray, n_per_module: int = 1):
        """Backbone points; yields (points (k, n, 3)) of both modules in the base frame."""
        u = np.atleast_2d(self._check_u(u))
        beta = self.bending(u)  # (k, 2, 2)
        g = self.geometry
        # Base: rotate by pi about x so the backbone's +z points down.
        R = np.broadcast_to(np.diag([1.0, -1.0, -1.0]), (len(u), 3, 3)).copy()
        p = np.zeros((len(u), 3))
        pts = [p[:, None, :]]
        for k in range(2):
            theta = np.hypot(beta[:, k, 0], beta[:, k, 1])
            phi = np.arctan2(beta[:, k, 1], beta[:, k, 0])
            fr = np.linspace(0.0, 1.0, n_per_module + 1)[1:]
            local = np.stack([_arc_end(theta, phi, g.module_length_m[k], f) for f in fr], axis=1)
            pts.append(p[:, None, :] + np.einsum("kij,knj->kni", R, local))
            p = p + np.einsum("kij,kj->ki", R, local[:, -1])
            R = R @ _rot_bend(theta, phi)
        return np.concatenate(pts, axis=1), p

    def tip(self, u: np.ndarray) -> np.ndarray:
        """Tip position [m], shape (3,) for one actuation (6,) or (k, 3) for (k, 6)."""
        single = np.asarray(u).ndim == 1
        _, p = self._frames(u)
        return p[0] if single else p

    def backbone(self, u: np.ndarray, n_per_module: int = 20) -> np.ndarray:
        """Backbone points from the base to the tip, shape (2 n + 1, 3) for one actuation."""
        pts, _ = self._frames(np.asarray(u, dtype=float).reshape(1, 6), n_per_module)
        return pts[0]

    # -- a driver for generating demonstrations -------------------------------------------------
    def pulls_from_bending(self, beta: np.ndarray, pretension_m: float = 0.002) -> np.ndarray:
        """Tendon pulls (k, 6) that produce bending vectors ``beta`` (k, 2, 2) on taut cables.

        The least-pulled tendon of each module carries ``pretension_m``; the differences follow
        from the bending formula (minimum-norm solution plus a common mode).
        """
        beta = np.asarray(beta, dtype=float).reshape(-1, 2, 2)
        g = self.geometry
        out = np.empty((len(beta), 6))
        for k in range(2):
            d = g.tendon_radius_m[k] * beta[:, k] @ g.tendon_directions(k).T  # (k, 3)
            out[:, 3 * k:3 * k + 3] = d - d.min(axis=1, keepdims=True) + pretension_m
        return out

    def pulls_for_tip_xy(self, xy: np.ndarray, distal_ratio: float = 1.0, pretension_m: float = 0.002,
                         iterations: int = 30) -> np.ndarray:
        """Pulls (k, 6) that put the tip at the planar positions ``xy`` (k, 2), on taut cables.

        The two modules bend in the same plane with distal bending = ``distal_ratio`` x proximal
        (one 2-D parameter); Newton iterations on the model, vectorised over the batch. This is
        the model-based driver that generates the library's demonstrations (the paper feeds the
        motors by hand); the controller itself never uses the model.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        nominal = SoftArm(self.geometry)
        L = sum(self.geometry.module_length_m)
        a = xy / (0.75 * L)  # first guess: small-angle gain

        def f(a_: np.ndarray) -> np.ndarray:
            beta = np.stack([a_, distal_ratio * a_], axis=1)
            return nominal.tip(nominal.pulls_from_bending(beta, pretension_m))[:, :2]

        h = 1e-7
        for _ in range(iterations):
            r = f(a) - xy
            if np.max(np.abs(r)) < 1e-10:
                break
            J = np.stack([(f(a + h * e) - f(a - h * e)) / (2 * h) for e in np.eye(2)], axis=2)
            a = a - np.linalg.solve(J, r[..., None])[..., 0]
        beta = np.stack([a, distal_ratio * a], axis=1)
        return nominal.pulls_from_bending(beta, pretension_m)
