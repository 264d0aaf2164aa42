"""Design studies: many robot variants, one table each, evaluated on terrains (``hexcot study SPEC``).

A study spec (TOML or JSON; :func:`parse_spec`) names a base robot (a preset), the variants as changes of its
:class:`~hexcot.costmodel.params.RobotParams` fields (``parameters``: a full grid of lists; ``variants``: a list of
objects; ``lhs``: a seeded Latin hypercube of ``n`` points within ``ranges``), the table grid every variant's
table is built on (axes as :func:`~hexcot.costmodel.catalog.grid_from_dict`), the surfaces the table summaries
are read on (``surfaces``), and the evaluations: ``routes`` (energy and time of a route from ``start_m`` to
``goal_m`` on a terrain) and ``ranges`` (the one-way and out-and-back reachable area on a battery). Every value
is checked, and every variant's parameters built, before any work (:class:`StudyError` names the field).

Each variant's table is built through :func:`~hexcot.costmodel.table.build_table`'s executor (a local thread
pool, or a Dask cluster's executor) and stored under its content key (:func:`~hexcot.costmodel.catalog.table_key`)
in the robots catalogue's ``tables/`` folder, so a rerun computes only the tables that are missing. The driver
alone writes files, each atomically. The results are one row of numbers per variant (:class:`VariantResult`),
gathered into an xarray Dataset by :func:`to_dataset` (the ``dask`` extra).
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import threading
import tomllib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from hexcot.costmodel.catalog import grid_from_dict, table_key
from hexcot.costmodel.errors import HexcotError, TableError
from hexcot.costmodel.params import ROBOT_LIMITS, ROBOT_PRESETS, RobotParams, Surface
from hexcot.costmodel.table import MODEL_VERSION, CotTable, TableGrid, build_table
from hexcot.costmodel.util import check_number

from .battery import Battery
from .errors import PlannerError

MODES = ("grid", "list", "lhs")
PARAM_FIELDS = tuple(f.name for f in fields(RobotParams))
SPEC_KEYS = {"name", "robot", "parameters", "variants", "lhs", "grid", "surfaces", "routes", "ranges"}
ROUTE_KEYS = {"name", "terrain", "start_m", "goal_m", "surface"}
RANGE_KEYS = {"name", "terrain", "start_m", "surface", "capacity_wh", "usable_fraction", "efficiency", "idle_power_w"}
SURFACE_KEYS = {"name", "mu", "k_s_n_per_m"}
UNITS = {
    "energy_j": "J",
    "duration_s": "s",
    "area_m2": "m^2",
    "round_trip_area_m2": "m^2",
    "flat_range_m": "m",
    "flat_cot": "1",
    "flat_speed_mps": "m/s",
    "critical_slope_rad": "rad",
    "optimal_climb_slope_rad": "rad",
}


class StudyError(PlannerError):
    """A bad study spec: the message names the field, the rule and the value."""


def _fail(where: str, rule: str, value: Any) -> StudyError:
    return StudyError(f"'{where}' {rule}: {value!r}"[:300])


@dataclass(frozen=True)
class SurfaceSpec:
    """A named surface of a study."""

    name: str
    surface: Surface


@dataclass(frozen=True)
class RouteSpec:
    """A route of a study: a terrain, start and goal [m], a surface preset."""

    name: str
    terrain: str
    start_m: tuple[float, float]
    goal_m: tuple[float, float]
    surface: str | None = None


@dataclass(frozen=True)
class RangeSpec:
    """A range of a study: a terrain, start [m], a battery, a surface preset, and the electronics' power [W]
    (with it, the range spends the battery's energy: the battery's ``efficiency`` is then the drivetrain's,
    :func:`hexcot.planner.battery.adopt_efficiency`)."""

    name: str
    terrain: str
    start_m: tuple[float, float]
    battery: Battery
    surface: str | None = None
    idle_power_w: float | None = None


@dataclass(frozen=True)
class StudySpec:
    """A checked study: the base robot, the variants' changes (``axes`` for a grid: (field, values) in order;
    ``changes``: one dict per variant, in order), the table grid, the surfaces and the evaluations."""

    name: str
    robot: str
    base: RobotParams
    mode: str
    axes: tuple[tuple[str, tuple[float, ...]], ...]
    changes: tuple[dict, ...]
    grid: TableGrid
    surfaces: tuple[SurfaceSpec, ...]
    routes: tuple[RouteSpec, ...] = ()
    ranges: tuple[RangeSpec, ...] = ()
    source: dict = field(default_factory=dict, compare=False)  # the spec as given (JSON-able), for the attrs

    @property
    def parameters(self) -> tuple[str, ...]:
        """The RobotParams fields the study varies, in the spec's order."""
        if self.mode == "grid":
            return tuple(n for n, _ in self.axes)
        names: list[str] = []
        for c in self.changes:
            names += [k for k in c if k not in names]
        return tuple(names)

    def variants(self) -> list[RobotParams]:
        """Every variant's parameters (checked when the spec was parsed)."""
        return [self.base.replace(**c) for c in self.changes]

    def keys(self) -> list[str]:
        """Every variant's table key on the study's grid."""
        return [table_key(p, self.grid) for p in self.variants()]


