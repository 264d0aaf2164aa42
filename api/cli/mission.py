"""``hexcot mission``: several waypoints, the best order, and what the battery can cover (planner.mission)."""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING, Any

from .args import (
    CONVENTIONS,
    EXIT_CODES,
    RAW,
    Parser,
    add_cost_args,
    add_output_args,
    add_point_args,
    add_terrain_args,
    add_uncertainty_args,
    fraction,
    pair,
    para,
)
from .errors import EXIT_OK, CliError
from .format import print_json, print_split, print_written, quantity, xy
from .plan import _query, _route_mc, _surface_flags_named, _uncertainty
from .progress import load_kernels
from .robots import add_robot_args

if TYPE_CHECKING:
    from hexcot.planner import Cell, Mission, Terrain


def waypoints(text: str) -> list[tuple[float, float]]:
    """'X,Y;X,Y;...' (or 'X,Y X,Y ...': points separated by ';' or spaces, spaces around a comma ignored) as a
    list of points (ROW,COL with --px). A bad point is refused with the input as typed."""
    items = [t for t in re.split(r"[;\s]+", re.sub(r"\s*,\s*", ",", text.strip())) if t]
    if not items:
        raise argparse.ArgumentTypeError(f"--waypoints must list points X,Y;X,Y;...: {text!r}")
    parse = pair("--waypoints")
    out = []
    for i, item in enumerate(items):
        try:
            out.append(parse(item))
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"--waypoints point {i} must be two numbers X,Y [m] (ROW,COL with --px), the points separated by "
                f"';' or spaces: {item!r} in {text!r}"
            ) from None
    return out


