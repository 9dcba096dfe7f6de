"""python-fcl runtime path: BVH mesh zones, one broad-phase call per tick.

:class:`FclClearance` answers the :class:`~skilltransfer.sim.ClearanceMonitor` queries for any
mix of primitive and triangle-mesh zones:

* every zone is one FCL collision object (primitives as FCL shapes, meshes as ``BVHModel``
  with OBBRSS nodes), registered once in a ``DynamicAABBTreeCollisionManager``;
* every instrument part (shaft and jaw capsule of each arm) has a *proxy* in the same manager:
  the capsule grown by ``exact_within_m``. Per tick the proxies are moved, the tree refitted and
  **one** ``manager.collide`` call reports every proxy-zone and proxy-proxy pair whose grown
  shapes touch, i.e. every instrument-zone and instrument-instrument pair closer than
  ``exact_within_m``;
* only those pairs get an exact FCL ``distance`` query (with the real capsule). A python-fcl
  capsule-vs-1,000-triangle distance costs ~0.3 ms from Python, so querying all 80 capsule-zone
  pairs of a 4-arm, 10-zone tick would cost ~25 ms; the broad phase makes the cost scale with
  the pairs that matter for safety (benchmarks/bench_safety.py measures both);
* pairs farther apart are reported as the larger of ``exact_within_m`` and the gap between
  their axis-aligned boxes: a lower bound of the true clearance, always >= ``exact_within_m``.
  Clearances below ``exact_within_m`` are exact; every margin decision (margins are a few mm,
  ``exact_within_m`` defaults to 1 cm and may not be smaller than the largest margin) is
  therefore exact.

Signed values: python-fcl returns -1 on contact unless signed distance is requested, and it has
no signed distance for meshes. Penetrating pairs are therefore reported negative with FCL's
contact penetration depth (primitives: FCL's signed GJK/EPA distance); a capsule entirely
inside a closed mesh (no surface contact) is found by the mesh's point-inside test and reported
as minus its distance to the surface.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["FclClearance", "capsule_rotation", "zone_fcl_object", "zone_aabb"]


def capsule_rotation(axis: np.ndarray) -> np.ndarray:
    """Rotation taking the local z axis to the unit vector ``axis`` (Rodrigues)."""
    z = axis
    v = np.array([-z[1], z[0], 0.0])  # cross((0, 0, 1), z)
    s, c = float(np.hypot(z[0], z[1])), float(z[2])
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K * ((1 - c) / s**2)


def capsule_quaternion(ax: float, ay: float, az: float) -> np.ndarray:
    """Quaternion (w, x, y, z) turning local z onto the unit vector (ax, ay, az) (scalar maths:
    this runs for every instrument part at every tick)."""
    w, x, y = 1.0 + az, -ay, ax
    n = math.sqrt(w * w + x * x + y * y)
    if n < 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0])
    return np.array([w / n, x / n, y / n, 0.0])


def zone_fcl_object(zone):
    """FCL ``(collision object, geometry)`` of a :class:`~skilltransfer.sim.ForbiddenZone` (world pose set)."""
    import fcl

    if zone.shape == "mesh":
        m = zone.mesh
        bvh = fcl.BVHModel()
        bvh.beginModel(m.vertices.shape[0], m.faces.shape[0])
        bvh.addSubModel(m.vertices, m.faces.astype(np.int32))
        bvh.endModel()
        geom = bvh
    else:
        geom = zone.fcl_geometry()
    return fcl.CollisionObject(geom, fcl.Transform(zone.rotation, np.array(zone.center))), geom


def zone_aabb(zone) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned bounding box (lo, hi) of a zone's solid (without margin)."""
    R, c, s = zone.rotation, np.array(zone.center), np.array(zone.size)
    if zone.shape == "mesh":
        w = zone.mesh.vertices @ R.T + c
        return w.min(axis=0), w.max(axis=0)
    if zone.shape == "sphere":
        h = np.full(3, s[0])
    elif zone.shape == "ellipsoid":
        h = np.sqrt((R**2) @ (s**2))
    elif zone.shape == "box":
        h = np.abs(R) @ s
    else:  # capsule along local z: half_length s[0], radius s[1]
        h = np.abs(R[:, 2]) * s[0] + s[1]
    return c - h, c + h


