"""``hexcot reproduce``: the paper's Figs. 3-9 and a table of its quantitative claims, recomputed.

:func:`reproduce` runs the rigid-leg ODE (:mod:`costmodel.rigid`) and the compliant-leg model
(:mod:`costmodel.compliant`) with the paper's parameters (Sec. II.D), draws one PNG per figure of Zarrouk & Fearing,
"Cost of Locomotion of a Dynamic Hexapedal Robot", into ``OUT/figures/``, and writes ``OUT/reproduction.md`` (the
claims table, every number computed in the same run) and ``OUT/reproduction.json`` (the same, machine-readable).
Nothing is tuned to the paper: all runs use the package defaults (the compliant model with its heading held by an
ideal steering torque, ``SimOptions(heading_hold=True)``; docs/model.md item 13); where hexcot differs from the paper
the report says by how much and why. The paper's free yaw (eq. 8, ``heading_hold=False``) appears only in the
heading study that explains that default: the growth of a free heading on slopes, and free vs held heading side by
side (critical slope, monotonicity of feasibility, COT, speed near the critical slope).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import _kernels as K
from .util import atomic_savefig, atomic_write_text
from .compliant import SimOptions, simulate, simulate_trace
from .params import RobotParams, Surface, normal_loads
from .rigid import simulate_rigid, simulate_rigid_trace

PAPER = 'D. Zarrouk and R. S. Fearing, "Cost of Locomotion of a Dynamic Hexapedal Robot"'
FIGURES = (
    "fig3_torque.png",
    "fig4_footprints.png",
    "fig5_energy_per_step.png",
    "fig6_cot_coc.png",
    "fig7_elastic.png",
    "fig8_energy_by_factor.png",
    "fig9_cot_vs_freq.png",
)
DEFAULT_SLOPE = 0.2  # the paper's lambda (Sec. II.D), used where a figure does not say otherwise
STIFF_FACTOR = 1000.0  # leg springs this many times stiffer ...
STIFF_SURFACE = Surface(0.5, 1e5)  # ... on this surface, at STIFF_NSUB steps per step: the stiff limit
STIFF_NSUB = 6000
NEG_FRACTION = 1e-3  # "negative torque": below -0.1 % of the step's peak torque (ignores rounding noise)


@dataclass(frozen=True)
class _Config:
    """Resolution of the sweeps; ``quick`` is for the test (well under 40 s)."""

    quick: bool
    slope_step: float  # COT/COC sweep (Figs. 6, 8)
    coc_step: float  # fine COC sweep around the optimum
    bisect_tol: float  # critical slope, crossover, negative-torque onset
    freqs: tuple
    n_subs: tuple
    near_critical: tuple  # extra points crit - d (Fig. 6 blow-up)

    @classmethod
    def make(cls, quick: bool) -> "_Config":
        if quick:
            return cls(True, 0.05, 0.01, 2e-3, (2.0, 5.0, 10.0, 20.0, 40.0), (25, 50, 100, 200, 400), (0.01,))
        return cls(
            False,
            0.0125,
            0.0025,
            1e-4,
            (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0),
            (25, 50, 100, 200, 400, 800),
            (0.03, 0.01, 0.003, 0.001),
        )


class _Runs:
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

    def get(self, model: str, slope: float, freq: float | None = None):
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

    def cot(self, model, slope, freq=None) -> float:
        return self.get(model, slope, freq).cot

    def coc(self, model, slope, freq=None) -> float:
        return self.get(model, slope, freq).coc


# --------------------------------------------------------------------------------------------- small helpers
def _num(v):
    """JSON-able number: non-finite becomes None; numpy scalars become Python ones."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (str, type(None))):
        return obj
    return _num(obj)


def _f(v, spec=".3g") -> str:
    """Format a number for the report; inf and NaN spelt out."""
    if v is None:
        return "n/a"
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if math.isnan(v):
        return "n/a"
    return format(v, spec)


def _pct(v, spec=".1f") -> str:
    if v is None or not math.isfinite(float(v)):
        return _f(v)
    return format(100.0 * float(v), spec) + " %"


def _ends(beyond: dict) -> str:
    """How a run from rest ends, in words: 'stalls after 2 cycles'."""
    verb = {"stalled": "stalls", "runaway": "runs away"}.get(beyond["status"], f"ends '{beyond['status']}'")
    n = beyond["cycles"]
    return f"{verb} after {n} cycle{'s' if n != 1 else ''}"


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
    return [[float(x[a]), float(x[b - 1])] for a, b in zip(np.where(edges == 1)[0], np.where(edges == -1)[0])]


def _step_index(time_s: np.ndarray, t_step: float) -> np.ndarray:
    """Step number (0-based) of each trace sample; samples sit at the end of their sub-interval."""
    return np.floor(time_s / t_step - 1e-9).astype(int)


# --------------------------------------------------------------------------------------------- computations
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


def _critical_slope(runs: _Runs, model: str, mu: float, tol: float):
    """Largest feasible slope, by bisection on feasibility (assumes feasibility is monotone in the slope)."""
    lo, hi = 0.0, math.atan(mu) + 0.1  # beyond atan(mu) even full forward friction cannot hold the robot
    if not runs.get(model, lo).feasible:
        return math.nan, math.nan
    if runs.get(model, hi).feasible:
        return hi, math.inf
    return _bisect(lambda s: runs.get(model, s).feasible, lo, hi, tol)


def _feasibility_scan(runs: _Runs, model: str, bracket: tuple, cfg):
    """Feasibility on a fine grid around the bisection result, to check the monotonicity bisection assumes."""
    lo, hi = bracket
    step = 0.002 if cfg.quick else 0.0005
    grid = np.round(np.arange(lo - 0.01, lo + 0.02 + 1e-12, step), 6)
    feas = [bool(runs.get(model, s).feasible) for s in grid]
    above = [float(s) for s, f in zip(grid, feas) if f and s >= hi]
    below = [float(s) for s, f in zip(grid, feas) if not f and s <= lo]
    return {"grid_step": step, "feasible_above": above, "infeasible_below": below,
            "largest_feasible": float(max([s for s, f in zip(grid, feas) if f], default=math.nan)),
            "monotone": not above and not below}


FREE_YAW = SimOptions(heading_hold=False)  # the paper's free heading (eq. 8): used only in the heading study
YAW_SLOPES = (0.0, 0.1, 0.2, 0.3, 0.35)
COMPARE_SLOPES = (0.0, 0.1, 0.2, 0.3, 0.35, 0.38)


def _yaw_study(robot, surface, free: _Runs):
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


def _heading_comparison(robot, surface, runs: _Runs, free: _Runs, crit: dict, scans: dict, cfg):
    """Free yaw vs held heading (the default): critical slope, its feasibility scan, COT and speed."""
    ch = crit["compliant"]
    cf = _critical_slope(free, "compliant", surface.mu, cfg.bisect_tol)
    scan_free = _feasibility_scan(free, "compliant", cf, cfg)
    models = {"held": (runs, ch, scans["compliant"]), "free": (free, cf, scan_free)}
    out = {}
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
            "beyond": {"slope": hi, "status": beyond.status, "cycles": beyond.cycles,
                       "yaw_end_rad": float(beyond.ledger[-1, K.L_YAW_END])},
        }
    # COT and speed of both at the same slopes: a few reference slopes plus those near either critical slope.
    near = {ch[0], ch[0] - 0.003, ch[0] - 0.01, cf[0], cf[0] - 0.01}
    if not scan_free["monotone"]:
        near.add(scan_free["largest_feasible"])
    rows = []
    for s in sorted(set(COMPARE_SLOPES) | {round(x, 6) for x in near if x > 0}):
        h, f = runs.get("compliant", s), free.get("compliant", s)
        rows.append({
            "slope": float(s), "near_critical": s not in COMPARE_SLOPES,
            "cot_held": h.cot, "cot_free": f.cot, "speed_held_mps": h.speed_mps, "speed_free_mps": f.speed_mps,
            "cot_rel": f.cot / h.cot - 1.0 if h.feasible and f.feasible else math.nan,
            "yaw_free_end_rad": float(f.ledger[-1, K.L_YAW_END]), "cycles_held": h.cycles, "cycles_free": f.cycles,
        })
    both = [abs(r["cot_rel"]) for r in rows if not r["near_critical"] and math.isfinite(r["cot_rel"])]
    near_rel = [abs(r["cot_rel"]) for r in rows if r["near_critical"] and math.isfinite(r["cot_rel"])]
    out["rows"] = rows
    out["cot_rel_near_critical_max_abs"] = max(near_rel) if near_rel else math.nan
    out["cot_rel_max_abs"] = max(both) if both else math.nan
    out["cot_rel_slopes"] = [r["slope"] for r in rows if not r["near_critical"] and math.isfinite(r["cot_rel"])]
    heavy = simulate(robot.replace(inertia=robot.inertia * INERTIA_CHECK), surface, DEFAULT_SLOPE)
    out["inertia_check"] = {"factor": INERTIA_CHECK,
                            "cot_rel": heavy.cot / runs.cot("compliant", DEFAULT_SLOPE) - 1.0}
    out["held_max_abs_yaw"] = _held_yaw(robot, surface)
    return out


