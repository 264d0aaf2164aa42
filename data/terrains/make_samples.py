"""Write the sample terrains of data/terrains/ (deterministic; see data/README.md for their provenance).

Run from the repository root:

    .venv/bin/python data/terrains/make_samples.py

* ``jacksboro.tif``: matplotlib's sample DEM ``jacksboro_fault_dem.npz`` (3 arc-second grid, heights in m) as an
  int16 GeoTIFF in geographic EPSG:4326, so that loading it exercises the reprojection to metres.
* ``cone_hill.npz``: a steep cone at robot scale, 121 x 121 cells of 0.05 m, 1.5 m high, radius 2.5 m: its
  flanks (0.588 rad) are steeper than atan(0.5), so on the default surface the robot cannot stand on them.
* ``switchback_hill.npz``: the same cone 0.9 m high: flanks of 0.381 rad, below the critical slope (0.41 rad)
  but close to it, so that the least-energy way up winds across them.
* ``rubble.npz``: a 128 x 128 rubble field of 0.02 m cells: seeded boulders on a gentle tilt, a few NaN holes,
  and a surface class map with an (assumed-values) legend.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent

RUBBLE_LEGEND = {
    0: {"mu": 0.6, "k_s": 1.0e4, "name": "concrete-like (assumed values)"},
    1: {"mu": 0.45, "k_s": 2.0e3, "name": "gravel (assumed values)"},
    2: {"mu": 0.4, "k_s": 3.0e2, "name": "sand (assumed values)"},
}


def make_jacksboro(path: Path) -> None:
    """matplotlib's Jacksboro fault DEM as a geographic (EPSG:4326) GeoTIFF.

    The .npz holds ``elevation`` (344 x 403 int16, metres) and the grid's outer edges in degrees. Row 0 is the
    NORTH edge: its key ``ymin`` (36.733) is larger than ``ymax`` (36.446), matplotlib's examples draw it with
    ``imshow``'s default origin='upper', and only that orientation gives the region's known structure (the
    Jacksboro fault trending NW-SE, Pine Mountain running NE from it). The edges are edges, not centres:
    (xmax - xmin) / dx = 403 and |ymax - ymin| / dy = 344 exactly.
    """
    import rasterio
    from affine import Affine
    from matplotlib import cbook

    sample: Any = cbook.get_sample_data("jacksboro_fault_dem.npz")  # an NpzFile for .npz (typed as IO or array)
    with sample as dem:
        elevation = np.asarray(dem["elevation"])
        west, east = float(dem["xmin"]), float(dem["xmax"])
        north, south = max(float(dem["ymin"]), float(dem["ymax"])), min(float(dem["ymin"]), float(dem["ymax"]))
        dx, dy = float(dem["dx"]), float(dem["dy"])
    nrows, ncols = elevation.shape
    if not (
        math.isclose((east - west) / dx, ncols, rel_tol=1e-9)
        and math.isclose((north - south) / dy, nrows, rel_tol=1e-9)
    ):
        raise SystemExit(f"jacksboro: the extent does not match the grid {elevation.shape}; inspect the file")
    profile = dict(
        driver="GTiff",
        width=ncols,
        height=nrows,
        count=1,
        dtype="int16",
        crs="EPSG:4326",
        transform=Affine(dx, 0.0, west, 0.0, -dy, north),
        nodata=-32768,
        compress="deflate",
        predictor=2,
    )
    tmp = path.with_name(f".{path.name}.tmp.tif")
    with rasterio.open(tmp, "w", **profile) as ds:
        ds.write(elevation.astype(np.int16), 1)
        ds.update_tags(
            SOURCE="matplotlib sample data jacksboro_fault_dem.npz (matplotlib.cbook.get_sample_data)",
            UNITS="metre",
        )
    tmp.replace(path)


def make_cone_hill(path: Path) -> None:
    """A cone 1.5 m high with a flat summit 0.25 m in radius, falling linearly to 0 at r = 2.5 m (flank slope
    atan(1.5 / 2.25) = 0.588 rad, steeper than atan(0.5): too steep to stand on), flat around. The summit plateau
    makes the top reachable where the flanks allow: on a pointed cone every step into the apex cell has the
    flank's full grade."""
    _save_cone(path, 1.5, "cone_hill")


def make_switchback_hill(path: Path) -> None:
    """The cone of :func:`make_cone_hill` 0.9 m high: flanks atan(0.9 / 2.25) = 0.381 rad, climbable straight
    but dearly (the critical slope is 0.41 rad), so the least-energy way up switches back across them."""
    _save_cone(path, 0.9, "switchback_hill")


def _save_cone(path: Path, height: float, name: str) -> None:
    from hexcot.planner import Terrain, save_terrain

    n, cell = 121, 0.05
    centre = (n - 1) / 2 * cell  # 3.0 m: the centre cell (60, 60) in the no-transform convention
    x = np.arange(n) * cell
    xx, yy = np.meshgrid(x, x[::-1])
    r = np.hypot(xx - centre, yy - centre)
    top, foot = 0.25, 2.5
    heights = height * np.clip((foot - np.maximum(r, top)) / (foot - top), 0.0, None)
    save_terrain(Terrain(heights, cell, name=name), path)


def make_rubble(path: Path, seed: int = 20240601) -> None:
    """Seeded boulders (smooth Gaussian bumps 1-6 cm high) on a 2-degree tilt, NaN holes, and surface classes."""
    from scipy import ndimage

    from hexcot.planner import Terrain, save_terrain

    rng = np.random.default_rng(seed)
    n, cell = 128, 0.02
    x = np.arange(n) * cell
    xx, yy = np.meshgrid(x, x[::-1])
    heights = math.tan(math.radians(2.0)) * (0.6 * xx + 0.8 * yy)  # gentle tilt rising to the north-east
    for _ in range(60):
        cx, cy = rng.uniform(0.0, n * cell, size=2)
        h = rng.uniform(0.01, 0.06)
        sigma = rng.uniform(0.8, 1.6) * h + 0.02  # bigger boulders are wider; flanks stay below ~0.5 rad
        heights += h * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * sigma**2))
    for _ in range(4):  # small impassable holes of 2 x 2 to 3 x 3 cells
        r0, c0 = rng.integers(8, n - 11, size=2)
        size = int(rng.integers(2, 4))
        heights[r0 : r0 + size, c0 : c0 + size] = np.nan
    field = ndimage.gaussian_filter(rng.standard_normal((n, n)), sigma=12.0, mode="wrap")
    lo, hi = np.quantile(field, [0.4, 0.75])
    classes = np.where(field < lo, 0, np.where(field < hi, 1, 2)).astype(np.int8)
    save_terrain(Terrain(heights, cell, classes=classes, legend=RUBBLE_LEGEND, name="rubble"), path)


def main(argv: list[str] | None = None) -> int:
    out = Path(argv[0]) if argv else HERE
    out.mkdir(parents=True, exist_ok=True)
    make_jacksboro(out / "jacksboro.tif")
    make_cone_hill(out / "cone_hill.npz")
    make_switchback_hill(out / "switchback_hill.npz")
    make_rubble(out / "rubble.npz")
    from hexcot.planner import load_terrain

    for name in ("jacksboro.tif", "cone_hill.npz", "switchback_hill.npz", "rubble.npz"):
        t = load_terrain(out / name)
        info = t.info()
        print(
            f"{name}: {(out / name).stat().st_size} bytes, shape {info['shape']}, cell {info['cell_size_m']} m, "
            f"crs {info['crs']}, heights {info['height_range_m']} m, passable {info['passable_fraction']:.4f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
