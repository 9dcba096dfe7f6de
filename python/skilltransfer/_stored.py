"""Stored learned models: one versioned JSON document plus one NPZ of arrays (DESIGN.md).

``NAME.json`` holds the format marker, version, the NPZ file name and its SHA-256, and the
model's body (JSON values; arrays replaced by ``{"__array__": key}``); ``NAME.npz`` holds the
arrays (no pickles). Both are written atomically, the NPZ first, so a crash between the writes
leaves a checksum mismatch that :func:`load_stored` reports rather than a half-read model.
This is the knowledge base's storage scheme generalised for other models (task libraries).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pathlib
import zipfile
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._atomic import atomic_write_bytes, atomic_write_text, npz_bytes
from .errors import DataFormatError

__all__ = ["stored_paths", "save_stored", "load_stored"]

_ARRAY = "__array__"


def stored_paths(path: str | os.PathLike[str]) -> tuple[pathlib.Path, pathlib.Path]:
    """The JSON and NPZ file of a model given as ``NAME``, ``NAME.json`` or ``NAME.npz``."""
    p = pathlib.Path(path)
    if p.suffix in (".json", ".npz"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".json"), p.with_name(p.name + ".npz")


def save_stored(path: str | os.PathLike[str], format_name: str, format_version: int,
                body: Mapping[str, Any]) -> tuple[pathlib.Path, pathlib.Path]:
    """Write ``body`` (JSON values and numpy arrays, nested) as ``NAME.json`` + ``NAME.npz``."""
    jpath, npath = stored_paths(path)
    arrays: dict[str, np.ndarray] = {}

    def enc(value: Any, key: str) -> Any:
        if isinstance(value, np.ndarray):
            arrays[key] = np.ascontiguousarray(value)
            return {_ARRAY: key}
        if isinstance(value, (np.floating, np.integer, np.bool_)):
            value = value.item()
        if isinstance(value, float) and not np.isfinite(value):
            arrays[key] = np.asarray(value)
            return {_ARRAY: key}
        if isinstance(value, Mapping):
            return {str(k): enc(v, f"{key}/{k}") for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [enc(v, f"{key}/{i}") for i, v in enumerate(value)]
        return value

    encoded = enc(dict(body), "body")
    blob = npz_bytes(**arrays)
    doc = {"format": format_name, "format_version": int(format_version), "npz": npath.name,
           "npz_sha256": hashlib.sha256(blob).hexdigest(), "body": encoded}
    text = json.dumps(doc, indent=1, allow_nan=False)
    atomic_write_bytes(npath, blob)
    atomic_write_text(jpath, text + "\n")
    return jpath, npath


def load_stored(path: str | os.PathLike[str], format_name: str, max_version: int,
                error: type[DataFormatError] = DataFormatError) -> tuple[int, dict[str, Any]]:
    """Read a model written by :func:`save_stored`; returns ``(format_version, body)``.

    Raises
    ------
    error (a DataFormatError subclass)
        Missing file, not JSON, another format, a newer version, checksum mismatch, unreadable
        or missing arrays; the message names the file and the problem.
    """
    jpath, npath = stored_paths(path)
    try:
        raw = jpath.read_bytes()
    except FileNotFoundError:
        raise error(f"{jpath}: no such file") from None
    except OSError as exc:
        raise error(f"{jpath}: cannot read ({exc.strerror or exc})") from None
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise error(f"{jpath}: corrupt or truncated (not valid JSON: {exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != format_name:
        raise error(f"{jpath}: not a {format_name} file (format marker missing or different)")
    ver = doc.get("format_version")
    if not isinstance(ver, int):
        raise error(f"{jpath}: format_version missing or not an integer")
    if ver > max_version:
        raise error(f"{jpath}: written in format {ver}, newer than this skilltransfer reads "
                    f"({max_version}); upgrade skilltransfer")
    if "npz_sha256" not in doc or "body" not in doc:
        raise error(f"{jpath}: incomplete, missing 'npz_sha256' or 'body'")
    npz_file = jpath.with_name(str(doc.get("npz", npath.name)))
    try:
        blob = npz_file.read_bytes()
    except FileNotFoundError:
        raise error(f"{npz_file}: array file of {jpath.name} is missing") from None
    if hashlib.sha256(blob).hexdigest() != doc["npz_sha256"]:
        raise error(f"{npz_file}: does not match {jpath.name} (checksum differs: truncated, "
                    "corrupt or from another save)")
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise error(f"{npz_file}: unreadable arrays ({exc})") from None

    def dec(value: Any) -> Any:
        if isinstance(value, dict):
            if set(value) == {_ARRAY}:
                key = value[_ARRAY]
                if key not in arrays:
                    raise error(f"{npz_file}: array {key!r} referenced by {jpath.name} is missing")
                a = arrays[key]
                return a.item() if a.ndim == 0 else a
            return {k: dec(v) for k, v in value.items()}
        if isinstance(value, list):
            return [dec(v) for v in value]
        return value

    body = dec(doc["body"])
    if not isinstance(body, dict):
        raise error(f"{jpath}: body must be a JSON object")
    return ver, body
