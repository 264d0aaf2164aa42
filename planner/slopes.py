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
    z = np.asarray(terrain.heights, dtype=float)
    ok = terrain.passable
    padded = np.pad(np.where(ok, z, np.nan), 1, constant_values=np.nan)
    h, w = z.shape

    def at(dr: int, dc: int) -> np.ndarray:
        return padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]

    def derivative(along_rows: bool, spacing: float) -> np.ndarray:
        # Horn's derivative is the 1-2-1 weighted mean of three central differences (the rows above, at and
        # below the cell for d/dx; the columns for d/dy). A difference whose far side is missing becomes
        # one-sided; one with neither side, or no middle, drops out and the other weights take its share.
        num = np.zeros((h, w))
        den = np.zeros((h, w))
        for offset, weight in ((-1, 1.0), (0, 2.0), (1, 1.0)):
            if along_rows:  # d/dx: left and right within the row `offset`
                lo, mid, hi = at(offset, -1), at(offset, 0), at(offset, 1)
            else:  # d/dy: south and north within the column `offset` (row 0 is north)
                lo, mid, hi = at(1, offset), at(0, offset), at(-1, offset)
            central = (hi - lo) / (2.0 * spacing)
            diff = np.where(
                np.isfinite(central),
                central,
                np.where(np.isfinite(hi - mid), (hi - mid) / spacing, (mid - lo) / spacing),
            )
            use = np.isfinite(diff)
            num += np.where(use, weight * diff, 0.0)
            den += np.where(use, weight, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)  # isolated along this axis: level
        out[~ok] = np.nan
        return out

    return derivative(True, terrain.dx), derivative(False, terrain.dy)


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
