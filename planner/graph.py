"""The directed grid graph of a terrain for one robot, surface and objective, prepared once and searched often.

:func:`prepare` gathers what every search needs (heights, the class map of surfaces, the sampled cost curves,
the neighbour table); :meth:`GridGraph.search` runs the compiled Dijkstra / A* of :mod:`planner._search` and
returns true costs (the gravitational reweighting undone). Front ends cache GridGraph objects per terrain,
surface, robot and connectivity.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.table import CotTable

from . import _compiled
from .battery import Battery
from .costs import (
    CostCurves,
    EdgeCost,
    TableEdgeCost,
    battery_curves,
    check_objective,
    sample_curves,
    surface_classes,
    traits_of,
)
from .edges import ExactCosts
from .errors import ImpassableError, NoRouteError, PlannerError, SearchLimitError
from .neighbours import NeighbourTable, neighbour_table
from .query import Query, as_query
from .terrain import Cell, Point, Terrain

if TYPE_CHECKING:
    from .reach import Range
    from .route import Route

DEFAULT_SURFACE = Surface()
MAX_SETTLED = 2**62
LIMIT_MESSAGE = "the search settled {settled} cells: over the per-query limit 'max_settled' = {max_settled}"
"""The SearchLimitError of :meth:`GridGraph.search` (formatted with ``settled`` and ``max_settled``)."""
"""Default cap on the cells one search may settle (none); the service sets a real one."""
EDGE_TABLE_MAX_BYTES = 64 * 2**20
"""The largest edge table :meth:`GridGraph.tabulate` makes per direction (64 MiB: 512^2 cells at 16-connectivity)."""
_NO_TABLE = np.zeros(0)
_NO_STOPS = np.zeros(0, dtype=np.int64)
_NO_PADDED = np.zeros((0, 1, 1))


@lru_cache(maxsize=4)
def _load_table(path):
    return CotTable.load(path)


def default_table() -> CotTable:
    """The shipped COT table (loaded once per process)."""
    return _load_table(None)


@dataclass(frozen=True)
class SearchResult:
    """Costs from (or, reversed, to) a source cell: ``cost`` (H x W) true cost [J, s, or J + W s], inf where not
    reached; ``pred`` (H x W) the move into each cell (-1 none); ``settled`` cells; ``status`` a STATUS_* code."""

    source: int
    reverse: bool
    cost: np.ndarray
    pred: np.ndarray
    settled: int
    status: int


@dataclass(frozen=True)
class GridGraph:
    """A terrain's directed grid graph for one robot, surface assignment, objective and connectivity."""

    terrain: Terrain
    robot: RobotParams
    nbr: NeighbourTable
    classes: np.ndarray
    surfaces: tuple
    curves: CostCurves
    objective: str
    time_cost_w: float | None
    weights: np.ndarray  # (C, n, m) search weight per horizontal metre (the kernel subtracts potential * rise)
    potential: float  # J per metre of height (m g) for energy objectives, 0 for time
    h_rate: float  # admissible A* rate per horizontal metre of the reweighted weights
    clear: np.ndarray = field(repr=False)  # cells whose every move is in bounds and passable
    nonnegative: bool = True  # every true edge cost >= 0 (no energy recovered on descents)
    edge_cost: EdgeCost | None = field(repr=False, default=None)
    grad: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((1, 2)))
    # (H*W, 2): each cell's height gradient (dz/dx, dz/dy) [m/m], 0 on impassable cells (cell_gradients), from
    # which the search takes the cross-slope under each move; a placeholder when the costs do not depend on it
    padded: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 1, 1)))
    # the search weights with inf as BIG and one more row (and column), made once per graph (_search._padded)
    exact: ExactCosts | None = field(repr=False, compare=False, default=None)
    # a custom edge cost's exact per-edge costs (planner.edges); the search then reads edge tables made from them
    query: Query | None = field(default=None, repr=False, compare=False)
    # the settings it was prepared for (planner.query); None for a graph assembled by hand
    tables: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    # {reverse: every move's search weight (_search.edge_table, or from `exact`)} once made

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the terrain."""
        return self.terrain.shape

    def tabulate(self, *, reverse: bool | None = None, max_bytes: int = EDGE_TABLE_MAX_BYTES) -> bool:
        """Compute every move's search weight once (forward, reverse, or both when ``reverse`` is None) and keep
        it: later searches read it instead of computing each weight, ~1.6x faster for the same bits. For graphs
        that are searched many times (the service's cache); 8 bytes per move and direction, so only when that
        fits in ``max_bytes``. Returns whether the tables are there."""
        directions = (False, True) if reverse is None else (reverse,)
        if self.exact is not None:  # a custom cost's search always reads its exact edge tables
            for rev in directions:
                self._exact_table(rev)
            return True
        n_edges = self.terrain.heights.size * self.nbr.offsets.shape[0]
        if n_edges * 8 > max_bytes:
            return False
        for rev in directions:
            if rev not in self.tables:
                self.tables[rev] = _compiled.search().edge_table(
                    self._grid(), _compiled.Neighbours.of(self.nbr), self._search_curves(), float(self.potential), rev
                )
        return True

    def _exact_table(self, reverse: bool) -> np.ndarray:
        """The search weights of a custom cost's exact edge costs in one direction (made once, kept)."""
        if reverse not in self.tables:
            assert self.exact is not None
            self.tables[reverse], _ = _exact_weights(
                self.exact, self.objective, self.time_cost_w, self.potential, reverse, self.robot, self.electrical
            )
        return self.tables[reverse]

    def search(
        self,
        source: int,
        *,
        target: int = -1,
        stop_at_target: bool = True,
        max_cost: float = math.inf,
        reverse: bool = False,
        max_settled: int = MAX_SETTLED,
        heuristic: bool = True,
        stops: Sequence[int] | np.ndarray | None = None,
        over_limit: str = LIMIT_MESSAGE,
    ) -> SearchResult:
        """Exact Dijkstra (A* towards ``target`` when ``heuristic``) from node ``source``; true costs back.

        ``stops``: node indices; the search ends once all of them are settled (their costs are then final, and
        those of the cells settled before them; others may be partial: inf or an upper bound).

        Raises SearchLimitError when it settles ``max_settled`` cells before it is done (a partial result is never
        returned), its message ``over_limit`` formatted with ``settled`` and ``max_settled``
        (:data:`LIMIT_MESSAGE` by default)."""
        t = self.terrain
        z = t.heights
        nb = self.nbr
        h = self.h_rate if (heuristic and target >= 0 and stop_at_target) else 0.0
        # Keys are reweighted; a true budget B allows reweighted costs up to B + potential * (z_src - z_min).
        zs = float(z.flat[source])
        bound = max_cost
        if math.isfinite(max_cost) and self.potential:
            drop = (float(t.height_range[1]) - zs) if reverse else (zs - float(t.height_range[0]))
            bound = max_cost + self.potential * max(drop, 0.0)
        # Without energy-recovering edges true costs only grow along a path: prune on the true budget too.
        true_max = max_cost if self.nonnegative else math.inf
        if self.exact is not None:
            self._exact_table(bool(reverse))
        settings = _compiled.SearchArgs.of(
            source=source,
            target=target,
            stop_at_target=stop_at_target,
            max_cost=bound,
            max_settled=max_settled,
            potential=self.potential,
            reverse=reverse,
            h_rate=h,
            true_max=true_max,
        )
        dist, pred, settled, status = _compiled.search().grid_search(
            self._grid(),
            self.clear,
            _compiled.Neighbours.of(nb),
            self._search_curves(),
            settings,
            self.tables.get(bool(reverse), _NO_TABLE),
            _NO_STOPS if stops is None else np.ascontiguousarray(stops, dtype=np.int64),
        )
        if status == _compiled.STATUS_LIMIT:
            raise SearchLimitError(over_limit.format(settled=int(settled), max_settled=int(max_settled)))
        cost = dist.reshape(t.shape)
        if self.potential:
            sign = -1.0 if reverse else 1.0
            cost = cost + sign * self.potential * (z - zs)
            cost[~np.isfinite(dist.reshape(t.shape))] = np.inf
        return SearchResult(int(source), bool(reverse), cost, pred.reshape(t.shape), int(settled), int(status))

    def path(self, result: SearchResult, node: int) -> np.ndarray:
        """Cells (row, col) of the best path: source -> node (forward) or node -> source (reversed)."""
        W = self.shape[1]
        if not math.isfinite(result.cost.flat[node]):
            raise PlannerError("no path to that cell")
        out = [node]
        pred = result.pred.ravel()
        offs = self.nbr.offsets
        cur = node
        while cur != result.source:
            k = pred[cur]
            cur = cur - (offs[k, 0] * W + offs[k, 1])
            out.append(cur)
        cells = np.array([(c // W, c % W) for c in out], dtype=np.int64)
        return cells[::-1] if not result.reverse else cells

    def segment_costs(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-segment (energy [J], time [s], horizontal run [m]) of a path of adjacent cells (forward)."""
        nodes, moves = self._moves(cells)
        if self.exact is not None:
            e, t = self.exact.of(nodes[:-1], moves)
            return e, t, self.nbr.run[moves].astype(float)
        e, t = _compiled.search().path_weights(
            self._grid(), nodes, moves, _compiled.Neighbours.of(self.nbr), self._true_curves("energy"),
            self._true_curves("time"),
        )  # fmt: skip
        return e, t, self.nbr.run[moves].astype(float)

    def segment_battery(self, cells: np.ndarray) -> np.ndarray:
        """Per-segment battery energy [J] of a path of adjacent cells (forward): the electrical model's chain on
        each edge (:func:`~hexcot.planner.costs.battery_curves`), or the legs' work without a model."""
        nodes, moves = self._moves(cells)
        if self.exact is not None:
            e, t = self.exact.of(nodes[:-1], moves)
            return _exact_battery(e, t, self.electrical)
        if self.curves.battery is None:
            return self.segment_costs(cells)[0]
        b, _ = _compiled.search().path_weights(
            self._grid(), nodes, moves, _compiled.Neighbours.of(self.nbr), self._true_curves("battery"),
            self._true_curves("time"),
        )  # fmt: skip
        return b

    def _moves(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(node of each cell, move index of each step) of a path of adjacent cells."""
        W = self.shape[1]
        cells = np.asarray(cells, dtype=np.int64)
        nodes = cells[:, 0] * W + cells[:, 1]
        index = {(int(a), int(b)): k for k, (a, b) in enumerate(self.nbr.offsets)}
        steps = np.diff(cells, axis=0)
        moves = np.array([index[(int(a), int(b))] for a, b in steps], dtype=np.int64)
        return nodes, moves

    @property
    def electrical(self) -> Any:
        """The query's :class:`~hexcot.costmodel.ElectricalModel`, or None (energies are the legs' work)."""
        return None if self.query is None else self.query.electrical

    @property
    def budget_objective(self) -> str:
        """What a battery's budget is spent in: "battery" with an electrical model, else "energy" (the legs')."""
        return "battery" if self.electrical is not None else "energy"

    def flat_cost_per_metre(self, surface_index: int = 0, quantity: str = "energy") -> float:
        """Energy [J/m] (COT(0) m g), battery energy [J/m] (``quantity`` "battery": COT(0) m g / eta + copper +
        P_idle / v with an electrical model) or time [s/m] (``quantity`` "time") per metre on level ground for one
        surface class."""
        if quantity == "battery" and self.exact is not None and self.electrical is not None:
            e, t = (self.flat_cost_per_metre(surface_index, q) for q in ("energy", "time"))
            return float(_exact_battery(np.array([e]), np.array([t]), self.electrical)[0])
        which = self.curves.of(quantity)
        return float(self.curves.lookup(which, np.array([surface_index]), np.array([0.0]))[0])

    def along_tree(self, result: SearchResult, mask: np.ndarray, quantity: str) -> np.ndarray:
        """The true energy [J] or (``quantity`` "time") time [s] along ``result``'s best paths from its source to
        each ``mask`` cell (to the source, reversed), inf elsewhere: e.g. the energy a least-time range spends."""
        tab = _NO_TABLE
        if self.exact is not None:
            energy, time = self.exact.costs(result.reverse)
            tab = time if quantity == "time" else energy
            if quantity == "battery":
                tab = _exact_battery(energy, time, self.electrical)
        out = _compiled.search().tree_costs(
            self._grid(), result.pred.ravel(), np.ascontiguousarray(mask).ravel(), int(result.source),
            _compiled.Neighbours.of(self.nbr), self._true_curves(quantity), bool(result.reverse), tab,
        )  # fmt: skip
        return out.reshape(self.shape)

    def _grid(self) -> Any:
        """The kernels' :class:`~._compiled.Grid` of this graph: heights, classes, gradient rows."""
        return _compiled.Grid.of(z=self.terrain.heights, classes=self.classes, grad=self.grad)

    def _search_curves(self) -> Any:
        """The kernels' :class:`~._compiled.Curves` of the search weights, with their padded copy."""
        return _compiled.Curves.of(self.curves, weights=self.weights, padded=self.padded)

    def _true_curves(self, quantity: str) -> Any:
        """The kernels' :class:`~._compiled.Curves` of the true energy, battery energy or time per metre."""
        which = self.curves.of(quantity)
        return _compiled.Curves.of(self.curves, weights=which, padded=_NO_PADDED)

    def node_of(self, point: Point, what: str) -> tuple[Cell, int]:
        """The cell of ``point`` (an ``(x, y)`` [m] tuple or a :class:`Cell`) and its node index.

        Raises OutOfTerrainError outside the grid, and NoRouteError (reason ``"<what>_impassable"``) on a cell
        that cannot be entered.
        """
        try:
            cell = self.terrain.resolve(point)
        except ImpassableError as exc:
            raise NoRouteError(f"{what} is on an impassable cell: {exc}", f"{what}_impassable") from None
        return cell, cell.row * self.shape[1] + cell.col

    def for_objective(self, objective: str, time_cost_w: float | None = None) -> GridGraph:
        """The same graph (terrain, robot, surfaces, sampled costs, neighbours) searched for another objective,
        without sampling the costs again; ``self`` when nothing changes."""
        time_cost_w = check_objective(objective, time_cost_w)
        if objective == self.objective and time_cost_w == self.time_cost_w:
            return self
        return _assemble(
            self.terrain,
            self.robot,
            self.nbr,
            self.classes,
            self.surfaces,
            self.curves,
            objective,
            time_cost_w,
            self.clear,
            self.edge_cost,
            self.grad,
            self.exact,
            None if self.query is None else self.query.for_objective(objective, time_cost_w),
        )

    def route(
        self,
        start: Point,
        goal: Point,
        *,
        battery: Battery | None = None,
        max_settled: int = MAX_SETTLED,
    ) -> Route:
        """The least-cost route from ``start`` to ``goal`` on this graph (exact: A* with an admissible heuristic).

        Parameters
        ----------
        start, goal : an ``(x, y)`` tuple of map coordinates [m], or a :class:`Cell` (row, col).
        battery : a :class:`Battery`; the route then reports the fraction used, where it runs out, and the point
            of no return (the last vertex from which the start can still be reached on what is left), searched on
            :meth:`for_objective` ("energy") of this graph whatever its objective.
        max_settled : stop with SearchLimitError after settling this many cells (a service's per-query limit).

        Raises
        ------
        OutOfTerrainError, NoRouteError (with a reason), SearchLimitError, PlannerError.
        """
        from .route import route_on  # route.py builds on this module; imported here to keep the import one-way

        return route_on(self, start, goal, battery=battery, max_settled=max_settled)

    def reach(
        self,
        start: Point,
        battery: Battery | None = None,
        *,
        max_duration_s: float | None = None,
        round_trip: bool = False,
        max_settled: int = MAX_SETTLED,
    ) -> Range:
        """Cells the robot can reach from ``start`` on ``battery`` (least energy), or within ``max_duration_s``
        (least time: an isochrone), one way or (``round_trip``) out and back; searched on
        :meth:`for_objective` of this graph for that objective. See :func:`hexcot.planner.reachable`."""
        from .reach import range_on  # reach.py builds on this module; imported here to keep the import one-way

        return range_on(
            self, start, battery, max_duration_s=max_duration_s, round_trip=round_trip, max_settled=max_settled
        )


def prepare(
    terrain: Terrain | str | os.PathLike[str],
    query: Query | None = None,
    *,
    robot: RobotParams | CotTable | str | None = None,
    surface: Surface | str | None = None,
    objective: str | None = None,
    time_cost_w: float | None = None,
    connectivity: int | None = None,
    edge_cost: EdgeCost | None = None,
    regen: bool | None = None,
    table: CotTable | None = None,
    electrical: ElectricalModel | None = None,
    idle_power_w: float | None = None,
) -> GridGraph:
    """Build the :class:`GridGraph` of a terrain once, to search it often (:meth:`GridGraph.route`,
    :meth:`GridGraph.reach`).

    Parameters
    ----------
    terrain : :class:`hexcot.planner.Terrain`, or a terrain file or sample terrain's name (:func:`load_terrain`).
    query : a :class:`hexcot.planner.Query`: the settings below in one value. Give it or the keywords, not both.
    robot : :class:`hexcot.costmodel.RobotParams`, a COT table, or a robot's name (a preset or a catalogued
        robot); default the COT table's robot (the paper's).
    surface : :class:`hexcot.costmodel.Surface` or a surface preset's name for every cell; default the terrain's
        own surface layers, or ``Surface(mu=0.5, k_s=100)`` where it has none.
    objective : ``"energy"`` (default: the legs' work), ``"battery"`` (what the battery pays under the robot's
        electrical model), ``"time"``, or ``"mix"``: energy + ``time_cost_w`` [W] x time.
    time_cost_w : the price of time for ``"mix"``. [W]
    connectivity : 4, 8, 16 (default) or 32 neighbours.
    edge_cost : a vectorised ``f(run, rise, mu, k_s) -> (energy_j, duration_s)`` instead of the COT table;
        ``np.inf`` marks an impassable step.
    regen : credit braking work on descents (default False: a battery that cannot take energy back).
    table : a :class:`hexcot.costmodel.CotTable` (default the robot's shipped one); it must be the robot's.
    electrical : the robot's :class:`hexcot.costmodel.ElectricalModel` (default a named robot's own, else none:
        energies are then the legs' mechanical work, as in the paper).
    idle_power_w : overrides the electrical model's idle power [W].

    Raises
    ------
    PlannerError on a bad setting (the message names it), e.g. a table built for another robot.
    """
    q = as_query(
        query,
        {
            "robot": robot,
            "surface": surface,
            "objective": objective,
            "time_cost_w": time_cost_w,
            "connectivity": connectivity,
            "edge_cost": edge_cost,
            "regen": regen,
            "table": table,
            "electrical": electrical,
            "idle_power_w": idle_power_w,
        },
    )
    return prepare_query(_terrain(terrain), q)


def prepare_query(terrain: Terrain, q: Query) -> GridGraph:
    """:func:`prepare` for a terrain and a checked :class:`Query`."""
    if q.edge_cost is None:
        assert q.table is not None  # Query.of gives the table's cost a table
        edge_cost: Any = TableEdgeCost(q.table, q.robot, regen=q.regen)
        max_grade = edge_cost.max_grade
    else:
        edge_cost = q.edge_cost
        max_grade = traits_of(edge_cost).max_grade
    cls, surfaces = surface_classes(terrain, q.surface, DEFAULT_SURFACE)
    curves = _sample(edge_cost, surfaces, max_grade, q.regen)
    if q.electrical is not None:
        curves = battery_curves(curves, edge_cost, q.electrical, q.robot)
    nbr = neighbour_table(q.connectivity, terrain.dx, terrain.dy)
    grad = cell_gradients(terrain) if curves.anisotropic else np.zeros((1, 2))
    exact = None
    if not isinstance(edge_cost, TableEdgeCost) and not traits_of(edge_cost).sampled:
        # a custom cost is priced on every edge exactly (planner.edges), unless it asks to be sampled
        n_cross = curves.energy.shape[2]
        exact = ExactCosts(
            edge_cost, terrain.heights, cls, tuple(surfaces), nbr, grad, curves.anisotropic, -curves.grade0,
            (n_cross - 1) * curves.cross_step,
        )  # fmt: skip
    return _assemble(
        terrain, q.robot, nbr, cls, tuple(surfaces), curves, q.objective, q.time_cost_w, _clear_cells(cls, nbr),
        edge_cost, grad, exact, q,
    )  # fmt: skip


def _terrain(terrain) -> Terrain:
    """A Terrain, or one loaded from a file or a sample terrain's name; PlannerError for anything else."""
    if isinstance(terrain, Terrain):
        return terrain
    if isinstance(terrain, (str, os.PathLike)):
        from .io import load_terrain

        return load_terrain(terrain)
    if isinstance(terrain, GridGraph):
        raise PlannerError("'terrain' is a prepared GridGraph: call its .route() / .reach() instead")
    raise PlannerError(f"'terrain' must be a Terrain, a terrain file or a sample terrain's name: {terrain!r}"[:300])


def cell_gradients(terrain: Terrain) -> np.ndarray:
    """Each cell's height gradient as (H*W, 2) rows (dz/dx, dz/dy) [m/m], x east, y north: Horn's
    (:func:`hexcot.planner.slopes.gradient_rows`), 0 on impassable cells (no move crosses them). The search
    projects the share-weighted mean gradient under a move on the move's right-hand normal
    (:attr:`NeighbourTable.cross_weights`): the cross grade, > 0 when the ground rises to the right of the move;
    the costs use its magnitude (left and right mirror each other)."""
    from .slopes import gradient_rows

    grad = gradient_rows(terrain, 0.0)
    grad.setflags(write=False)
    return grad


def cross_grades(graph: GridGraph, nodes: np.ndarray, moves: np.ndarray) -> np.ndarray:
    """The cross-slope grade [m/m] under move ``moves[i]`` from node ``nodes[i]`` (as the search computes it);
    0 for a graph whose costs ignore the cross-slope."""
    nodes = np.asarray(nodes, dtype=np.int64)
    moves = np.asarray(moves, dtype=np.int64)
    if not graph.curves.anisotropic:
        return np.zeros(nodes.shape)
    W = graph.shape[1]
    nb = graph.nbr
    return cross_grades_of(graph.grad, nb, W, nodes, moves)


def cross_grades_of(grad: np.ndarray, nb: NeighbourTable, W: int, nodes: np.ndarray, moves: np.ndarray) -> np.ndarray:
    """:func:`cross_grades` from the per-cell gradient rows ``grad`` (:func:`cell_gradients`) of a grid W wide."""
    cells = nb.cells[moves]  # (n, M, 2)
    idx = (nodes // W)[:, None] + cells[:, :, 0], (nodes % W)[:, None] + cells[:, :, 1]
    idx = idx[0] * W + idx[1]
    g = grad[idx]  # padded entries are the start cell itself, with zero weight
    return np.einsum("nmi,nmi->n", nb.cross_weights[moves], g)


def _assemble(
    terrain,
    robot: RobotParams,
    nbr: NeighbourTable,
    cls: np.ndarray,
    surfaces: tuple,
    curves: CostCurves,
    objective: str,
    time_cost_w: float | None,
    clear: np.ndarray,
    edge_cost,
    grad: np.ndarray,
    exact: ExactCosts | None = None,
    query: Query | None = None,
) -> GridGraph:
    """The GridGraph for one objective: search weights, potential and the A* rate, from the sampled curves, or
    from the exact per-edge costs of a custom cost (``exact``), whose forward edge table it makes here."""
    weights = curves.weights(objective, time_cost_w)
    potential = robot.mass * G if objective in ("energy", "battery", "mix") else 0.0
    table = None
    electrical = None if query is None else query.electrical
    if exact is not None:
        table, true = _exact_weights(exact, objective, time_cost_w, potential, False, robot, electrical)
        # every edge's reweighted weight is >= rate * its run, and runs add up to at least the straight line
        per_m = table.reshape(-1, nbr.run.size) / nbr.run[None, :]
        h_rate = float(per_m.min()) if np.isfinite(per_m).any() else 0.0
        nonnegative = not bool((true < 0).any())
    else:
        # The kernel subtracts potential * rise per edge; per horizontal metre that is potential * grade, and with
        # shares summing to 1 the reweighted cost of any edge is >= run * min over classes and grades of this:
        grades = curves.grade0 + curves.step * np.arange(weights.shape[1])
        # the least of weights - potential * grade over the finite ones, where, and whether every weight is >= 0:
        # with several classes compiled (planner._sampling, without numpy's (C, n, m) temporaries); one surface
        # keeps numpy (same numbers), so a one-surface prepare needs no kernel beyond the search's
        checks: Any = _compiled.sampling() if weights.shape[0] > 1 else _NumpyChecks
        worst, c, i, j, nonneg = checks.reweighted_min(weights, grades, float(potential))
        if worst < -1e-6 * max(potential, 1e-300):
            raise _below_gravity(
                worst, float(grades[i]), float(j * curves.cross_step) if curves.anisotropic else None,
                surfaces[c], robot,
            )  # fmt: skip
        h_rate = max(worst, 0.0)
        nonnegative = bool(nonneg)
    graph = GridGraph(
        terrain,
        robot,
        nbr,
        cls,
        surfaces,
        curves,
        objective,
        time_cost_w,
        weights,
        potential,
        h_rate,
        clear,
        nonnegative,
        edge_cost,
        grad,
        _compiled.search()._padded(weights),
        exact,
        query,
    )
    if table is not None:
        graph.tables[False] = table
    return graph


class _NumpyChecks:
    """:func:`planner._sampling.reweighted_min` in numpy (temporaries of the curves' size: for one surface)."""

    @staticmethod
    def reweighted_min(weights: np.ndarray, grades: np.ndarray, potential: float) -> tuple[float, int, int, int, bool]:
        reweighted = weights - potential * grades[None, :, None]
        finite = np.isfinite(reweighted)
        worst = float(reweighted[finite].min()) if finite.any() else 0.0
        c, i, j = np.unravel_index(np.argmin(np.where(finite, reweighted, np.inf)), reweighted.shape)
        return worst, int(c), int(i), int(j), bool(np.all(weights[np.isfinite(weights)] >= 0))


def _below_gravity(worst: float, grade: float, cross: float | None, surface, robot: RobotParams) -> PlannerError:
    """The error for a cost below m g rise (the reweighted search weight ``worst`` < 0, per horizontal metre),
    naming where: the along-path grade (a climb or a descent), the cross grade, the surface."""
    where = f"grade {grade:+.4g}" + (f", cross grade {cross:.4g}" if cross else "")
    where += f", surface mu {surface.mu:g}, k_s {surface.k_s:g} N/m"
    if grade < 0:
        what = f"recovers more energy on a descent ({where}) than the height it releases"
    elif grade > 0:
        what = (
            f"costs less on a climb ({where}) than the work against gravity m g dz (robot mass "
            f"{robot.mass:g} kg: was the cost made for this robot?)"
        )
    else:
        what = f"is negative on level ground ({where})"
    return PlannerError(
        f"'edge_cost' {what}: {worst:.3g} J per horizontal metre after removing m g dz; exact search needs "
        "energy >= m g dz on every edge"
    )


def _exact_battery(energy: np.ndarray, time: np.ndarray, model: Any) -> np.ndarray:
    """A custom cost's battery energy per edge: energy / eta + P_idle x time (a scalar drivetrain; a motor model
    needs the table), the legs' energy itself without a model; inf where either is."""
    if model is None:
        return energy
    both = np.isfinite(energy) & np.isfinite(time)
    out = energy / model.drivetrain_efficiency
    if model.idle_power_w > 0:
        out = out + model.idle_power_w * np.where(both, time, 0.0)
    return np.where(both, out, np.inf)


def _exact_weights(
    exact: ExactCosts,
    objective: str,
    time_cost_w,
    potential: float,
    reverse: bool,
    robot: RobotParams,
    electrical: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(the search weight of every edge from the exact costs, reweighted by the potential and checked >= 0 up to
    rounding, then clamped at 0 as the kernel does; the true cost of every edge for the objective)."""
    energy, time = exact.costs(reverse)
    if objective == "energy":
        true = energy
    elif objective == "battery":
        true = _exact_battery(energy, time, electrical)
    elif objective == "time":
        true = time
    else:
        both = np.isfinite(energy) & np.isfinite(time)
        true = np.where(both, energy + time_cost_w * np.where(both, time, 0.0), np.inf)
    if not potential:
        return true, true
    rise = exact.rise(reverse)
    w = true - potential * rise
    K = exact.nbr.offsets.shape[0]
    run = exact.nbr.run.astype(float)
    per_m = (w.reshape(-1, K) / run[None, :]).ravel()  # inf stays inf (no edge)
    worst = float(per_m.min()) if per_m.size else 0.0
    if worst < -1e-6 * potential:
        e = int(np.argmin(per_m))
        u, k = divmod(e, K)
        grade = float(rise[e] / run[k])
        r, c = divmod(u, exact.heights.shape[1])
        surface = exact.surfaces[int(exact.classes[r, c])]
        raise _below_gravity(worst, grade, None, surface, robot)
    w = np.maximum(w, 0.0)
    w.setflags(write=False)
    return w, true


def _clear_cells(cls: np.ndarray, nbr: NeighbourTable) -> np.ndarray:
    """Cells whose whole move neighbourhood (radius = the longest move) lies inside the grid and is passable.

    A count of impassable cells (outside the grid counts as impassable) in each (2r+1)^2 window, from an
    integral image: exact integers, the same answer as scipy.ndimage's minimum_filter without importing scipy
    (0.15 s of a one-shot ``hexcot plan``)."""
    radius = int(np.abs(nbr.offsets).max())
    H, W = cls.shape
    bad = np.ones((H + 2 * radius, W + 2 * radius), dtype=np.int64)
    bad[radius : radius + H, radius : radius + W] = cls < 0
    integral = np.zeros((bad.shape[0] + 1, bad.shape[1] + 1), dtype=np.int64)
    np.cumsum(np.cumsum(bad, axis=0), axis=1, out=integral[1:, 1:])
    n = 2 * radius + 1
    count = integral[n:, n:] - integral[:-n, n:] - integral[n:, :-n] + integral[:-n, :-n]
    ok = count == 0
    ok.setflags(write=False)
    return ok


def _sample(edge_cost, surfaces, max_grade, regen):
    if regen and isinstance(edge_cost, TableEdgeCost):
        # Regenerating energy may be negative on descents; the search reweights it (never below -m g dz).
        return _sample_signed(edge_cost, surfaces, max_grade)
    return sample_curves(edge_cost, surfaces, max_grade)


def _sample_signed(edge_cost, surfaces, max_grade):
    wrapped = _Shifted(edge_cost)
    c = sample_curves(wrapped, surfaces, max_grade)
    grades = c.grade0 + c.step * np.arange(c.energy.shape[1])
    energy = c.energy + wrapped.shift * grades[None, :, None]
    energy.setflags(write=False)
    return CostCurves(c.grade0, c.step, energy, c.time, c.surfaces, c.cross_step)


class _Shifted:
    """Subtracts m g * rise from an energy (>= 0 by energy conservation: braking recovers at most the potential
    energy released) so that sampling, which requires costs >= 0, accepts a regenerating cost."""

    def __init__(self, inner):
        self.inner = inner
        self.shift = inner.robot.mass * G
        traits = traits_of(inner)
        self.anisotropic = traits.anisotropic
        self.max_incline = traits.max_incline

    def __call__(self, run, rise, mu, k_s, **cross):
        e, t = self.inner(run, rise, mu, k_s, **cross)
        e = np.asarray(e, dtype=float) - self.shift * np.asarray(rise, dtype=float)
        return np.where(np.isfinite(e), np.maximum(e, 0.0), np.inf), t
