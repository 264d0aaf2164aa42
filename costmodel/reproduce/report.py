"""The reproduction's outputs: ``reproduction.md`` (prose in ``report.md.tmpl``) and ``reproduction.json``.

The report's prose lives in the template file ``report.md.tmpl`` beside this module (read with
:mod:`importlib.resources`, so it ships in the wheel as package data): it reads as the Markdown it becomes, and
``string.Template`` keeps it free of logic (``$name`` placeholders only, and ``substitute`` fails on a missing
one). This module computes the placeholders: formatted numbers, table rows, and the few phrases that depend on the
results (where the report says "steadily" or "(not monotonically)", for instance).
"""

from __future__ import annotations

import math
from fractions import Fraction
from importlib import resources
from string import Template

from ..compliant import SimOptions
from ._format import ends, num, pct, slopes
from .figures import FIGURES
from .level_gap import report_fields as level_gap_fields
from .studies import DEFAULT_SLOPE, STIFF_FACTOR, STIFF_NSUB, YAW_SLOPES, Config

PAPER = 'D. Zarrouk and R. S. Fearing, "Cost of Locomotion of a Dynamic Hexapedal Robot"'
COMMAND = "hexcot reproduce --out docs"
TEMPLATE = "report.md.tmpl"
_FREQ_KEYS = ("rigid_0.2", "compliant_0.2", "rigid_0", "compliant_0")


def template() -> Template:
    """The report's prose, ``report.md.tmpl``, as a :class:`string.Template`."""
    return Template(resources.files(__package__).joinpath(TEMPLATE).read_text(encoding="utf-8"))


def render_markdown(
    values: dict, claims: list[dict], slope_rows: list[dict], cfg: Config, *, n_runs: int, runtime_s: float
) -> str:
    """The complete text of ``reproduction.md`` (it ends in a blank line, as it always has).

    Parameters
    ----------
    values : The studies' values (:attr:`Studies.values`).
    claims : The evaluated claims (:func:`hexcot.costmodel.reproduce.claims.evaluate_claims`).
    slope_rows : The COT/COC table's rows (:func:`hexcot.costmodel.reproduce.studies.slope_table`).
    cfg : The sweeps' resolution.
    n_runs : Steady-state runs made by the sweeps.
    runtime_s : Run time of the reproduction up to the report. [s]
    """
    fields = {
        "paper": PAPER,
        "command": COMMAND,
        "runtime_s": f"{runtime_s:.1f}",
        "n_runs": n_runs,
        "quick_note": " (this report was made with `--quick`: coarser sweeps)." if cfg.quick else ".",
        "stiff_factor": f"{STIFF_FACTOR:g}",
        "stiff_nsub": STIFF_NSUB,
        "claim_rows": _claim_rows(claims),
    }
    fields |= _differences(values)
    fields |= _balance(values)
    fields |= _torque(values)
    fields |= _slopes(values, slope_rows, cfg)
    fields |= _elastic_step(values)
    fields["frequency_rows"] = _frequency_rows(values["frequency"])
    fields |= _heading(values, cfg)
    fields |= _surfaces(values["surfaces"])
    fields |= level_gap_fields(values["level_gap"])
    return template().substitute(fields) + "\n"


def _table(rows: list[str]) -> str:
    return "\n".join(rows)


def _claim_rows(claims: list[dict]) -> str:
    rows = []
    for i, c in enumerate(claims):
        cells = [str(i), c["claim"], c["paper"], c["hexcot"], f"**{c['agrees']}**", c["note"]]
        rows.append("| " + " | ".join(x.replace("|", "\\|").replace("\n", " ") for x in cells) + " |")
    return _table(rows)


def _differences(v: dict) -> dict:
    """The bullets on where hexcot departs from the paper's equations."""
    hc = v["heading_comparison"]
    return {
        "nominal_speed": f"{v['torque']['nominal_speed_mps']:.3f}",
        "free_cot_rel_max": pct(hc["cot_rel_max_abs"], ".2f"),
        "free_cot_rel_slopes": slopes(hc["cot_rel_slopes"]),
        "crit_free": f"{hc['free']['critical_slope'][0]:.4f}",
        "crit_held": f"{hc['held']['critical_slope'][0]:.4f}",
        "inertia_effect": "has no effect" if abs(hc["inertia_check"]["cot_rel"]) < 1e-9 else "has a small effect",
        "inertia_factor": f"{hc['inertia_check']['factor']:g}",
        "default_slope": f"{DEFAULT_SLOPE:g}",
        "inertia_cot_rel": num(hc["inertia_check"]["cot_rel"], ".1e"),
    }


