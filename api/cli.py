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
    from costmodel.compliant import SimOptions, simulate
    from costmodel.params import Surface
    from costmodel.rigid import simulate_rigid

    robot = _robot_from_args(args)
    surface = Surface(mu=args.mu, k_s=args.ks)
    options = SimOptions(heading_hold=not args.free_yaw)
    run = simulate_rigid if args.rigid else simulate
    r = run(robot, surface, args.slope, options=options)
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


def _axis(flag: str, log_ok: bool = False):
    """Parse an axis: a comma list 'a,b,c', a range 'start:stop:step' (stop included), or 'log:start:stop:n'."""

    def parse(text: str) -> tuple[float, ...]:
        import numpy as np

        try:
            if text.startswith("log:"):
                if not log_ok:
                    raise ValueError
                a, b, n = text[4:].split(":")
                values = np.geomspace(float(a), float(b), int(n))
            elif ":" in text:
                a, b, step = (float(v) for v in text.split(":"))
                if not step > 0:
                    raise ValueError
                values = np.arange(a, b + step / 2, step)
            else:
                values = np.array([float(v) for v in text.split(",")])
        except ValueError:
            forms = "'a,b,c', 'start:stop:step'" + (" or 'log:start:stop:n'" if log_ok else "")
            raise argparse.ArgumentTypeError(f"{flag} must be {forms}: {text!r}") from None
        return tuple(float(v) for v in np.round(values, 12))

    return parse


def _load_robot(args):
    from costmodel.params import RobotParams, robot_preset

    if args.robot_file:
        try:
            with open(args.robot_file, encoding="utf-8") as fh:
                data = json.load(fh)
        except ValueError as exc:
            raise CliError(f"--robot-file {args.robot_file}: not valid JSON ({exc})") from None
        if not isinstance(data, dict):
            raise CliError(f"--robot-file {args.robot_file}: must hold a JSON object of RobotParams fields")
        return RobotParams.from_dict(data)
    return robot_preset(args.robot)


def cmd_table_build(args) -> int:
    from costmodel.table import TableGrid, build_table, default_table_path

    robot = _load_robot(args)
    base = TableGrid()
    grid = TableGrid(slopes=args.slopes or base.slopes, mus=args.mu or base.mus, kss=args.ks or base.kss)
    out = args.out or default_table_path()
    command = "hexcot " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("hexcot") else None
    table = build_table(robot, grid, workers=args.workers, quiet=args.quiet, command=command)
    path = table.save(out)
    md = table.metadata
    if not args.quiet:
        print(f"wrote {path}: {md['points']} grid points in {md['build_seconds']:.1f} s "
              f"({md['build_seconds'] / md['points'] * 1e3:.2f} ms per point), model {md['model_version']}")
    return 0


def _table(args):
    from costmodel.table import CotTable

    return CotTable.load(args.table)


def cmd_cot(args) -> int:
    table = _table(args)
    if args.curve:
        curve = table.curve(args.mu, args.ks)
        if args.plot:
            _plot_curve(curve, args.plot)
        if args.json:
            print(json.dumps(curve, indent=2))
        else:
            print(f"COT curve for mu {args.mu:g}, k_s {args.ks:g} N/m: critical slope "
                  f"{curve['critical_slope_rad']:.4f} rad, optimal climbing slope "
                  f"{_fmt(curve['optimal_climb_slope_rad'] or math.nan, '.4f')} rad")
            print(f"  {'slope_rad':>9} {'cot':>8} {'coc':>8} {'speed_mps':>9}")
            for s, c, k, v in zip(curve["slope_rad"], curve["cot"], curve["coc"], curve["speed_mps"]):
                print(f"  {s:9.3f} {_fmt(c if c is not None else math.inf, '8.4f'):>8} "
                      f"{_fmt(k if k is not None else math.inf, '8.4f'):>8} {v:9.4f}")
            if args.plot:
                print(f"wrote {args.plot}")
        return 0
    if args.slope is None:
        raise CliError("--slope is required unless --curve is given")
    cot = table.cot(args.slope, args.mu, args.ks)
    out = {
        "slope_rad": args.slope,
        "mu": args.mu,
        "k_s_n_per_m": args.ks,
        "feasible": bool(math.isfinite(cot)),
        "cot": cot,
        "cot_regen": table.cot(args.slope, args.mu, args.ks, regen=True),
        "coc": table.coc(args.slope, args.mu, args.ks),
        "speed_mps": table.speed(args.slope, args.mu, args.ks),
    }
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()},
                         indent=2))
    else:
        state = "feasible" if out["feasible"] else "impassable"
        print(f"slope {args.slope:g} rad, mu {args.mu:g}, k_s {args.ks:g} N/m: {state}")
        print(f"  cot        {_fmt(out['cot'], '.4f')} (no regeneration; with: {_fmt(out['cot_regen'], '.4f')})")
        print(f"  coc        {_fmt(out['coc'], '.4f')}")
        print(f"  speed_mps  {out['speed_mps']:.4f}")
    return 0


