"""The ``hexcot`` command line: thin argument parsing over costmodel and planner.

Every subcommand prints a readable summary or, with ``--json``, one JSON object. Errors are one line,
``hexcot CMD: error: ...``, naming the flag; no traceback reaches the user. Exit status: 0 ok, 2 bad input,
3 no route / not reachable (the message gives the planner's reason), 1 other errors (I/O, the service failing
to start).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys

from hexcot.costmodel.errors import CostModelError, ParameterError

EXIT_USAGE = 2


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: 'hexcot CMD: error: ...' and exit status 2, without the usage block."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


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
    from hexcot.costmodel.params import RobotParams, robot_preset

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
    from hexcot.costmodel.compliant import SimOptions, simulate
    from hexcot.costmodel.params import Surface
    from hexcot.costmodel.rigid import simulate_rigid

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
    from hexcot.costmodel.reproduce import reproduce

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
    from hexcot.costmodel.params import RobotParams, robot_preset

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
    from hexcot.costmodel.table import TableGrid, build_table, default_table_path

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
    from hexcot.costmodel.table import CotTable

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
    from hexcot.costmodel.plots import plot_cot_curve

    plot_cot_curve(curve, path)


# ---- planner commands: plan, range, terrain info, serve ----------------------------------------------------------

EXIT_OK, EXIT_OTHER, EXIT_NO_ROUTE = 0, 1, 3

CONVENTIONS = (
    "Coordinates are the terrain's map coordinates in metres: x east, y north (a terrain without a CRS has its "
    "origin at the centre of the lower-left cell). Slopes are inclination angles in radians, positive uphill. "
    "Energies are mechanical energy at the legs; a battery supplies capacity x --usable-fraction x "
    "--efficiency of it. "
    "Write a value that starts with '-' as --flag=-1,2."
)
EXIT_CODES = "Exit status: 0 ok, 2 bad input, 3 no route / not reachable, 1 other errors."


def _pair(flag: str):
    """Parse 'A,B' into two finite floats (X,Y map coordinates [m], or ROW,COL with --px)."""

    def parse(text: str) -> tuple[float, float]:
        parts = text.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            a, b = (float(p) for p in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{flag} must be two numbers X,Y [m] (ROW,COL with --px): {text!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise argparse.ArgumentTypeError(f"{flag} must be finite: {text!r}")
        return a, b

    return parse


def _fraction(flag: str):
    def parse(text: str) -> float:
        value = _finite(flag)(text)
        if not 0 < value <= 1:
            raise argparse.ArgumentTypeError(f"{flag} must be in (0, 1]: {text!r}")
        return value

    return parse


def _int_in(flag: str, lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be an integer: {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{flag} must be in [{lo}, {hi}]: {text!r}")
        return value

    return parse


def _load_terrain(args):
    from hexcot.planner import TerrainError, load_terrain

    options = {}
    if args.cell_size is not None:
        options["cell_size"] = args.cell_size
    if args.z_scale is not None:
        options["z_scale"] = args.z_scale
    try:
        return load_terrain(args.terrain, **options)
    except TerrainError as exc:  # the loader names its options; say which flags they are
        flags = [flag for key, flag in (("cell_size", "--cell-size"), ("z_scale", "--z-scale")) if key in str(exc)]
        if flags:
            raise TerrainError(f"{exc} (flag {', '.join(flags)})") from None
        raise


def _point(terrain, args, flag: str, what: str):
    """The point a --start/--goal flag names, checked against the terrain so errors name the flag."""
    from hexcot.planner import Cell, ImpassableError, NoRouteError, OutOfTerrainError

    a, b = getattr(args, what)
    text = f"{a:g},{b:g}"
    if args.px:
        if not (a.is_integer() and b.is_integer()):
            raise CliError(f"{flag} must be integer grid indices ROW,COL with --px: {text!r}")
        point = Cell(int(a), int(b))
    else:
        point = (a, b)
    try:
        terrain.resolve(point)
    except OutOfTerrainError as exc:
        raise CliError(f"{flag} {text}: {exc}") from None
    except ImpassableError as exc:
        raise NoRouteError(f"{flag} {text}: {exc}", f"{what}_impassable") from None
    return point


def _surface(args):
    """(Surface or None, description): --surface NAME, or --mu with --ks, or None (the terrain's own layers)."""
    from hexcot.costmodel.params import Surface, surface_preset

    if args.surface is not None:
        if args.mu is not None or args.ks is not None:
            raise CliError("give --surface NAME or --mu MU --ks KS, not both")
        try:
            s = surface_preset(args.surface)
        except ParameterError as exc:
            raise CliError(f"--surface: {exc}") from None
        return s, f"{args.surface} (mu {s.mu:g}, k_s {s.k_s:g} N/m)"
    if (args.mu is None) != (args.ks is None):
        raise CliError("--mu and --ks go together: give both, or --surface NAME")
    if args.mu is not None:
        return Surface(mu=args.mu, k_s=args.ks), f"mu {args.mu:g}, k_s {args.ks:g} N/m"
    return None, None


def _surface_label(terrain, label):
    if label is not None:
        return label
    if terrain.has_surface_layers:
        return "the terrain's surface layers"
    from hexcot.planner.graph import DEFAULT_SURFACE as s

    return f"default (mu {s.mu:g}, k_s {s.k_s:g} N/m)"


def _battery(args):
    from hexcot.planner import Battery

    optional = {"usable_fraction": args.usable_fraction, "efficiency": args.efficiency}
    if args.battery_wh is None:
        if any(v is not None for v in optional.values()):
            raise CliError("--usable-fraction and --efficiency need --battery-wh")
        return None
    return Battery(args.battery_wh, **{k: v for k, v in optional.items() if v is not None})


def _outputs(args) -> dict:
    """Check --geojson/--plot before any work: the folder must exist; a plot is a .png."""
    from pathlib import Path

    out = {}
    for flag, key in (("--geojson", "geojson"), ("--plot", "plot")):
        value = getattr(args, key)
        if value is None:
            continue
        path = Path(value)
        if path.is_dir():
            raise CliError(f"{flag} {value}: is a directory, not a file name")
        if not path.parent.is_dir():
            raise CliError(f"{flag} {value}: folder {str(path.parent)!r} does not exist")
        if key == "plot" and path.suffix.lower() != ".png":
            raise CliError(f"{flag} must name a .png file: {value!r}")
        out[key] = path
    return out


@contextlib.contextmanager
def _surface_flags_named(typed: bool):
    """Name --mu/--ks when the COT table refuses a surface the user typed (its ValueError about 'mu' or 'k_s')."""
    from hexcot.planner import PlannerError

    try:
        yield
    except ValueError as exc:
        if typed and not isinstance(exc, PlannerError) and str(exc).startswith(("'mu'", "'k_s'")):
            raise CliError(f"--mu/--ks: {exc}") from None
        raise


def _json_safe(value):
    """A copy of ``value`` for strict JSON: non-finite floats become None."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _print_json(obj) -> None:
    print(json.dumps(_json_safe(obj), indent=2, allow_nan=False))


def _q(value: float, unit: str) -> str:
    """A readable quantity, 4 significant figures, in a larger unit when large: J -> kJ/MJ, m -> km,
    m^2 -> km^2, s -> min/h."""
    if not math.isfinite(value):
        return f"{value} {unit}"
    larger = {"J": ((1e6, 1e6, "MJ"), (1e3, 1e3, "kJ")), "m": ((1e3, 1e3, "km"),), "m^2": ((1e6, 1e6, "km^2"),),
              "s": ((3600.0, 3600.0, "h"), (120.0, 60.0, "min"))}[unit]
    for above, per, name in larger:
        if abs(value) >= above:
            return f"{value / per:.4g} {name}"
    return f"{value:.4g} {unit}"


def _num(value: float, spec: str) -> str:
    return format(value, spec) if math.isfinite(value) else "n/a"


def _xy(x: float, y: float) -> str:
    return f"({x:.8g}, {y:.8g}) m"


def _wrote(written: dict) -> None:
    for path in written.values():
        print(f"wrote {path}")


def cmd_plan(args) -> int:
    from hexcot.planner import plan_route

    outputs = _outputs(args)
    surface, label = _surface(args)
    battery = _battery(args)
    terrain = _load_terrain(args)
    start = _point(terrain, args, "--start", "start")
    goal = _point(terrain, args, "--goal", "goal")
    options = {"surface": surface, "objective": args.objective, "battery": battery, "regen": args.regen}
    if args.connectivity is not None:
        options["connectivity"] = args.connectivity
    with _surface_flags_named(args.mu is not None):
        route = plan_route(terrain, start, goal, **options)
    written = {}
    if "geojson" in outputs:
        from hexcot.planner.geojson import route_feature, write_geojson

        written["geojson"] = str(write_geojson(route_feature(route, terrain), outputs["geojson"]))
    if "plot" in outputs:
        from hexcot.planner.plot import plot_route

        written["plot"] = str(plot_route(terrain, route=route, path=outputs["plot"]))
    if args.json:
        _print_json({**route.to_dict(), "surface": _surface_label(terrain, label), "regen": args.regen,
                     "terrain": terrain.info(), "written": written})
        return EXIT_OK
    regen = "; braking work regenerated" if args.regen else ""
    _print_route(route, terrain, _surface_label(terrain, label) + regen)
    _wrote(written)
    return EXIT_OK


def _print_route(route, terrain, surface_label: str) -> None:
    t = route.totals()
    (r0, c0), (r1, c1) = route.cells[0], route.cells[-1]
    straight = math.dist(route.xy[0], route.xy[-1])
    speed = t["distance_m"] / t["duration_s"] if t["duration_s"] > 0 else math.nan
    print(f"hexcot plan: {terrain.name or 'terrain'}, least {route.objective}, {route.connectivity} neighbours; "
          f"surface: {surface_label}")
    print(f"  from         {_xy(*route.xy[0])}, cell ({r0}, {c0}), z {route.z[0]:.4g} m")
    print(f"  to           {_xy(*route.xy[-1])}, cell ({r1}, {c1}), z {route.z[-1]:.4g} m")
    print(f"  energy       {_q(t['energy_j'], 'J')} ({t['energy_wh']:.4g} Wh)")
    print(f"  distance     {_q(t['distance_m'], 'm')} along the ground ({_q(straight, 'm')} straight), "
          f"{len(route.cells)} vertices")
    print(f"  time         {_q(t['duration_s'], 's')} (mean speed {_num(speed, '.3g')} m/s)")
    print(f"  mean COT     {_num(t['mean_cot'], '.4g')}")
    print(f"  climb        {t['climb_m']:.4g} m up, {t['descent_m']:.4g} m down")
    print(f"  max slope    {t['max_slope_rad']:.4f} rad ({math.degrees(t['max_slope_rad']):.1f} deg); steepest "
          f"climb {t['max_climb_slope_rad']:.4f} rad")
    use = route.battery
    if use is not None:
        b = use.battery
        print(f"  battery      {b.capacity_wh:g} Wh x usable {b.usable_fraction:g} x efficiency {b.efficiency:g} "
              f"= {_q(b.budget_j, 'J')}: the route uses {use.used_fraction:.1%}")

        def at(i):
            return (f"vertex {i}, {_xy(*route.xy[i])}, cell ({route.cells[i, 0]}, {route.cells[i, 1]}), "
                    f"{_q(float(route.cum_distance_m[i]), 'm')} along")

        if use.runs_out:
            print(f"  RUNS OUT     at {at(use.runs_out_at)} ({_q(-use.remaining_j, 'J')} short of the goal)")
        else:
            wh = use.to_dict(route)["remaining_wh"]
            print(f"  remaining    {_q(use.remaining_j, 'J')} ({wh:.4g} Wh) at the goal")
        last = len(route.cells) - 1
        if use.point_of_no_return is None:
            print("  no return    the start cannot be reached again from any vertex")
        elif use.point_of_no_return == last:
            print("  no return    none: the robot can still get back to the start from the goal")
        else:
            print(f"  no return    after {at(use.point_of_no_return)}")
    print(f"  note: {route.to_dict(profile=False)['note']}")


def cmd_range(args) -> int:
    from hexcot.planner import reachable

    outputs = _outputs(args)
    surface, label = _surface(args)
    battery = _battery(args)
    terrain = _load_terrain(args)
    start = _point(terrain, args, "--start", "start")
    options = {"surface": surface, "round_trip": args.round_trip, "regen": args.regen}
    if args.connectivity is not None:
        options["connectivity"] = args.connectivity
    with _surface_flags_named(args.mu is not None):
        rng = reachable(terrain, start, battery, **options)
    written = {}
    if "geojson" in outputs:
        from hexcot.planner.geojson import range_features, write_geojson

        written["geojson"] = str(write_geojson(range_features(rng, terrain), outputs["geojson"]))
    if "plot" in outputs:
        from hexcot.planner.plot import plot_route

        written["plot"] = str(plot_route(terrain, rng=rng, path=outputs["plot"]))
    if args.json:
        _print_json({**rng.to_dict(), "surface": _surface_label(terrain, label), "regen": args.regen,
                     "terrain": terrain.info(), "written": written})
        return EXIT_OK
    b = rng.battery
    kind = "out and back" if rng.round_trip else "one way"
    print(f"hexcot range: {terrain.name or 'terrain'}, {kind} from {_xy(*rng.start_xy)}, cell {rng.start}; "
          f"surface: {_surface_label(terrain, label)}{'; braking work regenerated' if args.regen else ''}")
    print(f"  battery      {b.capacity_wh:g} Wh x usable {b.usable_fraction:g} x efficiency {b.efficiency:g} "
          f"= {_q(rng.budget_j, 'J')}")
    cells = int(rng.reachable.sum())
    passable = int(terrain.passable.sum())
    print(f"  reachable    {_q(rng.area_m2, 'm^2')} ({cells} of {passable} passable cells, {cells / passable:.1%})")
    far = rng.farthest
    if far is not None:
        print(f"  farthest     {_xy(far['x'], far['y'])}, cell ({far['row']}, {far['col']}): "
              f"{_q(far['distance_m'], 'm')} in a straight line, {_q(far['energy_j'], 'J')} to get there")
    flat = rng.flat_range_m
    half = f"; {_q(flat / 2, 'm')} out and back" if rng.round_trip else ""
    print(f"  flat ground  {_q(flat, 'm')} of level walking on the same budget (start cell's surface{half})")
    print(f"  note: {rng.to_dict()['note']}")
    _wrote(written)
    return EXIT_OK


def cmd_terrain_info(args) -> int:
    terrain = _load_terrain(args)
    info = terrain.info()
    if args.json:
        _print_json({"path": str(args.terrain), **info})
        return EXIT_OK
    xmin, ymin, xmax, ymax = info["bounds_m"]
    lo, hi = info["height_range_m"]
    dx, dy = info["cell_size_m"]
    crs = info["crs"] or "none (map metres, origin at the centre of the lower-left cell)"
    layers = "yes (per-cell mu and k_s)" if info["has_surface_layers"] else "no (one surface for every cell)"
    print(f"{info['name'] or 'terrain'}: {args.terrain}")
    print(f"  shape           {info['shape'][0]} rows x {info['shape'][1]} cols")
    print(f"  cell size       {dx:.6g} m (x, east) x {dy:.6g} m (y, north)")
    print(f"  bounds          x {xmin:.10g} .. {xmax:.10g} m, y {ymin:.10g} .. {ymax:.10g} m")
    print(f"  crs             {crs}")
    print(f"  heights         {lo:.6g} .. {hi:.6g} m")
    print(f"  passable        {info['passable_fraction']:.2%} of the cells")
    print(f"  surface layers  {layers}")
    return EXIT_OK


def cmd_serve(args) -> int:
    try:
        from hexcot.api.server import serve
    except ImportError as exc:
        print(f"hexcot serve: error: the HTTP service is not available: {exc}", file=sys.stderr)
        return EXIT_OTHER
    options = {k: getattr(args, k) for k in ("host", "port", "workers", "data_dir") if getattr(args, k) is not None}
    try:
        serve(**options)
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or EXIT_OK
        print(f"hexcot serve: error: {exc.code}", file=sys.stderr)
        return EXIT_OTHER
    return EXIT_OK


def _add_terrain_args(p) -> None:
    p.add_argument("terrain", metavar="TERRAIN",
                   help="terrain file: GeoTIFF (.tif), PNG heightmap (.png: needs --cell-size and --z-scale), "
                   ".npy heights (needs --cell-size), .npz (hexcot's own, with optional surface layers) or ESRI "
                   "ASCII grid (.asc)")
    p.add_argument("--cell-size", type=_finite("--cell-size", positive=True), metavar="M",
                   help="cell size [m], for .png and .npy files (the others carry their own)")
    p.add_argument("--z-scale", type=_finite("--z-scale", positive=True), metavar="M",
                   help="height per grey level [m] for .png; a factor on the heights for .tif (default 1)")


def _add_point_args(p, goal: bool) -> None:
    p.add_argument("--start", type=_pair("--start"), required=True, metavar="X,Y",
                   help="start point: map coordinates x (east), y (north) [m]; ROW,COL with --px")
    if goal:
        p.add_argument("--goal", type=_pair("--goal"), required=True, metavar="X,Y",
                       help="goal point: map coordinates x (east), y (north) [m]; ROW,COL with --px")
    p.add_argument("--px", action="store_true",
                   help="read the points as grid indices ROW,COL instead (row first; row 0 is the top, northern, "
                   "row of the raster, col 0 the western column)")


def _add_cost_args(p, battery_required: bool) -> None:
    from hexcot.costmodel.params import SURFACES

    names = ", ".join(f"{n} (mu {s.surface.mu:g}, k_s {s.surface.k_s:g})" for n, s in SURFACES.items())
    p.add_argument("--surface", metavar="NAME",
                   help=f"one surface for every cell: {names}. Default: the terrain's own surface layers, or "
                   "the paper's contact where it has none")
    p.add_argument("--mu", type=_finite("--mu", positive=True),
                   help="with --ks instead of --surface: friction coefficient, within the COT table's range")
    p.add_argument("--ks", type=_finite("--ks", positive=True),
                   help="with --mu: surface tangential stiffness k_s [N/m], within the COT table's range")
    p.add_argument("--connectivity", type=int, choices=(4, 8, 16, 32),
                   help="moves per cell: 4, 8, 16 or 32 neighbours (default: the planner's, 16)")
    p.add_argument("--regen", action="store_true",
                   help="credit braking work on descents (default: none, a battery that takes no energy back)")
    p.add_argument("--battery-wh", type=_finite("--battery-wh", positive=True), required=battery_required,
                   metavar="WH", help="battery capacity [Wh]" + ("" if battery_required else
                   ": report the fraction used, where it runs out and the point of no return"))
    p.add_argument("--usable-fraction", type=_fraction("--usable-fraction"), metavar="F",
                   help="share of the capacity that may be drawn, in (0, 1] (default 1.0)")
    p.add_argument("--efficiency", type=_fraction("--efficiency"), metavar="ETA",
                   help="drivetrain efficiency, battery to legs, in (0, 1] (default 1.0, as in the paper: "
                   "the battery's figures are then mechanical energy at the legs)")


def _add_output_args(p) -> None:
    p.add_argument("--geojson", metavar="OUT", help="also write a GeoJSON file (lon/lat when the terrain has a "
                   "CRS, else map metres), atomically")
    p.add_argument("--plot", metavar="OUT.png", help="also draw a map over the hillshaded terrain (PNG), atomically")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")


def _add_planner_commands(sub) -> None:
    fmt = argparse.RawDescriptionHelpFormatter

    p = sub.add_parser("plan", help="least-energy (or least-time) route between two points on a terrain",
                       formatter_class=fmt, description=_para(
                           "Plan the exact least-energy (or least-time) route from --start to --goal over a terrain "
                           "and print energy [J, Wh], distance along the ground [m], time [s], mean COT, climb and "
                           "descent [m], the steepest slope [rad] and, with --battery-wh, the battery used and "
                           "remaining, where it runs out and the point of no return. --json prints the route's "
                           "totals, battery use and per-vertex profile (Route.to_dict()).",
                           CONVENTIONS, EXIT_CODES))
    _add_terrain_args(p)
    _add_point_args(p, goal=True)
    p.add_argument("--objective", choices=("energy", "time"), default="energy",
                   help="minimise energy (default) or time")
    _add_cost_args(p, battery_required=False)
    _add_output_args(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("range", help="where a battery can take the robot from a start point",
                       formatter_class=fmt, description=_para(
                           "The cells the robot can reach from --start on --battery-wh, one way or (--return) out "
                           "and back, by least energy: the reachable area [m^2, planimetric], the farthest "
                           "reachable cell in a straight line, and the distance the same budget buys on level "
                           "ground.", CONVENTIONS, EXIT_CODES))
    _add_terrain_args(p)
    _add_point_args(p, goal=False)
    p.add_argument("--return", dest="round_trip", action="store_true",
                   help="out and back: count only cells from which the robot also gets back to the start")
    _add_cost_args(p, battery_required=True)
    _add_output_args(p)
    p.set_defaults(func=cmd_range)

    p = sub.add_parser("terrain", help="terrain files (info)", description="Inspect terrain files.")
    tsub = p.add_subparsers(dest="terrain_command", metavar="ACTION")
    tsub.required = True
    i = tsub.add_parser("info", help="shape, cell size, bounds, CRS, heights and surface layers of a terrain file",
                        formatter_class=fmt, description=_para(
                            "Load a terrain file and print its shape, cell size [m], bounds [m], CRS, height range "
                            "[m], passable fraction and whether it has per-cell surface layers.", CONVENTIONS,
                            EXIT_CODES))
    _add_terrain_args(i)
    i.add_argument("--json", action="store_true", help="print one JSON object (Terrain.info() and the path)")
    i.set_defaults(func=cmd_terrain_info)

    p = sub.add_parser("serve", help="run the HTTP service (FastAPI on uvicorn)",
                       formatter_class=fmt, description=_para(
                           "Serve the planner over HTTP: the same plan and range computations as the CLI, with "
                           "JSON bodies. Stop it with Ctrl-C.", "Exit status: 0 after a clean stop, 2 bad flags, "
                           "1 when the service cannot start (the message says why)."))
    p.add_argument("--host", help="interface to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=_int_in("--port", 1, 65535), help="TCP port (default 8000)")
    p.add_argument("--workers", type=_int_in("--workers", 1, 1024), help="worker processes (default 1)")
    p.add_argument("--data-dir", metavar="DIR", help="where the service keeps uploaded terrains (DIR/terrains; default ~/.local/share/hexcot)")
    p.set_defaults(func=cmd_serve)


def _para(*paragraphs: str) -> str:
    import textwrap

    return "\n\n".join(textwrap.fill(p, 79, break_on_hyphens=False) for p in paragraphs)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="hexcot",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=_para("Energy-aware route planning for small hexapedal robots (Zarrouk & Fearing's "
                          "cost-of-transport model). SI units; slopes are inclination angles in radians, positive "
                          "uphill."),
        epilog=_para("Planning: 'hexcot plan' finds a route, 'hexcot range' what a battery reaches, 'hexcot terrain "
                     "info' describes a terrain file, 'hexcot serve' runs the HTTP service. " + CONVENTIONS,
                     EXIT_CODES, "Run 'hexcot COMMAND --help' for a command's flags."),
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
    b.add_argument("--slopes", type=_axis("--slopes"),
                   help="slope axis [rad]: a,b,c or start:stop:step; write --slopes=-0.6:0.6:0.02 when it starts "
                   "with -")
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

    _add_planner_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``hexcot`` command; returns the exit status (0 ok, 2 bad input, 3 no route, 1 other errors)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    name = " ".join(v for v in (args.command, getattr(args, "table_command", None),
                                getattr(args, "terrain_command", None)) if v)

    def fail(msg: str, status: int) -> int:
        print(f"hexcot {name}: error: {' '.join(str(msg).split())}", file=sys.stderr)
        return status

    try:
        return args.func(args)
    except (CostModelError, KeyError, CliError, ValueError) as exc:
        errors = sys.modules.get("hexcot.planner.errors")  # loaded whenever a planner error can exist
        if errors is not None and isinstance(exc, errors.NoRouteError):
            return fail(f"{exc} (reason: {exc.reason})", EXIT_NO_ROUTE)
        return fail(exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc), EXIT_USAGE)
    except BrokenPipeError:  # the reader went away (hexcot ... | head): stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OTHER
    except OSError as exc:
        return fail(f"{exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), EXIT_OTHER)
    except KeyboardInterrupt:
        return fail("interrupted", 130)
    except Exception as exc:  # no traceback reaches the user; the message says what broke
        return fail(f"unexpected {type(exc).__name__}: {exc}", EXIT_OTHER)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
