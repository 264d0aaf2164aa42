"""``POST /route`` and ``POST /range``: thin wrappers of :meth:`hexcot.planner.GridGraph.route` and
:meth:`~hexcot.planner.GridGraph.reach` on cached prepared graphs (:mod:`hexcot.api.graphs`), with GeoJSON from
:mod:`hexcot.planner.geojson`."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request, Response

from hexcot.costmodel.util import jsonable
from hexcot.planner import Battery
from hexcot.planner.battery import adopt_efficiency
from hexcot.planner.geojson import range_features, route_feature

from ..access import rate_limit
from ..budget import RequestBudget
from ..deps import GraphsDep, QuerySlotsDep, RobotsDep, SettingsDep, SettleRateDep, StoreDep
from ..errors import ApiError, responses
from ..graphs import get_graph
from ..images import range_raster
from ..protocol import json_body
from ..resolve import (
    planner_errors,
    resolve_point,
    resolve_query,
    resolve_surface,
    resolve_terrain,
    resolve_uncertainty,
    sampling_errors,
)
from ..schemas import RangeOut, RangeRequest, RouteOut, RouteRequest

router = APIRouter(tags=["plan"])


TIFF = "image/tiff"
"""The media type of a range's GeoTIFF (``Accept: image/tiff`` on ``POST /range``)."""


@router.post(
    "/route",
    response_model=RouteOut,
    responses=responses(401, 403, 404, 409, 410, 413, 415, 422, 429, 500),
    dependencies=[Depends(json_body), Depends(rate_limit("queries"))],
)
def route(
    body: RouteRequest,
    store: StoreDep,
    graphs: GraphsDep,
    robots: RobotsDep,
    settings: SettingsDep,
    slots: QuerySlotsDep,
    settle_rate: SettleRateDep,
) -> dict:
    """The least-energy (``objective`` "energy"), least-time ("time") or mixed route between two points, with
    its totals, battery use, profile and a GeoJSON Feature. Energies are mechanical energy at the legs [J]."""
    terrain, record = resolve_terrain(store, body.terrain)
    rt = robots.table_for(body.robot)
    start = resolve_point(terrain, body.start, "start")
    goal = resolve_point(terrain, body.goal, "goal")
    surface, surface_out = resolve_surface(body.surface, terrain, record, rt.table)
    query = resolve_query(
        rt,
        surface,
        objective=body.objective,
        connectivity=body.connectivity,
        regen=body.regen,
        time_cost_w=body.time_cost_w,
        idle_power_w=body.idle_power_w,
    )
    battery = Battery(**body.battery.model_dump()) if body.battery else None
    query, unc = resolve_uncertainty(body.uncertainty, query, battery)
    query, battery = adopt_efficiency(query, battery)  # a battery efficiency with idle_power_w alone
    searches = 2 if battery is not None else 1  # the way back is a search too
    if unc is not None:
        searches += unc.samples
    budget = RequestBudget(settings, settle_rate, searches)
    mc = None
    with slots:
        graph = get_graph(graphs, record, terrain, query, edge_table_bytes=settings.edge_table_bytes)
        with planner_errors(budget):
            # The way back (point of no return) is costed in energy: graph.route derives that graph from this one's
            # sampled costs (GridGraph.for_objective), at no cost worth caching.
            if unc is None:
                result = graph.route(start, goal, battery=battery, max_settled=budget.cells)
            else:
                from hexcot.planner.uncertainty import uncertain_route

                with sampling_errors(body.uncertainty):
                    mc = uncertain_route(
                        terrain, start, goal, unc, query=query, battery=battery, max_settled=budget.cells, graph=graph,
                        robust=body.robust, confidence=body.confidence,
                    )  # fmt: skip
                result = mc.route  # the robust route when asked for
            geojson = route_feature(result, terrain)
    out = result.to_dict(profile=body.profile) if mc is None else mc.to_dict(profile=body.profile)
    out.update(terrain=record.id, robot=rt.name, surface=surface_out, settled_cells=result.settled, geojson=geojson)
    out.setdefault("profile", None)
    return jsonable(out)


def wants_tiff(accept: str | None) -> bool:
    """Whether an Accept header prefers the GeoTIFF (image/tiff) to JSON: it names image/tiff with a q above that of
    application/json (or of ``*/*`` / ``application/*`` standing for it). No header, or one naming neither: JSON."""
    if not accept:
        return False
    best = {"tiff": -1.0, "json": -1.0}
    for item in accept.split(","):
        kind, *params = (p.strip() for p in item.split(";"))
        q = 1.0
        for p in params:
            if p.lower().startswith("q="):
                try:
                    q = float(p[2:])
                except ValueError:
                    q = 0.0
        kind = kind.lower()
        if kind in (TIFF, "image/*"):
            best["tiff"] = max(best["tiff"], q if kind == TIFF else q - 1e-3)  # the exact type wins a tie
        if kind in ("application/json", "application/*", "*/*"):
            best["json"] = max(best["json"], q)
    return best["tiff"] > 0 and best["tiff"] > best["json"]


