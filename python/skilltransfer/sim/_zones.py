"""Forbidden zones and instrument clearances, with python-fcl as the reference.

Instruments are capsules along their shafts (shaft + thinner gripper jaws, see
:class:`~skilltransfer.sim.InstrumentGeometry`); zones are primitives (sphere, ellipsoid,
capsule, box), each with a safety margin. :class:`ClearanceMonitor` computes, every control
tick, the signed clearance of every instrument part to every zone and between instruments.

Two back ends answer the same queries: ``"fast"`` (C++ ``ClearanceChecker``, ~µs per tick)
and ``"fcl"`` (python-fcl ``distance`` with signed distances enabled). The fast path exists
because python-fcl costs several µs per call from Python (measured in benchmarks/bench_sim.py);
tests check the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Literal, Sequence

import numpy as np

from .._core.geometry import ClearanceChecker, Zone, ZoneShape
from ..validation import check_array, check_positive
from ..errors import InvalidInputError
from ._layout import INSTRUMENT, ORGAN_CENTER, ORGAN_SEMI_AXES, InstrumentGeometry

__all__ = ["ForbiddenZone", "default_zones", "instrument_capsules", "ClearanceMonitor", "Clearances"]

_SHAPES = {"sphere": ZoneShape.sphere, "ellipsoid": ZoneShape.ellipsoid,
           "capsule": ZoneShape.capsule, "box": ZoneShape.box}


@dataclass(frozen=True)
class ForbiddenZone:
    """A region instruments must keep out of.

    Parameters
    ----------
    name : str
        Identifier used in reports (``organ``, ``table``, ...).
    shape : {"sphere", "ellipsoid", "capsule", "box"}
    center : array_like, shape (3,)
        Centre in the world frame [m].
    size : array_like, shape (3,)
        sphere ``(r, 0, 0)``; ellipsoid semi-axes ``(a, b, c)``; capsule ``(half_length,
        radius, 0)`` along the local z axis; box half extents ``(hx, hy, hz)`` [m].
    margin : float
        Safety distance [m] instruments must keep from the surface.
    R_world_zone : array_like, shape (3, 3), optional
        Orientation (identity by default).
    """

    name: str
    shape: str
    center: tuple
    size: tuple
    margin: float = 0.002
    R_world_zone: tuple | None = None
    _core: Zone = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.shape not in _SHAPES:
            raise InvalidInputError(f"zone {self.name!r}.shape: expected one of {sorted(_SHAPES)}, "
                                    f"got {self.shape!r}")
        c = check_array(self.center, f"zone {self.name!r}.center", shape=(3,))
        s = check_array(self.size, f"zone {self.name!r}.size", shape=(3,))
        R = np.eye(3) if self.R_world_zone is None else check_array(
            self.R_world_zone, f"zone {self.name!r}.R_world_zone", shape=(3, 3))
        check_positive(self.margin, f"zone {self.name!r}.margin", allow_zero=True)
        needed = {"sphere": 1, "capsule": 2}.get(self.shape, 3)
        for i in range(needed):
            check_positive(s[i], f"zone {self.name!r}.size[{i}]")
        object.__setattr__(self, "center", tuple(float(v) for v in c))
        object.__setattr__(self, "size", tuple(float(v) for v in s))
        object.__setattr__(self, "R_world_zone", tuple(map(tuple, R.tolist())))
        object.__setattr__(self, "_core", Zone(_SHAPES[self.shape], c, R, s, float(self.margin)))

    @property
    def rotation(self) -> np.ndarray:
        return np.array(self.R_world_zone)

    def fcl_geometry(self):
        """The python-fcl geometry of this zone (centred at its local origin)."""
        import fcl

        s = self.size
        if self.shape == "sphere":
            return fcl.Sphere(s[0])
        if self.shape == "ellipsoid":
            return fcl.Ellipsoid(*s)
        if self.shape == "capsule":
            return fcl.Capsule(s[1], 2 * s[0])
        return fcl.Box(2 * s[0], 2 * s[1], 2 * s[2])

    def fcl_object(self):
        import fcl

        return fcl.CollisionObject(self.fcl_geometry(), fcl.Transform(self.rotation, np.array(self.center)))


def default_zones(organ_position: Sequence[float] = ORGAN_CENTER, *,
                  organ_margin: float = 0.002, extra: Iterable[ForbiddenZone] = ()) -> list[ForbiddenZone]:
    """The forbidden zones of the mock-up: organ, table, vessel and two lung lobes.

    Parameters
    ----------
    organ_position : array_like, shape (3,)
        Organ centre [m]; the other tissue moves with it, the table does not.
    organ_margin : float
        Safety margin of the organ [m].
    extra : iterable of ForbiddenZone
        Zones appended (e.g. an obstacle for planning).
    """
    c = check_array(organ_position, "organ_position", shape=(3,))
    zones = [
        ForbiddenZone("organ", "ellipsoid", tuple(c), ORGAN_SEMI_AXES, organ_margin),
        ForbiddenZone("table", "box", (0.0, 0.0, -0.01), (0.30, 0.30, 0.01), 0.005),
        ForbiddenZone("vessel", "capsule", tuple(c + [0.0, 0.075, -0.01]), (0.07, 0.01, 0.0), 0.003,
                      R_world_zone=((0, 0, 1), (0, 1, 0), (-1, 0, 0))),
        ForbiddenZone("lung_left", "ellipsoid", tuple(c + [-0.16, 0.0, 0.02]), (0.04, 0.07, 0.05), 0.003),
        ForbiddenZone("lung_right", "ellipsoid", tuple(c + [0.16, 0.0, 0.02]), (0.04, 0.07, 0.05), 0.003),
    ]
    zones.extend(extra)
    names = [z.name for z in zones]
    if len(set(names)) != len(names):
        raise InvalidInputError(f"zones: names must be unique, got {names}")
    return zones


def instrument_capsules(tips: np.ndarray, directions: np.ndarray,
                        geometry: InstrumentGeometry = INSTRUMENT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Capsules of n instruments: shafts first, then jaws.

    Parameters
    ----------
    tips, directions : ndarray, shape (n, 3)
        Tip positions [m] and unit shaft directions (into the body).

    Returns
    -------
    a, b : ndarray, shape (2n, 3)
        Segment end points (rows 0..n-1 shafts, n..2n-1 jaws).
    radius : ndarray, shape (2n,)
    """
    g = geometry
    jaw_start = tips - g.jaw_length * directions
    a = np.concatenate([tips - g.shaft_length * directions, jaw_start])
    b = np.concatenate([jaw_start, tips])
    n = tips.shape[0]
    radius = np.concatenate([np.full(n, g.shaft_radius), np.full(n, g.jaw_radius)])
    return a, b, radius


