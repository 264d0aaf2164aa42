"""The paper's quantitative claims as data, and their evaluation against the studies' values.

Each :class:`Claim` holds what the paper says (``statement``, ``paper``), how hexcot computes its own value
(``method``), and the agreement rule, in words (``rule``) and as predicates (``yes``, ``partly``): a claim
``agrees`` "yes" if ``yes(values)``, else "partly" if ``partly(values)``, else "no". Its ``hexcot`` and ``note``
functions put the numbers of one run into words. :data:`CLAIMS` lists them in the report's order;
:func:`evaluate_claims` turns them into the rows of the report's table and of ``reproduction.json``.

``values`` is :attr:`hexcot.costmodel.reproduce.studies.Studies.values`: study name -> plain dict.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ._format import ends, num, pct

Values = dict
"""The studies' values, as :attr:`Studies.values` holds them."""


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper, how hexcot checks it, and the words for its row in the table."""

    id: str  # stable key (reproduction.json, tests)
    statement: str  # the paper's claim, with the figure or section that makes it
    paper: str  # the paper's value, short
    method: str  # how hexcot computes its value (not printed; the hexcot cell says what came out)
    rule: str  # the agreement rule in words: when "yes", when "partly", else "no"
    yes: Callable[[Values], bool]
    partly: Callable[[Values], bool]
    hexcot: Callable[[Values], str]  # hexcot's values, in words
    note: Callable[[Values], str]  # what the numbers mean, where and why hexcot differs

    def agrees(self, values: Values) -> str:
        """The verdict by :attr:`rule`: "yes", "partly" or "no"."""
        if self.yes(values):
            return "yes"
        return "partly" if self.partly(values) else "no"

    def evaluate(self, values: Values) -> dict:
        """The claim's row: id, claim, paper, hexcot, agrees, note (the keys of reproduction.json's ``claims``)."""
        return {
            "id": self.id,
            "claim": self.statement,
            "paper": self.paper,
            "hexcot": self.hexcot(values),
            "agrees": self.agrees(values),
            "note": self.note(values),
        }


def evaluate_claims(values: Values, claims: tuple[Claim, ...] | None = None) -> list[dict]:
    """Evaluate ``claims`` (default :data:`CLAIMS`) against the studies' ``values``; one dict per claim, in order."""
    return [c.evaluate(values) for c in (CLAIMS if claims is None else claims)]


def _never(values: Values) -> bool:
    return False


def _always(values: Values) -> bool:
    return True


# --------------------------------------------------------------------------------------------- 0. torque match
def _torque_match_hexcot(v: Values) -> str:
    stiff = v["stiff_limit"]
    mx, rms = stiff["max_torque_rel"]["0.2"], stiff["rms_torque_rel"]["0.2"]
    return (
        f"stiff-limit compliant model vs rigid ODE, leg 1 over five cycles from rest at slope 0.2: max "
        f"deviation {pct(mx, '.2f')}, RMS {pct(rms, '.3f')} of the peak torque; steady COT differs by "
        f"{pct(stiff['cot_rel']['0.2'], '+.4f')}, speed by {pct(stiff['speed_rel']['0.2'], '+.4f')}"
    )


def _torque_match_note(v: Values) -> str:
    stiff = v["stiff_limit"]
    return (
        "hexcot's two models are independent codes (explicit time stepping with stick/slip vs an ODE). "
        "Downhill (slope -0.1, lower panel of Fig. 3) the curves still agree except in a narrow spike "
        f"where the rigid foot's slip velocity passes through zero (max deviation "
        f"{pct(stiff['max_torque_rel']['-0.1'], '.0f')}, RMS {pct(stiff['rms_torque_rel']['-0.1'], '.1f')}, "
        f"{pct(stiff['max_torque_rel_off_mid']['-0.1'], '.1f')} away from mid-step): "
        "there the Coulomb force of the ODE flips instantly while the stiff springs let the foot stick "
        "for a moment."
    )


