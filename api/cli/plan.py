"""The planner commands: ``plan`` (a route), ``range`` (what a battery reaches) and ``terrain info``."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from hexcot.costmodel.errors import HexcotError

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
    finite,
    fraction,
    para,
)
from .errors import EXIT_OK, CliError
from .format import print_json, print_range, print_route, print_terrain_info, print_written, quantity
from .progress import load_kernels
from .robots import add_robot_args, read_robot_file, resolve_table, robot_electrical, robot_uncertainty

if TYPE_CHECKING:
    from hexcot.costmodel.params import Surface
    from hexcot.planner import Battery, Cell, LonLat, Query, Range, Route, Terrain

_Result = TypeVar("_Result", "Route", "Range")  # what plan and range report


# ---- the terrain: a file, or a sample terrain's name -------------------------------------------------------------


def terrain_source(text: str) -> Path:
    """The file a TERRAIN argument names, by the planner's one rule (:func:`hexcot.planner.samples.terrain_source`:
    a path that exists wins, then a sample terrain's name); CliError saying there is no such file otherwise."""
    from hexcot.planner import SAMPLES, TerrainError
    from hexcot.planner.samples import terrain_source as resolve

    try:
        path = resolve(text)
    except TerrainError as exc:
        raise CliError(str(exc)) from None
    if not path.exists():
        raise CliError(f"{text}: no such file, nor a sample terrain (valid names: {', '.join(sorted(SAMPLES))})")
    return path


_TERRAIN_FLAGS = {
    "cell_size": "--cell-size",
    "z_scale": "--z-scale",
    "band": "--band",
    "resampling": "--resampling",
    "crs": "--crs",
    "classes": "--classes",
    "legend": "--legend",
}
"""The loader options the terrain flags set."""


def _load_terrain(args: argparse.Namespace) -> tuple[Terrain, str | Path]:
    """The terrain TERRAIN names, with its loader flags (--cell-size, --band, --classes, ...), and its file."""
    from hexcot.planner import TerrainError, load_terrain

    source = terrain_source(args.terrain)
    options = {key: getattr(args, key) for key in _TERRAIN_FLAGS if getattr(args, key, None) is not None}
    if "legend" in options:
        options["legend"] = _legend(args)[0]
    try:
        return load_terrain(source, **options), source
    except TerrainError as exc:  # the loader names its options; say which flags they are
        flags = [flag for key, flag in _TERRAIN_FLAGS.items() if f"'{key}'" in str(exc)]
        if flags:
            raise TerrainError(f"{exc} (flag {', '.join(flags)})") from None
        raise


def _legend(args: argparse.Namespace) -> tuple[Any, dict]:
    """--legend's JSON: (the legend with each distribution of mu or k_s replaced by its mean, the classes'
    distributions for --samples, :func:`hexcot.planner.uncertainty.split_legend`); (None, {}) without --legend."""
    path = getattr(args, "legend", None)
    if path is None:
        return None, {}
    from hexcot.planner import PlannerError
    from hexcot.planner.io import read_legend_json
    from hexcot.planner.uncertainty import split_legend

    raw = read_legend_json(path)  # TerrainError naming the file
    try:
        return split_legend(raw)
    except PlannerError as exc:
        raise CliError(f"--legend {path}: {exc}") from None


# ---- the flags of plan and range, checked before any work --------------------------------------------------------


def _point(terrain: Terrain, args: argparse.Namespace, what: str) -> Cell | LonLat | tuple[float, float]:
    """The point --start/--start-lonlat or --goal/--goal-lonlat (``what``) names, checked against the terrain so
    that errors name the flag."""
    from hexcot.planner import Cell, ImpassableError, LonLat, NoRouteError, OutOfTerrainError, TerrainError

    point: Cell | LonLat | tuple[float, float]
    degrees = getattr(args, f"{what}_lonlat", None)
    if degrees is not None:
        flag = f"--{what}-lonlat"
        text = f"{degrees[0]:g},{degrees[1]:g}"
        if terrain.crs is None:
            raise CliError(
                f"{flag} {text}: the terrain {terrain.name or ''} has no CRS (local map metres), so a longitude and "
                f"latitude name no place on it; give --{what} X,Y [m] (or ROW,COL with --px)"
            )
        point = LonLat(*degrees)
        try:
            terrain.resolve(point)
        except OutOfTerrainError as exc:
            raise CliError(f"{flag} {text}: {exc}") from None
        except ImpassableError as exc:
            raise NoRouteError(f"{flag} {text}: {exc}", f"{what}_impassable") from None
        except TerrainError as exc:
            raise CliError(f"{flag} {text}: {exc}") from None
        return point
    flag = f"--{what}"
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


