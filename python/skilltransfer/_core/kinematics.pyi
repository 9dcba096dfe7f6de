"""
Serial-chain kinematics built on KDL
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import skilltransfer.errors
import typing
__all__: list[str] = ['DHChain', 'DHConvention', 'DHRow', 'Hexa', 'HexaGeometry', 'HexaNotConvergedError', 'HexaSolution', 'HexaUnreachableError', 'JointType']
class JointType:
    """
    Members:
    
      revolute
    
      prismatic
    """
    __members__: typing.ClassVar[dict[str, JointType]]
    prismatic: typing.ClassVar[JointType]
    revolute: typing.ClassVar[JointType]
    @typing.overload
    def __eq__(self, other: JointType) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: JointType) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class DHConvention:
    """
    Members:
    
      classic
    
      modified
    """
    __members__: typing.ClassVar[dict[str, DHConvention]]
    classic: typing.ClassVar[DHConvention]
    modified: typing.ClassVar[DHConvention]
    @typing.overload
    def __eq__(self, other: DHConvention) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: DHConvention) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class DHRow:
    """
    One row of a DH table: lengths [m], angles [rad].
    """
    type: JointType
    def __init__(self, a: typing.SupportsFloat | typing.SupportsIndex = 0.0, alpha: typing.SupportsFloat | typing.SupportsIndex = 0.0, d: typing.SupportsFloat | typing.SupportsIndex = 0.0, theta: typing.SupportsFloat | typing.SupportsIndex = 0.0, type: JointType = JointType.revolute) -> None:
        ...
    def __repr__(self) -> str:
        ...
    @property
    def a(self) -> float:
        ...
    @a.setter
    def a(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def alpha(self) -> float:
        ...
    @alpha.setter
    def alpha(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def d(self) -> float:
        ...
    @d.setter
    def d(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def theta(self) -> float:
        ...
    @theta.setter
    def theta(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class DHChain:
    """
    Serial chain from a DH table (KDL underneath).
    """
    def __init__(self, rows: collections.abc.Sequence[DHRow], convention: DHConvention = DHConvention.classic) -> None:
        ...
    def __repr__(self) -> str:
        ...
    def forward(self, q: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        """
        T_base_tip, shape (4, 4), for joints q, shape (dof,).
        """
    def forward_positions(self, Q: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]", "flags.f_contiguous"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Tip positions, shape (n, 3), for joint rows Q, shape (n, dof).
        """
    def jacobian(self, q: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Geometric Jacobian, shape (6, dof): rows vx, vy, vz, wx, wy, wz in the base frame.
        """
    @property
    def convention(self) -> DHConvention:
        ...
    @property
    def dof(self) -> int:
        ...
    @property
    def rows(self) -> list[DHRow]:
        ...
class HexaNotConvergedError(skilltransfer.errors.NotConvergedError):
    """
    HEXA forward kinematics failed. Attributes: reason ('singular', 'max_iterations', 'unreachable', 'non_finite'), residual [rad] (max joint mismatch at the last iterate), iterations.
    """
class HexaUnreachableError(skilltransfer.errors.InvalidInputError):
    """
    A pose the HEXA cannot reach. Attribute: leg (0-based index of the leg).
    """
class HexaGeometry:
    """
    Geometry of a HEXA (6-RUS) robot [m, rad]; defaults are the standard geometry of docs/hexa.md.
    """
    def __init__(self, base_radius: typing.SupportsFloat | typing.SupportsIndex = 0.16, crank_length: typing.SupportsFloat | typing.SupportsIndex = 0.1, rod_length: typing.SupportsFloat | typing.SupportsIndex = 0.25, platform_radius: typing.SupportsFloat | typing.SupportsIndex = 0.07, base_angles: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"] = ..., platform_angles: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"] = ..., branch: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = [-1, -1, -1, -1, -1, -1]) -> None:
        ...
    def __repr__(self) -> str:
        ...
    @property
    def base_angles(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def base_radius(self) -> float:
        ...
    @property
    def branch(self) -> list[int]:
        ...
    @property
    def crank_length(self) -> float:
        ...
    @property
    def platform_angles(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def platform_radius(self) -> float:
        ...
    @property
    def rod_length(self) -> float:
        ...
class HexaSolution:
    """
    One forward-kinematics solution.
    """
    def __repr__(self) -> str:
        ...
    @property
    def T(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        """
        T_base_platform, shape (4, 4)
        """
    @property
    def iterations(self) -> int:
        """
        Newton steps taken
        """
    @property
    def residual(self) -> float:
        """
        max joint mismatch [rad]
        """
class Hexa:
    """
    HEXA parallel robot: closed-form inverse kinematics per leg, Newton-Raphson forward kinematics (eqs. 1-2 of the HEXA MMTR paper). Poses are T_base_platform (4, 4) in metres; crank angles in radians.
    """
    def __init__(self, geometry: HexaGeometry = ...) -> None:
        ...
    def __repr__(self) -> str:
        ...
    def conditioning(self, T: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"]) -> tuple[float, float]:
        """
        (rcond of the scaled closure matrix A, min |b_i| / crank_length) at pose T; small values flag parallel and serial singularities.
        """
    def crank_tips(self, theta: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 3]"]:
        """
        Crank tips K_i(theta_i) in the base frame, shape (6, 3) [m].
        """
    def forward(self, theta: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], seed: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"] | None = None, tol: typing.SupportsFloat | typing.SupportsIndex = 1e-12, max_iter: typing.SupportsInt | typing.SupportsIndex = 200) -> HexaSolution:
        """
        Newton-Raphson forward kinematics (eqs. 1-2) from `seed` (default: home).
        Returns HexaSolution; raises HexaNotConvergedError (reason, residual, iterations).
        """
    def forward_batch(self, theta: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 6]", "flags.c_contiguous"], seed: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"] | None = None, tol: typing.SupportsFloat | typing.SupportsIndex = 1e-12, max_iter: typing.SupportsInt | typing.SupportsIndex = 200) -> tuple[numpy.typing.NDArray[numpy.float64], typing.Annotated[numpy.typing.NDArray[numpy.int32], "[m, 1]"]]:
        """
        Forward kinematics of a trajectory theta (n, 6), each row warm-started from the
        previous solution. Returns (poses (n, 4, 4), iterations (n,)).
        """
    def inverse(self, T: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 1]"]:
        """
        Crank angles (6,) [rad] for pose T (4, 4), closed form per leg (eq. 2).
        Raises HexaUnreachableError naming the leg.
        """
    def inverse_batch(self, poses: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 6]"]:
        """
        Crank angles (n, 6) [rad] for poses (n, 4, 4).
        """
    def jacobian(self, T: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 6]"]:
        """
        J_twist_theta (6, 6) = A^-1 B at pose T: platform twist (v, w) per unit crank rate.
        """
    @property
    def base_joints(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 3]"]:
        """
        Actuator positions B_i in the base frame, shape (6, 3) [m].
        """
    @property
    def geometry(self) -> HexaGeometry:
        ...
    @property
    def home(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        """
        Home pose T_base_platform (4, 4).
        """
    @property
    def platform_joints(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 3]"]:
        """
        Platform joints P_i in the platform frame, shape (6, 3) [m].
        """
