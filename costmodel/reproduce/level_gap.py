"""Claim 7's level-ground gap: what sets the compliant model's COT below the rigid one's on gentle slopes.

The paper says its compliant legs cost "slightly" less than rigid ones on small slopes and substantially more on
large ones (Sec. V.B, Fig. 8); hexcot's compliant model, with the paper's values, costs about half the rigid one's
on level ground. This study varies one value at a time around the paper robot of the reproduction (planar mode,
heading held): the values the paper does not give (hip positions, hip track, the centre-of-mass height that sets
the load transfer, the free heading of eq. 8) and, for comparison, the stiffnesses it does give (k_s, k_l, k_r),
plus a few combinations; and it finds the axial series stiffness at which the level gap closes to
:data:`PAPER_LIKE_GAP`. Each variant is compared with the rigid ODE, which none of these values enter.

Everything here computes numbers and returns plain dicts; :func:`report_fields` formats them for the report.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compliant import SimOptions, simulate, simulate_trace
from ..energy import SteadyState
from ..params import PAPER_MODE, RobotParams, Surface
from ..rigid import simulate_rigid
from ._format import num, pct

GAP_SLOPES = (0.0, 0.2, 0.375)  # level ground, the paper's default slope, a large slope both models climb
PAPER_LIKE_GAP = (-0.15, 0.0)  # "slightly lower": compliant within -15 % .. 0 % of rigid on level ground
SUBSTANTIAL = 0.20  # "substantially higher": compliant at least +20 % above rigid at the large slope
GAP_FACTOR_MAX = 50.0  # the threshold search scales k_l and k_s together by at most this


@dataclass(frozen=True)
class Variant:
    """One row of the study: the paper robot with ``robot`` fields changed, on the paper's mu with ``k_s``."""

    group: str  # "default", "not in the paper", "in the paper", "combined"
    parameter: str
    value: str
    robot: dict = field(default_factory=dict)
    k_s: float = 100.0
    heading_hold: bool = True


VARIANTS: tuple[Variant, ...] = (
    Variant("default", "the reproduction's robot", "defaults"),
    Variant("not in the paper", "hip spacing [m]", "0.02", {"hip_spacing": 0.02}),
    Variant("not in the paper", "hip spacing [m]", "0.03", {"hip_spacing": 0.03}),
    Variant("not in the paper", "hip spacing [m]", "0.05", {"hip_spacing": 0.05}),
    Variant("not in the paper", "hip track w [m]", "0.02", {"width": 0.02}),
    Variant("not in the paper", "hip track w [m]", "0.06", {"width": 0.06}),
    Variant("not in the paper", "hip track w [m]", "0.08", {"width": 0.08}),
    Variant("not in the paper", "com height (load transfer) [m]", "0.01", {"com_height": 0.01}),
    Variant("not in the paper", "com height (load transfer) [m]", "0.02", {"com_height": 0.02}),
    Variant("not in the paper", "heading", "free (eq. 8)", heading_hold=False),
    Variant("in the paper", "k_s [N/m]", "30", k_s=30.0),
    Variant("in the paper", "k_s [N/m]", "300", k_s=300.0),
    Variant("in the paper", "k_s [N/m]", "1000", k_s=1000.0),
    Variant("in the paper", "k_s [N/m]", "1e4", k_s=1e4),
    Variant("in the paper", "k_s [N/m]", "1e5", k_s=1e5),
    Variant("in the paper", "k_l [N/m]", "50", {"k_l": 50.0}),
    Variant("in the paper", "k_l [N/m]", "200", {"k_l": 200.0}),
    Variant("in the paper", "k_l [N/m]", "500", {"k_l": 500.0}),
    Variant("in the paper", "k_l [N/m]", "1000", {"k_l": 1000.0}),
    Variant("in the paper", "k_r [N m/rad]", "0.004", {"k_r": 0.004}),
    Variant("in the paper", "k_r [N m/rad]", "0.016", {"k_r": 0.016}),
    Variant("in the paper", "k_r [N m/rad]", "0.04", {"k_r": 0.04}),
    Variant("in the paper", "k_r [N m/rad]", "0.08", {"k_r": 0.08}),
    Variant("combined", "k_l / k_s [N/m]", "300 / 1000", {"k_l": 300.0}, k_s=1000.0),
    Variant("combined", "k_l / k_s [N/m]", "300 / 1e4", {"k_l": 300.0}, k_s=1e4),
    Variant("combined", "k_l / k_s [N/m]", "1000 / 1000", {"k_l": 1000.0}, k_s=1000.0),
)
"""The study's rows, one value changed at a time around the default (first row), then a few combinations."""