def _balance(v: dict) -> dict:
    """Section 1: the energy balance's convergence table and fitted order."""
    bal = v["balance"]
    rows = [
        f"| {r['n_sub']} | {1e3 * r['dt_s']:.4f} | {num(r['max_0'], '.2e')} | {num(r['max_0.2'], '.2e')} | "
        f"{num(r['steady_0.2'], '.2e')} | {num(r['cot_0.2'], '.6f')} |"
        for r in bal["table"]
    ]
    return {
        "n_sub_default": bal["n_sub_default"],
        "balance_rows": _table(rows),
        "order_0": num(bal["order"]["0"], ".2f"),
        "order_02": num(bal["order"]["0.2"], ".2f"),
    }


def _torque(v: dict) -> dict:
    """Section 2: stiff limit vs rigid ODE, the torque table, foot sticking."""
    st, tq, stick = v["stiff_limit"], v["torque"], v["stick"]
    rows = []
    for m in ("rigid", "compliant"):
        for s in ("0", "0.2", "-0.1"):
            d = tq[m][s]
            if d is None:
                continue
            negtxt = f"yes, phase {d['neg_phase'][0]:.2f}..{d['neg_phase'][1]:.2f}" if d["negative"] else "no"
            rows.append(
                f"| {m} | {s} | {1e3 * d['first_mean']:.3f} | {1e3 * d['steady_mean']:.3f} | "
                f"{num(d['mean_ratio'], '.2f') if d['steady_mean'] > 0 else 'n/a'} | "
                f"{1e3 * d['steady_min']:.4f} | {negtxt} |"
            )
    return {
        "stiff_max_02": pct(st["max_torque_rel"]["0.2"], ".3f"),
        "stiff_rms_02": pct(st["rms_torque_rel"]["0.2"], ".3f"),
        "stiff_max_down": pct(st["max_torque_rel"]["-0.1"], ".1f"),
        "stiff_rms_down": pct(st["rms_torque_rel"]["-0.1"], ".1f"),
        "stiff_off_mid_down": pct(st["max_torque_rel_off_mid"]["-0.1"], ".1f"),
        "torque_rows": _table(rows),
        "onset_rigid": num(tq["rigid"]["onset_slope"], ".3f"),
        "onset_compliant": num(tq["compliant"]["onset_slope"], ".3f"),
        "stuck_stiff_02": pct(stick["stiff_0.2"]["tripod_mean"], ".1f"),
        "stuck_compliant_02": pct(stick["compliant_0.2"]["tripod_mean"], ".0f"),
        "stuck_compliant_0": pct(stick["compliant_0"]["tripod_mean"], ".0f"),
    }


def _slopes(v: dict, slope_rows: list[dict], cfg: Config) -> dict:
    """Section 3: critical slopes, COC optima, crossover and the COT/COC table."""
    crit, coc = v["critical_slope"], v["coc_optimum"]
    rows = []
    for row in slope_rows:
        rr, cc = row["rigid"], row["compliant"]
        rows.append(
            f"| {row['slope']:.2f} | {num(rr['speed_mps'], '.4f')} | {num(rr['cot'], '.4f')} | "
            f"{num(rr['coc'], '.4f')} | {num(cc['speed_mps'], '.4f')} | {num(cc['cot'], '.4f')} | "
            f"{num(cc['coc'], '.4f')} | {pct(cc['elastic_fraction']) if cc['feasible'] else 'n/a'} |"
        )
    return {
        "bisect_tol": f"{cfg.bisect_tol:g}",
        "crit_rigid": f"{crit['rigid'][0]:.4f}",
        "crit_compliant": f"{crit['compliant'][0]:.4f}",
        "coc_argmin_rigid": f"{coc['rigid']['argmin']:.3f}",
        "coc_argmin_compliant": f"{coc['compliant']['argmin']:.3f}",
        "crossover": num(v["crossover"]["slope"], ".3f"),
        "slope_rows": _table(rows),
    }