# --------------------------------------------------------------------------------------------- 1. energy balance
def _balance_hexcot(v: Values) -> str:
    bal = v["balance"]
    order = bal["order"]
    return (
        f"max over all steps from rest {pct(bal['default_max'], '.4f')} (compliant, slope 0.2, "
        f"n_sub={bal['n_sub_default']}); steady cycle {pct(bal['default_steady'], '.4f')}; rigid ODE "
        f"{num(bal['rigid_max'], '.1e')}. Error ~ dt^p with p = {num(order['0.2'], '.2f')} (slope 0.2), "
        f"{num(order['0'], '.2f')} (slope 0)"
    )


def _balance_note(v: Values) -> str:
    bal = v["balance"]
    order = bal["order"]
    return (
        f"{num(0.004 / bal['default_max'], '.0f')}x below the paper's bound; the error is the time-stepping "
        "error of velocity Verlet + trapezoidal power and falls "
        + ("roughly as dt^2" if all(1.6 <= order[k] <= 2.4 for k in order) else "with dt")
        + " (table below). The rigid ODE's "
        "ledger closes to the integrator's tolerance."
    )


# --------------------------------------------------------------------------------------------- 2. speed
def _speed_deviation(v: Values) -> float:
    """Largest relative deviation [-] of the four steady speeds (two models, slopes 0 and 0.2) from 0.4 m/s."""
    spd = v["speed"]
    return max(abs(spd[m][k] / 0.4 - 1.0) for m in ("rigid", "compliant") for k in ("0", "0.2"))


def _speed_hexcot(v: Values) -> str:
    spd = v["speed"]
    return (
        f"rigid {spd['rigid']['0']:.3f} (slope 0) / {spd['rigid']['0.2']:.3f} (slope 0.2) m/s; "
        f"compliant {spd['compliant']['0']:.3f} / {spd['compliant']['0.2']:.3f} m/s; "
        f"leg tip speed {spd['nominal']:.3f} m/s"
    )


def _speed_note(v: Values) -> str:
    return (
        f"Largest deviation from 0.4 m/s: {pct(_speed_deviation(v))}. On level ground both models run at "
        "~0.4 m/s; on the 0.2 slope they are slower (gravity). The paper's eq. (3) V_nom = 4 f_c alpha_step "
        f"L0 = {4 * 10 * math.pi / 3 * 0.02:.2f} m/s cannot be the legs' speed if the robot runs at 0.4 m/s "
        "(misprint); hexcot's legs turn at 2 f_c alpha_step (each tripod in stance half a cycle)."
    )


# --------------------------------------------------------------------------------------------- 3. COT vs slope
def _monotone_text(d: dict) -> str:
    sc = d["scan"]
    return (
        f"monotone on a {sc['grid_step']:g} grid around it"
        if sc["monotone"]
        else f"not monotone on a {sc['grid_step']:g} grid around it, largest feasible slope there "
        f"{sc['largest_feasible']:.4f}"
    )


def _cot_shape_yes(v: Values) -> bool:
    lin, crit = v["linearity"], v["critical_slope"]
    return min(lin[m]["r2_0_0.3"] for m in lin) > 0.98 and all(math.isfinite(crit[m][0]) for m in crit)


def _cot_shape_hexcot(v: Values) -> str:
    crit, lin = v["critical_slope"], v["linearity"]
    r2 = {m: lin[m]["r2_0_0.3"] for m in lin}
    hc = v["heading_comparison"]
    held, free = hc["held"], hc["free"]
    ch, cf = held["critical_slope"][0], free["critical_slope"][0]
    return (
        f"critical slope (bisection on feasibility): rigid {crit['rigid'][0]:.4f} rad (closed form "
        f"atan(mu sinc(alpha_step/2)) = {v['critical_slope_rigid_closed_form']:.4f}; feasibility "
        + ("monotone" if v["feasibility_scan"]["rigid"]["monotone"] else "not monotone")
        + f"), compliant {ch:.4f} rad (heading held; feasibility {_monotone_text(held)}); for comparison, "
        f"compliant with the paper's free yaw {cf:.4f} rad (feasibility {_monotone_text(free)}); R^2 of a line "
        f"through COT over 0..0.3: rigid {num(r2['rigid'], '.4f')}, compliant {num(r2['compliant'], '.4f')}; "
        f"COT rises >10 % above the 0..0.2 line (extrapolated) from slope rigid "
        f"{num(lin['rigid']['departs_10pct'], '.3f')}, "
        f"compliant {num(lin['compliant']['departs_10pct'], '.3f')}"
    )


