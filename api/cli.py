"""The ``hexcot`` command line: thin argument parsing over costmodel and planner.

Every subcommand prints a readable summary or, with ``--json``, one JSON object. Bad input exits with status 2
and a one-line message naming the flag; no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from costmodel.errors import CostModelError

EXIT_USAGE = 2


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _finite(flag: str, positive: bool = False):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be a number: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{flag} must be finite: {text!r}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"{flag} must be > 0: {text!r}")
        return value

    return parse


def _robot_from_args(args):
    from costmodel.params import RobotParams, robot_preset

    robot = robot_preset(getattr(args, "robot", None) or "paper-30g")
    changes = {}
    if getattr(args, "freq", None) is not None:
        changes["freq"] = args.freq
    if getattr(args, "mass", None) is not None:
        changes["mass"] = args.mass
    return robot.replace(**changes) if changes else robot


def _fmt(value: float, spec: str) -> str:
    return format(value, spec) if math.isfinite(value) else "inf"


def cmd_sim(args) -> int:
    from costmodel.compliant import simulate
    from costmodel.params import Surface
    from costmodel.rigid import simulate_rigid

    robot = _robot_from_args(args)
    surface = Surface(mu=args.mu, k_s=args.ks)
    run = simulate_rigid if args.rigid else simulate
    r = run(robot, surface, args.slope)
    if args.json:
        print(json.dumps(r.to_dict(), indent=2))
        return 0
    fr = r.fractions
    print(f"hexcot sim: {r.model} legs, slope {r.slope:g} rad, mu {surface.mu:g}, k_s {surface.k_s:g} N/m, "
          f"f_c {robot.freq:g} Hz")
    if not r.feasible:
        print(f"  infeasible: {r.status} after {r.cycles} cycles (mean speed {r.speed_mps:.4g} m/s); COT = inf")
        return 0
    print(f"  steady after {r.cycles} cycles ({r.status})")
    print(f"  speed_mps        {r.speed_mps:.4f}")
    print(f"  cot              {_fmt(r.cot, '.4f')}   (no regeneration: {_fmt(r.cot_no_regen, '.4f')})")
    print(f"  coc              {_fmt(r.coc, '.4f')}")
    print(f"  per steady cycle: input_j {r.input_j:.4e}, distance_m {r.distance_m:.4e}")
    print(f"    sliding_j {r.sliding_j:.4e} ({fr['sliding']:.1%})  gravity_j {r.gravity_j:.4e} ({fr['gravity']:.1%})")
    print(f"    elastic_j {r.elastic_j:.4e} ({fr['elastic']:.1%})  kinetic_j {r.kinetic_j:.4e} ({fr['kinetic']:.2%})")
    print(f"  balance_error    {r.balance_error:.2e} (max over all steps {r.balance_error_max:.2e})")
    return 0


def cmd_reproduce(args) -> int:
    from costmodel.reproduce import reproduce

    report = reproduce(args.out, quick=args.quick)
    print(f"wrote {report}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexcot",
        description="Energy-aware route planning for small hexapedal robots (Zarrouk & Fearing's cost-of-transport "
        "model). SI units; slopes are inclination angles in radians, positive uphill.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("sim", help="steady-state locomotion of the robot on one slope and surface",
                       description="Run the hexapod model from rest to steady state and print speed, COT, COC and "
                       "the energy breakdown of the steady cycle.")
    p.add_argument("--slope", type=_finite("--slope"), default=0.2, help="inclination lambda [rad], + uphill (0.2)")
    p.add_argument("--mu", type=_finite("--mu", positive=True), default=0.5, help="friction coefficient (0.5)")
    p.add_argument("--ks", type=_finite("--ks", positive=True), default=100.0,
                   help="surface tangential stiffness k_s [N/m] (100)")
    p.add_argument("--freq", type=_finite("--freq", positive=True), default=None, help="cycle frequency f_c [Hz] (10)")
    p.add_argument("--mass", type=_finite("--mass", positive=True), default=None, help="robot mass [kg] (0.03)")
    p.add_argument("--rigid", action="store_true", help="rigid-leg ODE model (Sec. III) instead of compliant legs")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser("reproduce", help="reproduce the paper's figures 3-9 and claims table",
                       description="Write PNG figures matching the paper's Figs. 3-9 and reproduction.md, a table of "
                       "the paper's quantitative claims with hexcot's values.")
    p.add_argument("--out", default="docs", help="output directory (docs)")
    p.add_argument("--quick", action="store_true", help="coarser sweeps (for tests)")
    p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CostModelError, KeyError, CliError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        print(f"hexcot {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"hexcot {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
