"""``POST /route`` and ``POST /range``: thin wrappers of :func:`planner.plan_route` and :func:`planner.reachable`
on cached prepared graphs, with GeoJSON from :mod:`planner.geojson`."""

from __future__ import annotations

import base64
import io
import math

import numpy as np
from fastapi import APIRouter

from hexcot.costmodel.errors import CostModelError
from hexcot.costmodel.params import ROBOTS, SURFACES, RobotParams, Surface
from hexcot.costmodel.table import CotTable
from hexcot.planner import (Battery, Cell, GridGraph, ImpassableError, OutOfTerrainError, PlannerError, SearchLimitError,
                     Terrain, plan_route, prepare, reachable)
from hexcot.planner.geojson import range_features, route_feature

from ..schemas import Point, RangeOut, RangeRequest, RouteOut, RouteRequest, SurfaceSpec
from ..store import LruCache, StoreError, TerrainRecord, TerrainStore
from .budget import cell_budget
from .cot import check_surface
from .deps import GraphsDep, QuerySlotsDep, SettingsDep, SettleRateDep, StoreDep, TableDep
from .errors import ApiError, from_planner, from_store, responses

router = APIRouter(tags=["plan"])

DEFAULT_SURFACE = "paper"
"""The surface of a terrain without layers when the request names none (planner's default, mu 0.5, k_s 100)."""

PNG_LEVELS = 65534  # 16-bit levels 1..65535 for energies; 0 marks cells outside the range