def _elastic_step(v: dict) -> dict:
    """Section 4: the numbers behind Fig. 7."""
    e7 = v["fig7"]
    return {
        "plateau_start_ms": f"{1e3 * e7['plateau_start_s']:.1f}",
        "plateau_uj": f"{1e6 * e7['plateau_j']:.1f}",
        "plateau_fraction": pct(e7["plateau_fraction"], ".0f"),
        "liftoff_uj": f"{1e6 * e7['at_liftoff_j']:.1f}",
    }


def _frequency_rows(fq: dict) -> str:
    """Section 5: COT of both models against the actuation frequency."""
    return _table(
        [
            f"| {f:g} | "
            + " | ".join(num(fq[k]["cot"][i], ".4f") for k in _FREQ_KEYS)
            + f" | {num(fq['compliant_0.2']['speed_mps'][i], '.3f')} |"
            for i, f in enumerate(fq["freqs"])
        ]
    )


def _scan_text(d: dict) -> str:
    sc = d["scan"]
    if sc["monotone"]:
        return f"monotone (step {sc['grid_step']:g})"
    return (
        f"not monotone (step {sc['grid_step']:g}): feasible above at "
        + (", ".join(f"{x:.4f}" for x in sc["feasible_above"]) or "none")
        + "; infeasible below at "
        + (", ".join(f"{x:.4f}" for x in sc["infeasible_below"]) or "none")
    )


def _heading(v: dict, cfg: Config) -> dict:
    """'Observations': the free-yaw study and free vs held heading side by side."""
    yaw, hc = v["yaw_free"], v["heading_comparison"]
    held, free = hc["held"], hc["free"]
    fs_free, fs_held = free["scan"], held["scan"]
    out = {}

    finite = {k: d for k, d in yaw.items() if math.isfinite(d["efold_cycles"])}
    grows = [k for k, d in finite.items() if float(k) > 0]
    level_constant = "0" in yaw and not math.isfinite(yaw["0"]["efold_cycles"])
    out["yaw_growth"] = (
        f" (it grows on slopes {', '.join(grows)}" if grows else " (it does not grow on any slope here"
    ) + (
        f"; on level ground it stays constant, e-folding {num(yaw['0']['efold_cycles'], '.0f')})."
        if level_constant
        else ")."
    )
    out["yaw_rows"] = _table(
        [
            f"| {sl} | {d['yaw_at_cycle_20']:.4f} | {d['yaw_at_cycle_60']:.4f} | {num(d['efold_cycles'], '.0f')} | "
            f"{d['steady_cycles']} | {d['yaw_when_steady']:.4f} |"
            for sl, d in yaw.items()
        ]
    )
    out["free_worst_yaw"] = f"{max(abs(d['yaw_when_steady']) for d in yaw.values()):.3f}"
    if not fs_free["monotone"]:
        out["free_feasibility"] = (
            ", which makes free-yaw feasibility non-monotone in the slope (feasible above the bisection "
            f"result {free['critical_slope'][0]:.4f} at: "
            + (", ".join(f"{x:.4f}" for x in fs_free["feasible_above"]) or "none")
            + "; infeasible below it at: "
            + (", ".join(f"{x:.4f}" for x in fs_free["infeasible_below"]) or "none")
            + f"; grid step {fs_free['grid_step']:g})."
        )
    else:
        out["free_feasibility"] = (
            f"; on a {fs_free['grid_step']:g} grid around the free-yaw bisection result this "
            "run found feasibility monotone all the same."
        )

    out["held_yaw"] = "exactly 0" if hc["held_max_abs_yaw"] == 0 else "near 0"
    out["yaw_slopes"] = slopes(YAW_SLOPES)
    out["held_max_abs_yaw"] = num(hc["held_max_abs_yaw"], ".1e")
    for name, d in (("held", held), ("free", free)):
        out[f"scan_{name}"] = _scan_text(d)
        out[f"largest_feasible_{name}"] = num(d["scan"]["largest_feasible"], ".4f")
        out[f"speed_below_{name}"] = f"{d['speed_0.01_below_mps']:.3f}"
        out[f"speed_at_{name}"] = f"{d['speed_at_critical_mps']:.3f}"
        out[f"cot_at_{name}"] = num(d["cot_at_critical"], ".2f")
        out[f"yaw_at_{name}"] = f"{d['yaw_at_critical_rad']:.3f}"
        out[f"beyond_{name}"] = (
            f"{d['beyond']['slope']:.4f}: {ends(d['beyond'])}, yaw {d['beyond']['yaw_end_rad']:.3f} rad"
        )
    out["heading_rows"] = _table(
        [
            f"| {r['slope']:.4f}{' *' if r['near_critical'] else ''} | {num(r['cot_held'], '.4f')} | "
            f"{num(r['cot_free'], '.4f')} | {pct(r['cot_rel'], '+.2f')} | {num(r['speed_held_mps'], '.4f')} | "
            f"{num(r['speed_free_mps'], '.4f')} | {r['yaw_free_end_rad']:.3f} | {r['cycles_held']} / "
            f"{r['cycles_free']} |"
            for r in hc["rows"]
        ]
    )
    out["scan_point"] = ", and the free-yaw scan's largest feasible slope" if not fs_free["monotone"] else ""

    row_at = {round(r["slope"], 6): r for r in hc["rows"]}
    out["held_fall"] = (
        "steadily" if held["speed_0.01_below_mps"] > held["speed_at_critical_mps"] > 0 else "(not monotonically)"
    )
    out["held_ends"] = ends(held["beyond"])
    out["held_feasibility"] = (
        "monotone, so the bisection is sound"
        if fs_held["monotone"]
        else "still not monotone on the fine grid: the bisection result is only one of several edges"
    )
    if free["speed_at_critical_mps"] > held["speed_at_critical_mps"]:
        held_there = row_at[round(free["critical_slope"][0], 6)]["speed_held_mps"]
        out["free_at_critical"] = (
            f"still runs at {free['speed_at_critical_mps']:.3f} m/s (held heading at that slope: "
            f"{held_there:.3f} m/s), and at {free['critical_slope'][1]:.4f} the run "
            f"{ends(free['beyond'])}, turned {abs(free['beyond']['yaw_end_rad']):.2f} rad: the speed drops to 0 "
            "in a jump"
        )
    else:
        out["free_at_critical"] = f"runs at {free['speed_at_critical_mps']:.3f} m/s"
    out["free_near_yaw_max"] = num(
        max(
            [abs(r["yaw_free_end_rad"]) for r in hc["rows"] if r["near_critical"] and math.isfinite(r["cot_rel"])],
            default=math.nan,
        ),
        ".2f",
    )
    out["free_near_cot_rel"] = pct(hc["cot_rel_near_critical_max_abs"], ".1f")

    fr = v["feasibility_scan"]["rigid"]
    out["rigid_monotone"] = "monotone" if fr["monotone"] else "not monotone"
    out["rigid_grid_step"] = f"{fr['grid_step']:g}"
    out["bisect_tol"] = f"{cfg.bisect_tol:g}"
    return out


