"""What the georeferenced loaders (GeoTIFF, ESRI ASCII) share once a file is read: the check that a grid without a
CRS is not in degrees, an aligned class raster with its legend, and the reprojection of geographic grids to UTM
with a chosen resampling (docs/planner.md, "Inputs")."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..crs import normalise_lon, utm_epsg, utm_zones, zone_label
from ..errors import TerrainError
from ..terrain import Terrain, _legend_mapping
from ._common import PathLike, about, check_size, reading, scaled

__all__ = ["RESAMPLING", "DEFAULT_RESAMPLING", "Grid", "check_resampling", "load_legend", "read_legend_json", "finish"]

RESAMPLING = ("nearest", "bilinear", "cubic")
"""How a geographic grid's heights are resampled onto its UTM grid: ``nearest`` keeps every value a sample of the
file (peaks and pits exactly, at the price of steps of up to half a cell in position), ``bilinear`` (the default:
GDAL's usual choice for continuous fields, no overshoot, lowers sharp peaks), ``cubic`` (smoother slopes, may
overshoot at sharp breaks). Class rasters are always resampled by nearest (a class is not a number to average)."""
DEFAULT_RESAMPLING = "bilinear"

DEGREE_GRADE_LIMIT = 100.0
"""A grid without a CRS whose cells look like degrees (<= 1 unit, bounds within lon/lat ranges) and whose
neighbour-to-neighbour |grade| read as metres exceeds this (89.4 deg) on more than a tenth of the pairs (the 90th
percentile) is refused: no terrain is that steep, a DEM in degrees read as metres is (3 arc-second cells are
0.00083 "m", so a 1 m step between neighbours is a grade of 1200). The percentile rather than the median, so that a
DEM of integer heights with flat stretches (many zero steps) is still caught."""

LEGEND_MAX_BYTES = 1 << 20
"""The largest legend file read [bytes]."""


@dataclass(frozen=True)
class Grid:
    """A file's raster as read: heights in file units, NaN or ``nodata`` where missing, the north-up pixel-corner
    transform ``(a, b, c, d, e, f)`` and the CRS (a rasterio CRS, or None)."""

    heights: np.ndarray
    transform: tuple[float, ...]
    crs: Any
    nodata: float | None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(west, south, east, north) of the outer cell edges, in the file's units."""
        a, _, c, _, e, f = self.transform
        nrows, ncols = self.heights.shape
        return c, f + nrows * e, c + ncols * a, f


def check_resampling(resampling: object) -> str:
    """``resampling`` if it is one of :data:`RESAMPLING`, else TerrainError listing them."""
    if not isinstance(resampling, str) or resampling not in RESAMPLING:
        raise TerrainError(f"'resampling' must be one of {', '.join(RESAMPLING)}: {resampling!r}")
    return resampling


def load_legend(source: PathLike | Mapping) -> Mapping[int, Mapping[str, Any]]:
    """A surface-class legend: a mapping, or a JSON file ``{"<class>": {"mu": .., "k_s": .., "name": ..}}``
    (mu [-], k_s [N/m], name optional), the format of an .npz terrain's ``legend_json``; validated (every mu and
    k_s a valid :class:`~hexcot.costmodel.params.Surface`). TerrainError naming the file otherwise."""
    if isinstance(source, Mapping):
        return _legend_mapping(source)
    return _legend_mapping(read_legend_json(source))


def read_legend_json(source: PathLike) -> Any:
    """A legend file's JSON as read (at most :data:`LEGEND_MAX_BYTES`), not yet validated: :func:`load_legend`
    validates it; :func:`hexcot.planner.uncertainty.split_legend` first takes out distributions of mu and k_s.
    TerrainError naming the file for an unreadable, oversized or non-JSON file."""
    path = Path(source)
    with reading(path):
        if path.stat().st_size > LEGEND_MAX_BYTES:
            raise TerrainError(f"{path}: a legend file must be at most {LEGEND_MAX_BYTES} bytes")
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise TerrainError(
                f"{path}: the legend must be a JSON object {{class: {{mu, k_s, name}}}}: {exc}"
            ) from None


def _looks_like_degrees(grid: Grid) -> bool:
    a, e = grid.transform[0], -grid.transform[4]
    west, south, east, north = grid.bounds
    return a <= 1.0 and e <= 1.0 and -180.0 <= west and east <= 360.0 and -90.0 <= south and north <= 90.0