def _slope_sweep(runs: _Runs, crit: dict, cfg):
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
            rows.append({
                "slope": float(s), "feasible": r.feasible, "speed_mps": r.speed_mps, "cot": r.cot, "coc": r.coc,
                "input_j": r.input_j, "sliding_j": r.sliding_j, "gravity_j": r.gravity_j,
                "elastic_j": r.elastic_j, "kinetic_j": r.kinetic_j, "elastic_fraction": r.fractions["elastic"],
                "balance_error_max": r.balance_error_max, "cycles": r.cycles,
            })
        out[model] = rows
    return out


def _linearity(runs: _Runs, crit: dict, cfg):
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
        departs = math.nan
        for v in scan:
            if runs.cot(model, v) > 1.1 * np.polyval(coef, v):
                departs = float(v)
                break
        res[model] = {"r2_0_0.3": r2, "fit_0_0.2": [float(coef[0]), float(coef[1])], "departs_10pct": departs}  # first slope > 0.2 above the line
    return res


def _coc_optimum(runs: _Runs, crit: dict, cfg):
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
        res[model] = {"argmin": s_opt, "coc_min": c_opt, "grid_step": cfg.coc_step, "at": at,
                      "grid": grid.tolist(), "coc_grid": coc.tolist()}
    return res


def _crossover(runs: _Runs, crit: dict, cfg):
    """Claim 7: slope where the compliant COT crosses the rigid one (from below)."""
    c = min(crit["rigid"][0], crit["compliant"][0])
    grid = np.arange(0.0, c, cfg.slope_step)
    diff = np.array([runs.cot("compliant", s) - runs.cot("rigid", s) for s in grid])
    rel0 = runs.cot("compliant", 0.0) / runs.cot("rigid", 0.0) - 1.0
    rel02 = runs.cot("compliant", 0.2) / runs.cot("rigid", 0.2) - 1.0
    idx = np.where((diff[:-1] < 0) & (diff[1:] >= 0))[0]
    if len(idx) == 0:
        return {"slope": math.nan, "rel_diff_0": rel0, "rel_diff_0.2": rel02, "n_crossings": 0}
    lo, hi = _bisect(lambda s: runs.cot("compliant", s) < runs.cot("rigid", s), grid[idx[0]], grid[idx[0] + 1],
                     cfg.bisect_tol)
    rel_hi = runs.cot("compliant", 0.375) / runs.cot("rigid", 0.375) - 1.0 if c > 0.375 else math.nan
    return {"slope": 0.5 * (lo + hi), "rel_diff_0": rel0, "rel_diff_0.2": rel02, "rel_diff_0.375": rel_hi,
            "n_crossings": int(np.sum(np.diff(np.sign(diff)) != 0))}


def _elastic(runs: _Runs, sweep):
    """Claim 5: share of the steady-cycle input lost as elastic energy (compliant)."""
    fr = [r["elastic_fraction"] for r in sweep["compliant"] if r["feasible"]]
    return {
        "fraction_0": runs.get("compliant", 0.0).fractions["elastic"],
        "fraction_0.2": runs.get("compliant", 0.2).fractions["elastic"],
        "min_over_sweep": float(np.nanmin(fr)),
        "max_over_sweep": float(np.nanmax(fr)),
    }


def _frequency(runs: _Runs, cfg):
    """Claim 6: COT against the actuation frequency."""
    res = {"freqs": list(cfg.freqs)}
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
    step = _step_index(d["time"], t_step)
    return np.where(step % 2 == 0, d["torque_outer"], 0.0), step


def _torque_stats(time_s, torque, t_step, steady_step):
    """Mean and peak of leg 1's torque in its first and a steady stance; where a steady stance goes negative."""
    step = _step_index(time_s, t_step)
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


def _torque_study(robot, surface, cfg):
    """Claim 8 (and the Fig. 3 stiff-limit check): torque of leg 1 from rest; sign of the steady torque."""
    res = {}
    for model in ("rigid", "compliant"):
        m = {}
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
        step = _step_index(d["time"], robot.step_time)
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
        for name, rob, sur, n_sub in (("compliant", robot, surface, SimOptions().n_sub),
                                      ("stiff", robot.stiffened(STIFF_FACTOR), STIFF_SURFACE, STIFF_NSUB)):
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


# --------------------------------------------------------------------------------------------- figures
def _fig3(plt, path, traces, robot):
    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for ax, slope in zip(axes, (DEFAULT_SLOPE, -0.1)):
        tr = traces[f"{slope:g}"]
        t, tq, _ = tr["rigid"]
        ts, _ = tr["stiff"]
        tc, _ = tr["compliant"]
        ax.plot(ts.time, 1e3 * ts.torque(1), color="tab:orange", lw=2.6, alpha=0.7,
                label=f"compliant model, stiff limit (k x{STIFF_FACTOR:g}, k_s=1e5 N/m)")
        ax.plot(t, 1e3 * tq, color="k", lw=1.0, ls="--", label="rigid-leg ODE (13) + torque (16)")
        ax.plot(tc.time, 1e3 * tc.torque(1), color="tab:blue", lw=1.0, label="compliant model, default legs")
        for k in range(1, 10):
            ax.axvline(k * robot.step_time, color="0.85", lw=0.6, zorder=0)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel("motor torque of leg 1 [mN m]")
        ax.set_title(f"slope {slope:g} rad" + (" (downhill)" if slope < 0 else " (paper's default)"))
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time from rest [s]  (grey lines: step boundaries; leg 1 is in stance in odd intervals)")
    fig.suptitle("Paper Fig. 3: torque of one leg (leg 1) during five cycles from rest")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _prints(xy: np.ndarray) -> list[np.ndarray]:
    """Split an anchor path (n x 2, NaN in swing) into its footprints, one array per stance."""
    on = np.isfinite(xy[:, 0])
    edges = np.diff(np.r_[0, on.astype(int), 0])
    starts, stops = np.where(edges == 1)[0], np.where(edges == -1)[0]
    return [xy[a:b] for a, b in zip(starts, stops)]


