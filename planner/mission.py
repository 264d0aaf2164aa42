"""Missions: a start, several waypoints, the best order to visit them, and what the battery can cover.

A mission is planned in three steps, each exact up to :data:`EXACT_MAX` waypoints:

1. **The cost matrix.** One search per point (the start, each waypoint, and the end point if one is given) to
   all the others (:meth:`GridGraph.search` with ``stops``: it ends once every other point is settled). Costs
   are directed, ``C[i, j] != C[j, i]`` on slopes. The legs are kept (each search's predecessors), so no pair is
   planned twice; each leg is the exact least-cost route between its two points.
2. **The order.** ``"given"``: the waypoints in the order given. ``"best"``: the order of least total cost
   (the graph's objective) by Held-Karp dynamic programming over subsets of waypoints (O(n^2 2^n), exact), for
   up to :data:`EXACT_MAX` waypoints; beyond, an iterated local search on the directed costs (Or-opt moves and
   double-bridge kicks, :func:`heuristic_order`), whose gap to the exact order is measured in
   benchmarks/bench_mission.py and stated in docs/planner.md.
3. **The battery.** When the whole mission does not fit the battery (energy; the legs' energies, whatever the
   objective), the largest set of waypoints (or, with ``priorities``, the highest total priority; ties to the
   least energy) that can be visited and still finish (return, or reach the end) is found by the same subset
   dynamic programming on energy, exact up to :data:`EXACT_MAX`; beyond, waypoints are dropped greedily (the one
   whose removal saves the most energy per priority, until it fits). Dropped waypoints are reported with why.

The tour closes at the start (``return_to_start``), at ``end``, or at the last waypoint (neither).
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import jsonable

from .battery import J_PER_WH, Battery
from .costs import EdgeCost
from .errors import ImpassableError, NoRouteError, PlannerError
from .graph import MAX_SETTLED, GridGraph, SearchResult, prepare
from .query import Query
from .records import Record, quantity
from .route import EnergySplit, Route, RouteSummary, build_route, check_battery
from .terrain import Cell, Point, Terrain

EXACT_MAX = 13
"""Waypoints up to which ``order="best"`` and the battery's choice of waypoints are exact (Held-Karp over
subsets: 12 waypoints take ~0.08 s, 13 ~0.15 s; each more doubles it, 16 take 2.3 s)."""
MAX_WAYPOINTS = 64
"""The most waypoints a mission may have."""
ORDERS = ("given", "best")


class MissionError(PlannerError):
    """A mission that cannot be planned as asked: names the waypoint (``index``, from 0, or None) and the rule."""

    def __init__(self, message: str, index: int | None = None, reason: str | None = None):
        super().__init__(message)
        self.index = index
        self.reason = reason  # "waypoint_impassable", "waypoint_unreachable", or None (a bad request)


@dataclass(frozen=True)
class Dropped(Record):
    """A waypoint left out: its index (in the waypoints as given), its cell, and why."""

    index: int = quantity("the waypoint's position in the waypoints as given, from 0")
    row: int = quantity("grid row")
    col: int = quantity("grid column")
    reason: str = quantity("why it was left out")

    @property
    def cell(self) -> Cell:
        """The dropped waypoint's grid cell."""
        return Cell(self.row, self.col)


@dataclass(frozen=True)
class MissionLeg(Record):
    """One leg of a mission as reported: the leg's route (:class:`~hexcot.planner.route.RouteSummary`), where it
    goes, and (with a battery) what is left on arrival."""

    route: RouteSummary = quantity("the leg's route", flatten=True)
    leg: int = quantity("1, 2, ... in visiting order")
    from_point: str = quantity('"start", "waypoint I" (I from 0, as given) or "end"')
    to_point: str = quantity('"start", "waypoint I" (I from 0, as given) or "end"')
    battery_left_j: float | None = quantity("what is left on arrival [J] (with a battery)", omit_none=True)
    battery_left_wh: float | None = quantity("the same [Wh]", omit_none=True)


@dataclass(frozen=True)
class MissionBattery(Record):
    """A mission's battery as reported: the battery and what is left at the finish."""

    battery: Battery = quantity("the battery", flatten=True)
    left_j: float = quantity("what is left at the finish [J]")
    left_wh: float = quantity("the same [Wh]")


