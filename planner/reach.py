"""Range: where the robot can go on a battery (least energy) or within a time (least time, an isochrone), one way
or out and back (:func:`reachable`)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import finite_or_none, jsonable

from .battery import J_PER_WH, Battery
from .costs import EdgeCost
from .errors import BudgetError, PlannerError
from .graph import MAX_SETTLED, GridGraph, prepare
from .query import Query
from .records import Record, quantity
from .route import EnergySplit, check_battery
from .terrain import Point, Terrain

OBJECTIVES = ("energy", "battery", "time")
"""What a range minimises: energy on a battery (default; the battery's energy with an electrical model, whether
asked as "energy" or "battery"), or time within ``max_duration_s``."""


@dataclass(frozen=True)
class Farthest(Record):
    """The reachable cell farthest from the start in a straight line (on the map), and what it costs to get there."""

    row: int = quantity("grid row")
    col: int = quantity("grid column")
    x: float = quantity("map x [m]")
    y: float = quantity("map y [m]")
    distance_m: float = quantity("straight-line map distance from the start [m]")
    energy_j: float = quantity(
        "the legs' work to get there [J]: along the least-battery path (a time range: along the fastest path)"
    )
    duration_s: float = quantity("time to get there [s]: along the least-energy path (a time range: the least time)")
    battery_j: float = quantity("what the battery pays to get there [J] (energy_j without an electrical model)")
    energy_split: EnergySplit = quantity("battery_j split: legs, motor losses, electronics [J]")


@dataclass(frozen=True)
class RangeStart(Record):
    """The start of a range: its cell and the cell centre's map coordinates."""

    row: int = quantity("grid row")
    col: int = quantity("grid column")
    x: float = quantity("map x of the cell centre [m]")
    y: float = quantity("map y of the cell centre [m]")


@dataclass(frozen=True)
class RangeSummary(Record):
    """A range as JSON (:meth:`Range.to_dict`), without its rasters."""

    start: RangeStart = quantity("the start cell")
    objective: Literal["energy", "battery", "time"] = quantity(
        "what the range minimises: energy (a battery: the legs' work), battery (with an electrical model) or time"
    )
    round_trip: bool = quantity("out and back to the start on the one budget")
    battery: Battery | None = quantity("the battery of an energy range; null for a time range")
    budget_j: float | None = quantity("an energy range's budget [J]; null for a time range")
    budget_wh: float | None = quantity("the same [Wh]")
    max_duration_s: float | None = quantity("a time range's budget [s]; null for an energy range")
    area_m2: float = quantity("planimetric (map) area of the reachable cells [m^2]")
    reachable_cells: int = quantity("cells within the budget")
    farthest: Farthest | None = quantity(
        "the reachable cell farthest from the start in a straight line; null when none is"
    )
    flat_range_m: float | None = quantity(
        "what the budget buys on level ground on the start's surface [m]: budget / (COT(0) m g), with an "
        "electrical model budget / (COT(0) m g / eta + copper + P_idle / v), or max_duration_s x the level-ground "
        "speed; null when unbounded"
    )
    note: str = quantity("what the energies and flat_range_m are")
    electrical: dict | None = quantity(
        "the electrical model the costs and the budget are in (null: none, the legs' mechanical work)"
    )


