#!/usr/bin/env python3
"""Run named benchmarks and print medians and ratios against a reference measured in the same run.

Each ``benchmarks/bench_<topic>.py`` defines ``BENCHMARKS``: a list of
:class:`benchmarks._harness.Benchmark`. A benchmark has a candidate callable and, optionally, a
reference callable solving the same problem (e.g. a numpy implementation of the same scheme);
both are timed here, interleaved, so the ratio is immune to the machine's load drifting.

Usage::

    python benchmarks/run.py               # every benchmark
    python benchmarks/run.py fluid trocar  # names containing these words
    python benchmarks/run.py --json out/bench.json --repeat 7
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks._harness import Benchmark, Result, format_table, measure  # noqa: E402


def discover() -> list[Benchmark]:
    found: list[Benchmark] = []
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(f"benchmarks.{path.stem}", path)
        assert spec and spec.loader
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        found.extend(getattr(mod, "BENCHMARKS", []))
    return found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("filters", nargs="*", help="run benchmarks whose name contains any of these")
    ap.add_argument("--repeat", type=int, default=5, help="timed repetitions of each callable")
    ap.add_argument("--json", type=pathlib.Path, help="also write the results as JSON here")
    ap.add_argument("--list", action="store_true", help="list benchmark names and exit")
    args = ap.parse_args(argv)
    benches = [b for b in discover() if not args.filters or any(f in b.name for f in args.filters)]
    if args.list:
        for b in benches:
            print(b.name)
        return 0
    if not benches:
        print("no benchmark matches", args.filters, file=sys.stderr)
        return 1
    results: list[Result] = []
    load = os.getloadavg()
    for b in benches:
        print(f"running {b.name} ...", file=sys.stderr, flush=True)
        results.append(measure(b, repeat=args.repeat))
    print(format_table(results))
    for r in results:
        for side, st in r.extra.items():
            print(f"{r.name} [{r.reference_name if side == 'reference' else 'candidate'}]: "
                  + ", ".join(f"{k} {v:.4g}" for k, v in st.items()))
    print(f"load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
          f"({os.cpu_count()} cores); at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([r.as_dict() for r in results], indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
