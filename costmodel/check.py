"""How well a COT table agrees with direct simulation: seeded random points of its grid, each simulated.

:func:`check_table` draws points uniformly over incline, course, mu and log k_s within the table's axes, simulates
each with the table's robot and numerical options (the same kernel and summary as the build), bisects the
critical incline of each point's (course, mu, k_s) on the simulator by the build's own rule, and compares:

* COT (without regeneration, as the planner reads it) and speed where both the table and the simulator find the
  point feasible: ``|table - sim| / max(sim, floor)``, the COT floor 0.03 (about half the level-ground COT, so
  that near-zero downhill values are not magnified), the speed floor 5 % of the robot's nominal speed (about its
  speed at the critical slope, where the speed falls towards zero);
* the critical incline interpolated by the table against the one bisected at the point [rad];
* feasibility: a point counts as feasible when the simulator walks it and it is not steeper than the bisected
  critical incline (an isolated gait above it does not count, as in the table); a feasible point read as
  impassable, or the reverse, is a disagreement.

Points within :data:`NEAR_CRITICAL` rad of their critical incline are reported apart ("near"): there the answer
hinges on the critical incline's last digits, and both sides of it are legitimately close calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .table import ARRAY_KEYS, CRITICAL_KEYS, CRITICAL_RESOLUTION, CotTable, _run_rows, bisect_critical

COT_FLOOR = 0.03
"""The COT error is relative to max(simulated COT, this) [-]."""
SPEED_FLOOR_SHARE = 0.05
"""The speed error is relative to max(simulated speed, this share of the robot's nominal speed)."""
NEAR_CRITICAL = 0.005
"""Points within this of their (simulated) critical incline are reported apart [rad]."""


@dataclass(frozen=True)
class TableCheck:
    """The points of a :func:`check_table` run and what the table and the simulator say at each.

    ``points`` is (n x 4): incline, course, mu, k_s [rad, rad, -, N/m]. The per-point arrays (length n) are the
    table's and the simulator's COT (no regeneration) and speed, feasibility, the table's and the simulator's
    critical incline of the point's (course, mu, k_s), and ``near`` (within :data:`NEAR_CRITICAL` of it).
    """

    points: np.ndarray
    cot_table: np.ndarray
    cot_sim: np.ndarray
    speed_table: np.ndarray
    speed_sim: np.ndarray
    feasible_table: np.ndarray
    feasible_sim: np.ndarray
    critical_table: np.ndarray
    critical_sim: np.ndarray
    near: np.ndarray
    speed_floor: float
    seed: int

    @property
    def both(self) -> np.ndarray:
        """Points both sides find feasible (where the COT and speed errors are defined)."""
        return self.feasible_table & self.feasible_sim

    @property
    def cot_error(self) -> np.ndarray:
        """|COT_table - COT_sim| / max(COT_sim, 0.03) where both are feasible, NaN elsewhere."""
        with np.errstate(invalid="ignore"):
            e = np.abs(self.cot_table - self.cot_sim) / np.maximum(self.cot_sim, COT_FLOOR)
        return np.where(self.both, e, np.nan)

    @property
    def cot_signed_error(self) -> np.ndarray:
        """(COT_table - COT_sim) / max(COT_sim, 0.03) where both are feasible, NaN elsewhere."""
        with np.errstate(invalid="ignore"):
            e = (self.cot_table - self.cot_sim) / np.maximum(self.cot_sim, COT_FLOOR)
        return np.where(self.both, e, np.nan)

    @property
    def speed_error(self) -> np.ndarray:
        """|speed_table - speed_sim| / max(speed_sim, speed floor) where both are feasible, NaN elsewhere."""
        e = np.abs(self.speed_table - self.speed_sim) / np.maximum(self.speed_sim, self.speed_floor)
        return np.where(self.both, e, np.nan)

    @property
    def critical_error(self) -> np.ndarray:
        """|critical incline of the table - simulated| [rad], per point's column."""
        return np.abs(self.critical_table - self.critical_sim)

    def summary(self) -> dict:
        """JSON-able figures: per group ("far": beyond the band around the critical incline, "near": within it),
        the number of points, of points feasible on both sides, the p50/p95/max of the COT and speed errors, the
        feasibility disagreements, and the worst COT point; the critical-incline error over all points."""
        out = {
            "points": int(self.points.shape[0]),
            "seed": self.seed,
            "near_band_rad": NEAR_CRITICAL,
            "cot_floor": COT_FLOOR,
            "speed_floor_mps": self.speed_floor,
            "critical_incline_error_rad": _percentiles(self.critical_error),
        }
        cot_e = self.cot_error
        signed = self.cot_signed_error
        speed_e = self.speed_error
        for name, sel in (("far", ~self.near), ("near", self.near)):
            idx = np.flatnonzero(sel)
            group = {
                "points": int(idx.size),
                "both_feasible": int(np.sum(self.both[idx])),
                "cot_error": _percentiles(cot_e[idx]),
                "speed_error": _percentiles(speed_e[idx]),
                "feasible_read_as_impassable": int(np.sum(self.feasible_sim[idx] & ~self.feasible_table[idx])),
                "impassable_read_as_feasible": int(np.sum(~self.feasible_sim[idx] & self.feasible_table[idx])),
                "worst_cot": None,
            }
            finite = idx[np.isfinite(cot_e[idx])]
            if finite.size:
                w = int(finite[np.argmax(cot_e[finite])])
                inc, crs, mu, ks = (float(v) for v in self.points[w])
                group["worst_cot"] = {
                    "incline_rad": inc,
                    "course_rad": crs,
                    "mu": mu,
                    "k_s_n_per_m": ks,
                    "cot_table": float(self.cot_table[w]),
                    "cot_sim": float(self.cot_sim[w]),
                    "error": float(signed[w]),
                    "below_critical_rad": float(self.critical_sim[w] - inc),
                }
            out[name] = group
        return out


def _percentiles(e: np.ndarray) -> dict:
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"p50": None, "p95": None, "max": None}
    return {"p50": float(np.percentile(e, 50)), "p95": float(np.percentile(e, 95)), "max": float(np.max(e))}


