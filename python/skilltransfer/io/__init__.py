"""Reading and writing demonstrations.

:func:`load_demonstration` dispatches on the path: an ``.npz`` file written by
:func:`save_demonstration`, a ``.csv`` file written by :func:`save_demonstration_csv`, or a
JIGSAWS kinematics file (``.txt`` with 76 columns). Every write is atomic.
"""

from __future__ import annotations

import os
import pathlib

from ..demonstration import Demonstration
from ..errors import DataFormatError
from ._csv import load_demonstration_csv, save_demonstration_csv
from ._jigsaws import (
    JIGSAWS_ARMS,
    JIGSAWS_BLOCK_COLUMNS,
    JIGSAWS_COLUMNS,
    JIGSAWS_RATE_HZ,
    JigsawsMeta,
    load_jigsaws_kinematics,
    load_jigsaws_meta,
    load_jigsaws_transcription,
    load_jigsaws_trial,
)
from ._npz import FORMAT_VERSION, load_demonstration_npz, save_demonstration

__all__ = [
    "FORMAT_VERSION",
    "JIGSAWS_ARMS",
    "JIGSAWS_BLOCK_COLUMNS",
    "JIGSAWS_COLUMNS",
    "JIGSAWS_RATE_HZ",
    "JigsawsMeta",
    "load_demonstration",
    "load_demonstration_csv",
    "load_demonstration_npz",
    "load_jigsaws_kinematics",
    "load_jigsaws_meta",
    "load_jigsaws_transcription",
    "load_jigsaws_trial",
    "save_demonstration",
    "save_demonstration_csv",
]


def load_demonstration(path: str | os.PathLike[str]) -> Demonstration:
    """Load a demonstration, choosing the reader by the file's suffix.

    Parameters
    ----------
    path : path-like
        ``*.npz`` (skilltransfer archive), ``*.csv`` (skilltransfer CSV) or ``*.txt``
        (JIGSAWS kinematics, 76 columns; a sibling transcription/meta file is read when the
        trial's folder layout is the dataset's).

    Raises
    ------
    DataFormatError
        If the file is missing, of an unknown kind or malformed (the message names the file and,
        for text formats, the line).
    """
    p = pathlib.Path(path)
    if not p.is_file():
        raise DataFormatError(f"{p}: no such file")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return load_demonstration_npz(p)
    if suffix == ".csv":
        return load_demonstration_csv(p)
    if suffix == ".txt":
        return load_jigsaws_trial(p)
    raise DataFormatError(f"{p}: unknown file kind {suffix!r}; expected .npz, .csv or JIGSAWS .txt")
