"""Velocity-based guidance: steer the tool's velocity into the setpoint trajectory's flow.

The CHMM paper's conclusion proposes "velocity based force feedback" as an alternative to the
proportional law (Section IV). The law builds a desired velocity at the closest setpoint s*
(eqs. 12-14): the user's own speed along the trajectory's tangent there, plus a convergence
term toward s*, and renders a damping force toward it:

    v_d = |v| t(s*) + k_c (s* - x),    F = B (v_d - v),    |F| <= max_force_n

so the user keeps full control of the pace (positional, not time-based guidance, Section II-A)
while sideways motion is damped and drift is pulled back. ``t(s*)`` is the normalised setpoint
velocity (the finite-difference tangent of the positions when the set has no velocities).
"""

from __future__ import annotations

import numpy as np

from skilltransfer.plugins import GuidanceLaw, SetpointSet
from skilltransfer.validation import check_positive


class VelocityGuidance(GuidanceLaw):
    """Damping toward a velocity field around the setpoints (see the module docstring).

    Parameters
    ----------
    damping_n_s_m : float
        B [N s/m].
    convergence_1_s : float
        k_c [1/s]: the pull toward the trajectory per metre of error, as a velocity.
    max_force_n : float
        Saturation of the force magnitude [N].
    """

    name = "velocity"

    def __init__(self, damping_n_s_m: float = 12.0, convergence_1_s: float = 20.0,
                 max_force_n: float = 3.0) -> None:
        self.damping_n_s_m = check_positive(damping_n_s_m, "damping_n_s_m")
        self.convergence_1_s = check_positive(convergence_1_s, "convergence_1_s")
        self.max_force_n = check_positive(max_force_n, "max_force_n")
        self._key: SetpointSet | None = None
        self._tangent: np.ndarray | None = None

    def reset(self, setpoints: SetpointSet | None = None) -> None:
        self._key = None
        self._tangent = None
        if setpoints is not None:
            self._prepare(setpoints)

    def _prepare(self, setpoints: SetpointSet) -> np.ndarray:
        if self._key is not setpoints:
            p = np.asarray(setpoints.positions, dtype=float)
            v = (np.asarray(setpoints.velocities, dtype=float) if setpoints.velocities is not None
                 else (np.gradient(p, axis=0) if len(p) > 1 else np.zeros_like(p)))
            n = np.linalg.norm(v, axis=1, keepdims=True)
            self._tangent = np.divide(v, n, out=np.zeros_like(v), where=n > 0)
            self._key = setpoints
        return self._tangent

    def tick(self, t_s: float, position: np.ndarray, velocity: np.ndarray,
             setpoints: SetpointSet) -> np.ndarray:
        tangent = self._prepare(setpoints)
        d = setpoints.positions - position
        n = int(np.argmin(np.einsum("ij,ij->i", d, d)))  # eqs. (12)-(14)
        v = np.asarray(velocity, dtype=float)
        v_d = float(np.sqrt(v @ v)) * tangent[n] + self.convergence_1_s * d[n]
        f = self.damping_n_s_m * (v_d - v)
        mag = float(np.sqrt(f @ f))
        return f * (self.max_force_n / mag) if mag > self.max_force_n else f
