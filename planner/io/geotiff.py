"""GeoTIFF (.tif, .tiff) through rasterio: band 1 with its nodata, transform and CRS; geographic CRSs are
reprojected to UTM. Also the .tif writer (heights only)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, check_size, check_z_scale, reading, scaled, start, write_atomically

__all__ = ["load_geotiff", "save_geotiff"]


def _utm_crs(lon: float, lat: float):
    """The WGS 84 UTM zone CRS for a point, or UPS beyond 84 N / 80 S (where UTM is not defined)."""
    from rasterio.crs import CRS

    if lat > 84.0:
        return CRS.from_epsg(32661)
    if lat < -80.0:
        return CRS.from_epsg(32761)
    zone = min(max(int(math.floor((lon + 180.0) / 6.0)) + 1, 1), 60)
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


def load_geotiff(
    path: PathLike,
    *,
    z_scale: float = 1.0,
    cell_size: float | tuple[float, float] | None = None,
    name: str | None = None,
    max_cells: int = MAX_CELLS,
) -> Terrain:
    """Load band 1 of a GeoTIFF with its nodata, transform and CRS.

    A GEOGRAPHIC CRS (degrees, e.g. EPSG:4326) is never taken as metres: the grid is reprojected explicitly to the
    WGS 84 UTM zone of the raster's centre (UPS near the poles) with ``rasterio.warp.calculate_default_transform``
    and ``reproject`` (bilinear, square cells, nodata kept as NaN), and the terrain records the new CRS. Projected
    CRSs must be in metres. A file with a transform but no CRS is taken to be in metres. A TIFF without any
    georeferencing needs ``cell_size`` and then follows the no-transform convention.

    Parameters
    ----------
    path : The .tif/.tiff file.
    z_scale : Multiplies the heights (e.g. 0.3048 for a DEM in feet); finite and > 0. [m per file unit]
    cell_size : Only for un-georeferenced TIFFs: one number or (dx, dy). [m]
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger grids (checked on the header, and on the reprojected size) before reading. [cells]

    Returns
    -------
    Terrain
        Heights [m] (no-data cells NaN or ``nodata``), with the file's (or the reprojection's) transform and CRS.

    Raises
    ------
    TerrainError
        For a missing, unreadable or unsupported file (rotated, complex-valued, too large, ...), or bad options;
        the message starts with the file's path.
    """
    import rasterio
    from rasterio.enums import MaskFlags, Resampling
    from rasterio.errors import NotGeoreferencedWarning
    from rasterio.warp import calculate_default_transform, reproject

    path, max_cells = start(path, max_cells)
    z_scale = check_z_scale(z_scale)
    name = path.stem if name is None else name
    with warnings.catch_warnings(), reading(path):
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            if ds.count < 1:
                raise TerrainError(f"{path}: the file has no raster band")
            check_size(path, ds.height, ds.width, max_cells)
            band_dtype = ds.dtypes[0]
            try:
                kind = np.dtype(band_dtype).kind
            except TypeError:  # GDAL-only types: complex integers ('complex_int16')
                kind = "c"
            if kind not in "iuf":  # a complex band would silently lose its imaginary part in the cast
                raise TerrainError(f"{path}: band 1 must be real-valued heights: dtype {band_dtype}")
            src_crs = ds.crs
            src_transform = ds.transform
            nodata = ds.nodata
            heights = ds.read(1, out_dtype="float64")
            if nodata is None and MaskFlags.all_valid not in ds.mask_flag_enums[0]:
                heights[ds.read_masks(1) == 0] = np.nan
        georeferenced = src_crs is not None or not src_transform.is_identity
        if not georeferenced:
            if cell_size is None:
                raise TerrainError(
                    f"{path}: the TIFF has no georeferencing (no transform, no CRS); pass 'cell_size' [m]"
                )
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
        crs_out = None
        if src_crs is not None and src_crs.is_geographic:
            if nodata is not None and not math.isnan(nodata):
                heights[heights == nodata] = np.nan
            nodata = None
            nrows, ncols = heights.shape
            west, north = src_transform.c, src_transform.f
            east, south = west + ncols * src_transform.a, north + nrows * src_transform.e
            dst_crs = _utm_crs(0.5 * (west + east), 0.5 * (north + south))
            with warnings.catch_warnings():
                # rasterio's own from_bounds still uses Affine's deprecated '*' (affine 3): not ours to fix.
                warnings.simplefilter("ignore", PendingDeprecationWarning)
                dst_transform, width, height = calculate_default_transform(
                    src_crs, dst_crs, ncols, nrows, left=west, bottom=south, right=east, top=north
                )
            check_size(path, height, width, max_cells)
            warped = np.full((height, width), np.nan)
            reproject(
                source=heights,
                destination=warped,
                src_transform=src_transform,
                src_crs=src_crs,
                src_nodata=np.nan,
                dst_transform=dst_transform,
                dst_crs=dst_crs,
                dst_nodata=np.nan,
                resampling=Resampling.bilinear,
            )
            heights, src_transform, crs_out = warped, dst_transform, dst_crs.to_string()
        elif src_crs is not None:
            crs_out = src_crs  # Terrain checks it is metric and normalises it to a string
        t = tuple(src_transform)[:6]
        return Terrain(
            scaled(heights, nodata, z_scale),
            (t[0], -t[4]),
            transform=t,
            crs=crs_out,
            nodata=nodata,
            name=name,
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
