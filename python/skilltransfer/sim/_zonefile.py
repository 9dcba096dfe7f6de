"""Zone files: forbidden zones (primitives and triangle meshes) described in TOML.

A zone file lists ``[[zone]]`` tables; the built-in scenes are one such file each
(``skilltransfer/sim/data/zones/<scene>.toml``). Example::

    version = 1
    scene = "four_arm"          # optional: the scene the zones belong to
    units = "mm"                # unit of every length in this file: m, cm or mm (default m)

    [[zone]]
    name = "organ"
    shape = "ellipsoid"         # sphere | ellipsoid | capsule | box | mesh
    frame = "organ"             # "organ": center relative to the organ centre; "world" (default)
    center = [0, 0, 0]
    size = [60, 50, 40]         # see ForbiddenZone.size
    margin = 2

    [[zone]]
    name = "tumour"
    shape = "mesh"
    file = "tumour.stl"         # OBJ or STL, relative to this file
    mesh_units = "mm"           # unit of the mesh file's coordinates (default: units)
    center = [10, 0, 35]        # where the mesh's origin goes
    rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]   # optional (or rpy_deg = [r, p, y])
    margin = 3

Every problem (unknown key, missing field, unknown unit or shape, missing, empty or
non-manifold mesh) raises :class:`~skilltransfer.errors.DataFormatError` naming the file, the
zone and the field.
"""

from __future__ import annotations

import pathlib
import tomllib
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import DataFormatError, InvalidInputError
from ._layout import ORGAN_CENTER
from ._mesh import UNITS, load_mesh

__all__ = ["ZoneFile", "load_zone_file", "builtin_zone_file", "BUILTIN_SCENES"]

BUILTIN_SCENES = ("four_arm", "two_arm")
_TOP_KEYS = {"version", "scene", "units", "zone", "description"}
_ZONE_KEYS = {"name", "shape", "frame", "center", "size", "margin", "rotation", "rpy_deg", "file",
              "mesh_units"}


@dataclass(frozen=True)
class ZoneFile:
    """A loaded zone file.

    Attributes
    ----------
    zones : list of ForbiddenZone
        In file order, placed for the ``organ_position`` given to :func:`load_zone_file`.
    scene : str or None
    source : str
    """

    zones: list
    scene: str | None
    source: str

    @property
    def has_meshes(self) -> bool:
        return any(z.is_mesh for z in self.zones)


def builtin_zone_file(scene: str) -> pathlib.Path:
    """Path of a built-in scene's zone file."""
    if scene not in BUILTIN_SCENES:
        raise InvalidInputError(f"scene: expected one of {list(BUILTIN_SCENES)}, got {scene!r}")
    from importlib import resources

    return pathlib.Path(str(resources.files("skilltransfer.sim").joinpath("data", "zones", f"{scene}.toml")))


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vec(z: dict, key: str, where: str, n: int = 3, default=None) -> np.ndarray:
    if key not in z:
        if default is not None:
            return np.asarray(default, float)
        raise DataFormatError(f"{where}: missing field {key!r}")
    v = z[key]
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise DataFormatError(f"{where}.{key}: expected {n} numbers, got {v!r}") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise DataFormatError(f"{where}.{key}: expected {n} finite numbers, got {v!r}")
    return a