def priorities(text: str) -> list[float]:
    """``--priorities P1,P2,...``: one positive number per waypoint (argparse type)."""
    try:
        values = [float(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--priorities must be numbers P1,P2,...: {text!r}") from None
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"--priorities must be numbers > 0: {text!r}")
    return values


def _points(terrain: Terrain, raw: list[tuple[float, float]], px: bool, flag: str) -> list[Cell | tuple[float, float]]:
    """The planner's points from the flag's pairs; an off-terrain point is named by its position in the list."""
    from hexcot.planner import Cell, ImpassableError, OutOfTerrainError

    out: list[Cell | tuple[float, float]] = []
    for i, (a, b) in enumerate(raw):
        if px and not (a.is_integer() and b.is_integer()):
            raise CliError(f"{flag} point {i} must be integer grid indices ROW,COL with --px: {a:g},{b:g}")
        p: Cell | tuple[float, float] = Cell(int(a), int(b)) if px else (a, b)
        try:
            terrain.resolve(p)
        except OutOfTerrainError as exc:
            raise CliError(f"{flag} point {i} ({a:g},{b:g}): {exc}") from None
        except ImpassableError:  # the planner refuses it, naming the waypoint
            pass
        out.append(p)
    return out


def print_mission(m: Mission, terrain: Terrain, surface: str, robot: str) -> None:
    """The mission's order, totals, legs and battery, one line each."""
    kind = "return to start" if m.return_to_start else ("to the end point" if m.end is not None else "open")
    print(
        f"hexcot mission: {terrain.name or 'terrain'}, least {m.objective}, order {m.order_method}, {kind}; "
        f"robot {robot}; surface: {surface}"
    )
    print(f"  order        {' -> '.join(['start', *(f'w{i}' for i in m.order)])}"
          + (" -> start" if m.return_to_start else (" -> end" if m.end is not None else "")))  # fmt: skip
    print(f"  visited      {len(m.order)} of {len(m.waypoints)} waypoints")
    electrical = bool(m.legs) and m.legs[0].electrical is not None
    print(
        f"  energy       {quantity(m.energy_j, 'J')} ({m.energy_j / 3600:.4g} Wh)"
        + (" at the legs" if electrical else "")
    )
    if electrical:
        print_split("paid         ", m.battery_j, m.energy_split)
    print(f"  distance     {quantity(m.distance_m, 'm')} along the ground")
    print(f"  time         {quantity(m.duration_s, 's')}")
    summary = m.summary()  # the values --json prints
    for leg, info in zip(m.legs, summary.legs, strict=True):
        end = leg.xy[-1]
        extra = f", battery left {quantity(info.battery_left_j, 'J')}" if info.battery_left_j is not None else ""
        pnr = leg.battery.point_of_no_return if leg.battery is not None else None
        if leg.battery is not None and pnr is not None and pnr < len(leg.cells) - 1:
            extra += f", point of no return at vertex {pnr}"
        print(
            f"  leg {info.leg:<3d}      {info.from_point} -> {info.to_point} {xy(*end)}: "
            f"{quantity(leg.battery_j if leg.electrical is not None else leg.energy_j, 'J')}, "
            f"{quantity(leg.distance_m, 'm')}, {quantity(leg.duration_s, 's')}{extra}"
        )
    if summary.battery is not None:
        print(
            f"  battery      {quantity(summary.battery.battery.budget_j, 'J')} usable; left at the finish "
            f"{quantity(summary.battery.left_j, 'J')}"
        )
    for dropped in m.dropped:
        print(f"  dropped      waypoint {dropped.index} ({dropped.cell.row}, {dropped.cell.col}): {dropped.reason}")


MISSION_AOT_CELLS = 1 << 22
"""Cells times points up to which ``hexcot mission`` runs its searches on the ahead-of-time kernels, in turn:
a search costs ~0.3 us a cell, and on 2 cores the JIT's threads save less than its start-up below ~4 million."""


def cmd_mission(args: argparse.Namespace) -> int:
    """``hexcot mission``: visit --waypoints from --start, in the best (or given) order."""
    from hexcot.planner import prepare
    from hexcot.planner.mission import mission_features, plan_mission

    if args.round_trip and args.end is not None:
        raise CliError("give --end or --return, not both")
    if args.priorities is not None and len(args.priorities) != len(args.waypoints):
        raise CliError(
            f"--priorities must give one number per waypoint: {len(args.priorities)} for {len(args.waypoints)}"
        )
    q = _query(args, kernels=False)
    wps = _points(q.terrain, args.waypoints, args.px, "--waypoints")
    end: Cell | tuple[float, float] | None = None
    if args.end is not None:
        end = _points(q.terrain, [args.end], args.px, "--end")[0]
    # One search per point: small ones run best on the ahead-of-time kernels, one after the other (they hold the
    # GIL); large ones on numba's JIT, in parallel threads, which pays numba's 0.5 s start-up back
    searched = q.terrain.heights.size * (len(wps) + 2)
    aot = load_kernels(ahead_of_time=searched <= MISSION_AOT_CELLS)
    q, unc = _uncertainty(args, q)
    if args.confidence is not None and (unc is None or q.battery is None):
        raise CliError("--confidence goes with --samples N and --battery-wh (the tour must fit on that share)")
    mc = None
    with _surface_flags_named(args.mu is not None):
        graph = prepare(q.terrain, q.query)
        settings: dict[str, Any] = {
            "return_to_start": args.round_trip,
            "end": end,
            "order": args.order,
            "battery": q.battery,
            "priorities": args.priorities,
            "workers": 1 if aot else None,
        }
        if unc is None:
            m = plan_mission(graph, q.start, wps, **settings)
        else:  # the planned tour priced on every sample: the probability that it completes
            from hexcot.planner.uncertainty import uncertain_mission

            um = uncertain_mission(
                q.terrain, q.start, wps, unc, query=q.query, graph=graph, confidence=args.confidence, **settings
            )
            m, mc = um.nominal, _route_mc(um)
    written: dict[str, Any] = {}
    if "geojson" in q.outputs:
        from hexcot.planner.geojson import write_geojson

        written["geojson"] = str(write_geojson(mission_features(m, q.terrain), q.outputs["geojson"]))
    if "plot" in q.outputs:
        from hexcot.planner.plot import plot_mission

        written["plot"] = str(plot_mission(q.terrain, m, path=q.outputs["plot"]))
    if args.json:
        info = {"robot": q.robot, "surface": q.surface, "terrain": q.terrain.info(), "written": written}
        extra = {} if mc is None else mc.fields
        print_json({**m.to_dict(profile=True), **extra, **info})  # the legs with their profiles, as plan --json
        return EXIT_OK
    print_mission(m, q.terrain, q.surface, q.robot)
    for line in [] if mc is None else mc.lines:
        print(line)
    print_written(written)
    return EXIT_OK


def _description() -> str:
    """The help's description, built when the help is shown (planner.mission, for EXACT_MAX, loads the search)."""
    from hexcot.planner.mission import EXACT_MAX

    return para(
        "Plan a mission from --start through --waypoints: the directed cost of every leg (one search per point), "
        f"the order of least total energy (or time) with --order best (exact up to {EXACT_MAX} waypoints), back to "
        "the start with --return or to --end, and with --battery-wh the waypoints the battery can cover (the most, "
        "or the highest total --priorities), the battery left at each waypoint, and each leg's point of no return.",
        CONVENTIONS,
        EXIT_CODES,
    )


def add_mission_command(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register mission."""
    p = sub.add_parser(
        "mission",
        help="visit several waypoints in the best order, within a battery",
        formatter_class=RAW,
        description=_description,  # type: ignore[arg-type]  # a callable: built when the help is shown (args.py)
    )
    add_terrain_args(p)
    add_point_args(p, goal=False)
    p.add_argument(
        "--waypoints",
        type=waypoints,
        required=True,
        metavar="X,Y;X,Y;...",
        help="the waypoints, separated by ';' or spaces (ROW,COL with --px)",
    )
    p.add_argument("--return", dest="round_trip", action="store_true", help="finish back at the start")
    p.add_argument("--end", type=pair("--end"), metavar="X,Y", help="finish at this point (not with --return)")
    p.add_argument(
        "--order", choices=("best", "given"), default="best", help="best (default): least total cost; given: as listed"
    )
    p.add_argument(
        "--priorities", type=priorities, metavar="P1,P2,...", help="per waypoint, > 0: with a battery, keep the most"
    )
    p.add_argument(
        "--objective",
        choices=("energy", "battery", "time"),
        default="energy",
        help="minimise the legs' energy (default), the battery's energy (the robot's electrical model) or time",
    )
    add_cost_args(p, battery_required=False)
    add_robot_args(p)
    add_output_args(p)
    add_uncertainty_args(p, route=True)
    p.add_argument(
        "--confidence",
        type=fraction("--confidence"),
        metavar="C",
        help="with --samples and --battery-wh: drop waypoints until the planned tour completes on at least a share C "
        "of the samples (each time the one whose leaving out raises that share most)",
    )
    p.set_defaults(func=cmd_mission)
