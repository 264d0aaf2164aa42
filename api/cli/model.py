"""The model commands: ``sim`` (one steady state), ``reproduce`` (the paper's figures), ``table build`` and ``cot``
(the COT lookup table)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, Any

from .args import Parser, axis, finite
from .errors import EXIT_OK, CliError
from .format import print_cot_curve, print_cot_point, print_json, print_sim
from .progress import ProgressBar
from .robots import add_robot_args

if TYPE_CHECKING:
    from hexcot.costmodel.params import RobotParams


def cmd_sim(args: argparse.Namespace) -> int:
    """``hexcot sim``: run the hexapod model from rest to steady state on one slope (or plane) and surface."""
    from hexcot.costmodel.compliant import SimOptions, simulate
    from hexcot.costmodel.params import Surface, robot_preset
    from hexcot.costmodel.rigid import simulate_rigid

    robot = robot_preset("paper-30g")
    changes = {key: getattr(args, key) for key in ("freq", "mass") if getattr(args, key) is not None}
    if changes:
        robot = robot.replace(**changes)
    surface = Surface(mu=args.mu, k_s=args.ks)
    options = SimOptions(heading_hold=not args.free_yaw)
    if args.incline is None and args.course is not None:
        raise CliError("--course goes with --incline (the plane's inclination [rad]); --slope is the 1-D model")
    if args.incline is not None:
        if args.slope is not None:
            raise CliError("give --slope (course 0 up, negative down) or --incline and --course, not both")
        if args.rigid:
            raise CliError("--rigid is the paper's 1-D model (Sec. III): give --slope, not --incline")
        r = simulate(robot, surface, incline=args.incline, course=args.course or 0.0, options=options)
    else:
        slope = 0.2 if args.slope is None else args.slope
        r = (simulate_rigid if args.rigid else simulate)(robot, surface, slope, options=options)
    if args.json:
        print_json(r.to_dict())
    else:
        print_sim(r, robot, surface)
    return EXIT_OK


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``hexcot reproduce``: write the paper's figures and the claims table."""
    from hexcot.costmodel.reproduce import reproduce

    report = reproduce(args.out, quick=args.quick)
    print(f"wrote {report}")
    return EXIT_OK


def _load_robot(args: argparse.Namespace) -> RobotParams:
    """--robot-file (a JSON object of RobotParams fields) or the --robot preset."""
    from hexcot.costmodel.params import RobotParams, robot_preset

    if args.robot_file:
        try:
            with open(args.robot_file, encoding="utf-8") as fh:
                data = json.load(fh)
        except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
            raise CliError(f"--robot-file {args.robot_file}: not valid JSON ({exc})") from None
        if not isinstance(data, dict):
            raise CliError(f"--robot-file {args.robot_file}: must hold a JSON object of RobotParams fields")
        return RobotParams.from_dict(data)
    return robot_preset(args.robot)


def _courses(values: tuple[float, ...]) -> tuple[float, ...]:
    """A typed course axis, its last value read as pi when it is pi to the 4 decimals one types."""
    return (*values[:-1], math.pi) if abs(values[-1] - math.pi) < 1e-4 else values


def cmd_table_build(args: argparse.Namespace) -> int:
    """``hexcot table build``: sweep the grid with the simulator and write the table."""
    from hexcot.costmodel.table import TableGrid, build_table, default_table_path

    robot = _load_robot(args)
    base = TableGrid()
    if args.slopes and (args.inclines or args.courses):
        raise CliError("give --slopes (a fall-line table) or --inclines/--courses, not both")
    grid = TableGrid(
        inclines=args.inclines or base.inclines,
        courses=_courses(args.courses) if args.courses else base.courses,
        mus=args.mu or base.mus,
        kss=args.ks or base.kss,
        slopes=args.slopes,
    )
    out = args.out or default_table_path()
    command = "hexcot " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("hexcot") else None
    bar = ProgressBar(quiet=args.quiet)
    try:
        table = build_table(robot, grid, workers=args.workers, progress=bar, command=command)
    finally:
        bar.close()
    path = table.save(out)
    md = table.metadata
    if not args.quiet:
        print(
            f"wrote {path}: {md['points']} grid points in {md['build_seconds']:.1f} s "
            f"({md['build_seconds'] / md['points'] * 1e3:.2f} ms per point), model {md['model_version']}"
        )
    return EXIT_OK


