"""Deprecated alias of :mod:`skilltransfer.validation` (plugins written against 0.1 import it)."""

from .validation import *  # noqa: F401,F403
from .validation import __all__  # noqa: F401
