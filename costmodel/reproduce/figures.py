"""The paper's Figs. 3-9 and hexcot's slopes as surfaces (Figs. 10-12), drawn from the studies' results (one
function per figure, one PNG each).

Each figure is a bare :class:`matplotlib.figure.Figure` on its own ``FigureCanvasAgg`` (as
:mod:`hexcot.planner.plot` does): no pyplot, so drawing never switches the backend of a notebook or a GUI that
imported hexcot, and no figure is left open in pyplot's registry. Files are written atomically
(:func:`hexcot.costmodel.util.atomic_savefig`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import _kernels as K
from ..compliant import Trace
from ..energy import SteadyState
from ..params import RobotParams
from ..util import atomic_savefig
from .studies import DEFAULT_SLOPE, STIFF_FACTOR, Progress, Studies, step_index

PathLike = str | os.PathLike[str]

FIGURES = (
    "fig3_torque.png",
    "fig4_footprints.png",
    "fig5_energy_per_step.png",
    "fig6_cot_coc.png",
    "fig7_elastic.png",
    "fig8_energy_by_factor.png",
    "fig9_cot_vs_freq.png",
    "fig10_cot_vs_course.png",
    "fig11_feasible_region.png",
    "fig12_crab.png",
)
"""File names of the figures in ``OUT/figures/`` (the report links them by these names): the paper's Figs. 3-9
in its order, then hexcot's slopes as surfaces, Figs. 10-12 (not in the paper)."""

DPI = 120  # resolution of the PNGs [dots per inch]


