"""GeoTIFF (.tif, .tiff) through rasterio: one band of heights with its nodata, transform and CRS; geographic CRSs
are reprojected to UTM; optionally an aligned class raster with its legend. Also the .tif writer (heights only)."""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, check_size, check_z_scale, reading, scaled, start, write_atomically
from ._georef import DEFAULT_RESAMPLING, Grid, check_resampling, finish

__all__ = ["load_geotiff", "save_geotiff"]


def load_geotiff(
    path: PathLike,
    *,
    z_scale: float = 1.0,
    cell_size: float | tuple[float, float] | None = None,
    band: int | None = None,
    resampling: str = DEFAULT_RESAMPLING,
    classes: PathLike | None = None,
    legend: PathLike | Mapping | None = None,
    name: str | None = None,
    max_cells: int = MAX_CELLS,
) -> Terrain:
    """Load one band of heights from a GeoTIFF with its nodata, transform and CRS.

    A GEOGRAPHIC CRS (degrees, e.g. EPSG:4326) is never taken as metres: the grid is reprojected explicitly to the
    WGS 84 UTM zone of the raster's centre, its longitude normalised to -180..180 first so that a file in the
    0..360 convention gets the same zone (UPS near the poles), with ``rasterio.warp.calculate_default_transform``
    and ``reproject`` (``resampling``, square cells, nodata kept as NaN); the terrain records the new CRS and how
    it was made (:attr:`Terrain.reprojection`: the zone, the zones the file spans, the resampling). Projected
    CRSs must be in metres. A file with a transform but no CRS is taken to be in metres (GeoTIFFs carry their
    CRS; hexcot writes its own CRS-less terrains so, and reads them back unchanged). A TIFF without any
    georeferencing needs ``cell_size`` and then follows the no-transform convention.

    Parameters
    ----------
    path : The .tif/.tiff file.
    z_scale : Multiplies the heights (e.g. 0.3048 for a DEM in feet); finite and > 0. [m per file unit]
    cell_size : Only for un-georeferenced TIFFs: one number or (dx, dy). [m]
    band : The band of heights, 1..count. Required when the file has more than one band (an RGB image is not
        a DEM); a single-band file may leave it out.
    resampling : ``"nearest"``, ``"bilinear"`` (default) or ``"cubic"``, for the reprojection of a geographic
        grid (see :data:`~hexcot.planner.io.RESAMPLING`); a projected grid is used as is.
    classes : A GeoTIFF of integer surface classes aligned with this file (same shape, transform and CRS), with
        ``legend``; it becomes the terrain's class map (reprojected by nearest along with the heights). Cells
        where it has no data are impassable.
    legend : The classes' legend: a JSON file (or a mapping) ``{"<class>": {"mu": .., "k_s": .., "name": ..}}``
        covering every class on passable cells. [mu -, k_s N/m]
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger grids (checked on the header, and on the reprojected size) before reading. [cells]

    Returns
    -------
    Terrain
        Heights [m] (no-data cells NaN or ``nodata``), with the file's (or the reprojection's) transform and CRS.

    Raises
    ------
    TerrainError
        For a missing, unreadable or unsupported file (rotated, complex-valued, too large, ...), a multi-band file
        without ``band``, a misaligned class raster, or bad options; the message starts with the file's path.
    """
    import rasterio
    from rasterio.enums import MaskFlags
    from rasterio.errors import NotGeoreferencedWarning

    path, max_cells = start(path, max_cells)
    z_scale = check_z_scale(z_scale)
    resampling = check_resampling(resampling)
    if band is not None and (isinstance(band, bool) or not isinstance(band, numbers.Integral) or band < 1):
        raise TerrainError(f"{path}: 'band' must be a band number >= 1: {band!r}")
    name = path.stem if name is None else name
    with warnings.catch_warnings(), reading(path):
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            if ds.count < 1:
                raise TerrainError(f"{path}: the file has no raster band")
            if band is None and ds.count > 1:
                kinds = ", ".join(c.name for c in ds.colorinterp)
                raise TerrainError(
                    f"{path}: the file has {ds.count} bands ({kinds}); heights are one band: choose it with 'band' "
                    f"1..{ds.count} (CLI --band N, upload field 'band')"
                )
            index = 1 if band is None else int(band)
            if index > ds.count:
                raise TerrainError(f"{path}: 'band' must be in 1..{ds.count} (the file's bands): {band!r}")
            check_size(path, ds.height, ds.width, max_cells)
            band_dtype = ds.dtypes[index - 1]
            try:
                kind = np.dtype(band_dtype).kind
            except TypeError:  # GDAL-only types: complex integers ('complex_int16')
                kind = "c"
            if kind not in "iuf":  # a complex band would silently lose its imaginary part in the cast
                raise TerrainError(f"{path}: band {index} must be real-valued heights: dtype {band_dtype}")
            src_crs = ds.crs
            src_transform = ds.transform
            nodata = ds.nodatavals[index - 1]
            heights = ds.read(index, out_dtype="float64")
            if nodata is None and MaskFlags.all_valid not in ds.mask_flag_enums[index - 1]:
                heights[ds.read_masks(index) == 0] = np.nan
        georeferenced = src_crs is not None or not src_transform.is_identity
        if not georeferenced:
            if cell_size is None:
                raise TerrainError(
                    f"{path}: the TIFF has no georeferencing (no transform, no CRS); pass 'cell_size' [m]"
                )
            if classes is not None or legend is not None:
                raise TerrainError(f"{path}: 'classes' need a georeferenced DEM to be aligned with")
            # Terrain takes one number as (dx, dx): its field's annotation is the normalised pair
            heights = scaled(heights, nodata, z_scale)
            return Terrain(heights, cell_size, nodata=nodata, name=name)
        if cell_size is not None:
            raise TerrainError(f"{path}: 'cell_size' is taken from the GeoTIFF's transform; do not pass it")
        if src_transform.b != 0 or src_transform.d != 0:
            raise TerrainError(
                f"{path}: rotated or sheared transforms are not supported (b = {src_transform.b!r}, "
                f"d = {src_transform.d!r}); warp the file to a north-up grid first"
            )
        if src_transform.a <= 0 or src_transform.e >= 0:
            raise TerrainError(
                f"{path}: only north-up grids (a > 0, e < 0) are supported: a = {src_transform.a!r}, "
                f"e = {src_transform.e!r}"
            )
        grid = Grid(heights, tuple(src_transform)[:6], src_crs, nodata)
        return finish(
            path,
            grid,
            z_scale=z_scale,
            resampling=resampling,
            classes=classes,
            legend=legend,
            name=name,
            max_cells=max_cells,
        )


