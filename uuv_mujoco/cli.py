"""The ``uuv-mujoco`` command line."""

from __future__ import annotations

import argparse
import json
import sys

from .plant.model_file import DEFAULT_VEHICLE, VEHICLES

__all__ = ["main"]


def _cmd_compare(args) -> int:
    from .compare import compare

    res = compare(
        args.vehicle,
        variant=args.variant,
        duration=args.duration,
        current=args.current,
        timestep=args.timestep,
        integrator=args.integrator,
    )
    if args.json:
        print(json.dumps(res.summary()))
        return 0
    print(
        f"MuJoCo plant ({res.variant}, {res.integrator} at {res.timestep_s * 1e3:g} ms) against the analytic "
        f"model, {res.vehicle}, {res.duration_s:g} s of open-loop input:"
    )
    rows = [
        ("position", "m", res.max_position_error_m, res.rms_position_error_m),
        ("orientation", "rad", res.max_orientation_error_rad, res.rms_orientation_error_rad),
        ("velocity v", "m/s", res.max_velocity_error_mps, res.rms_velocity_error_mps),
        ("angular velocity", "rad/s", res.max_angular_velocity_error_radps, res.rms_angular_velocity_error_radps),
    ]
    print(f"  {'difference':<18}{'max':>12}{'rms':>12}")
    for name, unit, mx, rm in rows:
        print(f"  {name + ' (' + unit + ')':<18}{mx:>12.3e}{rm:>12.3e}")
    print(f"  wall time {res.wall_time_s:.2f} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uuv-mujoco", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare", help="the MuJoCo plant against the analytic model under open-loop input")
    c.add_argument("--vehicle", default=DEFAULT_VEHICLE, help=f"one of {', '.join(VEHICLES)}, or a scene .xml")
    c.add_argument("--variant", choices=("exact", "fluid"), default="exact")
    c.add_argument("--duration", type=float, default=30.0, help="seconds (default 30)")
    c.add_argument(
        "--current", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"),
        help="uniform current, world frame, m/s (fluid variant only)",
    )
    c.add_argument("--timestep", type=float, default=None, help="override the scene's timestep (s)")
    c.add_argument("--integrator", default=None, help="override the scene's integrator (e.g. RK4, Euler)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_cmd_compare)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, RuntimeError) as exc:
        print(f"uuv-mujoco: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
