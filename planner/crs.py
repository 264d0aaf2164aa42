"""Coordinate reference systems: longitudes normalised, the UTM zone of a geographic grid, and lon/lat <-> map
metres, all through rasterio (GDAL/PROJ), the same code that reprojects geographic rasters on load.

The choices (docs/planner.md, "Inputs"):

* Longitudes are normalised to [-180, 180) before anything depends on them, so a grid stored in the 0..360
  convention (common in global and Pacific data sets) gets the same UTM zone as the same grid in -180..180.
* A grid is projected to ONE UTM zone: the zone of its centre (as ``gdalwarp`` users do with ``-t_srs`` of the
  central zone). A grid spanning several zones is still one map: the cells far from the central meridian are
  slightly distorted (UTM's scale error grows to ~0.1 % at 3 deg and ~1 % at 9 deg from it); :func:`utm_zones`
  lists the zones a grid spans, and ``hexcot terrain info`` states both.
* Beyond 84 N and 80 S, where UTM is not defined, the polar stereographic UPS projections are used.
"""

from __future__ import annotations

import math
from typing import Any

from .errors import OutOfTerrainError, TerrainError

__all__ = [
    "WGS84",
    "normalise_lon",
    "utm_epsg",
    "utm_zones",
    "zone_label",
    "lonlat_to_xy",
    "lonlat_bounds",
    "check_lonlat",
]

WGS84 = "EPSG:4326"
"""Longitude / latitude on WGS 84 [deg], the CRS of lon/lat points and of GeoJSON output."""

UPS_NORTH = 32661
UPS_SOUTH = 32761


def normalise_lon(lon: float) -> float:
    """``lon`` [deg] wrapped into [-180, 180): 240 -> -120, 180 -> -180, -190 -> 170.

    >>> normalise_lon(240.0), normalise_lon(-190.0), normalise_lon(12.5)
    (-120.0, 170.0, 12.5)
    """
    return (float(lon) + 180.0) % 360.0 - 180.0


def _zone(lon: float) -> int:
    return min(int(math.floor((normalise_lon(lon) + 180.0) / 6.0)) + 1, 60)


def utm_epsg(lon: float, lat: float) -> int:
    """The EPSG code of the WGS 84 UTM zone of a point (326zz north, 327zz south; UPS beyond 84 N / 80 S).

    The longitude is normalised first (:func:`normalise_lon`), so 240 E and 120 W give the same zone.

    >>> utm_epsg(-84.3, 36.5), utm_epsg(275.7, 36.5), utm_epsg(10.0, -33.0), utm_epsg(0.0, 85.0)
    (32616, 32616, 32732, 32661)
    """
    if lat > 84.0:
        return UPS_NORTH
    if lat < -80.0:
        return UPS_SOUTH
    return (32600 if lat >= 0 else 32700) + _zone(lon)


def utm_zones(west: float, east: float) -> list[int]:
    """The UTM zone numbers (1..60) a longitude span [west, east] [deg] touches, west to east (east >= west;
    a span across the antimeridian, e.g. 178..183, gives [60, 1])."""
    if east < west:
        raise TerrainError(f"'east' must be >= 'west': {east!r} < {west!r}")
    if east - west >= 360.0:
        return list(range(1, 61))
    k_west = math.floor((west + 180.0) / 6.0)
    k_east = max(math.ceil((east + 180.0) / 6.0) - 1, k_west)  # an east edge on a zone boundary closes that zone
    return [k % 60 + 1 for k in range(k_west, k_east + 1)]


def zone_label(epsg: int) -> str:
    """'16N' for EPSG:32616, '32S' for EPSG:32732, 'UPS North' / 'UPS South' for 32661 / 32761."""
    if epsg == UPS_NORTH:
        return "UPS North"
    if epsg == UPS_SOUTH:
        return "UPS South"
    return f"{epsg % 100}{'N' if epsg < 32700 else 'S'}"


def check_lonlat(lon: Any, lat: Any, what: str = "point") -> tuple[float, float]:
    """(lon, lat) [deg] as floats, lon normalised to [-180, 180); TerrainError unless both are finite numbers
    with lon in [-180, 360] and lat in [-90, 90]."""
    from hexcot.costmodel.util import is_real

    if not (is_real(lon) and is_real(lat)) or not (math.isfinite(lon) and math.isfinite(lat)):
        raise TerrainError(f"{what} (lon, lat) must be finite numbers [deg]: ({lon!r}, {lat!r})")
    if not -180.0 <= lon <= 360.0:
        raise TerrainError(f"{what} 'lon' must be within [-180, 360] deg: {lon!r}")
    if not -90.0 <= lat <= 90.0:
        raise TerrainError(f"{what} 'lat' must be within [-90, 90] deg: {lat!r}")
    return normalise_lon(lon), float(lat)


def lonlat_to_xy(crs: str, lon: float, lat: float) -> tuple[float, float]:
    """Map coordinates (x, y) [m] in ``crs`` of a WGS 84 longitude / latitude [deg] (rasterio.warp.transform,
    the PROJ pipeline GDAL uses when it reprojects a raster).

    A point the projection cannot take (e.g. 84 deg from a UTM zone's central meridian) raises
    OutOfTerrainError: it is certainly on no terrain of that CRS.
    """
    from rasterio.warp import transform

    try:  # GDAL's errors as rasterio raises them; not re-exported by rasterio.errors (1.4)
        from rasterio._err import CPLE_BaseError
    except ImportError:  # pragma: no cover - another rasterio layout: any failure of the transform
        CPLE_BaseError = Exception

    lon, lat = check_lonlat(lon, lat)
    try:
        (x,), (y,) = transform(WGS84, crs, [lon], [lat])
    except CPLE_BaseError as exc:
        x = y = math.inf
        detail = f" ({exc})"
    else:
        detail = ""
    if not (math.isfinite(x) and math.isfinite(y)):
        raise OutOfTerrainError(
            f"point (lon, lat) = ({lon!r}, {lat!r}) deg cannot be projected to {crs}{detail}: it lies far outside "
            "the terrain"
        )
    return float(x), float(y)


def lonlat_bounds(crs: str, bounds: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(west, south, east, north) [deg], WGS 84, of the map rectangle ``bounds`` = (xmin, ymin, xmax, ymax) [m] in
    ``crs``: the lon/lat box around it (its edges sampled, rasterio.warp.transform_bounds). A UTM rectangle is
    slightly turned against the meridians, so the box holds a sliver of points off the terrain; across the
    antimeridian west > east."""
    from rasterio.warp import transform_bounds

    west, south, east, north = transform_bounds(crs, WGS84, *bounds, densify_pts=21)
    return float(west), float(south), float(east), float(north)
