"""Covariance-scaled guidance: stiff where the demonstrations agreed, soft where they varied.

The CHMM paper's conclusion proposes "Gaussian covariance based" force feedback as an
alternative to its proportional law (Section IV). Here the proportional pull toward the closest
setpoint s* (eqs. 12-14) is shaped by the GMR covariance Sigma(s*) of the regressed trajectory:

    F = K sigma_ref^2 (Sigma(s*) + sigma_ref^2 I)^-1 (s* - x),   |F| <= max_force_n

Along directions in which the demonstrations spread much less than ``sigma_ref_m`` the law is
the proportional one with stiffness K; along directions of large spread it yields, so the user
may take the freedom the demonstrators took. Without covariances it is the proportional law.
"""

from __future__ import annotations

import numpy as np

from skilltransfer.plugins import GuidanceLaw, SetpointSet
from skilltransfer.validation import check_positive


class CovarianceScaledGuidance(GuidanceLaw):
    """Proportional pull shaped by the setpoint covariance (see the module docstring).

    Parameters
    ----------
    stiffness_n_m : float
        K [N/m] in directions of small demonstrated spread.
    sigma_ref_m : float
        Spread [m] at which the stiffness halves.
    max_force_n : float
        Saturation of the force magnitude [N].
    """

    name = "covariance_scaled"

    def __init__(self, stiffness_n_m: float = 250.0, sigma_ref_m: float = 0.002,
                 max_force_n: float = 3.0) -> None:
        self.stiffness_n_m = check_positive(stiffness_n_m, "stiffness_n_m")
        self.sigma_ref_m = check_positive(sigma_ref_m, "sigma_ref_m")
        self.max_force_n = check_positive(max_force_n, "max_force_n")
        self._key: SetpointSet | None = None
        self._gain: np.ndarray | None = None

    def reset(self, setpoints: SetpointSet | None = None) -> None:
        self._key = None
        self._gain = None
        if setpoints is not None:
            self._prepare(setpoints)

    def _prepare(self, setpoints: SetpointSet) -> np.ndarray:
        # Built once per setpoint set: the (m, 3, 3) gain matrices K s^2 (Sigma + s^2 I)^-1.
        if self._key is not setpoints:
            m = len(setpoints.positions)
            s2 = self.sigma_ref_m ** 2
            cov = (np.zeros((m, 3, 3)) if setpoints.covariances is None
                   else np.asarray(setpoints.covariances, dtype=float))
            self._gain = self.stiffness_n_m * s2 * np.linalg.inv(cov + s2 * np.eye(3))
            self._key = setpoints
        return self._gain

    def tick(self, t_s: float, position: np.ndarray, velocity: np.ndarray,
             setpoints: SetpointSet) -> np.ndarray:
        gain = self._prepare(setpoints)
        sp = setpoints.positions
        d = sp - position
        n = int(np.argmin(np.einsum("ij,ij->i", d, d)))  # eqs. (12)-(14)
        f = gain[n] @ d[n]
        mag = float(np.sqrt(f @ f))
        return f * (self.max_force_n / mag) if mag > self.max_force_n else f