def _new_figure(figsize: tuple[float, float]) -> Any:
    """A new, empty Figure on its own Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _figure(figsize: tuple[float, float], nrows: int = 1, ncols: int = 1, **subplots_kw: Any) -> tuple[Any, Any]:
    """A new Figure with its own Agg canvas and its axes (as ``pyplot.subplots`` returns them, without pyplot)."""
    fig = _new_figure(figsize)
    return fig, fig.subplots(nrows, ncols, **subplots_kw)


def fig3_torque(path: PathLike, traces: dict, robot: RobotParams) -> Path:
    """Fig. 3: torque of leg 1 over five cycles from rest, rigid ODE vs compliant (stiff limit and default legs),
    at the default slope and downhill; ``traces`` as :attr:`Studies.traces`. Returns ``path``."""
    fig, axes = _figure((10, 7.5), 2, 1, sharex=True)
    for ax, slope in zip(axes, (DEFAULT_SLOPE, -0.1), strict=True):
        tr = traces[f"{slope:g}"]
        t, tq, _ = tr["rigid"]
        ts, _ = tr["stiff"]
        tc, _ = tr["compliant"]
        ax.plot(
            ts.time,
            1e3 * ts.torque(1),
            color="tab:orange",
            lw=2.6,
            alpha=0.7,
            label=f"compliant model, stiff limit (k x{STIFF_FACTOR:g}, k_s=1e5 N/m)",
        )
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
    return atomic_savefig(fig, path, dpi=DPI)


def _prints(xy: np.ndarray) -> list[np.ndarray]:
    """Split an anchor path (n x 2, NaN in swing) into its footprints, one array per stance."""
    on = np.isfinite(xy[:, 0])
    edges = np.diff(np.r_[0, on.astype(int), 0])
    starts, stops = np.where(edges == 1)[0], np.where(edges == -1)[0]
    return [xy[a:b] for a, b in zip(starts, stops, strict=True)]


def fig4_footprints(path: PathLike, traces: dict) -> Path:
    """Fig. 4: footprints of back legs 5 and 6 over cycles 1-5 from rest, stiff limit vs default compliant legs
    [mm], each drawn from its touchdown point. Returns ``path``."""
    tr = traces[f"{DEFAULT_SLOPE:g}"]
    ts, _ = tr["stiff"]
    tc, _ = tr["compliant"]
    fig, axes = _figure((12, 8), 2, 2)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    models = ((ts, "stiff limit (rigid-like legs)"), (tc, "default compliant legs"))
    for row, (trace, name) in enumerate(models):
        for col, leg in enumerate((5, 6)):
            ax = axes[row, col]
            prints = _prints(1e3 * trace.anchor(leg))
            for k, pr in enumerate(prints):
                rel = pr - pr[0]
                color = cmap(k / max(len(prints) - 1, 1))
                ax.plot(
                    rel[:, 0],
                    rel[:, 1],
                    color=color,
                    lw=1.8,
                    label=f"cycle {k + 1} (touchdown at x = {pr[0, 0]:.0f} mm)",
                )
                ax.plot(rel[-1, 0], rel[-1, 1], "s", color=color, ms=4)
            ax.plot(0, 0, "ko", ms=4)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x - x_touchdown, up the slope [mm]")
            ax.set_ylabel("y - y_touchdown, to the left [mm]")
            ax.set_title(f"{name}: leg {leg} ({'left' if leg % 2 else 'right'} back)", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(
        "Paper Fig. 4: footprints (foot path on the ground) of back legs 5 and 6, cycles 1-5 from rest\n"
        f"slope {DEFAULT_SLOPE:g} rad; each print drawn from its touchdown point (black dot) to liftoff "
        "(square), true aspect",
        fontsize=11,
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def fig5_energy_per_step(path: PathLike, run: SteadyState) -> Path:
    """Fig. 5: energy per step from rest by factor [mJ] and the relative balance error [-], from ``run``'s ledger.
    Returns ``path``."""
    led = run.ledger
    n = np.arange(1, len(led) + 1)
    out = led[:, K.L_SLIDING] + led[:, K.L_GRAVITY] + led[:, K.L_KINETIC] + led[:, K.L_ELASTIC]
    err = np.abs(led[:, K.L_INPUT] - out) / np.abs(led[:, K.L_INPUT])
    fig, (a, b) = _figure((9, 7.5), 2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    a.bar(n, 1e3 * led[:, K.L_INPUT], color="0.85", label="input: motor work (15)")
    a.plot(n, 1e3 * out, "k_", ms=22, mew=2, label="sum of outputs")
    for col, name, st in (
        (K.L_SLIDING, "sliding (19)", "o-"),
        (K.L_GRAVITY, "gravity (18)", "s-"),
        (K.L_ELASTIC, "elastic, lost at liftoff (28)", "^-"),
        (K.L_KINETIC, "kinetic (21)", "d-"),
    ):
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
    return atomic_savefig(fig, path, dpi=DPI)


def fig6_cot_coc(path: PathLike, sweep: dict, crit: dict, coc_opt: dict) -> Path:
    """Fig. 6: COT and COC [-] against the slope [rad], both models, with the COC optima and critical slopes.
    Returns ``path``."""
    fig, ax = _figure((9, 6))
    colors = {"rigid": "k", "compliant": "tab:blue"}
    for model in ("rigid", "compliant"):
        rows = [r for r in sweep[model] if r["feasible"]]
        s = np.array([r["slope"] for r in rows])
        ax.semilogy(s, [r["cot"] for r in rows], "-", color=colors[model], lw=1.5, label=f"COT, {model}")
        coc = np.array([r["coc"] for r in rows])
        ok = np.isfinite(coc)
        ax.semilogy(s[ok], coc[ok], "--", color=colors[model], lw=1.5, label=f"COC, {model}")
        o = coc_opt[model]
        ax.plot(
            [o["argmin"]],
            [o["coc_min"]],
            "o",
            color=colors[model],
            ms=7,
            label=f"COC optimum, {model}: slope {o['argmin']:.3f}",
        )
        ax.axvline(
            crit[model][0], color=colors[model], ls=":", lw=1.2, label=f"critical slope, {model}: {crit[model][0]:.3f}"
        )
    ax.axvline(0.3, color="tab:red", lw=0.8, alpha=0.5, label="paper's COC optimum, 0.3")
    ax.set_xlabel("slope lambda [rad]")
    ax.set_ylabel("COT, COC [-] (log scale)")
    ax.set_ylim(0.04, 30)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.set_title(
        "Paper Fig. 6: cost of transport and cost of climbing vs slope (steady state)\n"
        "compliant model with the heading held (hexcot's default)",
        fontsize=11,
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def fig7_elastic(path: PathLike, trace: Trace, robot: RobotParams, step: int) -> Path:
    """Fig. 7: elastic energy stored in the stance tripod [uJ] during step ``step`` (0-based) of ``trace``.
    Returns ``path``."""
    t_step = robot.step_time
    sel = step_index(trace.time, t_step) == step
    t = 1e3 * (trace.time[sel] - step * t_step)
    u_leg = 1e6 * trace.data[sel, K.T_U_LEG]
    u_surf = 1e6 * trace.data[sel, K.T_U_SURF]
    fig, ax = _figure((9, 5.5))
    ax.plot(t, u_leg, lw=1.6, label="legs (axial + hip springs), eq. (23)")
    ax.plot(t, u_surf, lw=1.6, label="surface (k_s), eq. (25)")
    ax.plot(t, u_leg + u_surf, "k--", lw=1.0, label="total, eq. (26)")
    ax.set_xlabel(f"time within a steady step [ms] (step {step + 1} from rest, left tripod)")
    ax.set_ylabel("elastic energy stored in the stance tripod [uJ]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    ax.set_title(f"Paper Fig. 7: elastic energy during one steady step (compliant, slope {DEFAULT_SLOPE:g} rad)")
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def fig8_energy_by_factor(path: PathLike, sweep: dict, crit: dict, cross: dict) -> Path:
    """Fig. 8: (a) energy per steady cycle by factor [mJ] and (b) COT [-] of both models against the slope [rad].
    Returns ``path``."""
    fig, (a, b) = _figure((13, 5.5), 1, 2)
    rows = [r for r in sweep["compliant"] if r["feasible"]]
    s = np.array([r["slope"] for r in rows])
    for key, name, st in (
        ("input_j", "total input, compliant", "k-"),
        ("sliding_j", "sliding", "o-"),
        ("gravity_j", "gravity", "s-"),
        ("elastic_j", "elastic", "^-"),
        ("kinetic_j", "kinetic", "d-"),
    ):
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
    fig.suptitle(
        "Paper Fig. 8: energy per steady cycle by consumption factor vs slope "
        "(compliant model: heading held, hexcot's default)"
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def fig9_cot_vs_freq(path: PathLike, freq: dict) -> Path:
    """Fig. 9: COT [-] against the actuation frequency [Hz], both models, level and default slope.
    Returns ``path``."""
    from matplotlib.ticker import NullFormatter

    fig, ax = _figure((9, 5.5))
    f = freq["freqs"]
    for model, color in (("rigid", "k"), ("compliant", "tab:blue")):
        for slope, st in ((DEFAULT_SLOPE, "o-"), (0.0, "s--")):
            d = freq[f"{model}_{slope:g}"]
            ax.plot(
                f,
                d["cot"],
                st,
                color=color,
                ms=4,
                lw=1.3,
                label=f"{model}, slope {slope:g} (spread {100 * d['spread']:.1f} %)",
            )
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
    return atomic_savefig(fig, path, dpi=DPI)


# ------------------------------------------------------------------------------ slopes as surfaces (not in the paper)
REASON_COLORS = {"feasible": "#9fd89f", "stalls": "#f2b25c", "slides": "#d9534f", "tips": "#8e6bbf"}
"""Fill colour of each label of the feasible region (Fig. 11)."""


def _incline_colors(inclines: list[float]) -> dict[str, Any]:
    """One colour per incline (key as the study writes it), light to dark with the incline."""
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    n = len(inclines)
    return {f"{i:g}": cmap(0.85 * (1 - k / max(n - 1, 1))) for k, i in enumerate(inclines)}


def _course_ticks(ax: Any) -> None:
    """Course axis in rad from 0 (up) to pi (down), ticked at multiples of pi/4."""
    ax.set_xticks([k * math.pi / 4 for k in range(5)])
    ax.set_xticklabels(["0\n(up)", "pi/4", "pi/2\n(across)", "3pi/4", "pi\n(down)"])
    ax.set_xlim(0.0, math.pi)


def fig10_cot_vs_course(path: PathLike, surf: dict) -> Path:
    """Fig. 10: COT (no regeneration) [-] against the course on a plane, a polar plot with one curve per incline
    (``surf`` as :func:`~hexcot.costmodel.reproduce.studies.surfaces_study` returns it). Courses 0..pi are
    computed; -c is drawn as the mirror of c. Returns ``path``."""
    fig = _new_figure((8.5, 8.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")  # the map with the uphill fall line at the top
    rmax = 0.0
    colors = _incline_colors(surf["inclines"])
    for key, rows in surf["curves"].items():
        c = np.array([r["course"] for r in rows])
        cot = np.array([r["cot_no_regen"] if r["feasible"] else np.nan for r in rows])
        rmax = max(rmax, float(np.nanmax(cot)))
        ax.plot(c, cot, "o-", color=colors[key], ms=3.5, lw=1.6, label=f"incline {key} rad")
        ax.plot(-c, cot, "-", color=colors[key], lw=1.0, alpha=0.55)
        bad = ~np.isfinite(cot)
        if bad.any():
            ax.plot(
                c[bad], np.full(bad.sum(), rmax), "x", color=colors[key], ms=8, mew=2, label=f"{key} rad: infeasible"
            )
    th = np.linspace(-math.pi, math.pi, 361)
    ax.plot(th, np.full_like(th, surf["level"]["cot_no_regen"]), "k--", lw=1.0, label="level ground")
    ax.set_rscale("function", functions=(np.sqrt, np.square))
    ticks = [t for t in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0) if t <= 1.15 * rmax]
    ax.set_rticks(ticks)
    ax.set_yticklabels([f"{t:g}" for t in ticks], fontsize=8)
    ax.set_rlim(0.0, 1.15 * rmax)
    ax.set_rlabel_position(200)
    names = [
        "0\nup",
        "pi/4",
        "pi/2 across\n(uphill on\nthe right)",
        "3pi/4",
        "pi\ndown",
        "-3pi/4",
        "-pi/2\nacross",
        "-pi/4",
    ]
    ax.set_thetagrids(np.arange(0, 360, 45), names)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.16, -0.14), fontsize=8)
    ax.set_title(
        "Slopes as surfaces (not in the paper): COT (no regeneration) against the course\n"
        f"default robot (load transfer, com_height {surf['robot']['com_height_m']:g} m), "
        f"mu {surf['surface']['mu']:g}, k_s {surf['surface']['k_s_n_per_m']:g} N/m\n"
        "map view, uphill at the top; r on a square-root scale; faint: the mirror course -c",
        fontsize=10,
        pad=30,
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def fig11_feasible_region(path: PathLike, surf: dict) -> Path:
    """Fig. 11: the (course, incline) plane coloured by what the model says there: feasible, stalls, slides or tips;
    with the sliding limit atan(mu) and the fall line's stall limits at the same along-path slope. Returns
    ``path``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    reg = surf["region"]
    names = list(REASON_COLORS)
    code = np.array([[names.index(x) for x in row] for row in reg["labels"]], float)
    c = np.array(reg["courses"])
    inc = np.array(reg["inclines"])
    fig, ax = _figure((10, 6.5))
    cmap = ListedColormap([REASON_COLORS[n] for n in names])
    ax.pcolormesh(_edges(c), _edges(inc), code, cmap=cmap, norm=BoundaryNorm(np.arange(-0.5, len(names)), cmap.N))
    handles = [Patch(color=REASON_COLORS[n], label=f"{n} ({reg['counts'][n]} points)") for n in names]
    atan_mu = surf["sliding"]["atan_mu"]
    handles.append(ax.axhline(atan_mu, color="k", lw=1.6, label=f"atan(mu) = {atan_mu:.4f} rad: sliding limit"))
    # The 1-D model (a table indexed by the along-path slope) stalls where atan(tan(incline) |cos(course)|)
    # passes the fall line's limit, up (cos > 0) or down (cos < 0).
    lim = surf["fall_line_limits"]
    cc = np.linspace(0.0, math.pi, 721)
    for name, sign, ls in (("up", 1.0, "--"), ("down", -1.0, ":")):
        cos = sign * np.cos(cc)
        with np.errstate(divide="ignore", invalid="ignore"):
            edge = np.where(cos > 0, np.arctan(math.tan(lim[name][0]) / cos), np.nan)
        (h,) = ax.plot(
            cc,
            edge,
            "k",
            ls=ls,
            lw=1.2,
            label=f"1-D model at the along-path slope: stalls {name}hill beyond {lim[name][0]:.3f} rad",
        )
        handles.append(h)
    _course_ticks(ax)
    # Every point below the lowest infeasible incline is feasible: show the band above it, and say so.
    lowest = float(np.nanmin([p["first_infeasible"] for p in reg["per_course"]]))
    y0 = max(inc[0], math.floor(20 * (lowest - 0.06)) / 20)
    ax.set_ylim(y0, inc[-1] + 0.5 * (inc[1] - inc[0]))
    ax.set_xlabel("course on the map from the uphill fall line [rad] (-c mirrors c)")
    ax.set_ylabel("incline of the plane [rad]")
    ax.legend(handles=handles, fontsize=8, loc="lower center", framealpha=0.9)
    ax.set_title(
        "Slopes as surfaces (not in the paper): where the default robot can walk, mu "
        f"{surf['surface']['mu']:g}, k_s {surf['surface']['k_s_n_per_m']:g} N/m\n"
        f"grid {len(c)} courses x {len(inc)} inclines from {inc[0]:g} rad, each cell one run labelled by its reason; "
        f"all feasible below {lowest:g} rad",
        fontsize=10,
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around the points ``x`` (midpoints, and half a step beyond the ends)."""
    mid = 0.5 * (x[1:] + x[:-1])
    return np.r_[x[0] - (mid[0] - x[0]), mid, x[-1] + (x[-1] - mid[-1])]


def fig12_crab(path: PathLike, surf: dict) -> Path:
    """Fig. 12: (a) crab angle [rad] and (b) speed along the course [m/s] against the course, one curve per
    incline. Returns ``path``."""
    fig, (a, b) = _figure((13, 5.5), 1, 2)
    colors = _incline_colors(surf["inclines"])
    for key, rows in surf["curves"].items():
        c = np.array([r["course"] for r in rows])
        ok = np.array([r["feasible"] for r in rows])
        crab = np.array([r["crab"] if r["feasible"] else np.nan for r in rows])
        speed = np.array([r["speed_mps"] if r["feasible"] else np.nan for r in rows])
        a.plot(c, crab, "o-", color=colors[key], ms=3.5, lw=1.5, label=f"incline {key} rad")
        b.plot(c, speed, "o-", color=colors[key], ms=3.5, lw=1.5, label=f"incline {key} rad")
        if not ok.all():
            for ax in (a, b):
                ax.plot(
                    c[~ok], np.zeros((~ok).sum()), "x", color=colors[key], ms=8, mew=2, label=f"{key} rad: infeasible"
                )
    b.axhline(surf["level"]["speed_mps"], color="k", ls="--", lw=1, label="level ground")
    a.axhline(0.0, color="0.5", lw=0.6)
    a.set_ylabel("crab: heading minus course [rad]")
    a.set_title("(a) crab angle that holds the course (< 0: turned right, into the slope)")
    b.set_ylabel("speed along the course [m/s]")
    b.set_title("(b) speed along the course")
    b.set_ylim(0.0, None)
    for ax in (a, b):
        _course_ticks(ax)
        ax.set_xlabel("course on the map from the uphill fall line [rad]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        "Slopes as surfaces (not in the paper): holding a course across the slope, default robot (load transfer), "
        f"mu {surf['surface']['mu']:g}, k_s {surf['surface']['k_s_n_per_m']:g} N/m"
    )
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=DPI)


def draw_figures(studies: Studies, figdir: PathLike, *, progress: Progress | None = None) -> list[Path]:
    """Draw the figures from ``studies`` into ``figdir`` (which must exist) as :data:`FIGURES`; returns their
    paths."""
    say = progress if progress is not None else (lambda message: None)
    figdir = Path(figdir)
    v, robot = studies.values, studies.robot
    crit = v["critical_slope"]
    draw = (
        lambda p: fig3_torque(p, studies.traces, robot),
        lambda p: fig4_footprints(p, studies.traces),
        lambda p: fig5_energy_per_step(p, studies.energy_run),
        lambda p: fig6_cot_coc(p, v["sweep"], crit, v["coc_optimum"]),
        lambda p: fig7_elastic(p, studies.elastic_trace, robot, studies.elastic_step),
        lambda p: fig8_energy_by_factor(p, v["sweep"], crit, v["crossover"]),
        lambda p: fig9_cot_vs_freq(p, v["frequency"]),
        lambda p: fig10_cot_vs_course(p, v["surfaces"]),
        lambda p: fig11_feasible_region(p, v["surfaces"]),
        lambda p: fig12_crab(p, v["surfaces"]),
    )
    paths = []
    for name, fn in zip(FIGURES, draw, strict=True):
        say(f"figure {name}")
        paths.append(fn(figdir / name))
    return paths
