"""Battery range: where the robot can go on a battery, one way or out and back (:func:`reachable`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import finite_or_none, jsonable

from . import _search
from .battery import J_PER_WH, Battery
from .costs import EdgeCost
from .errors import BudgetError, PlannerError, SearchLimitError
from .graph import MAX_SETTLED, GridGraph, prepare
from .neighbours import DEFAULT_CONNECTIVITY
from .terrain import Terrain


@dataclass(frozen=True)
class Range:
    """The reach of one battery from one start.

    ``energy_to_reach`` (H x W) is the least energy from the start to each cell [J] (inf: unreachable at any
    budget, or beyond the budget where the search stopped); ``energy_to_return`` (round trip only) the least
    energy from each cell back to the start. ``reachable`` is the mask of cells within the budget: one way,
    energy_to_reach <= budget; out and back, energy_to_reach + energy_to_return <= budget.
    """

    start: tuple[int, int]
    start_xy: tuple[float, float]
    battery: Battery
    round_trip: bool
    energy_to_reach: np.ndarray
    energy_to_return: np.ndarray | None
    reachable: np.ndarray
    cell_area_m2: float
    farthest: dict | None
    flat_range_m: float
    settled: int
    crs: str | None = None

    @property
    def budget_j(self) -> float:
        return self.battery.budget_j

    @property
    def area_m2(self) -> float:
        """Planimetric (map) area of the reachable cells. [m^2]"""
        return float(self.reachable.sum()) * self.cell_area_m2

    def to_dict(self, *, raster: bool = False) -> dict:
        out = {
            "start": {"row": self.start[0], "col": self.start[1], "x": self.start_xy[0], "y": self.start_xy[1]},
            "round_trip": self.round_trip,
            "battery": self.battery.to_dict(),
            "budget_j": self.budget_j,
            "budget_wh": self.budget_j / J_PER_WH,
            "area_m2": self.area_m2,
            "reachable_cells": int(self.reachable.sum()),
            "farthest": self.farthest,
            "flat_range_m": finite_or_none(self.flat_range_m),
            "note": "energies are mechanical energy at the legs (drivetrain efficiency "
            f"{self.battery.efficiency:g}); flat_range_m = budget / (COT(0) m g)",
        }
        if raster:
            e = self.energy_to_reach
            out["energy_to_reach_j"] = jsonable(e)
        return out


def reachable(
    terrain: Terrain,
    start,
    battery: Battery,
    *,
    round_trip: bool = False,
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    connectivity: int = DEFAULT_CONNECTIVITY,
    edge_cost: EdgeCost | None = None,
    regen: bool = False,
    table: CotTable | None = None,
    max_settled: int = MAX_SETTLED,
) -> Range:
    """Cells the robot can reach from ``start`` on ``battery``, one way or (``round_trip``) out and back.

    One search from the start gives the energy to reach every cell within the budget; out and back adds a search
    on the reversed graph (the energy from each cell back to the start, different from the way out on slopes).
    The farthest point is the reachable cell with the largest straight-line (map) distance from the start;
    ``flat_range_m`` is what the same budget buys on level ground on the start cell's surface,
    budget / (COT(0) m g), for comparison.

    A thin wrapper: ``prepare(terrain, ..., objective="energy").reach(start, battery, ...)``; the graph's
    settings are those of :func:`prepare`. Reuse a prepared graph with :meth:`GridGraph.reach`.
    """
    graph = prepare(
        terrain,
        robot=robot,
        surface=surface,
        objective="energy",
        connectivity=connectivity,
        edge_cost=edge_cost,
        regen=regen,
        table=table,
    )
    return graph.reach(start, battery, round_trip=round_trip, max_settled=max_settled)


def range_on(
    graph: GridGraph, start, battery: Battery, *, round_trip: bool = False, max_settled: int = MAX_SETTLED
) -> Range:
    """The battery range on a prepared energy graph: the body of :meth:`GridGraph.reach` (see :func:`reachable`)."""
    if not isinstance(battery, Battery):
        raise BudgetError(f"'battery' must be a planner.Battery: {battery!r}")
    if not isinstance(round_trip, bool):
        raise PlannerError(f"'round_trip' must be a bool: {round_trip!r}")
    g = graph
    if g.objective != "energy":
        raise PlannerError(f"a range needs a graph prepared with objective 'energy': {g.objective!r}")
    terrain = g.terrain
    s, src = g.node_of(start, "start")
    budget = battery.budget_j
    out = g.search(src, max_cost=budget, max_settled=max_settled)
    if out.status == _search.STATUS_LIMIT:
        raise SearchLimitError(
            f"the range search settled {out.settled} cells: over the per-query limit 'max_settled' = {max_settled}"
        )
    to_reach = out.cost
    back = None
    settled = out.settled
    if round_trip:
        rev = g.search(src, max_cost=budget, reverse=True, max_settled=max_settled)
        if rev.status == _search.STATUS_LIMIT:  # a partial way back would shrink the area without saying so
            raise SearchLimitError(
                f"the search for the way back settled {rev.settled} cells: over the "
                f"per-query limit 'max_settled' = {max_settled}"
            )
        back = rev.cost
        settled += rev.settled
        mask = (to_reach + back) <= budget
    else:
        mask = to_reach <= budget
    sx, sy = (float(v) for v in terrain.xy_of(s.row, s.col))
    far = None
    rows, cols = np.nonzero(mask)
    if rows.size:
        xs, ys = terrain.xy_of(rows, cols)
        dist = np.hypot(xs - sx, ys - sy)
        i = int(np.argmax(dist))
        far = {
            "row": int(rows[i]),
            "col": int(cols[i]),
            "x": float(xs[i]),
            "y": float(ys[i]),
            "distance_m": float(dist[i]),
            "energy_j": float(to_reach[rows[i], cols[i]]),
        }
    flat = g.flat_cost_per_metre(int(g.classes[s.row, s.col]))  # on the start cell's surface
    flat_range = budget / flat if flat > 0 and math.isfinite(flat) else math.inf
    return Range(
        start=(s.row, s.col),
        start_xy=(sx, sy),
        battery=battery,
        round_trip=round_trip,
        energy_to_reach=to_reach,
        energy_to_return=back,
        reachable=mask,
        cell_area_m2=terrain.dx * terrain.dy,
        farthest=far,
        flat_range_m=float(flat_range),
        settled=settled,
        crs=getattr(terrain, "crs", None),
    )