def _cot_shape_note(v: Values) -> str:
    crit = v["critical_slope"]
    hc = v["heading_comparison"]
    held, free = hc["held"], hc["free"]
    ch, cf = held["critical_slope"][0], free["critical_slope"][0]
    return (
        "Same shape. In the rigid model the blow-up is COT ~ 1/speed as the speed falls towards 0 at the "
        f"critical slope ({num(v['crit_speed']['rigid'], '.2g')} m/s at the last feasible slope), "
        "the quasi-static limit where the sweep-averaged Coulomb thrust mu N sin(a_s/2)/(a_s/2) equals "
        "m g sin(lambda). The compliant robot "
        + ("stalls earlier" if ch < crit["rigid"][0] else "stalls at a slope no gentler than the rigid one")
        + ": after each touchdown its tripod's force has to build up through the springs, so its mean "
        "thrust stays below that limit. With the heading held (hexcot's default) its speed falls "
        + ("steadily " if held["speed_0.01_below_mps"] > held["speed_at_critical_mps"] > 0 else "")
        + f"with the slope, from {held['speed_0.01_below_mps']:.3f} m/s 0.01 rad below the critical slope to "
        f"{held['speed_at_critical_mps']:.3f} m/s (COT {num(held['cot_at_critical'], '.2f')}) at it; just "
        f"beyond, the run from rest {ends(held['beyond'])}. With the paper's free yaw (eq. 8; comparison, "
        "see 'Observations') a heading offset grows on slopes and "
        + (
            f"the critical slope drops to {cf:.4f}, where the robot still runs at "
            f"{free['speed_at_critical_mps']:.3f} m/s with its body turned "
            f"{abs(free['yaw_at_critical_rad']):.2f} rad off the fall line; just beyond, the run turns "
            f"further ({abs(free['beyond']['yaw_end_rad']):.2f} rad) and {ends(free['beyond'])}"
            if cf < ch
            else f"the critical slope is {cf:.4f} (speed {free['speed_at_critical_mps']:.3f} m/s there)"
        )
        + ". The paper's rigid curve stays linear a little further (to ~0.4); hexcot's COT is convex from "
        "the start, more so with compliant legs."
    )


# --------------------------------------------------------------------------------------------- 4. COC optimum
def _coc_increase(v: Values, model: str, slope: str) -> float:
    """COC at ``slope`` relative to the optimum's, minus 1 [-] (inf beyond the critical slope)."""
    return v["coc_optimum"][model]["at"][slope]["increase"]


def _coc_yes(v: Values) -> bool:
    o = v["coc_optimum"]
    return (
        abs(o["rigid"]["argmin"] - 0.3) <= 0.05
        and 0.075 <= _coc_increase(v, "rigid", "0.2") <= 0.3
        and 0.075 <= _coc_increase(v, "rigid", "0.4") <= 0.3
    )


def _coc_hexcot(v: Values) -> str:
    o = v["coc_optimum"]

    def inc(m, s):
        return _coc_increase(v, m, s)

    return (
        f"rigid: optimum {o['rigid']['argmin']:.3f} (COC {o['rigid']['coc_min']:.3f}), "
        f"{pct(inc('rigid', '0.2'), '+.1f')} at 0.2, {pct(inc('rigid', '0.4'), '+.1f')} at 0.4; "
        f"compliant: optimum {o['compliant']['argmin']:.3f} (COC {o['compliant']['coc_min']:.3f}), "
        f"{pct(inc('compliant', '0.2'), '+.1f')} at 0.2, "
        + (
            f"{pct(inc('compliant', '0.4'), '+.1f')} at 0.4"
            if math.isfinite(inc("compliant", "0.4"))
            else "infinite at 0.4 (beyond its critical slope)"
        )
    )


