"""The ``guidance`` kind: per-tick, stateful guidance laws."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from ..errors import InvalidInputError
from ..validation import check_array, check_points
from .kinds import plugin_kind

__all__ = ["GuidanceLaw", "SetpointSet", "saturate"]


class SetpointSet:
    """The setpoints a guidance law pulls towards: positions, optionally velocities and
    covariances (from Gaussian mixture regression), all in the robot's base frame.

    Immutable: laws cache whatever index they build per set (a k-d tree, say) keyed on the
    object, so a new set means a new object.

    Parameters
    ----------
    positions : ndarray, shape (m, 3)
        Setpoint positions [m].
    velocities : ndarray, shape (m, 3), optional
        Desired velocities at the setpoints [m/s].
    covariances : ndarray, shape (m, 3, 3), optional
        Position covariances [m^2], symmetric positive semi-definite.
    """

    __slots__ = ("positions", "velocities", "covariances")

    def __init__(self, positions: Any, velocities: Any = None, covariances: Any = None) -> None:
        p = check_points(positions, "setpoints.positions")
        m = p.shape[0]
        v = None if velocities is None else check_array(velocities, "setpoints.velocities", shape=(m, 3))
        c = None
        if covariances is not None:
            c = check_array(covariances, "setpoints.covariances", shape=(m, 3, 3))
            if not np.allclose(c, np.swapaxes(c, 1, 2), atol=1e-12 + 1e-9 * np.abs(c).max()):
                raise InvalidInputError("setpoints.covariances: must be symmetric")
        for a in (p, v, c):
            if a is not None:
                a.setflags(write=False)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "velocities", v)
        object.__setattr__(self, "covariances", c)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("SetpointSet is immutable; make a new one")

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def __repr__(self) -> str:
        extra = [k for k in ("velocities", "covariances") if getattr(self, k) is not None]
        return f"SetpointSet(m={len(self)}{', with ' + ', '.join(extra) if extra else ''})"


def saturate(force: np.ndarray, max_force_n: float) -> np.ndarray:
    """``force`` (3,) or (n, 3) scaled so that no row's magnitude exceeds ``max_force_n``."""
    f = np.asarray(force, dtype=float)
    mag = np.linalg.norm(f, axis=-1, keepdims=True)
    return f * np.minimum(1.0, max_force_n / np.maximum(mag, 1e-300))


@plugin_kind("guidance", group="skilltransfer.guidance")
class GuidanceLaw(ABC):
    """Computes a guidance force once per control tick.

    Contract:

    - Gains and limits go to the constructor in SI units (N/m, N·s/m, N); every law has
      ``max_force_n`` and its output magnitude never exceeds it (use :func:`saturate`).
    - :meth:`reset` starts a new guidance episode (clears filters, integrators, the previous
      tick) and may be given the setpoint set to prepare for.
    - :meth:`tick` is called once per control tick with the time [s], the tool position (3,)
      [m], its velocity (3,) [m/s] and the current :class:`SetpointSet`; it returns the force
      (3,) [N] on the tool. Work that depends only on the set (a nearest-neighbour index) is
      done once per set, not per tick. Inputs are in the robot's base frame.
    - :meth:`force` is a batch convenience for offline evaluation derived from :meth:`tick`
      (zero velocities, one reset first).
    """

    name: ClassVar[str] = ""
    max_force_n: float = np.inf

    def reset(self, setpoints: SetpointSet | None = None) -> None:
        """Start a new episode (default: nothing to clear)."""

    @abstractmethod
    def tick(self, t_s: float, position: np.ndarray, velocity: np.ndarray,
             setpoints: SetpointSet) -> np.ndarray:
        """Guidance force (3,) [N] for this tick, saturated at ``max_force_n``."""

    def force(self, position: np.ndarray, setpoints: SetpointSet | np.ndarray) -> np.ndarray:
        """Forces [N] for positions (n, 3) or (3,) at rest, one :meth:`tick` each."""
        x = check_array(position, "position")
        single = x.ndim == 1
        x2 = check_points(x[None, :] if single else x, "position")
        sp = setpoints if isinstance(setpoints, SetpointSet) else SetpointSet(setpoints)
        self.reset(sp)
        zero = np.zeros(3)
        out = np.array([self.tick(float(i), xi, zero, sp) for i, xi in enumerate(x2)])
        return out[0] if single else out