def save_geotiff(terrain: Terrain, path: PathLike) -> None:
    """Write a terrain's heights to a GeoTIFF, atomically.

    Band 1 is float64 [m] with the terrain's transform (the implied one when it has none), CRS and nodata (NaN
    when the terrain has NaN cells but no nodata value), deflate-compressed.

    Parameters
    ----------
    terrain : The terrain; it must have no surface layers (a GeoTIFF holds heights only: use .npz).
    path : The .tif/.tiff file to write (replaced if it exists).

    Raises
    ------
    TerrainError
        For a terrain with surface layers, or when the file cannot be written.
    """
    path = Path(path)
    if terrain.has_surface_layers:
        raise TerrainError(f"{path}: a GeoTIFF holds heights only; save terrains with surface layers as .npz")
    import rasterio
    from affine import Affine

    nodata = terrain.nodata
    if nodata is None and np.isnan(terrain.heights).any():
        nodata = float("nan")

    def write(tmp: str) -> None:
        profile = dict(
            driver="GTiff",
            width=terrain.shape[1],
            height=terrain.shape[0],
            count=1,
            dtype="float64",
            transform=Affine(*terrain.affine),
            crs=terrain.crs,
            nodata=nodata,
            compress="deflate",
            predictor=3,
        )
        with rasterio.open(tmp, "w", **profile) as ds:
            ds.write(terrain.heights, 1)

    write_atomically(path, write)
