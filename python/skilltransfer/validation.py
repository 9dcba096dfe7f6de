"""Boundary validation helpers for the framework and for plugin authors.

Each returns a clean float64 array (or float) or raises
:class:`~skilltransfer.errors.InvalidInputError` whose message starts with the field name, so a
plugin that validates its inputs with them reports errors the way the framework does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "check_array",
    "check_points",
    "check_time",
    "check_positive",
    "check_finite_scalar",
]


def check_array(
    value: Any,
    name: str,
    *,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
    dtype: type = np.float64,
) -> np.ndarray:
    """Convert ``value`` to a contiguous array and check its shape and finiteness.

    Parameters
    ----------
    value : array_like
        What the caller passed.
    name : str
        The field's name, used in the error message.
    ndim : int, optional
        Required number of dimensions.
    shape : tuple of int or None, optional
        Required shape; ``None`` entries match any length.
    finite : bool
        Reject NaN and infinity.

    Raises
    ------
    InvalidInputError
        If the value is not numeric, has the wrong shape or holds non-finite entries.
    """
    try:
        arr = np.ascontiguousarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected numeric values, got {type(value).__name__} ({exc})") from None
    if shape is not None:
        ndim = len(shape)
    if ndim is not None and arr.ndim != ndim:
        raise InvalidInputError(f"{name}: expected {ndim}-D array, got shape {arr.shape}")
    if shape is not None:
        for axis, (want, got) in enumerate(zip(shape, arr.shape)):
            if want is not None and want != got:
                raise InvalidInputError(
                    f"{name}: expected shape {_fmt_shape(shape)}, got {arr.shape} (axis {axis})"
                )
    if finite and arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInputError(f"{name}: non-finite value at index {tuple(int(i) for i in bad)}")
    return arr


def _fmt_shape(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"


def check_points(value: Any, name: str, dim: int | None = 3, min_points: int = 1) -> np.ndarray:
    """Check an (n, dim) array of points; ``dim=None`` accepts 2 or 3 columns."""
    arr = check_array(value, name, ndim=2)
    if dim is None and arr.shape[1] not in (2, 3):
        raise InvalidInputError(f"{name}: expected 2 or 3 columns, got shape {arr.shape}")
    if dim is not None and arr.shape[1] != dim:
        raise InvalidInputError(f"{name}: expected shape (n, {dim}), got {arr.shape}")
    if arr.shape[0] < min_points:
        raise InvalidInputError(f"{name}: need at least {min_points} points, got {arr.shape[0]}")
    return arr


def check_time(value: Any, name: str, min_samples: int = 2) -> np.ndarray:
    """Check a 1-D array of time stamps [s]: finite and strictly increasing."""
    t = check_array(value, name, ndim=1)
    if t.shape[0] < min_samples:
        raise InvalidInputError(f"{name}: need at least {min_samples} samples, got {t.shape[0]}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise InvalidInputError(
            f"{name}: time stamps must be strictly increasing; t[{i}]={t[i]!r} >= t[{i + 1}]={t[i + 1]!r}"
        )
    return t


def check_positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Check a finite scalar > 0 (or >= 0 with ``allow_zero``)."""
    x = check_finite_scalar(value, name)
    if x < 0 or (x == 0 and not allow_zero):
        raise InvalidInputError(f"{name}: must be {'>= 0' if allow_zero else '> 0'}, got {x!r}")
    return x


def check_finite_scalar(value: Any, name: str) -> float:
    """Check a finite real scalar."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(x):
        raise InvalidInputError(f"{name}: must be finite, got {x!r}")
    return x
