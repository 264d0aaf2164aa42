"""Robots on the command line: ``--robot``/``--robot-file``/``--table`` for plan, range and cot, and ``hexcot robot
list | show | add | remove | build`` over the catalogue (:mod:`hexcot.costmodel.catalog`): the robots in the
per-user data folder (``$HEXCOT_DATA_DIR``, else ``$XDG_DATA_HOME/hexcot``, else ``~/.local/share/hexcot``), their
tables in the cache folder (``$HEXCOT_CACHE_DIR``, else ``$XDG_CACHE_HOME/hexcot``, else ``~/.cache/hexcot``).
Robots an older hexcot kept in the cache folder are moved to the data folder on first use, saying so on stderr."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .args import RAW, Parser, para
from .errors import EXIT_OK, CliError
from .format import print_json
from .progress import ProgressBar

if TYPE_CHECKING:
    from hexcot.costmodel.catalog import Robot, RobotCatalog
    from hexcot.costmodel.electrical import ElectricalModel
    from hexcot.costmodel.params import RobotParams
    from hexcot.costmodel.table import CotTable


def catalog() -> RobotCatalog:
    """The CLI's catalogue: robots in the per-user data folder, tables in the cache folder, new tables on
    ``$HEXCOT_ROBOT_GRID`` or the default grid. Robots left in the cache folder by an older hexcot are moved to the
    data folder first (once: then there are none left), saying so on stderr."""
    from hexcot.costmodel.catalog import RobotCatalog, cli_data_dir, default_cache_dir, move_old_robots

    cache, data = default_cache_dir(), cli_data_dir()
    moved, kept = move_old_robots(cache, data)
    if moved:
        print(
            f"hexcot: moved {moved} robot(s) from the cache folder {cache / 'robots'} to the data folder "
            f"{data / 'robots'} (robots are data; the cache keeps only their tables)",
            file=sys.stderr,
        )
    if kept:
        print(
            f"hexcot: left robot(s) {', '.join(kept)} in {cache / 'robots'}: the data folder {data / 'robots'} "
            "holds other robots of those names",
            file=sys.stderr,
        )
    return RobotCatalog(cache, robots_root=data)


def add_robot_args(p: argparse.ArgumentParser) -> None:
    """--robot NAME or --robot-file F.json, and --table F.npz."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--robot",
        metavar="NAME",
        help="a robot preset (paper-30g, heavy-60g) or one added with 'hexcot robot add'; default paper-30g. "
        "Its COT table is built on first use and kept in the cache folder",
    )
    g.add_argument(
        "--robot-file",
        metavar="F.json",
        help='a robot\'s parameters (a JSON object of RobotParams fields, SI units, or {"params": {...}}); '
        "its table is built on first use and kept in the cache folder",
    )
    p.add_argument("--table", metavar="F.npz", help="use this COT table (built for the robot, if one is named)")


