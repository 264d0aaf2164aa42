"""The paper's studies, recomputed: energy balance, speed, critical slope, heading, COT/COC sweeps, torque, traces;
and hexcot's slopes as surfaces (COT, speed and crab against the course; the feasible region on a plane).

Every function here computes numbers and returns plain dicts (JSON-able after :func:`hexcot.costmodel.util.jsonable`)
or model results; nothing draws or writes. :func:`run_studies` runs them all in the report's order and returns a
:class:`Studies` that the figures, the claims and the report read.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import _kernels as K
from ..compliant import SimOptions, Trace, simulate, simulate_trace
from ..energy import SteadyState
from ..params import PAPER_MODE, RobotParams, Surface, normal_loads
from ..rigid import simulate_rigid, simulate_rigid_trace
from .level_gap import level_gap_study

Progress = Callable[[str], None]
"""A progress callback: called with one short line of text per stage (``reproduce(..., progress=print)``)."""

DEFAULT_SLOPE = 0.2  # the paper's lambda (Sec. II.D), used where a figure does not say otherwise
STIFF_FACTOR = 1000.0  # leg springs this many times stiffer ...
STIFF_SURFACE = Surface(0.5, 1e5)  # ... on this surface, at STIFF_NSUB steps per step: the stiff limit
STIFF_NSUB = 6000
NEG_FRACTION = 1e-3  # "negative torque": below -0.1 % of the step's peak torque (ignores rounding noise)


@dataclass(frozen=True)
class Config:
    """Resolution of the sweeps; ``quick`` is for the test (well under 40 s)."""

    quick: bool
    slope_step: float  # COT/COC sweep (Figs. 6, 8)
    coc_step: float  # fine COC sweep around the optimum
    bisect_tol: float  # critical slope, crossover, negative-torque onset
    freqs: tuple
    n_subs: tuple
    near_critical: tuple  # extra points crit - d (Fig. 6 blow-up)
    course_count: int  # slopes as surfaces: courses 0..pi of the COT, speed and crab curves (Figs. 10, 12)
    region_course_count: int  # ... and of the feasible region (Fig. 11)
    region_incline_step: float  # ... whose inclines run 0..REGION_MAX_INCLINE [rad]

    @classmethod
    def make(cls, quick: bool) -> Config:
        """The quick (test) or the full (docs/reproduction.md) resolution."""
        if quick:
            return cls(
                True,
                0.05,
                0.01,
                2e-3,
                (2.0, 5.0, 10.0, 20.0, 40.0),
                (25, 50, 100, 200, 400),
                (0.01,),
                course_count=5,
                region_course_count=5,
                region_incline_step=0.05,
            )
        return cls(
            False,
            0.0125,
            0.0025,
            1e-4,
            (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0),
            (25, 50, 100, 200, 400, 800),
            (0.03, 0.01, 0.003, 0.001),
            # Every run takes a few ms, so the region's grid can be finer than the curves' (pi/24, 0.01 rad):
            # the sliding limit is then resolved to 0.01 rad and the course's stall edge to 7.5 degrees.
            course_count=13,
            region_course_count=25,
            region_incline_step=0.01,
        )


class Runs:
    """Memoised steady-state runs of both models (sweeps share many points).

    ``options`` applies to the compliant model (the rigid one ignores ``heading_hold``); the default is the
    package default, heading held.
    """

    def __init__(self, robot: RobotParams, surface: Surface, options: SimOptions = SimOptions()):
        self.robot = robot
        self.surface = surface
        self.options = options
        self._cache: dict = {}
        self.count = 0

    def get(self, model: str, slope: float, freq: float | None = None) -> SteadyState:
        """Steady state of ``model`` ("rigid" or "compliant") at ``slope`` [rad] and ``freq`` [Hz] (default the
        robot's), run once and then remembered."""
        freq = self.robot.freq if freq is None else float(freq)
        key = (model, round(float(slope), 12), freq)
        if key not in self._cache:
            robot = self.robot if freq == self.robot.freq else self.robot.replace(freq=freq)
            if model == "compliant":
                self._cache[key] = simulate(robot, self.surface, float(slope), options=self.options)
            else:
                self._cache[key] = simulate_rigid(robot, self.surface, float(slope))
            self.count += 1
        return self._cache[key]

    def cot(self, model: str, slope: float, freq: float | None = None) -> float:
        """Cost of transport [-] of :meth:`get`."""
        return self.get(model, slope, freq).cot

    def coc(self, model: str, slope: float, freq: float | None = None) -> float:
        """Cost of climbing [-] of :meth:`get`."""
        return self.get(model, slope, freq).coc


# --------------------------------------------------------------------------------------------- small helpers
def _bisect(pred, lo: float, hi: float, tol: float) -> tuple[float, float]:
    """Shrink [lo, hi] with pred(lo) True and pred(hi) False to width <= tol; returns (lo, hi)."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if pred(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def _r_squared(x, y) -> float:
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    coef = np.polyfit(x, y, 1)
    resid = y - np.polyval(coef, x)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else math.nan


def _intervals(x: np.ndarray, mask: np.ndarray) -> list[list[float]]:
    """The [first, last] x of each contiguous run of True in mask."""
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    starts, stops = np.where(edges == 1)[0], np.where(edges == -1)[0]
    return [[float(x[a]), float(x[b - 1])] for a, b in zip(starts, stops, strict=True)]


def step_index(time_s: np.ndarray, t_step: float) -> np.ndarray:
    """Step number (0-based) of each trace sample; samples sit at the end of their sub-interval."""
    return np.floor(time_s / t_step - 1e-9).astype(int)


def _balance_study(robot, surface, cfg):
    """Claim 1: energy balance per step from rest, and its convergence in the time step."""
    rows = []
    for n in cfg.n_subs:
        row = {"n_sub": n, "dt_s": robot.step_time / n}
        for slope in (0.0, DEFAULT_SLOPE):
            r = simulate(robot, surface, slope, options=SimOptions(n_sub=n))
            row[f"max_{slope:g}"] = r.balance_error_max
            row[f"steady_{slope:g}"] = r.balance_error
            row[f"cot_{slope:g}"] = r.cot
        rows.append(row)
    orders = {}
    for slope in (0.0, DEFAULT_SLOPE):
        n = np.array([r["n_sub"] for r in rows], float)
        e = np.array([r[f"max_{slope:g}"] for r in rows], float)
        ok = e > 0
        # error ~ C dt^p = C' n^-p
        orders[f"{slope:g}"] = float(-np.polyfit(np.log(n[ok]), np.log(e[ok]), 1)[0]) if ok.sum() >= 2 else math.nan
    default = simulate(robot, surface, DEFAULT_SLOPE)
    rigid = simulate_rigid(robot, surface, DEFAULT_SLOPE)
    return {
        "table": rows,
        "order": orders,
        "default_max": default.balance_error_max,
        "default_steady": default.balance_error,
        "rigid_max": rigid.balance_error_max,
        "n_sub_default": SimOptions().n_sub,
    }


def _critical_slope(runs: Runs, model: str, mu: float, tol: float):
    """Largest feasible slope, by bisection on feasibility (assumes feasibility is monotone in the slope)."""
    lo, hi = 0.0, math.atan(mu) + 0.1  # beyond atan(mu) even full forward friction cannot hold the robot
    if not runs.get(model, lo).feasible:
        return math.nan, math.nan
    if runs.get(model, hi).feasible:
        return hi, math.inf
    return _bisect(lambda s: runs.get(model, s).feasible, lo, hi, tol)


def _feasibility_scan(runs: Runs, model: str, bracket: tuple, cfg):
    """Feasibility on a fine grid around the bisection result, to check the monotonicity bisection assumes."""
    lo, hi = bracket
    step = 0.002 if cfg.quick else 0.0005
    grid = np.round(np.arange(lo - 0.01, lo + 0.02 + 1e-12, step), 6)
    feas = [bool(runs.get(model, s).feasible) for s in grid]
    above = [float(s) for s, f in zip(grid, feas, strict=True) if f and s >= hi]
    below = [float(s) for s, f in zip(grid, feas, strict=True) if not f and s <= lo]
    return {
        "grid_step": step,
        "feasible_above": above,
        "infeasible_below": below,
        "largest_feasible": float(max([s for s, f in zip(grid, feas, strict=True) if f], default=math.nan)),
        "monotone": not above and not below,
    }


FREE_YAW = SimOptions(heading_hold=False)  # the paper's free heading (eq. 8): used only in the heading study
YAW_SLOPES = (0.0, 0.1, 0.2, 0.3, 0.35)
COMPARE_SLOPES = (0.0, 0.1, 0.2, 0.3, 0.35, 0.38)


def _yaw_study(robot, surface, free: Runs):
    """Free heading of the compliant robot: long runs (60 cycles) show whether a yaw offset grows on a slope.

    Uses ``heading_hold=False`` (with the default heading hold the yaw is identically 0).
    """
    n = 60
    res = {}
    for slope in YAW_SLOPES:
        r = simulate(robot, surface, slope, options=replace(FREE_YAW, min_cycles=n, max_cycles=n))
        led = r.ledger
        m = min(len(led) // 2, n)
        yaw = 0.5 * (led[0 : 2 * m : 2, K.L_YAW_END] + led[1 : 2 * m : 2, K.L_YAW_END])  # cycle means
        a, b = 20, m - 1
        growth = math.log(abs(yaw[b]) / abs(yaw[a])) / (b - a) if yaw[a] != 0 and yaw[b] != 0 else math.nan
        steady = free.get("compliant", slope)
        res[f"{slope:g}"] = {
            "yaw_at_cycle_20": float(yaw[a]),
            "yaw_at_cycle_60": float(yaw[b]),
            "growth_per_cycle": growth,
            "efold_cycles": 1.0 / growth if growth > 1e-6 else math.inf,
            "steady_cycles": steady.cycles,
            "yaw_when_steady": float(steady.ledger[-1, K.L_YAW_END]),
        }
    return res


def _held_yaw(robot, surface):
    """Check of the default: largest |yaw| over a 60-cycle held-heading run per slope (should be exactly 0)."""
    n = 60
    worst = 0.0
    for slope in YAW_SLOPES:
        r = simulate(robot, surface, slope, options=SimOptions(min_cycles=n, max_cycles=n))
        worst = max(worst, float(np.max(np.abs(r.ledger[:, K.L_YAW_END]))))
    return worst


INERTIA_CHECK = 10.0  # yaw inertia x this: with the heading held it must not change anything


def _heading_comparison(robot, surface, runs: Runs, free: Runs, crit: dict, scans: dict, cfg):
    """Free yaw vs held heading (the default): critical slope, its feasibility scan, COT and speed."""
    ch = crit["compliant"]
    cf = _critical_slope(free, "compliant", surface.mu, cfg.bisect_tol)
    scan_free = _feasibility_scan(free, "compliant", cf, cfg)
    models = {"held": (runs, ch, scans["compliant"]), "free": (free, cf, scan_free)}
    out: dict[str, Any] = {}
    for name, (rr, c, scan) in models.items():
        lo, hi = c
        at, beyond = rr.get("compliant", lo), rr.get("compliant", hi)
        out[name] = {
            "critical_slope": list(c),
            "scan": scan,
            "speed_at_critical_mps": at.speed_mps,
            "cot_at_critical": at.cot,
            "yaw_at_critical_rad": float(at.ledger[-1, K.L_YAW_END]),
            "speed_0.01_below_mps": rr.get("compliant", lo - 0.01).speed_mps,
            # the first infeasible slope of the bisection: how the run from rest ends there
            "beyond": {
                "slope": hi,
                "status": beyond.status,
                "cycles": beyond.cycles,
                "yaw_end_rad": float(beyond.ledger[-1, K.L_YAW_END]),
            },
        }
    # COT and speed of both at the same slopes: a few reference slopes plus those near either critical slope.
    near = {ch[0], ch[0] - 0.003, ch[0] - 0.01, cf[0], cf[0] - 0.01}
    if not scan_free["monotone"]:
        near.add(scan_free["largest_feasible"])
    rows = []
    for s in sorted(set(COMPARE_SLOPES) | {round(x, 6) for x in near if x > 0}):
        h, f = runs.get("compliant", s), free.get("compliant", s)
        rows.append(
            {
                "slope": float(s),
                "near_critical": s not in COMPARE_SLOPES,
                "cot_held": h.cot,
                "cot_free": f.cot,
                "speed_held_mps": h.speed_mps,
                "speed_free_mps": f.speed_mps,
                "cot_rel": f.cot / h.cot - 1.0 if h.feasible and f.feasible else math.nan,
                "yaw_free_end_rad": float(f.ledger[-1, K.L_YAW_END]),
                "cycles_held": h.cycles,
                "cycles_free": f.cycles,
            }
        )
    both = [abs(r["cot_rel"]) for r in rows if not r["near_critical"] and math.isfinite(r["cot_rel"])]
    near_rel = [abs(r["cot_rel"]) for r in rows if r["near_critical"] and math.isfinite(r["cot_rel"])]
    out["rows"] = rows
    out["cot_rel_near_critical_max_abs"] = max(near_rel) if near_rel else math.nan
    out["cot_rel_max_abs"] = max(both) if both else math.nan
    out["cot_rel_slopes"] = [r["slope"] for r in rows if not r["near_critical"] and math.isfinite(r["cot_rel"])]
    heavy = simulate(robot.replace(inertia=robot.inertia * INERTIA_CHECK), surface, DEFAULT_SLOPE)
    out["inertia_check"] = {"factor": INERTIA_CHECK, "cot_rel": heavy.cot / runs.cot("compliant", DEFAULT_SLOPE) - 1.0}
    out["held_max_abs_yaw"] = _held_yaw(robot, surface)
    return out


def _slope_sweep(runs: Runs, crit: dict, cfg):
    """COT, COC and the energy per steady cycle of both models from level ground to their critical slopes."""
    out = {}
    for model in ("rigid", "compliant"):
        c = crit[model][0]
        grid = list(np.arange(0.0, c, cfg.slope_step))
        grid += [c - d for d in cfg.near_critical if c - d > grid[-1] + 1e-9]
        grid.append(c)
        rows = []
        for s in grid:
            r = runs.get(model, s)
            rows.append(
                {
                    "slope": float(s),
                    "feasible": r.feasible,
                    "speed_mps": r.speed_mps,
                    "cot": r.cot,
                    "coc": r.coc,
                    "input_j": r.input_j,
                    "sliding_j": r.sliding_j,
                    "gravity_j": r.gravity_j,
                    "elastic_j": r.elastic_j,
                    "kinetic_j": r.kinetic_j,
                    "elastic_fraction": r.fractions["elastic"],
                    "balance_error_max": r.balance_error_max,
                    "cycles": r.cycles,
                }
            )
        out[model] = rows
    return out


def _linearity(runs: Runs, crit: dict, cfg):
    """Claim 3: R^2 of a straight-line fit of COT over 0..0.3, and where COT leaves the 0..0.2 line by 10 %."""
    res = {}
    for model in ("rigid", "compliant"):
        s = np.arange(0.0, 0.3 + 1e-9, 0.025 if not cfg.quick else 0.05)
        cot = np.array([runs.cot(model, v) for v in s])
        r2 = _r_squared(s, cot) if np.all(np.isfinite(cot)) else math.nan
        s_fit = s[s <= 0.2 + 1e-9]
        coef = np.polyfit(s_fit, cot[: len(s_fit)], 1)
        c = crit[model][0]
        scan = np.arange(0.2, c, cfg.slope_step / 2)
        departs = math.nan  # the first slope > 0.2 where COT is 10 % above the line
        for v in scan:
            if runs.cot(model, v) > 1.1 * np.polyval(coef, v):
                departs = float(v)
                break
        res[model] = {"r2_0_0.3": r2, "fit_0_0.2": [float(coef[0]), float(coef[1])], "departs_10pct": departs}
    return res


def _coc_optimum(runs: Runs, crit: dict, cfg):
    """Claim 4: argmin of COC on a fine sweep (parabola through the points around the grid minimum)."""
    res = {}
    for model in ("rigid", "compliant"):
        c = crit[model][0]
        grid = np.arange(0.05, c, cfg.coc_step)
        coc = np.array([runs.coc(model, s) for s in grid])
        k = int(np.nanargmin(coc))
        half = 3 if not cfg.quick else 1
        lo, hi = max(k - half, 0), min(k + half + 1, len(grid))
        s_opt, c_opt = float(grid[k]), float(coc[k])
        if hi - lo >= 3:
            a, b, cc = np.polyfit(grid[lo:hi], coc[lo:hi], 2)
            if a > 0:
                v = -b / (2 * a)
                if grid[lo] <= v <= grid[hi - 1]:
                    s_opt, c_opt = float(v), float(np.polyval([a, b, cc], v))
        c_opt = min(c_opt, runs.coc(model, s_opt))  # the vertex, checked by a run there
        at = {}
        for s in (0.2, 0.3, 0.4):
            v = runs.coc(model, s)
            at[f"{s:g}"] = {"coc": v, "increase": v / c_opt - 1.0 if math.isfinite(v) else math.inf}
        res[model] = {
            "argmin": s_opt,
            "coc_min": c_opt,
            "grid_step": cfg.coc_step,
            "at": at,
            "grid": grid.tolist(),
            "coc_grid": coc.tolist(),
        }
    return res


def _crossover(runs: Runs, crit: dict, cfg):
    """Claim 7: slope where the compliant COT crosses the rigid one (from below)."""
    c = min(crit["rigid"][0], crit["compliant"][0])
    grid = np.arange(0.0, c, cfg.slope_step)
    diff = np.array([runs.cot("compliant", s) - runs.cot("rigid", s) for s in grid])
    rel0 = runs.cot("compliant", 0.0) / runs.cot("rigid", 0.0) - 1.0
    rel02 = runs.cot("compliant", 0.2) / runs.cot("rigid", 0.2) - 1.0
    idx = np.where((diff[:-1] < 0) & (diff[1:] >= 0))[0]
    if len(idx) == 0:
        return {"slope": math.nan, "rel_diff_0": rel0, "rel_diff_0.2": rel02, "n_crossings": 0}
    lo, hi = _bisect(
        lambda s: runs.cot("compliant", s) < runs.cot("rigid", s), grid[idx[0]], grid[idx[0] + 1], cfg.bisect_tol
    )
    rel_hi = runs.cot("compliant", 0.375) / runs.cot("rigid", 0.375) - 1.0 if c > 0.375 else math.nan
    return {
        "slope": 0.5 * (lo + hi),
        "rel_diff_0": rel0,
        "rel_diff_0.2": rel02,
        "rel_diff_0.375": rel_hi,
        "n_crossings": int(np.sum(np.diff(np.sign(diff)) != 0)),
    }


def _elastic(runs: Runs, sweep):
    """Claim 5: share of the steady-cycle input lost as elastic energy (compliant)."""
    fr = [r["elastic_fraction"] for r in sweep["compliant"] if r["feasible"]]
    return {
        "fraction_0": runs.get("compliant", 0.0).fractions["elastic"],
        "fraction_0.2": runs.get("compliant", 0.2).fractions["elastic"],
        "min_over_sweep": float(np.nanmin(fr)),
        "max_over_sweep": float(np.nanmax(fr)),
    }


def _frequency(runs: Runs, cfg):
    """Claim 6: COT against the actuation frequency."""
    res: dict[str, Any] = {"freqs": list(cfg.freqs)}
    for model in ("rigid", "compliant"):
        for slope in (0.0, DEFAULT_SLOPE):
            cot = np.array([runs.cot(model, slope, f) for f in cfg.freqs])
            spd = np.array([runs.get(model, slope, f).speed_mps for f in cfg.freqs])
            hi_f = np.array(cfg.freqs) >= 10.0
            res[f"{model}_{slope:g}"] = {
                "cot": cot.tolist(),
                "speed_mps": spd.tolist(),
                "spread": float((cot.max() - cot.min()) / cot.mean()),
                "spread_ge_10hz": float((cot[hi_f].max() - cot[hi_f].min()) / cot[hi_f].mean()),
            }
    return res


def _leg1_rigid(d: dict, t_step: float):
    """Leg 1's torque from the rigid trace: torque_outer during LT steps (even index), 0 during RT steps."""
    step = step_index(d["time"], t_step)
    return np.where(step % 2 == 0, d["torque_outer"], 0.0), step


def _torque_stats(time_s, torque, t_step, steady_step):
    """Mean and peak of leg 1's torque in its first and a steady stance; where a steady stance goes negative."""
    step = step_index(time_s, t_step)
    first = torque[step == 0]
    steady = torque[step == steady_step]
    peak = float(np.max(np.abs(steady)))
    neg = steady < -NEG_FRACTION * peak
    phase = (np.arange(1, len(steady) + 1)) / len(steady)
    return {
        "first_mean": float(first.mean()),
        "first_peak": float(first.max()),
        "steady_mean": float(steady.mean()),
        "steady_peak": float(steady.max()),
        "steady_min": float(steady.min()),
        "steady_min_phase": float(phase[int(np.argmin(steady))]),
        "mean_ratio": float(first.mean() / steady.mean()) if steady.mean() != 0 else math.nan,
        "peak_ratio": float(first.max() / steady.max()),
        "negative": bool(neg.any()),
        "neg_phase": [float(phase[neg].min()), float(phase[neg].max())] if neg.any() else None,
    }


def _steady_torque(robot, surface, slope, model):
    """Leg 1's torque over a run from rest to steady state; the statistics of its first and last LT stances."""
    t_step = robot.step_time
    if model == "rigid":
        r0 = simulate_rigid(robot, surface, slope)
        if not r0.feasible:
            return None
        _, d = simulate_rigid_trace(robot, surface, slope, cycles=r0.cycles)
        torque, step = _leg1_rigid(d, t_step)
        time_s = d["time"]
    else:
        r0 = simulate(robot, surface, slope)
        if not r0.feasible:
            return None
        _, tr = simulate_trace(robot, surface, slope, cycles=r0.cycles)
        time_s, torque = tr.time, tr.torque(1)
    return _torque_stats(time_s, torque, t_step, 2 * r0.cycles - 2)


def _torque_study(robot: RobotParams, surface: Surface, cfg: Config) -> dict:
    """Claim 8 (and the Fig. 3 stiff-limit check): torque of leg 1 from rest; sign of the steady torque."""
    res: dict[str, Any] = {}
    for model in ("rigid", "compliant"):
        m: dict[str, Any] = {}
        for slope in (0.0, DEFAULT_SLOPE, -0.1):
            m[f"{slope:g}"] = _steady_torque(robot, surface, slope, model)

        def negative(s, model=model):
            st = _steady_torque(robot, surface, s, model)
            return st is not None and st["negative"]

        lo, hi = -0.3, DEFAULT_SLOPE
        if negative(lo) and not negative(hi):
            a, b = _bisect(negative, lo, hi, max(cfg.bisect_tol, 1e-3))
            m["onset_slope"] = 0.5 * (a + b)
        else:
            m["onset_slope"] = math.nan
        res[model] = m
    # Rigid model: the foot's slip velocity along the body axis, v - wl cos(alpha) (eq. 10), in a steady step.
    fwd = {}
    for slope in (0.0, DEFAULT_SLOPE):
        r0 = simulate_rigid(robot, surface, slope)
        _, d = simulate_rigid_trace(robot, surface, slope, cycles=r0.cycles)
        step = step_index(d["time"], robot.step_time)
        sel = step == 2 * r0.cycles - 2
        t_in = d["time"][sel] - (2 * r0.cycles - 2) * robot.step_time
        alpha = robot.alpha_0 + robot.leg_rate * t_in
        slip_x = d["speed"][sel] - robot.nominal_speed * np.cos(alpha)
        phase = t_in / robot.step_time
        fwd[f"{slope:g}"] = {
            "speed_mps": r0.speed_mps,
            "max_speed_mps": float(d["speed"][sel].max()),
            "forward_slip_phases": _intervals(phase, slip_x > 0),
            "forward_slip_fraction": float(np.mean(slip_x > 0)),
        }
    res["rigid_forward_slip"] = fwd
    res["nominal_speed_mps"] = robot.nominal_speed
    return res


def _stick_study(robot, surface):
    """Share of a steady stance during which the feet stick (anchor unmoved), default compliant vs stiff limit."""
    res = {}
    for slope in (0.0, DEFAULT_SLOPE):
        for name, rob, sur, n_sub in (
            ("compliant", robot, surface, SimOptions().n_sub),
            ("stiff", robot.stiffened(STIFF_FACTOR), STIFF_SURFACE, STIFF_NSUB),
        ):
            r0 = simulate(rob, sur, slope, options=SimOptions(n_sub=n_sub))
            _, tr = simulate_trace(rob, sur, slope, options=SimOptions(n_sub=n_sub), cycles=r0.cycles)
            step = 2 * r0.cycles - 2  # last steady LT stance
            fr = []
            for leg in (1, 4, 5):
                xy = tr.anchor(leg)[step * n_sub : (step + 1) * n_sub]
                fr.append(float(np.mean(np.all(np.diff(xy, axis=0) == 0.0, axis=1))))
            res[f"{name}_{slope:g}"] = {"tripod_mean": float(np.mean(fr)), "legs_1_4_5": fr}
    return res


def _traces(robot, surface):
    """Five cycles from rest for Figs. 3-4: rigid ODE, compliant stiff limit, default compliant (slopes 0.2, -0.1)."""
    stiff_robot = robot.stiffened(STIFF_FACTOR)
    stiff_opt = SimOptions(n_sub=STIFF_NSUB)
    out = {}
    for slope in (DEFAULT_SLOPE, -0.1):
        rr, d = simulate_rigid_trace(robot, surface, slope, cycles=5)  # a trace runs at least the cycles asked for
        rs, ts = simulate_trace(stiff_robot, STIFF_SURFACE, slope, options=stiff_opt, cycles=5)
        rc, tc = simulate_trace(robot, surface, slope, cycles=5)
        rig_leg1, _ = _leg1_rigid(d, robot.step_time)
        stride = STIFF_NSUB // SimOptions().n_sub
        stiff_on_grid = ts.torque(1)[stride - 1 :: stride]
        n = min(len(stiff_on_grid), len(rig_leg1))
        peak = float(np.max(np.abs(rig_leg1[:n])))
        diff = np.abs(stiff_on_grid[:n] - rig_leg1[:n])
        off_mid = np.abs((d["time"][:n] / robot.step_time) % 1.0 - 0.5) > 0.05
        out[f"{slope:g}"] = {
            "rigid": (d["time"], rig_leg1, rr),
            "stiff": (ts, rs),
            "compliant": (tc, rc),
            "stiff_vs_rigid_max_rel": float(np.max(np.abs(stiff_on_grid[:n] - rig_leg1[:n])) / peak),
            "stiff_vs_rigid_rms_rel": float(np.sqrt(np.mean(diff**2)) / peak),
            "stiff_vs_rigid_max_rel_off_mid": float(np.max(diff[off_mid]) / peak),
            "stiff_vs_rigid_cot_rel": rs.cot / rr.cot - 1.0,
            "stiff_vs_rigid_speed_rel": rs.speed_mps / rr.speed_mps - 1.0,
        }
    return out


def _elastic_step_stats(trace, robot, surface, step):
    """Numbers behind Fig. 7: when the surface energy reaches its all-sliding value, and for how long."""
    sel = step_index(trace.time, robot.step_time) == step
    t = trace.time[sel] - step * robot.step_time
    u_surf = trace.data[sel, K.T_U_SURF]
    plateau = sum((surface.mu * f_n) ** 2 for f_n in normal_loads(robot, DEFAULT_SLOPE)) / (2 * surface.k_s)
    at = np.abs(u_surf - plateau) <= 1e-6 * plateau
    return {
        "plateau_j": plateau,
        "plateau_start_s": float(t[np.argmax(at)]) if at.any() else math.nan,
        "plateau_fraction": float(at.mean()),
        "at_liftoff_j": float(trace.data[sel, K.T_U_LEG][-1] + u_surf[-1]),
    }


def _elastic_step(robot: RobotParams, surface: Surface) -> tuple[Trace, int]:
    """Fig. 7's run: a trace from rest to steady state at the default slope, and the index of its last LT step."""
    steady = simulate(robot, surface, DEFAULT_SLOPE)
    _, trace = simulate_trace(robot, surface, DEFAULT_SLOPE, cycles=steady.cycles)
    return trace, 2 * steady.cycles - 2


# --------------------------------------------------------------------------------------------- slopes as surfaces
SURFACE_INCLINES = (0.1, 0.2, 0.3, 0.4)  # inclines of the COT, speed and crab curves against the course [rad]
REGION_MAX_INCLINE = 0.5  # the feasible region's inclines run 0..this, beyond atan(mu) = 0.4636 for mu 0.5 [rad]
REFERENCE_INCLINE = 0.3  # the report's level traverse vs straight up [rad]
ACROSS = 0.5 * math.pi  # course of a level traverse, uphill on the right [rad]


class PlaneRuns:
    """Memoised steady states of the compliant model on a plane (``incline``, ``course``), one robot and surface.

    Course 0 and pi are the fall line, exactly the 1-D model at slope +-incline (docs/model.md item 17), so the
    1-D model at an along-path slope is :meth:`fall_line` of that slope, from the same memo.
    """

    def __init__(self, robot: RobotParams, surface: Surface):
        self.robot = robot
        self.surface = surface
        self._cache: dict = {}
        self.count = 0

    def get(self, incline: float, course: float) -> SteadyState:
        """Steady state at ``incline`` and ``course`` [rad], run once and then remembered."""
        key = (round(float(incline), 9), round(float(course), 9))
        if key not in self._cache:
            self._cache[key] = simulate(self.robot, self.surface, incline=float(incline), course=float(course))
            self.count += 1
        return self._cache[key]

    def fall_line(self, slope: float) -> SteadyState:
        """The 1-D model at along-path slope ``slope`` [rad] (positive uphill): the fall line of that incline."""
        return self.get(abs(slope), 0.0 if slope >= 0 else math.pi)


def along_slope(incline: float, course: float) -> float:
    """Along-path slope of ``course`` on a plane of ``incline``, atan(tan(incline) cos(course)). [rad]"""
    return math.atan(math.tan(incline) * math.cos(course))


def _course_rows(pr: PlaneRuns, incline: float, courses: np.ndarray) -> list[dict]:
    """COT, speed along the course and crab against the course at one incline; beside them the 1-D model's COT at
    the same along-path slope (what a table indexed by that slope alone would say)."""
    rows = []
    for c in courses:
        r = pr.get(incline, c)
        lam = along_slope(incline, float(c))
        rows.append(
            {
                "course": float(c),
                "along_slope": lam,
                "feasible": r.feasible,
                "reason": r.reason,
                "cot_no_regen": r.cot_no_regen,
                "cot": r.cot,
                "speed_mps": r.speed_mps if r.feasible else math.nan,
                "crab": r.crab if r.feasible else math.nan,
                "sliding_j": r.sliding_j,
                "sliding_lateral_j": r.sliding_lateral_j,
                "sliding_along_j": r.sliding_along_j,
                "cycles": r.cycles,
                "fall_line_cot_no_regen": pr.fall_line(lam).cot_no_regen,
            }
        )
    return rows


def _fall_line_limits(pr: PlaneRuns, tol: float) -> dict:
    """Largest feasible incline straight up and straight down (bisection; the fall line is the 1-D model), and how
    the run just beyond it ends."""
    out: dict[str, Any] = {}
    hi0 = math.atan(pr.surface.mu) + 0.05  # beyond atan(mu) the feet cannot hold the robot at all
    for name, course in (("up", 0.0), ("down", math.pi)):

        def feasible(incline: float, course: float = course) -> bool:
            return pr.get(incline, course).feasible

        if feasible(0.0) and not feasible(hi0):
            lo, hi = _bisect(feasible, 0.0, hi0, tol)
            beyond = pr.get(hi, course)
            out[name] = [lo, hi]
            out[f"{name}_beyond"] = {"status": beyond.status, "speed_mps": beyond.speed_mps, "cycles": beyond.cycles}
        else:
            out[name] = [math.nan, math.nan]
            out[f"{name}_beyond"] = None
    return out


def _region(pr: PlaneRuns, cfg: Config, limits: dict) -> dict:
    """Feasible / stalls / slides / tips on the (incline, course) grid, with what each course and incline shows."""
    inclines = np.round(np.arange(0.0, REGION_MAX_INCLINE + 1e-9, cfg.region_incline_step), 6)
    courses = np.linspace(0.0, math.pi, cfg.region_course_count)
    labels = [[pr.get(i, c).reason or "feasible" for c in courses] for i in inclines]
    lab = np.array(labels)
    per_course = []
    for j, c in enumerate(courses):
        col = lab[:, j]
        ok = col == "feasible"
        first_bad = int(np.argmin(ok)) if not ok.all() else len(inclines)
        sliding = np.where(col == "slides")[0]
        per_course.append(
            {
                "course": float(c),
                "feasible_up_to": float(inclines[first_bad - 1]) if first_bad > 0 else math.nan,
                "first_infeasible": float(inclines[first_bad]) if first_bad < len(inclines) else math.nan,
                "first_infeasible_reason": str(col[first_bad]) if first_bad < len(inclines) else None,
                # feasible again above the first infeasible incline: feasibility not monotone in the incline
                "feasible_above": [float(inclines[i]) for i in range(first_bad + 1, len(inclines)) if ok[i]],
                "slides_from": float(inclines[sliding[0]]) if len(sliding) else math.nan,
                "holds_at": float(inclines[sliding[0] - 1]) if len(sliding) and sliding[0] > 0 else math.nan,
                "slides_above_onset": bool(len(sliding) and np.all(col[sliding[0] :] == "slides")),
            }
        )
    per_incline: list[dict[str, Any]] = []
    for k, i in enumerate(inclines):
        spans = _intervals(courses, lab[k] == "feasible")
        # Infeasible courses between two feasible spans (feasibility not monotone in the course), and how they end.
        inside = [j for j, c in enumerate(courses) if spans and spans[0][0] < c < spans[-1][1]]
        gaps = [pr.get(i, courses[j]) for j in inside if lab[k, j] != "feasible"]
        per_incline.append(
            {
                "incline": float(i),
                "feasible_courses": spans,
                "gaps": [
                    {
                        "course": r.course,
                        "status": r.status,
                        "speed_mps": r.speed_mps,
                        # how far the heading still swings over the last ten cycles of the run
                        "crab_swing": float(np.ptp(r.ledger[-20:, K.L_YAW_END])),
                    }
                    for r in gaps
                ],
            }
        )
    # How the stalls end (the run's status: stalled, cycle cap, runaway, cannot hold the course).
    stalls = [pr.get(i, c) for i in inclines for c in courses if pr.get(i, c).reason == "stalls"]
    stall_status = {st: sum(r.status == st for r in stalls) for st in sorted({r.status for r in stalls})}
    # Where the 1-D model at the same along-path slope (feasible from -down to +up, the fall line's limits:
    # what a table indexed by that slope alone says) disagrees with the plane model.
    up, down = limits["up"][0], limits["down"][0]
    disagree: dict[str, list] = {"stalls": [], "slides": [], "tips": [], "feasible": []}
    for k, i in enumerate(inclines):
        for j, c in enumerate(courses):
            lam = along_slope(float(i), float(c))
            if (-down <= lam <= up) != (labels[k][j] == "feasible"):
                disagree[labels[k][j]].append([float(i), float(c)])
    return {
        "inclines": inclines.tolist(),
        "courses": courses.tolist(),
        "labels": labels,
        "counts": {r: int(np.sum(lab == r)) for r in ("feasible", "stalls", "slides", "tips")},
        "per_course": per_course,
        "per_incline": per_incline,
        "monotone_in_incline": all(not pc["feasible_above"] for pc in per_course),
        "monotone_in_course": all(len(pi["feasible_courses"]) <= 1 for pi in per_incline),
        "stall_status": stall_status,
        # [incline, course] points labelled so on the plane where the 1-D model at that along-path slope is
        # feasible ("feasible": the reverse)
        "one_d_would_pass": disagree,
    }


def surfaces_study(cfg: Config) -> dict:
    """Slopes as surfaces: the default robot (with its load transfer, ``RobotParams()``) on the paper's surface.

    COT (no regeneration), speed along the course and crab against the course at :data:`SURFACE_INCLINES`, and the
    feasible region in the (incline, course) plane, each grid point labelled by :attr:`SteadyState.reason`.
    Courses run 0 (straight up) .. pi (straight down); the mirror courses -c are the same up to the LT-first
    gait's asymmetry (checked at one point, ``mirror``).
    """
    t0 = time.perf_counter()
    robot, surface = RobotParams(), Surface()
    pr = PlaneRuns(robot, surface)
    courses = np.linspace(0.0, math.pi, cfg.course_count)
    level = pr.get(0.0, 0.0)
    curves = {f"{i:g}": _course_rows(pr, i, courses) for i in SURFACE_INCLINES}
    limits = _fall_line_limits(pr, cfg.bisect_tol)
    region = _region(pr, cfg, limits)

    ref = REFERENCE_INCLINE
    up, across, down = pr.get(ref, 0.0), pr.get(ref, ACROSS), pr.get(ref, math.pi)
    mirror = pr.get(ref, -ACROSS)
    feasible_rows = [(k, r) for k, rows in curves.items() for r in rows if r["feasible"]]
    k_crab, r_crab = max(feasible_rows, key=lambda kr: abs(kr[1]["crab"]))
    pc = region["per_course"]
    return {
        "robot": {"com_height_m": robot.com_height, "load_transfer": robot.com_height > 0},
        "surface": {"mu": surface.mu, "k_s_n_per_m": surface.k_s},
        "inclines": list(SURFACE_INCLINES),
        "courses": courses.tolist(),
        "level": {"cot_no_regen": level.cot_no_regen, "speed_mps": level.speed_mps},
        "curves": curves,
        "reference": {
            "incline": ref,
            "up": {"cot_no_regen": up.cot_no_regen, "speed_mps": up.speed_mps},
            "across": {
                "cot_no_regen": across.cot_no_regen,
                "speed_mps": across.speed_mps,
                "crab": across.crab,
                "sliding_lateral_share": across.sliding_lateral_j / across.sliding_j,
            },
            "down": {"cot_no_regen": down.cot_no_regen, "speed_mps": down.speed_mps},
            "across_vs_up": across.cot_no_regen / up.cot_no_regen,
            "across_vs_level": across.cot_no_regen / level.cot_no_regen,
        },
        "mirror": {
            "incline": ref,
            "course": -ACROSS,
            "cot_rel": mirror.cot_no_regen / across.cot_no_regen - 1.0,
            "crab_sum": mirror.crab + across.crab,
        },
        "largest_crab": {"crab": r_crab["crab"], "incline": float(k_crab), "course": r_crab["course"]},
        "fall_line_limits": limits,
        "sliding": {
            "atan_mu": math.atan(surface.mu),
            "holds_up_to": float(np.nanmax([p["holds_at"] for p in pc])),
            "slides_from_min": float(np.nanmin([p["slides_from"] for p in pc])),
            "slides_from_max": float(np.nanmax([p["slides_from"] for p in pc])),
        },
        "region": region,
        "n_runs": pr.count,
        "runtime_s": time.perf_counter() - t0,
    }


# --------------------------------------------------------------------------------------------- all of them
@dataclass(frozen=True)
class Studies:
    """What one reproduction computes: the study values and the runs and traces the figures draw.

    ``values`` maps a study's name to its plain-dict result (the keys the claims and the report read);
    ``runs``/``free`` are the memoised runs with the heading held (the default) and free (the heading study only).
    """

    cfg: Config
    robot: RobotParams
    surface: Surface
    runs: Runs
    free: Runs
    values: dict
    traces: dict  # slope key -> rigid, stiff-limit and compliant traces from rest (Figs. 3-4)
    energy_run: SteadyState  # Fig. 5: compliant, from rest, at least six cycles
    elastic_trace: Trace  # Fig. 7: compliant, from rest to steady state
    elastic_step: int  # ... and the steady LT step of it that Fig. 7 shows

    @property
    def n_runs(self) -> int:
        """Steady-state runs made so far by both memoised sets (the sweeps)."""
        return self.runs.count + self.free.count


def run_studies(cfg: Config, *, progress: Progress | None = None) -> Studies:
    """Run every study with the paper's robot and surface (package defaults), in the report's order; the last,
    slopes as surfaces (:func:`surfaces_study`), uses hexcot's default robot with its load transfer.

    Parameters
    ----------
    cfg : Resolution of the sweeps (:meth:`Config.make`).
    progress : Called with a short line before each study; None for silence.

    Returns
    -------
    The :class:`Studies`: values for the claims and the report, runs and traces for the figures.
    """
    say = progress if progress is not None else (lambda message: None)
    robot = RobotParams(**PAPER_MODE)  # the paper's planar model: no load transfer between the feet
    surface = Surface()
    runs = Runs(robot, surface)  # package defaults: heading held
    free = Runs(robot, surface, FREE_YAW)  # the paper's free yaw, for the heading study only

    v: dict = {}
    say("energy balance and its convergence in the time step")
    v["balance"] = _balance_study(robot, surface, cfg)
    say("steady speed and critical slopes")
    v["speed"] = {m: {f"{s:g}": runs.get(m, s).speed_mps for s in (0.0, DEFAULT_SLOPE)} for m in ("rigid", "compliant")}
    v["speed"]["nominal"] = robot.nominal_speed
    crit = {m: _critical_slope(runs, m, surface.mu, cfg.bisect_tol) for m in ("rigid", "compliant")}
    v["critical_slope"] = crit
    v["feasibility_scan"] = {m: _feasibility_scan(runs, m, crit[m], cfg) for m in ("rigid", "compliant")}
    say("heading study: free yaw vs held heading")
    v["yaw_free"] = _yaw_study(robot, surface, free)
    v["heading_comparison"] = _heading_comparison(robot, surface, runs, free, crit, v["feasibility_scan"], cfg)
    half = 0.5 * robot.alpha_step
    # Quasi-static limit of the rigid model (v -> 0): the tripod's thrust mu N cos(alpha), averaged over the
    # sweep, is mu N sin(a_s/2) / (a_s/2); it balances m g sin(lambda) when tan(lambda) = mu sinc(a_s/2).
    v["critical_slope_rigid_closed_form"] = math.atan(surface.mu * math.sin(half) / half)
    say("COT and COC vs slope")
    v["sweep"] = _slope_sweep(runs, crit, cfg)
    v["crit_speed"] = {m: runs.get(m, crit[m][0]).speed_mps for m in crit}
    v["crit_cot"] = {m: runs.get(m, crit[m][0]).cot for m in crit}
    v["linearity"] = _linearity(runs, crit, cfg)
    v["coc_optimum"] = _coc_optimum(runs, crit, cfg)
    v["crossover"] = _crossover(runs, crit, cfg)
    v["elastic"] = _elastic(runs, v["sweep"])
    say("COT vs actuation frequency")
    v["frequency"] = _frequency(runs, cfg)
    say("torque of one leg, foot sticking")
    v["torque"] = _torque_study(robot, surface, cfg)
    v["stick"] = _stick_study(robot, surface)
    say("traces from rest: rigid ODE, stiff limit, compliant")
    traces = _traces(robot, surface)
    v["stiff_limit"] = {
        "max_torque_rel": {k: t["stiff_vs_rigid_max_rel"] for k, t in traces.items()},
        "rms_torque_rel": {k: t["stiff_vs_rigid_rms_rel"] for k, t in traces.items()},
        "max_torque_rel_off_mid": {k: t["stiff_vs_rigid_max_rel_off_mid"] for k, t in traces.items()},
        "cot_rel": {k: t["stiff_vs_rigid_cot_rel"] for k, t in traces.items()},
        "speed_rel": {k: t["stiff_vs_rigid_speed_rel"] for k, t in traces.items()},
    }
    say("energy per step and elastic energy in a step")
    energy_run = simulate(robot, surface, DEFAULT_SLOPE, options=SimOptions(min_cycles=6))
    elastic_trace, elastic_step = _elastic_step(robot, surface)
    v["fig7"] = _elastic_step_stats(elastic_trace, robot, surface, elastic_step)
    say("slopes as surfaces: COT, speed and crab against the course; the feasible region (default robot)")
    v["surfaces"] = surfaces_study(cfg)
    say("the level-ground gap of claim 7: one value at a time around the paper robot")
    v["level_gap"] = level_gap_study(cfg.slope_step, cfg.bisect_tol)
    return Studies(cfg, robot, surface, runs, free, v, traces, energy_run, elastic_trace, elastic_step)


REPORT_SLOPES = tuple(float(s) for s in np.arange(0.0, 0.5, 0.05))  # the report's COT/COC table


def slope_table(studies: Studies) -> list[dict]:
    """Rows of the report's COT/COC table at :data:`REPORT_SLOPES`: sweep rows where the sweep has the slope,
    else a run there (beyond a critical slope), keyed ``rigid``/``compliant`` per row."""
    sweep = studies.values["sweep"]
    by_slope = {m: {round(r["slope"], 6): r for r in sweep[m]} for m in ("rigid", "compliant")}
    rows = []
    for s in REPORT_SLOPES:
        key = round(s, 6)
        row: dict[str, Any] = {"slope": s}
        for m in ("rigid", "compliant"):
            row[m] = by_slope[m].get(key) or _row_of(studies.runs, m, s)
        rows.append(row)
    return rows


def _row_of(runs: Runs, model: str, slope: float) -> dict:
    r = runs.get(model, float(slope))
    return {
        "speed_mps": r.speed_mps,
        "cot": r.cot,
        "coc": r.coc,
        "feasible": r.feasible,
        "elastic_fraction": r.fractions["elastic"],
    }