@dataclass(frozen=True)
class MissionSummary(Record):
    """A mission as JSON (:meth:`Mission.to_dict`)."""

    objective: str = quantity("what the order minimises: energy or time")
    order: list[int] = quantity("the visited waypoints' indices (as given), in visiting order")
    order_method: Literal["given", "held-karp", "local-search"] = quantity(
        "given, held-karp (exact) or local-search (heuristic)"
    )
    return_to_start: bool = quantity("whether the tour closes at the start")
    waypoints: int = quantity("waypoints asked for")
    visited: int = quantity("waypoints visited")
    energy_j: float = quantity("mechanical energy at the legs over all legs [J]")
    energy_wh: float = quantity("the same [Wh]")
    battery_j: float = quantity("what the battery pays over all legs [J] (energy_j without an electrical model)")
    energy_split: EnergySplit = quantity("battery_j split: legs, motor losses, electronics [J]")
    electrical: dict | None = quantity(
        "the electrical model battery_j comes from (null: none, battery_j is the legs' mechanical work)"
    )
    duration_s: float = quantity("time over all legs [s]")
    distance_m: float = quantity("along the surface over all legs [m]")
    cost: float = quantity("the objective's total over the legs [J or s]")
    battery: MissionBattery | None = quantity("the battery (as in /range) with left_j and left_wh at the finish")
    dropped: list[Dropped] = quantity("the waypoints left out, and why")
    legs: list[MissionLeg] = quantity("the legs in visiting order")
    settled_cells: int = quantity("cells settled by all the mission's searches")


@dataclass(frozen=True)
class Mission:
    """A planned mission. ``order``: the visited waypoints' indices (as given), in visiting order; ``legs``: one
    :class:`Route` per leg (start -> first waypoint -> ... -> last, then -> end or -> start when the tour closes
    there), each with the battery as it is at the leg's start, so each leg's ``battery`` reports its point of
    no return (the last vertex from which the mission's start can still be reached on what is left).

    ``cost_matrix`` [J, s, or J + W s] is the objective's and ``energy_matrix`` [J] the legs' energies, both over
    the points (0 the start, 1..n the waypoints as given, n + 1 the end when given); inf where no route exists.
    """

    start: Cell
    waypoints: tuple[Cell, ...]
    end: Cell | None
    return_to_start: bool
    order: tuple[int, ...]
    legs: tuple[Route, ...]
    dropped: tuple[Dropped, ...]
    objective: str
    order_method: str  # "given", "held-karp" (exact) or "local-search" (heuristic)
    cost_matrix: np.ndarray = field(repr=False)
    energy_matrix: np.ndarray = field(repr=False)
    battery: Battery | None = None
    settled: int = 0  # cells settled by all the mission's searches

    def __repr__(self) -> str:
        return (
            f"<Mission {self.objective}, order {self.order_method} {list(self.order)}: {len(self.legs)} legs, "
            f"{self.energy_j:.4g} J, {self.distance_m:.4g} m, {self.duration_s:.4g} s, "
            f"{len(self.dropped)} waypoint(s) dropped>"
        )

    @property
    def energy_j(self) -> float:
        """Mechanical energy at the legs over all legs. [J]"""
        return float(sum(leg.energy_j for leg in self.legs))

    @property
    def duration_s(self) -> float:
        """Time walking over all legs. [s]"""
        return float(sum(leg.duration_s for leg in self.legs))

    @property
    def battery_j(self) -> float:
        """What the battery pays over all legs [J] (the legs' work without an electrical model)."""
        return float(sum(leg.battery_j for leg in self.legs))

    @property
    def energy_split(self) -> EnergySplit:
        """:attr:`battery_j` split into legs, motor losses and electronics, summed over the legs [J]."""
        parts = [leg.energy_split for leg in self.legs]
        return EnergySplit(
            legs_j=float(sum(p.legs_j for p in parts)),
            motor_losses_j=float(sum(p.motor_losses_j for p in parts)),
            electronics_j=float(sum(p.electronics_j for p in parts)),
        )

    @property
    def distance_m(self) -> float:
        """Distance along the surface over all legs. [m]"""
        return float(sum(leg.distance_m for leg in self.legs))

    @property
    def cost(self) -> float:
        """The total of the objective over the legs, from the cost matrix [J, s, or J + W s]."""
        stops = self._stops()
        return float(sum(self.cost_matrix[a, b] for a, b in itertools.pairwise(stops)))

    def _stops(self) -> list[int]:
        """The visited points as matrix indices, start to finish."""
        n = len(self.waypoints)
        stops = [0, *(i + 1 for i in self.order)]
        if self.end is not None:
            stops.append(n + 1)
        elif self.return_to_start:
            stops.append(0)
        return stops

    def battery_left_j(self) -> list[float]:
        """Energy left at each waypoint in visiting order and at the finish [J] (None without a battery)."""
        if self.battery is None:
            return []
        left, out = self.battery.budget_j, []
        for leg in self.legs:
            left -= leg.battery_j
            out.append(left)
        return out

    def summary(self, *, profile: bool = False) -> MissionSummary:
        """The mission as reported: the order, totals, per-leg summaries (and profiles), the battery left, what
        was dropped."""
        left = self.battery_left_j()
        stops = self._stops()
        n = len(self.waypoints)
        legs = [
            MissionLeg(
                route=leg.summary(profile=profile),
                leg=i + 1,
                from_point=_point_name(stops[i], n),
                to_point=_point_name(stops[i + 1], n),
                battery_left_j=left[i] if left else None,
                battery_left_wh=left[i] / J_PER_WH if left else None,
            )
            for i, leg in enumerate(self.legs)
        ]
        battery = None
        if self.battery is not None:
            rest = left[-1] if left else self.battery.budget_j
            battery = MissionBattery(battery=self.battery, left_j=rest, left_wh=rest / J_PER_WH)
        return MissionSummary(
            objective=self.objective,
            order=list(self.order),
            order_method=self.order_method,  # type: ignore[arg-type]  # one of the three (plan_mission)
            return_to_start=self.return_to_start,
            waypoints=n,
            visited=len(self.order),
            energy_j=self.energy_j,
            energy_wh=self.energy_j / J_PER_WH,
            battery_j=self.battery_j,
            energy_split=self.energy_split,
            electrical=None if not self.legs or self.legs[0].electrical is None else self.legs[0].electrical.to_dict(),
            duration_s=self.duration_s,
            distance_m=self.distance_m,
            cost=self.cost,
            battery=battery,
            dropped=list(self.dropped),
            legs=legs,
            settled_cells=self.settled,
        )

    def to_dict(self, *, profile: bool = False) -> dict:
        """JSON-able (:meth:`summary`): the order, totals, per-leg summaries (and profiles), the battery left,
        what was dropped."""
        return jsonable(self.summary(profile=profile).to_dict())