def load_zone_file(path: str | pathlib.Path, *, organ_position: Sequence[float] = ORGAN_CENTER) -> ZoneFile:
    """Read a zone file (TOML) into forbidden zones.

    Parameters
    ----------
    path : path-like
        The zone file; mesh ``file`` entries are relative to its folder.
    organ_position : array_like, shape (3,)
        Organ centre [m] for zones with ``frame = "organ"``.

    Returns
    -------
    ZoneFile

    Raises
    ------
    DataFormatError
        On any problem with the file or a mesh it names.
    """
    from ._zones import ForbiddenZone

    p = pathlib.Path(path)
    if not p.is_file():
        raise DataFormatError(f"{p}: zone file not found")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise DataFormatError(f"{p}: not valid TOML ({exc})") from None
    unknown = set(doc) - _TOP_KEYS
    if unknown:
        raise DataFormatError(f"{p}: unknown top-level key(s) {sorted(unknown)}; expected {sorted(_TOP_KEYS)}")
    if doc.get("version", 1) != 1:
        raise DataFormatError(f"{p}.version: only version 1 is known, got {doc['version']!r}")
    units = doc.get("units", "m")
    if units not in UNITS:
        raise DataFormatError(f"{p}.units: unknown unit {units!r}; expected one of {sorted(UNITS)}")
    s = UNITS[units]
    organ = np.asarray(organ_position, float)
    raw = doc.get("zone", [])
    if not isinstance(raw, list) or not raw:
        raise DataFormatError(f"{p}: no [[zone]] tables")
    zones = []
    for i, z in enumerate(raw):
        name = z.get("name")
        where = f"{p}: zone[{i}]" + (f" {name!r}" if name else "")
        if not isinstance(name, str) or not name:
            raise DataFormatError(f"{where}: missing field 'name'")
        bad = set(z) - _ZONE_KEYS
        if bad:
            raise DataFormatError(f"{where}: unknown field(s) {sorted(bad)}; expected {sorted(_ZONE_KEYS)}")
        shape = z.get("shape")
        frame = z.get("frame", "world")
        if frame not in ("world", "organ"):
            raise DataFormatError(f"{where}.frame: expected 'world' or 'organ', got {frame!r}")
        center = _vec(z, "center", where) * s + (organ if frame == "organ" else 0.0)
        margin = z.get("margin", 0.002 / s)
        if not isinstance(margin, (int, float)) or margin < 0:
            raise DataFormatError(f"{where}.margin: expected a number >= 0, got {margin!r}")
        if "rotation" in z and "rpy_deg" in z:
            raise DataFormatError(f"{where}: give 'rotation' or 'rpy_deg', not both")
        R = None
        if "rotation" in z:
            try:
                R = np.asarray(z["rotation"], float)
            except (TypeError, ValueError):
                R = None
            if R is None or R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) \
                    or np.linalg.det(R) < 0:
                raise DataFormatError(f"{where}.rotation: expected a proper 3x3 rotation matrix")
        elif "rpy_deg" in z:
            R = _rpy(*np.radians(_vec(z, "rpy_deg", where)))
        try:
            if shape == "mesh":
                if "file" not in z:
                    raise DataFormatError(f"{where}: mesh zone needs field 'file'")
                mu = z.get("mesh_units", units)
                if mu not in UNITS:
                    raise DataFormatError(f"{where}.mesh_units: unknown unit {mu!r}; expected one of "
                                          f"{sorted(UNITS)}")
                mesh = load_mesh(p.parent / z["file"], mu)
                zones.append(ForbiddenZone(name, "mesh", tuple(center), (0, 0, 0), float(margin) * s,
                                           None if R is None else tuple(map(tuple, R)), mesh=mesh))
            else:
                if "file" in z or "mesh_units" in z:
                    raise DataFormatError(f"{where}: 'file' and 'mesh_units' belong to shape 'mesh'")
                size = _vec(z, "size", where) * s
                zones.append(ForbiddenZone(name, str(shape), tuple(center), tuple(size), float(margin) * s,
                                           None if R is None else tuple(map(tuple, R))))
        except DataFormatError as exc:
            msg = str(exc)
            raise DataFormatError(msg if msg.startswith(str(p)) else f"{where}: {msg}") from None
        except InvalidInputError as exc:
            raise DataFormatError(f"{where}: {exc}") from None
    names = [z.name for z in zones]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise DataFormatError(f"{p}: zone names must be unique; repeated {dup}")
    return ZoneFile(zones, doc.get("scene"), str(p))