def _coc_note(v: Values) -> str:
    o, crit = v["coc_optimum"], v["critical_slope"]
    return (
        "Both models have an interior COC optimum (COC is infinite on the level and at the critical slope). "
        f"The rigid optimum is within {abs(o['rigid']['argmin'] - 0.3):.3f} of the paper's 0.3, but the "
        "curve is lopsided: flatter towards gentle slopes and steeper towards 0.4, which is close to "
        "hexcot's critical slope. "
        + (
            "The compliant optimum is lower because its critical slope is lower. "
            if o["compliant"]["argmin"] < o["rigid"]["argmin"] and crit["compliant"][0] < crit["rigid"][0]
            else ""
        )
        + f"(Fine sweep step {o['rigid']['grid_step']:g}, parabola through the points around the minimum.)"
    )


# --------------------------------------------------------------------------------------------- 5. elastic share
ELASTIC_RANGE = (0.095, 0.155)  # the paper's 10-15 %, each end rounded by half a percentage point


def _in_elastic_range(x: float) -> bool:
    return ELASTIC_RANGE[0] <= x <= ELASTIC_RANGE[1]


def _elastic_hexcot(v: Values) -> str:
    el = v["elastic"]
    return (
        f"compliant, steady cycle: {pct(el['fraction_0'])} at slope 0, {pct(el['fraction_0.2'])} at "
        f"slope 0.2; {pct(el['min_over_sweep'])} .. {pct(el['max_over_sweep'])} over 0..critical"
    )


def _elastic_note(v: Values) -> str:
    el = v["elastic"]
    return (
        "Elastic energy still stored at liftoff, lost. "
        + "".join(
            f"At slope {k}, {pct(el['fraction_' + k])}: "
            + (
                "within the paper's range. "
                if _in_elastic_range(el["fraction_" + k])
                else ("below" if el["fraction_" + k] < ELASTIC_RANGE[0] else "above") + " the paper's range. "
            )
            for k in ("0", "0.2")
        )
        + (
            f"Over the sweep it ranges from {pct(el['min_over_sweep'])} to {pct(el['max_over_sweep'])}, "
            "dipping below 10 % at intermediate slopes."
            if el["min_over_sweep"] < ELASTIC_RANGE[0]
            else ""
        )
    )


# --------------------------------------------------------------------------------------------- 6. frequency
_FREQ_KEYS = ("rigid_0.2", "compliant_0.2", "rigid_0", "compliant_0")


def _freq_spread(v: Values) -> float:
    """Largest (max - min) / mean of COT over the frequency sweep [-], both models, slopes 0 and 0.2."""
    return max(v["frequency"][k]["spread"] for k in _FREQ_KEYS)


def _freq_hexcot(v: Values) -> str:
    fq = v["frequency"]
    sp = {k: fq[k]["spread"] for k in _FREQ_KEYS}
    sp10 = {k: fq[k]["spread_ge_10hz"] for k in sp}
    fr = fq["freqs"]
    return (
        f"(max - min) / mean of COT over {fr[0]:g}..{fr[-1]:g} Hz: slope 0.2 rigid {pct(sp['rigid_0.2'])}, "
        f"compliant {pct(sp['compliant_0.2'])}; slope 0 rigid {pct(sp['rigid_0'])}, compliant "
        f"{pct(sp['compliant_0'])}. Over 10..{fr[-1]:g} Hz: "
        + ", ".join(f"{k.replace('_', ' slope ')} {pct(sp10[k])}" for k in sp10)
    )


def _freq_note(v: Values) -> str:
    return (
        "Speed scales with f_c while the energy per metre barely changes. The compliant model on level "
        "ground is the exception at low frequency, where the springs' loading phase is a larger share of "
        "a slow step; above 10 Hz it is flat too, as the paper says."
    )


