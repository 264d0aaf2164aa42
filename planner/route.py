"""Minimum-energy (or minimum-time) routes: :class:`Route`, the search on a prepared graph (:func:`route_on`,
behind :meth:`GridGraph.route`) and the one-call wrapper :func:`plan_route`."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import jsonable

from . import _compiled
from .battery import J_PER_WH, Battery
from .costs import EdgeCost, TableEdgeCost
from .errors import BudgetError, NoRouteError, PlannerError
from .graph import MAX_SETTLED, GridGraph, cross_grades, prepare
from .query import Query
from .records import Record, json_keys, quantity
from .terrain import Point, Terrain

MECHANICAL_NOTE = (
    "energies are mechanical energy at the legs (drivetrain efficiency {eff:g}; the paper's figures assume 1.0)"
)
ELECTRICAL_NOTE = (
    "energy_j is the legs' mechanical work; battery_j is what the battery pays ({chain}), split in energy_split"
)


def energy_note(electrical, efficiency: float = 1.0) -> str:
    """What a result's energies are: the legs' work (no electrical model: the paper's), or the battery's."""
    if electrical is None:
        return MECHANICAL_NOTE.format(eff=efficiency) + "; no electrical model: battery_j = energy_j"
    return ELECTRICAL_NOTE.format(chain=electrical.describe())


@dataclass(frozen=True)
class EnergySplit(Record):
    """Where the battery's energy goes: the legs' work, the drivetrain's losses, the electronics."""

    legs_j: float = quantity("mechanical work of the legs [J] (net of braking with regeneration)")
    motor_losses_j: float = quantity("drivetrain losses: copper and gearbox, less what regeneration returns [J]")
    electronics_j: float = quantity("idle power x time [J]")

    @classmethod
    def of(cls, legs_j: float, battery_j: float, duration_s: float, electrical) -> EnergySplit:
        """The split of ``battery_j`` [J]: electronics P_idle x ``duration_s``, the motors the rest beyond the
        legs' ``legs_j`` (all of it the legs' without an electrical model)."""
        if electrical is None:
            return cls(legs_j=float(legs_j), motor_losses_j=0.0, electronics_j=0.0)
        idle = electrical.idle_power_w * duration_s if electrical.idle_power_w > 0 else 0.0
        motor = battery_j - legs_j - idle
        if abs(motor) <= 1e-12 * abs(battery_j):  # rounding of a lossless drivetrain, not a loss
            motor = 0.0
        return cls(legs_j=float(legs_j), motor_losses_j=float(motor), electronics_j=float(idle))


@dataclass(frozen=True)
class Vertex(Record):
    """One vertex of a route, as the battery report names it."""

    index: int = quantity("the vertex's position along the route, from 0")
    x: float = quantity("map x [m]")
    y: float = quantity("map y [m]")
    row: int = quantity("grid row")
    col: int = quantity("grid column")
    distance_m: float = quantity("along the surface from the start [m]")


@dataclass(frozen=True)
class BatteryReport(Record):
    """A route's battery use as reported (:meth:`BatteryUse.report`): the battery, then what the route does to it."""

    battery: Battery = quantity("the battery", flatten=True)
    used_j: float = quantity("battery energy the route uses [J] (battery_j)")
    used_wh: float = quantity("the same [Wh]")
    used_fraction: float = quantity("used_j / budget_j [-]")
    remaining_j: float = quantity("what is left at the goal [J] (< 0: it runs out)")
    remaining_wh: float = quantity("the same [Wh]")
    runs_out: bool = quantity("whether the budget is spent before the goal")
    runs_out_at: Vertex | None = quantity("the first vertex the budget does not reach")
    point_of_no_return: Vertex | None = quantity(
        "the last vertex from which the start can still be reached on what is left"
    )


@dataclass(frozen=True)
class BatteryUse:
    """What a route does to a battery: energies in J; indices are route vertices."""

    battery: Battery
    used_j: float
    used_fraction: float
    remaining_j: float
    runs_out: bool
    runs_out_at: int | None  # first vertex the robot cannot reach on the budget
    point_of_no_return: int | None  # last vertex from which the robot can still get back to the start

    def report(self, route: Route) -> BatteryReport:
        """The use as reported, its vertices resolved on ``route``."""

        def at(i: int | None) -> Vertex | None:
            if i is None:
                return None
            return Vertex(
                index=int(i),
                x=float(route.xy[i, 0]),
                y=float(route.xy[i, 1]),
                row=int(route.cells[i, 0]),
                col=int(route.cells[i, 1]),
                distance_m=float(route.cum_distance_m[i]),
            )

        return BatteryReport(
            battery=self.battery,
            used_j=self.used_j,
            used_wh=self.used_j / J_PER_WH,
            used_fraction=self.used_fraction,
            remaining_j=self.remaining_j,
            remaining_wh=self.remaining_j / J_PER_WH,
            runs_out=self.runs_out,
            runs_out_at=at(self.runs_out_at),
            point_of_no_return=at(self.point_of_no_return),
        )

    def to_dict(self, route: Route) -> dict:
        """The use as JSON (:meth:`report` on ``route``, then :meth:`BatteryReport.to_dict`)."""
        return self.report(route).to_dict()


@dataclass(frozen=True)
class RouteTotals(Record):
    """A route's totals: the one list of them (:meth:`Route.totals`; each is a :class:`Route` property)."""

    energy_j: float = quantity("mechanical energy at the legs [J]")
    energy_wh: float = quantity("the same [Wh]")
    battery_j: float = quantity("what the battery pays [J]: the electrical model's chain (energy_j without one)")
    energy_split: EnergySplit = quantity("battery_j split: legs, motor losses, electronics [J]")
    distance_m: float = quantity("along the surface [m]")
    duration_s: float = quantity("time walking [s]")
    mean_cot: float = quantity("energy / (m g distance) [-]; null for a zero-length route", finite=False)
    climb_m: float = quantity("height gained [m]")
    descent_m: float = quantity("height lost [m]")
    max_slope_rad: float = quantity("steepest segment, uphill or downhill [rad]")
    max_incline_rad: float = quantity("the steepest ground the route stands on [rad]")
    max_cross_slope_rad: float = quantity("the largest roll along the route [rad]")
    max_climb_slope_rad: float = quantity("steepest climbing segment [rad]")
    mean_climb_slope_rad: float = quantity("atan(height gained / horizontal run of the climbing segments) [rad]")
    energy_climbing_j: float = quantity("energy of the climbing segments [J]")
    energy_level_descending_j: float = quantity("energy of the level and descending segments [J]")


@dataclass(frozen=True)
class RouteProfile(Record):
    """A route's profile: per vertex (N), then per segment (N - 1)."""

    row: list[int] = quantity("grid row per vertex")
    col: list[int] = quantity("grid column per vertex")
    x_m: list[float] = quantity("map x per vertex [m]", finite=False)
    y_m: list[float] = quantity("map y per vertex [m]", finite=False)
    z_m: list[float] = quantity("height per vertex [m]", finite=False)
    distance_m: list[float] = quantity("cumulative, along the surface [m]", finite=False)
    energy_j: list[float] = quantity("cumulative [J]", finite=False)
    battery_j: list[float] = quantity("cumulative battery energy [J]", finite=False)
    duration_s: list[float] = quantity("cumulative [s]", finite=False)
    segment_slope_rad: list[float] = quantity("along-path slope of each segment [rad]", finite=False)
    segment_cot: list[float] = quantity("cost of transport of each segment [-]", finite=False)
    segment_coc: list[float] = quantity("climbing segments only, else null", finite=False)
    segment_incline_rad: list[float] = quantity("inclination of the plane under each segment [rad]", finite=False)
    segment_course_rad: list[float] = quantity(
        "course on that plane from the uphill fall line [rad]; > 0 when the ground rises to the right", finite=False
    )
    segment_cross_slope_rad: list[float] = quantity("the roll under each segment [rad]", finite=False)
    segment_crab_rad: list[float] = quantity("heading offset that holds the course [rad]", finite=False)


@dataclass(frozen=True)
class RouteSummary(Record):
    """A route as JSON (:meth:`Route.to_dict`): its totals, settings, note, battery use and (asked) profile."""

    totals: RouteTotals = quantity("the totals", flatten=True)
    objective: str = quantity("what the route minimises: energy, time or mix")
    connectivity: int = quantity("neighbours per cell: 4, 8, 16 or 32")
    vertices: int = quantity("vertices of the route")
    note: str = quantity("what the energies are")
    electrical: dict | None = quantity(
        "the electrical model battery_j comes from (idle_power_w, efficiency or motor); null: none, battery_j is "
        "the legs' mechanical work"
    )
    battery: BatteryReport | None = quantity("the battery use (null without a battery)")
    profile: RouteProfile | None = quantity(
        'per vertex and per segment (left out of Route.to_dict(profile=False); null with "profile": false)',
        omit_none=True,
    )


@dataclass(frozen=True)
class Route:
    """A route over a terrain, vertex by vertex, with its totals. SI units; JSON via :meth:`to_dict`.

    Per vertex (N): ``cells`` (row, col), ``xy`` map coordinates [m], ``z`` heights [m], cumulative
    ``cum_distance_m`` (along the surface), ``cum_energy_j``, ``cum_duration_s``. Per segment (N - 1):
    ``seg_slope_rad``, ``seg_cot``, ``seg_coc`` (climbing segments only, NaN elsewhere), ``seg_energy_j``,
    ``seg_duration_s``, ``seg_distance_m``; the plane under each segment: ``seg_incline_rad`` (its inclination),
    ``seg_course_rad`` (the course on it from the uphill fall line, > 0 when the ground rises to the right),
    ``seg_cross_slope_rad`` (the roll, atan(tan(incline) sin(course))) and ``seg_crab_rad`` (the heading offset
    that holds the course; NaN for a custom edge cost).
    """

    cells: np.ndarray
    xy: np.ndarray
    z: np.ndarray
    cum_distance_m: np.ndarray
    cum_energy_j: np.ndarray
    cum_duration_s: np.ndarray
    seg_slope_rad: np.ndarray
    seg_cot: np.ndarray
    seg_coc: np.ndarray
    seg_energy_j: np.ndarray
    seg_duration_s: np.ndarray
    seg_distance_m: np.ndarray
    objective: str
    connectivity: int
    mass_kg: float
    efficiency: float = 1.0
    battery: BatteryUse | None = None
    crs: str | None = None
    settled: int = 0
    meta: dict = field(default_factory=dict)
    seg_incline_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seg_course_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seg_cross_slope_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seg_crab_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seg_battery_j: np.ndarray | None = None  # None: the legs' work (no electrical model)
    electrical: ElectricalModel | None = None

    def __repr__(self) -> str:
        a, b = self.cells[0], self.cells[-1]
        return (
            f"<Route {self.objective} from cell ({a[0]}, {a[1]}) to ({b[0]}, {b[1]}): {self.energy_j:.4g} J, "
            f"{self.distance_m:.4g} m, {self.duration_s:.4g} s, {len(self.cells)} vertices>"
        )

    # -- totals -------------------------------------------------------------------------------------------------
    @property
    def energy_j(self) -> float:
        """Mechanical energy at the legs over the whole route. [J]"""
        return float(self.cum_energy_j[-1])

    @property
    def energy_wh(self) -> float:
        """The same as :attr:`energy_j`. [Wh]"""
        return self.energy_j / J_PER_WH

    @property
    def cum_battery_j(self) -> np.ndarray:
        """Cumulative battery energy per vertex [J] (the legs' work without an electrical model)."""
        if self.seg_battery_j is None:
            return self.cum_energy_j
        return np.concatenate([[0.0], np.cumsum(self.seg_battery_j)])

    @property
    def battery_j(self) -> float:
        """What the battery pays over the whole route [J]: the electrical model's chain (energy_j without one)."""
        return float(self.cum_battery_j[-1])

    @property
    def energy_split(self) -> EnergySplit:
        """:attr:`battery_j` split into the legs' work, the motors' losses and the electronics [J]."""
        return EnergySplit.of(self.energy_j, self.battery_j, self.duration_s, self.electrical)

    @property
    def distance_m(self) -> float:
        """Distance along the surface over the whole route. [m]"""
        return float(self.cum_distance_m[-1])

    @property
    def duration_s(self) -> float:
        """Time walking over the whole route. [s]"""
        return float(self.cum_duration_s[-1])

    @property
    def mean_cot(self) -> float:
        """Energy over m g times the distance travelled. [-]"""
        return self.energy_j / (self.mass_kg * G * self.distance_m) if self.distance_m > 0 else math.nan

    @property
    def climb_m(self) -> float:
        """Height gained: the sum of the segments' rises. [m]"""
        dz = np.diff(self.z)
        return float(dz[dz > 0].sum())

    @property
    def descent_m(self) -> float:
        """Height lost: the sum of the segments' drops (>= 0). [m]"""
        dz = np.diff(self.z)
        return float(-dz[dz < 0].sum()) + 0.0  # no -0.0

    @property
    def max_slope_rad(self) -> float:
        """Steepest segment, uphill or downhill (absolute inclination). [rad]"""
        return float(np.abs(self.seg_slope_rad).max()) if self.seg_slope_rad.size else 0.0

    @property
    def max_incline_rad(self) -> float:
        """The steepest ground the route stands on: the largest inclination of the planes under its segments."""
        return float(self.seg_incline_rad.max()) if self.seg_incline_rad.size else 0.0

    @property
    def max_cross_slope_rad(self) -> float:
        """The largest roll along the route (|cross-slope|)."""
        return float(np.abs(self.seg_cross_slope_rad).max()) if self.seg_cross_slope_rad.size else 0.0

    @property
    def max_climb_slope_rad(self) -> float:
        """Steepest climbing segment's along-path slope; 0 when nothing climbs. [rad]"""
        return float(max(self.seg_slope_rad.max(), 0.0)) if self.seg_slope_rad.size else 0.0

    @property
    def energy_climbing_j(self) -> float:
        """Energy of the climbing segments (along-path slope > 0). [J]"""
        return float(self.seg_energy_j[self.seg_slope_rad > 0].sum())

    @property
    def energy_level_descending_j(self) -> float:
        """Energy of the level and descending segments (along-path slope <= 0). [J]"""
        return float(self.seg_energy_j[self.seg_slope_rad <= 0].sum())

    @property
    def mean_climb_slope_rad(self) -> float:
        """Inclination of the climbing segments taken together: atan(height gained / their horizontal run)."""
        up = self.seg_slope_rad > 0
        if not up.any():
            return 0.0
        dz = np.diff(self.z)[up]
        run = np.sqrt(np.maximum(self.seg_distance_m[up] ** 2 - dz**2, 0.0))
        return float(math.atan2(dz.sum(), run.sum()))

    def totals(self) -> RouteTotals:
        """The totals (:class:`RouteTotals`; each also a property of the route). Reads like the dict it was."""
        return RouteTotals(**{name: getattr(self, name) for name in json_keys(RouteTotals)})

    def summary(self, *, profile: bool = True) -> RouteSummary:
        """The route as reported: totals, settings, battery use and (``profile``) the per-vertex arrays."""

        def lst(a):
            return jsonable(np.asarray(a, dtype=float))

        return RouteSummary(
            totals=self.totals(),
            objective=self.objective,
            connectivity=self.connectivity,
            vertices=int(len(self.cells)),
            note=energy_note(self.electrical, self.efficiency),
            electrical=None if self.electrical is None else self.electrical.to_dict(),
            battery=self.battery.report(self) if self.battery else None,
            profile=RouteProfile(
                row=self.cells[:, 0].tolist(),
                col=self.cells[:, 1].tolist(),
                x_m=lst(self.xy[:, 0]),
                y_m=lst(self.xy[:, 1]),
                z_m=lst(self.z),
                distance_m=lst(self.cum_distance_m),
                energy_j=lst(self.cum_energy_j),
                battery_j=lst(self.cum_battery_j),
                duration_s=lst(self.cum_duration_s),
                segment_slope_rad=lst(self.seg_slope_rad),
                segment_cot=lst(self.seg_cot),
                segment_coc=lst(self.seg_coc),
                segment_incline_rad=lst(self.seg_incline_rad),
                segment_course_rad=lst(self.seg_course_rad),
                segment_cross_slope_rad=lst(self.seg_cross_slope_rad),
                segment_crab_rad=lst(self.seg_crab_rad),
            )
            if profile
            else None,
        )

    def to_dict(self, *, profile: bool = True) -> dict:
        """JSON-able (:meth:`summary`): totals, battery use, and (``profile``) the per-vertex and per-segment
        arrays; ``meta``'s keys, if any, before the profile."""
        out = jsonable(self.summary(profile=profile).to_dict())
        if self.meta:
            prof = out.pop("profile", None)
            out.update(self.meta)
            if prof is not None:
                out["profile"] = prof
        return out


def _no_route_reason(graph: GridGraph, source: int, target: int) -> tuple[str, str]:
    """Why no route joins source and target, and the words for it: "blocked" (no passable connection),
    "too_steep_to_stand" (every connection crosses ground steeper than atan(mu), where the robot slides on any
    course; the words name the nearest such cell) or "too_steep" (to climb or cross on any course there)."""
    nb = graph.nbr
    seen = _compiled.search().reachable_components(graph.classes, source, _compiled.Neighbours.of(nb))
    if not seen[target]:
        return "blocked", "the goal is not connected to the start through passable cells"
    climb = "every connection has a step too steep for the robot to walk on any course"
    if not isinstance(graph.edge_cost, TableEdgeCost):
        return "too_steep", climb
    from .slopes import inclination

    incline = inclination(graph.terrain)
    mu = np.array([s.mu for s in graph.surfaces])[np.maximum(graph.classes, 0)]
    steep = (graph.classes >= 0) & (incline > np.arctan(mu))
    standable = np.where(steep, -1, graph.classes).astype(graph.classes.dtype)
    if standable.flat[source] < 0 or standable.flat[target] < 0:
        where = source if standable.flat[source] < 0 else target
    else:
        on_foot = _compiled.search().reachable_components(standable, source, _compiled.Neighbours.of(nb))
        if on_foot[target]:
            return "too_steep", climb
        W = graph.shape[1]
        rows, cols = np.nonzero(steep)
        d = np.hypot(rows - source // W, cols - source % W)
        where = int(rows[np.argmin(d)] * W + cols[np.argmin(d)])
    r, c = divmod(where, graph.shape[1])
    return "too_steep_to_stand", (
        f"every connection crosses ground too steep to stand on: e.g. cell ({r}, {c}), inclined "
        f"{incline[r, c]:.3f} rad, steeper than atan(mu) = {np.arctan(mu[r, c]):.3f} rad, where the robot "
        "slides on any course"
    )


def _segment_planes(graph: GridGraph, cells: np.ndarray, dz: np.ndarray, run: np.ndarray):
    """(incline, course, cross-slope, crab) [rad] of the plane under each segment: the along-path grade from the
    end heights, the cross grade from the terrain's gradient under the move (graph.cross_grades; 0 for a cost that
    ignores it), the crab from the COT table on the segment's first cell's surface (NaN for a custom cost)."""
    W = graph.shape[1]
    along = dz / run
    if graph.curves.anisotropic and len(cells) > 1:
        index = {(int(a), int(b)): k for k, (a, b) in enumerate(graph.nbr.offsets)}
        steps = np.diff(cells, axis=0)
        ks = np.array([index[(int(a), int(b))] for a, b in steps])
        us = cells[:-1, 0] * W + cells[:-1, 1]
        cross = cross_grades(graph, us, ks)
    else:
        cross = np.zeros_like(along)
    incline = np.arctan(np.hypot(along, cross))
    course = np.arctan2(cross, along)
    crab = np.full(along.shape, np.nan)
    if isinstance(graph.edge_cost, TableEdgeCost) and len(cells) > 1:
        surf = [graph.surfaces[int(c)] for c in graph.classes[cells[:-1, 0], cells[:-1, 1]]]
        mu = np.array([s.mu for s in surf])
        ks_ = np.array([s.k_s for s in surf])
        crab = np.asarray(graph.edge_cost.table.crab(incline, course, mu, ks_), dtype=float)
    return incline, course, np.arctan(cross), crab


def build_route(
    graph: GridGraph,
    cells: np.ndarray,
    *,
    battery: Battery | None = None,
    back_cost: np.ndarray | None = None,
    settled: int = 0,
) -> Route:
    """A :class:`Route` along ``cells`` (adjacent moves of the graph), with energies recomputed per segment."""
    t = graph.terrain
    e, tm, run = graph.segment_costs(cells)
    z = t.heights[cells[:, 0], cells[:, 1]].astype(float)
    dz = np.diff(z)
    d = np.hypot(run, dz)
    slope = np.arctan2(dz, run)
    m = graph.robot.mass
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = e / (m * G * d)
        coc = np.where(dz > 0, e / (m * G * dz), np.nan)
    incline, course, cross_slope, crab = _segment_planes(graph, cells, dz, run)
    x, y = t.xy_of(cells[:, 0], cells[:, 1])
    cum = lambda a: np.concatenate([[0.0], np.cumsum(a)])
    cum_e = cum(e)
    seg_b = graph.segment_battery(cells) if graph.electrical is not None else None
    cum_b = cum_e if seg_b is None else cum(seg_b)
    use = None
    eff = 1.0
    if battery is not None:
        check_battery(graph, battery)
        eff = battery.efficiency
        budget = battery.budget_j
        over = np.nonzero(cum_b > budget)[0]
        pnr = None
        if back_cost is not None:
            ok = np.nonzero(cum_b + back_cost[cells[:, 0], cells[:, 1]] <= budget)[0]
            pnr = int(ok[-1]) if ok.size else None
        use = BatteryUse(
            battery,
            float(cum_b[-1]),
            float(cum_b[-1] / budget),
            float(budget - cum_b[-1]),
            bool(over.size),
            int(over[0]) if over.size else None,
            pnr,
        )
    return Route(
        cells=cells,
        xy=np.column_stack([x, y]),
        z=z,
        cum_distance_m=cum(d),
        cum_energy_j=cum_e,
        cum_duration_s=cum(tm),
        seg_slope_rad=slope,
        seg_cot=cot,
        seg_coc=coc,
        seg_energy_j=e,
        seg_duration_s=tm,
        seg_distance_m=d,
        objective=graph.objective,
        connectivity=graph.nbr.connectivity,
        mass_kg=m,
        efficiency=eff,
        battery=use,
        crs=getattr(t, "crs", None),
        seg_incline_rad=incline,
        seg_course_rad=course,
        seg_cross_slope_rad=cross_slope,
        seg_crab_rad=crab,
        settled=settled,
        seg_battery_j=seg_b,
        electrical=graph.electrical,
    )


def check_battery(graph: GridGraph, battery: Battery) -> None:
    """BudgetError when a battery's scalar ``efficiency`` would count the drivetrain a second time: with an
    electrical model the model holds the drivetrain and the budget is the battery's own energy."""
    if graph.electrical is not None and battery.efficiency != 1.0:
        raise BudgetError(
            f"the battery's 'efficiency' must be 1 when the robot has an electrical model (its drivetrain is in "
            f"the model: {graph.electrical.describe()}): {battery.efficiency!r}"
        )


def route_on(
    graph: GridGraph,
    start,
    goal,
    *,
    battery: Battery | None = None,
    max_settled: int = MAX_SETTLED,
) -> Route:
    """The least-cost route on a prepared graph: the body of :meth:`GridGraph.route` (see there)."""
    s, src = graph.node_of(start, "start")
    t, dst = graph.node_of(goal, "goal")
    if battery is not None and not isinstance(battery, Battery):
        raise PlannerError(f"'battery' must be a planner.Battery: {battery!r}")
    res = graph.search(
        src,
        target=dst,
        max_settled=max_settled,
        over_limit="the search settled {settled} cells without reaching the goal: over the "
        "per-query limit 'max_settled' = {max_settled}",
    )
    if not math.isfinite(res.cost.flat[dst]):
        reason, why = _no_route_reason(graph, src, dst)
        raise NoRouteError(f"no route from {tuple(s)} to {tuple(t)}: {why}", reason)
    cells = graph.path(res, dst)
    back = None
    if battery is not None:
        check_battery(graph, battery)
        back = way_back_cost(graph, src, battery, max_settled)
    return build_route(graph, cells, battery=battery, back_cost=back, settled=res.settled)


def way_back_cost(graph: GridGraph, src: int, battery: Battery, max_settled: int = MAX_SETTLED) -> np.ndarray:
    """The battery energy [J] of the least-cost way from every cell back to node ``src`` within the battery's
    budget (inf beyond): what a route's point of no return is placed by. Costed in the battery's energy whatever
    the route's objective (the battery holds energy); never partial: that would misplace the point of no return."""
    rev = graph.for_objective(graph.budget_objective).search(
        src,
        reverse=True,
        max_cost=battery.budget_j,
        max_settled=max_settled,
        over_limit="the search for the way back settled {settled} cells: over the "
        "per-query limit 'max_settled' = {max_settled}",
    )
    return rev.cost


def plan_route(
    terrain: Terrain | str | os.PathLike,
    start: Point,
    goal: Point,
    *,
    query: Query | None = None,
    robot: RobotParams | CotTable | str | None = None,
    surface: Surface | str | None = None,
    objective: str | None = None,
    connectivity: int | None = None,
    battery: Battery | None = None,
    edge_cost: EdgeCost | None = None,
    time_cost_w: float | None = None,
    regen: bool | None = None,
    table: CotTable | None = None,
    electrical: ElectricalModel | None = None,
    idle_power_w: float | None = None,
    max_settled: int = MAX_SETTLED,
) -> Route:
    """The least-cost route from ``start`` to ``goal`` over ``terrain`` (exact: A* with an admissible heuristic).

    A thin wrapper: ``prepare(terrain, ...).route(start, goal, ...)``. To answer many queries on one terrain,
    prepare the graph once with :func:`prepare` and call :meth:`GridGraph.route` on it.

    Parameters
    ----------
    terrain : :class:`hexcot.planner.Terrain`, or a terrain file or sample terrain's name.
    start, goal : an ``(x, y)`` tuple of map coordinates [m], or a :class:`hexcot.planner.Cell` (row, col).
    query : a :class:`hexcot.planner.Query`, or its settings as keywords (not both):
    robot, surface, objective, connectivity, edge_cost, time_cost_w, regen, table : the graph's settings, as for
        :func:`prepare` (names resolve: ``robot="heavy-60g"``, ``surface="grass"``).
    battery : a :class:`hexcot.planner.Battery`; the route then reports the fraction used, where it runs out,
        and the point of no return (the last vertex from which the start can still be reached on what is left).
    max_settled : stop with SearchLimitError after settling this many cells (a service's per-query limit).

    Raises
    ------
    OutOfTerrainError, NoRouteError (with a reason, e.g. ``"start_impassable"``), SearchLimitError, PlannerError.

    Examples
    --------
    >>> import numpy as np
    >>> from hexcot.planner import Terrain, Cell, plan_route
    >>> flat = Terrain(np.zeros((3, 3)), cell_size=1.0)
    >>> r = plan_route(flat, Cell(0, 0), Cell(2, 2), connectivity=8)
    >>> round(r.distance_m, 6)  # two diagonal steps
    2.828427
    """
    graph = prepare(
        terrain,
        query,
        robot=robot,
        surface=surface,
        objective=objective,
        time_cost_w=time_cost_w,
        connectivity=connectivity,
        edge_cost=edge_cost,
        regen=regen,
        table=table,
        electrical=electrical,
        idle_power_w=idle_power_w,
    )
    return graph.route(start, goal, battery=battery, max_settled=max_settled)
