"""Edge costs of the grid graph: a pluggable, vectorised cost function, sampled into per-surface cost curves.

An *edge cost function* is any callable ``f(run, rise, mu, k_s) -> (energy_j, duration_s)`` taking numpy arrays
(horizontal run [m] > 0, rise [m], the surface's mu [-] and k_s [N/m], broadcast together) and returning arrays
of the energy [J] and time [s] to traverse that step; ``np.inf`` means impassable (no edge). A function with the
attribute ``anisotropic = True`` also takes ``cross=``, the cross-slope grade under the edge (|dz| per metre to
the side). The default, :class:`TableEdgeCost`, is the model through the COT table on the plane under the edge:

    along = rise / run,  tan(incline) = hypot(along, cross),  course = atan2(|cross|, along),
    d = hypot(run, rise),  energy = COT(incline, course, mu, k_s) m g d,  time = d / speed(...).

The along-path grade comes from the edge's end heights (so energy >= m g rise holds and the search's
reweighting stays exact); the cross grade from the terrain's gradient (Horn's, :mod:`hexcot.planner.slopes`)
averaged over the cells the edge crosses, which the search computes per move from each cell's gradient
(:func:`hexcot.planner.graph.cross_grades` gives the same number).

How the search prices edges:

- **A custom function** (anything but :class:`TableEdgeCost`) is called on every edge, exactly: once per graph,
  vectorised over all the edges of a move (:mod:`hexcot.planner.edges`), into the edge tables the compiled
  search reads. An edge on one surface costs ``f(run, rise, mu, k_s)`` itself; one across several surfaces the
  sum of its parts, ``f(s run, s rise, mu_c, k_s_c)`` for each surface c with share s of its length. No
  assumption on the function's shape: a jump (GRASS r.walk's at grade -0.2125) or a kink is priced as the
  function says (tests/planner/test_edges.py: the whole cost surface equals a scipy Dijkstra on the exact
  per-edge costs to 1e-9). Grades beyond ``max_grade`` (the function's attribute, default tan(1.2)) are no edge.
  The function is also sampled on a grade grid as below, but only for level-ground figures (``flat_range_m``,
  f at grade 0, a sample); memory: 2 x 8 bytes per move and cell for the costs, 8 more per direction searched;
  time: one call per move and surface part, over all cells at once (a function as slow as the table's
  interpolation, ~1.5 us an edge, takes ~25 s at 1024^2 x 16 moves).
  A function with the attribute ``sampled = True`` opts out: it is sampled and interpolated as the table's is
  (fast to prepare; exact only where it is linear between the 1e-4 grade samples, a jump smoothed over one step).
- **The table's cost** is not called per edge: for each surface in play it is sampled once with run = 1 m, on
  grades (rise / run) and cross grades, and those curves are interpolated (bilinearly) in compiled code. That is
  exact only at the samples: it assumes a cost proportional to length at a fixed plane (the table's is) and
  linear between samples (the table's is not quite: it bends between its nodes), with these errors:
- Sampled costs that ignore the cross-slope: grades every 1e-4. Away from the table's kinks (its nodes every
  0.02 rad, the critical slope) the curves reproduce it to ~1e-9 relative; within one step of a kink the
  interpolation cuts its corner; a jump between two samples would be smoothed over that step (which is why
  custom functions are not sampled).
- The table's anisotropic cost: 5e-4 along x 0.01 across (~190k samples per surface; only the ~40 % within
  :meth:`TableEdgeCost.max_incline` are evaluated, the rest cannot be walked: ~0.02 s). On the fall line
  within 1e-3 of the larger of the cost and the level cost more than 0.01 rad below the limits (measured 1e-5 to
  2.3e-4: the table's default reading bends between its nodes, power over speed), 1 % closer to them; across
  the slope, where walking costs under three times level ground,
  within 1e-4 of the level cost at the median and ~0.2-9 % at the 99th percentile
  (tests/planner/test_costs.py). Next to a critical incline the table's COT soars (to 30x level ground within
  0.01 rad) and the curves blur that rise; a route avoids those edges anyway.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.table import CotTable

from .errors import PlannerError

if TYPE_CHECKING:
    from .terrain import Terrain

DEFAULT_MAX_GRADE = math.tan(1.2)
"""The steepest along-path grade of a custom edge cost without ``max_grade`` (rise / run; 1.2 rad)."""


class EdgeCost(Protocol):
    """An edge cost function: ``f(run, rise, mu, k_s) -> (energy_j, duration_s)`` on numpy arrays broadcast
    together (run [m] > 0, rise [m], mu [-], k_s [N/m]); ``np.inf`` marks an impassable step. Any function of
    four arrays is one (a ``def`` or a lambda); see the module docstring for how the search prices it.

    Optional attributes, read by :func:`traits_of` only (a function without them gets the default):

    anisotropic : bool, default False
        The cost depends on the cross-slope: it is also called with ``cross=``, the cross-slope grade under the
        edge (|dz| per metre to the side).
    max_grade : float, default :data:`DEFAULT_MAX_GRADE`
        The steepest along-path grade (rise / run) the graph holds edges for; steeper is no edge.
    max_incline : callable ``(mu, k_s) -> rad``, default None
        Of an anisotropic cost: the steepest plane walkable on that surface; sampling skips the planes beyond it.
    sampled : bool, default False
        A custom cost that asks to be sampled on a grade grid and interpolated, as the table's is, instead of
        priced exactly on every edge (fast to prepare, a jump smoothed over one sample step).
    """

    def __call__(
        self, run: np.ndarray, rise: np.ndarray, mu: np.ndarray, k_s: np.ndarray, /
    ) -> tuple[np.ndarray, np.ndarray]:
        """The energy [J] and time [s] of the steps (``np.inf``: impassable)."""


@dataclass(frozen=True)
class EdgeCostTraits:
    """The optional attributes of an :class:`EdgeCost`, with their defaults filled in (:func:`traits_of`)."""

    anisotropic: bool = False
    max_grade: float = DEFAULT_MAX_GRADE
    max_incline: Callable[[float, float], float] | None = None
    sampled: bool = False


def traits_of(edge_cost: Any) -> EdgeCostTraits:
    """The optional attributes of ``edge_cost`` (:class:`EdgeCost`), each its default where it has none; the one
    place they are read. ``max_incline`` counts only for an anisotropic cost."""
    anisotropic = bool(getattr(edge_cost, "anisotropic", False))
    return EdgeCostTraits(
        anisotropic=anisotropic,
        max_grade=float(getattr(edge_cost, "max_grade", DEFAULT_MAX_GRADE)),
        max_incline=getattr(edge_cost, "max_incline", None) if anisotropic else None,
        sampled=bool(getattr(edge_cost, "sampled", False)),
    )


GRADE_STEP = 1e-4
ANISOTROPIC_GRADE_STEP = 5e-4
"""Along-path grade step of the 2-D curves of a cost that depends on the cross-slope too."""
CROSS_STEP = 0.01
"""Cross-slope grade step of those curves (|dz| per metre across the edge)."""
OBJECTIVES = ("energy", "battery", "time", "mix")
"""What a search minimises: the legs' work, the battery's energy (the query's electrical model; the legs' work
without one), time, or energy + ``time_cost_w`` x time."""
MAX_CLASSES = 4096
"""The most distinct (mu, k_s) pairs a per-cell surface layer may have: each is a class with its own curves
(energy, time and the search's padded copy: ~5 MB a class whatever the terrain's size; docs/startup.md)."""


class TableEdgeCost:
    """The default edge cost: the COT table of a robot on the plane under the edge (energy without regeneration
    unless ``regen``).

    The plane has the edge's along-path grade ``rise / run`` (its end heights) and the cross-slope grade
    ``cross`` (the terrain's gradient across the edge): tan(incline) = hypot(rise / run, cross), and the course
    from the uphill fall line is atan2(|cross|, rise / run). Energy = COT(incline, course, mu, k_s) m g d and time =
    d / speed, with d = hypot(run, rise).
    """

    anisotropic = True
    """Takes the cross-slope grade (``cross=``); a plain ``f(run, rise, mu, k_s)`` does not."""

    def __init__(self, table: CotTable, robot: RobotParams, *, regen: bool = False):
        self.table = table
        self.robot = robot
        self.regen = bool(regen)

    @property
    def max_grade(self) -> float:
        """The steepest along-path grade with edges: the tangent of the table's steepest incline."""
        return math.tan(float(self.table.slopes[-1]))

    def max_incline(self, mu: float, k_s: float) -> float:
        """An upper bound of the incline [rad] this surface can be walked on, on any course: the largest critical
        incline at the table's course nodes (the table interpolates linearly between them); < 0 where even
        level ground is impassable. Sampling skips the planes beyond it (all impassable)."""
        return float(np.max(self.table.critical_incline(self.table.courses, mu, k_s)))

    def plane(self, run: np.ndarray, rise: np.ndarray, cross: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(incline, course) of the plane under an edge [rad]: see the class docstring."""
        along = np.asarray(rise, dtype=float) / np.asarray(run, dtype=float)
        cross = np.abs(np.asarray(cross, dtype=float))
        return np.arctan(np.hypot(along, cross)), np.arctan2(cross, along)

    def __call__(self, run, rise, mu, k_s, cross=0.0):
        """The energy [J] and time [s] of the steps, on the planes under them (see the class docstring)."""
        run, rise, mu, k_s, cross = np.broadcast_arrays(
            *(np.asarray(a, dtype=float) for a in (run, rise, mu, k_s, cross))
        )
        d = np.hypot(run, rise)
        incline, course = self.plane(run, rise, cross)
        cot = np.asarray(self.table.cot(incline, course, mu, k_s, regen=self.regen))
        speed = np.asarray(self.table.speed(incline, course, mu, k_s))
        # Energy conservation: climbing dz costs at least m g dz. The table's COT is that plus losses at its grid
        # points, but linear interpolation between coarse points (a table built on a coarse grid) can dip below
        # the concave m g sin(incline) d; the floor restores the bound the exact search relies on (docs/planner.md).
        energy = np.maximum(cot * self.robot.mass * G * d, self.robot.mass * G * rise)
        with np.errstate(divide="ignore"):
            duration = np.where(speed > 0, d / np.where(speed > 0, speed, 1.0), np.inf)
        energy = np.where(np.isfinite(cot), energy, np.inf)
        return energy, duration

    def describe(self) -> dict:
        """What the cost is, as JSON (the table's summary, regeneration)."""
        return {"kind": "cot_table", "regen": self.regen, "table": self.table.info()}


@dataclass(frozen=True)
class CostCurves:
    """Per-surface costs per horizontal metre, sampled on a uniform grade grid.

    Attributes
    ----------
    grade0, step : the along-path grid is grade0 + i * step, i = 0 .. n-1 (grade = rise / run).
    energy : (C, n, m) energy per horizontal metre [J/m] of each surface at along-path grade i and cross-slope
        grade j * cross_step (|dz| per metre across the edge); inf where impassable. m = 1 for a cost that does
        not depend on the cross-slope.
    time : (C, n, m) time per horizontal metre [s/m].
    surfaces : the C surfaces (mu, k_s), in class order.
    cross_step : the cross-slope grid step (1.0, unused, when m = 1).
    battery : (C, n, m) what the battery pays per horizontal metre [J/m] (:func:`battery_curves`), or None
        without an electrical model (the battery then pays the legs' work, ``energy``).
    """

    grade0: float
    step: float
    energy: np.ndarray
    time: np.ndarray
    surfaces: tuple
    cross_step: float = 1.0
    battery: np.ndarray | None = None

    def of(self, quantity: str) -> np.ndarray:
        """The curves of ``quantity``: "energy" (the legs' work), "battery" (``energy`` without a model) or
        "time"."""
        if quantity == "time":
            return self.time
        if quantity == "battery" and self.battery is not None:
            return self.battery
        return self.energy

    @property
    def anisotropic(self) -> bool:
        """The costs depend on the cross-slope (m > 1)."""
        return self.energy.shape[2] > 1

    def weights(self, objective: str, time_cost_w: float | None) -> np.ndarray:
        """The search weight per horizontal metre: energy, battery, time, or energy + time_cost_w * time."""
        if objective in ("energy", "battery", "time"):
            return self.of(objective)
        both = np.isfinite(self.energy) & np.isfinite(self.time)
        out = np.where(both, self.energy + time_cost_w * np.where(both, self.time, 0.0), np.inf)
        out.setflags(write=False)
        return out

    def lookup(self, which: np.ndarray, cls: np.ndarray, grade: np.ndarray, cross=0.0) -> np.ndarray:
        """Bilinear interpolation of curve set ``which`` (C, n, m) at along-path grades and cross-slope grades,
        for classes ``cls`` (numpy, for reporting; the compiled search has its own copy of the same rule): inf
        outside the grid or next to an inf sample."""
        x = (np.asarray(grade, dtype=float) - self.grade0) / self.step
        n, m = which.shape[1], which.shape[2]
        y = np.abs(np.asarray(cross, dtype=float)) / self.cross_step if m > 1 else np.zeros_like(x)
        x, y, c = np.broadcast_arrays(x, y, np.asarray(cls))
        ok = (x >= 0) & (x <= n - 1) & (y <= m - 1)
        i = np.clip(np.floor(x).astype(np.int64), 0, max(n - 2, 0))
        j = np.clip(np.floor(y).astype(np.int64), 0, max(m - 2, 0))
        t = x - i
        u = (y - j) if m > 1 else np.zeros_like(y)
        j1 = np.minimum(j + 1, m - 1)
        with np.errstate(invalid="ignore"):
            a = _lerp(which[c, i, j], which[c, i + 1, j], t)
            b = _lerp(which[c, i, j1], which[c, i + 1, j1], t)
            v = _lerp(a, b, u)
        return np.where(ok & ~np.isnan(v), v, np.inf)


def _lerp(a, b, t):
    """a + t (b - a), the compiled search's arithmetic: on a sample (t = 0 or 1) that sample alone, else inf
    next to an inf (the NaN of inf - inf becomes inf in :meth:`CostCurves.lookup`)."""
    return np.where(t == 0, a, np.where(t == 1, b, a + t * (b - a)))


def check_objective(objective: str, time_cost_w: float | None) -> float | None:
    """``time_cost_w`` as a float for objective ``mix`` (else None); PlannerError naming a bad value."""
    if objective not in OBJECTIVES:
        raise PlannerError(f"'objective' must be one of {list(OBJECTIVES)}: {objective!r}")
    if objective == "mix":
        if (
            time_cost_w is None
            or isinstance(time_cost_w, bool)
            or not (isinstance(time_cost_w, (int, float)) and math.isfinite(time_cost_w) and time_cost_w >= 0)
        ):
            raise PlannerError(f"'time_cost_w' must be a finite number >= 0 [W] for objective 'mix': {time_cost_w!r}")
        return float(time_cost_w)
    return None


def sample_curves(
    edge_cost, surfaces, max_grade: float, step: float | None = None, cross_step: float = CROSS_STEP
) -> CostCurves:
    """Sample ``edge_cost`` per surface on along-path grades -max_grade .. max_grade (run = 1 m) and, for a cost
    that takes the cross-slope (``edge_cost.anisotropic``), on cross-slope grades 0 .. max_grade."""
    traits = traits_of(edge_cost)
    anisotropic = traits.anisotropic
    step = (ANISOTROPIC_GRADE_STEP if anisotropic else GRADE_STEP) if step is None else step
    n = int(math.floor(max_grade / step))
    grades = np.arange(-n, n + 1) * step
    crosses = np.arange(int(math.floor(max_grade / cross_step)) + 1) * cross_step if anisotropic else np.zeros(1)
    along, cross = np.meshgrid(grades, crosses, indexing="ij")
    limit = traits.max_incline
    steep = np.hypot(along, cross) if limit is not None else None
    if type(edge_cost) is TableEdgeCost and len(surfaces) > 1 and limit is not None and steep is not None:
        # several classes (a surface layer): all at once, the same bits; one surface keeps the per-surface path
        energy, time = _sample_table(edge_cost, surfaces, along, cross, steep)
        return CostCurves(float(grades[0]), float(step), energy, time, tuple(surfaces), float(cross_step))
    energy = np.empty((len(surfaces), grades.size, crosses.size))
    time = np.empty_like(energy)
    for c, s in enumerate(surfaces):
        # A cost that bounds its walkable incline is evaluated only on the planes within it (with a margin for
        # rounding); the others are impassable anyway: the curves are the same, at a third of the cost.
        inside = (
            np.ones(along.shape, dtype=bool)
            if limit is None or steep is None
            else steep <= math.tan(limit(s.mu, s.k_s)) * 1.000001
        )
        a = along[inside]
        args = (np.ones_like(a), a, np.full_like(a, s.mu), np.full_like(a, s.k_s))
        e, t = edge_cost(*args, cross=cross[inside]) if anisotropic else edge_cost(*args)
        e = np.asarray(e, dtype=float)
        t = np.asarray(t, dtype=float)
        if e.shape != a.shape or t.shape != a.shape:
            raise PlannerError("'edge_cost' must return two arrays shaped like its inputs")
        if np.any(np.isnan(e)) or np.any(np.isnan(t)):
            raise PlannerError("'edge_cost' returned NaN; use np.inf for impassable steps")
        if np.any(e < 0) or np.any(t < 0):
            raise PlannerError(
                "'edge_cost' returned a negative cost; exact search needs costs >= 0 "
                "(a regenerating robot's energy must be clipped at 0 for routing)"
            )
        bad = ~(np.isfinite(e) & np.isfinite(t))
        e[bad] = np.inf
        t[bad] = np.inf
        energy[c] = np.inf
        time[c] = np.inf
        energy[c][inside] = e
        time[c][inside] = t
    for a in (energy, time):
        a.setflags(write=False)
    return CostCurves(float(grades[0]), float(step), energy, time, tuple(surfaces), float(cross_step))


def _sample_table(edge_cost: TableEdgeCost, surfaces, along, cross, steep) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sample_curves`' (energy, time) for the table's own cost, all surfaces at once: the same bits as
    calling ``edge_cost`` per surface on the planes within its :meth:`TableEdgeCost.max_incline` (the table's
    :meth:`CotTable.planes` is exactly its per-query interpolation, :mod:`planner._sampling` exactly the
    arithmetic of :meth:`TableEdgeCost.__call__`), at a fraction of the time for many surfaces (a continuous
    surface layer's classes share a few table nodes) and without temporaries of the curves' size."""
    from . import _compiled

    shape = (len(surfaces),) + along.shape
    a = along.ravel()
    run = np.ones_like(a)
    d = np.hypot(run, a)
    incline, course = edge_cost.plane(run, a, cross.ravel())
    lim = np.array([math.tan(edge_cost.max_incline(s.mu, s.k_s)) * 1.000001 for s in surfaces])
    flat_steep = np.ascontiguousarray(steep).ravel()
    mus = np.array([s.mu for s in surfaces], dtype=float)
    kss = np.array([s.k_s for s in surfaces], dtype=float)
    table = edge_cost.table
    quantity = "cot_regen" if edge_cost.regen else "cot"
    time = table.planes("speed", incline, course, mus, kss, key=flat_steep, bound=lim)
    energy = table.planes(quantity, incline, course, mus, kss, key=flat_steep, bound=lim, speed=time)
    n_nan, n_neg = _compiled.sampling().table_curves(energy, time, d, a, flat_steep, lim, edge_cost.robot.mass, G)
    if n_nan:
        raise PlannerError("'edge_cost' returned NaN; use np.inf for impassable steps")
    if n_neg:
        raise PlannerError(
            "'edge_cost' returned a negative cost; exact search needs costs >= 0 "
            "(a regenerating robot's energy must be clipped at 0 for routing)"
        )
    energy = energy.reshape(shape)
    time = time.reshape(shape)
    for arr in (energy, time):
        arr.setflags(write=False)
    return energy, time


def battery_curves(curves: CostCurves, edge_cost: Any, model: ElectricalModel, robot: RobotParams) -> CostCurves:
    """``curves`` with their :attr:`~CostCurves.battery` curves: what the battery pays per horizontal metre under
    ``model`` (:mod:`hexcot.costmodel.electrical`), on the same samples, so the battery search is exact in the
    same sense as the energy search (the same bilinear interpolation of sampled values):

        battery = W_pos / eta - eta_r W_neg + c_cu Q + P_idle t

    per horizontal metre, W_pos the positive leg work of the motor grouping (the curves' own energy, floored at
    m g rise, for a motor shared by the legs or without a motor; the table's ``cot_no_regen_leg`` for one motor per
    leg), W_neg = W_pos - the net work (regeneration only), Q the table's torque-squared integral of the grouping
    times the distance (a motor model only), t the curves' time. Impassable stays impassable (inf)."""
    table_cost = isinstance(edge_cost, TableEdgeCost)
    if model.motor is not None and not table_cost:
        raise PlannerError("a motor model needs the COT table's cost (its torques), not a custom 'edge_cost'")
    regen = table_cost and edge_cost.regen
    grades = curves.grade0 + curves.step * np.arange(curves.energy.shape[1])
    crosses = np.arange(curves.energy.shape[2]) * curves.cross_step
    along, cross = np.meshgrid(grades, crosses, indexing="ij")
    d = np.hypot(1.0, along)
    mg = robot.mass * G

    def plane_values(quantity: str) -> np.ndarray:
        table = edge_cost.table
        incline, course = edge_cost.plane(np.ones(along.size), along.ravel(), cross.ravel())
        lim = np.array([math.tan(edge_cost.max_incline(s.mu, s.k_s)) * 1.000001 for s in curves.surfaces])
        mus = np.array([s.mu for s in curves.surfaces], dtype=float)
        kss = np.array([s.k_s for s in curves.surfaces], dtype=float)
        steep = np.hypot(along, cross).ravel()
        out = table.planes(quantity, incline, course, mus, kss, key=steep, bound=lim)
        return out.reshape((len(curves.surfaces),) + along.shape)

    def legs(quantity: str) -> np.ndarray:
        e = np.maximum(plane_values(quantity) * mg * d, mg * along)
        return np.where(np.isfinite(e), e, np.inf)

    net = curves.energy
    if regen or model.shared_by == "leg":
        pos = legs("cot_no_regen_leg" if model.shared_by == "leg" else "cot")
    else:
        pos = curves.energy
    ok = np.isfinite(pos) & np.isfinite(curves.time)
    with np.errstate(invalid="ignore"):
        out = pos / model.drivetrain_efficiency
        if regen:
            out = out - model.regen_fraction * np.where(ok, np.maximum(pos - net, 0.0), 0.0)
        if model.copper_factor > 0:
            tau2 = plane_values("tau2_leg" if model.shared_by == "leg" else "tau2_shared") * d
            out = out + model.copper_factor * np.where(ok, tau2, 0.0)
        if model.idle_power_w > 0:
            out = out + model.idle_power_w * np.where(ok, curves.time, 0.0)
    out = np.where(ok & np.isfinite(out), out, np.inf)
    out.setflags(write=False)
    return replace(curves, battery=out)


def _distinct_pairs(mu: np.ndarray, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct (mu, k_s) pairs of two 1-D arrays in lexicographic order and each element's pair index: what
    ``np.unique(np.stack([mu, ks], -1), axis=0, return_inverse=True)`` gives, from the codes of each array in one
    integer key (a few 1-D sorts, or one pass over a table of the keys when there are few codes) instead of a
    sort of rows."""
    umu, cmu = np.unique(mu, return_inverse=True)
    uks, cks = np.unique(ks, return_inverse=True)
    key = cmu.ravel().astype(np.int64) * uks.size + cks.ravel()
    span = umu.size * uks.size
    if span <= 4 * key.size + 1024:
        seen = np.zeros(span, dtype=bool)
        seen[key] = True
        ukey = np.flatnonzero(seen)
        index = np.cumsum(seen) - 1
        inv = index[key]
    else:
        ukey, inv = np.unique(key, return_inverse=True)
    return umu[ukey // uks.size], uks[ukey % uks.size], inv.ravel()


def surface_classes(terrain: Terrain, surface: Surface | None, default: Surface) -> tuple[np.ndarray, list[Surface]]:
    """Class map (int32, -1 impassable) and the surfaces of the classes, for a terrain and an optional override.

    ``surface`` given: one uniform surface everywhere. Else the terrain's own layers (a class map with a legend,
    or per-cell mu and k_s arrays, whose distinct pairs become the classes), else ``default``.
    """
    passable = terrain.passable
    if surface is None and terrain.has_surface_layers:
        legend = getattr(terrain, "legend", None)
        if getattr(terrain, "classes", None) is not None and legend:
            keys = sorted(int(k) for k in legend)
            index = {k: i for i, k in enumerate(keys)}
            surfaces = [Surface(mu=float(legend[k]["mu"]), k_s=float(legend[k]["k_s"])) for k in keys]
            cls = np.full(terrain.shape, -1, dtype=np.int32)
            raw = np.asarray(terrain.classes)
            for k, i in index.items():
                cls[(raw == k) & passable] = i
            return cls, surfaces
        layers = terrain.surface_arrays()
        assert layers is not None  # has_surface_layers
        mu, ks = layers
        umu, uks, inv = _distinct_pairs(mu[passable], ks[passable])
        if umu.size > MAX_CLASSES:
            raise PlannerError(
                f"terrain has {umu.size} distinct (mu, k_s) pairs; at most {MAX_CLASSES} are supported, each "
                "with its own cost curves (~5 MB): round the layers (e.g. mu to 0.01, log10 k_s to 0.1) or use a "
                "class map with a legend"
            )
        cls = np.full(terrain.shape, -1, dtype=np.int32)
        cls[passable] = inv.astype(np.int32)
        return cls, [Surface(mu=float(m), k_s=float(k)) for m, k in zip(umu.tolist(), uks.tolist(), strict=True)]
    s = default if surface is None else surface
    cls = np.where(passable, 0, -1).astype(np.int32)
    return cls, [s]