def _point_name(k: int, n: int) -> str:
    return "start" if k == 0 else ("end" if k == n + 1 else f"waypoint {k - 1}")


# -- the order: exact and heuristic ------------------------------------------------------------------------------


def _closing(cost: np.ndarray, n: int, close: str) -> np.ndarray:
    """Per waypoint (1..n as 0..n-1), the cost of finishing after it: back to the start, to the end, or 0."""
    if close == "start":
        return cost[1 : n + 1, 0].copy()
    if close == "end":
        return cost[1 : n + 1, n + 1].copy()
    return np.zeros(n)


def held_karp(cost: np.ndarray, n: int, close: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Held-Karp over the waypoints 1..n of ``cost`` (point 0 the start): per subset of waypoints (a bit mask of
    waypoints 0..n-1), the least cost of a tour that starts at 0, visits exactly that subset and finishes
    (``close``: "start", "end" (point n + 1) or "open"), and its last waypoint. Returns (best (2^n,), last
    (2^n,) int, parent (2^n, n): the waypoint before j on the best path over a mask ending at j, for
    :func:`_unwind`); the empty subset costs the start-to-finish leg ("end": C[0, n+1], else 0)."""
    full = 1 << n
    c = cost[1 : n + 1, 1 : n + 1]  # waypoint to waypoint
    dp = np.full((full, n), np.inf)  # dp[mask, j]: start -> ... -> j covering mask (j in mask)
    parent = np.full((full, n), -1, dtype=np.int64)
    for j in range(n):
        dp[1 << j, j] = cost[0, j + 1]
    bits = 1 << np.arange(n)
    for mask in range(3, full):  # increasing order: a mask's subsets without one bit come before it
        if mask & (mask - 1) == 0:  # one waypoint: set above
            continue
        inside = (mask & bits) != 0
        js = np.flatnonzero(inside)
        prev = mask ^ bits[js]  # per j in mask: the subset before j
        # cand[a, k] = dp[prev_a, k] + c[k, j_a], over k in prev_a (dp is inf elsewhere)
        cand = dp[prev] + c[:, js].T
        k = np.argmin(cand, axis=1)
        dp[mask, js] = cand[np.arange(js.size), k]
        parent[mask, js] = k
    finish = _closing(cost, n, close)
    total = dp + finish[None, :]
    last = np.argmin(total, axis=1)
    best = total[np.arange(full), last]
    best[0] = cost[0, n + 1] if close == "end" else 0.0
    last[0] = -1
    return best, last, parent


def _unwind(parent: np.ndarray, mask: int, last: int) -> list[int]:
    """The waypoints (0-based) of the Held-Karp tour of ``mask`` ending at ``last``, in visiting order."""
    out = []
    while mask and last >= 0:
        out.append(last)
        prev = int(parent[mask, last])
        mask ^= 1 << last
        last = prev
    return out[::-1]


def tour_cost(cost: np.ndarray, seq: list[int], n: int, close: str) -> float:
    """Total cost of visiting waypoints ``seq`` (0-based) from the start and finishing by ``close``."""
    pts = [0, *(i + 1 for i in seq)]
    total = sum(cost[a, b] for a, b in itertools.pairwise(pts))
    if close == "start":
        total += cost[pts[-1], 0]
    elif close == "end":
        total += cost[pts[-1], n + 1]
    return float(total)


def _augmented(cost: np.ndarray, n: int, close: str) -> np.ndarray:
    """(n + 2) x (n + 2): the start (0), the waypoints (1..n) and the finish (n + 1), so that every mission is a
    path 0 -> (a permutation of 1..n) -> n + 1 (the finish: the start again, the end point, or free)."""
    d = np.full((n + 2, n + 2), np.inf)
    d[: n + 1, : n + 1] = cost[: n + 1, : n + 1]
    d[: n + 1, n + 1] = np.concatenate([[np.inf], _closing(cost, n, close)])
    if close == "end":
        d[0, n + 1] = cost[0, n + 1]
    finite = np.isfinite(d)
    big = (float(d[finite].max()) if finite.any() else 1.0) * (n + 2) + 1.0
    return np.where(finite, d, big)  # a missing leg costs more than any tour, so it is avoided where possible


def _or_opt(d: np.ndarray, seq: list[int]) -> list[int]:
    """Or-opt to a local optimum on the directed path 0 -> seq -> F (d from :func:`_augmented`): move a run of
    1 to 3 consecutive waypoints elsewhere in the path, keeping its direction (no reversal: costs are directed),
    whenever that lowers the total; first improvement, vectorised over insertion points."""
    f = d.shape[0] - 1
    p = np.array([0, *seq, f])
    improved = True
    while improved:
        improved = False
        for length in (1, 2, 3):
            for i in range(1, len(p) - length):
                a, s0, s1, b = p[i - 1], p[i], p[i + length - 1], p[i + length]
                gain = d[a, s0] + d[s1, b] - d[a, b]
                rest = np.concatenate([p[:i], p[i + length :]])
                add = d[rest[:-1], s0] + d[s1, rest[1:]] - d[rest[:-1], rest[1:]]
                add[i - 1] = np.inf  # putting it back where it was
                j = int(np.argmin(add))
                if add[j] < gain - 1e-12 * max(1.0, abs(gain)):
                    p = np.concatenate([rest[: j + 1], p[i : i + length], rest[j + 1 :]])
                    improved = True
                    break
            if improved:
                break
    return [int(v) for v in p[1:-1]]


def _path_cost(d: np.ndarray, seq: list[int]) -> float:
    p = [0, *seq, d.shape[0] - 1]
    return float(sum(d[a, b] for a, b in itertools.pairwise(p)))


def heuristic_order(cost: np.ndarray, n: int, close: str, seed: int = 0, kicks: int = 60) -> list[int]:
    """A good order of all n waypoints (0-based) beyond :data:`EXACT_MAX`: iterated local search on the directed
    costs. The greedy nearest-neighbour tour, improved by Or-opt (:func:`_or_opt`), then ``kicks`` rounds of a
    double-bridge kick (A B C D -> A C B D, which keeps every run's direction) followed by Or-opt, keeping the
    best; seeded, so deterministic. Chosen over networkx's threshold-accepting and simulated-annealing TSP
    heuristics, which came out 18-57 % above the exact order on random directed matrices of 10-12 waypoints
    (benchmarks/bench_mission.py prints this one's gap)."""
    d = _augmented(cost, n, close)
    rng = np.random.default_rng(seed)
    left = set(range(1, n + 1))
    greedy = [0]
    while left:
        nxt = min(left, key=lambda b: (d[greedy[-1], b], b))
        greedy.append(nxt)
        left.remove(nxt)
    best = _or_opt(d, greedy[1:])
    best_cost = _path_cost(d, best)
    current, current_cost = best, best_cost
    for _ in range(kicks if n >= 8 else 0):
        i, j, k = sorted(rng.choice(np.arange(1, n), 3, replace=False))
        kicked = current[:i] + current[j:k] + current[i:j] + current[k:]
        cand = _or_opt(d, kicked)
        cost_c = _path_cost(d, cand)
        if cost_c < current_cost - 1e-12 * current_cost:
            current, current_cost = cand, cost_c
            if cost_c < best_cost:
                best, best_cost = cand, cost_c
    return [v - 1 for v in best]


# -- the battery ----------------------------------------------------------------------------------------------------


def best_subset(energy: np.ndarray, n: int, close: str, budget: float, priorities: np.ndarray) -> int:
    """The subset (bit mask) of waypoints of the highest total priority whose least-energy tour fits ``budget``
    [J] (ties: the least energy), exact by Held-Karp on ``energy``. -1 when not even the empty tour fits."""
    best, _, _ = held_karp(energy, n, close)
    full = 1 << n
    bits = 1 << np.arange(n)
    prio = ((np.arange(full)[:, None] & bits[None, :]) != 0) @ priorities
    ok = best <= budget
    if not ok.any():
        return -1
    score = np.where(ok, prio, -np.inf)
    top = np.flatnonzero(score == score.max())
    return int(top[np.argmin(best[top])])


def greedy_subset(
    energy: np.ndarray, n: int, close: str, budget: float, priorities: np.ndarray, seq: list[int]
) -> list[int]:
    """Drop waypoints from the tour ``seq`` one at a time (the one whose removal saves the most energy per unit of
    priority) until its energy fits ``budget``; the heuristic beyond :data:`EXACT_MAX`."""
    seq = list(seq)
    while seq and tour_cost(energy, seq, n, close) > budget:
        here = tour_cost(energy, seq, n, close)
        gains = [
            (here - tour_cost(energy, seq[:i] + seq[i + 1 :], n, close)) / priorities[w] for i, w in enumerate(seq)
        ]
        del seq[int(np.argmax(gains))]
    return seq


# -- planning -----------------------------------------------------------------------------------------------------


def plan_mission(
    terrain: GridGraph | Terrain | str | os.PathLike,
    start: Point,
    waypoints: Sequence[Point],
    *,
    query: Query | None = None,
    robot: RobotParams | CotTable | str | None = None,
    surface: Surface | str | None = None,
    objective: str | None = None,
    connectivity: int | None = None,
    edge_cost: EdgeCost | None = None,
    time_cost_w: float | None = None,
    regen: bool | None = None,
    table: CotTable | None = None,
    electrical: ElectricalModel | None = None,
    idle_power_w: float | None = None,
    return_to_start: bool = False,
    end: Point | None = None,
    order: str = "best",
    battery: Battery | None = None,
    priorities: Sequence[float] | np.ndarray | None = None,
    max_settled: int = MAX_SETTLED,
    workers: int | None = None,
    left_out: Mapping[int, str] | None = None,
) -> Mission:
    """Plan a mission: the order of the waypoints, its legs and what the battery covers.

    Parameters
    ----------
    terrain : a prepared :class:`GridGraph` (its objective, surface and robot), or a :class:`Terrain` (or a
        terrain file or sample terrain's name) prepared here for ``query`` or the keyword settings (as for
        :func:`prepare`; names resolve: ``robot="heavy-60g"``, ``surface="grass"``).
    start : an ``(x, y)`` tuple [m] or a :class:`Cell`.
    waypoints : a sequence of points like ``start`` (1 to :data:`MAX_WAYPOINTS`, no two on one cell, none on the
        start's or the end's cell).
    return_to_start : finish at the start. ``end`` : finish at this point instead (not with return_to_start).
        Neither: finish at the last waypoint.
    order : ``"best"`` (least total cost; exact up to :data:`EXACT_MAX` waypoints) or ``"given"``.
    battery : a :class:`Battery`; when the mission does not fit, waypoints are dropped (see the module's text).
    priorities : per waypoint, a number > 0 (default 1 each): with a battery that cannot cover every waypoint,
        the kept set has the highest total priority.
    max_settled : the most cells each of the mission's searches may settle (SearchLimitError beyond).
    workers : threads running the searches (default: one per CPU, at most one per point); 1 runs them in turn.
    left_out : waypoints (their indices as given) to leave out, each with why: they are reported as dropped and
        the others planned as above (the battery may drop more); an uncertain mission's confidence sets them
        (:func:`hexcot.planner.uncertainty.uncertain_mission`).

    Raises
    ------
    MissionError (a bad or unreachable waypoint, named by its index), OutOfTerrainError, NoRouteError (the start
    or the end impassable, or the end unreachable), SearchLimitError, PlannerError.
    """
    settings: dict[str, Any] = {
        "robot": robot,
        "surface": surface,
        "objective": objective,
        "connectivity": connectivity,
        "edge_cost": edge_cost,
        "time_cost_w": time_cost_w,
        "regen": regen,
        "table": table,
        "electrical": electrical,
        "idle_power_w": idle_power_w,
    }
    graph = _mission_graph(terrain, query, settings, battery)
    if order not in ORDERS:
        raise MissionError(f"'order' must be one of {list(ORDERS)}: {order!r}")
    if return_to_start and end is not None:
        raise MissionError("give 'end' or 'return_to_start', not both")
    waypoints = list(waypoints)
    n = len(waypoints)
    if not 1 <= n <= MAX_WAYPOINTS:
        raise MissionError(f"'waypoints' must hold 1 to {MAX_WAYPOINTS} points: {n}")
    s_cell, s_node = graph.node_of(start, "start")
    cells: list[Cell] = []
    nodes: list[int] = []
    for i, p in enumerate(waypoints):
        try:
            c, node = graph.node_of(graph.terrain.resolve(p), "waypoint")  # a passable cell: node_of cannot raise
        except ImpassableError as exc:
            raise MissionError(
                f"waypoint {i} {tuple(p)} is on an impassable cell: {exc}", i, "waypoint_impassable"
            ) from None
        except PlannerError as exc:
            raise MissionError(f"waypoint {i} {tuple(p)}: {exc}", i) from None
        if node == s_node:
            raise MissionError(f"waypoint {i} {tuple(c)} is on the start's cell", i)
        if node in nodes:
            raise MissionError(f"waypoint {i} {tuple(c)} is on the same cell as waypoint {nodes.index(node)}", i)
        cells.append(c)
        nodes.append(node)
    e_cell = e_node = None
    if end is not None:
        try:
            e_cell, e_node = graph.node_of(graph.terrain.resolve(end), "end")
        except ImpassableError as exc:  # the mission's goal
            raise NoRouteError(f"the end is on an impassable cell: {exc}", "goal_impassable") from None
        if e_node in nodes:
            raise MissionError(f"the end {tuple(e_cell)} is on the same cell as waypoint {nodes.index(e_node)}")
    if priorities is None:
        prio = np.ones(n)
    else:
        prio = np.asarray(priorities, dtype=float)
        if prio.shape != (n,) or not np.all(np.isfinite(prio)) or np.any(prio <= 0):
            raise MissionError(f"'priorities' must be {n} numbers > 0, one per waypoint: {priorities!r}")
    close = "start" if return_to_start else ("end" if end is not None else "open")

    # 1. The cost matrix: one search per point to all the others, in parallel (the searches release the GIL).
    points = [s_node, *nodes] + ([e_node] if e_node is not None else [])
    m = len(points)
    sources = range(m - 1 if e_node is not None else m)  # nothing starts at the end

    def one(i: int) -> SearchResult:
        return graph.search(
            points[i],
            max_settled=max_settled,
            stops=[q for q in points if q != points[i]],
            over_limit="a search of the mission settled {settled} cells without reaching every point: over the "
            "per-search limit 'max_settled' = {max_settled}",
        )

    if workers is None:
        workers = min(len(sources), os.cpu_count() or 1)
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(one, sources))
    else:
        done = [one(i) for i in sources]
    searches: list[SearchResult | None] = [*done] + ([None] if e_node is not None else [])
    cost = np.full((m, m), np.inf)
    settled = 0
    for i, res in enumerate(done):
        settled += res.settled
        cost[i] = res.cost.flat[points]
        cost[i, i] = 0.0
    # what the battery pays per leg: the cost itself when the search was on the battery's energy
    energy = cost if graph.objective == graph.budget_objective else _leg_matrix(graph, searches, points)

    # Unreachable waypoints are errors (they name the waypoint), like an unreachable goal for a route.
    for i in range(n):
        if not math.isfinite(cost[0, i + 1]):
            raise MissionError(
                f"waypoint {i} {tuple(cells[i])} cannot be reached from the start", i, "waypoint_unreachable"
            )
        if close == "start" and not math.isfinite(cost[i + 1, 0]):
            raise MissionError(
                f"the start cannot be reached back from waypoint {i} {tuple(cells[i])}", i, "waypoint_unreachable"
            )
    if e_cell is not None and not math.isfinite(cost[0, m - 1]):
        raise NoRouteError(f"the end {tuple(e_cell)} cannot be reached from the start", "blocked")

    # 2. The order (3. the battery may drop waypoints).
    dropped: list[Dropped] = []
    out = dict(left_out or {})
    if out:
        seq, method = _order_without(cost, energy, out, n, close, order, battery, e_node is not None)
        dropped = [Dropped(i, cells[i].row, cells[i].col, out[i]) for i in sorted(out)]
    elif order == "given":
        seq = list(range(n))
        method = "given"
    elif n <= EXACT_MAX:
        _, last, parent = held_karp(cost, n, close)
        seq = _unwind(parent, (1 << n) - 1, int(last[(1 << n) - 1]))
        method = "held-karp"
    else:
        seq = heuristic_order(cost, n, close)
        method = "local-search"
    if battery is not None and tour_cost(energy, seq, n, close) > battery.budget_j:
        if order == "best" and n <= EXACT_MAX and not out:
            mask = best_subset(energy, n, close, battery.budget_j, prio)
            if mask < 0:
                raise MissionError(
                    f"the battery ({battery.budget_j:.6g} J) does not cover even the start-to-finish leg"
                )
            kept = [i for i in range(n) if mask >> i & 1]
            new = _subset_order(cost, energy, kept, n, close, battery.budget_j, e_node is not None)
        else:
            new = greedy_subset(energy, n, close, battery.budget_j, prio, seq)
        why = f"the battery ({battery.budget_j:.6g} J) cannot cover it with the others kept"
        dropped += [Dropped(i, cells[i].row, cells[i].col, why) for i in seq if i not in new]
        seq = new

    # The legs: exact least-cost routes from the kept searches, with the battery as it stands at each leg.
    stops = [0, *(i + 1 for i in seq)] + ([m - 1] if e_node is not None else ([0] if close == "start" else []))
    back = None
    if battery is not None:
        rev = graph.for_objective(graph.budget_objective).search(  # never partial (it places the point of no return)
            s_node,
            reverse=True,
            max_cost=battery.budget_j,
            max_settled=max_settled,
            over_limit="the search for the way back settled {settled} cells: over the per-search limit "
            "'max_settled' = {max_settled}",
        )
        settled += rev.settled
        back = rev.cost
    legs = []
    left = battery.budget_j if battery is not None else math.inf
    for a, b in itertools.pairwise(stops):
        leg_search = searches[a]
        assert leg_search is not None  # every point but the end starts a leg, and the end ends the mission
        path = graph.path(leg_search, points[b])
        leg_battery = Battery(capacity_wh=left / J_PER_WH) if battery is not None and left > 0 else None
        leg = build_route(graph, path, battery=leg_battery, back_cost=back if leg_battery else None)
        legs.append(leg)
        left -= leg.battery_j
    return Mission(
        start=s_cell,
        waypoints=tuple(cells),
        end=e_cell,
        return_to_start=return_to_start,
        order=tuple(seq),
        legs=tuple(legs),
        dropped=tuple(dropped),
        objective=graph.objective,
        order_method=method,
        cost_matrix=cost,
        energy_matrix=energy,
        battery=battery,
        settled=settled,
    )


def _order_without(
    cost: np.ndarray,
    energy: np.ndarray,
    left_out: dict[int, str],
    n: int,
    close: str,
    order: str,
    battery: Battery | None,
    has_end: bool,
) -> tuple[list[int], str]:
    """(order, method) of the waypoints not ``left_out``: as given, or the best tour of the others (exact up to
    :data:`EXACT_MAX`, else the full set's local-search order with the left-out ones taken out)."""
    if any(not isinstance(i, int) or not 0 <= i < n for i in left_out):
        raise MissionError(f"'left_out' must name waypoints 0 to {n - 1}: {sorted(left_out)!r}")
    kept = [i for i in range(n) if i not in left_out]
    if order == "given":
        return kept, "given"
    if len(kept) <= EXACT_MAX:
        budget = battery.budget_j if battery is not None else math.inf
        return _subset_order(cost, energy, kept, n, close, budget, has_end), "held-karp"
    return [i for i in heuristic_order(cost, n, close) if i in kept], "local-search"


def _subset_order(
    cost: np.ndarray, energy: np.ndarray, kept: list[int], n: int, close: str, budget: float, has_end: bool
) -> list[int]:
    """The visiting order of the waypoints ``kept`` (indices as given): the objective's best tour if it fits the
    ``budget`` in the battery's energy, else the least-energy tour; none kept, no order (the robot goes straight
    to the finish, or stays: a tour back to the start with no waypoint costs nothing)."""
    if not kept:
        return []
    m = cost.shape[0]
    sub = [0, *(i + 1 for i in kept)] + ([m - 1] if has_end else [])
    _, last_s, parent_s = held_karp(cost[np.ix_(sub, sub)], len(kept), close)
    # the subset's best tour on the objective may cost more energy than its least-energy tour: keep the
    # objective's order if it fits, else the least-energy order
    full_s = (1 << len(kept)) - 1
    order_s = [kept[j] for j in _unwind(parent_s, full_s, int(last_s[full_s]))]
    if tour_cost(energy, order_s, n, close) > budget:
        _, last_e, parent_e = held_karp(energy[np.ix_(sub, sub)], len(kept), close)
        order_s = [kept[j] for j in _unwind(parent_e, full_s, int(last_e[full_s]))]
    return order_s


def _mission_graph(terrain, query: Query | None, settings: dict[str, Any], battery: Battery | None) -> GridGraph:
    """The mission's graph: ``terrain`` itself when prepared (then no settings may be given), else prepared for
    ``query`` or ``settings``; the battery checked against its electrical model."""
    if isinstance(terrain, GridGraph):
        given = sorted(k for k, v in settings.items() if v is not None) + (["query"] if query is not None else [])
        if given:
            raise MissionError(f"a prepared GridGraph carries its settings; these go with a terrain: {given}")
        graph = terrain
    else:
        graph = prepare(terrain, query, **settings)
    if battery is not None:
        check_battery(graph, battery)
    return graph


def _leg_matrix(graph: GridGraph, searches, points) -> np.ndarray:
    """The battery energy [J] of each leg of the objective's searches (its path's true battery energy: the legs'
    work without an electrical model), inf where no path."""
    m = len(points)
    out = np.full((m, m), np.inf)
    for i, res in enumerate(searches):
        if res is None:
            continue
        for j, node in enumerate(points):
            if i == j:
                out[i, j] = 0.0
            elif math.isfinite(res.cost.flat[node]):
                out[i, j] = float(np.sum(graph.segment_battery(graph.path(res, node))))
    return out


# -- outputs ------------------------------------------------------------------------------------------------------


def mission_features(mission: Mission, terrain) -> dict:
    """The mission as a GeoJSON FeatureCollection: one LineString per leg (:func:`geojson.route_feature`, with
    ``leg``, ``from_point``, ``to_point`` and, with a battery, ``battery_left_j`` in its properties), then one
    Point per waypoint with ``kind`` "waypoint" and ``visit`` (1, 2, ... in visiting order; None for a dropped
    one, with its ``dropped_reason``), and the start (``kind`` "start") and the end (``kind`` "end").
    Positions in lon/lat when the terrain has a CRS, as for routes."""
    from .geojson import _Coords, route_feature

    coords = _Coords(terrain)
    features = []
    summary = mission.to_dict()
    for leg, d in zip(mission.legs, summary["legs"], strict=True):
        f = route_feature(leg, terrain)
        f["properties"].update({k: d[k] for k in ("leg", "from_point", "to_point") if k in d})
        if "battery_left_j" in d:
            f["properties"]["battery_left_j"] = d["battery_left_j"]
        features.append(f)
    visit = {w: i + 1 for i, w in enumerate(mission.order)}
    why = {d.index: d.reason for d in mission.dropped}

    def point(cell: Cell, props: dict) -> dict:
        x, y = (float(v) for v in terrain.xy_of(cell.row, cell.col))
        return {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": coords.positions([x], [y])[0]},
            "properties": {"row": cell.row, "col": cell.col, **props},
        }

    features.append(point(mission.start, {"kind": "start"}))
    for i, cell in enumerate(mission.waypoints):
        props: dict = {"kind": "waypoint", "index": i, "visit": visit.get(i)}
        if i in why:
            props["dropped_reason"] = why[i]
        features.append(point(cell, props))
    if mission.end is not None:
        features.append(point(mission.end, {"kind": "end"}))
    totals = {k: summary[k] for k in ("objective", "order", "energy_j", "duration_s", "distance_m", "visited")}
    return coords.finish({"type": "FeatureCollection", "features": features, "properties": totals})