@dataclass(frozen=True)
class Range:
    """The reach of one battery (``objective`` "energy") or one duration ("time") from one start.

    ``energy_to_reach`` (H x W) is the least energy from the start to each cell [J] (inf: unreachable at any
    budget, or beyond the budget where the search stopped); ``energy_to_return`` (round trip only) the least
    energy from each cell back to the start. With objective "time", ``duration_to_reach`` /
    ``duration_to_return`` are the least times [s] and ``energy_to_reach`` / ``energy_to_return`` the energy
    spent along those fastest paths (inf off the mask). ``reachable`` is the mask of cells within the budget:
    one way, cost to reach <= budget; out and back, cost to reach + cost to return <= budget.
    ``move_into`` (H x W, int8) is the move of the best way out into each cell (an index into ``move_offsets``,
    -1 for none: the start, and cells not reached); :meth:`movement_direction_deg` turns it into directions.
    """

    start: tuple[int, int]
    start_xy: tuple[float, float]
    battery: Battery | None
    round_trip: bool
    energy_to_reach: np.ndarray
    energy_to_return: np.ndarray | None
    reachable: np.ndarray
    cell_area_m2: float
    farthest: Farthest | None
    flat_range_m: float
    settled: int
    crs: str | None = None
    objective: str = "energy"
    max_duration_s: float | None = None
    duration_to_reach: np.ndarray | None = None
    duration_to_return: np.ndarray | None = None
    move_into: np.ndarray | None = None
    move_offsets: np.ndarray | None = None
    cell_size: tuple[float, float] | None = None  # (dx, dy) [m], for the move directions
    electrical: ElectricalModel | None = None  # energies are the battery's (None: the legs' work)

    def __repr__(self) -> str:
        way = "out and back" if self.round_trip else "one way"
        budget = f"{self.max_duration_s:g} s" if self.objective == "time" else f"{self.budget_j:.4g} J"
        return (
            f"<Range {way} from cell {tuple(self.start)}, {self.objective} budget {budget}: "
            f"{int(self.reachable.sum())} of {self.reachable.size} cells, {self.area_m2:.4g} m^2>"
        )

    @property
    def budget_j(self) -> float | None:
        """The battery's budget [J] (None for a time range)."""
        return self.battery.budget_j if self.battery is not None else None

    @property
    def budget(self) -> float:
        """The budget in the objective's unit: J (energy) or s (time)."""
        if self.objective == "time":
            assert self.max_duration_s is not None
            return self.max_duration_s
        assert self.battery is not None
        return self.battery.budget_j

    @property
    def cost_to_reach(self) -> np.ndarray:
        """The least cost to reach each cell in the objective's unit (J, or s for a time range)."""
        if self.objective == "time":
            assert self.duration_to_reach is not None
            return self.duration_to_reach
        return self.energy_to_reach

    @property
    def cost_to_return(self) -> np.ndarray | None:
        """The least cost back to the start from each cell (round trip only), in the objective's unit."""
        return self.duration_to_return if self.objective == "time" else self.energy_to_return

    @property
    def area_m2(self) -> float:
        """Planimetric (map) area of the reachable cells. [m^2]"""
        return float(self.reachable.sum()) * self.cell_area_m2

    def movement_direction_deg(self) -> np.ndarray:
        """Per cell, the direction of the move into it on the best way out from the start [deg], counter-clockwise
        from east in [0, 360) (90 north), as GRASS r.walk's ``outdir`` (which rounds knight moves to 22.5-degree
        steps; these are the moves' own angles on the map, e.g. atan2(1, 2) = 26.57 deg on square cells): the
        direction of travel from the cell it came from. NaN where there is none (the start, cells not reached)."""
        out = np.full(self.reachable.shape, np.nan)
        if self.move_into is None or self.move_offsets is None or self.cell_size is None:
            return out
        dx, dy = self.cell_size
        offs = np.asarray(self.move_offsets, dtype=float)
        angles = np.degrees(np.arctan2(-offs[:, 0] * dy, offs[:, 1] * dx)) % 360.0  # row down is south
        k = self.move_into
        has = k >= 0
        out[has] = angles[k[has]]
        return out

    def summary(self) -> RangeSummary:
        """The range as reported (without its rasters)."""
        time = self.objective == "time"
        budget_j = self.budget_j
        if time:
            note = (
                "durations [s] at the robot's speed on the plane under each move; energies [J] are mechanical energy "
                "at the legs spent along the fastest paths; flat_range_m = max_duration_s x the level-ground speed"
            )
        elif self.electrical is not None:
            note = (
                f"costs and the budget are the battery's energy ({self.electrical.describe()}); flat_range_m = "
                "budget / (battery energy per metre on level ground)"
            )
        else:
            assert self.battery is not None
            note = (
                "energies are mechanical energy at the legs (drivetrain efficiency "
                f"{self.battery.efficiency:g}); flat_range_m = budget / (COT(0) m g); no electrical model: "
                "battery_j = energy_j"
            )
        return RangeSummary(
            start=RangeStart(row=int(self.start[0]), col=int(self.start[1]), x=self.start_xy[0], y=self.start_xy[1]),
            objective=self.objective,  # type: ignore[arg-type]  # "energy" or "time" (range_on)
            round_trip=self.round_trip,
            battery=self.battery,
            budget_j=budget_j,
            budget_wh=budget_j / J_PER_WH if budget_j is not None else None,
            max_duration_s=self.max_duration_s,
            area_m2=self.area_m2,
            reachable_cells=int(self.reachable.sum()),
            farthest=self.farthest,
            flat_range_m=finite_or_none(self.flat_range_m),
            note=note,
            electrical=None if self.electrical is None else self.electrical.to_dict(),
        )

    def to_dict(self, *, raster: bool = False) -> dict:
        """JSON-able: :meth:`summary`, and (``raster``) the cost to reach each cell as nested lists."""
        out = self.summary().to_dict()
        time = self.objective == "time"
        if raster:
            out["energy_to_reach_j"] = jsonable(self.energy_to_reach)
            if time:
                out["duration_to_reach_s"] = jsonable(self.duration_to_reach)
        return out


