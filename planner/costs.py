"""Edge costs of the grid graph: a pluggable, vectorised cost function, sampled into per-surface cost curves.

An *edge cost function* is any callable ``f(run, rise, mu, k_s) -> (energy_j, duration_s)`` taking numpy arrays
(horizontal run [m] > 0, rise [m], the surface's mu [-] and k_s [N/m], broadcast together) and returning arrays
of the energy [J] and time [s] to traverse that step; ``np.inf`` means impassable (no edge). The default,
:class:`TableEdgeCost`, is the paper's model through the COT table:

    lambda = atan(rise / run),  d = hypot(run, rise),
    energy = COT(lambda, mu, k_s) m g d,   time = d / speed(lambda, mu, k_s).

The search does not call the function per edge: for each surface in play it samples the function once on a
fine grid of grades (rise / run) with run = 1 m, and interpolates those curves linearly in compiled code. That
assumes a cost proportional to length at a fixed grade (as the table's is) and continuous in the grade. The grade
grid spans the table's slopes with a step of 1e-4. Measured against the table (tests/planner/test_costs.py): away
from the table's kinks (its nodes every 0.02 rad, where the slope of COT changes, and the critical slope) the
curves reproduce it to ~1e-9 relative; within one sample step (1e-4 in grade) of a kink the interpolation cuts
the kink's corner, by at most one step times the curve's steepest change, and the last step below the critical
slope may read as impassable. A custom function with a jump between two samples is smoothed over that step.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.table import CotTable

from .errors import PlannerError

EdgeCost = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""The type of an edge cost function: ``f(run, rise, mu, k_s) -> (energy_j, duration_s)`` on numpy arrays."""

GRADE_STEP = 1e-4
OBJECTIVES = ("energy", "time", "mix")


class TableEdgeCost:
    """The default edge cost: the COT table of a robot (energy without regeneration unless ``regen``)."""

    def __init__(self, table: CotTable, robot: RobotParams, *, regen: bool = False):
        self.table = table
        self.robot = robot
        self.regen = bool(regen)

    @property
    def max_grade(self) -> float:
        return math.tan(float(self.table.slopes[-1]))

    def __call__(self, run, rise, mu, k_s):
        run, rise, mu, k_s = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (run, rise, mu, k_s)))
        lam = np.arctan2(rise, run)
        d = np.hypot(run, rise)
        cot = np.asarray(self.table.cot(lam, mu, k_s, regen=self.regen))
        speed = np.asarray(self.table.speed(lam, mu, k_s))
        energy = cot * self.robot.mass * G * d
        with np.errstate(divide="ignore"):
            duration = np.where(speed > 0, d / np.where(speed > 0, speed, 1.0), np.inf)
        energy = np.where(np.isfinite(cot), energy, np.inf)
        return energy, duration

    def describe(self) -> dict:
        return {"kind": "cot_table", "regen": self.regen, "table": self.table.info()}


@dataclass(frozen=True)
class CostCurves:
    """Per-surface costs per horizontal metre, sampled on a uniform grade grid.

    Attributes
    ----------
    grade0, step : the grid is grade0 + i * step, i = 0 .. n-1 (grade = rise / run).
    energy : (C, n) energy per horizontal metre [J/m] of each surface; inf where impassable.
    time : (C, n) time per horizontal metre [s/m].
    surfaces : the C surfaces (mu, k_s), in class order.
    """

    grade0: float
    step: float
    energy: np.ndarray
    time: np.ndarray
    surfaces: tuple

    def weights(self, objective: str, time_cost_w: float | None) -> np.ndarray:
        """The search weight per horizontal metre: energy, time, or energy + time_cost_w * time."""
        if objective == "energy":
            return self.energy
        if objective == "time":
            return self.time
        both = np.isfinite(self.energy) & np.isfinite(self.time)
        out = np.where(both, self.energy + time_cost_w * np.where(both, self.time, 0.0), np.inf)
        out.setflags(write=False)
        return out

    def lookup(self, which: np.ndarray, cls: np.ndarray, grade: np.ndarray) -> np.ndarray:
        """Linear interpolation of curve set ``which`` (C, n) at grades, for classes ``cls`` (numpy, for
        reporting; the compiled search has its own copy of the same rule)."""
        x = (np.asarray(grade, dtype=float) - self.grade0) / self.step
        n = which.shape[1]
        out = np.full(np.shape(x), np.inf)
        ok = (x >= 0) & (x <= n - 1)
        i = np.clip(np.floor(x).astype(np.int64), 0, n - 2)
        t = x - i
        c = np.asarray(cls)
        a = which[c, i]
        b = which[c, i + 1]
        with np.errstate(invalid="ignore"):
            v = np.where(t == 0, a, (1 - t) * a + t * b)
        return np.where(ok, v, out)


def check_objective(objective, time_cost_w):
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


def sample_curves(edge_cost, surfaces, max_grade: float, step: float = GRADE_STEP) -> CostCurves:
    """Sample ``edge_cost`` per surface on grades -max_grade .. max_grade (run = 1 m)."""
    n = int(math.floor(max_grade / step))
    grades = np.arange(-n, n + 1) * step
    energy = np.empty((len(surfaces), grades.size))
    time = np.empty_like(energy)
    for c, s in enumerate(surfaces):
        e, t = edge_cost(np.ones_like(grades), grades, np.full_like(grades, s.mu), np.full_like(grades, s.k_s))
        e = np.asarray(e, dtype=float)
        t = np.asarray(t, dtype=float)
        if e.shape != grades.shape or t.shape != grades.shape:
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
        energy[c] = e
        time[c] = t
    for a in (energy, time):
        a.setflags(write=False)
    return CostCurves(float(grades[0]), float(step), energy, time, tuple(surfaces))


def surface_classes(terrain, surface: Surface | None, default: Surface):
    """Class map (int32, -1 impassable) and the surfaces of the classes, for a terrain and an optional override.

    ``surface`` given: one uniform surface everywhere. Else the terrain's own layers (a class map with a legend,
    or per-cell mu and k_s arrays, whose distinct pairs become the classes), else ``default``.
    """
    passable = terrain.passable
    if surface is None and terrain.has_surface_layers:
        if getattr(terrain, "classes", None) is not None and getattr(terrain, "legend", None):
            keys = sorted(int(k) for k in terrain.legend)
            index = {k: i for i, k in enumerate(keys)}
            surfaces = [Surface(mu=float(terrain.legend[k]["mu"]), k_s=float(terrain.legend[k]["k_s"])) for k in keys]
            cls = np.full(terrain.shape, -1, dtype=np.int32)
            raw = np.asarray(terrain.classes)
            for k, i in index.items():
                cls[(raw == k) & passable] = i
            return cls, surfaces
        mu, ks = terrain.surface_arrays()
        pairs = np.stack([np.where(passable, mu, np.nan), np.where(passable, ks, np.nan)], axis=-1)
        flat = pairs[passable]
        uniq, inv = np.unique(flat, axis=0, return_inverse=True)
        if len(uniq) > 4096:
            raise PlannerError(
                f"terrain has {len(uniq)} distinct (mu, k_s) pairs; at most 4096 are supported "
                "(use a class map with a legend)"
            )
        cls = np.full(terrain.shape, -1, dtype=np.int32)
        cls[passable] = inv.ravel().astype(np.int32)
        return cls, [Surface(mu=float(m), k_s=float(k)) for m, k in uniq]
    s = default if surface is None else surface
    cls = np.where(passable, 0, -1).astype(np.int32)
    return cls, [s]