def _surface(args: argparse.Namespace) -> tuple[Surface | None, str | None]:
    """(Surface or None, description): --surface NAME, or --mu with --ks, or None (the terrain's own layers)."""
    from hexcot.costmodel.errors import ParameterError
    from hexcot.costmodel.params import Surface, surface_preset

    if args.surface is not None:
        if args.mu is not None or args.ks is not None:
            raise CliError("give --surface NAME or --mu MU --ks KS, not both")
        if args.surface.lower().endswith(".json"):
            s, _ = _surface_file(args.surface)
            return s, f"{Path(args.surface).name} (mu {s.mu:g}, k_s {s.k_s:g} N/m)"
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


def read_json_file(path: str, flag: str, max_bytes: int, what: str) -> Any:
    """A flag's JSON file, at most ``max_bytes``; CliError naming the flag and the file (``what``: how to say it is
    not the JSON expected)."""
    import json

    file = Path(path)
    try:
        if file.stat().st_size > max_bytes:
            raise CliError(f"{flag} {path}: larger than {max_bytes} bytes")
        return json.loads(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CliError(f"{flag} {path}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CliError(f"{flag} {path}: {what}: {exc}") from None


SURFACE_FILE_MAX_BYTES = 1 << 20
"""The largest --surface FILE.json read [bytes]."""


def _surface_file(path: str) -> tuple[Surface, dict]:
    """--surface FILE.json: ``{"mu": .., "k_s": .. [N/m], "name"?}``, each value a number or a distribution (as in a
    legend: ``{"mean", "sd", "min", "max"}``, ``{"uniform": [lo, hi]}``, a list of samples): (the surface of the
    values or the distributions' means, the distributions {"mu"?, "k_s"?} for --samples); CliError naming the file."""
    from hexcot.costmodel.params import Surface
    from hexcot.planner import PlannerError
    from hexcot.planner.uncertainty import split_legend

    data = read_json_file(path, "--surface", SURFACE_FILE_MAX_BYTES, "not JSON")
    if not isinstance(data, dict) or set(data) - {"mu", "k_s", "name"} or not {"mu", "k_s"} <= set(data):
        raise CliError(f'--surface {path}: must be {{"mu": .., "k_s": .., "name": ..}} (name optional): {data!r}'[:300])
    try:
        nominal, spreads = split_legend({"surface": data})
        surface = Surface(mu=nominal["surface"]["mu"], k_s=nominal["surface"]["k_s"])
    except (PlannerError, HexcotError) as exc:
        raise CliError(f"--surface {path}: {str(exc).replace('legend[surface].', '')}") from None
    return surface, spreads.get("surface", {})


def _surface_label(terrain: Terrain, label: str | None) -> str:
    if label is not None:
        return label
    if terrain.has_surface_layers:
        return "the terrain's surface layers"
    from hexcot.planner.graph import DEFAULT_SURFACE as s

    return f"default (mu {s.mu:g}, k_s {s.k_s:g} N/m)"


def _battery(args: argparse.Namespace) -> Battery | None:
    from hexcot.planner import Battery

    optional = {"usable_fraction": args.usable_fraction, "efficiency": args.efficiency}
    if args.battery_wh is None:
        if any(v is not None for v in optional.values()):
            raise CliError("--usable-fraction and --efficiency need --battery-wh")
        return None
    return Battery(args.battery_wh, **{k: v for k, v in optional.items() if v is not None})


def _outputs(args: argparse.Namespace) -> dict[str, Path]:
    """Check --geojson/--plot (and range's --raster) before any work: the folder must exist; a plot is a .png, a
    raster a .tif or .tiff."""
    out = {}
    for flag, key in (("--geojson", "geojson"), ("--plot", "plot"), ("--raster", "raster")):
        value = getattr(args, key, None)
        if value is None:
            continue
        path = Path(value)
        if path.is_dir():
            raise CliError(f"{flag} {value}: is a directory, not a file name")
        if not path.parent.is_dir():
            raise CliError(f"{flag} {value}: folder {str(path.parent)!r} does not exist")
        if key == "plot" and path.suffix.lower() != ".png":
            raise CliError(f"{flag} must name a .png file: {value!r}")
        if key == "raster" and path.suffix.lower() not in (".tif", ".tiff"):
            raise CliError(f"{flag} must name a GeoTIFF file (.tif or .tiff): {value!r}")
        out[key] = path
    return out


@contextlib.contextmanager
def _surface_flags_named(typed: bool) -> Iterator[None]:
    """Name --mu/--ks when the COT table refuses a surface the user typed (its error about 'mu' or 'k_s')."""
    from hexcot.planner import PlannerError

    try:
        yield
    except HexcotError as exc:
        if typed and not isinstance(exc, PlannerError) and str(exc).startswith(("'mu'", "'k_s'")):
            raise CliError(f"--mu/--ks: {exc}") from None
        raise


# ---- plan and range: one flow -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Query:
    """What plan and range share, from their flags: the terrain, the start, and the planner's options."""

    terrain: Terrain
    start: Cell | LonLat | tuple[float, float]
    battery: Battery | None
    query: Query  # the planner's query: robot and table, surface, objective, connectivity, regen (built once)
    surface: str  # the surface, described
    outputs: dict[str, Path]  # --geojson, --plot
    robot: str  # the robot's name


def _query(args: argparse.Namespace, *, kernels: bool = True) -> _Query:
    """Check the flags (cheap ones first), load the terrain and resolve --start; then the search kernels (the
    ahead-of-time ones, built on a first run) unless ``kernels`` is False (the caller chooses)."""
    outputs = _outputs(args)
    surface, label = _surface(args)
    battery = _battery(args)
    terrain, _ = _load_terrain(args)
    if args.px and args.start is None and getattr(args, "goal", None) is None:
        raise CliError("--px reads --start/--goal as ROW,COL; it does not apply to --start-lonlat/--goal-lonlat")
    start = _point(terrain, args, "start")
    table = resolve_table(args)  # last: a first use of a robot builds its table
    if kernels:
        load_kernels()
    from hexcot.planner import Query

    settings: dict[str, Any] = {"connectivity": args.connectivity} if args.connectivity is not None else {}
    query = Query.of(
        robot=table,
        surface=surface,
        objective=getattr(args, "objective", "energy"),
        regen=args.regen,
        electrical=robot_electrical(args),
        idle_power_w=args.idle_power_w,
        **settings,
    )
    from hexcot.planner.battery import adopt_efficiency

    query, battery = adopt_efficiency(query, battery)
    if battery is not None and query.electrical is not None and battery.efficiency != 1.0:
        raise CliError(
            "--efficiency is the drivetrain of a robot without one; this robot's electrical model has its own "
            f"({query.electrical.describe()}): leave --efficiency out"
        )
    return _Query(terrain, start, battery, query, _surface_label(terrain, label), outputs, _robot_name(args))


def _robot_name(args: argparse.Namespace) -> str:
    if args.robot_file:
        return read_robot_file(args.robot_file)[1]
    if args.robot:
        return args.robot
    return f"of {Path(args.table).name}" if args.table else "paper-30g"


@dataclass(frozen=True)
class _MonteCarlo:
    """What --samples adds to a report: JSON fields, GeoTIFF bands, GeoJSON features, summary lines."""

    fields: dict[str, Any]
    lines: list[str]
    bands: tuple[Any, ...] = ()
    features: tuple[dict[str, Any], ...] = ()


def _report(
    args: argparse.Namespace,
    q: _Query,
    result: _Result,
    *,
    features: Callable[[_Result, Terrain], dict[str, Any]],
    summary: Callable[[_Result, Terrain, str, str], None],
    plot_as: str,
    mc: _MonteCarlo | None = None,
) -> int:
    """What plan and range do with their result (a Route or a Range): write --geojson (``features(result,
    terrain)``) and --plot (plot_route with ``plot_as=result``), then print the result's to_dict() with the
    surface, regen, terrain and files written under --json, else ``summary(result, terrain, surface)``. With
    --samples (``mc``) the Monte Carlo fields join the JSON, the bands the raster, the contours the GeoJSON and its
    lines the summary."""
    written = {}
    if "raster" in q.outputs:  # range's --raster
        from hexcot.planner import Range
        from hexcot.planner.georaster import write_range_geotiff

        if isinstance(result, Range):
            bands = () if mc is None else mc.bands
            written["raster"] = str(write_range_geotiff(result, q.terrain, q.outputs["raster"], bands))
    if "geojson" in q.outputs:
        from hexcot.planner.geojson import write_geojson

        collection: dict[str, Any] = features(result, q.terrain)
        contours: tuple[dict[str, Any], ...] = () if mc is None else mc.features
        if contours:
            collection = {**collection, "features": [*collection["features"], *contours]}
        written["geojson"] = str(write_geojson(collection, q.outputs["geojson"]))
    if "plot" in q.outputs:
        from hexcot.planner.plot import plot_route

        drawn: dict[str, Any] = {plot_as: result}  # route= or rng=
        written["plot"] = str(plot_route(q.terrain, path=q.outputs["plot"], **drawn))
    if args.json:
        print_json(
            {
                **result.to_dict(),
                "robot": q.robot,
                "robot_params": q.query.robot.to_dict(),
                "surface": q.surface,
                "regen": args.regen,
                "terrain": q.terrain.info(),
                "written": written,
                **({} if mc is None else mc.fields),
            }
        )
        return EXIT_OK
    summary(result, q.terrain, q.surface + ("; braking work regenerated" if args.regen else ""), q.robot)
    if mc is not None:
        for line in mc.lines:
            print(line)
    print_written(written)
    return EXIT_OK


# ---- Monte Carlo: --samples ------------------------------------------------------------------------------------

_SPREAD_FLAGS = {
    "mu_sd": "--mu-sd",
    "ks_rel_sd": "--ks-sd",
    "capacity_rel_sd": "--capacity-sd",
    "idle_power_sd_w": "--idle-power-sd",
    "efficiency_sd": "--efficiency-sd",
    "samples": "--samples",
    "seed": "--seed",
    "levels": "--levels",
    "classes_vary": "--classes-vary",
    "calibration": "--calibration",
    "resistance_ohm": "--calibration",
    "model_correlation": "--calibration",
    "classes": "--legend",
}


def _uncertainty(args: argparse.Namespace, q: _Query) -> tuple[_Query, Any]:
    """The query (an uncertain idle power or efficiency gives it an electrical model) and the Uncertainty the
    Monte Carlo flags ask for, or None without --samples; CliError naming the flag."""
    from dataclasses import replace

    from hexcot.planner import PlannerError
    from hexcot.planner.uncertainty import Uncertainty

    spreads = {
        "mu_sd": args.mu_sd,
        "ks_rel_sd": args.ks_sd,
        "capacity_rel_sd": args.capacity_sd,
        "idle_power_sd_w": args.idle_power_sd,
        "efficiency_sd": args.efficiency_sd,
    }
    classes = _legend(args)[1]  # the legend's distributions: its means without --samples
    vary = getattr(args, "classes_vary", None)
    calibration = getattr(args, "calibration", None)
    surface_file = args.surface if args.surface and args.surface.lower().endswith(".json") else None
    file_spreads = _surface_file(surface_file)[1] if surface_file else {}  # its means without --samples
    if args.samples is None:
        given = [_SPREAD_FLAGS[k] for k, v in spreads.items() if v is not None]
        given += ["--classes-vary"] if vary is not None else []
        given += ["--calibration"] if calibration is not None else []
        if given or getattr(args, "levels", None) is not None:
            raise CliError(f"{', '.join(given) or '--levels'} need --samples N (the number of Monte Carlo samples)")
        return q, None
    if spreads["capacity_rel_sd"] is not None and q.battery is None:
        raise CliError("--capacity-sd needs --battery-wh")
    if calibration is not None and (args.idle_power_sd is not None or args.efficiency_sd is not None):
        raise CliError("--calibration gives the electrical model's spreads: not with --idle-power-sd, --efficiency-sd")
    query, battery = q.query, q.battery
    report = None
    if calibration is not None:
        report, model = _calibration(calibration)
        query = query.with_(electrical=model)  # the calibrated model, its fitted values sampled below
        q = replace(q, query=query)
    elif args.idle_power_sd is None and args.efficiency_sd is None:
        block = robot_uncertainty(args)  # a calibrated robot file's: its model's fitted values drawn
        if block is not None and query.electrical is not None:
            report = {**_model_values(query.electrical), **block}
    electrical = args.idle_power_sd is not None or args.efficiency_sd is not None
    if electrical and query.electrical is None:
        from hexcot.planner.battery import adopt_efficiency

        query, battery = adopt_efficiency(query.with_(idle_power_w=args.idle_power_w or 0.0), battery)
        q = replace(q, query=query, battery=battery)
    try:
        unc = Uncertainty.around(
            query, samples=args.samples, seed=args.seed, classes=classes or None, classes_vary=vary, **spreads
        )
        if file_spreads:
            if args.mu_sd is not None or args.ks_sd is not None:
                raise CliError(f"--surface {surface_file} gives mu and k_s distributions: not with --mu-sd, --ks-sd")
            unc = replace(unc, **_within_table(file_spreads, query, f"--surface {surface_file}"))
        if report is not None:
            fitted = Uncertainty.from_calibration(report, samples=args.samples, seed=args.seed)
            unc = replace(
                unc,
                idle_power_w=fitted.idle_power_w,
                efficiency=fitted.efficiency,
                resistance_ohm=fitted.resistance_ohm,
                model_correlation=fitted.model_correlation,
            )
    except PlannerError as exc:
        raise CliError(_flagged(exc)) from None
    return q, unc


def _model_values(model: Any) -> dict:
    """An electrical model's values by the calibration's parameter names (what its sds in a robot file are of)."""
    out = {"idle_power_w": model.idle_power_w}
    if model.motor is not None:
        out.update(resistance_ohm=model.motor.resistance_ohm, gearbox_efficiency=model.motor.gearbox_efficiency)
    else:
        out["efficiency"] = model.drivetrain_efficiency
    return out


def _within_table(spreads: dict, query: Any, flag: str) -> dict:
    """A surface file's distributions {"mu"?, "k_s"?} checked against the query's COT table's axes now, so that a
    refusal names the file (CliError)."""
    from hexcot.planner import PlannerError
    from hexcot.planner.graph import default_table

    table = query.table if query.table is not None else default_table()
    axes = {"mu": (table.mus, "the COT table's mu axis"), "k_s": (table.kss, "the COT table's k_s axis [N/m]")}
    out = {"mu": None, "k_s": None}
    for key, d in spreads.items():
        axis, what = axes[key]
        try:
            out[key] = d.within(key, float(axis[0]), float(axis[-1]), what)
        except PlannerError as exc:
            raise CliError(f"{flag}: {exc}") from None
    return out


CALIBRATION_MAX_BYTES = 64 << 20
"""The largest --calibration file read (its stretches and residuals make it long) [bytes]."""


def _calibration(path: str) -> tuple[dict, Any]:
    """--calibration's JSON (``hexcot calibrate --json``) and its calibrated electrical model; CliError naming the
    flag and the file."""
    from hexcot.costmodel.electrical import ElectricalModel

    data = read_json_file(path, "--calibration", CALIBRATION_MAX_BYTES, "not the JSON of hexcot calibrate --json")
    if not isinstance(data, dict) or not isinstance(data.get("electrical"), dict):
        raise CliError(f"--calibration {path}: not the JSON of hexcot calibrate --json (no 'electrical' model)")
    try:
        model = ElectricalModel.from_dict(data["electrical"])
    except HexcotError as exc:
        raise CliError(f"--calibration {path}: its 'electrical' model: {exc}") from None
    return data, model


def _flagged(exc: Exception) -> str:
    """An uncertainty error with the flag that set its field in front."""
    text = str(exc)
    for key, flag in _SPREAD_FLAGS.items():
        if text.startswith(f"'{key}") or f"'{key}'" in text:
            return f"{flag}: {text}"
    for key, flag in (("mu", "--mu-sd"), ("k_s", "--ks-sd")):
        if text.startswith((f"'{key}'", f"'{key}.")):
            return f"{flag}: {text}"
    return text


def _levels(args: argparse.Namespace) -> tuple[float, ...]:
    from hexcot.planner.uncertainty import DEFAULT_LEVELS

    text = getattr(args, "levels", None)
    if text is None:
        return DEFAULT_LEVELS
    try:
        levels = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise CliError(f"--levels must be probabilities separated by commas, e.g. 0.5,0.9,0.95: {text!r}") from None
    if not all(0 < v <= 1 for v in levels):
        raise CliError(f"--levels must be probabilities in (0, 1]: {text!r}")
    return levels


def _spread_text(unc: Any) -> str:
    parts = []
    named = (("mu", unc.mu, ""), ("k_s", unc.k_s, " N/m"), ("idle power", unc.idle_power_w, " W"),
             ("eta", unc.efficiency, ""))  # fmt: skip
    for name, d, unit in named:
        if d is not None:
            parts.append(f"{name} sd {d.sd:.3g}{unit}")
    if unc.capacity_rel_sd:
        parts.append(f"capacity sd {unc.capacity_rel_sd:.1%}")
    return ", ".join(parts) or "nothing uncertain"


def _range_mc(urng: Any, terrain: Terrain) -> _MonteCarlo:
    out = urng.to_dict(terrain)
    fields = {k: out[k] for k in ("uncertainty", "probability_contours", "standard_error")}
    bands = [("probability_reach", "1", urng.probability_reach)]
    if urng.probability_return is not None:
        bands.append(("probability_return", "1", urng.probability_return))
    features = tuple(
        {
            "type": "Feature",
            "geometry": c["geometry"],
            "properties": {"role": "probability_contour", "level": c["level"], "area_m2": c["area_m2"]},
        }
        for c in fields["probability_contours"].values()
    )
    summary = fields["uncertainty"]
    what = "reaching and returning" if urng.nominal.round_trip else "reaching"
    se = fields["standard_error"]["probability_max"]
    areas = ", ".join(f"p >= {k}: {quantity(v, 'm^2')}" for k, v in summary["area_m2_at_level"].items())
    lines = [
        f"  uncertainty  {urng.samples} samples (seed {summary['seed']}): {_spread_text(urng.uncertainty)}",
        f"  probability  of {what}: {areas}; expected area {quantity(summary['expected_area_m2'], 'm^2')}",
        f"               standard error <= {se:.3g} per cell (sqrt(p (1 - p) / N))",
    ]
    return _MonteCarlo(fields, lines, tuple(bands), features)


def _route_mc(uroute: Any) -> _MonteCarlo:
    out = uroute.to_dict(profile=False)
    fields = {k: out[k] for k in ("uncertainty", "energy_quantiles_j", "success_probability", "standard_error")}
    q = fields["energy_quantiles_j"]
    se = q["standard_error"]

    def j(key: str) -> str:
        v = q[key]
        return "inf (no route in some samples)" if v is None else f"{quantity(v, 'J')} (se {se[key] or 0:.3g} J)"

    way = " there and back" if getattr(uroute, "round_trip", False) else ""  # a mission's tour: its own way
    lines = [
        f"  uncertainty  {uroute.energies.size} samples (seed {uroute.uncertainty.seed}): "
        f"{_spread_text(uroute.uncertainty)}",
        f"  energy{way}  mean {j('mean')}, p5 {j('p5')}, p50 {j('p50')}, p95 {j('p95')}",
    ]
    p = fields["success_probability"]
    if p is not None:
        lines.append(
            f"  success      the battery covers it{way} with probability {p:.3g} "
            f"(se {fields['standard_error']['success_probability']:.3g})"
        )
    robust = out.get("robust")
    if "robust" in out:  # a route's (a mission's tour has none): null unless --robust
        fields["robust"] = robust
        fields["no_return"] = out["no_return"]
    if robust is not None:
        rq = robust["energy_quantiles_j"]
        lines.append(
            f"  robust       the route shown: {robust['source']}'s, of {robust['candidates']} distinct paths priced "
            f"on every sample; battery p50 {quantity(rq['p50'], 'J') if rq['p50'] is not None else 'inf'}, "
            f"p95 {quantity(rq['p95'], 'J') if rq['p95'] is not None else 'inf'}{way}"
        )
        rp, np_ = robust["success_probability"], robust["nominal_success_probability"]
        if rp is not None:
            lines.append(
                f"  followed     the battery covers it{way} on {rp:.3g} of the samples (se "
                f"{robust['standard_error']['success_probability']:.3g}); the nominal route followed: {np_:.3g}"
            )
    nr = out.get("no_return")
    if nr is not None:
        v = nr["point_of_no_return"]
        nominal = uroute.route.battery.point_of_no_return if uroute.route.battery is not None else None
        where = (
            "none: even at the start the way back fails on too many samples"
            if v is None
            else f"vertex {v['index']} ({v['x']:.6g}, {v['y']:.6g}) m, {quantity(v['distance_m'], 'm')} along"
        )
        lines.append(
            f"  no return    with probability >= {nr['confidence']:g}: {where}"
            + ("" if nominal is None else f" (on the nominal inputs: vertex {nominal})")
        )
    return _MonteCarlo(fields, lines)


def cmd_plan(args: argparse.Namespace) -> int:
    """``hexcot plan``: the least-energy (or least-time) route from --start to --goal."""
    from hexcot.planner import plan_route
    from hexcot.planner.geojson import route_feature

    q = _query(args)
    goal = _point(q.terrain, args, "goal")
    q, unc = _uncertainty(args, q)
    if args.round_trip and unc is None:
        raise CliError("--return goes with --samples N here (the probability of getting there and back)")
    if args.robust and unc is None:
        raise CliError("--robust goes with --samples N (the route that arrives on the most samples)")
    if args.confidence is not None and (unc is None or q.battery is None):
        raise CliError(
            "--confidence goes with --samples N and --battery-wh (the point of no return at that confidence)"
        )
    mc = None
    with _surface_flags_named(args.mu is not None):
        if unc is None:
            route = plan_route(q.terrain, q.start, goal, query=q.query, battery=q.battery)
        else:
            from hexcot.planner.uncertainty import uncertain_route

            try:
                uroute = uncertain_route(
                    q.terrain, q.start, goal, unc, query=q.query, battery=q.battery, round_trip=args.round_trip,
                    robust=args.robust, confidence=args.confidence,
                )  # fmt: skip
            except HexcotError as exc:
                if "must lie within" in str(exc):
                    raise CliError(_flagged(exc)) from None
                raise
            # --robust: the route to follow is the robust one (the nominal route's figures are in the JSON's robust)
            route, mc = uroute.route, _route_mc(uroute)
    return _report(args, q, route, features=route_feature, summary=print_route, plot_as="route", mc=mc)


def _uncertain_range_on(args: argparse.Namespace, q: _Query, unc: Any, levels: Any) -> Any:
    """uncertain_range on local threads, or with --scheduler / --cluster local on a Dask cluster's workers."""
    from hexcot.planner.uncertainty import uncertain_range

    run = {"query": q.query, "round_trip": args.round_trip, "levels": levels}
    battery = q.battery
    assert battery is not None  # the caller checked: a Monte Carlo range needs --battery-wh
    if args.scheduler is None and args.cluster == "pool":
        return uncertain_range(q.terrain, q.start, battery, unc, **run)
    from hexcot.planner.study import StudyError, study_executor

    try:
        with study_executor(scheduler=args.scheduler, cluster=args.cluster, workers=args.workers) as (pool, where):
            print(f"hexcot range: the samples run on {where}", file=sys.stderr)
            return uncertain_range(q.terrain, q.start, battery, unc, executor=pool, **run)
    except StudyError as exc:
        raise CliError(f"--scheduler/--cluster: {exc}") from None


def cmd_range(args: argparse.Namespace) -> int:
    """``hexcot range``: the cells --battery-wh reaches from --start, one way or out and back."""
    from hexcot.planner import reachable
    from hexcot.planner.geojson import range_features

    if (args.battery_wh is None) == (args.duration_s is None):
        raise CliError(
            "give --battery-wh WH (where the battery takes the robot, by least energy) or --duration-s S (where it "
            "gets within S seconds, by least time), one of the two"
        )
    if args.samples is not None and args.duration_s is not None:
        raise CliError("--samples goes with --battery-wh (the chance of reaching on the battery), not --duration-s")
    if args.samples is None and (args.scheduler is not None or args.cluster != "pool" or args.workers is not None):
        raise CliError("--scheduler, --cluster and --workers go with --samples N (where the samples run)")
    levels = _levels(args)
    q = _query(args)
    q, unc = _uncertainty(args, q)
    with _surface_flags_named(args.mu is not None):
        if unc is not None:
            assert q.battery is not None
            try:
                urng = _uncertain_range_on(args, q, unc, levels)
            except HexcotError as exc:
                if "must lie within" in str(exc):
                    raise CliError(_flagged(exc)) from None
                raise
            mc = _range_mc(urng, q.terrain)
            return _report(args, q, urng.nominal, features=range_features, summary=print_range, plot_as="rng", mc=mc)
        if args.duration_s is not None:
            rng = reachable(
                q.terrain, q.start, query=q.query, objective="time", max_duration_s=args.duration_s,
                round_trip=args.round_trip,
            )  # fmt: skip
        else:
            rng = reachable(
                q.terrain, q.start, q.battery, query=q.query, objective="energy", round_trip=args.round_trip
            )
    return _report(args, q, rng, features=range_features, summary=print_range, plot_as="rng")


def cmd_terrain_info(args: argparse.Namespace) -> int:
    """``hexcot terrain info``: shape, cell size, bounds, CRS, heights and surface layers of a terrain."""
    from hexcot.planner.costs import surface_classes
    from hexcot.planner.graph import DEFAULT_SURFACE
    from hexcot.planner.slopes import slope_summary

    terrain, source = _load_terrain(args)
    info = terrain.info()
    cls, surfaces = surface_classes(terrain, None, DEFAULT_SURFACE)
    mu = np.where(cls >= 0, np.array([s.mu for s in surfaces])[np.maximum(cls, 0)], np.nan)
    info.update(slope_summary(terrain, mu).to_dict())
    box = terrain.lonlat_bounds()
    info["bounds_lonlat_deg"] = None if box is None else list(box)  # west, south, east, north (WGS 84)
    if args.json:
        print_json({"path": str(source), **info})
    else:
        print_terrain_info(info, str(source))
    return EXIT_OK


def add_planner_commands(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register plan, range and terrain info."""
    p = sub.add_parser(
        "plan",
        help="least-energy (or least-time) route between two points on a terrain",
        formatter_class=RAW,
        description=para(
            "Plan the exact least-energy (or least-time) route from --start to --goal over a terrain "
            "and print energy [J, Wh], distance along the ground [m], time [s], mean COT, climb and "
            "descent [m], the steepest slope [rad] and, with --battery-wh, the battery used and "
            "remaining, where it runs out and the point of no return. --json prints the route's "
            "totals, battery use and per-vertex profile (Route.to_dict()).",
            CONVENTIONS,
            EXIT_CODES,
        ),
    )
    add_terrain_args(p)
    add_point_args(p, goal=True)
    p.add_argument(
        "--objective",
        choices=("energy", "battery", "time"),
        default="energy",
        help="minimise the legs' energy (default), the battery's energy (the robot's electrical model: motor "
        "losses and electronics too) or time",
    )
    add_cost_args(p, battery_required=False)
    add_robot_args(p)
    add_output_args(p)
    add_uncertainty_args(p, route=True)
    p.add_argument(
        "--return",
        dest="round_trip",
        action="store_true",
        help="with --samples: the probability that the battery covers the route and the least-energy way back",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="with --samples: report the robust route instead of the nominal one: of the nominal route and every "
        "sample's own, the path that arrives within the battery on the most samples when followed whatever the "
        "ground turns out to be (ties: the lowest p95 energy)",
    )
    p.add_argument(
        "--confidence",
        type=fraction("--confidence"),
        metavar="C",
        help="with --samples and --battery-wh: the point of no return at this confidence, the last vertex of the "
        "route from which the robot gets back to the start on at least a share C of the samples (e.g. 0.95)",
    )
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser(
        "range",
        help="where a battery can take the robot from a start point",
        formatter_class=RAW,
        description=para(
            "The cells the robot can reach from --start on --battery-wh (by least energy), or within "
            "--duration-s seconds (by least time: an isochrone), one way or (--return) out and back: "
            "the reachable area [m^2, planimetric], the farthest reachable cell in a straight line, "
            "and the distance the same budget buys on level ground. --raster OUT.tif writes the cost "
            "to reach, the movement direction and the reachable mask as a GeoTIFF.",
            CONVENTIONS,
            EXIT_CODES,
        ),
    )
    add_terrain_args(p)
    add_point_args(p, goal=False)
    p.add_argument(
        "--return",
        dest="round_trip",
        action="store_true",
        help="out and back: count only cells from which the robot also gets back to the start",
    )
    add_cost_args(p, battery_required=False, battery_help=": the cells it reaches by least energy (or --duration-s)")
    p.add_argument(
        "--duration-s",
        type=finite("--duration-s", positive=True),
        metavar="S",
        help="instead of --battery-wh: the cells reached within S seconds by least time (a time isochrone)",
    )
    add_robot_args(p)
    add_output_args(p)
    p.add_argument(
        "--raster",
        metavar="OUT.tif",
        help="also write a GeoTIFF with the terrain's transform and CRS, atomically: bands energy_to_reach_j "
        "(battery_to_reach_j for a robot with an electrical model, duration_to_reach_s with --duration-s; NaN "
        "where not reached), for --return the out-and-back cost, "
        "movement_direction_deg (of the move into each cell, counter-clockwise from east, as GRASS r.walk's "
        "outdir) and reachable (1/0); with --samples also probability_reach (and with --return "
        "probability_return)",
    )
    add_uncertainty_args(p, route=False)
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="with --samples: run the samples on this running Dask scheduler's workers (one share each; the same "
        "maps as local threads)",
    )
    p.add_argument(
        "--cluster",
        choices=("local", "pool"),
        default="pool",
        help="with --samples, without --scheduler: 'local' a local Dask cluster of processes, 'pool' (default) "
        "local threads",
    )
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of a local Dask cluster (default: cores)")
    p.set_defaults(func=cmd_range)

    p = sub.add_parser("terrain", help="terrain files (info)", description="Inspect terrain files.")
    tsub = p.add_subparsers(dest="terrain_command", metavar="ACTION")
    tsub.required = True
    i = tsub.add_parser(
        "info",
        help="shape, cell size, bounds, CRS, heights and surface layers of a terrain file",
        formatter_class=RAW,
        description=para(
            "Load a terrain file and print its shape, cell size [m], bounds [m], CRS, height range "
            "[m], passable fraction and whether it has per-cell surface layers. A geographic (degrees) "
            ".tif or .asc is reprojected to the UTM zone of its centre (its longitudes normalised to "
            "-180..180 first); the report names the zone, the zones the file spans and the resampling.",
            CONVENTIONS,
            EXIT_CODES,
        ),
    )
    add_terrain_args(i)
    i.add_argument("--json", action="store_true", help="print one JSON object (Terrain.info() and the path)")
    i.set_defaults(func=cmd_terrain_info)
