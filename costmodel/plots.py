"""Figures of the cost model, saved atomically.

Drawn on a bare :class:`matplotlib.figure.Figure` with its own ``FigureCanvasAgg`` (as :mod:`hexcot.planner.plot`
does): no pyplot and no ``matplotlib.use``, so a notebook user's backend is left alone.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .util import atomic_savefig


def save_figure(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save a matplotlib figure to ``path`` atomically (:func:`hexcot.costmodel.util.atomic_savefig`), creating its
    folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_savefig(fig, path, dpi=fig.dpi, bbox_inches="tight")


def plot_cot_curve(curve: dict, path: str | os.PathLike[str]) -> Path:
    """COT, COC [-] and speed [m/s] against slope [rad] for one surface (a :meth:`CotTable.curve` dict), with the
    critical and optimal climbing slopes marked; saved as a PNG at ``path``, which is returned."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def arr(key):
        return np.array([math.inf if v is None else v for v in curve[key]], dtype=float)

    s = np.array(curve["slope_rad"])
    fig = Figure(figsize=(7, 6.5), dpi=110)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    cot, coc = arr("cot"), arr("coc")
    ax1.plot(s, np.where(np.isfinite(cot), cot, np.nan), "o-", ms=3, label="COT (no regeneration)")
    ax1.plot(s, np.where(np.isfinite(arr("cot_regen")), arr("cot_regen"), np.nan), "--", label="COT (regeneration)")
    ax1.plot(s, np.where(np.isfinite(coc), coc, np.nan), "s-", ms=3, label="COC, eq. (22)")
    regen = arr("cot_regen")
    finite = np.concatenate([cot[np.isfinite(cot)], coc[np.isfinite(coc)], regen[np.isfinite(regen)]])
    if finite.size:
        ax1.set_ylim(min(0.0, float(np.nanmin(finite))), float(np.nanpercentile(finite, 95)) * 1.3)
    ax2.plot(s, arr("speed_mps"), "o-", ms=3, color="tab:green")
    for ax in (ax1, ax2):
        ax.axvline(
            curve["critical_slope_rad"],
            color="red",
            lw=1,
            ls=":",
            label=f"critical slope {curve['critical_slope_rad']:.3f} rad",
        )
        if curve.get("optimal_climb_slope_rad") is not None:
            ax.axvline(
                curve["optimal_climb_slope_rad"],
                color="purple",
                lw=1,
                ls="-.",
                label=f"optimal climb {curve['optimal_climb_slope_rad']:.3f} rad",
            )
        ax.grid(alpha=0.3)
    ax1.set_ylabel("cost [-]")
    ax1.legend(fontsize=8)
    ax2.set_ylabel("speed [m/s]")
    ax2.set_xlabel("slope lambda [rad] (+ uphill)")
    ax2.legend(fontsize=8)
    ax1.set_title(f"hexcot COT table: mu = {curve['mu']:g}, k_s = {curve['k_s_n_per_m']:g} N/m")
    return save_figure(fig, path)
