"""The paper's Figs. 3-9, drawn from the studies' results (one function per figure, one PNG each).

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
)
"""File names of Figs. 3-9 in ``OUT/figures/``, in the paper's order (the report links them by these names)."""

DPI = 120  # resolution of the PNGs [dots per inch]


def _figure(figsize: tuple[float, float], nrows: int = 1, ncols: int = 1, **subplots_kw: Any) -> tuple[Any, Any]:
    """A new Figure with its own Agg canvas and its axes (as ``pyplot.subplots`` returns them, without pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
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


def draw_figures(studies: Studies, figdir: PathLike, *, progress: Progress | None = None) -> list[Path]:
    """Draw Figs. 3-9 from ``studies`` into ``figdir`` (which must exist) as :data:`FIGURES`; returns their paths."""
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
    )
    paths = []
    for name, fn in zip(FIGURES, draw, strict=True):
        say(f"figure {name}")
        paths.append(fn(figdir / name))
    return paths
