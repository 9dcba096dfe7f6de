"""Kinematics, all in one place (C++ core; serial chains on Orocos KDL).

- Serial chains from Denavit-Hartenberg rows: :class:`DHChain` (FK, geometric Jacobian, batch FK).
- Trocar (remote-centre-of-motion) kinematics: :class:`Trocar` with :class:`TrocarLimits`,
  closed-form inverse and batched inverse for whole trajectories.
- The dVRK-PSM-style arm about a trocar: :class:`PsmArm` (a KDL chain checked against the
  closed form).
- The HEXA parallel robot (6-RUS): :class:`Hexa`, :class:`HexaGeometry`, closed-form inverse per
  leg and Newton-Raphson forward kinematics (module :mod:`skilltransfer.kinematics.hexa`).
- The two-module tendon-driven soft continuum arm (piecewise constant curvature, tendon slack
  and bias): :class:`SoftArm`, :class:`SoftArmGeometry` (pure numpy).

Examples
--------
>>> import numpy as np
>>> from skilltransfer.kinematics import DHChain, DHRow
>>> arm = DHChain([DHRow(a=0.3), DHRow(a=0.2)])
>>> np.round(arm.forward([0.0, 0.0])[:3, 3], 6).tolist()
[0.5, 0.0, 0.0]
"""

from __future__ import annotations

from .._core.kinematics import (
    DHChain,
    DHConvention,
    DHRow,
    JointType,
    PsmArm,
    Trocar,
    TrocarLimitError,
    TrocarLimits,
    TrocarStatus,
)
from .hexa import Hexa, HexaGeometry, HexaNotConvergedError, HexaSolution, HexaUnreachableError
from .soft_arm import SoftArm, SoftArmGeometry

__all__ = [
    "DHChain",
    "DHConvention",
    "DHRow",
    "JointType",
    "PsmArm",
    "SoftArm",
    "SoftArmGeometry",
    "Trocar",
    "TrocarLimitError",
    "TrocarLimits",
    "TrocarStatus",
    "Hexa",
    "HexaGeometry",
    "HexaNotConvergedError",
    "HexaSolution",
    "HexaUnreachableError",
]
