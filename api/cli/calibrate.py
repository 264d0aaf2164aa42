"""``hexcot calibrate``: fit a robot's electrical model to its own logged runs (planner.calibrate)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .args import CONVENTIONS, EXIT_CODES, RAW, Parser, finite, para
from .errors import EXIT_OK, CliError
from .format import print_json

if TYPE_CHECKING:
    from hexcot.costmodel.electrical import ElectricalModel
    from hexcot.costmodel.params import RobotParams
    from hexcot.costmodel.table import CotTable
    from hexcot.planner import Terrain
    from hexcot.planner.calibrate import Calibration


def split_log(text: str) -> tuple[str, str | None]:
    """``FILE`` or ``FILE@TERRAIN`` (the last '@' splits, so a file name may hold one)."""
    if "@" in text and not Path(text).exists():
        path, terrain = text.rsplit("@", 1)
        if not path or not terrain:
            raise argparse.ArgumentTypeError(f"--log must be FILE or FILE@TERRAIN: {text!r}")
        return path, terrain
    return text, None


def add_calibrate_command(sub: Any) -> None:
    """Register ``hexcot calibrate``."""
    p: Parser = sub.add_parser(
        "calibrate",
        formatter_class=RAW,
        help="fit the robot's electrical model (idle power, drivetrain) to its logged runs",
        description=para(
            "Fit a robot's electrical model to logged runs: the idle power (electronics) and the drivetrain, a "
            "scalar efficiency, or a DC motor's winding resistance (and gearbox efficiency) when the robot file "
            "has a 'motor'. Each log is cut into stretches; the battery energy of a stretch is linear in the "
            "unknowns (leg work / efficiency + copper losses + idle power x time, the leg work the COT table's "
            "along the logged track), so a bounded least-squares fit gives each parameter with its standard "
            "deviation, R^2, the residual of every stretch and a held-out check (fit without one log, predict "
            "it). The calibrated robot file is written to --out, ready for --robot-file (docs/calibration.md).",
            "Logs: CSV with a header row naming time_s, x_m and y_m (the terrain's map metres; or lon and lat, "
            "degrees, on a terrain with a CRS), and power_w (or voltage_v with current_a, or energy_j cumulative); "
            "or a ROS 2 bag (a folder, .mcap or .db3) with sensor_msgs/BatteryState and nav_msgs/Odometry or "
            "geometry_msgs/PoseStamped in map coordinates. A bad log is refused with a message naming the file, "
            "the column, the rule and the value, or warned about (printed, and in --json's 'warnings').",
            CONVENTIONS,
            EXIT_CODES,
        ),
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--robot-file",
        metavar="F.json",
        help="the robot file to calibrate (RobotParams fields, or {'params': ..., 'electrical': ...}); its "
        "electrical model's motor constants (k_t, gear ratio) are kept",
    )
    g.add_argument("--robot", metavar="NAME", help="a robot preset or catalogued robot instead of --robot-file")
    p.add_argument("--table", metavar="F.npz", help="the robot's COT table (default: its shipped or built one)")
    p.add_argument(
        "--terrain",
        metavar="TERRAIN",
        help="the terrain the logs were run on: a file or a sample terrain's name (each --log FILE@TERRAIN may "
        "name its own)",
    )
    p.add_argument(
        "--log",
        dest="logs",
        action="append",
        required=True,
        type=split_log,
        metavar="FILE[@TERRAIN]",
        help="a log (CSV or ROS 2 bag); repeat for several; FILE@TERRAIN runs that log on its own terrain",
    )
    p.add_argument("--out", required=True, metavar="NEW.json", help="write the calibrated robot file here (atomic)")
    p.add_argument(
        "--stretch-s",
        type=finite("--stretch-s", positive=True),
        default=None,
        metavar="S",
        help="stretch length [s] (default 20): one equation of the fit per stretch",
    )
    p.add_argument(
        "--fix-gearbox-efficiency",
        action="store_true",
        help="with a motor model: keep the robot file's gearbox_efficiency, fit only the resistance and idle power "
        "(default: fit it too unless the logs cannot tell it apart, then fixed with a warning)",
    )
    p.add_argument("--battery-topic", metavar="TOPIC", help="a bag's BatteryState topic, where it has several")
    p.add_argument("--pose-topic", metavar="TOPIC", help="a bag's Odometry or PoseStamped topic, where it has several")
    p.add_argument("--plot", metavar="OUT.png", help="also draw predicted against measured energy (PNG), atomically")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    p.set_defaults(func=cmd_calibrate)


def _robot(args: argparse.Namespace) -> tuple[RobotParams, ElectricalModel | None, str, str, CotTable]:
    """(params, electrical model, name, description, table) of --robot-file / --robot with --table."""
    from hexcot.costmodel.catalog import Robot
    from hexcot.costmodel.table import CotTable
    from hexcot.planner import PlannerError, Query

    table: CotTable | None = CotTable.load(args.table) if args.table else None
    if args.robot:
        q = Query.of(robot=args.robot, table=table)
        assert q.table is not None  # the table's cost
        # a preset's name is taken: the calibrated file names its robot after it
        return q.robot, q.electrical, f"{args.robot}-calibrated", f"{args.robot}, calibrated on its logs", q.table
    from .robots import read_robot_file

    params, name, description, electrical = read_robot_file(args.robot_file)
    if table is not None:
        if table.robot != params:
            raise CliError(f"--table {args.table} was built for another robot than --robot-file {args.robot_file}")
        return params, electrical, name, description, table
    try:
        q = Query.of(robot=params)
        assert q.table is not None
        return params, electrical, name, description, q.table
    except PlannerError:  # no shipped table: the catalogue's, built on first use
        from .robots import catalog, ensure

        return params, electrical, name, description, ensure(catalog(), Robot(name, params, False, description))


def _terrain(text: str, cache: dict[str, Terrain]) -> Terrain:
    from hexcot.planner import load_terrain

    from .plan import terrain_source

    if text not in cache:
        cache[text] = load_terrain(terrain_source(text))
    return cache[text]


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``hexcot calibrate``: fit, print the parameters, write the calibrated robot file."""
    from hexcot.planner.calibrate import STRETCH_S, calibrate, plot_calibration, read_log, write_robot_file

    for path, terrain in args.logs:
        if terrain is None and args.terrain is None:
            raise CliError(f"--log {path}: give --terrain, or the log's own terrain as --log {path}@TERRAIN")
        if not Path(path).exists():
            raise CliError(f"--log {path}: no such file or folder")
    params, prior, name, description, table = _robot(args)
    terrains: dict[str, Terrain] = {}
    bag = {"battery_topic": args.battery_topic, "pose_topic": args.pose_topic}
    pairs = [(read_log(path, **bag), _terrain(t or args.terrain, terrains)) for path, t in args.logs]
    cal = calibrate(
        pairs,
        table=table,
        robot=params,
        electrical=prior,
        stretch_s=args.stretch_s or STRETCH_S,
        fix_gearbox_efficiency=True if args.fix_gearbox_efficiency else None,
    )
    written = {"robot_file": str(write_robot_file(args.out, cal, params, name=name, description=description))}
    if args.plot:
        from hexcot.costmodel.util import atomic_savefig

        written["plot"] = str(atomic_savefig(plot_calibration(cal), args.plot, dpi=120))
    if args.json:
        print_json({**cal.to_dict(), "robot": name, "written": written})
        return EXIT_OK
    print_calibration(cal, name)
    for path in written.values():
        print(f"wrote {path}")
    return EXIT_OK