# ---- parsing ------------------------------------------------------------------------------------------------------


def load_spec(path) -> StudySpec:
    """Read a spec file (``.toml`` or ``.json``) and check it (:func:`parse_spec`)."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise StudyError(f"study spec {path}: not valid {path.suffix.lstrip('.').upper() or 'TOML'} ({exc})") from None
    return parse_spec(data)


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _fail(where, "must be a finite number", v)
    return float(v)


def _point(where: str, v: Any) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise _fail(where, "must be a map point [x, y] in metres", v)
    return _number(f"{where}[0]", v[0]), _number(f"{where}[1]", v[1])


def _name(where: str, v: Any) -> str:
    if not isinstance(v, str) or not v or not all(ch.isalnum() or ch in "_-" for ch in v) or len(v) > 40:
        raise _fail(where, "must be 1-40 letters, digits, '-' or '_'", v)
    return v


def _check_field(where: str, name: Any) -> str:
    if name not in PARAM_FIELDS:
        raise StudyError(f"'{where}': unknown robot parameter {name!r}; valid: {sorted(PARAM_FIELDS)}")
    return name


def _check_value(where: str, name: str, v: Any) -> float:
    """A parameter value: a finite number within :data:`ROBOT_LIMITS` where that field has bounds."""
    x = _number(where, v)
    limits = ROBOT_LIMITS.get(name)
    if limits is not None and not (limits[0] <= x <= limits[1]):
        raise _fail(where, f"must be >= {limits[0]:g} and <= {limits[1]:g} [{limits[2]}] (ROBOT_LIMITS)", v)
    return x


def _lhs(n: int, ranges: Sequence[tuple[str, float, float]], seed: int) -> list[dict]:
    """A Latin hypercube of ``n`` points: each parameter's range cut in ``n`` equal strata, one point in each,
    the strata paired at random (numpy's PCG64 seeded with ``seed``)."""
    rng = np.random.default_rng(seed)
    cols = []
    for _, lo, hi in ranges:
        u = (rng.permutation(n) + rng.random(n)) / n
        cols.append(lo + (hi - lo) * u)
    return [{name: float(cols[j][i]) for j, (name, _, _) in enumerate(ranges)} for i in range(n)]


def _variants(data: dict) -> tuple[str, tuple[tuple[str, tuple[float, ...]], ...], list[dict]]:
    given = [k for k in ("parameters", "variants", "lhs") if k in data]
    if len(given) != 1:
        raise StudyError(
            f"a study spec needs exactly one of 'parameters' (a grid), 'variants' (a list), 'lhs': {given}"
        )
    kind = given[0]
    if kind == "parameters":
        grid = data["parameters"]
        if not isinstance(grid, dict) or not grid:
            raise _fail("parameters", "must be a non-empty table of field = [values]", grid)
        axes = []
        for name, values in grid.items():
            where = f"parameters.{name}"
            _check_field(where, name)
            if not isinstance(values, list) or not values:
                raise _fail(where, "must be a non-empty list of values", values)
            vals = tuple(_check_value(f"{where}[{i}]", name, v) for i, v in enumerate(values))
            if len(set(vals)) != len(vals):
                raise _fail(where, "must not repeat a value", values)
            axes.append((name, vals))
        changes = [
            dict(zip([n for n, _ in axes], combo, strict=True)) for combo in itertools.product(*(v for _, v in axes))
        ]
        return "grid", tuple(axes), changes
    if kind == "variants":
        items = data["variants"]
        if not isinstance(items, list) or not items:
            raise _fail("variants", "must be a non-empty list of {field = value} tables", items)
        changes = []
        for i, item in enumerate(items):
            if not isinstance(item, dict):
                raise _fail(f"variants[{i}]", "must be a table of field = value", item)
            changes.append(
                {
                    _check_field(f"variants[{i}].{k}", k): _check_value(f"variants[{i}].{k}", k, v)
                    for k, v in item.items()
                }
            )
        return "list", (), changes
    lhs = data["lhs"]
    if not isinstance(lhs, dict):
        raise _fail("lhs", "must be a table with n, seed and ranges", lhs)
    extra = sorted(set(lhs) - {"n", "seed", "ranges"})
    if extra:
        raise StudyError(f"'lhs': unknown key(s) {extra}; valid: ['n', 'ranges', 'seed']")
    n, seed = lhs.get("n"), lhs.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100_000:
        raise _fail("lhs.n", "must be an integer in 1..100000", n)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail("lhs.seed", "must be an integer >= 0", seed)
    ranges = lhs.get("ranges")
    if not isinstance(ranges, dict) or not ranges:
        raise _fail("lhs.ranges", "must be a non-empty table of field = [min, max]", ranges)
    bounds = []
    for name, mm in ranges.items():
        where = f"lhs.ranges.{name}"
        _check_field(where, name)
        if not isinstance(mm, list) or len(mm) != 2:
            raise _fail(where, "must be [min, max]", mm)
        lo, hi = (_check_value(f"{where}[{i}]", name, v) for i, v in enumerate(mm))
        if not lo < hi:
            raise _fail(where, "is an empty range: min must be < max", mm)
        bounds.append((name, lo, hi))
    return "lhs", (), _lhs(n, bounds, seed)


def _surfaces(data: dict, grid: TableGrid) -> tuple[SurfaceSpec, ...]:
    items = data.get("surfaces", [{"name": "paper", "mu": 0.5, "k_s_n_per_m": 100.0}])
    if not isinstance(items, list) or not items:
        raise _fail("surfaces", "must be a non-empty list of {name, mu, k_s_n_per_m}", items)
    out = []
    for i, s in enumerate(items):
        where = f"surfaces[{i}]"
        if not isinstance(s, dict) or set(s) != SURFACE_KEYS:
            raise _fail(where, f"must have exactly the keys {sorted(SURFACE_KEYS)}", s)
        name = _name(f"{where}.name", s["name"])
        mu, k_s = _number(f"{where}.mu", s["mu"]), _number(f"{where}.k_s_n_per_m", s["k_s_n_per_m"])
        if not grid.mus[0] <= mu <= grid.mus[-1]:
            raise _fail(f"{where}.mu", f"must be within the table grid's mu [{grid.mus[0]:g}, {grid.mus[-1]:g}]", mu)
        if not grid.kss[0] <= k_s <= grid.kss[-1]:
            raise _fail(
                f"{where}.k_s_n_per_m", f"must be within the grid's k_s [{grid.kss[0]:g}, {grid.kss[-1]:g}]", k_s
            )
        out.append(SurfaceSpec(name, Surface(mu, k_s)))
    if len({s.name for s in out}) != len(out):
        raise _fail("surfaces", "must have distinct names", [s.name for s in out])
    return tuple(out)


def _terrain(where: str, name: Any):
    """The terrain a spec names: a sample terrain's name or a file; loaded (small) to check the points."""
    from .io import load_terrain
    from .samples import SAMPLES, terrain_source

    if not isinstance(name, str) or not name:
        raise _fail(where, "must name a sample terrain or a terrain file", name)
    try:
        path = terrain_source(name)
    except HexcotError:
        raise _fail(where, f"is not a sample terrain ({sorted(SAMPLES)}) nor a terrain file", name) from None
    if not path.is_file():
        raise _fail(where, f"is not a sample terrain ({sorted(SAMPLES)}) nor a terrain file", name)
    try:
        return load_terrain(path)
    except HexcotError as exc:
        raise StudyError(f"'{where}': {exc}") from None


def _check_terrain_surface(where: str, terrain, grid: TableGrid) -> None:
    """Without a named surface a terrain is walked on its own surface layers (or the planner's default surface):
    every value must lie within the table grid, or the queries would fail half-way through the study."""
    from .graph import DEFAULT_SURFACE

    layers = terrain.surface_arrays()
    if layers is None:
        mus, kss = np.array([DEFAULT_SURFACE.mu]), np.array([DEFAULT_SURFACE.k_s])
    else:
        mus, kss = (a[np.isfinite(a)] for a in layers)
    for axis, values, label in ((grid.mus, mus, "mu"), (grid.kss, kss, "k_s")):
        if values.size and (values.min() < axis[0] or values.max() > axis[-1]):
            raise StudyError(
                f"'{where}.surface': the terrain's own {label} {values.min():g}..{values.max():g} is outside the "
                f"table grid's [{axis[0]:g}, {axis[-1]:g}]; name one of 'surfaces', or widen the grid"
            )


def _evaluations(data: dict, names: set[str], grid: TableGrid) -> tuple[tuple[RouteSpec, ...], tuple[RangeSpec, ...]]:
    routes, ranges = [], []
    terrains: dict[str, Any] = {}
    for kind, keys in (("routes", ROUTE_KEYS), ("ranges", RANGE_KEYS)):
        items = data.get(kind, [])
        if not isinstance(items, list):
            raise _fail(kind, "must be a list of tables", items)
        for i, e in enumerate(items):
            where = f"{kind}[{i}]"
            if not isinstance(e, dict):
                raise _fail(where, "must be a table", e)
            unknown = sorted(set(e) - keys)
            if unknown:
                raise StudyError(f"'{where}': unknown key(s) {unknown}; valid: {sorted(keys)}")
            required = {"name", "terrain", "start_m"} | ({"goal_m"} if kind == "routes" else {"capacity_wh"})
            missing = sorted(required - set(e))
            if missing:
                raise StudyError(f"'{where}': missing {missing}")
            name = _name(f"{where}.name", e["name"])
            surface = e.get("surface")
            if surface is not None and surface not in names:
                raise _fail(f"{where}.surface", f"must name one of 'surfaces' {sorted(names)}", surface)
            tname = e["terrain"]
            if tname not in terrains:
                terrains[tname] = _terrain(f"{where}.terrain", tname)
            if surface is None:
                _check_terrain_surface(where, terrains[tname], grid)
            start = _point(f"{where}.start_m", e["start_m"])
            pts = [("start_m", start)]
            if kind == "routes":
                goal = _point(f"{where}.goal_m", e["goal_m"])
                pts.append(("goal_m", goal))
            for key, p in pts:
                try:
                    terrains[tname].resolve(p)
                except HexcotError as exc:
                    raise StudyError(f"'{where}.{key}': {exc}") from None
            if kind == "routes":
                routes.append(RouteSpec(name, tname, start, goal, surface))
            else:
                try:
                    battery = Battery(
                        _number(f"{where}.capacity_wh", e["capacity_wh"]),
                        _number(f"{where}.usable_fraction", e.get("usable_fraction", 1.0)),
                        _number(f"{where}.efficiency", e.get("efficiency", 1.0)),
                    )
                    idle = e.get("idle_power_w")
                    if idle is not None:
                        idle = check_number(f"{where}.idle_power_w", idle, error=StudyError, ge=0, unit="W")
                except HexcotError as exc:
                    raise StudyError(f"'{where}': {exc}") from None
                ranges.append(RangeSpec(name, tname, start, battery, surface, idle))
        seen = [e.name for e in (routes if kind == "routes" else ranges)]
        if len(set(seen)) != len(seen):
            raise _fail(kind, "must have distinct names", seen)
    return tuple(routes), tuple(ranges)


def parse_spec(data: Any) -> StudySpec:
    """Check a spec (a dict, as read from TOML or JSON) and return it; StudyError naming the field otherwise.

    Every variant's :class:`RobotParams` is built here, so an unphysical combination (e.g. ``hip_spacing`` beyond
    half the ``body_length``) is refused before any table is built."""
    if not isinstance(data, dict):
        raise StudyError(f"a study spec must be a table (TOML) or an object (JSON): {type(data).__name__}")
    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise StudyError(f"unknown key(s) {unknown} in the study spec; valid: {sorted(SPEC_KEYS)}")
    name = _name("name", data.get("name", "study"))
    robot = data.get("robot", "paper-30g")
    if robot not in ROBOT_PRESETS:
        raise _fail("robot", f"must be a robot preset {sorted(ROBOT_PRESETS)}", robot)
    base = ROBOT_PRESETS[robot].params
    mode, axes, changes = _variants(data)
    for i, c in enumerate(changes):
        try:
            base.replace(**c)
        except HexcotError as exc:
            what = ", ".join(f"{k}={v:g}" for k, v in c.items())
            raise StudyError(f"variant {i} ({what}): {exc}") from None
    try:
        grid = grid_from_dict(data.get("grid", {}))
    except HexcotError as exc:
        raise StudyError(f"'grid': {exc}") from None
    surfaces = _surfaces(data, grid)
    routes, ranges = _evaluations(data, {s.name for s in surfaces}, grid)
    return StudySpec(name, robot, base, mode, axes, tuple(changes), grid, surfaces, routes, ranges, source=data)


# ---- running ------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VariantResult:
    """One variant's numbers: ``values`` maps a variable name (e.g. ``route_cone_energy_j``) to a float (NaN: no
    route / not walkable); ``summaries`` maps a summary name to one float per surface of the spec."""

    index: int
    key: str
    values: dict
    summaries: dict
    built: bool


@dataclass(frozen=True)
class StudyResult:
    """A study's results: its spec and one result per variant."""

    spec: StudySpec
    variants: tuple[VariantResult, ...]

    @property
    def built(self) -> int:
        """How many tables this run built (the others came from the cache)."""
        return sum(v.built for v in self.variants)


def table_path(cache_dir, key: str) -> Path:
    """Where a variant's table is cached: the robots catalogue's ``tables/<key>.npz``."""
    return Path(cache_dir) / "tables" / f"{key}.npz"


@functools.lru_cache(maxsize=8)
def _catalog(cache_dir: str, grid: TableGrid):
    """One catalogue per (folder, grid): it indexes the shipped tables once, not once per variant."""
    from hexcot.costmodel.catalog import RobotCatalog

    return RobotCatalog(cache_dir, grid)


def _same_grid(table: CotTable, grid: TableGrid) -> bool:
    axes = (table.inclines, table.courses, table.mus, table.kss)
    return all(
        a.shape == (len(b),) and bool(np.all(a == np.asarray(b)))
        for a, b in zip(axes, (grid.inclines, grid.courses, grid.mus, grid.kss), strict=True)
    )


def cached_table(cache_dir, params: RobotParams, grid: TableGrid) -> CotTable | None:
    """The variant's table if it exists: one that ships with hexcot for these parameters on this very grid (the
    catalogue's :meth:`~hexcot.costmodel.catalog.RobotCatalog.table_path`), else ``tables/<key>.npz`` in the
    cache; None when it is missing or unreadable (then it is rebuilt)."""
    from hexcot.costmodel.catalog import Robot

    shipped = _catalog(str(cache_dir), grid).table_path(Robot("variant", params))
    for path in dict.fromkeys((shipped, table_path(cache_dir, table_key(params, grid)))):
        if not path.is_file():
            continue
        try:
            table = CotTable.load(path)
        except TableError:
            continue
        if table.robot == params and _same_grid(table, grid):
            return table
    return None


def summarise(table: CotTable, surfaces: Sequence[SurfaceSpec]) -> dict:
    """Per surface: the level-ground COT (no regeneration) and speed, the critical slope straight up and the
    optimal climbing slope (NaN when it cannot climb), as :class:`CotTable` gives them."""
    out: dict[str, list[float]] = {k: [] for k in ("flat_cot", "flat_speed_mps", "critical_slope_rad")}
    out["optimal_climb_slope_rad"] = []
    for s in surfaces:
        mu, k_s = s.surface.mu, s.surface.k_s
        out["flat_cot"].append(float(table.cot(0.0, mu, k_s)))
        out["flat_speed_mps"].append(float(table.speed(0.0, mu, k_s)))
        out["critical_slope_rad"].append(float(table.critical_slope(mu, k_s)))
        out["optimal_climb_slope_rad"].append(float(table.optimal_climb_slope(mu, k_s)))
    return out


def evaluate(spec: StudySpec, table: CotTable, terrains: dict) -> dict:
    """The routes' energy and time and the ranges' areas of one variant (NaN where there is no route)."""
    from .battery import adopt_efficiency
    from .graph import prepare_query
    from .query import Query

    surf = {s.name: s.surface for s in spec.surfaces}
    graphs: dict = {}

    def graph(terrain: str, surface: str | None, query: Query | None = None):
        query = query or Query.of(robot=table, surface=surf[surface] if surface else None)
        if (terrain, query) not in graphs:
            graphs[terrain, query] = prepare_query(terrains[terrain], query)
        return graphs[terrain, query]

    values: dict[str, float] = {}
    for r in spec.routes:
        try:
            route = graph(r.terrain, r.surface).route(r.start_m, r.goal_m)
            values[f"route_{r.name}_energy_j"] = float(route.energy_j)
            values[f"route_{r.name}_duration_s"] = float(route.duration_s)
        except PlannerError:
            values[f"route_{r.name}_energy_j"] = values[f"route_{r.name}_duration_s"] = math.nan
    for a in spec.ranges:
        for trip in (False, True):
            name = f"range_{a.name}_{'round_trip_' if trip else ''}area_m2"
            try:
                query, battery = adopt_efficiency(
                    Query.of(robot=table, surface=surf[a.surface] if a.surface else None, idle_power_w=a.idle_power_w),
                    a.battery,
                )
                rng = graph(a.terrain, a.surface, query).reach(a.start_m, battery, round_trip=trip)
                values[name] = rng.area_m2
                if not trip:
                    values[f"range_{a.name}_flat_range_m"] = float(rng.flat_range_m)
            except PlannerError:
                values[name] = math.nan
                values.setdefault(f"range_{a.name}_flat_range_m", math.nan)
    return values


def _load_terrains(spec: StudySpec) -> dict:
    from .io import load_terrain

    names = {e.terrain for e in spec.routes} | {e.terrain for e in spec.ranges}
    return {n: load_terrain(n) for n in names}


def run_study(
    spec: StudySpec,
    cache_dir,
    *,
    executor=None,
    builders: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> StudyResult:
    """Build (or take from ``cache_dir``) every variant's table and evaluate it.

    ``executor`` runs the tables' chunks (:func:`build_table`'s; default a thread pool of this machine's cores);
    ``builders`` driver threads each build one variant's table at a time on it, so a cluster stays busy while one
    build waits on its critical-incline rounds. Each table is saved (atomically, by this process) as soon as it
    is built, so an interrupted study keeps what it finished. ``progress(done, total)`` after each variant."""
    import os

    if isinstance(builders, bool) or not isinstance(builders, int) or builders < 1:
        raise StudyError(f"'builders' must be an integer >= 1: {builders!r}")
    variants = spec.variants()
    keys = spec.keys()
    terrains = _load_terrains(spec)
    own = executor is None
    if own:
        executor = ThreadPoolExecutor(max_workers=os.cpu_count() or 1)
    locks: dict[str, threading.Lock] = {k: threading.Lock() for k in keys}  # twins share one build
    done = 0
    count = threading.Lock()

    def one(i: int) -> VariantResult:
        nonlocal done
        params, key = variants[i], keys[i]
        built = False
        with locks[key]:
            table = cached_table(cache_dir, params, spec.grid)
            if table is None:
                table = build_table(params, spec.grid, executor=executor, command=f"hexcot study ({spec.name})")
                table.save(table_path(cache_dir, key))
                built = True
        result = VariantResult(i, key, evaluate(spec, table, terrains), summarise(table, spec.surfaces), built)
        with count:
            done += 1
            if progress is not None:
                progress(done, len(variants))
        return result

    pool = ThreadPoolExecutor(max_workers=min(builders, len(variants)))
    try:
        futures = [pool.submit(one, i) for i in range(len(variants))]
        results = [f.result() for f in as_completed(futures)]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return StudyResult(spec, tuple(sorted(results, key=lambda r: r.index)))


LARGE = 8
"""A study with at least this many tables to build runs on a local Dask cluster by default (``cluster="auto"``)."""
CLUSTERS = ("auto", "local", "pool")


def missing_tables(spec: StudySpec, cache_dir) -> int:
    """How many distinct tables of the study are not in the cache yet."""
    seen: dict[str, RobotParams] = {}
    for p, k in zip(spec.variants(), spec.keys(), strict=True):
        seen.setdefault(k, p)
    return sum(cached_table(cache_dir, p, spec.grid) is None for p in seen.values())


@contextmanager
def study_executor(
    *, scheduler: str | None = None, cluster: str = "auto", missing: int = 0, workers: int | None = None
) -> Iterator[tuple[Any, str]]:
    """The executor a study's tables are built on, and a line saying which: a running Dask cluster
    (``scheduler`` "tcp://HOST:PORT"), a ``dask.distributed.LocalCluster`` of ``workers`` processes (one thread
    each; ``cluster`` "local", or "auto" with at least :data:`LARGE` tables to build), or None, the plain local
    thread pool (``cluster`` "pool", or "auto" for a small study). Dask is the ``dask`` extra."""
    if cluster not in CLUSTERS:
        raise StudyError(f"'cluster' must be one of {list(CLUSTERS)}: {cluster!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise StudyError(f"'workers' must be an integer >= 1: {workers!r}")
    use_dask = scheduler is not None or cluster == "local" or (cluster == "auto" and missing >= LARGE)
    if not use_dask:
        yield None, "the local thread pool"
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        if scheduler is None and cluster == "auto":
            yield None, "the local thread pool (dask is not installed: pip install 'hexcot[dask]')"
            return
        raise StudyError("a Dask cluster needs the dask extra: pip install 'hexcot[dask]'") from None
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.startswith(("tcp://", "tls://", "inproc://")):
            raise StudyError(f"'scheduler' must be an address tcp://HOST:PORT: {scheduler!r}")
        with Client(scheduler, timeout="10s") as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield client.get_executor(), f"the Dask cluster at {scheduler} ({n} workers)"
        return
    import os

    n = workers or os.cpu_count() or 1
    # dashboard ":0": any free port (8787, the default, is taken when two local clusters run at once)
    with (
        LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", env={"NUMBA_NUM_THREADS": "1"}
        ) as lc,
        Client(lc) as client,
    ):
        yield client.get_executor(), f"a local Dask cluster ({n} worker processes, 1 thread each)"


# ---- results ------------------------------------------------------------------------------------------------------


def _units(name: str) -> str:
    for suffix, unit in UNITS.items():
        if name.endswith(suffix):
            return unit
    return "1"


def spec_json(spec: StudySpec) -> str:
    """The spec as JSON text (sorted keys)."""
    return json.dumps(spec.source, sort_keys=True, separators=(",", ":"))


def to_dataset(result: StudyResult) -> Any:  # an xarray.Dataset (xarray is optional: the dask extra)
    """The results as an ``xarray.Dataset``: a grid study on one axis per parameter (coordinates by name), a list
    or Latin hypercube on a ``variant`` axis with the parameters as coordinates along it; table summaries have a
    further ``surface`` axis. Units in each variable's ``units`` attribute; the spec (JSON) in ``spec``."""
    import xarray as xr

    spec = result.spec
    rows = result.variants
    names = list(rows[0].values) if rows else []
    if spec.mode == "grid":
        dims = [n for n, _ in spec.axes]
        shape = tuple(len(v) for _, v in spec.axes)
        coords: dict[str, Any] = {
            n: (n, np.asarray(v), {"units": ROBOT_LIMITS.get(n, (0, 0, ""))[2]}) for n, v in spec.axes
        }
    else:
        dims = ["variant"]
        shape = (len(rows),)
        coords = {"variant": np.arange(len(rows))}
        for p in spec.parameters:
            vals = [c.get(p, getattr(spec.base, p)) for c in spec.changes]
            coords[p] = ("variant", np.asarray(vals, dtype=float), {"units": ROBOT_LIMITS.get(p, (0, 0, ""))[2]})
    coords["surface"] = [s.name for s in spec.surfaces]
    data: dict[str, Any] = {}
    for n in names:
        arr = np.array([r.values[n] for r in rows], dtype=float).reshape(shape)
        data[n] = (dims, arr, {"units": _units(n)})
    for n in ("flat_cot", "flat_speed_mps", "critical_slope_rad", "optimal_climb_slope_rad"):
        arr = np.array([r.summaries[n] for r in rows], dtype=float).reshape((*shape, len(spec.surfaces)))
        data[n] = ((*dims, "surface"), arr, {"units": _units(n)})
    data["table_key"] = (dims, np.array([r.key for r in rows]).reshape(shape), {})
    attrs = {
        "title": f"hexcot study {spec.name}",
        "spec": spec_json(spec),
        "robot": spec.robot,
        "variant_mode": spec.mode,  # not "mode": scipy's netcdf_file keeps attributes as its own attributes
        "model_version": MODEL_VERSION,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_dataset(ds, path) -> Path:
    """Write the Dataset to ``path``: ``.nc`` as NetCDF 3 (scipy engine), ``.zarr`` as a Zarr store (needs zarr);
    through a temporary name and a rename."""
    import os
    import shutil

    from hexcot.costmodel.util import atomic_write

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".nc":
        path.parent.mkdir(parents=True, exist_ok=True)
        blob = bytes(ds.to_netcdf(engine="scipy"))  # in memory (a study's results are small), then written

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                fh.write(blob)
                fh.flush()
                os.fsync(fh.fileno())

        return atomic_write(path, write)
    if suffix == ".zarr":
        try:
            import zarr  # noqa: F401
        except ImportError:
            raise StudyError(f"writing {path}: a .zarr store needs the zarr package (pip install zarr)") from None
        tmp = path.with_name(f".{path.name}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        ds.to_zarr(tmp, mode="w")
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
        return path
    raise StudyError(f"the results file must end in .nc (NetCDF) or .zarr: {str(path)!r}")


def best_variants(ds) -> dict[str, dict]:
    """Per evaluation, the best variant: the least route energy or time, the largest area, the least flat COT,
    the steepest critical slope (per surface for the summaries). Each as {"value", "parameters"}."""
    out: dict[str, dict] = {}
    params = [n for n in ds.coords if n not in ("variant", "surface")]
    for name, var in ds.data_vars.items():
        if name in ("table_key", "optimal_climb_slope_rad"):  # a key, and a descriptor rather than a merit
            continue
        larger = name.endswith(("area_m2", "flat_range_m", "critical_slope_rad", "flat_speed_mps"))
        for surf in var.coords["surface"].values if "surface" in var.dims else [None]:
            v = var.sel(surface=surf) if surf is not None else var
            a = np.asarray(v.values, dtype=float)
            label = f"{name}[{surf}]" if surf is not None else str(name)
            if not np.isfinite(a).any():
                out[label] = {"value": None, "parameters": None, "units": var.attrs.get("units", "")}
                continue
            flat = int(np.nanargmax(a) if larger else np.nanargmin(a))
            idx = np.unravel_index(flat, a.shape)
            point = v[dict(zip(v.dims, idx, strict=True))]
            out[label] = {
                "value": float(a[idx]),
                "parameters": {p: float(point.coords[p]) for p in params if p in point.coords},
                "units": var.attrs.get("units", ""),
            }
    return out


# ---- plots --------------------------------------------------------------------------------------------------------


def _figure(w: float = 6.0, h: float = 4.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")  # a bare Figure on its own Agg canvas: no pyplot state
    FigureCanvasAgg(fig)
    return fig


def _evaluation_vars(ds) -> list[str]:
    """The route and range variables, the range areas first (what a designer looks at)."""
    names = [str(n) for n in ds.data_vars if str(n).startswith(("range_", "route_"))]
    return sorted(names, key=lambda n: (not n.endswith("area_m2"), n))


def plot_study(ds, out_dir) -> list[Path]:
    """PNG plots of a study's Dataset in ``out_dir``: ``range_vs_<param>.png`` (each range's areas against each
    parameter; the other parameters' values as separate lines or points), ``map_<var>.png`` (a 2-D map of each
    evaluation over the first two parameters of a grid study), and ``best.png`` (per evaluation, the best
    variant's value relative to the median variant)."""
    from hexcot.costmodel.util import atomic_savefig

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    params = [str(n) for n in ds.coords if n not in ("variant", "surface")]
    areas = [n for n in _evaluation_vars(ds) if n.endswith("area_m2")] or _evaluation_vars(ds)[:1]
    for p in params:
        if not areas:
            break
        fig = _figure()
        ax = fig.add_subplot()
        x = np.asarray(ds[p].values, dtype=float)
        for n in areas:
            v = ds[n]
            if p in v.dims and v.ndim > 1:  # a grid: one line per combination of the other axes
                others = [d for d in v.dims if d != p]
                stacked = v.transpose(p, *others).values.reshape(x.size, -1)
                combos = list(itertools.product(*(np.asarray(ds[d].values) for d in others)))
                for j in range(stacked.shape[1]):
                    at = ", ".join(f"{d}={val:.4g}" for d, val in zip(others, combos[j], strict=True))
                    ax.plot(x, stacked[:, j], marker="o", ls=("-", "--", ":", "-.")[j % 4], label=f"{n} ({at})")
            elif p in v.dims:
                ax.plot(x, v.values, marker="o", label=n)
            else:  # a list / LHS: the parameter is a coordinate along "variant"
                ax.scatter(x, v.values, label=n)
        unit = ds[p].attrs.get("units", "")
        ax.set_xlabel(f"{p} [{unit}]" if unit else p)
        ax.set_ylabel(f"area [{ds[areas[0]].attrs.get('units', '')}]")
        ax.set_title(f"{ds.attrs.get('title', 'study')}: reachable area against {p}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        written.append(atomic_savefig(fig, out_dir / f"range_vs_{p}.png", dpi=100))
    if ds.attrs.get("variant_mode") == "grid" and len(params) >= 2:
        a, b = params[:2]
        for n in _evaluation_vars(ds):
            v = ds[n]
            rest = {d: 0 for d in v.dims if d not in (a, b)}
            grid = v.isel(rest).transpose(b, a).values
            fig = _figure()
            ax = fig.add_subplot()
            mesh = ax.pcolormesh(np.asarray(ds[a].values), np.asarray(ds[b].values), grid, shading="nearest")
            fig.colorbar(mesh, ax=ax, label=f"{n} [{v.attrs.get('units', '')}]")
            ax.set_xlabel(a)
            ax.set_ylabel(b)
            ax.set_title(n)
            written.append(atomic_savefig(fig, out_dir / f"map_{n}.png", dpi=100))
    best = best_variants(ds)
    labels = [k for k, v in best.items() if v["value"] is not None]
    if labels:
        fig = _figure(7.0, 0.35 * len(labels) + 1.2)
        ax = fig.add_subplot()
        ratios = []
        for k in labels:
            name = k.split("[")[0]
            v = ds[name]
            if "[" in k:
                v = v.sel(surface=k[k.index("[") + 1 : -1])
            med = float(np.nanmedian(np.asarray(v.values, dtype=float)))
            ratios.append(best[k]["value"] / med if med not in (0.0,) and math.isfinite(med) else math.nan)
        ax.barh(range(len(labels)), ratios)
        ax.set_yticks(range(len(labels)))
        ax.set_yticklabels(
            [f"{k}: {', '.join(f'{p}={x:.4g}' for p, x in best[k]['parameters'].items())}" for k in labels],
            fontsize=7,
        )
        ax.axvline(1.0, color="k", lw=0.8)
        ax.set_xlabel("best variant / median variant")
        ax.set_title("best variant per evaluation")
        written.append(atomic_savefig(fig, out_dir / "best.png", dpi=100))
    return written
