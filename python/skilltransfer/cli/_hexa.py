"""``skilltransfer hexa demo``: the HEXA peg-in-hole-with-crank job (issue 12)."""

from __future__ import annotations

import argparse
import pathlib
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hexa", help="HEXA parallel robot: multiple-model task reconstruction")
    hsub = p.add_subparsers(dest="hexa_command", required=True, metavar="TOOL")
    d = hsub.add_parser("demo", help="reconstruct a synthetic demonstration and execute it with and "
                                     "without the twist (writes report.json and plots)")
    d.add_argument("--out", type=pathlib.Path, required=True, help="output folder")
    d.add_argument("--trials", type=int, default=100, help="randomised lateral errors (default 100)")
    d.add_argument("--seed", type=int, default=0, help="seed of the demonstration and the errors")
    d.add_argument("--max-error-mm", type=float, default=1.8,
                   help="radius of the disc of lateral errors before contact [mm] (default 1.8)")
    d.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    d.set_defaults(func=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    from ..errors import InvalidInputError
    from ..pipelines.hexa import run_hexa_demo

    if not args.max_error_mm > 0:
        raise InvalidInputError(f"--max-error-mm: must be > 0, got {args.max_error_mm}")
    r = run_hexa_demo(args.out, trials=args.trials, seed=args.seed,
                      max_lateral_error_m=args.max_error_mm * 1e-3, plots=not args.no_plots)
    wo, wi, rec = r["without_twist"], r["with_twist"], r["reconstruction"]
    print(f"hexa demo: {r['trials']} trials; success without twist {wo['success_rate']:.0%}, with twist "
          f"{wi['success_rate']:.0%}; peak axial force {wo['peak_force_N']:.2f} N -> {wi['peak_force_N']:.2f} N; "
          f"circle errors r {rec['circle_radius_error_m'] * 1e3:.3f} mm, centre "
          f"{rec['circle_centre_error_m'] * 1e3:.3f} mm, axis {rec['axis_angle_error_deg']:.3f} deg",
          file=sys.stderr)
    return 0
