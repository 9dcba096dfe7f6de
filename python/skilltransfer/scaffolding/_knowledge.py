"""The knowledge base (knot-tying paper, "Feature extraction").

"This knowledge base consists of a general and a specific part." The general part is what every
task can use: the tasklet types and their generators (trajectory generator for lines, the fluid
simulation for 2-D primitives). It is fixed; here it records which plugin class (and which
distribution) provided each tasklet type the task uses. The task-specific part holds the task
template and the features extracted from the accepted demonstrations: per tasklet the merged
(mean) features with their spread (``<key>_std``), the per-demonstration features and the
timing of primitives and chunk sections.

Storage: ``NAME.json`` (versioned, human-readable) plus a content-addressed array file
``NAME.<sha256[:16]>.npz``, both written atomically; the JSON names the array file and records its
SHA-256 so a torn pair is detected. The arrays are written first under their new name, then the
JSON is replaced: until the JSON write completes the previous JSON still points at the previous
array file, which is untouched, so a failed save never makes the previous knowledge base
unloadable. Array files no JSON refers to any more are removed after a successful save. A corrupt,
truncated or newer-version file raises :class:`KnowledgeBaseError` (a :class:`DataFormatError`)
naming the file and the problem; nothing is ever half-read.

Feature values may be ``None`` (stored as JSON ``null``) and non-finite floats (stored as 0-d
arrays); feature keys may contain any character: array names escape ``%`` and ``/``, so a key
``"a/b"`` can never overwrite the entry ``b`` of a table ``a``.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pathlib
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from glob import escape as glob_escape

import numpy as np

from .._atomic import atomic_write_bytes, atomic_write_text, npz_bytes
from ..errors import DataFormatError, InvalidInputError
from ._template import TaskTemplate, parse_template

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "KnowledgeBase", "KnowledgeBaseError", "kb_paths"]

FORMAT_NAME = "skilltransfer.knowledge_base"
FORMAT_VERSION = 1
_ARRAY = "__array__"


class KnowledgeBaseError(DataFormatError):
    """A knowledge-base file is missing, corrupt, truncated or from a newer version."""


def kb_paths(path: str | os.PathLike[str]) -> tuple[pathlib.Path, pathlib.Path]:
    """The JSON file and the legacy ``NAME.npz`` of a knowledge base given as ``NAME``,
    ``NAME.json`` or ``NAME.npz``.

    :meth:`KnowledgeBase.save` writes its arrays to a content-addressed ``NAME.<hash>.npz``
    (the JSON's ``npz`` field names it); ``NAME.npz`` is what format-1 files written before that
    change use.
    """
    p = pathlib.Path(path)
    if p.suffix in (".json", ".npz"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".json"), p.with_name(p.name + ".npz")


def _escape(part: str) -> str:
    """Array-name component with ``%`` and ``/`` escaped (injective, so names never collide)."""
    return part.replace("%", "%25").replace("/", "%2F")


def _array_file_name(stem: str, digest: str) -> str:
    return f"{stem}.{digest[:16]}.npz"


def _is_plain_file_name(name: object) -> bool:
    """A bare file name in the JSON's own folder: no directory part, not ``.``/``..``."""
    if not isinstance(name, str) or not name or name in (".", ".."):
        return False
    seps = [os.sep] + ([os.altsep] if os.altsep else []) + ["/", "\\"]
    return not any(sep in name for sep in seps) and "\x00" not in name


@dataclass
class KnowledgeBase:
    """General plus task-specific knowledge of one task.

    Attributes
    ----------
    template : TaskTemplate
        The task (task-specific part).
    features : dict
        Tasklet id -> merged features (means and ``<key>_std`` spreads) over accepted
        demonstrations; arrays in SI units in the tasklet's anchoring frame.
    demo_features : dict
        Tasklet id -> list of per-demonstration features (in acceptance order).
    timing : dict
        Tasklet id -> {"duration_s", "duration_s_std", "chunk_before_s", "chunk_before_s_std"}.
    demonstrations : list of dict
        One entry per demonstration seen: ``name``, ``accepted``, and for rejected ones
        ``tasklet`` and ``reason``.
    general : dict
        Tasklet type -> {"class", "distribution", "generator"} (general part).
    info : dict
        Free-form provenance (software version, creation time).
    """

    template: TaskTemplate
    features: dict[str, dict[str, Any]]
    demo_features: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    timing: dict[str, dict[str, float]] = field(default_factory=dict)
    demonstrations: list[dict[str, Any]] = field(default_factory=list)
    general: dict[str, dict[str, str]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_accepted(self) -> int:
        return sum(1 for d in self.demonstrations if d.get("accepted"))

    # -- storage --------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> tuple[pathlib.Path, pathlib.Path]:
        """Write ``NAME.json`` and ``NAME.npz`` atomically; returns both paths."""
        jpath, npath = kb_paths(path)
        arrays: dict[str, np.ndarray] = {}

        def enc(value: Any, key: str) -> Any:
            if isinstance(value, np.ndarray):
                if value.dtype.hasobject or value.dtype.kind not in "biufc":
                    raise InvalidInputError(f"knowledge base {key}: arrays must be numeric, got dtype "
                                            f"{value.dtype} (None or objects inside an array cannot be stored)")
                if key in arrays:  # cannot happen with escaped names; never overwrite silently
                    raise InvalidInputError(f"knowledge base {key}: two entries map to one array name")
                arrays[key] = np.ascontiguousarray(value)
                return {_ARRAY: key}
            if isinstance(value, (np.floating, np.integer, np.bool_)):
                value = value.item()
            if isinstance(value, Mapping):
                out: dict[str, Any] = {}
                for k, v in value.items():
                    if not isinstance(k, str):
                        raise InvalidInputError(f"knowledge base {key}: keys must be strings, got {k!r}")
                    out[k] = enc(v, f"{key}/{_escape(k)}")
                return out
            if isinstance(value, (list, tuple)):
                return [enc(v, f"{key}/{i}") for i, v in enumerate(value)]
            if isinstance(value, float) and not np.isfinite(value):
                arrays[key] = np.asarray(value)
                return {_ARRAY: key}
            if value is None or isinstance(value, (bool, int, float, str)):
                return value
            raise InvalidInputError(f"knowledge base {key}: cannot store a {type(value).__name__} "
                                    "(numbers, strings, None, arrays, lists and tables only)")

        body = {
            "template_source": self.template.source,
            "features": enc(self.features, "features"),
            "demo_features": enc(self.demo_features, "demo_features"),
            "timing": enc(self.timing, "timing"),
            "demonstrations": enc(self.demonstrations, "demonstrations"),
            "general": self.general,
            "info": enc(self.info, "info"),
        }
        blob = npz_bytes(**arrays)
        digest = hashlib.sha256(blob).hexdigest()
        apath = jpath.with_name(_array_file_name(jpath.stem, digest))
        doc = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "npz": apath.name,
               "npz_sha256": digest, **body}
        text = json.dumps(doc, indent=1, allow_nan=False)
        # Arrays first, under a name of their own: the previous JSON still points at the
        # previous (untouched) array file until the new JSON has replaced it atomically.
        if not (apath.is_file() and hashlib.sha256(apath.read_bytes()).hexdigest() == digest):
            atomic_write_bytes(apath, blob)
        atomic_write_text(jpath, text + "\n")
        self._remove_stale_arrays(jpath, keep=apath)
        return jpath, apath

    @staticmethod
    def _remove_stale_arrays(jpath: pathlib.Path, keep: pathlib.Path) -> None:
        """Delete array files of this knowledge base that the JSON no longer names."""
        stem = jpath.stem
        stale = [p for p in jpath.parent.glob(f"{glob_escape(stem)}.*.npz")
                 if p != keep and len(p.name) == len(stem) + 21
                 and all(c in "0123456789abcdef" for c in p.name[len(stem) + 1:-4])]
        legacy = jpath.with_name(stem + ".npz")
        if legacy.is_file():
            stale.append(legacy)
        for p in stale:
            try:
                p.unlink()
            except OSError:  # best effort: a stale file is harmless, the JSON names the live one
                pass

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> KnowledgeBase:
        """Read a knowledge base written by :meth:`save`.

        Raises
        ------
        KnowledgeBaseError
            Missing file, not JSON (corrupt or truncated), wrong format, a newer format version,
            NPZ checksum mismatch or unreadable/missing arrays.
        """
        jpath, npath = kb_paths(path)
        try:
            raw = jpath.read_bytes()
        except FileNotFoundError:
            raise KnowledgeBaseError(f"{jpath}: no such knowledge base file") from None
        except OSError as exc:
            raise KnowledgeBaseError(f"{jpath}: cannot read ({exc.strerror or exc})") from None
        try:
            doc = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise KnowledgeBaseError(f"{jpath}: corrupt or truncated knowledge base (not valid JSON: {exc})") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
            raise KnowledgeBaseError(f"{jpath}: not a skilltransfer knowledge base (format marker missing)")
        ver = doc.get("format_version")
        if not isinstance(ver, int):
            raise KnowledgeBaseError(f"{jpath}: format_version missing or not an integer")
        if ver > FORMAT_VERSION:
            raise KnowledgeBaseError(
                f"{jpath}: written in knowledge-base format {ver}, newer than this skilltransfer "
                f"reads (format {FORMAT_VERSION}); upgrade skilltransfer")
        missing = [k for k in ("template_source", "features", "npz_sha256") if k not in doc]
        if missing:
            raise KnowledgeBaseError(f"{jpath}: incomplete knowledge base, missing {missing}")
        npz_name = doc.get("npz", npath.name)
        if not _is_plain_file_name(npz_name):
            raise KnowledgeBaseError(f"{jpath}: field 'npz' must be the bare name of the array file next to "
                                     f"it, got {npz_name!r}")
        npz_file = jpath.with_name(npz_name)
        try:
            blob = npz_file.read_bytes()
        except FileNotFoundError:
            raise KnowledgeBaseError(f"{npz_file}: array file of knowledge base {jpath.name} is missing") from None
        except OSError as exc:
            raise KnowledgeBaseError(f"{npz_file}: cannot read ({exc.strerror or exc})") from None
        if not isinstance(doc["npz_sha256"], str):
            raise KnowledgeBaseError(f"{jpath}: field 'npz_sha256' must be a string")
        if hashlib.sha256(blob).hexdigest() != doc["npz_sha256"]:
            raise KnowledgeBaseError(
                f"{npz_file}: does not match {jpath.name} (checksum differs: truncated, corrupt or "
                "from another save)")
        try:
            z = np.load(io.BytesIO(blob), allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise KnowledgeBaseError(f"{npz_file}: unreadable arrays (a single .npy, not an NPZ archive)")
            with z:
                arrays = {k: z[k] for k in z.files}
        except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, OSError, EOFError, zlib.error,
                NotImplementedError) as exc:
            raise KnowledgeBaseError(f"{npz_file}: unreadable arrays ({type(exc).__name__}: {exc})") from None
        odd = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
        if odd:
            raise KnowledgeBaseError(f"{npz_file}: members {odd} are not .npy arrays")

        def dec(value: Any) -> Any:
            if isinstance(value, dict):
                if set(value) == {_ARRAY}:
                    key = value[_ARRAY]
                    if not isinstance(key, str) or key not in arrays:
                        raise KnowledgeBaseError(f"{npz_file}: array {key!r} referenced by {jpath.name} is missing")
                    a = arrays[key]
                    return a.item() if a.ndim == 0 else a
                return {k: dec(v) for k, v in value.items()}
            if isinstance(value, list):
                return [dec(v) for v in value]
            return value

        try:
            template = parse_template(doc["template_source"], source_name=f"{jpath.name}:template")
        except DataFormatError:
            raise
        except Exception as exc:  # noqa: BLE001 - a stored template must never crash loading
            raise KnowledgeBaseError(f"{jpath}: stored template is invalid ({exc})") from None
        features = dec(doc["features"])
        if not isinstance(features, dict) or not all(isinstance(v, dict) for v in features.values()):
            raise KnowledgeBaseError(f"{jpath}: features must map tasklet ids to feature tables")
        unknown = sorted(set(features) - {t.id for t in template.tasklets})
        if unknown:
            raise KnowledgeBaseError(f"{jpath}: features for tasklets {unknown} that the template lacks")
        return cls(template=template, features=features,
                   demo_features=dec(doc.get("demo_features", {})), timing=dec(doc.get("timing", {})),
                   demonstrations=dec(doc.get("demonstrations", [])), general=doc.get("general", {}),
                   info=dec(doc.get("info", {})))