_RANGE_RESPONSES = {
    **responses(401, 403, 404, 409, 410, 413, 415, 422, 429, 500),
    200: {
        "description": "the range as JSON (RangeOut), or with `Accept: image/tiff` its GeoTIFF file (the bands of "
        '`"raster": "geotiff"`)',
        "content": {TIFF: {"schema": {"type": "string", "format": "binary"}}},
    },
}


@router.post(
    "/range",
    response_model=RangeOut,
    responses=_RANGE_RESPONSES,
    dependencies=[Depends(json_body), Depends(rate_limit("queries"))],
)
def battery_range(
    body: RangeRequest,
    request: Request,
    response: Response,
    store: StoreDep,
    graphs: GraphsDep,
    robots: RobotsDep,
    settings: SettingsDep,
    slots: QuerySlotsDep,
    settle_rate: SettleRateDep,
) -> dict | Response:
    """The cells reachable from ``start`` on ``battery`` (objective "energy", the default) or within
    ``max_duration_s`` (objective "time": a time isochrone), one way or out and back with ``round_trip``: the
    area, the farthest point, a GeoJSON FeatureCollection, and optionally a raster of the cost to reach. With
    ``Accept: image/tiff`` the answer is the range's GeoTIFF file instead (cost to reach, movement direction,
    reachable mask; the terrain's transform and CRS)."""
    tiff = wants_tiff(request.headers.get("accept"))
    response.headers["Vary"] = "Accept"
    terrain, record = resolve_terrain(store, body.terrain)
    raster_kind = "geotiff" if tiff else body.raster
    if raster_kind in ("array", "geotiff") and terrain.heights.size > settings.max_raster_cells:
        what = "'Accept: image/tiff'" if tiff else f"'raster': {raster_kind!r}"
        raise ApiError(
            422,
            "over_limit",
            f"{what} is limited to max_raster_cells = "
            f"{settings.max_raster_cells} cells, terrain {record.id!r} has {terrain.heights.size}; "
            "ask for 'png', or use 'hexcot range --raster OUT.tif'",
            field="raster",
        )
    rt = robots.table_for(body.robot)
    start = resolve_point(terrain, body.start, "start")
    surface, surface_out = resolve_surface(body.surface, terrain, record, rt.table)
    query = resolve_query(
        rt,
        surface,
        objective=body.objective,
        connectivity=body.connectivity,
        regen=body.regen,
        idle_power_w=body.idle_power_w,
    )
    battery = Battery(**body.battery.model_dump()) if body.battery is not None else None
    query, unc = resolve_uncertainty(body.uncertainty, query, battery)
    query, battery = adopt_efficiency(query, battery)  # a battery efficiency with idle_power_w alone
    per_range = 2 if body.round_trip else 1
    budget = RequestBudget(settings, settle_rate, per_range * (1 + (0 if unc is None else unc.samples)))
    mc = None
    with slots:
        graph = get_graph(graphs, record, terrain, query, edge_table_bytes=settings.edge_table_bytes)
        with planner_errors(budget):
            if unc is None:
                rng = graph.reach(
                    start,
                    battery,
                    max_duration_s=body.max_duration_s,
                    round_trip=body.round_trip,
                    max_settled=budget.cells,
                )
            else:
                from hexcot.planner.uncertainty import uncertain_range

                assert battery is not None  # RangeRequest: uncertainty goes with a battery
                with sampling_errors(body.uncertainty):
                    mc = uncertain_range(
                        terrain, start, battery, unc, query=query, round_trip=body.round_trip,
                        max_settled=budget.cells, graph=graph,
                    )  # fmt: skip
                rng = mc.nominal
            if tiff:
                from hexcot.planner.georaster import range_geotiff

                bands: tuple = ()
                if mc is not None:
                    bands = (("probability_reach", "1", mc.probability_reach),)
                    if mc.probability_return is not None:
                        bands += (("probability_return", "1", mc.probability_return),)
                data = range_geotiff(rng, terrain, bands)
            else:
                geojson = range_features(rng, terrain)
        if tiff:
            kind = "out-and-back" if body.round_trip else "one-way"
            return Response(
                content=data,
                media_type=TIFF,
                headers={
                    "Content-Disposition": f'attachment; filename="{record.id}-range-{body.objective}-{kind}.tif"',
                    "Vary": "Accept",
                },
            )
        raster = range_raster(rng, body.raster, terrain) if body.raster else None
    out = rng.to_dict() if mc is None else mc.to_dict(terrain)
    out.update(
        terrain=record.id,
        robot=rt.name,
        surface=surface_out,
        settled_cells=rng.settled,
        geojson=geojson,
        raster=raster,
    )
    return jsonable(out)
