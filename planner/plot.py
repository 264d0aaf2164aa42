"""Map figures of routes and battery ranges over a hillshaded terrain (matplotlib, Agg), saved atomically."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hexcot.costmodel.util import atomic_savefig

from .errors import PlannerError
from .reach import Range
from .route import Route
from .terrain import Terrain

__all__ = ["plot_route", "MAX_IMAGE_PX"]

MAX_IMAGE_PX = 1500
"""Terrains with more rows or columns than this are shown (hillshade, impassable cells, range outline) at a
stride that brings them under it; the figure is about 1000 px wide, so nothing visible is lost."""

_COT_CMAP = "plasma"
_RANGE_COLOUR = "#0050c8"
IMPASSABLE_RGBA = (0.42, 0.42, 0.45, 1.0)


def _terrain_cmap():
    """A hypsometric ramp (greens -> tan -> light brown -> off-white), its lightness rising nearly monotonically
    so that the hillshade, not the ramp, carries the relief (matplotlib's 'terrain' has sea blues and a dark
    brown band that reads as a ridge)."""
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list(
        "hexcot_terrain", ["#3f7f4a", "#8fb866", "#d9d08e", "#c9a27a", "#f4f0ea"], N=256
    )


def _fill_holes(heights: np.ndarray, passable: np.ndarray) -> np.ndarray:
    """Heights with each impassable cell given its nearest passable cell's height, so that holes do not shade as
    cliffs around them."""
    if passable.all():
        return heights
    from scipy.ndimage import distance_transform_edt

    idx = distance_transform_edt(~passable, return_distances=False, return_indices=True)
    return heights[idx[0], idx[1]]


def shaded_relief(terrain: Terrain, max_px: int | None = None):
    """The terrain as RGBA colours: a height ramp shaded by the true-scale relief, impassable cells grey.

    Grids larger than ``max_px`` (default :data:`MAX_IMAGE_PX`) on a side are sampled every ``stride`` cells.
    Returns (rgba (H', W', 4) floats in 0..1, stride, the colour map, (low, high) heights of the ramp [m]).
    Shared by :func:`plot_route` and the web page's hillshade image, so both look the same.
    """
    from matplotlib.colors import Normalize

    nrows, ncols = terrain.shape
    stride = max(1, math.ceil(max(nrows, ncols) / (max_px or MAX_IMAGE_PX)))
    heights = terrain.heights[::stride, ::stride]
    passable = terrain.passable[::stride, ::stride]
    lo, hi = terrain.height_range
    if hi - lo <= 0:
        lo, hi = lo - 0.5, hi + 0.5  # a level terrain: the ramp's middle colour
    cmap = _terrain_cmap()
    rgba = cmap(Normalize(lo, hi)(np.where(passable, heights, lo)))
    rgba[..., :3] = _hillshade(rgba[..., :3], _fill_holes(heights, passable), terrain.dx * stride, terrain.dy * stride)
    rgba[~passable] = IMPASSABLE_RGBA
    return rgba, stride, cmap, (lo, hi)


def _hillshade(rgb: np.ndarray, heights: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """Shade colours by the true-scale relief, lit from the north-west at 45 degrees.

    ``LightSource.shade`` stretches each image's intensities to 0..1, which tints level ground by whatever the
    steepest slope in view is; here the intensity is relative to level ground (``I / sin(altitude)``): level
    ground keeps its colour, slopes facing the light lighten it, slopes facing away darken it.
    """
    from matplotlib.colors import LightSource

    light = LightSource(azdeg=315, altdeg=45)
    lx, ly, lz = light.direction  # x east, y north, z up
    dz_drow, dz_dcol = np.gradient(heights, dy, dx)
    gx, gy = dz_dcol, -dz_drow  # row index grows southwards
    intensity = (lz - lx * gx - ly * gy) / np.sqrt(1.0 + gx**2 + gy**2)
    rel = np.clip(intensity / lz, 0.0, None)[..., None]
    darker = rgb * (1.0 - 0.7 * (1.0 - np.minimum(rel, 1.0)))
    return np.clip(darker + (1.0 - darker) * 0.6 * np.maximum(rel - 1.0, 0.0) / (1.0 / lz - 1.0), 0.0, 1.0)


def _nice_length(span: float) -> float:
    """A 1, 2 or 5 x 10^k length near a fifth of ``span``. [m]"""
    target = span / 5.0
    k = math.floor(math.log10(target))
    for m in (5, 2, 1):
        if m * 10.0**k <= target:
            return m * 10.0**k
    return 10.0**k


def _check(terrain, route, rng):
    if not isinstance(terrain, Terrain):
        raise PlannerError(f"'terrain' must be a planner.Terrain: {type(terrain).__name__}")
    if route is not None:
        if not isinstance(route, Route):
            raise PlannerError(f"'route' must be a planner.Route or None: {type(route).__name__}")
        cells = np.asarray(route.cells)
        if route.crs != terrain.crs or cells[:, 0].max() >= terrain.shape[0] or cells[:, 1].max() >= terrain.shape[1]:
            raise PlannerError(
                f"'route' was not planned on this terrain (its CRS or cells do not fit the grid {terrain.shape})"
            )
    if rng is not None:
        if not isinstance(rng, Range):
            raise PlannerError(f"'rng' must be a planner.Range or None: {type(rng).__name__}")
        if rng.reachable.shape != terrain.shape or rng.crs != terrain.crs:
            raise PlannerError(
                f"'rng' was not computed on this terrain: mask shape {rng.reachable.shape}, terrain {terrain.shape}"
            )


def _fmt(value: float, kind: str) -> str:
    """A short human label, 3 significant figures: lengths [m] ('m'), areas [m^2] ('m2'), energies [J] ('J'),
    durations [s] ('s')."""
    if not math.isfinite(value):
        return f"{value}"
    if kind == "m":
        return f"{value / 1000:.3g} km" if abs(value) >= 1000 else f"{value:.3g} m"
    if kind == "m2":
        return f"{value / 1e6:.3g} km\u00b2" if abs(value) >= 1e6 else f"{value:.3g} m\u00b2"
    if kind == "J":
        for factor, prefix in ((1e6, "M"), (1e3, "k")):
            if abs(value) >= factor:
                return f"{value / factor:.3g} {prefix}J"
        return f"{value:.3g} J"
    if abs(value) >= 3600:
        return f"{value / 3600:.3g} h"
    return f"{value / 60:.3g} min" if abs(value) >= 120 else f"{value:.3g} s"


def _default_title(terrain, route, rng) -> str:
    lines = [terrain.name or "terrain"]
    if route is not None:
        t = route.totals()
        cot = f", mean COT {t.mean_cot:.3g}" if math.isfinite(t.mean_cot) else ""
        lines.append(
            f"route: {_fmt(t.distance_m, 'm')}, {_fmt(t.energy_j, 'J')}, "
            f"{_fmt(t.duration_s, 's')}, climb {_fmt(t.climb_m, 'm')}{cot}"
        )
    if rng is not None:
        kind = "out and back" if rng.round_trip else "one way"
        far = f", farthest {_fmt(rng.farthest.distance_m, 'm')}" if rng.farthest else ""
        budget = _fmt(rng.budget, "s" if rng.objective == "time" else "J")
        lines.append(f"range ({kind}) on {budget}: {_fmt(rng.area_m2, 'm2')}{far}")
    return "\n".join(lines)


def plot_route(
    terrain: Terrain,
    route: Route | None = None,
    rng: Range | None = None,
    *,
    path,
    title: str | None = None,
    dpi: int = 110,
) -> Path:
    """Draw a route and/or a battery range over the terrain and save the figure as a PNG.

    The terrain is a hillshade (light from the north-west, true vertical scale) tinted by height, with impassable
    cells grey and hatched. The route is a line coloured by each segment's cost of transport (colour bar
    "COT [-]"), with start and goal markers (and, with a battery, where it runs out and the point of no
    return). A range adds its reachable area, tinted and outlined, its start and its farthest reachable
    cell. Axes are map coordinates [m]; a scale bar gives the length.

    Parameters
    ----------
    terrain : The :class:`planner.Terrain` the route / range was computed on.
    route : A :class:`planner.Route`, or None.
    rng : A :class:`planner.Range`, or None.
    path : Where to write the PNG (atomically: a temporary file in the same folder, then a rename); the folder
        must exist.
    title : Figure title; default the terrain's name and the route's / range's totals.
    dpi : Resolution; the figure is 8.5 x 7.5 inches.

    Returns
    -------
    Path
        ``path``.
    """
    _check(terrain, route, rng)
    # A bare Figure with its own Agg canvas: no pyplot, so no global backend switch and no shared state
    # between threads (the API may draw in a thread pool).
    import matplotlib.patheffects as pe
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize, to_rgba
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    fig = Figure(figsize=(8.5, 7.5), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()

    # ---- terrain: hillshade tinted by height, at a stride for very large grids --------------------------------
    nrows, ncols = terrain.shape
    rgb, step, cmap, (lo, hi) = shaded_relief(terrain)
    passable = terrain.passable[::step, ::step]
    xmin, ymin, xmax, ymax = terrain.bounds
    extent = (xmin, xmax, ymin, ymax)
    ax.imshow(rgb, extent=extent, origin="upper", interpolation="nearest" if step == 1 else "antialiased", zorder=0)
    legend: list = []
    shared = False  # the route and the range start on the same cell
    # cell centres of the (strided) display grid, for contours
    xs = xmin + (np.arange(0, ncols, step) + 0.5) * terrain.dx
    ys = ymax - (np.arange(0, nrows, step) + 0.5) * terrain.dy
    if not passable.all():
        ax.contourf(xs, ys, (~passable).astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"], zorder=1)
        legend.append(Patch(facecolor=IMPASSABLE_RGBA, edgecolor="0.15", hatch="////", label="impassable"))

    # ---- range: tint, outline, start and farthest cell ---------------------------------------------
    if rng is not None:
        # Pad by one empty cell so the outline closes along the terrain's edges; the 0.5 contour between two cell
        # centres falls on the shared cell edge.
        mask = np.pad(rng.reachable[::step, ::step].astype(float), 1)
        px = np.concatenate([[xs[0] - terrain.dx * step], xs, [xs[-1] + terrain.dx * step]])
        py = np.concatenate([[ys[0] + terrain.dy * step], ys, [ys[-1] - terrain.dy * step]])
        ax.contourf(px, py, mask, levels=[0.5, 1.5], colors=[_RANGE_COLOUR], alpha=0.16, zorder=2)
        ax.contour(px, py, mask, levels=[0.5], colors=[_RANGE_COLOUR], linewidths=1.8, zorder=3)
        kind = "out and back" if rng.round_trip else "one way"
        legend.append(
            Patch(
                facecolor=to_rgba(_RANGE_COLOUR, 0.16),
                edgecolor=_RANGE_COLOUR,
                lw=1.8,
                label=f"reachable ({kind}), {_fmt(rng.area_m2, 'm2')}",
            )
        )
        sx, sy = rng.start_xy
        shared = route is not None and tuple(int(v) for v in route.cells[0]) == tuple(rng.start)
        if not shared:  # else the route's start marker stands for both
            ax.plot([sx], [sy], "o", ms=9, mfc="white", mec=_RANGE_COLOUR, mew=2.2, zorder=6, clip_on=False)
            legend.append(
                Line2D([], [], ls="", marker="o", ms=8, mfc="white", mec=_RANGE_COLOUR, mew=2.2, label="range start")
            )
        if rng.farthest:
            f = rng.farthest
            ax.plot([f.x], [f.y], "X", ms=10, mfc=_RANGE_COLOUR, mec="white", mew=1.2, zorder=6, clip_on=False)
            legend.append(
                Line2D(
                    [],
                    [],
                    ls="",
                    marker="X",
                    ms=9,
                    mfc=_RANGE_COLOUR,
                    mec="white",
                    mew=1.2,
                    label=f"farthest reachable, {_fmt(f['distance_m'], 'm')}",
                )
            )

    # ---- route: a line coloured by segment COT ---------------------------------------------------------------
    if route is not None:
        xy = np.asarray(route.xy, dtype=float)
        if len(xy) >= 2:
            cot = np.asarray(route.seg_cot, dtype=float)
            finite = cot[np.isfinite(cot)]
            vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
            if vmax - vmin < 1e-9 * max(1.0, abs(vmax)):
                vmin, vmax = vmin - 0.05, vmax + 0.05
            lc = LineCollection(
                list(np.stack([xy[:-1], xy[1:]], axis=1)),
                cmap=_COT_CMAP,
                norm=Normalize(vmin, vmax),
                linewidths=2.6,
                capstyle="round",
                joinstyle="round",
                zorder=4,
                path_effects=[pe.Stroke(linewidth=4.6, foreground="black"), pe.Normal()],
            )
            lc.set_array(np.where(np.isfinite(cot), cot, np.nan))
            ax.add_collection(lc)
            cot_bar = fig.colorbar(lc, ax=ax, shrink=0.7, pad=0.02, aspect=30)
            cot_bar.set_label("COT [-]")
        ax.plot(xy[0, 0], xy[0, 1], "o", ms=11, mfc="#2ca02c", mec="black", mew=1.5, zorder=7, clip_on=False)
        ax.plot(xy[-1, 0], xy[-1, 1], "*", ms=17, mfc="#d62728", mec="black", mew=1.2, zorder=7, clip_on=False)
        legend.append(
            Line2D(
                [],
                [],
                ls="",
                marker="o",
                ms=9,
                mfc="#2ca02c",
                mec="black",
                mew=1.5,
                label="start (route and range)" if shared else "start",
            )
        )
        legend.append(Line2D([], [], ls="", marker="*", ms=13, mfc="#d62728", mec="black", mew=1.2, label="goal"))
        use = route.battery
        if use is not None:
            for index, marker, label in (
                (use.point_of_no_return, "D", "point of no return"),
                (use.runs_out_at, "s", "battery runs out"),
            ):
                if index is not None:
                    ax.plot(
                        xy[index, 0],
                        xy[index, 1],
                        marker,
                        ms=8,
                        mfc="#ffdd00",
                        mec="black",
                        mew=1.3,
                        zorder=7,
                        clip_on=False,
                    )
                    legend.append(
                        Line2D([], [], ls="", marker=marker, ms=7, mfc="#ffdd00", mec="black", mew=1.3, label=label)
                    )

    # ---- frame: map axes, scale bar, legend, title ------------------------------------------------------------
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    where = f" ({terrain.crs})" if terrain.crs else ""
    ax.set_xlabel(f"x, east [m]{where}")
    ax.set_ylabel(f"y, north [m]{where}")
    bar = _nice_length(xmax - xmin)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            bar,
            _fmt(bar, "m"),
            "lower left",
            pad=0.5,
            sep=4,
            borderpad=0.6,
            frameon=True,
            size_vertical=(ymax - ymin) / 150,
            fontproperties={"size": 9},
        )
    )
    height_bar = fig.colorbar(ScalarMappable(norm=Normalize(lo, hi), cmap=cmap), ax=ax, shrink=0.7, pad=0.03, aspect=30)
    height_bar.set_label("height [m]")
    if legend:
        ax.legend(
            handles=legend,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.09),
            ncol=min(3, len(legend)),
            fontsize=8,
            frameon=False,
        )
    ax.set_title(_default_title(terrain, route, rng) if title is None else title, fontsize=10)
    path = Path(path)
    atomic_savefig(fig, path, dpi=fig.dpi, bbox_inches="tight")
    return path


def plot_mission(terrain: Terrain, mission, *, path, title: str | None = None, dpi: int = 110) -> Path:
    """Draw a mission (:func:`planner.mission.plan_mission`) over the terrain's shaded relief and save it as a PNG:
    each leg a line in its own colour, the waypoints numbered in visiting order (dropped ones grey, crossed),
    the start a green circle and the end a red star; with a battery, the title gives what is left at the finish.
    Written atomically (a temporary file, then a rename); returns ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.5, 7.5), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    rgb, _step, cmap, (lo, hi) = shaded_relief(terrain)
    xmin, ymin, xmax, ymax = terrain.bounds
    ax.imshow(rgb, extent=(xmin, xmax, ymin, ymax), origin="upper", interpolation="antialiased", zorder=0)
    for i, leg in enumerate(mission.legs):
        xy = np.asarray(leg.xy, dtype=float)
        ax.plot(xy[:, 0], xy[:, 1], "-", lw=2.4, color=f"C{i % 10}", zorder=4, label=f"leg {i + 1}")

    def at(cell):
        return (float(v) for v in terrain.xy_of(cell.row, cell.col))

    sx, sy = at(mission.start)
    ax.plot([sx], [sy], "o", ms=12, mfc="#2ca02c", mec="black", mew=1.5, zorder=7, label="start")
    if mission.end is not None:
        ex, ey = at(mission.end)
        ax.plot([ex], [ey], "*", ms=17, mfc="#d62728", mec="black", mew=1.2, zorder=7, label="end")
    visit = {w: k + 1 for k, w in enumerate(mission.order)}
    for i, cell in enumerate(mission.waypoints):
        x, y = at(cell)
        if i in visit:
            ax.plot([x], [y], "o", ms=15, mfc="white", mec="black", mew=1.4, zorder=8)
            ax.annotate(str(visit[i]), (x, y), ha="center", va="center", fontsize=8, weight="bold", zorder=9)
        else:
            ax.plot([x], [y], "X", ms=11, mfc="0.6", mec="black", mew=1.0, zorder=8)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    where = f" ({terrain.crs})" if terrain.crs else ""
    ax.set_xlabel(f"x, east [m]{where}")
    ax.set_ylabel(f"y, north [m]{where}")
    from matplotlib.cm import ScalarMappable

    fig.colorbar(ScalarMappable(norm=Normalize(lo, hi), cmap=cmap), ax=ax, shrink=0.7, pad=0.03).set_label("height [m]")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=min(6, len(mission.legs) + 2), fontsize=8)
    if title is None:
        kind = "and back" if mission.return_to_start else ""
        title = (
            f"{terrain.name or 'terrain'}: mission of {len(mission.order)} waypoints {kind}, "
            f"{_fmt(mission.distance_m, 'm')}, {_fmt(mission.energy_j, 'J')}, {_fmt(mission.duration_s, 's')}"
        )
        left = mission.battery_left_j()
        if left:
            title += f"\nbattery left at the finish: {_fmt(left[-1], 'J')}; dropped: {len(mission.dropped)}"
    ax.set_title(title, fontsize=10)
    path = Path(path)
    atomic_savefig(fig, path, dpi=fig.dpi, bbox_inches="tight")
    return path