def _terrain(store: TerrainStore, terrain_id: str) -> tuple[Terrain, TerrainRecord]:
    try:
        return store.terrain(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None


def resolve_point(terrain: Terrain, point: Point, field: str):
    """The planner's form of a request point, checked on the terrain: (x, y) [m] or Cell(row, col)."""
    p = Cell(point.row, point.col) if point.row is not None else (point.x, point.y)
    try:
        terrain.resolve(p)
    except OutOfTerrainError as exc:
        raise ApiError(422, "out_of_terrain", f"'{field}': {exc}", field=field) from None
    except ImpassableError as exc:
        raise ApiError(422, "no_route", f"'{field}': {exc}", field=field, reason=f"{field}_impassable") from None
    return p


def resolve_surface(spec: SurfaceSpec | None, terrain: Terrain, record: TerrainRecord,
                    table: CotTable) -> tuple[Surface | None, tuple, dict]:
    """(the planner's ``surface`` argument, its cache key, its description in the response)."""
    if spec is None:
        if terrain.has_surface_layers:
            return None, ("layers",), {"kind": "layers"}
        spec = SurfaceSpec(preset=DEFAULT_SURFACE)
    if spec.layers:
        if not terrain.has_surface_layers:
            raise ApiError(422, "invalid_input", f"'surface.layers': terrain {record.id!r} has no surface layers; "
                           "give a preset or 'mu' and 'k_s'", field="surface.layers")
        return None, ("layers",), {"kind": "layers"}
    if spec.preset is not None:
        surface = SURFACES[spec.preset].surface
    else:
        check_surface(table, spec.mu, spec.k_s, ("surface.mu", "surface.k_s"))
        surface = Surface(mu=spec.mu, k_s=spec.k_s)
    out = {"kind": "uniform", "preset": spec.preset, "mu": surface.mu, "k_s_n_per_m": surface.k_s}
    return surface, ("uniform", float(surface.mu), float(surface.k_s)), out


def resolve_robot(name: str | None, table: CotTable) -> tuple[RobotParams, str]:
    """The robot (only the COT table's can be planned for) and its cache key."""
    robot = table.robot
    if name is None:
        return robot, "table"
    if name not in ROBOTS:
        raise ApiError(422, "invalid_input", f"'robot' must be one of {sorted(ROBOTS)}: {name[:40]!r}",
                       field="robot")
    if ROBOTS[name] != robot:
        raise ApiError(422, "invalid_input", f"'robot': the COT table was built for another robot than {name!r}; "
                       "only the table's robot can be planned for (GET /robots)", field="robot")
    return robot, "table"


def get_graph(graphs: LruCache, record: TerrainRecord, terrain: Terrain, *, surface: Surface | None,
              surface_key: tuple, robot: RobotParams, robot_key: str, connectivity: int, objective: str,
              regen: bool, time_cost_w: float | None, table: CotTable) -> GridGraph:
    """The prepared graph for these settings, from the LRU cache (built with ``planner.prepare`` on a miss).

    Key: (terrain id, terrain version, surface, robot, connectivity, objective, regen, time_cost_w).
    """
    key = (record.id, record.version, surface_key, robot_key, connectivity, objective, regen, time_cost_w)

    def build():
        return prepare(terrain, robot=robot, surface=surface, objective=objective, time_cost_w=time_cost_w,
                       connectivity=connectivity, regen=regen, table=table)

    try:
        graph, _ = graphs.get_or_build(key, build)
    except PlannerError as exc:
        raise from_planner(exc, field="surface") from None
    except CostModelError as exc:  # a surface layer outside the table's range (ParameterError)
        raise ApiError(422, "invalid_input", f"'surface': {exc}", field="surface") from None
    return graph


class _Budget:
    """The cells each search of one request may settle: ``max_settled``, or less when the time budget
    (``time_budget_s`` at the measured settle rate, shared by the request's searches) is tighter."""

    def __init__(self, settings, settle_rate: float, searches: int):
        self.settings = settings
        self.rate = settle_rate
        self.cells, self.by_time = cell_budget(settings.max_settled, settings.time_budget_s, settle_rate, searches)
        self.searches = searches

    def error(self, exc: SearchLimitError) -> ApiError:
        if not self.by_time:
            return from_planner(exc)
        return ApiError(422, "over_limit", f"the query is over the per-request time budget 'time_budget_s' = "
                        f"{self.settings.time_budget_s:g} s: at {self.rate:.3g} cells/s that is {self.cells} cells "
                        f"for each of its {self.searches} search(es), and the search needed more; ask for a "
                        "shorter route, a smaller battery or a smaller terrain")


def _clean(value):
    """JSON-able: numpy scalars to Python, NaN and inf to None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


@router.post("/route", response_model=RouteOut, responses=responses(404, 413, 422, 500))
def route(body: RouteRequest, store: StoreDep, graphs: GraphsDep, table: TableDep, settings: SettingsDep,
          slots: QuerySlotsDep, settle_rate: SettleRateDep) -> dict:
    """The least-energy (``objective`` "energy"), least-time ("time") or mixed route between two points, with
    its totals, battery use, profile and a GeoJSON Feature. Energies are mechanical energy at the legs [J]."""
    terrain, record = _terrain(store, body.terrain)
    start = resolve_point(terrain, body.start, "start")
    goal = resolve_point(terrain, body.goal, "goal")
    surface, surface_key, surface_out = resolve_surface(body.surface, terrain, record, table)
    robot, robot_key = resolve_robot(body.robot, table)
    battery = Battery(**body.battery.model_dump()) if body.battery else None
    budget = _Budget(settings, settle_rate, 2 if battery is not None else 1)  # the way back is a search too
    with slots:
        graph = get_graph(graphs, record, terrain, surface=surface, surface_key=surface_key, robot=robot,
                          robot_key=robot_key, connectivity=body.connectivity, objective=body.objective,
                          regen=body.regen, time_cost_w=body.time_cost_w, table=table)
        energy_graph = None
        if battery is not None and body.objective != "energy":
            # The way back (point of no return) is costed in energy: the cached energy graph serves it.
            energy_graph = get_graph(graphs, record, terrain, surface=surface, surface_key=surface_key,
                                     robot=robot, robot_key=robot_key, connectivity=body.connectivity,
                                     objective="energy", regen=body.regen, time_cost_w=None, table=table)
        try:
            result = plan_route(terrain, start, goal, robot=robot, surface=surface, objective=body.objective,
                                connectivity=body.connectivity, battery=battery, time_cost_w=body.time_cost_w,
                                regen=body.regen, table=table, graph=graph, energy_graph=energy_graph,
                                max_settled=budget.cells)
            geojson = route_feature(result, terrain)
        except SearchLimitError as exc:
            raise budget.error(exc) from None
        except PlannerError as exc:
            raise from_planner(exc) from None
    out = result.to_dict(profile=body.profile)
    out.update(terrain=record.id, surface=surface_out, settled_cells=result.settled, geojson=geojson)
    out.setdefault("profile", None)
    return _clean(out)


def _raster(rng, kind: str) -> dict:
    energy = np.where(rng.reachable, rng.energy_to_reach, np.nan)
    shape = list(energy.shape)
    if kind == "array":
        rows = [[v if math.isfinite(v) else None for v in row] for row in energy.tolist()]
        return {"format": "array", "shape": shape, "energy_to_reach_j": rows}
    from PIL import Image

    ok = np.isfinite(energy)
    offset = min(0.0, float(energy[ok].min())) if ok.any() else 0.0  # < 0 only with regen
    level = (rng.budget_j - offset) / PNG_LEVELS
    if not (math.isfinite(level) and level > 0):  # a budget so small that a level underflows to 0
        level = float(np.finfo(float).tiny)
    levels = np.zeros(energy.shape, dtype=np.uint16)
    levels[ok] = np.clip(1 + np.rint((energy[ok] - offset) / level), 1, PNG_LEVELS + 1).astype(np.uint16)
    buf = io.BytesIO()
    Image.fromarray(levels).save(buf, format="PNG", optimize=False)
    return {"format": "png", "shape": shape, "png_base64": base64.b64encode(buf.getvalue()).decode("ascii"),
            "offset_j": offset, "level_j": level}


@router.post("/range", response_model=RangeOut, responses=responses(404, 413, 422, 500))
def battery_range(body: RangeRequest, store: StoreDep, graphs: GraphsDep, table: TableDep,
                  settings: SettingsDep, slots: QuerySlotsDep, settle_rate: SettleRateDep) -> dict:
    """The cells reachable from ``start`` on ``battery`` (one way, or out and back with ``round_trip``): the
    area, the farthest point, a GeoJSON FeatureCollection, and optionally the energy-to-reach raster."""
    terrain, record = _terrain(store, body.terrain)
    if body.raster == "array" and terrain.heights.size > settings.max_raster_cells:
        raise ApiError(422, "over_limit", f"'raster': 'array' is limited to max_raster_cells = "
                       f"{settings.max_raster_cells} cells, terrain {record.id!r} has {terrain.heights.size}; "
                       "ask for 'png'", field="raster")
    start = resolve_point(terrain, body.start, "start")
    surface, surface_key, surface_out = resolve_surface(body.surface, terrain, record, table)
    robot, robot_key = resolve_robot(body.robot, table)
    battery = Battery(**body.battery.model_dump())
    budget = _Budget(settings, settle_rate, 2 if body.round_trip else 1)
    with slots:
        graph = get_graph(graphs, record, terrain, surface=surface, surface_key=surface_key, robot=robot,
                          robot_key=robot_key, connectivity=body.connectivity, objective="energy",
                          regen=body.regen, time_cost_w=None, table=table)
        try:
            rng = reachable(terrain, start, battery, round_trip=body.round_trip, graph=graph,
                            max_settled=budget.cells)
            geojson = range_features(rng, terrain)
        except SearchLimitError as exc:
            raise budget.error(exc) from None
        except PlannerError as exc:
            raise from_planner(exc) from None
        raster = _raster(rng, body.raster) if body.raster else None
    out = rng.to_dict()
    out.update(terrain=record.id, surface=surface_out, settled_cells=rng.settled, geojson=geojson, raster=raster)
    return _clean(out)
