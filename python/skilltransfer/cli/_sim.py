"""``skilltransfer sim run TRAJ``: execute a trajectory in the simulated surgical workcell."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="simulated multi-arm surgical workcell (pybullet)")
    sp = p.add_subparsers(dest="sim_command", required=True, metavar="SIM_COMMAND")
    r = sp.add_parser("run", help="execute a trajectory file (NPZ/CSV demonstration) and report")
    r.add_argument("traj", type=pathlib.Path, help="trajectory: a demonstration file (.npz, .csv)")
    r.add_argument("--scene", default="four_arm", choices=("four_arm", "two_arm"))
    r.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    r.add_argument("--rate", type=float, default=150.0, help="controller rate [Hz] (default 150)")
    r.add_argument("--organ-position", type=float, nargs=3, default=(0.0, 0.0, 0.04),
                   metavar=("X", "Y", "Z"), help="organ centre [m] (default 0 0 0.04)")
    r.add_argument("--no-safety", action="store_true", help="bypass the partial-autonomy filter")
    r.add_argument("--force-limit", type=float, default=4.0, help="force limit [N] (default 4)")
    r.add_argument("--zones", type=pathlib.Path, default=None, metavar="FILE",
                   help="zone file (TOML; primitives and OBJ/STL meshes) instead of the scene's built-in zones")
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..io import load_demonstration
    from ..sim import execute_trajectory

    demo = load_demonstration(args.traj)
    zones = None
    if getattr(args, "zones", None) is not None:
        from ..sim import load_zone_file

        zones = load_zone_file(args.zones, organ_position=tuple(args.organ_position)).zones
    print(f"sim: executing {args.traj} ({', '.join(demo.arm_names)}, {demo.duration:.2f} s) "
          f"in {args.scene} at {args.rate:g} Hz", file=sys.stderr)
    rep = execute_trajectory(demo, scene=args.scene, organ_position=tuple(args.organ_position),
                             rate_hz=args.rate, out_dir=args.out, safety=not args.no_safety,
                             force_limit_n=args.force_limit, progress=True, zones=zones)
    summary = {
        "out": str(args.out), "collisions": rep["collisions"]["total"],
        "interventions": rep["interventions"]["total"],
        "rcm_error_max_m": rep["rcm_error_max_m"],
        "tracking_error_max_m": rep["tracking_error_max_m"],
        "min_clearance_m": {z: v["min_clearance_m"] for z, v in rep["zones"].items()},
    }
    print(json.dumps(summary, indent=2))
    return 0 if rep["collisions"]["total"] == 0 else 1