# --------------------------------------------------------------------------------------------- 7. compliant vs rigid
def _cross_hexcot(v: Values) -> str:
    cross = v["crossover"]
    return (
        f"crossover at slope {num(cross['slope'], '.3f')}; compliant vs rigid COT "
        f"{pct(cross['rel_diff_0'], '+.1f')} at slope 0, {pct(cross['rel_diff_0.2'], '+.1f')} at 0.2, "
        f"{pct(cross.get('rel_diff_0.375'), '+.1f')} at 0.375"
    )


def _cross_note(v: Values) -> str:
    stick, gap = v["stick"], v["level_gap"]
    th = gap["threshold"]
    return (
        "Qualitatively the same (one crossover, compliant far costlier near its lower critical slope), but "
        "at small slopes hexcot's compliant legs are much cheaper, not slightly. Sliding is most of the "
        "cost on gentle slopes, and a compliant foot sticks for part of its stance (tripod mean "
        f"{pct(stick['compliant_0']['tripod_mean'], '.0f')} of a steady stance on the level, "
        f"{pct(stick['compliant_0.2']['tripod_mean'], '.0f')} at slope 0.2) while a rigid foot slides "
        f"throughout (stiff limit: {pct(stick['stiff_0']['tripod_mean'], '.1f')}). Section 7 varies what the "
        "paper does not give (hip spacing and track, centre-of-mass height and so the load transfer, free "
        f"heading): none moves the level-ground gap by more than {num(100.0 * gap['unknown_max_shift_0'], '.1f')} "
        "percentage points. It is set by the legs' axial series stiffness 1/(1/k_l + 1/k_s), i.e. by the paper's "
        f"own k_l and k_s: both {num(th['factor'], '.1f')} times stiffer close it to -15 %, but then the elastic loss "
        f"on level ground is {pct(th['elastic_fraction_0'], '.1f')} of the input, not the paper's 15 % (claim 5). "
        "hexcot's defaults stay the paper's values."
    )


# --------------------------------------------------------------------------------------------- 8. torque shape
def _torque_shape_yes(v: Values) -> bool:
    rt, ct = v["torque"]["rigid"], v["torque"]["compliant"]
    paper_neg = rt["0.2"]["negative"] and ct["0.2"]["negative"]
    return bool(paper_neg and rt["0.2"]["mean_ratio"] > 1.2)


def _negative_text(tq: dict, m: str) -> str:
    d = tq[m]
    parts = []
    for s in ("0.2", "0"):
        parts.append(
            f"slope {s}: "
            + ("negative" if d[s]["negative"] else "never negative")
            + f" (min {1e3 * d[s]['steady_min']:.3f} mN m)"
        )
    d1 = d["-0.1"]
    if d1 and d1["negative"]:
        parts.append(f"slope -0.1: negative over {d1['neg_phase'][0]:.2f}..{d1['neg_phase'][1]:.2f} of the step")
    parts.append(f"negative only below slope {num(d['onset_slope'], '.3f')}")
    return "; ".join(parts)


def _torque_shape_hexcot(v: Values) -> str:
    tq = v["torque"]
    rt, ct = tq["rigid"], tq["compliant"]
    return (
        f"first vs steady stance of leg 1 (slope 0.2): mean torque x{rt['0.2']['mean_ratio']:.2f} rigid, "
        f"x{ct['0.2']['mean_ratio']:.2f} compliant; peak x{rt['0.2']['peak_ratio']:.2f} rigid, "
        f"x{ct['0.2']['peak_ratio']:.2f} compliant. Rigid: {_negative_text(tq, 'rigid')}. Compliant: "
        f"{_negative_text(tq, 'compliant')}"
    )