def _fig4(plt, path, traces):
    tr = traces[f"{DEFAULT_SLOPE:g}"]
    ts, _ = tr["stiff"]
    tc, _ = tr["compliant"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    cmap = plt.get_cmap("viridis")
    models = ((ts, "stiff limit (rigid-like legs)"), (tc, "default compliant legs"))
    for row, (trace, name) in enumerate(models):
        for col, leg in enumerate((5, 6)):
            ax = axes[row, col]
            prints = _prints(1e3 * trace.anchor(leg))
            for k, pr in enumerate(prints):
                rel = pr - pr[0]
                color = cmap(k / max(len(prints) - 1, 1))
                ax.plot(rel[:, 0], rel[:, 1], color=color, lw=1.8,
                        label=f"cycle {k + 1} (touchdown at x = {pr[0, 0]:.0f} mm)")
                ax.plot(rel[-1, 0], rel[-1, 1], "s", color=color, ms=4)
            ax.plot(0, 0, "ko", ms=4)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x - x_touchdown, up the slope [mm]")
            ax.set_ylabel("y - y_touchdown, to the left [mm]")
            ax.set_title(f"{name}: leg {leg} ({'left' if leg % 2 else 'right'} back)", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    fig.suptitle("Paper Fig. 4: footprints (foot path on the ground) of back legs 5 and 6, cycles 1-5 from rest\n"
                 f"slope {DEFAULT_SLOPE:g} rad; each print drawn from its touchdown point (black dot) to liftoff "
                 "(square), true aspect", fontsize=11)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _fig5(plt, path, run):
    led = run.ledger
    n = np.arange(1, len(led) + 1)
    out = led[:, K.L_SLIDING] + led[:, K.L_GRAVITY] + led[:, K.L_KINETIC] + led[:, K.L_ELASTIC]
    err = np.abs(led[:, K.L_INPUT] - out) / np.abs(led[:, K.L_INPUT])
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    a.bar(n, 1e3 * led[:, K.L_INPUT], color="0.85", label="input: motor work (15)")
    a.plot(n, 1e3 * out, "k_", ms=22, mew=2, label="sum of outputs")
    for col, name, st in ((K.L_SLIDING, "sliding (19)", "o-"), (K.L_GRAVITY, "gravity (18)", "s-"),
                          (K.L_ELASTIC, "elastic, lost at liftoff (28)", "^-"), (K.L_KINETIC, "kinetic (21)", "d-")):
        a.plot(n, 1e3 * led[:, col], st, ms=4, lw=1, label=name)
    a.axhline(0.0, color="0.5", lw=0.6)
    a.set_ylabel("energy per step [mJ]")
    a.legend(fontsize=8, ncol=2)
    a.grid(alpha=0.3)
    b.semilogy(n, err, "o-", color="tab:purple", ms=4, label="|input - outputs| / input")
    b.axhline(0.004, color="tab:red", ls="--", lw=1, label="paper's max error, 0.4 %")
    b.set_ylabel("relative balance error [-]")
    b.set_xlabel("step number from rest (odd: left tripod, even: right tripod)")
    b.legend(fontsize=8)
    b.grid(alpha=0.3, which="both")
    fig.suptitle(f"Paper Fig. 5: energy per step from rest (compliant model, slope {DEFAULT_SLOPE:g} rad)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _fig6(plt, path, sweep, crit, coc_opt):
    fig, ax = plt.subplots(figsize=(9, 6))
    colors = {"rigid": "k", "compliant": "tab:blue"}
    for model in ("rigid", "compliant"):
        rows = [r for r in sweep[model] if r["feasible"]]
        s = np.array([r["slope"] for r in rows])
        ax.semilogy(s, [r["cot"] for r in rows], "-", color=colors[model], lw=1.5, label=f"COT, {model}")
        coc = np.array([r["coc"] for r in rows])
        ok = np.isfinite(coc)
        ax.semilogy(s[ok], coc[ok], "--", color=colors[model], lw=1.5, label=f"COC, {model}")
        o = coc_opt[model]
        ax.plot([o["argmin"]], [o["coc_min"]], "o", color=colors[model], ms=7,
                label=f"COC optimum, {model}: slope {o['argmin']:.3f}")
        ax.axvline(crit[model][0], color=colors[model], ls=":", lw=1.2,
                   label=f"critical slope, {model}: {crit[model][0]:.3f}")
    ax.axvline(0.3, color="tab:red", lw=0.8, alpha=0.5, label="paper's COC optimum, 0.3")
    ax.set_xlabel("slope lambda [rad]")
    ax.set_ylabel("COT, COC [-] (log scale)")
    ax.set_ylim(0.04, 30)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.set_title("Paper Fig. 6: cost of transport and cost of climbing vs slope (steady state)\n"
                 "compliant model with the heading held (hexcot's default)", fontsize=11)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _fig7(plt, path, trace, robot, step):
    t_step = robot.step_time
    sel = _step_index(trace.time, t_step) == step
    t = 1e3 * (trace.time[sel] - step * t_step)
    u_leg = 1e6 * trace.data[sel, K.T_U_LEG]
    u_surf = 1e6 * trace.data[sel, K.T_U_SURF]
    fig, ax = plt.subplots(figsize=(9, 5.5))
    ax.plot(t, u_leg, lw=1.6, label="legs (axial + hip springs), eq. (23)")
    ax.plot(t, u_surf, lw=1.6, label="surface (k_s), eq. (25)")
    ax.plot(t, u_leg + u_surf, "k--", lw=1.0, label="total, eq. (26)")
    ax.set_xlabel(f"time within a steady step [ms] (step {step + 1} from rest, left tripod)")
    ax.set_ylabel("elastic energy stored in the stance tripod [uJ]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    ax.set_title(f"Paper Fig. 7: elastic energy during one steady step (compliant, slope {DEFAULT_SLOPE:g} rad)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _fig7_stats(trace, robot, surface, step):
    """Numbers behind Fig. 7: when the surface energy reaches its all-sliding value, and for how long."""
    sel = _step_index(trace.time, robot.step_time) == step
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


def _fig8(plt, path, sweep, crit, cross):
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.5))
    rows = [r for r in sweep["compliant"] if r["feasible"]]
    s = np.array([r["slope"] for r in rows])
    for key, name, st in (("input_j", "total input, compliant", "k-"), ("sliding_j", "sliding", "o-"),
                          ("gravity_j", "gravity", "s-"), ("elastic_j", "elastic", "^-"),
                          ("kinetic_j", "kinetic", "d-")):
        a.plot(s, [1e3 * r[key] for r in rows], st, ms=3, lw=1.3, label=name)
    rr = [r for r in sweep["rigid"] if r["feasible"]]
    a.plot([r["slope"] for r in rr], [1e3 * r["input_j"] for r in rr], "k--", lw=1.3, label="total input, rigid")
    a.set_xlabel("slope lambda [rad]")
    a.set_ylabel("energy per steady cycle [mJ]")
    a.set_title("(a) energy per cycle by factor")
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    for model, st in (("rigid", "k--"), ("compliant", "b-")):
        rows = [r for r in sweep[model] if r["feasible"]]
        b.semilogy([r["slope"] for r in rows], [r["cot"] for r in rows], st, lw=1.5, label=f"COT, {model}")
        b.axvline(crit[model][0], color=st[0], ls=":", lw=1, label=f"critical slope, {model}: {crit[model][0]:.3f}")
    if math.isfinite(cross["slope"]):
        b.axvline(cross["slope"], color="tab:red", lw=1, label=f"crossover: {cross['slope']:.3f}")
    b.set_xlabel("slope lambda [rad]")
    b.set_ylabel("COT [-] (log scale)")
    b.set_title("(b) COT, rigid vs compliant legs")
    b.grid(alpha=0.3, which="both")
    b.legend(fontsize=8)
    fig.suptitle("Paper Fig. 8: energy per steady cycle by consumption factor vs slope "
                 "(compliant model: heading held, hexcot's default)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _fig9(plt, path, freq):
    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(figsize=(9, 5.5))
    f = freq["freqs"]
    for model, color in (("rigid", "k"), ("compliant", "tab:blue")):
        for slope, st in ((DEFAULT_SLOPE, "o-"), (0.0, "s--")):
            d = freq[f"{model}_{slope:g}"]
            ax.plot(f, d["cot"], st, color=color, ms=4, lw=1.3,
                    label=f"{model}, slope {slope:g} (spread {100 * d['spread']:.1f} %)")
    ax.set_xscale("log")
    ax.set_xticks(f)
    ax.set_xticklabels([f"{v:g}" for v in f], fontsize=8)
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("actuation (cycle) frequency f_c [Hz]")
    ax.set_ylabel("COT [-]")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Paper Fig. 9: cost of transport vs actuation frequency (steady state)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------------------------- claims
def _claims(v) -> list[dict]:
    bal, spd, crit, lin, coc, el, fq, cross, tq, stiff, stick = (
        v["balance"], v["speed"], v["critical_slope"], v["linearity"], v["coc_optimum"], v["elastic"],
        v["frequency"], v["crossover"], v["torque"], v["stiff_limit"], v["stick"])
    claims = []

    # 0. simulation vs ODE (Fig. 3)
    mx, rms = stiff["max_torque_rel"]["0.2"], stiff["rms_torque_rel"]["0.2"]
    claims.append({
        "id": "torque_match",
        "claim": "Fig. 3: the multibody simulation's torque matches the ODE (13)+(16) \"nearly perfectly\".",
        "paper": "nearly perfect match",
        "hexcot": f"stiff-limit compliant model vs rigid ODE, leg 1 over five cycles from rest at slope 0.2: max "
                  f"deviation {_pct(mx, '.2f')}, RMS {_pct(rms, '.3f')} of the peak torque; steady COT differs by "
                  f"{_pct(stiff['cot_rel']['0.2'], '+.4f')}, speed by {_pct(stiff['speed_rel']['0.2'], '+.4f')}",
        "agrees": "yes" if mx < 0.02 else ("partly" if rms < 0.02 else "no"),
        "note": "hexcot's two models are independent codes (explicit time stepping with stick/slip vs an ODE). "
                "Downhill (slope -0.1, lower panel of Fig. 3) the curves still agree except in a narrow spike "
                f"where the rigid foot's slip velocity passes through zero (max deviation "
                f"{_pct(stiff['max_torque_rel']['-0.1'], '.0f')}, RMS {_pct(stiff['rms_torque_rel']['-0.1'], '.1f')}, "
                f"{_pct(stiff['max_torque_rel_off_mid']['-0.1'], '.1f')} away from mid-step): "
                "there the Coulomb force of the ODE flips instantly while the stiff springs let the foot stick "
                "for a moment.",
    })

    # 1. energy balance
    order = bal["order"]
    claims.append({
        "id": "energy_balance",
        "claim": "Energy input (15) equals the sum of the outputs, max relative numerical error 0.4 % (Fig. 5).",
        "paper": "0.4 %",
        "hexcot": f"max over all steps from rest {_pct(bal['default_max'], '.4f')} (compliant, slope 0.2, "
                  f"n_sub={bal['n_sub_default']}); steady cycle {_pct(bal['default_steady'], '.4f')}; rigid ODE "
                  f"{_f(bal['rigid_max'], '.1e')}. Error ~ dt^p with p = {_f(order['0.2'], '.2f')} (slope 0.2), "
                  f"{_f(order['0'], '.2f')} (slope 0)",
        "agrees": "yes" if bal["default_max"] < 0.004 else "no",
        "note": f"{_f(0.004 / bal['default_max'], '.0f')}x below the paper's bound; the error is the time-stepping "
                "error of velocity Verlet + trapezoidal power and falls "
                + ("roughly as dt^2" if all(1.6 <= order[k] <= 2.4 for k in order) else "with dt")
                + " (table below). The rigid ODE's "
                "ledger closes to the integrator's tolerance.",
    })

    # 2. speed
    vals = [spd[m][k] for m in ("rigid", "compliant") for k in ("0", "0.2")]
    dev = max(abs(x / 0.4 - 1.0) for x in vals)
    claims.append({
        "id": "speed",
        "claim": "Steady speed roughly 0.4 m/s (Fig. 5, from rest to steady state).",
        "paper": "~0.4 m/s",
        "hexcot": f"rigid {spd['rigid']['0']:.3f} (slope 0) / {spd['rigid']['0.2']:.3f} (slope 0.2) m/s; "
                  f"compliant {spd['compliant']['0']:.3f} / {spd['compliant']['0.2']:.3f} m/s; "
                  f"leg tip speed {spd['nominal']:.3f} m/s",
        "agrees": "yes" if dev <= 0.10 else ("partly" if dev <= 0.25 else "no"),
        "note": f"Largest deviation from 0.4 m/s: {_pct(dev)}. On level ground both models run at ~0.4 m/s; on the "
                "0.2 slope they are slower (gravity). The paper's eq. (3) V_nom = 4 f_c alpha_step L0 = "
                f"{4 * 10 * math.pi / 3 * 0.02:.2f} m/s cannot be the legs' speed if the robot runs at 0.4 m/s "
                "(misprint); hexcot's legs turn at 2 f_c alpha_step (each tripod in stance half a cycle).",
    })

    # 3. COT vs slope
    r2 = {m: lin[m]["r2_0_0.3"] for m in lin}
    hc = v["heading_comparison"]
    held, free = hc["held"], hc["free"]
    ch, cf = held["critical_slope"][0], free["critical_slope"][0]

    def mono(d):
        sc = d["scan"]
        return (f"monotone on a {sc['grid_step']:g} grid around it" if sc["monotone"] else
                f"not monotone on a {sc['grid_step']:g} grid around it, largest feasible slope there "
                f"{sc['largest_feasible']:.4f}")

    claims.append({
        "id": "cot_linear_then_critical",
        "claim": "COT rises almost linearly with the slope (until ~0.4), then blows up at a critical slope where "
                 "the robot cannot advance (Figs. 6, 8).",
        "paper": "linear to ~0.4, then exponential",
        "hexcot": f"critical slope (bisection on feasibility): rigid {crit['rigid'][0]:.4f} rad (closed form "
                  f"atan(mu sinc(alpha_step/2)) = {v['critical_slope_rigid_closed_form']:.4f}; feasibility "
                  + ("monotone" if v["feasibility_scan"]["rigid"]["monotone"] else "not monotone")
                  + f"), compliant {ch:.4f} rad (heading held; feasibility {mono(held)}); for comparison, "
                  f"compliant with the paper's free yaw {cf:.4f} rad (feasibility {mono(free)}); R^2 of a line "
                  f"through COT over 0..0.3: rigid {_f(r2['rigid'], '.4f')}, compliant {_f(r2['compliant'], '.4f')}; "
                  f"COT rises >10 % above the 0..0.2 line (extrapolated) from slope rigid "
                  f"{_f(lin['rigid']['departs_10pct'], '.3f')}, "
                  f"compliant {_f(lin['compliant']['departs_10pct'], '.3f')}",
        "agrees": "yes" if min(r2.values()) > 0.98 and all(math.isfinite(crit[m][0]) for m in crit)
        else "partly",
        "note": "Same shape. In the rigid model the blow-up is COT ~ 1/speed as the speed falls towards 0 at the "
                f"critical slope ({_f(v['crit_speed']['rigid'], '.2g')} m/s at the last feasible slope), "
                "the quasi-static limit where the sweep-averaged Coulomb thrust mu N sin(a_s/2)/(a_s/2) equals "
                "m g sin(lambda). The compliant robot "
                + ("stalls earlier" if ch < crit["rigid"][0] else "stalls at a slope no gentler than the rigid one")
                + ": after each touchdown its tripod's force has to build up through the springs, so its mean "
                "thrust stays below that limit. With the heading held (hexcot's default) its speed falls "
                + ("steadily " if held["speed_0.01_below_mps"] > held["speed_at_critical_mps"] > 0 else "")
                + f"with the slope, from {held['speed_0.01_below_mps']:.3f} m/s 0.01 rad below the critical slope to "
                f"{held['speed_at_critical_mps']:.3f} m/s (COT {_f(held['cot_at_critical'], '.2f')}) at it; just "
                f"beyond, the run from rest {_ends(held['beyond'])}. With the paper's free yaw (eq. 8; comparison, "
                "see 'Observations') a heading offset grows on slopes and "
                + (f"the critical slope drops to {cf:.4f}, where the robot still runs at "
                   f"{free['speed_at_critical_mps']:.3f} m/s with its body turned "
                   f"{abs(free['yaw_at_critical_rad']):.2f} rad off the fall line; just beyond, the run turns "
                   f"further ({abs(free['beyond']['yaw_end_rad']):.2f} rad) and {_ends(free['beyond'])}"
                   if cf < ch else
                   f"the critical slope is {cf:.4f} (speed {free['speed_at_critical_mps']:.3f} m/s there)")
                + ". The paper's rigid curve stays linear a little further (to ~0.4); hexcot's COT is convex from "
                "the start, more so with compliant legs.",
    })

    # 4. COC optimum
    o = coc

    def inc(m, s):
        return o[m]["at"][s]["increase"]

    claims.append({
        "id": "coc_optimum",
        "claim": "Interior optimum of the cost of climbing at slope 0.3; slopes 0.2 or 0.4 cost ~15 % more (Fig. 6).",
        "paper": "optimum 0.3; +15 % at 0.2 and 0.4",
        "hexcot": f"rigid: optimum {o['rigid']['argmin']:.3f} (COC {o['rigid']['coc_min']:.3f}), "
                  f"{_pct(inc('rigid', '0.2'), '+.1f')} at 0.2, {_pct(inc('rigid', '0.4'), '+.1f')} at 0.4; "
                  f"compliant: optimum {o['compliant']['argmin']:.3f} (COC {o['compliant']['coc_min']:.3f}), "
                  f"{_pct(inc('compliant', '0.2'), '+.1f')} at 0.2, "
                  + (f"{_pct(inc('compliant', '0.4'), '+.1f')} at 0.4" if math.isfinite(inc('compliant', '0.4'))
                     else "infinite at 0.4 (beyond its critical slope)"),
        "agrees": "yes" if abs(o["rigid"]["argmin"] - 0.3) <= 0.05 and 0.075 <= inc("rigid", "0.2") <= 0.3
        and 0.075 <= inc("rigid", "0.4") <= 0.3 else "partly",
        "note": "Both models have an interior COC optimum (COC is infinite on the level and at the critical slope). "
                f"The rigid optimum is within {abs(o['rigid']['argmin'] - 0.3):.3f} of the paper's 0.3, but the "
                "curve is lopsided: flatter towards gentle slopes and steeper towards 0.4, which is close to "
                "hexcot's critical slope. "
                + ("The compliant optimum is lower because its critical slope is lower. "
                   if o["compliant"]["argmin"] < o["rigid"]["argmin"] and crit["compliant"][0] < crit["rigid"][0]
                   else "")
                + f"(Fine sweep step {o['rigid']['grid_step']:g}, parabola through the points around the minimum.)",
    })

    # 5. elastic fraction
    claims.append({
        "id": "elastic_fraction",
        "claim": "Elastic losses (28) are 10-15 % of the input (Sec. V.B: 15 %, rest sliding and gravity; Sec. VI: "
                 "10-15 %).",
        "paper": "10-15 %",
        "hexcot": f"compliant, steady cycle: {_pct(el['fraction_0'])} at slope 0, {_pct(el['fraction_0.2'])} at "
                  f"slope 0.2; {_pct(el['min_over_sweep'])} .. {_pct(el['max_over_sweep'])} over 0..critical",
        "agrees": "yes" if 0.095 <= el["fraction_0"] <= 0.155 and 0.095 <= el["fraction_0.2"] <= 0.155
        else "partly",
        "note": "Elastic energy still stored at liftoff, lost. "
                + "".join(f"At slope {k}, {_pct(el['fraction_' + k])}: "
                          + ("within the paper's range. " if 0.095 <= el["fraction_" + k] <= 0.155 else
                             ("below" if el["fraction_" + k] < 0.095 else "above") + " the paper's range. ")
                          for k in ("0", "0.2"))
                + (f"Over the sweep it ranges from {_pct(el['min_over_sweep'])} to {_pct(el['max_over_sweep'])}, "
                   "dipping below 10 % at intermediate slopes." if el["min_over_sweep"] < 0.095 else ""),
    })

    # 6. frequency
    sp = {k: fq[k]["spread"] for k in ("rigid_0.2", "compliant_0.2", "rigid_0", "compliant_0")}
    sp10 = {k: fq[k]["spread_ge_10hz"] for k in sp}
    fr = fq["freqs"]
    claims.append({
        "id": "frequency",
        "claim": "COT is nearly independent of the actuation frequency, more so at high frequency (Fig. 9).",
        "paper": "minor effect",
        "hexcot": f"(max - min) / mean of COT over {fr[0]:g}..{fr[-1]:g} Hz: slope 0.2 rigid {_pct(sp['rigid_0.2'])}, "
                  f"compliant {_pct(sp['compliant_0.2'])}; slope 0 rigid {_pct(sp['rigid_0'])}, compliant "
                  f"{_pct(sp['compliant_0'])}. Over 10..{fr[-1]:g} Hz: "
                  + ", ".join(f"{k.replace('_', ' slope ')} {_pct(sp10[k])}" for k in sp10),
        "agrees": "yes" if max(sp.values()) <= 0.05 else ("partly" if max(sp.values()) <= 0.3 else "no"),
        "note": "Speed scales with f_c while the energy per metre barely changes. The compliant model on level "
                "ground is the exception at low frequency, where the springs' loading phase is a larger share of "
                "a slow step; above 10 Hz it is flat too, as the paper says.",
    })

    # 7. compliant vs rigid
    claims.append({
        "id": "compliant_vs_rigid",
        "claim": "Compliant legs' COT is slightly below the rigid legs' at small slopes and substantially above at "
                 "large ones (Fig. 8).",
        "paper": "slightly lower, then substantially higher",
        "hexcot": f"crossover at slope {_f(cross['slope'], '.3f')}; compliant vs rigid COT "
                  f"{_pct(cross['rel_diff_0'], '+.1f')} at slope 0, {_pct(cross['rel_diff_0.2'], '+.1f')} at 0.2, "
                  f"{_pct(cross.get('rel_diff_0.375'), '+.1f')} at 0.375",
        "agrees": ("yes" if abs(cross["rel_diff_0"]) <= 0.2 else "partly") if math.isfinite(cross["slope"])
        else "no",
        "note": "Qualitatively the same (one crossover, compliant far costlier near its lower critical slope), but "
                "at small slopes hexcot's compliant legs are much cheaper, not slightly. Sliding is most of the "
                "cost on gentle slopes, and a compliant foot sticks for part of its stance (tripod mean "
                f"{_pct(stick['compliant_0']['tripod_mean'], '.0f')} of a steady stance on the level, "
                f"{_pct(stick['compliant_0.2']['tripod_mean'], '.0f')} at slope 0.2) while a rigid foot slides "
                f"throughout (stiff limit: {_pct(stick['stiff_0']['tripod_mean'], '.1f')}). The paper does not give its hip positions, inertia or how its legs "
                "load, which set how long the feet stick.",
    })

    # 8. torque
    rt, ct = tq["rigid"], tq["compliant"]

    def neg_text(m):
        d = tq[m]
        parts = []
        for s in ("0.2", "0"):
            parts.append(f"slope {s}: " + ("negative" if d[s]["negative"] else "never negative")
                         + f" (min {1e3 * d[s]['steady_min']:.3f} mN m)")
        d1 = d["-0.1"]
        if d1 and d1["negative"]:
            parts.append(f"slope -0.1: negative over {d1['neg_phase'][0]:.2f}..{d1['neg_phase'][1]:.2f} of the step")
        parts.append(f"negative only below slope {_f(d['onset_slope'], '.3f')}")
        return "; ".join(parts)

    fs = tq["rigid_forward_slip"]
    paper_neg = rt["0.2"]["negative"] and ct["0.2"]["negative"]
    claims.append({
        "id": "torque_shape",
        "claim": "Torque is substantially higher in the first cycle than later; it becomes negative shortly after "
                 "mid-step as the legs slide in the direction of locomotion (Fig. 3).",
        "paper": "first cycle higher; negative after mid-step",
        "hexcot": f"first vs steady stance of leg 1 (slope 0.2): mean torque x{rt['0.2']['mean_ratio']:.2f} rigid, "
                  f"x{ct['0.2']['mean_ratio']:.2f} compliant; peak x{rt['0.2']['peak_ratio']:.2f} rigid, "
                  f"x{ct['0.2']['peak_ratio']:.2f} compliant. Rigid: {neg_text('rigid')}. Compliant: "
                  f"{neg_text('compliant')}",
        "agrees": "yes" if paper_neg and rt["0.2"]["mean_ratio"] > 1.2 else "partly",
        "note": "First part agrees: from rest the legs slide more, so the torque stays at its Coulomb ceiling "
                "mu F_n L0 longer (the peak itself is the same in every step). The negative torque does not "
                "appear on level or uphill ground: a rigid leg's torque is mu F_n L0 (wl - v cos alpha) / |v_tip| "
                f"(eq. 16 with its moment arm), negative only when v cos alpha > wl = {tq['nominal_speed_mps']:.3f} "
                f"m/s, but the steady body speed peaks at {fs['0']['max_speed_mps']:.3f} m/s on the level and "
                f"{fs['0.2']['max_speed_mps']:.3f} m/s at slope 0.2 (so on the level the torque only dips to "
                f"{1e3 * rt['0']['steady_min']:.3f} mN m, at phase {rt['0']['steady_min_phase']:.2f} of the step). The rigid feet do slide forward, the paper's "
                "mechanism, from shortly after mid-step on level ground (forward slip over phase "
                + (" and ".join(f"{a:.2f}..{b:.2f}" for a, b in fs["0"]["forward_slip_phases"])
                   if fs["0"]["forward_slip_phases"] else "none")
                + " of the step), but the slip's component across the leg, which sets the torque's sign, is still "
                "backward. Only downhill, where the body outruns the leg tips, does the torque go negative around "
                "mid-step. The paper's printed V_nom (eq. 3, 0.84 m/s) would make the legs faster still, so it "
                "does not explain the difference; the paper does not say what slope or speed its Fig. 3 is for.",
    })
    return claims


# --------------------------------------------------------------------------------------------- report
def _markdown(v, claims, cfg, runtime_s) -> str:
    bal, sweep, coc, fq, tq = v["balance"], v["sweep"], v["coc_optimum"], v["frequency"], v["torque"]
    lines = []
    add = lines.append
    add(f"# Reproduction of {PAPER}")
    add("")
    add("Regenerate with `hexcot reproduce --out docs`"
        + (" (this report was made with `--quick`: coarser sweeps)." if cfg.quick else "."))
    add("")
    add(f"Generated by `costmodel/reproduce.py` in {runtime_s:.1f} s ({v['n_runs']} steady-state runs in the "
        "sweeps). Every number below was computed in that run; nothing is tuned to the paper. Robot and surface "
        "are the paper's (Sec. II.D): m = 0.03 kg, k_l = 100 N/m, k_r = 0.008 N m/rad, L0 = 0.02 m, "
        "alpha_0 = -pi/6, alpha_step = pi/3, w = 0.04 m, f_c = 10 Hz, mu = 0.5, k_s = 100 N/m; slope 0.2 rad unless "
        "stated. The paper leaves the hip positions and the yaw inertia open; hexcot uses hips 0.04 m apart "
        "along a 0.10 m body (a uniform rectangle for the inertia). \"Rigid\" is the rigid-leg ODE (13) with "
        "torque (16); \"compliant\" is the sliding-spring-leg model (eqs. 4-8, 23-28) with the heading held by an "
        "ideal steering torque, the default (see docs/model.md item 13), at its default time step "
        f"(n_sub = {bal['n_sub_default']} per step); \"stiff limit\" is the compliant model with both leg springs "
        f"x{STIFF_FACTOR:g} on k_s = 1e5 N/m (n_sub = {STIFF_NSUB}). All claims and figures use these defaults; "
        "the paper's free yaw (eq. 8) appears only in the heading study under 'Observations', which shows why "
        "hexcot holds the heading.")
    add("")
    add("## Claims")
    add("")
    add("| # | claim (paper) | paper | hexcot | agrees? | note |")
    add("|---|---|---|---|---|---|")
    for i, c in enumerate(claims):
        cells = [str(i), c["claim"], c["paper"], c["hexcot"], f"**{c['agrees']}**", c["note"]]
        add("| " + " | ".join(x.replace("|", "\\|").replace("\n", " ") for x in cells) + " |")
    add("")
    add("Known differences between the paper's equations and hexcot (see also the notes above):")
    add("")
    add("* Eq. (3) prints V_nom = 4 f_c alpha_step L0 (0.84 m/s), twice the legs' tip speed if each tripod is in "
        f"stance for half a cycle; hexcot uses 2 f_c alpha_step L0 = {tq['nominal_speed_mps']:.3f} m/s, which "
        "matches the paper's own ~0.4 m/s.")
    add("* Eq. (16) as printed has no moment arm (force times a unit cross product); hexcot's torque is the "
        "moment of the foot's friction force about the hip, mu F_n L0 x (unit cross product).")
    add("* Eq. (11)-(12) use m g as the normal load; hexcot uses m g cos(lambda) on a slope.")
    hc = v["heading_comparison"]
    add("* Eq. (8) lets the yaw integrate the legs' moment; hexcot holds the heading at zero by default (an ideal "
        "steering torque that does no work, since the yaw rate is 0; docs/model.md item 13), because the free "
        "heading is unstable on slopes (see 'Observations'). Lateral motion stays free. Free yaw changes COT by "
        f"at most {_pct(hc['cot_rel_max_abs'], '.2f')} at slopes "
        + ", ".join(f"{x:g}" for x in hc["cot_rel_slopes"])
        + f", but moves the compliant critical slope ({hc['free']['critical_slope'][0]:.4f} rad free vs "
        f"{hc['held']['critical_slope'][0]:.4f} held).")
    add("* The hip positions and the yaw inertia are not in the paper. The hips only matter for the compliant "
        "model (the rigid tripod's lateral forces and moments cancel); with the heading held the yaw inertia "
        + ("has no effect" if abs(hc["inertia_check"]["cot_rel"]) < 1e-9 else "has a small effect")
        + f" (x{hc['inertia_check']['factor']:g} changes COT at slope {DEFAULT_SLOPE:g} by "
        f"{_f(hc['inertia_check']['cot_rel'], '.1e')}); it matters with free yaw.")
    add("")

    add("## 1. Energy balance and its convergence in the time step")
    add("")
    add("Compliant model from rest to steady state; error = |W_in - (sliding + gravity + kinetic + elastic)| / W_in. "
        "\"max\" is over every step from rest, \"steady\" is the last (steady) cycle.")
    add("")
    add("| n_sub (steps per step) | dt [ms] | max, slope 0 | max, slope 0.2 | steady, slope 0.2 | COT, slope 0.2 |")
    add("|---|---|---|---|---|---|")
    for r in bal["table"]:
        add(f"| {r['n_sub']} | {1e3 * r['dt_s']:.4f} | {_f(r['max_0'], '.2e')} | {_f(r['max_0.2'], '.2e')} | "
            f"{_f(r['steady_0.2'], '.2e')} | {_f(r['cot_0.2'], '.6f')} |")
    add("")
    add(f"Fitted order (error ~ dt^p): p = {_f(bal['order']['0'], '.2f')} at slope 0, "
        f"{_f(bal['order']['0.2'], '.2f')} at slope 0.2. The paper's bound is 0.4 % = 4e-3.")
    add("")
    add("![Fig. 5](figures/fig5_energy_per_step.png)")
    add("")

    add("## 2. Torque of one leg (Fig. 3) and footprints (Fig. 4)")
    add("")
    st = v["stiff_limit"]
    add(f"Stiff limit vs rigid ODE, leg 1, five cycles from rest: max |difference| / peak torque = "
        f"{_pct(st['max_torque_rel']['0.2'], '.3f')} (RMS {_pct(st['rms_torque_rel']['0.2'], '.3f')}) at slope "
        f"0.2; {_pct(st['max_torque_rel']['-0.1'], '.1f')} (RMS {_pct(st['rms_torque_rel']['-0.1'], '.1f')}) at "
        f"slope -0.1, concentrated in the narrow spike at mid-step (outside +-5 % of the step around mid-step "
        f"the max is {_pct(st['max_torque_rel_off_mid']['-0.1'], '.1f')}), where the rigid foot's slip velocity "
        "passes through zero: the ODE's Coulomb force flips instantly there, while the stiff compliant foot "
        "sticks for a moment.")
    add("")
    add("| model | slope | mean torque, first stance [mN m] | mean torque, steady stance [mN m] | ratio | "
        "min in steady stance [mN m] | negative? |")
    add("|---|---|---|---|---|---|---|")
    for m in ("rigid", "compliant"):
        for s in ("0", "0.2", "-0.1"):
            d = tq[m][s]
            if d is None:
                continue
            negtxt = (f"yes, phase {d['neg_phase'][0]:.2f}..{d['neg_phase'][1]:.2f}" if d["negative"] else "no")
            add(f"| {m} | {s} | {1e3 * d['first_mean']:.3f} | {1e3 * d['steady_mean']:.3f} | "
                f"{_f(d['mean_ratio'], '.2f') if d['steady_mean'] > 0 else 'n/a'} | {1e3 * d['steady_min']:.4f} | "
                f"{negtxt} |")
    add("")
    add(f"Slope below which the steady torque goes negative: rigid {_f(tq['rigid']['onset_slope'], '.3f')}, "
        f"compliant {_f(tq['compliant']['onset_slope'], '.3f')} rad (downhill). Fig. 3's lower panel shows slope "
        "-0.1, where the torque does go negative around mid-step.")
    add("")
    add("![Fig. 3](figures/fig3_torque.png)")
    add("")
    stick = v["stick"]
    add("Each print is drawn from its touchdown point. The first print is an arc (the robot is slow, the leg "
        "sweeps its foot over the ground); as the robot speeds up the prints curl into the paper's gamma shape. "
        "In the stiff limit the feet slide through the whole stance (stuck "
        f"{_pct(stick['stiff_0.2']['tripod_mean'], '.1f')} of a steady stance at slope 0.2); the default "
        f"compliant feet stick {_pct(stick['compliant_0.2']['tripod_mean'], '.0f')} of the stance at slope 0.2 "
        f"and {_pct(stick['compliant_0']['tripod_mean'], '.0f')} on the level (tripod mean), so their prints "
        "are shorter and do not return to the touchdown line.")
    add("")
    add("![Fig. 4](figures/fig4_footprints.png)")
    add("")

    add("## 3. COT and COC vs slope (Figs. 6, 8)")
    add("")
    crit = v["critical_slope"]
    add(f"Critical slope (largest feasible, bisection to {cfg.bisect_tol:g}): rigid {crit['rigid'][0]:.4f}, "
        f"compliant {crit['compliant'][0]:.4f} rad (heading held). COC optimum: rigid "
        f"{coc['rigid']['argmin']:.3f}, compliant {coc['compliant']['argmin']:.3f}. Compliant/rigid COT crossover: {_f(v['crossover']['slope'], '.3f')}.")
    add("")
    add("| slope | speed rigid [m/s] | COT rigid | COC rigid | speed compliant [m/s] | COT compliant | "
        "COC compliant | elastic share (compliant) |")
    add("|---|---|---|---|---|---|---|---|")
    rig = {round(r["slope"], 6): r for r in sweep["rigid"]}
    com = {round(r["slope"], 6): r for r in sweep["compliant"]}
    show = [s for s in np.arange(0.0, 0.5, 0.05)]
    for s in show:
        key = round(float(s), 6)
        rr = rig.get(key) or _row_of(v["runs_obj"], "rigid", s)
        cc = com.get(key) or _row_of(v["runs_obj"], "compliant", s)
        add(f"| {s:.2f} | {_f(rr['speed_mps'], '.4f')} | {_f(rr['cot'], '.4f')} | {_f(rr['coc'], '.4f')} | "
            f"{_f(cc['speed_mps'], '.4f')} | {_f(cc['cot'], '.4f')} | {_f(cc['coc'], '.4f')} | "
            f"{_pct(cc['elastic_fraction']) if cc['feasible'] else 'n/a'} |")
    add("")
    add("(inf: the robot cannot advance.)")
    add("")
    add("![Fig. 6](figures/fig6_cot_coc.png)")
    add("")
    add("![Fig. 8](figures/fig8_energy_by_factor.png)")
    add("")

    add("## 4. Elastic energy during a step (Fig. 7)")
    add("")
    e7 = v["fig7"]
    add(f"Both energies rise while the springs load after touchdown. After {1e3 * e7['plateau_start_s']:.1f} ms "
        f"all three feet slide, |f| = mu F_n, and the surface energy sits at its sliding value "
        f"sum (mu F_n)^2 / (2 k_s) = {1e6 * e7['plateau_j']:.1f} uJ (eq. 27) for {_pct(e7['plateau_fraction'], '.0f')} "
        "of the step, as in the paper; the legs' energy keeps changing because the force turns relative to the "
        "leg (at the tip the hip spring, L0^2/k_r, is softer than the axial one, 1/k_l). The paper's \"almost "
        "linear\" rise of the leg energy is seen only during the loading stage. Elastic energy left at liftoff: "
        f"{1e6 * e7['at_liftoff_j']:.1f} uJ per step.")
    add("")
    add("![Fig. 7](figures/fig7_elastic.png)")
    add("")

    add("## 5. COT vs actuation frequency (Fig. 9)")
    add("")
    add("| f_c [Hz] | " + " | ".join(f"COT {k.replace('_', ', slope ')}" for k in
                                    ("rigid_0.2", "compliant_0.2", "rigid_0", "compliant_0")) + " | speed compliant, "
        "slope 0.2 [m/s] |")
    add("|---|---|---|---|---|---|")
    for i, f in enumerate(fq["freqs"]):
        add(f"| {f:g} | " + " | ".join(_f(fq[k]["cot"][i], ".4f") for k in
                                      ("rigid_0.2", "compliant_0.2", "rigid_0", "compliant_0"))
            + f" | {_f(fq['compliant_0.2']['speed_mps'][i], '.3f')} |")
    add("")
    add("![Fig. 9](figures/fig9_cot_vs_freq.png)")
    add("")

    add("## Observations on the simulator")
    add("")
    yaw = v["yaw_free"]
    hc = v["heading_comparison"]
    held, free = hc["held"], hc["free"]
    add("### Why hexcot holds the heading")
    add("")
    finite = {k: d for k, d in yaw.items() if math.isfinite(d["efold_cycles"])}
    grows = [k for k, d in finite.items() if float(k) > 0]
    add("**Free yaw (the paper's eq. 8, `SimOptions(heading_hold=False)`) is unstable on slopes.** The left tripod "
        "steps first, so the body starts with a small yaw offset. The table follows the cycle-mean yaw over 60 "
        "cycles from rest; the e-folding time is that of its growth between cycles 20 and 60"
        + (f" (it grows on slopes {', '.join(grows)}" if grows else " (it does not grow on any slope here")
        + (f"; on level ground it stays constant, e-folding {_f(yaw['0']['efold_cycles'], '.0f')})."
           if "0" in yaw and not math.isfinite(yaw["0"]["efold_cycles"]) else ").")
        + " 'Cycles to steady' and the yaw then are those of a normal free-yaw run, stopped by the steady-state "
        "test (cycle-mean speed change <= 1e-4).")
    add("")
    add("| slope | yaw at cycle 20 [rad] | yaw at cycle 60 [rad] | e-folding [cycles] | cycles to 'steady' | "
        "yaw when declared steady [rad] |")
    add("|---|---|---|---|---|---|")
    for sl, d in yaw.items():
        add(f"| {sl} | {d['yaw_at_cycle_20']:.4f} | {d['yaw_at_cycle_60']:.4f} | {_f(d['efold_cycles'], '.0f')} | "
            f"{d['steady_cycles']} | {d['yaw_when_steady']:.4f} |")
    add("")
    worst = max(abs(d["yaw_when_steady"]) for d in yaw.values())
    fs_free, fs_held = free["scan"], held["scan"]
    text = ("With free yaw the steady-state test fires before the heading diverges at these slopes (|yaw| at most "
            f"{worst:.3f} rad when declared steady), so free-yaw COT differs little from the held heading's "
            f"(at most {_pct(hc['cot_rel_max_abs'], '.2f')} at slopes "
            + ", ".join(f"{x:g}" for x in hc["cot_rel_slopes"]) + "). Near the critical slope the two time scales "
            "meet: a run either settles first or turns across the slope and stalls")
    if not fs_free["monotone"]:
        text += (", which makes free-yaw feasibility non-monotone in the slope (feasible above the bisection "
                 f"result {free['critical_slope'][0]:.4f} at: "
                 + (", ".join(f"{x:.4f}" for x in fs_free["feasible_above"]) or "none")
                 + "; infeasible below it at: "
                 + (", ".join(f"{x:.4f}" for x in fs_free["infeasible_below"]) or "none")
                 + f"; grid step {fs_free['grid_step']:g}).")
    else:
        text += (f"; on a {fs_free['grid_step']:g} grid around the free-yaw bisection result this run found "
                 "feasibility monotone all the same.")
    add(text)
    add("")
    add("**Held heading (the default).** The yaw stays "
        + ("exactly 0" if hc["held_max_abs_yaw"] == 0 else "near 0")
        + " (largest |yaw| over 60-cycle runs at slopes " + ", ".join(f"{x:g}" for x in YAW_SLOPES)
        + f": {_f(hc['held_max_abs_yaw'], '.1e')} rad). Side by side:")
    add("")
    add("| | heading held (default) | free yaw (eq. 8) |")
    add("|---|---|---|")

    def scan_txt(d):
        sc = d["scan"]
        if sc["monotone"]:
            return f"monotone (step {sc['grid_step']:g})"
        return (f"not monotone (step {sc['grid_step']:g}): feasible above at "
                + (", ".join(f"{x:.4f}" for x in sc["feasible_above"]) or "none") + "; infeasible below at "
                + (", ".join(f"{x:.4f}" for x in sc["infeasible_below"]) or "none"))

    add(f"| critical slope (bisection to {cfg.bisect_tol:g}) [rad] | {held['critical_slope'][0]:.4f} | "
        f"{free['critical_slope'][0]:.4f} |")
    add(f"| feasibility on a fine grid around it | {scan_txt(held)} | {scan_txt(free)} |")
    add(f"| largest feasible slope on that grid [rad] | {_f(fs_held['largest_feasible'], '.4f')} | "
        f"{_f(fs_free['largest_feasible'], '.4f')} |")
    add(f"| speed 0.01 rad below the critical slope [m/s] | {held['speed_0.01_below_mps']:.3f} | "
        f"{free['speed_0.01_below_mps']:.3f} |")
    add(f"| speed at the critical slope [m/s] | {held['speed_at_critical_mps']:.3f} | "
        f"{free['speed_at_critical_mps']:.3f} |")
    add(f"| COT at the critical slope | {_f(held['cot_at_critical'], '.2f')} | {_f(free['cot_at_critical'], '.2f')} |")
    add(f"| yaw when steady at the critical slope [rad] | {held['yaw_at_critical_rad']:.3f} | "
        f"{free['yaw_at_critical_rad']:.3f} |")
    add("| first infeasible slope of the bisection: run from rest | "
        + " | ".join(f"{d['beyond']['slope']:.4f}: {_ends(d['beyond'])}, "
                     f"yaw {d['beyond']['yaw_end_rad']:.3f} rad" for d in (held, free)) + " |")
    add("")
    add("| slope [rad] | COT held | COT free | free vs held | speed held [m/s] | speed free [m/s] | "
        "free: yaw at the end [rad] | cycles held / free |")
    add("|---|---|---|---|---|---|---|---|")
    for r in hc["rows"]:
        add(f"| {r['slope']:.4f}{' *' if r['near_critical'] else ''} | {_f(r['cot_held'], '.4f')} | "
            f"{_f(r['cot_free'], '.4f')} | {_pct(r['cot_rel'], '+.2f')} | {_f(r['speed_held_mps'], '.4f')} | "
            f"{_f(r['speed_free_mps'], '.4f')} | {r['yaw_free_end_rad']:.3f} | {r['cycles_held']} / "
            f"{r['cycles_free']} |")
    add("")
    add("(* slopes near either critical slope: 0.01 and 0.003 rad below and at the held one, 0.01 below and at the "
        "free one" + (", and the free-yaw scan's largest feasible slope" if not fs_free["monotone"] else "")
        + "; inf: the robot cannot advance. Yaw and cycles are at the end of the run: steady state, or the "
        "stall.)")
    add("")
    sm = held["speed_0.01_below_mps"] > held["speed_at_critical_mps"] > 0
    row_at = {round(r["slope"], 6): r for r in hc["rows"]}

    def runs_speed(x):
        return row_at[round(x, 6)]["speed_held_mps"]

    add("With the heading held the speed falls "
        + ("steadily" if sm else "(not monotonically)")
        + f" to {held['speed_at_critical_mps']:.3f} m/s at the critical slope; just above it the run from rest "
        f"{_ends(held['beyond'])}, with the heading straight; feasibility is "
        + ("monotone, so the bisection is sound" if fs_held["monotone"] else
           "still not monotone on the fine grid: the bisection result is only one of several edges")
        + ". With free yaw the last steady gait of the bisection "
        + (f"still runs at {free['speed_at_critical_mps']:.3f} m/s (held heading at that slope: "
           f"{runs_speed(free['critical_slope'][0]):.3f} m/s), and at {free['critical_slope'][1]:.4f} the run "
           f"{_ends(free['beyond'])}, turned {abs(free['beyond']['yaw_end_rad']):.2f} rad: the speed drops to 0 "
           "in a jump"
           if free["speed_at_critical_mps"] > held["speed_at_critical_mps"] else
           f"runs at {free['speed_at_critical_mps']:.3f} m/s")
        + ". The free-yaw gaits near the critical slopes (rows marked *) settle with the body turned off the "
        "fall line (up to "
        + _f(max([abs(r["yaw_free_end_rad"]) for r in hc["rows"]
                  if r["near_critical"] and math.isfinite(r["cot_rel"])], default=math.nan), ".2f")
        + " rad), so they are no longer the straight climb the paper analyses, and their COT is up to "
        + _pct(hc["cot_rel_near_critical_max_abs"], ".1f") + " off the held heading's"
        + ". A route planner assumes the robot is steered along its route, so hexcot's default (and its "
        "table) is the held heading.")
    add("")
    fr = v["feasibility_scan"]["rigid"]
    add(f"The rigid model (one degree of freedom, no yaw) is {'monotone' if fr['monotone'] else 'not monotone'} on "
        f"the same kind of grid (step {fr['grid_step']:g}).")
    add("")
    add("Whether the free heading's instability is physical (a yaw moment from the uneven fore-aft friction of a "
        "tripod on a slope) or an artefact of the model's choices (hip positions, inertia, the LT-first start) "
        "is not settled here; the paper's model assumes a straight climb, which the held heading enforces.")
    add("")
    return "\n".join(lines)


def _row_of(runs: _Runs, model: str, slope: float) -> dict:
    r = runs.get(model, float(slope))
    return {"speed_mps": r.speed_mps, "cot": r.cot, "coc": r.coc, "feasible": r.feasible,
            "elastic_fraction": r.fractions["elastic"]}


# --------------------------------------------------------------------------------------------- entry point
def reproduce(out_dir, quick: bool = False) -> Path:
    """Recompute the paper's Figs. 3-9 and claims; write figures, reproduction.md and reproduction.json.

    Parameters
    ----------
    out_dir : Output directory (created); figures go to ``out_dir/figures/``.
    quick : Coarser sweeps (for tests, about 10 s); the full run takes about 20 s.

    Returns
    -------
    Path of ``out_dir/reproduction.md``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    cfg = _Config.make(bool(quick))
    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    robot = RobotParams()
    surface = Surface()
    runs = _Runs(robot, surface)  # package defaults: heading held
    free = _Runs(robot, surface, FREE_YAW)  # the paper's free yaw, for the heading study only

    v: dict = {}
    v["balance"] = _balance_study(robot, surface, cfg)
    v["speed"] = {m: {f"{s:g}": runs.get(m, s).speed_mps for s in (0.0, DEFAULT_SLOPE)}
                  for m in ("rigid", "compliant")}
    v["speed"]["nominal"] = robot.nominal_speed
    crit = {m: _critical_slope(runs, m, surface.mu, cfg.bisect_tol) for m in ("rigid", "compliant")}
    v["critical_slope"] = crit
    v["feasibility_scan"] = {m: _feasibility_scan(runs, m, crit[m], cfg) for m in ("rigid", "compliant")}
    v["yaw_free"] = _yaw_study(robot, surface, free)
    v["heading_comparison"] = _heading_comparison(robot, surface, runs, free, crit, v["feasibility_scan"], cfg)
    half = 0.5 * robot.alpha_step
    # Quasi-static limit of the rigid model (v -> 0): the tripod's thrust mu N cos(alpha), averaged over the
    # sweep, is mu N sin(a_s/2) / (a_s/2); it balances m g sin(lambda) when tan(lambda) = mu sinc(a_s/2).
    v["critical_slope_rigid_closed_form"] = math.atan(surface.mu * math.sin(half) / half)
    v["sweep"] = _slope_sweep(runs, crit, cfg)
    v["crit_speed"] = {m: runs.get(m, crit[m][0]).speed_mps for m in crit}
    v["crit_cot"] = {m: runs.get(m, crit[m][0]).cot for m in crit}
    v["linearity"] = _linearity(runs, crit, cfg)
    v["coc_optimum"] = _coc_optimum(runs, crit, cfg)
    v["crossover"] = _crossover(runs, crit, cfg)
    v["elastic"] = _elastic(runs, v["sweep"])
    v["frequency"] = _frequency(runs, cfg)
    v["torque"] = _torque_study(robot, surface, cfg)
    v["stick"] = _stick_study(robot, surface)
    traces = _traces(robot, surface)
    v["stiff_limit"] = {
        "max_torque_rel": {k: t["stiff_vs_rigid_max_rel"] for k, t in traces.items()},
        "rms_torque_rel": {k: t["stiff_vs_rigid_rms_rel"] for k, t in traces.items()},
        "max_torque_rel_off_mid": {k: t["stiff_vs_rigid_max_rel_off_mid"] for k, t in traces.items()},
        "cot_rel": {k: t["stiff_vs_rigid_cot_rel"] for k, t in traces.items()},
        "speed_rel": {k: t["stiff_vs_rigid_speed_rel"] for k, t in traces.items()},
    }

    # Figures.
    _fig3(plt, figdir / FIGURES[0], traces, robot)
    _fig4(plt, figdir / FIGURES[1], traces)
    fig5_run = simulate(robot, surface, DEFAULT_SLOPE, options=SimOptions(min_cycles=6))
    _fig5(plt, figdir / FIGURES[2], fig5_run)
    _fig6(plt, figdir / FIGURES[3], v["sweep"], crit, v["coc_optimum"])
    steady = simulate(robot, surface, DEFAULT_SLOPE)
    _, tr7 = simulate_trace(robot, surface, DEFAULT_SLOPE, cycles=steady.cycles)
    _fig7(plt, figdir / FIGURES[4], tr7, robot, 2 * steady.cycles - 2)
    v["fig7"] = _fig7_stats(tr7, robot, surface, 2 * steady.cycles - 2)
    _fig8(plt, figdir / FIGURES[5], v["sweep"], crit, v["crossover"])
    _fig9(plt, figdir / FIGURES[6], v["frequency"])

    claims = _claims(v)
    v["n_runs"] = runs.count + free.count
    v["runs_obj"] = runs
    runtime = time.perf_counter() - t0
    md = _markdown(v, claims, cfg, runtime)
    del v["runs_obj"]
    report = out / "reproduction.md"
    atomic_write_text(report, md + "\n")

    coc_public = {m: {k: val for k, val in d.items() if k not in ("grid", "coc_grid")}
                  for m, d in v["coc_optimum"].items()}
    payload = {
        "paper": PAPER,
        "command": "hexcot reproduce --out docs",
        "quick": cfg.quick,
        "runtime_s": runtime,
        "figures": [f"figures/{name}" for name in FIGURES],
        "claims": claims,
        "values": {
            "balance": v["balance"],
            "speed_mps": v["speed"],
            "heading_hold": SimOptions().heading_hold,
            "critical_slope": {m: {"feasible_up_to": c[0], "infeasible_from": c[1]} for m, c in crit.items()},
            "critical_slope_rigid_closed_form": v["critical_slope_rigid_closed_form"],
            "at_critical_slope": {"speed_mps": v["crit_speed"], "cot": v["crit_cot"]},
            "linearity": v["linearity"],
            "coc_optimum": coc_public,
            "crossover": v["crossover"],
            "elastic": v["elastic"],
            "frequency": v["frequency"],
            "torque": v["torque"],
            "stiff_limit": v["stiff_limit"],
            "stick": v["stick"],
            "feasibility_scan": v["feasibility_scan"],
            "yaw_free": v["yaw_free"],
            "heading_comparison": v["heading_comparison"],
            "fig7": v["fig7"],
            "sweep": v["sweep"],
        },
    }
    atomic_write_text(out / "reproduction.json", json.dumps(_jsonable(payload), indent=1) + "\n")
    return report