def axial_stiffness(k_l: float, k_s: float) -> float:
    """The series stiffness along the leg, 1 / (1/k_l + 1/k_s) (docs/model.md item 4). [N/m]"""
    return 1.0 / (1.0 / k_l + 1.0 / k_s)


def stick_share(robot: RobotParams, surface: Surface, slope: float, options: SimOptions) -> float:
    """Share of the last steady LT stance during which the feet stick (anchor unmoved), tripod mean [-]."""
    r0 = simulate(robot, surface, slope, options=options)
    if not r0.feasible:
        return math.nan
    _, tr = simulate_trace(robot, surface, slope, options=options, cycles=r0.cycles)
    n, step = options.n_sub, 2 * r0.cycles - 2
    shares = []
    for leg in (1, 4, 5):
        xy = tr.anchor(leg)[step * n : (step + 1) * n]
        shares.append(float(np.mean(np.all(np.diff(xy, axis=0) == 0.0, axis=1))))
    return float(np.mean(shares))


class RigidRuns:
    """The rigid ODE of the paper robot, memoised by slope (none of the varied values enter it)."""

    def __init__(self, robot: RobotParams, surface: Surface):
        self.robot, self.surface = robot, surface
        self._cache: dict[float, SteadyState] = {}
        self.count = 0

    def get(self, slope: float) -> SteadyState:
        """The rigid steady state at ``slope`` [rad], run once and then remembered."""
        key = round(float(slope), 12)
        if key not in self._cache:
            self._cache[key] = simulate_rigid(self.robot, self.surface, float(slope))
            self.count += 1
        return self._cache[key]


def _crossover(cot_c, rigid: RigidRuns, grid: np.ndarray) -> float:
    """First slope on ``grid`` where the compliant COT rises through the rigid one, linear between grid points."""
    diff = np.array([cot_c(s) - rigid.get(s).cot for s in grid])
    idx = np.where((diff[:-1] < 0) & (diff[1:] >= 0))[0]
    if len(idx) == 0:
        return math.nan
    i = int(idx[0])
    return float(grid[i] - diff[i] * (grid[i + 1] - grid[i]) / (diff[i + 1] - diff[i]))


def _critical(feasible, hi: float, tol: float) -> float:
    """Largest feasible slope in [0, hi] by bisection (feasibility assumed monotone; nan if level is infeasible)."""
    lo = 0.0
    if not feasible(lo):
        return math.nan
    if feasible(hi):
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    return lo


def variant_row(variant: Variant, rigid: RigidRuns, slope_step: float, tol: float) -> dict:
    """Compliant vs rigid for one variant: COT ratios at :data:`GAP_SLOPES`, crossover, critical slope, the feet's
    stick share and the elastic share of the input on level ground, and whether it reads as the paper's Fig. 8."""
    base = RobotParams(**PAPER_MODE)
    robot = base.replace(**variant.robot) if variant.robot else base
    surface = Surface(0.5, variant.k_s)
    options = SimOptions(heading_hold=variant.heading_hold)
    cache: dict[float, Any] = {}

    def run(slope: float):
        key = round(float(slope), 12)
        if key not in cache:
            cache[key] = simulate(robot, surface, float(slope), options=options)
        return cache[key]

    rel = {}
    for s in GAP_SLOPES:
        c, r = run(s), rigid.get(s)
        if not r.feasible:
            rel[f"{s:g}"] = math.nan
        else:
            rel[f"{s:g}"] = c.cot / r.cot - 1.0 if c.feasible else math.inf
    crit = _critical(lambda s: run(s).feasible, math.atan(surface.mu) + 0.1, tol)
    top = min(crit, _critical(lambda s: rigid.get(s).feasible, math.atan(surface.mu) + 0.1, tol))
    grid = np.arange(0.0, top, slope_step)
    cross = _crossover(lambda s: run(s).cot, rigid, grid) if len(grid) > 1 else math.nan
    level = run(0.0)
    lo, hi = PAPER_LIKE_GAP
    large = rel[f"{GAP_SLOPES[-1]:g}"]
    return {
        "group": variant.group,
        "parameter": variant.parameter,
        "value": variant.value,
        "robot": dict(variant.robot),
        "k_s_n_per_m": variant.k_s,
        "heading_hold": variant.heading_hold,
        "k_axial_n_per_m": axial_stiffness(robot.k_l, surface.k_s),
        "rel": rel,
        "cot_compliant": {f"{s:g}": run(s).cot for s in GAP_SLOPES},
        "crossover": cross,
        "critical_slope": crit,
        "stick_0": stick_share(robot, surface, 0.0, options),
        "elastic_fraction_0": level.fractions["elastic"],
        "paper_like": bool(lo <= rel["0"] <= hi and math.isfinite(cross) and large >= SUBSTANTIAL),
        "runs": len(cache),
    }