def _torque_shape_note(v: Values) -> str:
    tq = v["torque"]
    rt, fs = tq["rigid"], tq["rigid_forward_slip"]
    return (
        "First part agrees: from rest the legs slide more, so the torque stays at its Coulomb ceiling "
        "mu F_n L0 longer (the peak itself is the same in every step). The negative torque does not "
        "appear on level or uphill ground: a rigid leg's torque is mu F_n L0 (wl - v cos alpha) / |v_tip| "
        f"(eq. 16 with its moment arm), negative only when v cos alpha > wl = {tq['nominal_speed_mps']:.3f} "
        f"m/s, but the steady body speed peaks at {fs['0']['max_speed_mps']:.3f} m/s on the level and "
        f"{fs['0.2']['max_speed_mps']:.3f} m/s at slope 0.2 (so on the level the torque only dips to "
        f"{1e3 * rt['0']['steady_min']:.3f} mN m, at phase {rt['0']['steady_min_phase']:.2f} of the step). "
        "The rigid feet do slide forward, the paper's "
        "mechanism, from shortly after mid-step on level ground (forward slip over phase "
        + (
            " and ".join(f"{a:.2f}..{b:.2f}" for a, b in fs["0"]["forward_slip_phases"])
            if fs["0"]["forward_slip_phases"]
            else "none"
        )
        + " of the step), but the slip's component across the leg, which sets the torque's sign, is still "
        "backward. Only downhill, where the body outruns the leg tips, does the torque go negative around "
        "mid-step. The paper's printed V_nom (eq. 3, 0.84 m/s) would make the legs faster still, so it "
        "does not explain the difference; the paper does not say what slope or speed its Fig. 3 is for."
    )