def read_robot_file(path: str) -> tuple[RobotParams, str, str, ElectricalModel | None]:
    """(params, name, description, electrical model) from a robot file: RobotParams fields (and an optional
    ``electrical`` object), or {"name"?, "params", "description"?, "electrical"?}; the name defaults to the file's
    stem (made a valid catalogue name)."""
    from hexcot.costmodel.catalog import parse_robot_json

    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
        raise CliError(f"--robot-file {path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise CliError(f"--robot-file {path}: must hold a JSON object of RobotParams fields")
    if "params" in data:
        extra = sorted(set(data) - {"name", "params", "description", "electrical", "uncertainty"})
        if extra or not isinstance(data["params"], dict):
            raise CliError(
                f"--robot-file {path}: give RobotParams fields, or an object with 'params' (and 'electrical', "
                f"'uncertainty', 'name', 'description'; not {extra})"
            )
    params, electrical, name, description = parse_robot_json(data)  # a bad value: its field's own message
    if not isinstance(name, str) or not name:
        name = re.sub(r"[^a-z0-9_-]+", "-", Path(path).stem.lower()).strip("-_")[:64] or "robot"
    return params, name, description, electrical


def robot_uncertainty(args: argparse.Namespace) -> dict | None:
    """--robot-file's ``uncertainty`` (its electrical model's fitted parameters' sds and correlation, as
    ``hexcot calibrate --out`` writes them), or None."""
    path = getattr(args, "robot_file", None)
    if not path:
        return None
    read_robot_file(path)  # the file's errors first, by its flag
    with open(path, encoding="utf-8") as fh:
        block = json.load(fh).get("uncertainty")
    return block if isinstance(block, dict) and block else None


def robot_electrical(args: argparse.Namespace) -> ElectricalModel | None:
    """The electrical model of the robot the flags name (--robot-file's ``electrical``, or --robot's), or None."""
    if getattr(args, "robot_file", None):
        return read_robot_file(args.robot_file)[3]
    if getattr(args, "robot", None):
        return catalog().get(args.robot).electrical
    return None


def resolve_table(args: argparse.Namespace, *, quiet: bool = False) -> CotTable | None:
    """The COT table the flags ask for: --table (checked against --robot/--robot-file when one is given), the
    robot's from the catalogue (built first on first use, with a progress bar on stderr), or None (the default
    robot's shipped table)."""
    from hexcot.costmodel.catalog import Robot
    from hexcot.costmodel.table import CotTable

    robot: Robot | None = None
    cat = None
    if getattr(args, "robot_file", None):
        params, name, description, electrical = read_robot_file(args.robot_file)
        robot = Robot(name, params, False, description, electrical=electrical)
    elif getattr(args, "robot", None):
        cat = catalog()
        robot = cat.get(args.robot)
    if getattr(args, "table", None):
        table = CotTable.load(args.table)
        if robot is not None and table.robot != robot.params:
            raise CliError(f"--table {args.table} was built for another robot than {robot.name!r}")
        return table
    if robot is None:
        return None
    cat = cat or catalog()
    return ensure(cat, robot, quiet=quiet)


def ensure(cat: RobotCatalog, robot: Robot, *, quiet: bool = False) -> CotTable:
    """The robot's table, built and stored first when it has none (saying so on stderr)."""
    state, why = cat.state(robot)
    if state == "ready":
        return cat.load_table(robot)
    return build(cat, robot, quiet=quiet, why=why)


def build(cat: RobotCatalog, robot: Robot, *, quiet: bool = False, why: str | None = None) -> CotTable:
    """Build the robot's table with a progress bar on stderr and say where it was stored."""
    grid = cat.grid
    if not quiet:
        cause = "its stored table is unreadable" if why else "first use"
        print(
            f"hexcot: building the COT table of robot {robot.name!r} ({cause}): {grid.size} grid points, once",
            file=sys.stderr,
        )
    bar = ProgressBar(quiet=quiet)
    try:
        table = cat.build(robot, progress=bar)
    finally:
        bar.close()
    if not quiet:
        md = table.metadata
        print(f"hexcot: stored it in {table.path} ({md['build_seconds']:.1f} s)", file=sys.stderr)
    return table


# ---- hexcot robot ... ----------------------------------------------------------------------------------------------


def _entry(cat: RobotCatalog, robot: Robot) -> dict:
    state, why = cat.state(robot)
    p = robot.params
    out = robot.to_dict()
    out["key_parameters"] = {
        "mass_kg": p.mass,
        "leg_length_m": p.leg_length,
        "freq_hz": p.freq,
        "nominal_speed_mps": p.nominal_speed,
    }
    out["table"] = {
        "state": state,
        "path": str(cat.table_path(robot)),
        "key": cat.key(robot),
        "bundled": cat.is_bundled(robot),
        **({"reason": why} if why else {}),
    }
    return out


def cmd_robot_list(args: argparse.Namespace) -> int:
    """``hexcot robot list``: the catalogue's robots and their tables' states."""
    cat = catalog()
    entries = [_entry(cat, cat.get(name)) for name in cat.names()]
    if args.json:
        print_json(
            {"cache_dir": str(cat.root), "data_dir": str(cat.robots_root), "data": entries, "count": len(entries)}
        )
        return EXIT_OK
    print("robots:")
    for e in entries:
        k = e["key_parameters"]
        kind = "preset" if e["preset"] else "added"
        print(
            f"  {e['name']:<16} {kind:<6}  {k['mass_kg'] * 1e3:5.0f} g, legs {k['leg_length_m'] * 1e3:3.0f} mm, "
            f"{k['freq_hz']:4.1f} Hz, {k['nominal_speed_mps']:.3f} m/s nominal   table {e['table']['state']}"
        )
    return EXIT_OK


def cmd_robot_show(args: argparse.Namespace) -> int:
    """``hexcot robot show NAME``: a robot's parameters and its table's state."""
    cat = catalog()
    e = _entry(cat, cat.get(args.name))
    if args.json:
        print_json(e)
        return EXIT_OK
    kind = "preset" if e["preset"] else "added to the catalogue"
    print(f"robot {e['name']} ({kind})")
    if e["description"]:
        print(f"  {e['description']}")
    if e["source"]:
        print(f"  source: {e['source']}")
    for key, value in e["params"].items():
        print(f"  {key:<12} {value:.6g}")
    print_energy_chain(cat.get(args.name).electrical)
    t = e["table"]
    where = "ships with hexcot" if t["bundled"] else f"key {t['key']}"
    print(f"  table        {t['state']}: {t['path']} ({where})")
    if t.get("reason"):
        print(f"  {t['reason']}")
    return EXIT_OK


def print_energy_chain(model: ElectricalModel | None) -> None:
    """``hexcot robot show``'s chain from the legs' work to the battery, each value with its provenance."""
    if model is None:
        print("  electrical   none: every energy is the legs' mechanical work (the paper's eq. 14 with both")
        print("               efficiencies 1); give the robot file an 'electrical' object for the battery's side")
        return
    prov = dict(model.provenance)
    print("  energy chain battery = legs' positive work / eta - eta_r x braking work (regen only)")
    if model.motor is not None:
        print("                       + R / (N eta_g k_t)^2 x integral of (leg torque)^2 dt + idle power x time")
    else:
        print("                       + idle power x time")
    rows = [("idle_power_w", model.idle_power_w, "W")]
    if model.motor is not None:
        m = model.motor
        rows += [
            ("motor.resistance_ohm", m.resistance_ohm, "ohm"),
            ("motor.torque_constant_nm_per_a", m.torque_constant_nm_per_a, "N m/A"),
            ("motor.gear_ratio", m.gear_ratio, ""),
            ("motor.gearbox_efficiency", m.gearbox_efficiency, ""),
        ]
    else:
        rows.append(("efficiency", model.drivetrain_efficiency, ""))
    for key, value, unit in rows:
        source = prov.get(key, "not given")
        print(f"    {key:<31} {value:<8.6g} {unit:<6} {source}")
    if model.motor is not None:
        m = model.motor
        print(f"    {'motor.shared_by':<31} {m.shared_by:<15} {prov.get('motor.shared_by', 'not given')}")
        print(f"    copper factor R / (N eta_g k_t)^2 = {model.copper_factor:.6g} W / (N m)^2")
    source = prov.get("regen_efficiency", "given" if model.regen_efficiency is not None else "the drivetrain's")
    print(f"    {'regen fraction eta_r':<31} {model.regen_fraction:<8.6g} {'':<6} {source}")


def cmd_robot_add(args: argparse.Namespace) -> int:
    """``hexcot robot add``: a new robot in the catalogue."""
    cat = catalog()
    params, _, description, electrical = read_robot_file(args.file)
    robot = cat.add(args.name, params, description=args.description or description, electrical=electrical)
    state, _ = cat.state(robot)
    twins = [n for n in cat.names() if n != robot.name and cat.get(n).params == robot.params]
    shared = f" (the same robot as {', '.join(twins)}: they share it)" if twins and state == "ready" else ""
    print(f"robot {robot.name}: stored in the catalogue; table {state}{shared}")
    if state != "ready":
        print(f"  its table is built on first use, or now with: hexcot robot build {robot.name}")
    return EXIT_OK


def cmd_robot_remove(args: argparse.Namespace) -> int:
    """``hexcot robot remove NAME``: a robot out of the catalogue, with its table."""
    from hexcot.costmodel.params import ROBOT_PRESETS

    if args.name in ROBOT_PRESETS:
        raise CliError(f"robot {args.name!r} is a preset and cannot be removed (presets: {', '.join(ROBOT_PRESETS)})")
    cat = catalog()
    robot = cat.get(args.name)  # RobotNotFound lists the robots there are
    table = cat.table_path(robot)
    twins = [n for n in cat.names() if n != robot.name and cat.table_path(cat.get(n)) == table]
    had_table = table.is_file()
    cat.remove(robot.name)  # its table too, unless shipped or shared
    if cat.is_bundled(robot):
        print(f"robot {robot.name}: removed (its table ships with hexcot and stays)")
    elif twins and had_table:
        print(f"robot {robot.name}: removed; its table stays, shared with {', '.join(twins)}")
    elif had_table:
        print(f"robot {robot.name}: removed, and its table {table}")
    else:
        print(f"robot {robot.name}: removed")
    return EXIT_OK


def cmd_robot_build(args: argparse.Namespace) -> int:
    """``hexcot robot build NAME``: a robot's COT table, built now."""
    cat = catalog()
    robot = cat.get(args.name)
    if cat.is_bundled(robot):
        print(f"robot {robot.name}: its table ships with hexcot ({cat.table_path(robot)}); nothing to build")
        return EXIT_OK
    state, why = cat.state(robot)
    if state == "ready" and not args.force:
        print(f"robot {robot.name}: table ready, {cat.table_path(robot)} (--force rebuilds it)")
        return EXIT_OK
    table = build(cat, robot, quiet=args.quiet, why=why)
    print(f"robot {robot.name}: table ready, {table.path}")
    return EXIT_OK


def add_robot_commands(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register ``robot list | show | add | remove | build``."""
    p = sub.add_parser(
        "robot",
        help="the robot catalogue (list, show, add, remove, build)",
        formatter_class=RAW,
        description=para(
            "Robots are a name plus RobotParams. The presets (paper-30g, heavy-60g) are always there; "
            "'hexcot robot add' stores your own in the data folder: $HEXCOT_DATA_DIR, else "
            "$XDG_DATA_HOME/hexcot, else ~/.local/share/hexcot ('hexcot robot remove' deletes one). Each "
            "robot's COT table is built once, on first use or with 'hexcot robot build', and kept in the "
            "cache folder: $HEXCOT_CACHE_DIR, else $XDG_CACHE_HOME/hexcot, else ~/.cache/hexcot. New tables "
            "are built on the shipped table's grid, or on $HEXCOT_ROBOT_GRID (a JSON object of axes: "
            "incline_rad, course_rad, mu, k_s_n_per_m)."
        ),
    )
    rsub = p.add_subparsers(dest="robot_command", metavar="ACTION")
    rsub.required = True
    a = rsub.add_parser("list", help="every robot, its key parameters and its table's state")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(func=cmd_robot_list)
    a = rsub.add_parser("show", help="one robot's parameters and table")
    a.add_argument("name")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(func=cmd_robot_show)
    a = rsub.add_parser(
        "add",
        help="store a robot from a JSON file of RobotParams fields",
        description="Validate a robot (the message names a bad field, its rule and value), check that it can "
        "walk on level ground (a few simulations), and store it under NAME.",
    )
    a.add_argument("name", help="1-64 characters: a-z, 0-9, '-' and '_'")
    a.add_argument("file", help='JSON: RobotParams fields (SI units), or {"params": {...}, "description": ...}')
    a.add_argument("--description", help="a line about the robot")
    a.set_defaults(func=cmd_robot_add)
    a = rsub.add_parser(
        "remove",
        help="delete a robot you added, and its table unless another robot shares it",
        description="Delete a robot added with 'hexcot robot add' from the data folder, and its table from the "
        "cache folder unless another robot has the same parameters (or it ships with hexcot). Presets cannot "
        "be removed.",
    )
    a.add_argument("name")
    a.set_defaults(func=cmd_robot_remove)
    a = rsub.add_parser("build", help="build a robot's COT table now (a progress bar on stderr)")
    a.add_argument("name")
    a.add_argument("--force", action="store_true", help="rebuild a table that is already there")
    a.add_argument("--quiet", action="store_true", help="no progress bar")
    a.set_defaults(func=cmd_robot_build)