class FclClearance:
    """Instrument-zone and instrument-instrument clearances through python-fcl.

    Parameters
    ----------
    zones : sequence of ForbiddenZone
    n_capsules : int
        Instrument parts per tick (2 per arm: shafts then jaws).
    radii : sequence of float
        Capsule radius of each part [m].
    lengths : sequence of float
        Capsule axis length of each part [m] (fixed: the instrument geometry).
    exact_within_m : float
        Pairs closer than this get exact distances; farther ones a lower bound >= this.
    skip_pair : callable(i, j) -> bool
        Capsule pairs that are not compared (shaft and jaw of one instrument).
    """

    def __init__(self, zones: Sequence, n_capsules: int, radii: Sequence[float], lengths: Sequence[float], *,
                 exact_within_m: float = 0.01, skip_pair=None) -> None:
        import fcl

        self._fcl = fcl
        self.zones = list(zones)
        self.band = float(exact_within_m)
        self.m = int(n_capsules)
        self.radii = np.asarray(radii, float)
        self._skip = skip_pair or (lambda i, j: False)
        made = [zone_fcl_object(z) for z in self.zones]
        self._zone_objs = [o for o, _ in made]
        self._zone_geoms = [g for _, g in made]  # kept alive: contacts report geometries by identity
        boxes = [zone_aabb(z) for z in self.zones]
        self._zlo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self._zhi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self._is_mesh = np.array([z.shape == "mesh" for z in self.zones], bool)
        self._caps: list = []
        self._proxies: list = []
        self._lengths = np.asarray(lengths, float)
        self._zone_at: dict[tuple, list[int]] = {}
        for k, o in enumerate(self._zone_objs):
            self._zone_at.setdefault(tuple(o.getTranslation().tolist()), []).append(k)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects(self._zone_objs)
        self._build()
        self._creq = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        self._dreq = fcl.DistanceRequest()
        self._sreq = fcl.DistanceRequest(enable_signed_distance=True)
        self._depth_req = fcl.CollisionRequest(num_max_contacts=64, enable_contact=True)
        self.n_exact = 0  # exact narrow-phase queries in the last call (for benchmarks)

    def _build(self) -> None:
        fcl = self._fcl
        self._caps, self._proxies, self._geoms = [], [], []
        for i in range(self.m):
            L = max(float(self._lengths[i]), 1e-9)
            cg = fcl.Capsule(float(self.radii[i]), L)
            pg = fcl.Capsule(float(self.radii[i]) + self.band, L)
            self._caps.append(fcl.CollisionObject(cg, fcl.Transform()))
            self._proxies.append(fcl.CollisionObject(pg, fcl.Transform()))
            self._geoms.append((cg, pg))
        self._manager.registerObjects(self._proxies)
        self._manager.setup()
        self._skip_mask = np.array([[i == j or self._skip(i, j) for j in range(self.m)] for i in range(self.m)])

    def _pairs(self, mid: list) -> tuple[list, list]:
        """Candidate pairs of one broad-phase call: (capsule, zone) and (capsule, capsule).

        The callback identifies objects by their translation (the capsules' are this tick's
        mid-points, the zones' their fixed centres) rather than by a narrow-phase query, so
        it costs one lookup per box-overlapping pair; static zone-zone pairs are dropped.
        """
        zone_of, skip = self._zone_at, self._skip_mask
        cap_of = {tuple(m): i for i, m in enumerate(mid)}
        cz: list = []
        cc: list = []

        def cb(o1, o2, _):
            t1, t2 = tuple(o1.getTranslation().tolist()), tuple(o2.getTranslation().tolist())
            i, j = cap_of.get(t1), cap_of.get(t2)
            if i is None and j is None:
                return False  # zone-zone
            if i is not None and j is not None:
                if not skip[i, j]:
                    cc.append((i, j))
                return False
            if i is None:
                i, t1, t2 = j, t2, t1
            for k in zone_of.get(t2, ()):
                cz.append((i, k))
            return False

        self._manager.collide(None, cb)
        return cz, cc

    def _signed(self, o1, o2, zone_k: int | None, cap_i: int | None, a=None, b=None) -> float:
        fcl = self._fcl
        d = fcl.distance(o1, o2, self._dreq, fcl.DistanceResult())
        if d >= 0:
            if zone_k is not None and self._is_mesh[zone_k] and self._in_box(a, b, zone_k):
                # No surface contact: the capsule is wholly outside or wholly inside the solid.
                z = self.zones[zone_k]
                local = (0.5 * (a + b) - np.array(z.center)) @ z.rotation
                if z.mesh.contains(local):
                    return -float(d)
            return float(d)
        if zone_k is not None and self._is_mesh[zone_k]:
            res = fcl.CollisionResult()
            fcl.collide(o1, o2, self._depth_req, res)
            depth = max((c.penetration_depth for c in res.contacts), default=0.0)
            return -max(float(depth), 1e-9)
        return float(min(fcl.distance(o1, o2, self._sreq, fcl.DistanceResult()), -1e-12))

    def _in_box(self, a: np.ndarray, b: np.ndarray, k: int) -> bool:
        """Both segment ends inside zone k's box (necessary for lying inside the solid)."""
        lo, hi = self._zlo[k], self._zhi[k]
        return bool(np.all((a >= lo) & (a <= hi) & (b >= lo) & (b <= hi)))

    def __call__(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearances of capsules (a[i], b[i], radii[i]) to zones (m, n_zones) and to each other (m, m)."""
        fcl = self._fcl
        axis = (b - a).tolist()
        mid = 0.5 * (a + b)
        for i in range(self.m):
            ax, ay, az = axis[i]
            L = math.sqrt(ax * ax + ay * ay + az * az)
            tf = fcl.Transform(capsule_quaternion(ax / L, ay / L, az / L), mid[i])
            self._caps[i].setTransform(tf)
            self._proxies[i].setTransform(tf)
        self._manager.update(self._proxies)
        cz, cc = self._pairs(mid.tolist())
        # Lower bounds from axis-aligned boxes for everything, exact values for close pairs.
        lo = np.minimum(a, b) - self.radii[:, None]
        hi = np.maximum(a, b) + self.radii[:, None]
        gap_z = np.linalg.norm(np.maximum(0.0, np.maximum(self._zlo[None] - hi[:, None],
                                                          lo[:, None] - self._zhi[None])), axis=2)
        z = np.maximum(gap_z, self.band)
        gap_c = np.linalg.norm(np.maximum(0.0, np.maximum(lo[None] - hi[:, None], lo[:, None] - hi[None])),
                               axis=2)
        p = np.maximum(gap_c, self.band)
        p[self._skip_mask] = np.inf
        req, n_exact = self._creq, 0
        exact = set()
        for i, k in cz:
            # Grown capsule touching the zone <=> clearance below the band: then query exactly.
            if fcl.collide(self._proxies[i], self._zone_objs[k], req, fcl.CollisionResult()):
                z[i, k] = self._signed(self._caps[i], self._zone_objs[k], k, i, a[i], b[i])
                exact.add((i, k))
                n_exact += 1
        for i, j in cc:  # capsule-capsule distances are closed form in FCL: cheap, always exact
            p[i, j] = p[j, i] = self._signed(self._caps[i], self._caps[j], None, None)
            n_exact += 1
        self.n_exact = n_exact
        # Inside-mesh check for parts whose box overlaps a mesh zone but got no contact.
        if self._is_mesh.any():
            inside_box = np.all((a[:, None] >= self._zlo[None]) & (a[:, None] <= self._zhi[None]) &
                                (b[:, None] >= self._zlo[None]) & (b[:, None] <= self._zhi[None]), axis=2)
            cand = np.argwhere(inside_box & self._is_mesh[None, :])
            for i, k in cand:
                if (int(i), int(k)) in exact:
                    continue
                zn = self.zones[k]
                local = (0.5 * (a[i] + b[i]) - np.array(zn.center)) @ zn.rotation
                if zn.mesh.contains(local):
                    z[i, k] = self._signed(self._caps[i], self._zone_objs[k], int(k), int(i), a[i], b[i])
        return z, p
