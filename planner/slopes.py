"""The ground as a surface: each cell's gradient, inclination and uphill direction from the heightmap.

Horn's stencil, as GDAL's ``gdaldem slope`` uses by default: with the 3 x 3 neighbourhood

    a b c
    d e f        (row 0 is the north edge; x east, y north)
    g h i

dz/dx = ((c + 2f + i) - (a + 2d + g)) / (8 dx) and dz/dy = ((a + 2b + c) - (g + 2h + i)) / (8 dy). Horn's derivative is
the 1-2-1 weighted mean of three central differences. Nodata-aware: where one side of a difference is impassable
(NaN or nodata) or outside the grid, that difference becomes one-sided; where it has no usable pair it drops out
and the others take its weight. So an edge or a hole neither invents a cliff nor flattens the ground: a plane's
gradient comes out exact on every passable cell (GDAL's ``-compute_edges`` fills a missing neighbour with the
centre's height instead, which flattens border cells). An impassable cell has no gradient (NaN).

References
----------
Horn, B. K. P., "Hill shading and the reflectance map", Proceedings of the IEEE, 69(1), 1981, pp. 14-47.
GDAL, ``gdaldem slope`` (Horn's formula, the default ``-alg``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .terrain import Terrain


def horn_gradient(terrain: Terrain) -> tuple[np.ndarray, np.ndarray]:
    """The height gradient of every cell, (dz/dx, dz/dy): x east, y north [m/m]; NaN on impassable cells."""
    g = gradient_rows(terrain, np.nan).reshape(*terrain.shape, 2)
    return g[..., 0], g[..., 1]


def gradient_rows(terrain: Terrain, fill: float = np.nan) -> np.ndarray:
    """Horn's gradient as (H*W, 2) rows (dz/dx, dz/dy) [m/m] in cell order (row * W + col), ``fill`` on
    impassable cells: the layout the search reads (:func:`hexcot.planner.graph.cell_gradients`)."""
    from . import _compiled  # the compiled loop; one pass over the grid

    z = np.ascontiguousarray(terrain.heights, dtype=float)
    ok = np.ascontiguousarray(terrain.passable)
    out = np.empty((z.size, 2))
    return _compiled.search().horn(z, ok, float(terrain.dx), float(terrain.dy), out, float(fill))


def inclination(terrain: Terrain) -> np.ndarray:
    """Each cell's inclination, atan(|grad z|) [rad] (the plane's steepest slope, >= 0); NaN where impassable."""
    dzdx, dzdy = horn_gradient(terrain)
    return np.arctan(np.hypot(dzdx, dzdy))


@dataclass(frozen=True)
class SlopeSummary:
    """How steep a terrain is: the median and largest cell inclination [rad] of its passable cells, and the share
    of them whose inclination exceeds atan(mu) of their own surface: the static sliding limit, where the feet
    cannot hold the robot on any course (docs/model.md, item 18)."""

    median_rad: float
    max_rad: float
    too_steep_to_stand_fraction: float

    def to_dict(self) -> dict:
        """The summary as JSON."""
        return {
            "incline_median_rad": self.median_rad,
            "incline_max_rad": self.max_rad,
            "too_steep_to_stand_fraction": self.too_steep_to_stand_fraction,
        }


def slope_summary(terrain: Terrain, mu) -> SlopeSummary:
    """:class:`SlopeSummary` with friction ``mu`` per cell (an array of the terrain's shape) or everywhere."""
    inc = inclination(terrain)
    ok = np.isfinite(inc)
    if not ok.any():
        return SlopeSummary(float("nan"), float("nan"), 0.0)
    limit = np.arctan(np.broadcast_to(np.asarray(mu, dtype=float), inc.shape))
    steep = inc[ok] > limit[ok]
    return SlopeSummary(float(np.median(inc[ok])), float(inc[ok].max()), float(np.mean(steep)))
