"""Serial-chain kinematics (C++ core on Orocos KDL).

Examples
--------
>>> import numpy as np
>>> from skilltransfer.kinematics import DHChain, DHRow
>>> arm = DHChain([DHRow(a=0.3), DHRow(a=0.2)])
>>> np.round(arm.forward([0.0, 0.0])[:3, 3], 6).tolist()
[0.5, 0.0, 0.0]
"""

from __future__ import annotations

from .._core.kinematics import DHChain, DHConvention, DHRow, JointType
from .hexa import Hexa, HexaGeometry, HexaNotConvergedError, HexaSolution, HexaUnreachableError

__all__ = ["DHChain", "DHConvention", "DHRow", "JointType",
           "Hexa", "HexaGeometry", "HexaNotConvergedError", "HexaSolution", "HexaUnreachableError"]