def _plot_curve(curve, path):
    from costmodel.plots import plot_cot_curve

    plot_cot_curve(curve, path)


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
    p.add_argument("--free-yaw", action="store_true",
                   help="let the heading rotate freely (eq. 8) instead of holding it (docs/model.md, item 13)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser("reproduce", help="reproduce the paper's figures 3-9 and claims table",
                       description="Write PNG figures matching the paper's Figs. 3-9 and reproduction.md, a table of "
                       "the paper's quantitative claims with hexcot's values.")
    p.add_argument("--out", default="docs", help="output directory (docs)")
    p.add_argument("--quick", action="store_true", help="coarser sweeps (for tests)")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("table", help="the COT lookup table (build)",
                       description="Build the COT/COC/speed lookup table over (slope, mu, k_s) from the simulator.")
    tsub = p.add_subparsers(dest="table_command", metavar="ACTION")
    tsub.required = True
    b = tsub.add_parser("build", help="sweep the grid and write the table (.npz)",
                        description="Sweep the grid with the compliant-leg model and write the table atomically. "
                        "Default grid: slopes -0.6:0.6:0.02 rad, mu 0.1..1.2 (10 values), k_s 20..1e5 N/m "
                        "(10 values, 1-2-5 series).")
    g = b.add_mutually_exclusive_group()
    g.add_argument("--robot", default="paper-30g", help="robot preset (paper-30g)")
    g.add_argument("--robot-file", help="JSON file with RobotParams fields (SI units)")
    b.add_argument("--out", help="output .npz (default: the shipped data/cot_table.npz)")
    b.add_argument("--slopes", type=_axis("--slopes"), help="slope axis [rad]: a,b,c or start:stop:step; write --slopes=-0.6:0.6:0.02 when it starts with -")
    b.add_argument("--mu", type=_axis("--mu"), help="mu axis, e.g. 0.1,0.3,0.5")
    b.add_argument("--ks", type=_axis("--ks", log_ok=True), help="k_s axis [N/m], e.g. log:20:1e5:8")
    b.add_argument("--workers", type=int, help="threads (default: all cores)")
    b.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    b.set_defaults(func=cmd_table_build)

    p = sub.add_parser("cot", help="look up COT, COC and speed in the table",
                       description="Query the COT table at one point, or print/plot the curves against slope.")
    p.add_argument("--slope", type=_finite("--slope"), help="inclination lambda [rad], + uphill")
    p.add_argument("--mu", type=_finite("--mu", positive=True), default=0.5, help="friction coefficient (0.5)")
    p.add_argument("--ks", type=_finite("--ks", positive=True), default=100.0, help="surface stiffness [N/m] (100)")
    p.add_argument("--curve", action="store_true", help="COT, COC and speed against slope")
    p.add_argument("--plot", help="with --curve: write the curves to this PNG")
    p.add_argument("--table", help="table file (default: the shipped one)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_cot)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CostModelError, KeyError, CliError, ValueError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        print(f"hexcot {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"hexcot {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