def reachable(
    terrain: Terrain | str | os.PathLike,
    start: Point,
    battery: Battery | None = None,
    *,
    query: Query | None = None,
    objective: str | None = None,
    max_duration_s: float | None = None,
    round_trip: bool = False,
    robot: RobotParams | CotTable | str | None = None,
    surface: Surface | str | None = None,
    connectivity: int | None = None,
    edge_cost: EdgeCost | None = None,
    regen: bool | None = None,
    table: CotTable | None = None,
    electrical: ElectricalModel | None = None,
    idle_power_w: float | None = None,
    max_settled: int = MAX_SETTLED,
) -> Range:
    """Cells the robot can reach from ``start`` on ``battery`` (``objective`` "energy", the default) or within
    ``max_duration_s`` seconds (``objective`` "time": an isochrone, "where can it get in 10 minutes"), one way or
    (``round_trip``) out and back.

    One search from the start gives the least cost (energy [J] or time [s]) to reach every cell within the
    budget; out and back adds a search on the reversed graph (the cost from each cell back to the start,
    different from the way out on slopes). A time range also reports the energy spent along its fastest paths.
    The farthest point is the reachable cell with the largest straight-line (map) distance from the start;
    ``flat_range_m`` is what the same budget buys on level ground on the start cell's surface, budget / (COT(0)
    m g) or max_duration_s x the level-ground speed, for comparison.

    A thin wrapper: ``prepare(terrain, ..., objective=objective).reach(start, battery, max_duration_s=...)``; the
    graph's settings are a :class:`Query` (``query``) or its keywords, as for :func:`prepare` (the objective:
    the query's, else "energy"). Reuse a prepared graph with :meth:`GridGraph.reach`.

    Raises
    ------
    BudgetError when the budget does not fit the objective: "energy" needs ``battery`` (a :class:`Battery`) and
    no ``max_duration_s``; "time" needs ``max_duration_s`` (finite, > 0 [s]) and no ``battery``.
    """
    if objective is None:
        objective = "energy" if query is None else query.objective
    elif query is not None:
        query = query.for_objective(objective)
    _check_budget(objective, battery, max_duration_s)
    graph = prepare(
        terrain,
        query,
        robot=robot,
        surface=surface,
        objective=None if query is not None else objective,
        connectivity=connectivity,
        edge_cost=edge_cost,
        regen=regen,
        table=table,
        electrical=electrical,
        idle_power_w=idle_power_w,
    )
    return graph.reach(start, battery, max_duration_s=max_duration_s, round_trip=round_trip, max_settled=max_settled)


def _check_budget(objective, battery, max_duration_s) -> str:
    """The range's objective, checked against the budget given (one of a battery or a duration)."""
    if objective not in OBJECTIVES:
        raise PlannerError(f"a range's 'objective' must be one of {list(OBJECTIVES)}: {objective!r}")
    if objective in ("energy", "battery"):
        if max_duration_s is not None:
            raise BudgetError(
                f"'max_duration_s' goes with objective 'time' (a time range): {max_duration_s!r}; "
                "an energy range takes a 'battery'"
            )
        if not isinstance(battery, Battery):
            raise BudgetError(f"'battery' must be a planner.Battery for an energy range: {battery!r}")
        return objective
    if battery is not None:
        raise BudgetError(
            "a time range takes 'max_duration_s', not 'battery' (its cells are those reached in time, whatever the "
            "energy; the energy spent along the fastest paths is reported)"
        )
    if (
        isinstance(max_duration_s, bool)
        or not isinstance(max_duration_s, (int, float))
        or not (math.isfinite(max_duration_s) and max_duration_s > 0)
    ):
        raise BudgetError(f"'max_duration_s' must be a finite number > 0 [s]: {max_duration_s!r}")
    return objective