def sample_points(table: CotTable, n: int, seed: int) -> np.ndarray:
    """``n`` points (incline, course, mu, k_s) drawn uniformly over incline, course, mu and log k_s within the
    table's axes, from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    u = rng.random((n, 4))
    lk = np.log(table.kss)
    return np.column_stack(
        [
            table.inclines[0] + u[:, 0] * (table.inclines[-1] - table.inclines[0]),
            table.courses[0] + u[:, 1] * (table.courses[-1] - table.courses[0]),
            table.mus[0] + u[:, 2] * (table.mus[-1] - table.mus[0]),
            np.exp(lk[0] + u[:, 3] * (lk[-1] - lk[0])),
        ]
    )


def simulate_points(table: CotTable, points: np.ndarray, executor=None) -> tuple[dict, np.ndarray]:
    """The simulator at ``points`` (the table's robot and options) and the critical incline bisected at each
    point's (course, mu, k_s) by the build's rule (a scan over the table's inclines, then
    bisections down to :data:`~hexcot.costmodel.table.CRITICAL_RESOLUTION`). Returns (per-point arrays of
    :data:`~hexcot.costmodel.table.ARRAY_KEYS`, critical inclines)."""
    from .compliant import SimOptions

    robot = table.robot
    options = SimOptions(**table.metadata["options"])
    n = points.shape[0]
    n_i = table.inclines.size
    scan = np.column_stack(
        [np.repeat(table.inclines, n), np.tile(points[:, 1:], (n_i, 1))]
    )  # incline-major: row i * n + q is incline i of point q's column
    rows = np.vstack([points, scan])
    res = _run_rows(robot, rows, options, executor, progress=None)
    at_points = {key: res[key][:n] for key in ARRAY_KEYS}
    arrays = {key: res[key][n:].reshape(n_i, n) for key in ("feasible", *CRITICAL_KEYS)}
    arrays["feasible"] = arrays["feasible"].astype(bool)
    crit, _, _ = bisect_critical(robot, table.inclines, points[:, 1:], arrays, options, executor)
    return at_points, crit


def check_table(table: CotTable, n: int = 40, seed: int = 0, *, executor=None) -> TableCheck:
    """Compare ``table`` with direct simulation at ``n`` seeded random points of its grid (module docstring)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"'n' must be an integer >= 1: {n!r}")
    points = sample_points(table, n, seed)
    sim, crit_sim = simulate_points(table, points, executor)
    return compare(table, points, sim, crit_sim, seed)


def compare(table: CotTable, points: np.ndarray, sim, crit_sim: np.ndarray, seed: int = 0) -> TableCheck:
    """The :class:`TableCheck` of ``table`` at ``points`` (n x 4) against what the simulator said there: ``sim``
    (a mapping with ``feasible``, ``cot_no_regen`` and ``speed_mps`` per point, e.g. a saved sample's npz) and the
    bisected critical inclines ``crit_sim``; :func:`check_table`'s comparison, for samples simulated once."""
    inc, crs, mu, ks = points.T
    cot_t = np.asarray(table.cot(inc, crs, mu, ks), dtype=float)
    speed_t = np.asarray(table.speed(inc, crs, mu, ks), dtype=float)
    crit_t = np.asarray(table.critical_incline(crs, mu, ks), dtype=float)
    feasible_sim = sim["feasible"].astype(bool) & (inc <= crit_sim + CRITICAL_RESOLUTION)
    return TableCheck(
        points=points,
        cot_table=cot_t,
        cot_sim=np.where(feasible_sim, sim["cot_no_regen"], math.inf),
        speed_table=speed_t,
        speed_sim=np.where(feasible_sim, sim["speed_mps"], 0.0),
        feasible_table=np.isfinite(cot_t),
        feasible_sim=feasible_sim,
        critical_table=crit_t,
        critical_sim=crit_sim,
        near=(np.abs(inc - crit_sim) <= NEAR_CRITICAL) & (crit_sim < table.inclines[-1]),
        speed_floor=SPEED_FLOOR_SHARE * table.robot.nominal_speed,
        seed=int(seed),
    )