def grade_percentile(heights: np.ndarray, dx: float, dy: float, q: float, max_samples: int = 1 << 20) -> float:
    """The ``q``-th percentile of |height difference| / cell size between neighbouring valid cells (along rows and
    columns), on at most ~``max_samples`` pairs (every k-th row); NaN when no pair is valid. [m/m for metres]"""
    step = max(1, int(heights.size // max_samples))
    rows, below = heights[::step], heights[1::step]  # rows i and i + 1, every k-th i
    n = min(len(rows), len(below))
    with np.errstate(over="ignore", invalid="ignore"):  # a fuzzed file's huge heights: inf, dropped below
        grades = [np.abs(np.diff(rows, axis=1)).ravel() / dx, np.abs(rows[:n] - below[:n]).ravel() / dy]
    values = np.concatenate(grades)
    values = values[np.isfinite(values)]
    return float(np.percentile(values, q)) if values.size else math.nan


def check_not_degrees(path: Path, grid: Grid, advice: str) -> None:
    """Refuse a grid without a CRS that is evidently in degrees (:data:`DEGREE_GRADE_LIMIT`)."""
    if grid.crs is not None or not _looks_like_degrees(grid):
        return
    heights = grid.heights
    if grid.nodata is not None and not math.isnan(grid.nodata):
        heights = np.where(heights == grid.nodata, np.nan, heights)
    dx, dy = grid.transform[0], -grid.transform[4]
    grade = grade_percentile(heights, dx, dy, 90.0)
    if grade > DEGREE_GRADE_LIMIT:
        west, south, _, _ = grid.bounds
        raise TerrainError(
            f"{path}: the grid has no CRS, and its cells ({dx:.6g} x {dy:.6g}) and lower-left corner ({west:.6g}, "
            f"{south:.6g}) look like degrees: read as metres, a tenth of its neighbour-to-neighbour grades would "
            f"exceed {grade:.3g} ({math.degrees(math.atan(grade)):.3f} deg); give its CRS: {advice}"
        )


def _read_classes(path: Path, grid: Grid, dem: Path, max_cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The class raster ``path`` (a GeoTIFF of integer classes, one band), checked to be aligned with the DEM's
    grid: (classes as float64 with NaN where it has no data, mask of its no-data cells)."""
    import rasterio
    from rasterio.enums import MaskFlags
    from rasterio.errors import NotGeoreferencedWarning

    with warnings.catch_warnings(), reading(path):
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            if ds.driver != "GTiff":
                raise TerrainError(f"{path}: must be a GeoTIFF (.tif) class raster, not {ds.driver}")
            if ds.count != 1:
                raise TerrainError(f"{path}: must have one band of class codes: {ds.count} bands")
            check_size(path, ds.height, ds.width, max_cells)
            try:
                kind = np.dtype(ds.dtypes[0]).kind
            except TypeError:  # GDAL-only types (complex integers)
                kind = "c"
            if kind not in "iu":
                raise TerrainError(f"{path}: must hold integer class codes: dtype {ds.dtypes[0]}")
            shape = (ds.height, ds.width)
            transform = tuple(ds.transform)[:6]
            crs = ds.crs
            raw = ds.read(1)
            missing = ds.read_masks(1) == 0 if MaskFlags.all_valid not in ds.mask_flag_enums[0] else None
            if ds.nodata is not None:
                missing = (raw == ds.nodata) if missing is None else (missing | (raw == ds.nodata))
        problems = []
        if shape != grid.heights.shape:
            problems.append(f"shape {shape} != the DEM's {grid.heights.shape}")
        tol = 1e-6 * max(abs(grid.transform[0]), abs(grid.transform[4]))  # a millionth of a cell
        if not all(math.isclose(u, v, abs_tol=tol) for u, v in zip(transform, grid.transform, strict=True)):
            problems.append(f"transform {transform} != the DEM's {grid.transform}")
        if (crs is None) != (grid.crs is None) or (crs is not None and crs != grid.crs):
            shown = crs.to_string() if crs is not None else None
            dem_crs = grid.crs.to_string() if grid.crs is not None else None
            problems.append(f"CRS {shown} != the DEM's {dem_crs}")
        if problems:
            raise TerrainError(
                f"{path}: must be aligned with the DEM {dem.name} (same shape, transform and CRS): "
                + "; ".join(problems)
                + "; resample it onto the DEM's grid first (e.g. gdalwarp -r near -te ... -tr ...)"
            )
        if missing is None:
            missing = np.zeros(shape, bool)
        classes = raw.astype(np.float64)
        classes[missing] = np.nan
        return classes, missing


def _reproject(grid: Grid, heights: np.ndarray, classes: np.ndarray | None, resampling: str, path, max_cells):
    """Heights (and classes, by nearest) of a geographic grid warped to the UTM zone of its centre."""
    from rasterio.crs import CRS
    from rasterio.enums import Resampling
    from rasterio.warp import calculate_default_transform, reproject

    west, south, east, north = grid.bounds
    epsg = utm_epsg(normalise_lon(0.5 * (west + east)), 0.5 * (north + south))
    dst_crs = CRS.from_epsg(epsg)
    nrows, ncols = heights.shape
    with warnings.catch_warnings():
        # rasterio's own from_bounds still uses Affine's deprecated '*' (affine 3): not ours to fix.
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        dst_transform, width, height = calculate_default_transform(
            grid.crs, dst_crs, ncols, nrows, left=west, bottom=south, right=east, top=north
        )
    check_size(path, height, width, max_cells)

    def warp(values: np.ndarray, how: str) -> np.ndarray:
        out = np.full((height, width), np.nan)
        reproject(
            source=values,
            destination=out,
            src_transform=grid.transform,
            src_crs=grid.crs,
            src_nodata=np.nan,
            dst_transform=dst_transform,
            dst_crs=dst_crs,
            dst_nodata=np.nan,
            resampling=getattr(Resampling, how),
        )
        return out

    warped_classes = None if classes is None else warp(classes, "nearest")
    info = {
        "from_crs": grid.crs.to_string(),
        "to_crs": dst_crs.to_string(),
        "utm_zone": zone_label(epsg),
        "zones_spanned": utm_zones(west, east) if epsg not in (32661, 32761) else [],
        "resampling": resampling,
    }
    return warp(heights, resampling), warped_classes, tuple(dst_transform)[:6], dst_crs.to_string(), info


def finish(
    path: Path,
    grid: Grid,
    *,
    z_scale: float = 1.0,
    resampling: str = DEFAULT_RESAMPLING,
    classes: PathLike | None = None,
    legend: PathLike | Mapping | None = None,
    name: str | None,
    max_cells: int,
) -> Terrain:
    """The terrain of a georeferenced grid: with the class raster
    ``classes`` (aligned with the grid) and its ``legend``; reprojected to UTM (heights by ``resampling``, classes
    by nearest) when the CRS is geographic. Class-raster cells without data are impassable."""
    resampling = check_resampling(resampling)
    if (classes is None) != (legend is None):
        missing = "legend" if legend is None else "classes"
        raise TerrainError(f"{path}: 'classes' (a class raster) and 'legend' go together: '{missing}' is missing")
    class_values = None
    legend_map = None
    if classes is not None and legend is not None:
        legend_map = load_legend(legend)
        try:
            class_values, _ = _read_classes(Path(classes), grid, path, max_cells)
        except TerrainError as exc:  # the DEM's name goes in front: "dem.tif: 'classes' cls.tif: ..."
            raise TerrainError(f"'classes' {exc}") from None
    nodata = grid.nodata
    heights = grid.heights
    transform = grid.transform
    crs_out = grid.crs
    reprojection = None
    if grid.crs is not None and grid.crs.is_geographic:
        if nodata is not None and not math.isnan(nodata):
            heights = np.where(heights == nodata, np.nan, heights)
        nodata = None
        heights, class_values, transform, crs_out, reprojection = _reproject(
            grid, heights, class_values, resampling, path, max_cells
        )
    heights = scaled(heights, nodata, z_scale)
    layers: dict[str, Any] = {}
    if class_values is not None:
        unknown = np.isnan(class_values)
        if unknown.any():
            heights = heights.copy()
            heights[unknown] = np.nan  # ground of unknown surface is not entered
        layers = {"classes": np.where(unknown, -1, class_values).astype(np.int64), "legend": legend_map}
    with about(path):
        return Terrain(
            heights,
            (transform[0], -transform[4]),
            transform=transform,
            crs=crs_out,
            nodata=nodata,
            name=name,
            reprojection=reprojection,
            **layers,
        )
