"""``skilltransfer plugins``: list every plugin kind and name."""

from __future__ import annotations

import argparse
import json

from ..plugins import KINDS, get_registry


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plugins", help="list installed plugins of every kind")
    p.add_argument("--json", action="store_true",
                   help="print {kind: [names], ..., \"broken\": [{kind, name, distribution, error}]} as JSON "
                        "(exit status 1 when a plugin is broken, as in the text form)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    reg = get_registry()
    if args.json:
        # Load every plugin, as the text form does: a plugin that fails to import is listed
        # under "broken" with its error, never among the installed ones.
        out: dict[str, object] = {}
        broken: list[dict[str, str]] = []
        for kind in KINDS:
            loaded, failed = reg.load_all(kind)
            out[kind] = sorted(loaded)
            broken += [{"kind": kind, "name": f.name, "distribution": f.distribution, "error": f.error}
                       for f in failed]
        out["broken"] = broken
        print(json.dumps(out))
        return 1 if broken else 0
    status = 0
    for kind in KINDS:
        loaded, failed = reg.load_all(kind)
        print(f"{kind}:")
        for name, cls in loaded.items():
            print(f"  {name:<20} {cls.__module__}.{cls.__qualname__}  ({reg.distribution_of(kind, name)})")
        for f in failed:
            print(f"  {f.name:<20} FAILED to load ({f.distribution}): {f.error}")
            status = 1
    return status