# --------------------------------------------------------------------------------------------- the table
CLAIMS: tuple[Claim, ...] = (
    Claim(
        id="torque_match",
        statement='Fig. 3: the multibody simulation\'s torque matches the ODE (13)+(16) "nearly perfectly".',
        paper="nearly perfect match",
        method="Leg 1's torque over five cycles from rest at slope 0.2: the compliant model in its stiff limit "
        "(springs x1000, k_s = 1e5 N/m) sampled on the rigid ODE's time grid; |difference| / peak torque.",
        rule="yes if the max deviation is < 2 % of the peak torque; partly if only the RMS deviation is; else no.",
        yes=lambda v: v["stiff_limit"]["max_torque_rel"]["0.2"] < 0.02,
        partly=lambda v: v["stiff_limit"]["rms_torque_rel"]["0.2"] < 0.02,
        hexcot=_torque_match_hexcot,
        note=_torque_match_note,
    ),
    Claim(
        id="energy_balance",
        statement="Energy input (15) equals the sum of the outputs, max relative numerical error 0.4 % (Fig. 5).",
        paper="0.4 %",
        method="Compliant model from rest to steady state at slope 0.2 and the default time step: the largest "
        "|input - outputs| / input over all steps; its order in dt from a sweep of n_sub.",
        rule="yes if that error is below the paper's 0.4 %; else no.",
        yes=lambda v: v["balance"]["default_max"] < 0.004,
        partly=_never,
        hexcot=_balance_hexcot,
        note=_balance_note,
    ),
    Claim(
        id="speed",
        statement="Steady speed roughly 0.4 m/s (Fig. 5, from rest to steady state).",
        paper="~0.4 m/s",
        method="Steady cycle-mean speed of both models at slopes 0 and 0.2.",
        rule="yes if all four speeds are within 10 % of 0.4 m/s; partly if within 25 %; else no.",
        yes=lambda v: _speed_deviation(v) <= 0.10,
        partly=lambda v: _speed_deviation(v) <= 0.25,
        hexcot=_speed_hexcot,
        note=_speed_note,
    ),
    Claim(
        id="cot_linear_then_critical",
        statement="COT rises almost linearly with the slope (until ~0.4), then blows up at a critical slope where "
        "the robot cannot advance (Figs. 6, 8).",
        paper="linear to ~0.4, then exponential",
        method="Critical slope by bisection on feasibility (checked for monotonicity on a fine grid); R^2 of a "
        "straight line through COT over slopes 0..0.3; first slope where COT is 10 % above the 0..0.2 line.",
        rule="yes if R^2 > 0.98 for both models and both critical slopes are finite; else partly.",
        yes=_cot_shape_yes,
        partly=_always,
        hexcot=_cot_shape_hexcot,
        note=_cot_shape_note,
    ),
    Claim(
        id="coc_optimum",
        statement="Interior optimum of the cost of climbing at slope 0.3; slopes 0.2 or 0.4 cost ~15 % more (Fig. 6).",
        paper="optimum 0.3; +15 % at 0.2 and 0.4",
        method="argmin of COC on a fine slope sweep (a parabola through the points around the grid minimum, "
        "checked by a run at the vertex); COC at 0.2 and 0.4 relative to that minimum.",
        rule="yes if the rigid optimum is within 0.05 of 0.3 and COC at 0.2 and at 0.4 is 7.5-30 % above it; "
        "else partly.",
        yes=_coc_yes,
        partly=_always,
        hexcot=_coc_hexcot,
        note=_coc_note,
    ),
    Claim(
        id="elastic_fraction",
        statement="Elastic losses (28) are 10-15 % of the input (Sec. V.B: 15 %, rest sliding and gravity; Sec. VI: "
        "10-15 %).",
        paper="10-15 %",
        method="Share of the steady cycle's input still stored as elastic energy at liftoff (compliant model) at "
        "slopes 0 and 0.2, and its range over the slope sweep.",
        rule="yes if both shares are within 9.5-15.5 %; else partly.",
        yes=lambda v: _in_elastic_range(v["elastic"]["fraction_0"]) and _in_elastic_range(v["elastic"]["fraction_0.2"]),
        partly=_always,
        hexcot=_elastic_hexcot,
        note=_elastic_note,
    ),
    Claim(
        id="frequency",
        statement="COT is nearly independent of the actuation frequency, more so at high frequency (Fig. 9).",
        paper="minor effect",
        method="(max - min) / mean of the steady COT over the frequency sweep, both models, slopes 0 and 0.2 "
        "(also over 10 Hz and above).",
        rule="yes if every spread is <= 5 %; partly if <= 30 %; else no.",
        yes=lambda v: _freq_spread(v) <= 0.05,
        partly=lambda v: _freq_spread(v) <= 0.3,
        hexcot=_freq_hexcot,
        note=_freq_note,
    ),
    Claim(
        id="compliant_vs_rigid",
        statement="Compliant legs' COT is slightly below the rigid legs' at small slopes and substantially above at "
        "large ones (Fig. 8).",
        paper="slightly lower, then substantially higher",
        method="Slope where the compliant COT crosses the rigid one from below (bisection between sweep points); "
        "compliant vs rigid COT at slopes 0, 0.2 and 0.375.",
        rule="yes if there is a crossover and the level-ground difference is within 20 %; partly if there is a "
        "crossover; else no.",
        yes=lambda v: math.isfinite(v["crossover"]["slope"]) and abs(v["crossover"]["rel_diff_0"]) <= 0.2,
        partly=lambda v: math.isfinite(v["crossover"]["slope"]),
        hexcot=_cross_hexcot,
        note=_cross_note,
    ),
    Claim(
        id="torque_shape",
        statement="Torque is substantially higher in the first cycle than later; it becomes negative shortly after "
        "mid-step as the legs slide in the direction of locomotion (Fig. 3).",
        paper="first cycle higher; negative after mid-step",
        method="Leg 1's torque in its first and in a steady stance from rest (both models, slopes 0, 0.2, -0.1): "
        "mean and peak ratios, whether the steady torque goes below -0.1 % of its peak, and the slope "
        "below which it does.",
        rule="yes if the steady torque goes negative at slope 0.2 in both models and the rigid first-stance mean "
        "torque is > 1.2 x the steady one; else partly.",
        yes=_torque_shape_yes,
        partly=_always,
        hexcot=_torque_shape_hexcot,
        note=_torque_shape_note,
    ),
)
"""The paper's claims in the report's order (row ``#`` is the index)."""