def cmd_table_check(args: argparse.Namespace) -> int:
    """``hexcot table check``: the table against direct simulation at seeded random points of its grid."""
    from hexcot.costmodel.check import check_table
    from hexcot.costmodel.table import CotTable

    from .robots import resolve_table

    if args.points < 1:
        raise CliError(f"--points must be >= 1: {args.points}")
    table = (resolve_table(args) or CotTable.load(None)).with_interpolation(args.interpolation)
    summary = check_table(table, args.points, args.seed).summary()
    if args.json:
        print_json(summary)
        return EXIT_OK

    def pct(d, scale=100.0, unit=" %"):
        if d["p50"] is None:
            return "-"
        return " / ".join(f"{d[k] * scale:.2f}" for k in ("p50", "p95", "max")) + unit

    print(f"{summary['points']} points (seed {summary['seed']}, {args.interpolation}) against direct simulation")
    ce = summary["critical_incline_error_rad"]
    print(f"  critical incline error p50 / p95 / max: {pct(ce, 1.0, ' rad')}")
    band = summary["near_band_rad"]
    for name, label in (("far", f"beyond {band} rad of the critical incline"), ("near", f"within {band} rad")):
        g = summary[name]
        print(f"  {label}: {g['points']} points, {g['both_feasible']} feasible on both sides")
        if g["points"] == 0:
            continue
        print(f"    COT error   p50 / p95 / max: {pct(g['cot_error'])}")
        print(f"    speed error p50 / p95 / max: {pct(g['speed_error'])}")
        print(
            f"    feasible read as impassable: {g['feasible_read_as_impassable']}, "
            f"impassable read as feasible: {g['impassable_read_as_feasible']}"
        )
        w = g["worst_cot"]
        if w:
            print(
                f"    worst COT: {w['error'] * 100:+.1f} % at incline {w['incline_rad']:.3f}, course "
                f"{w['course_rad']:.3f}, mu {w['mu']:.3f}, k_s {w['k_s_n_per_m']:.0f} N/m (table {w['cot_table']:.4f}, "
                f"simulator {w['cot_sim']:.4f}; {w['below_critical_rad']:.3f} rad below the critical incline)"
            )
    return EXIT_OK


def cmd_cot(args: argparse.Namespace) -> int:
    """``hexcot cot``: look up one point of the COT table, or its curves against slope (``--curve``)."""
    from hexcot.costmodel.table import CotTable

    from .robots import resolve_table

    table = resolve_table(args) or CotTable.load(None)
    if args.curve:
        curve = table.curve(args.mu, args.ks)
        if args.plot:
            from hexcot.costmodel.plots import plot_cot_curve

            plot_cot_curve(curve, args.plot)
        if args.json:
            print_json(curve)
        else:
            print_cot_curve(curve, args.mu, args.ks)
            if args.plot:
                print(f"wrote {args.plot}")
        return EXIT_OK
    if args.slope is None:
        raise CliError("--slope is required unless --curve is given")
    if args.course is None:
        point: tuple = (args.slope, args.mu, args.ks)  # the fall line
    elif args.slope < 0:
        raise CliError(f"with --course, --slope is the plane's incline and must be >= 0: {args.slope!r}")
    else:
        point = (args.slope, args.course, args.mu, args.ks)
    cot = table.cot(*point)
    out: dict[str, Any] = {
        "slope_rad": args.slope,
        "mu": args.mu,
        "k_s_n_per_m": args.ks,
        "feasible": bool(math.isfinite(cot)),
        "cot": cot,
        "cot_regen": table.cot(*point, regen=True),
        "coc": table.coc(*point),
        "speed_mps": table.speed(*point),
    }
    if args.course is not None:
        out.update(
            incline_rad=args.slope,
            course_rad=args.course,
            slope_rad=math.atan(math.tan(args.slope) * math.cos(args.course)),
            crab_rad=table.crab(*point),
            reason=table.reason(*point),
        )
    if args.json:
        print_json(out)
    else:
        print_cot_point(out)
    return EXIT_OK


