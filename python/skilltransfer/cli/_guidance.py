"""``skilltransfer guidance study --out DIR``: the simulated haptic-guidance user study."""

from __future__ import annotations

import argparse
import json
import pathlib


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("guidance", help="CHMM haptic guidance (simulated user study)")
    sp = p.add_subparsers(dest="guidance_command", required=True, metavar="GUIDANCE_COMMAND")
    s = sp.add_parser("study", help="eight simulated users, two tasks, with and without guidance")
    s.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    s.add_argument("--users", type=int, default=8, help="simulated operators (default 8)")
    s.add_argument("--law", default="proportional", help="guidance-law plugin (default proportional)")
    s.add_argument("--rate", type=float, default=200.0, help="haptic loop rate [Hz] (default 200)")
    s.add_argument("--operator-seed", type=int, default=7,
                   help="seed of the simulated operators (default 7, the documented study); other seeds "
                        "give other users")
    s.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="campaign executor for the runs (one per task and user; default local pool)")
    s.add_argument("--workers", type=int, default=None, help="local pool processes (default: every core)")
    s.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    s.set_defaults(func=study)


def study(args: argparse.Namespace) -> int:
    from ..errors import InvalidInputError
    from ..pipelines.guidance_study import run_guidance_study

    if args.users < 2:
        raise InvalidInputError(f"--users: need at least 2 for a paired test, got {args.users}")
    from ..experiments import make_executor

    ex = make_executor(args.executor, workers=args.workers, address=args.address)
    rep = run_guidance_study(args.out, n_users=args.users, guidance=args.law, rate_hz=args.rate,
                             seed=args.operator_seed, executor=ex)
    summary = {task: {m: {"improved": v["improved"], "of": v["of"], "p": v["p_wilcoxon"]}
                      for m, v in r["metrics"].items()} for task, r in rep["tasks"].items()}
    print(json.dumps({"out": str(args.out), "tasks": summary}, indent=1))
    return 0
