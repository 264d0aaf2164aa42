"""One way to ask: :class:`Query`, what a route, range, mission or study is asked on besides its points.

A query names the robot and its COT table (one object: a table knows its robot), the surface, the objective, the
connectivity and regeneration. It is a frozen, hashable value, so a front end can key a cache of prepared graphs
on it (two queries that are equal prepare the same graph). Names resolve wherever a value is taken: a robot preset
or a catalogued robot by name, a surface preset by name (:func:`Query.of`); the module functions
(:func:`~hexcot.planner.plan_route`, :func:`~hexcot.planner.reachable`, :func:`~hexcot.planner.plan_mission`,
:func:`~hexcot.planner.prepare`) take a query or the same settings as keywords.

Examples
--------
>>> from hexcot.planner import Query
>>> q = Query.of(robot="heavy-60g", surface="concrete", objective="time")
>>> q
Query(robot='heavy-60g', surface=Surface(mu=0.8, k_s=100000.0), objective='time', connectivity=16)
>>> q.robot.mass, q.surface.mu
(0.06, 0.8)
>>> q == Query.of(robot="heavy-60g", surface="concrete", objective="time")
True
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.errors import HexcotError
from hexcot.costmodel.params import ROBOT_PRESETS, RobotParams, Surface, surface_preset
from hexcot.costmodel.table import CotTable

from .costs import EdgeCost, check_objective
from .errors import PlannerError
from .neighbours import DEFAULT_CONNECTIVITY, check_connectivity

SETTINGS = (
    "robot",
    "table",
    "surface",
    "objective",
    "time_cost_w",
    "connectivity",
    "regen",
    "edge_cost",
    "electrical",
    "idle_power_w",
)
"""The keywords :meth:`Query.of` takes, which the module functions accept in place of a query."""


@dataclass(frozen=True)
class Query:
    """What a query is asked on besides its points. Build it with :meth:`Query.of` (which resolves names and
    checks every value); equal queries prepare the same graph.

    Attributes
    ----------
    robot : the robot's parameters (the table's robot for the table's cost).
    robot_name : its preset or catalogue name, when it was given by name or is a preset (labels only).
    table : the robot's COT table (None with a custom ``edge_cost``); compared by its checksum and its reading
        (:attr:`~hexcot.costmodel.table.CotTable.interpolation`).
    surface : one surface for every cell, or None: the terrain's own surface layers (or the default surface).
    objective : ``"energy"`` (the legs' work), ``"battery"`` (what the battery pays: the electrical model's chain),
        ``"time"`` or ``"mix"`` (energy + ``time_cost_w`` [W] x time).
    time_cost_w : the price of time for ``"mix"`` [W]; None otherwise.
    electrical : the robot's :class:`~hexcot.costmodel.ElectricalModel` (motors, electronics), or None: every
        energy is then the legs' mechanical work, as in the paper (``"battery"`` equals ``"energy"``).
    connectivity : 4, 8, 16 or 32 neighbours.
    regen : credit braking work on descents.
    edge_cost : a custom vectorised edge cost (compared by identity), or None for the table's.
    """

    robot: RobotParams
    table: CotTable | None = field(default=None, compare=False, repr=False)
    surface: Surface | None = None
    objective: str = "energy"
    time_cost_w: float | None = None
    connectivity: int = DEFAULT_CONNECTIVITY
    regen: bool = False
    edge_cost: EdgeCost | None = field(default=None, repr=False)
    robot_name: str | None = field(default=None, compare=False)
    electrical: ElectricalModel | None = None
    table_checksum: str | None = field(default=None, repr=False)

    @classmethod
    def of(
        cls,
        *,
        robot: RobotParams | CotTable | str | None = None,
        table: CotTable | None = None,
        surface: Surface | str | None = None,
        objective: str = "energy",
        time_cost_w: float | None = None,
        connectivity: int = DEFAULT_CONNECTIVITY,
        regen: bool = False,
        edge_cost: EdgeCost | None = None,
        electrical: ElectricalModel | None = None,
        idle_power_w: float | None = None,
    ) -> Query:
        """A checked query from settings, resolving names.

        Parameters
        ----------
        robot : :class:`~hexcot.costmodel.RobotParams`, a :class:`~hexcot.costmodel.CotTable` (its robot), or a
            name: a preset (``"paper-30g"``, ``"heavy-60g"``: its shipped table) or a robot added to the CLI's
            catalogue (``hexcot robot add``; its table must be built). Default: the table's robot, else the
            paper's.
        table : the robot's table (default: the robot's shipped or catalogued table, else the shipped one).
        surface : :class:`~hexcot.costmodel.Surface`, a preset name (``"grass"``; ``hexcot surfaces``), or None.
        objective, time_cost_w, connectivity, regen, edge_cost : as for :func:`hexcot.planner.prepare`.
        electrical : the robot's electrical model (default: the named robot's, if it has one; else none).
        idle_power_w : overrides the electrical model's idle power [W] (a model with only that, drivetrain
            efficiency 1, when there is none).

        Raises
        ------
        PlannerError naming the setting, the rule and the value.
        """
        time_cost_w = check_objective(objective, time_cost_w)
        connectivity = check_connectivity(connectivity)
        if not isinstance(regen, bool):
            raise PlannerError(f"'regen' must be true or false: {regen!r}")
        name = None
        if isinstance(robot, CotTable):
            if table is not None and table is not robot:
                raise PlannerError("give the table as 'robot' or as 'table', not two different tables")
            table, robot = robot, None
        if isinstance(robot, str):
            name = robot
            params, named_table, named_electrical = _named_robot(robot, need_table=edge_cost is None and table is None)
            robot, table = params, table if table is not None else named_table
            electrical = named_electrical if electrical is None else electrical
        elif robot is not None and not isinstance(robot, RobotParams):
            raise PlannerError(
                f"'robot' must be RobotParams, a COT table or a robot's name (e.g. {sorted(ROBOT_PRESETS)}): {robot!r}"[
                    :300
                ]
            )
        if edge_cost is None:
            if table is None:
                table = _table_for(robot)
            if not isinstance(table, CotTable):
                raise PlannerError(f"'table' must be a CotTable: {table!r}"[:300])
            robot = table.robot if robot is None else robot
            if robot != table.robot:
                raise PlannerError(
                    "the COT table was built for another robot; build one for this robot with "
                    "'hexcot table build --robot-file ROBOT.json --out TABLE.npz' and pass it as 'table'"
                )
        else:
            if not callable(edge_cost):
                raise PlannerError(
                    f"'edge_cost' must be callable f(run, rise, mu, k_s) -> (energy_j, duration_s): {edge_cost!r}"
                )
            robot = (table.robot if table is not None else RobotParams()) if robot is None else robot
            table = None
        if name is None:
            name = next((p.name for p in ROBOT_PRESETS.values() if p.params == robot), None)
        electrical = _electrical(electrical, idle_power_w)
        if electrical is not None and electrical.motor is not None and edge_cost is not None:
            raise PlannerError(
                "a motor model reads the COT table's torques: it needs the table's cost, not a custom 'edge_cost' "
                "(give the drivetrain as 'efficiency' instead)"
            )
        return cls(
            robot=robot,
            table=table,
            surface=_surface(surface),
            objective=objective,
            time_cost_w=time_cost_w,
            connectivity=connectivity,
            regen=regen,
            edge_cost=edge_cost,
            robot_name=name,
            electrical=electrical,
            # the reading is part of the table's identity: the same data read two ways price differently
            table_checksum=None if table is None else f"{table.metadata.get('checksum')}/{table.interpolation}",
        )

    def __repr__(self) -> str:
        robot = repr(self.robot_name) if self.robot_name is not None else f"RobotParams(mass={self.robot.mass:g}, ...)"
        parts = [f"robot={robot}", f"surface={self.surface!r}", f"objective={self.objective!r}"]
        if self.time_cost_w is not None:
            parts.append(f"time_cost_w={self.time_cost_w!r}")
        parts.append(f"connectivity={self.connectivity}")
        if self.regen:
            parts.append("regen=True")
        if self.electrical is not None:
            parts.append(f"electrical={self.electrical!r}")
        if self.edge_cost is not None:
            parts.append(f"edge_cost={getattr(self.edge_cost, '__name__', type(self.edge_cost).__name__)}")
        return f"Query({', '.join(parts)})"

    def with_(self, **changes: Any) -> Query:
        """A copy of the query with some settings changed (checked again, as by :meth:`of`)."""
        unknown = sorted(set(changes) - set(SETTINGS))
        if unknown:
            raise PlannerError(f"unknown query setting(s) {unknown}; valid: {list(SETTINGS)}")
        current: dict[str, Any] = {k: getattr(self, k) for k in SETTINGS if k != "idle_power_w"}
        if "robot" in changes and "table" not in changes:
            current["table"] = None  # another robot: its own table (and its own electrical model)
            current["electrical"] = changes.get("electrical")
        elif self.robot_name is not None:
            current["robot"] = self.robot_name  # keeps the name for labels (the table is kept too)
        return Query.of(**{**current, **changes})

    def for_objective(self, objective: str, time_cost_w: float | None = None) -> Query:
        """The same query for another objective (what a battery's way-back search uses)."""
        return replace(self, objective=objective, time_cost_w=check_objective(objective, time_cost_w))

    def to_dict(self) -> dict:
        """The query's settings as JSON-able values (units in the names)."""
        return {
            "robot": self.robot_name,
            "robot_params": self.robot.to_dict(),
            "surface": None if self.surface is None else {"mu": self.surface.mu, "k_s_n_per_m": self.surface.k_s},
            "objective": self.objective,
            "time_cost_w": self.time_cost_w,
            "connectivity": self.connectivity,
            "regen": self.regen,
            "edge_cost": None if self.edge_cost is None else getattr(self.edge_cost, "__name__", "custom"),
            "electrical": None if self.electrical is None else self.electrical.to_dict(),
        }

    @property
    def budget_objective(self) -> str:
        """The objective a battery's budget is spent in: "battery" with an electrical model, else "energy"."""
        return "battery" if self.electrical is not None else "energy"


def as_query(query: Query | None, settings: dict[str, Any]) -> Query:
    """``query`` itself, or a :class:`Query` made of the keyword ``settings`` (not both); a setting that is None
    is not given (:meth:`Query.of`'s default)."""
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise PlannerError(f"unknown setting(s) {unknown}; valid: {list(SETTINGS)}")
    given = {k: v for k, v in settings.items() if v is not None}
    if query is None:
        return Query.of(**given)
    if not isinstance(query, Query):
        raise PlannerError(f"'query' must be a Query (hexcot.planner.Query.of(...)): {query!r}"[:300])
    if given:
        raise PlannerError(f"give the settings in 'query' or as keywords, not both: {sorted(given)}")
    return query


def _surface(surface: Surface | str | None) -> Surface | None:
    if surface is None or isinstance(surface, Surface):
        return surface
    if isinstance(surface, str):
        try:
            return surface_preset(surface)
        except HexcotError as exc:
            raise PlannerError(f"'surface': {exc}") from None
    raise PlannerError(f"'surface' must be a Surface or a surface preset's name: {surface!r}"[:300])


def _electrical(electrical: Any, idle_power_w: float | None) -> ElectricalModel | None:
    """The query's electrical model: ``electrical`` (checked), with ``idle_power_w`` overriding its idle power."""
    if electrical is not None and not isinstance(electrical, ElectricalModel):
        raise PlannerError(f"'electrical' must be an ElectricalModel or None: {electrical!r}"[:300])
    if idle_power_w is None:
        return electrical
    try:
        if electrical is None:
            return ElectricalModel(idle_power_w=idle_power_w, provenance=(("idle_power_w", "given"),))
        return electrical.with_idle_power(idle_power_w)
    except HexcotError as exc:
        raise PlannerError(str(exc)) from None


def _table_for(robot: RobotParams | None) -> CotTable:
    """The table for ``robot`` without building one: the shipped default (robot None or the paper's), another
    shipped table built for it, or PlannerError saying how to build one."""
    from .graph import default_table

    table = default_table()
    if robot is None or robot == table.robot:
        return table
    from hexcot.costmodel.catalog import bundled_tables

    from .graph import _load_table

    for path in bundled_tables()[1:]:
        candidate = _load_table(path)
        if candidate.robot == robot:
            return candidate
    raise PlannerError(
        "no COT table for this robot: build one with 'hexcot table build --robot-file ROBOT.json --out "
        "TABLE.npz' (or 'hexcot robot add NAME ROBOT.json' then 'hexcot robot build NAME') and pass it as 'table'"
    )


def _named_robot(name: str, *, need_table: bool) -> tuple[RobotParams, CotTable | None, ElectricalModel | None]:
    """A robot by name: a preset (its shipped table, or the catalogue's once built) or a robot of the CLI's
    catalogue; its table when ``need_table`` (PlannerError naming the command that builds a missing one)."""
    from hexcot.costmodel.catalog import RobotCatalog, default_cache_dir

    catalog = RobotCatalog(default_cache_dir())
    try:
        robot = catalog.get(name)
    except HexcotError as exc:
        raise PlannerError(f"'robot': {exc}") from None
    if not need_table:
        return robot.params, None, robot.electrical
    if catalog.is_bundled(robot):
        from .graph import _load_table

        return robot.params, _load_table(catalog.table_path(robot)), robot.electrical
    try:
        return robot.params, catalog.load_table(robot), robot.electrical
    except HexcotError as exc:
        raise PlannerError(f"'robot': {exc}") from None