def add_model_commands(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register sim, reproduce, table build and cot."""
    p = sub.add_parser(
        "sim",
        help="steady-state locomotion of the robot on one slope and surface",
        description="Run the hexapod model from rest to steady state and print speed, COT, COC and "
        "the energy breakdown of the steady cycle.",
    )
    p.add_argument("--slope", type=finite("--slope"), default=None, help="inclination lambda [rad], + uphill (0.2)")
    p.add_argument(
        "--incline",
        type=finite("--incline"),
        default=None,
        help="instead of --slope: the plane's inclination [rad], >= 0",
    )
    p.add_argument(
        "--course",
        type=finite("--course"),
        default=None,
        help="with --incline: the course from the uphill fall line [rad]: 0 up, 1.571 across (uphill on the right), "
        "3.142 down (0)",
    )
    p.add_argument("--mu", type=finite("--mu", positive=True), default=0.5, help="friction coefficient (0.5)")
    p.add_argument(
        "--ks", type=finite("--ks", positive=True), default=100.0, help="surface tangential stiffness k_s [N/m] (100)"
    )
    p.add_argument("--freq", type=finite("--freq", positive=True), default=None, help="cycle frequency f_c [Hz] (10)")
    p.add_argument("--mass", type=finite("--mass", positive=True), default=None, help="robot mass [kg] (0.03)")
    p.add_argument("--rigid", action="store_true", help="rigid-leg ODE model (Sec. III) instead of compliant legs")
    p.add_argument(
        "--free-yaw",
        action="store_true",
        help="let the heading rotate freely (eq. 8) instead of holding it (docs/model.md, item 13)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's figures 3-9 and claims table",
        description="Write PNG figures matching the paper's Figs. 3-9 and reproduction.md, a table of "
        "the paper's quantitative claims with hexcot's values.",
    )
    p.add_argument("--out", default="docs", help="output directory (docs)")
    p.add_argument("--quick", action="store_true", help="coarser sweeps (for tests)")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser(
        "table",
        help="the COT lookup table (build, check)",
        description="Build the COT/COC/speed lookup table over (slope, mu, k_s) from the simulator.",
    )
    tsub = p.add_subparsers(dest="table_command", metavar="ACTION")
    tsub.required = True
    b = tsub.add_parser(
        "build",
        help="sweep the grid and write the table (.npz)",
        description="Sweep the grid with the compliant-leg model and write the table atomically. "
        "Default grid (model ssl-7): inclines 0..0.6 rad (0.04 apart below 0.28, 0.02 above), courses 0..pi (pi/8 "
        "apart, pi/16 from pi/2 to 13pi/16), mu 0.1..1.2 (10 values), k_s 20..1e5 N/m (10 values); each column's "
        "critical incline bisected to 6.25e-4 rad, its feasible midpoints kept as last-interval nodes.",
    )
    g = b.add_mutually_exclusive_group()
    g.add_argument("--robot", default="paper-30g", help="robot preset (paper-30g)")
    g.add_argument("--robot-file", help="JSON file with RobotParams fields (SI units)")
    b.add_argument("--out", help="output .npz (default: the shipped data/cot_table.npz)")
    b.add_argument(
        "--slopes",
        type=axis("--slopes"),
        help="a fall-line table only: slope axis [rad] (inclines |slope|, courses 0 and pi): a,b,c or "
        "start:stop:step, e.g. -0.6:0.6:0.02",
    )
    b.add_argument("--inclines", type=axis("--inclines"), help="incline axis [rad] from 0, e.g. 0:0.6:0.02")
    b.add_argument(
        "--courses", type=axis("--courses"), help="course axis [rad] from 0 to pi, e.g. 0,0.785,1.571,2.356,3.1416"
    )
    b.add_argument("--mu", type=axis("--mu"), help="mu axis, e.g. 0.1,0.3,0.5")
    b.add_argument("--ks", type=axis("--ks", log_ok=True), help="k_s axis [N/m], e.g. log:20:1e5:8")
    b.add_argument("--workers", type=int, help="threads (default: all cores)")
    b.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    b.set_defaults(func=cmd_table_build)

    c = tsub.add_parser(
        "check",
        help="measure the table against direct simulation at random points",
        description="Simulate seeded random points drawn uniformly over incline, course, mu and log k_s within "
        "the table's grid and print the p50/p95/max errors of its COT and speed (relative to the larger of the "
        "simulated value and a floor: COT 0.03, speed 5 %% of the nominal speed), its critical-incline error, "
        "and the points it reads as feasible where the simulator does not or the reverse; points within 0.005 "
        "rad of their critical incline are reported apart.",
    )
    c.add_argument("--points", type=int, default=40, help="random points to simulate (40)")
    c.add_argument("--seed", type=int, default=0, help="seed of the points (0)")
    c.add_argument(
        "--interpolation",
        choices=("power", "linear", "normalised"),
        default="power",
        help="how the table is read: per-metre quantities as power over speed (power, the default), every "
        "quantity linearly (linear), or each corner column at the query's fraction of its critical incline "
        "(normalised); docs/model.md, 'How the table is read'",
    )
    add_robot_args(c)
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_table_check)

    p = sub.add_parser(
        "cot",
        help="look up COT, COC and speed in the table",
        description="Query the COT table at one point, or print/plot the curves against slope.",
    )
    p.add_argument("--slope", type=finite("--slope"), help="inclination lambda [rad], + uphill")
    p.add_argument("--mu", type=finite("--mu", positive=True), default=0.5, help="friction coefficient (0.5)")
    p.add_argument("--ks", type=finite("--ks", positive=True), default=100.0, help="surface stiffness [N/m] (100)")
    p.add_argument(
        "--course",
        type=finite("--course"),
        help="on a plane: --slope is then its incline and this the course from the uphill fall line [rad] "
        "(0 up, 1.571 across, 3.142 down); adds the crab angle",
    )
    p.add_argument("--curve", action="store_true", help="COT, COC and speed against slope")
    p.add_argument("--plot", help="with --curve: write the curves to this PNG")
    add_robot_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_cot)