def _course(c: float) -> str:
    """A course [rad] as a multiple of pi when it is one of the grid's (``"pi/12"``, ``"3pi/4"``), else decimal."""
    f = Fraction(c / math.pi).limit_denominator(48)
    if abs(float(f) * math.pi - c) > 1e-9:
        return f"{c:.4f}"
    if f == 0:
        return "0"
    top = "pi" if f.numerator == 1 else f"{f.numerator}pi"
    return top if f.denominator == 1 else f"{top}/{f.denominator}"


def _surfaces(sf: dict) -> dict:
    """'Slopes as surfaces': COT, speed and crab against the course, and the feasible region (Figs. 10-12)."""
    ref, reg, sl, lim = sf["reference"], sf["region"], sf["sliding"], sf["fall_line_limits"]
    keys = list(sf["curves"])
    curves = [sf["curves"][k] for k in keys]
    out: dict = {
        "surf_com_height": f"{sf['robot']['com_height_m']:g}",
        "surf_mu": f"{sf['surface']['mu']:g}",
        "surf_k_s": f"{sf['surface']['k_s_n_per_m']:g}",
        "surf_n_runs": sf["n_runs"],
        "surf_inclines": slopes(sf["inclines"]),
        "surf_n_courses": len(sf["courses"]),
        "surf_course_step": _course(sf["courses"][1]),
        "surf_cot_head": " | ".join(f"COT at {k} rad (1-D)" for k in keys),
        "surf_cot_rule": "|---" * (len(keys) + 2) + "|",
        "surf_crab_head": " | ".join(f"crab at {k} [rad]" for k in keys)
        + " | "
        + " | ".join(f"speed at {k} [m/s]" for k in keys),
        "surf_crab_rule": "|---" * (2 * len(keys) + 1) + "|",
    }
    cot_rows, crab_rows = [], []
    for i, c in enumerate(sf["courses"]):
        rows = [cv[i] for cv in curves]
        cot_rows.append(
            f"| {_course(c)} | {math.degrees(c):.0f} | "
            + " | ".join(
                (f"{num(r['cot_no_regen'], '.4f')} ({num(r['fall_line_cot_no_regen'], '.4f')})")
                if r["feasible"]
                else f"{r['reason']} ({num(r['fall_line_cot_no_regen'], '.4f')})"
                for r in rows
            )
            + " |"
        )
        crab_rows.append(
            f"| {_course(c)} | "
            + " | ".join(num(r["crab"], "+.4f") if r["feasible"] else r["reason"] for r in rows)
            + " | "
            + " | ".join(num(r["speed_mps"], ".3f") if r["feasible"] else r["reason"] for r in rows)
            + " |"
        )
    out["surf_cot_rows"] = _table(cot_rows)
    out["surf_crab_rows"] = _table(crab_rows)

    out |= {
        "surf_level_cot": f"{sf['level']['cot_no_regen']:.4f}",
        "surf_level_speed": f"{sf['level']['speed_mps']:.3f}",
        "surf_ref": f"{ref['incline']:g}",
        "surf_up_cot": f"{ref['up']['cot_no_regen']:.4f}",
        "surf_across_cot": f"{ref['across']['cot_no_regen']:.4f}",
        "surf_down_cot": (
            "0 (no positive motor work: gravity drives the robot)"
            if ref["down"]["cot_no_regen"] == 0
            else num(ref["down"]["cot_no_regen"], ".2g")
        ),
        "surf_up_speed": f"{ref['up']['speed_mps']:.3f}",
        "surf_across_speed": f"{ref['across']['speed_mps']:.3f}",
        "surf_down_speed": f"{ref['down']['speed_mps']:.3f}",
        "surf_across_vs_level": f"{ref['across_vs_level']:.2f}",
        "surf_across_vs_up": pct(ref["across_vs_up"], ".0f"),
        "surf_across_crab": f"{ref['across']['crab']:.3f}",
        "surf_across_lateral": pct(ref["across"]["sliding_lateral_share"], ".0f"),
        "surf_mirror_cot": pct(abs(sf["mirror"]["cot_rel"]), ".2f"),
        "surf_mirror_crab": num(sf["mirror"]["crab_sum"], ".1e"),
        "surf_crab_max": f"{sf['largest_crab']['crab']:.3f}",
        "surf_crab_max_deg": f"{math.degrees(abs(sf['largest_crab']['crab'])):.0f}",
        "surf_crab_max_incline": f"{sf['largest_crab']['incline']:g}",
        "surf_crab_max_course": _course(sf["largest_crab"]["course"]),
    }

    # The feasible region.
    inc, courses = reg["inclines"], reg["courses"]
    out["surf_grid"] = (
        f"{len(courses)} courses 0..pi (step {_course(courses[1])}) x {len(inc)} inclines {inc[0]:g}..{inc[-1]:g} rad "
        f"(step {inc[1] - inc[0]:g})"
    )
    counts = reg["counts"]
    out["surf_counts"] = ", ".join(f"{n} {name}" for name, n in counts.items())
    every = sl["slides_from_min"] == sl["slides_from_max"]
    out["surf_slides"] = (
        f"on every course the feet hold the robot at {sl['holds_up_to']:g} rad and it slides from "
        f"{sl['slides_from_min']:g} rad"
        if every
        else f"the feet hold the robot up to {sl['holds_up_to']:g} rad and it slides from {sl['slides_from_min']:g} "
        f"to {sl['slides_from_max']:g} rad depending on the course"
    )
    brackets = all(p["holds_at"] < sl["atan_mu"] < p["slides_from"] for p in reg["per_course"])
    out["surf_slides_bracket"] = (
        f"so on every course the grid brackets atan(mu) = {sl['atan_mu']:.4f}: the sliding limit does not depend on "
        "the course (docs/model.md item 18)"
        if brackets
        else f"which does not bracket atan(mu) = {sl['atan_mu']:.4f} on every course"
    )
    out["surf_atan_mu"] = f"{sl['atan_mu']:.4f}"
    out["surf_fall_up"] = f"{lim['up'][0]:.4f}"
    out["surf_fall_down"] = f"{lim['down'][0]:.4f}"
    out["surf_fall_beyond"] = "; ".join(
        f"just beyond the limit {name} the run from rest ends '{b['status']}' after {b['cycles']} cycles at "
        f"{round(b['speed_mps'], 2) + 0.0:.2f} m/s"  # + 0.0: no "-0.00"
        for name, b in (("up", lim["up_beyond"]), ("down", lim["down_beyond"]))
        if b is not None
    )
    across = min(reg["per_course"], key=lambda p: abs(p["course"] - 0.5 * math.pi))
    out["surf_across_up_to"] = num(across["feasible_up_to"], "g")
    out["surf_across_first"] = (
        f"{num(across['first_infeasible'], 'g')} rad ({across['first_infeasible_reason']})"
        if across["first_infeasible_reason"]
        else "nowhere on the grid"
    )
    lowest = min(reg["per_course"], key=lambda p: p["first_infeasible"])
    out["surf_lowest_bad"] = (
        f"{lowest['first_infeasible']:g} rad (course {_course(lowest['course'])}, {lowest['first_infeasible_reason']})"
    )
    out["surf_stall_status"] = ", ".join(f"{n} {st}" for st, n in reg["stall_status"].items()) or "none"
    out["surf_mono_incline"] = (
        "monotone in the incline on every course (feasible up to an edge, infeasible above it)"
        if reg["monotone_in_incline"]
        else "not monotone in the incline on every course: feasible again above the first infeasible incline at "
        + "; ".join(
            f"course {_course(p['course'])}: {slopes(p['feasible_above'])}"
            for p in reg["per_course"]
            if p["feasible_above"]
        )
    )
    split = [q for q in reg["per_incline"] if len(q["feasible_courses"]) > 1]
    if split:
        parts = []
        for q in split:
            spans = " and ".join(
                _course(a) if a == b else f"{_course(a)}..{_course(b)}" for a, b in q["feasible_courses"]
            )
            gap = q["gaps"]
            how = sorted({g["status"] for g in gap})
            parts.append(
                f"at {q['incline']:g} rad the robot walks on courses {spans}, not on the "
                f"{len(gap)} courses between ({', '.join(how)}; speed there "
                f"{min(g['speed_mps'] for g in gap):.3f}..{max(g['speed_mps'] for g in gap):.3f} m/s, heading still "
                f"swinging by {min(g['crab_swing'] for g in gap):.2f}..{max(g['crab_swing'] for g in gap):.2f} rad "
                "over the last ten cycles)"
            )
        out["surf_mono_course"] = (
            "**not monotone in the course**: "
            + "; ".join(parts)
            + ". Just off the fall line the crab that holds the course does not settle, although the robot still "
            "advances, while straight up, where no crab is needed (the fall line is not corrected), it reaches a "
            "steady gait: 'stalls' there means 'no steady state', not 'stopped'"
        )
    else:
        out["surf_mono_course"] = "monotone in the course at every incline on this grid (one feasible span of courses)"
    wp = reg["one_d_would_pass"]
    out["surf_1d_stalls"] = len(wp["stalls"])
    out["surf_1d_slides"] = len(wp["slides"])
    out["surf_1d_reverse"] = len(wp["feasible"]) + len(wp["tips"])
    bad = wp["stalls"] + wp["slides"]
    out["surf_1d_lowest"] = f"{min(p[0] for p in bad):g} rad" if bad else "nowhere on the grid"
    return out


def json_payload(values: dict, claims: list[dict], cfg: Config, runtime_s: float) -> dict:
    """The content of ``reproduction.json`` (not yet JSON-clean: pass it through
    :func:`hexcot.costmodel.util.jsonable`). The COC study's fine grid stays out. ``surfaces`` is the slopes-as-
    surfaces study (default robot, not the paper's: it is not among the paper's ``values``)."""
    v = values
    crit = v["critical_slope"]
    coc_public = {
        m: {k: val for k, val in d.items() if k not in ("grid", "coc_grid")} for m, d in v["coc_optimum"].items()
    }
    return {
        "paper": PAPER,
        "command": COMMAND,
        "quick": cfg.quick,
        "runtime_s": runtime_s,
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
        "surfaces": v["surfaces"],
        "level_gap": v["level_gap"],
    }