def _gap_threshold(rigid: RigidRuns, tol: float) -> dict:
    """The factor f on both k_l and k_s (so on the axial series stiffness) at which the level gap reaches the lower
    bound of :data:`PAPER_LIKE_GAP`, by bisection on log f; the paper robot's k_r."""
    base = RobotParams(**PAPER_MODE)
    target = PAPER_LIKE_GAP[0]
    r0 = rigid.get(0.0).cot

    def level(f: float):
        return simulate(base.replace(k_l=base.k_l * f), Surface(0.5, 100.0 * f), 0.0)

    def gap(f: float) -> float:
        return level(f).cot / r0 - 1.0

    lo, hi = 0.0, math.log(GAP_FACTOR_MAX)
    runs = 2
    if gap(math.exp(hi)) < target:
        nan = math.nan
        return {"factor": nan, "k_axial_n_per_m": nan, "gap": nan, "elastic_fraction_0": nan, "runs": runs}
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        runs += 1
        if gap(math.exp(mid)) < target:
            lo = mid
        else:
            hi = mid
    f = math.exp(hi)
    at = level(f)
    return {
        "factor": f,
        "k_axial_n_per_m": axial_stiffness(base.k_l * f, 100.0 * f),
        "gap": at.cot / r0 - 1.0,
        "elastic_fraction_0": at.fractions["elastic"],
        "runs": runs,
    }


def level_gap_study(slope_step: float, tol: float) -> dict:
    """The study: one row per :data:`VARIANTS` entry and the axial stiffness that closes the gap to -15 %.

    Parameters
    ----------
    slope_step : Grid step of the crossover search [rad] (the reproduction's COT sweep step).
    tol : Bisection tolerance of the critical slopes [rad] (and, in log k, of the threshold).
    """
    t0 = time.perf_counter()
    rigid = RigidRuns(RobotParams(**PAPER_MODE), Surface())
    rows = [variant_row(v, rigid, slope_step, tol) for v in VARIANTS]
    threshold = _gap_threshold(rigid, max(tol, 1e-3))
    default = rows[0]
    unknown = [r for r in rows if r["group"] == "not in the paper"]
    return {
        "slopes": list(GAP_SLOPES),
        "paper_like_gap": list(PAPER_LIKE_GAP),
        "substantial": SUBSTANTIAL,
        "rigid_cot": {f"{s:g}": rigid.get(s).cot for s in GAP_SLOPES},
        "rows": rows,
        "threshold": threshold,
        # how far the values the paper does not give move the level gap and the 0.2 one (percentage points)
        "unknown_max_shift_0": max(abs(r["rel"]["0"] - default["rel"]["0"]) for r in unknown),
        "unknown_max_shift_0.2": max(abs(r["rel"]["0.2"] - default["rel"]["0.2"]) for r in unknown),
        "n_runs": sum(r["runs"] for r in rows) + threshold["runs"] + rigid.count,
        "runtime_s": time.perf_counter() - t0,
    }


# --------------------------------------------------------------------------------------------- the report
def _row(study: dict, parameter: str, value: str) -> dict:
    return next(r for r in study["rows"] if r["parameter"] == parameter and r["value"] == value)


def _span(rows: list[dict], key, spec: str = ".1f", scale: float = 100.0) -> str:
    """'a..b' of key(row) over rows (in per cent by default)."""
    vals = [scale * key(r) for r in rows]
    lo, hi = min(vals), max(vals)
    return format(lo, spec) if format(lo, spec) == format(hi, spec) else f"{format(lo, spec)}..{format(hi, spec)}"


def _points(shift: float) -> str:
    """A shift of a ratio [-] in percentage points: "0", "2e-12" (rounding-level) or "0.07"."""
    if shift == 0.0:
        return "0"
    return num(100.0 * shift, ".0e" if shift < 1e-11 else ".2f")


def _rel(v: float) -> str:
    return "infeasible" if v == math.inf else pct(v, "+.1f")


def _names(rows: list[dict]) -> list[str]:
    """'k_l / k_s = 300 / 1000, 300 / 1e4 N/m' per parameter of ``rows`` (in their order)."""
    out = []
    for p in dict.fromkeys(r["parameter"] for r in rows):
        name, _, unit = p.partition(" [")
        vals = ", ".join(r["value"] for r in rows if r["parameter"] == p)
        out.append(f"{name} = {vals}" + (f" {unit.rstrip(']')}" if unit else ""))
    return out


