"""The skilltransfer archive: one NPZ holding every arm's arrays plus JSON metadata.

Layout: arrays are stored as ``<arm>/<field>`` (e.g. ``left/position``, ``left/joints.values``);
a ``__meta__`` entry holds UTF-8 JSON ``{"format": "skilltransfer.demonstration", "version": N,
"arms": [...], "metadata": {...}, "joints": {arm: {"joints": {"names": [...], "units": [...]}}},
"labels": {track: {"start": [...], "end": [...], "labels": [...]}}, "frames": {name: 4x4}}``
(version 2; version 1 files, without joints, labels and frames, still load). Floats in the JSON
round-trip exactly (shortest repr). Nothing is pickled: ``allow_pickle=False`` on read, and
object arrays are never written.
"""

from __future__ import annotations

import json
import os
import pathlib
import zipfile

import numpy as np

from .._atomic import atomic_write_bytes, npz_bytes
from ..demonstration import ArmRecording, Demonstration, JointStream
from ..labels import LabelTrack
from ..errors import DataFormatError, InvalidInputError

FORMAT_NAME = "skilltransfer.demonstration"
FORMAT_VERSION = 2
_ARM_FIELDS = ("time", "position", "orientation", "force", "torque", "force_time",
               "gripper_angle", "gripper_closed", "gripper_time")


def save_demonstration(demo: Demonstration, path: str | os.PathLike[str]) -> pathlib.Path:
    """Write ``demo`` to ``path`` (``.npz`` appended if missing), atomically.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    if not isinstance(demo, Demonstration):
        raise InvalidInputError(f"demo: expected Demonstration, got {type(demo).__name__}")
    p = pathlib.Path(path)
    if p.suffix.lower() != ".npz":
        p = p.with_name(p.name + ".npz")
    arrays: dict[str, np.ndarray] = {}
    for name, arm in demo.arms.items():
        for key, value in arm.arrays().items():
            arrays[f"{name}/{key}"] = value
    meta = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "arms": demo.arm_names,
            "metadata": dict(demo.metadata),
            "joints": {n: a.joint_specs() for n, a in demo.arms.items() if a.joint_specs()},
            "labels": {k: {"start": tr.start.tolist(), "end": tr.end.tolist(), "labels": list(tr.labels)}
                       for k, tr in demo.labels.items()},
            "frames": {k: np.asarray(T).tolist() for k, T in demo.frames.items()}}
    arrays["__meta__"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    atomic_write_bytes(p, npz_bytes(**arrays))
    return p


def load_demonstration_npz(path: str | os.PathLike[str]) -> Demonstration:
    """Read a demonstration written by :func:`save_demonstration`.

    Raises
    ------
    DataFormatError
        Not an NPZ, truncated, not a skilltransfer archive, a newer format version, or
        arrays that fail validation (the message names the file and the arm/field).
    """
    p = pathlib.Path(path)
    try:
        # Open the file ourselves so that it is closed even when np.load fails half-way.
        with open(p, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            files = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFormatError(f"{p}: not a readable NPZ archive ({exc})") from None
    if "__meta__" not in files:
        raise DataFormatError(f"{p}: not a skilltransfer demonstration (no __meta__ entry)")
    try:
        meta = json.loads(files.pop("__meta__").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"{p}: corrupt __meta__ entry ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise DataFormatError(f"{p}: not a skilltransfer demonstration (format {meta.get('format')!r})"
                              if isinstance(meta, dict) else f"{p}: corrupt __meta__ entry")
    version = meta.get("version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise DataFormatError(
            f"{p}: format version {version!r} is newer than this skilltransfer reads "
            f"({FORMAT_VERSION}); upgrade skilltransfer"
        )
    arms: dict[str, ArmRecording] = {}
    for name in meta.get("arms", []):
        fields = {k: files.get(f"{name}/{k}") for k in _ARM_FIELDS}
        if fields["time"] is None or fields["position"] is None:
            raise DataFormatError(f"{p}: arm {name!r} lacks time or position")
        try:
            specs = _dict_field(meta.get("joints", {}), "joints", p).get(name, {})
            for key in ("joints", "actuation"):
                fields[key] = _joint_stream(files, name, key, specs, p)
            arms[name] = ArmRecording(name=name, **fields)
        except InvalidInputError as exc:
            raise DataFormatError(f"{p}: {exc}") from None
    try:
        labels = {k: LabelTrack(v["start"], v["end"], v["labels"], name=k)
                  for k, v in _dict_field(meta.get("labels", {}), "labels", p).items()}
        frames = dict(_dict_field(meta.get("frames", {}), "frames", p))
        return Demonstration(arms, meta.get("metadata", {}), labels, frames)
    except (KeyError, TypeError) as exc:
        raise DataFormatError(f"{p}: __meta__ labels: malformed track ({type(exc).__name__}: {exc})") from None
    except InvalidInputError as exc:
        raise DataFormatError(f"{p}: {exc}") from None


def _dict_field(value: object, key: str, p: pathlib.Path) -> dict:
    if not isinstance(value, dict):
        raise DataFormatError(f"{p}: __meta__ field {key!r} must be an object, got {type(value).__name__}")
    return value


def _joint_stream(files: dict, arm: str, key: str, specs: object, p: pathlib.Path) -> JointStream | None:
    values = files.get(f"{arm}/{key}.values")
    if values is None:
        return None
    spec = specs.get(key) if isinstance(specs, dict) else None
    if not isinstance(spec, dict) or "names" not in spec or "units" not in spec:
        raise DataFormatError(f"{p}: arm {arm!r} {key}: names and units missing from __meta__")
    return JointStream(values, tuple(spec["names"]), tuple(spec["units"]), files.get(f"{arm}/{key}.time"))
