"""What a planning request names, resolved for the planner: its terrain, points, robot, surface and the
:class:`hexcot.planner.Query` they make. Shared by ``POST /route``, ``/range`` and ``/mission`` (api/routes), so
that a name or a point means the same in each and every refusal has one wording."""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from typing import Any

from hexcot.costmodel.params import SURFACES, Surface
from hexcot.costmodel.table import CotTable
from hexcot.planner import (
    Cell,
    ImpassableError,
    LonLat,
    OutOfTerrainError,
    PlannerError,
    Query,
    SearchLimitError,
    Terrain,
)

from .budget import RequestBudget
from .errors import ApiError, from_planner, from_store
from .robots import RobotTable
from .schemas import Point, SurfaceSpec
from .store import StoreError, TerrainRecord, TerrainStore

DEFAULT_SURFACE = "paper"
"""The surface of a terrain without layers when the request names none (planner's default, mu 0.5, k_s 100)."""


def resolve_terrain(store: TerrainStore, terrain_id: str) -> tuple[Terrain, TerrainRecord]:
    """The stored terrain and its record; the store's refusals (404, 410, ...) as the service's errors."""
    try:
        return store.terrain(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None


def resolve_point(terrain: Terrain, point: Point, field: str) -> Cell | LonLat | tuple[float, float]:
    """The planner's form of a request point, checked on the terrain: (x, y) [m], Cell(row, col) or LonLat."""
    p: Cell | LonLat | tuple[float, float]
    if point.row is not None and point.col is not None:  # the schema gives both or neither
        p = Cell(point.row, point.col)
    elif point.lon is not None and point.lat is not None:
        if terrain.crs is None:
            raise ApiError(
                422,
                "invalid_input",
                f"'{field}.lon': the terrain {terrain.name or ''!r} has no CRS (local map metres), so a longitude and "
                f'latitude name no place on it; give \'{field}\' as {{"x", "y"}} [m] or {{"row", "col"}}',
                field=f"{field}.lon",
            )
        p = LonLat(point.lon, point.lat)
    else:
        assert point.x is not None and point.y is not None  # checked by Point's validator
        p = (point.x, point.y)
    try:
        terrain.resolve(p)
    except OutOfTerrainError as exc:
        raise ApiError(422, "out_of_terrain", f"'{field}': {exc}", field=field) from None
    except ImpassableError as exc:
        raise ApiError(422, "no_route", f"'{field}': {exc}", field=field, reason=f"{field}_impassable") from None
    return p


def resolve_surface(
    spec: SurfaceSpec | None, terrain: Terrain, record: TerrainRecord, table: CotTable
) -> tuple[Surface | None, dict]:
    """(the planner's ``surface``: one for every cell, or None for the terrain's layers; its description in the
    response)."""
    from .routes.cot import check_surface

    if spec is None:
        if terrain.has_surface_layers:
            return None, {"kind": "layers"}
        spec = SurfaceSpec.model_validate({"preset": DEFAULT_SURFACE})
    if spec.layers:
        if not terrain.has_surface_layers:
            raise ApiError(
                422,
                "invalid_input",
                f"'surface.layers': terrain {record.id!r} has no surface layers; give a preset or 'mu' and 'k_s'",
                field="surface.layers",
            )
        return None, {"kind": "layers"}
    if spec.preset is not None:
        surface = SURFACES[spec.preset].surface
    else:
        assert spec.mu is not None and spec.k_s is not None  # SurfaceSpec's validator: both or a preset/layers
        check_surface(table, spec.mu, spec.k_s, ("surface.mu", "surface.k_s"))
        surface = Surface(mu=spec.mu, k_s=spec.k_s)
    return surface, {"kind": "uniform", "preset": spec.preset, "mu": surface.mu, "k_s_n_per_m": surface.k_s}


def resolve_query(
    rt: RobotTable,
    surface: Surface | None,
    *,
    objective: str,
    connectivity: int,
    regen: bool,
    time_cost_w: float | None = None,
    idle_power_w: float | None = None,
) -> Query:
    """The planner's query for a request: its robot and table, surface, objective, connectivity, regeneration,
    and the robot's electrical model (``idle_power_w`` overriding its idle power)."""
    try:
        return Query.of(
            robot=rt.params,
            table=rt.table,
            surface=surface,
            objective=objective,
            time_cost_w=time_cost_w,
            connectivity=connectivity,
            regen=regen,
            electrical=rt.electrical,
            idle_power_w=idle_power_w,
        )
    except PlannerError as exc:
        raise from_planner(exc) from None


@contextlib.contextmanager
def planner_errors(budget: RequestBudget) -> Iterator[None]:
    """Translate the planner's errors inside a search into the service's (over the budget: ``over_limit``)."""
    try:
        yield
    except SearchLimitError as exc:
        raise budget.error(exc) from None
    except PlannerError as exc:
        raise from_planner(exc) from None


def resolve_uncertainty(spec, query: Query, battery, field: str = "uncertainty") -> tuple[Query, Any]:
    """(the query, the planner's Uncertainty) for a request's ``uncertainty`` (None without one; an uncertain idle
    power or drivetrain gives the query an electrical model); 422 naming the field."""
    if spec is None:
        return query, None
    from hexcot.planner.errors import UncertaintyError
    from hexcot.planner.uncertainty import Uncertainty

    if (spec.idle_power_sd_w is not None or spec.efficiency_sd is not None) and query.electrical is None:
        query = query.with_(idle_power_w=0.0)  # an uncertain idle power or drivetrain: a model of them
    spreads = spec.model_dump(exclude={"samples", "seed"}, exclude_none=True)
    if battery is None:
        spreads.pop("capacity_rel_sd", None)  # a route without a battery: no budget to vary
    try:
        unc = Uncertainty.around(query, samples=spec.samples, seed=spec.seed, **spreads)
    except UncertaintyError as exc:
        raise ApiError(422, "invalid_input", str(exc), field=_named(exc, spreads, field)) from None
    except PlannerError as exc:
        raise ApiError(422, "invalid_input", str(exc), field=field) from None
    return query, dataclasses.replace(unc, workers=1)  # a request keeps to its query slot: its samples run in turn


def _named(exc: Exception, names, field: str) -> str:
    """The request field an uncertainty error is about: ``field``.<the first of ``names`` it quotes>, else
    ``field``."""
    name = next((k for k in names if f"'{k}" in str(exc)), None)
    return f"{field}.{name}" if name else field


@contextlib.contextmanager
def sampling_errors(spec, field: str = "uncertainty") -> Iterator[None]:
    """Around the Monte Carlo search: an input found bad only against the terrain or the table (a legend class it
    lacks, a distribution outside the table's axes) is a 422 naming the field, as :func:`resolve_uncertainty`'s."""
    from hexcot.planner.errors import UncertaintyError

    try:
        yield
    except UncertaintyError as exc:
        names = spec.model_dump(exclude={"samples", "seed"}, exclude_none=True)
        raise ApiError(422, "invalid_input", str(exc), field=_named(exc, names, field)) from None