def report_fields(study: dict) -> dict:
    """The report's placeholders for the level-gap section (``gap_*``) and the numbers claim 7's note cites."""
    rows = study["rows"]
    d = rows[0]
    lo, hi = study["paper_like_gap"]
    large = f"{study['slopes'][-1]:g}"
    table = []
    for r in rows:
        name = "**default**" if r["group"] == "default" else r["parameter"]
        table.append(
            f"| {r['group']} | {name} | {r['value']} | {r['k_axial_n_per_m']:.0f} | {_rel(r['rel']['0'])} | "
            f"{_rel(r['rel']['0.2'])} | {_rel(r['rel'][large])} | {num(r['crossover'], '.3f')} | "
            f"{num(r['critical_slope'], '.4f')} | {pct(r['stick_0'], '.0f')} | {pct(r['elastic_fraction_0'], '.1f')} | "
            f"{'**yes**' if r['paper_like'] else 'no'} |"
        )
    hips = [r for r in rows if r["parameter"].startswith("hip")]
    com = [r for r in rows if r["parameter"].startswith("com height")]
    free = _row(study, "heading", "free (eq. 8)")
    ks = [r for r in rows if r["parameter"] == "k_s [N/m]"]
    kl = [r for r in rows if r["parameter"] == "k_l [N/m]"]
    kr = [r for r in rows if r["parameter"] == "k_r [N m/rad]"]
    like = [r for r in rows if r["paper_like"]]
    stiffest_ks = max(ks, key=lambda r: r["k_s_n_per_m"])
    th = study["threshold"]
    out = {
        "gap_rows": "\n".join(table),
        "gap_large": large,
        "gap_lo": pct(lo, ".0f"),
        "gap_hi": pct(hi, ".0f"),
        "gap_substantial": pct(study["substantial"], "+.0f"),
        "gap_n_runs": study["n_runs"],
        "gap_rigid_0": f"{study['rigid_cot']['0']:.4f}",
        "gap_default_0": pct(d["rel"]["0"], "+.1f"),
        "gap_default_02": pct(d["rel"]["0.2"], "+.1f"),
        "gap_hips_shift": _points(max(abs(r["rel"]["0"] - d["rel"]["0"]) for r in hips)),
        "gap_hips_shift_02": _points(max(abs(r["rel"]["0.2"] - d["rel"]["0.2"]) for r in hips)),
        "gap_com_shift": _points(max(abs(r["rel"]["0"] - d["rel"]["0"]) for r in com)),
        "gap_com_02": _span(com, lambda r: r["rel"]["0.2"]),
        "gap_com_large": _span(com, lambda r: r["rel"][large], "+.1f"),
        "gap_free_0": pct(free["rel"]["0"], "+.1f"),
        "gap_free_02": pct(free["rel"]["0.2"], "+.1f"),
        "gap_ks_span": _span(ks, lambda r: r["rel"]["0"], "+.1f"),
        "gap_ks_max": stiffest_ks["value"],
        "gap_ks_max_0": pct(stiffest_ks["rel"]["0"], "+.1f"),
        "gap_kl_span": _span(kl, lambda r: r["rel"]["0"], "+.1f"),
        "gap_kr_span": _span(kr, lambda r: r["rel"]["0"], "+.1f"),
        "gap_kr_large": f"from {_rel(kr[0]['rel'][large])} at k_r = {kr[0]['value']} to "
        f"{_rel(kr[-1]['rel'][large])} at {kr[-1]['value']} N m/rad, the default's {_rel(d['rel'][large])}",
        "gap_stick_0": pct(d["stick_0"], ".0f"),
        "gap_stick_stiff_ks": pct(stiffest_ks["stick_0"], ".0f"),
        "gap_th_factor": num(th["factor"], ".2f"),
        "gap_th_ka": num(th["k_axial_n_per_m"], ".0f"),
        "gap_th_elastic": pct(th["elastic_fraction_0"], ".1f"),
        "gap_default_ka": f"{d['k_axial_n_per_m']:.0f}",
        "gap_default_elastic": pct(d["elastic_fraction_0"], ".1f"),
    }
    if like:
        out["gap_like"] = (
            f"The paper-like rows ({'; '.join(_names(like))}) come out "
            f"{_span(like, lambda r: r['rel']['0'], '+.1f')} % on the level and "
            f"{_span(like, lambda r: r['rel'][large], '+.0f')} % at {large}, which is the paper's wording; but their "
            "crossover "
            f"moves down to {_span(like, lambda r: r['crossover'], '.3f', 1.0)} (compliant already "
            f"{_span(like, lambda r: r['rel']['0.2'], '+.1f')} % above rigid at the paper's slope 0.2), and their "
            f"elastic loss on level ground falls to {_span(like, lambda r: r['elastic_fraction_0'])} % of the input, "
            f"far below the paper's 15 % (claim 5, which the defaults meet with {pct(d['elastic_fraction_0'], '.1f')})"
        )
    else:
        out["gap_like"] = "No row of the table reads as the paper's Fig. 8"
    return out
