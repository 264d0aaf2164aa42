"""``POST /mission``: a thin wrapper of :func:`hexcot.planner.mission.plan_mission` on a cached prepared graph,
with the legs as GeoJSON (:func:`hexcot.planner.mission.mission_features`)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends

from hexcot.costmodel.util import jsonable
from hexcot.planner import Battery, PlannerError, SearchLimitError
from hexcot.planner.battery import adopt_efficiency
from hexcot.planner.mission import EXACT_MAX, MissionError, mission_features, plan_mission

from ..access import rate_limit
from ..budget import RequestBudget
from ..deps import GraphsDep, QuerySlotsDep, RobotsDep, SettingsDep, SettleRateDep, StoreDep
from ..errors import ApiError, from_planner, responses
from ..graphs import get_graph
from ..protocol import json_body
from ..resolve import (
    resolve_point,
    resolve_query,
    resolve_surface,
    resolve_terrain,
    resolve_uncertainty,
    sampling_errors,
)
from ..schemas import SERVICE_MAX_WAYPOINTS, MissionOut, MissionRequest

router = APIRouter(tags=["plan"])


def _waypoint(terrain, point, i: int):
    """:func:`resolve_point` for ``waypoints[i]``; an impassable one is ``no_route`` with the reason the planner
    gives (``waypoint_impassable``), not one built from the field's name."""
    try:
        return resolve_point(terrain, point, f"waypoints[{i}]")
    except ApiError as exc:
        if exc.code == "no_route":
            exc.reason = "waypoint_impassable"
        raise


MISSION_DESCRIPTION = (
    "Visit ``waypoints`` from ``start``: the directed cost of every leg (one search per point), the order of least "
    f'total energy (or time) with ``order`` "best" (exact up to {EXACT_MAX} waypoints), back to the start or to '
    "``end``, and with a ``battery`` the waypoints it can cover (the most, or the highest total ``priorities``), "
    "the battery left at each waypoint and each leg's point of no return. At most "
    f"{SERVICE_MAX_WAYPOINTS} waypoints; the request's searches (one per point, one more with a battery) share "
    "its time budget."
)


@router.post(
    "/mission",
    description=MISSION_DESCRIPTION,
    response_model=MissionOut,
    responses=responses(401, 403, 404, 409, 410, 413, 415, 422, 429, 500),
    dependencies=[Depends(json_body), Depends(rate_limit("queries"))],
)
def mission(
    body: MissionRequest,
    store: StoreDep,
    graphs: GraphsDep,
    robots: RobotsDep,
    settings: SettingsDep,
    slots: QuerySlotsDep,
    settle_rate: SettleRateDep,
) -> dict:
    """``POST /mission``: :data:`MISSION_DESCRIPTION` (the endpoint's description in the OpenAPI schema)."""
    terrain, record = resolve_terrain(store, body.terrain)
    rt = robots.table_for(body.robot)
    start = resolve_point(terrain, body.start, "start")
    waypoints = [_waypoint(terrain, p, i) for i, p in enumerate(body.waypoints)]
    end = resolve_point(terrain, body.end, "end") if body.end is not None else None
    surface, surface_out = resolve_surface(body.surface, terrain, record, rt.table)
    query = resolve_query(
        rt,
        surface,
        objective=body.objective,
        connectivity=body.connectivity,
        regen=body.regen,
        idle_power_w=body.idle_power_w,
    )
    battery = Battery(**body.battery.model_dump()) if body.battery else None
    query, unc = resolve_uncertainty(body.uncertainty, query, battery)
    query, battery = adopt_efficiency(query, battery)  # a battery efficiency with idle_power_w alone
    searches = 1 + len(waypoints) + (1 if battery is not None else 0)
    budget = RequestBudget(settings, settle_rate, searches)
    mc = None
    with slots:
        graph = get_graph(graphs, record, terrain, query, edge_table_bytes=settings.edge_table_bytes)
        try:
            plan: dict[str, Any] = {
                "return_to_start": body.return_to_start,
                "end": end,
                "order": body.order,
                "priorities": body.priorities,
                "max_settled": budget.cells,
                "workers": 1,  # one request, one search slot: the service shares the CPUs among requests
            }
            if unc is None:
                result = plan_mission(graph, start, waypoints, battery=battery, **plan)
            else:
                from hexcot.planner.uncertainty import uncertain_mission

                # The samples price the planned tour's paths (no searches): each costs one sampled graph's pricing.
                with sampling_errors(body.uncertainty):
                    mc = uncertain_mission(terrain, start, waypoints, unc, query=query, battery=battery, graph=graph,
                                           confidence=body.confidence, **plan)  # fmt: skip
                result = mc.nominal
            geojson = mission_features(result, terrain)
        except SearchLimitError as exc:
            raise budget.error(exc) from None
        except MissionError as exc:
            field = f"waypoints[{exc.index}]" if exc.index is not None else None
            if exc.reason is not None:  # like an impassable or unreachable goal of /route
                raise ApiError(422, "no_route", str(exc), reason=exc.reason, field=field) from None
            raise ApiError(422, "invalid_input", str(exc), field=field) from None
        except PlannerError as exc:
            raise from_planner(exc) from None
    out = result.to_dict(profile=body.profile) if mc is None else mc.to_dict(profile=body.profile)
    out.update(terrain=record.id, robot=rt.name, surface=surface_out, geojson=geojson)
    return jsonable(out)
