"""The ``skilltransfer`` command line.

Each sub-command lives in its own module ``_<name>.py`` exposing ``register(subparsers)``,
which adds its parser and sets ``func`` (called with the parsed arguments, returns an exit
code). Add a module to ``_COMMAND_MODULES`` to add a command.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from ..errors import SkillTransferError

__all__ = ["main", "build_parser"]

_COMMAND_MODULES = ("_plugins", "_info", "_demo", "_fluid", "_reproduce", "_learn", "_instantiate", "_sim",
                    "_evaluate", "_hexa", "_recognize", "_guidance", "_promp", "_campaign")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (all sub-commands)."""
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="skilltransfer", description="Teach robots manipulation skills from demonstrations."
    )
    parser.add_argument("--version", action="version", version=f"skilltransfer {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{mod}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``skilltransfer`` script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SkillTransferError as exc:
        # A user mistake or a failed run gets one clear line, not a traceback.
        print(f"skilltransfer {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