def range_on(
    graph: GridGraph,
    start,
    battery: Battery | None = None,
    *,
    max_duration_s: float | None = None,
    round_trip: bool = False,
    max_settled: int = MAX_SETTLED,
) -> Range:
    """The range on a prepared graph: the body of :meth:`GridGraph.reach` (see :func:`reachable`). The objective
    follows the budget: energy for ``battery``, time for ``max_duration_s``; the graph is searched for it
    (:meth:`GridGraph.for_objective`, itself when its objective is that already)."""
    objective = "time" if max_duration_s is not None and battery is None else graph.budget_objective
    _check_budget(objective, battery, max_duration_s)
    if not isinstance(round_trip, bool):
        raise PlannerError(f"'round_trip' must be a bool: {round_trip!r}")
    if battery is not None:
        check_battery(graph, battery)
    g = graph.for_objective(objective)
    paid = graph.budget_objective  # what the battery pays: "battery" with an electrical model
    terrain = g.terrain
    s, src = g.node_of(start, "start")
    if battery is not None:
        budget = battery.budget_j
        duration = None
    else:
        assert max_duration_s is not None  # _check_budget
        budget = duration = float(max_duration_s)
    over = "the range search settled {settled} cells: over the per-query limit 'max_settled' = {max_settled}"
    out = g.search(src, max_cost=budget, max_settled=max_settled, over_limit=over)
    to_reach = out.cost
    back = None
    rev = None
    settled = out.settled
    if round_trip:
        # never partial: a partial way back would shrink the area without saying so
        over = (
            "the search for the way back settled {settled} cells: over the per-query limit "
            "'max_settled' = {max_settled}"
        )
        rev = g.search(src, max_cost=budget, reverse=True, max_settled=max_settled, over_limit=over)
        back = rev.cost
        settled += rev.settled
        mask = (to_reach + back) <= budget
    else:
        mask = to_reach <= budget
    energy_to_reach, energy_back = to_reach, back
    duration_to_reach = duration_back = None
    if objective == "time":  # the energy spent along the fastest paths (within the budget: exact there)
        duration_to_reach, duration_back = to_reach, back
        energy_to_reach = g.along_tree(out, to_reach <= budget, paid)
        energy_back = g.along_tree(rev, back <= budget, paid) if rev is not None and back is not None else None
    sx, sy = (float(v) for v in terrain.xy_of(s.row, s.col))
    far = None
    rows, cols = np.nonzero(mask)
    if rows.size:
        xs, ys = terrain.xy_of(rows, cols)
        dist = np.hypot(xs - sx, ys - sy)
        i = int(np.argmax(dist))
        r, c = int(rows[i]), int(cols[i])
        one = np.zeros(g.shape, dtype=bool)
        one[r, c] = True
        if duration_to_reach is not None:
            far_s = float(duration_to_reach[r, c])
        else:  # the time along the least-energy path there, on its tree (the one cell's branch)
            far_s = float(g.along_tree(out, one, "time")[r, c])
        far_b = float(energy_to_reach[r, c])
        far_e = far_b if paid == "energy" else float(g.along_tree(out, one, "energy")[r, c])
        far = Farthest(
            row=r,
            col=c,
            x=float(xs[i]),
            y=float(ys[i]),
            distance_m=float(dist[i]),
            energy_j=far_e,
            duration_s=far_s,
            battery_j=far_b,
            energy_split=EnergySplit.of(far_e, far_b, far_s, graph.electrical),
        )
    flat = g.flat_cost_per_metre(int(g.classes[s.row, s.col]), objective)  # on the start cell's surface
    flat_range = budget / flat if flat > 0 and math.isfinite(flat) else math.inf
    return Range(
        start=(s.row, s.col),
        start_xy=(sx, sy),
        battery=battery,
        round_trip=round_trip,
        energy_to_reach=energy_to_reach,
        energy_to_return=energy_back,
        reachable=mask,
        cell_area_m2=terrain.dx * terrain.dy,
        farthest=far,
        flat_range_m=float(flat_range),
        settled=settled,
        crs=getattr(terrain, "crs", None),
        objective=objective,
        max_duration_s=duration,
        duration_to_reach=duration_to_reach,
        duration_to_return=duration_back,
        move_into=out.pred,
        move_offsets=g.nbr.offsets,
        cell_size=(float(terrain.dx), float(terrain.dy)),
        electrical=graph.electrical,
    )