UNITS = {"idle_power_w": "W", "efficiency": "", "gearbox_efficiency": "", "resistance_ohm": "ohm"}


def print_calibration(cal: Calibration, robot: str) -> None:
    """The parameters with their sds, R^2, the held-out check and the warnings, one line each."""
    drive = "DC motor" if cal.electrical.motor is not None else "scalar drivetrain"
    print(
        f"hexcot calibrate: robot {robot}, {drive}; {len(cal.logs)} log(s), {len(cal.stretches)} stretches of "
        f"{cal.stretch_s:g} s"
    )
    for p in cal.parameters:
        unit = UNITS.get(p.name, "")
        how = "" if p.fitted else "  (fixed: the robot file's)"
        if p.at_bound:
            how = "  (at its bound)"
        sd = f" +/- {p.sd:#.2g}" if p.fitted else ""
        print(f"  {p.name:<20s} {p.value:#.4g}{sd}{' ' + unit if unit else ''}{how}")
    print(f"  {'r2':<20s} {cal.r2:.4f} (condition number {cal.condition_number:.3g})")
    for f in cal.held_out:
        if f.error is not None:
            print(f"  held out             {Path(f.held).name}: not fitted ({f.error})")
        else:
            print(
                f"  held out             {Path(f.held).name}: R^2 {f.r2:.4f}, total energy "
                f"{100 * f.relative_error:+.2f} % ({f.n_stretches} stretches)"
            )
    for w in cal.warnings:
        print(f"  warning: {w}")