@dataclass
class Clearances:
    """Clearances of one tick [m] (negative = penetration).

    Attributes
    ----------
    zone : ndarray, shape (n_arms, n_zones)
        Minimum over each instrument's shaft and jaws of the signed distance to each zone.
    pair : ndarray, shape (n_arms, n_arms)
        Instrument-instrument clearance of shaft-shaft and shaft-jaw pairs (a collision when
        negative), diagonal +inf.
    jaw : ndarray, shape (n_arms, n_arms)
        Jaw-to-jaw clearance (grippers touch on purpose when handing over thread).
    """

    zone: np.ndarray
    pair: np.ndarray
    jaw: np.ndarray


class ClearanceMonitor:
    """Signed clearances of instruments to forbidden zones and to each other, per tick.

    Parameters
    ----------
    zones : sequence of ForbiddenZone
    geometry : InstrumentGeometry
    backend : {"fast", "fcl"}
        C++ fast path or python-fcl (reference).
    """

    def __init__(self, zones: Sequence[ForbiddenZone], geometry: InstrumentGeometry = INSTRUMENT,
                 backend: Literal["fast", "fcl"] = "fast") -> None:
        if backend not in ("fast", "fcl"):
            raise InvalidInputError(f"backend: expected 'fast' or 'fcl', got {backend!r}")
        self.zones = list(zones)
        self.geometry = geometry
        self.backend = backend
        self.margins = np.array([z.margin for z in self.zones])
        self.zone_names = [z.name for z in self.zones]
        self._checker = ClearanceChecker([z._core for z in self.zones])
        if backend == "fcl":
            import fcl

            self._fcl = fcl
            self._zone_objs = [z.fcl_object() for z in self.zones]
            self._request = fcl.DistanceRequest()
            self._signed = fcl.DistanceRequest(enable_signed_distance=True)

    def point_distance(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances (n_zones,) of a point to every zone and outward normals (n_zones, 3)."""
        out = [self._checker.point_distance(k, point) for k in range(len(self.zones))]
        return np.array([d for d, _ in out]), np.array([n for _, n in out]).reshape(-1, 3)

    def __call__(self, tips: np.ndarray, directions: np.ndarray) -> Clearances:
        """Clearances for n instruments given tips (n, 3) and shaft directions (n, 3)."""
        tips = np.ascontiguousarray(tips, dtype=float)
        directions = np.ascontiguousarray(directions, dtype=float)
        n = tips.shape[0]
        if self.backend == "fast":
            g = self.geometry
            zone, pair, jaw = self._checker.instrument_clearance(
                tips, directions, g.shaft_length, g.shaft_radius, g.jaw_length, g.jaw_radius)
            return Clearances(zone=zone, pair=pair, jaw=jaw)
        a, b, r = instrument_capsules(tips, directions, self.geometry)
        z, p = self._fcl_clearances(a, b, r)
        zone = np.minimum(z[:n], z[n:])
        # Pairs between instruments: (shaft|jaw of i) x (shaft|jaw of j); index 0 shaft, 1 jaw.
        p4 = p.reshape(2, n, 2, n)
        pair = np.minimum(np.minimum(p4[0, :, 0, :], p4[0, :, 1, :]), p4[1, :, 0, :])
        jaw = p4[1, :, 1, :].copy()
        np.fill_diagonal(pair, np.inf)
        np.fill_diagonal(jaw, np.inf)
        return Clearances(zone=zone, pair=pair, jaw=jaw)

    def _capsule_objects(self, a, b, r):
        fcl = self._fcl
        objs = []
        for ai, bi, ri in zip(a, b, r):
            axis = bi - ai
            L = float(np.linalg.norm(axis))
            z = axis / L
            # Rotation taking local z to the segment axis (Rodrigues, from z to z').
            v = np.cross([0.0, 0.0, 1.0], z)
            s, c = np.linalg.norm(v), z[2]
            if s < 1e-12:
                R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
            else:
                K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
                R = np.eye(3) + K + K @ K * ((1 - c) / s**2)
            objs.append(fcl.CollisionObject(fcl.Capsule(float(ri), L), fcl.Transform(R, 0.5 * (ai + bi))))
        return objs

    def _fcl_distance(self, o1, o2) -> float:
        # Unsigned distance is the accurate query for separated objects; FCL returns -1 on
        # contact, and only then is the (GJK/EPA, less accurate) signed query asked.
        d = self._fcl.distance(o1, o2, self._request, self._fcl.DistanceResult())
        if d < 0:
            d = self._fcl.distance(o1, o2, self._signed, self._fcl.DistanceResult())
        return float(d)

    def _fcl_clearances(self, a, b, r):
        fcl = self._fcl
        caps = self._capsule_objects(a, b, r)
        m = len(caps)
        z = np.empty((m, len(self._zone_objs)))
        for i, c in enumerate(caps):
            for k, o in enumerate(self._zone_objs):
                z[i, k] = self._fcl_distance(c, o)
        p = np.full((m, m), np.inf)
        n = m // 2
        for i in range(m):
            for j in range(i + 1, m):
                if i % n == j % n:  # shaft and jaws of one instrument touch by construction
                    continue
                p[i, j] = p[j, i] = self._fcl_distance(caps[i], caps[j])
        return z, p
