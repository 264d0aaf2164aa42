"""GeoJSON (RFC 7946) output of routes and battery ranges: :func:`route_feature`, :func:`range_features`,
:func:`write_geojson`.

Coordinates. A terrain with a CRS has its map coordinates transformed to WGS84 longitude / latitude (EPSG:4326,
in that order), as RFC 7946 requires, rounded to :data:`LONLAT_DECIMALS` places. A terrain without one has no
place on Earth: its map coordinates [m] (origin at the centre of the lower-left cell) are written as they are,
rounded to :data:`METRE_DECIMALS` places, and the object gets a top-level ``"crs_note"`` member saying so
(RFC 7946 section 4 allows such an agreement; generic GeoJSON viewers will misplace it). Non-finite numbers
become ``null``.

Heights. Positions are two-dimensional: RFC 7946 (section 4) defines a third coordinate as height above the WGS 84
ellipsoid, and a DEM's heights are above its own vertical datum (usually a geoid: orthometric heights, tens of
metres off the ellipsoid), which hexcot does not know (GDAL would label a 3-D file EPSG:4979 and place it wrong).
The terrain's heights [m] are carried as properties instead: ``height_m`` (a list, one per vertex, for a route;
one number for a point), with ``height_reference`` :data:`HEIGHT_REFERENCE`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from hexcot.costmodel.util import atomic_write, jsonable

from .errors import PlannerError
from .reach import Range
from .route import Route
from .terrain import Terrain

__all__ = [
    "LONLAT_DECIMALS",
    "METRE_DECIMALS",
    "CRS_NOTE",
    "HEIGHT_REFERENCE",
    "route_feature",
    "range_features",
    "mask_polygons",
    "write_geojson",
]

LONLAT_DECIMALS = 8
"""Decimal places of longitude / latitude [deg]: 1e-8 deg is at most 1.1 mm on the ground, so the rounding moves
a point by under 1 mm (7 places would be up to 6 mm, a sizeable part of a 2-5 cm robot-scale cell)."""

METRE_DECIMALS = 4
"""Decimal places of map coordinates and heights [m] (0.1 mm)."""

CRS_NOTE = "map coordinates in metres, origin at the lower-left cell centre; no CRS (not RFC 7946 lon/lat)"
"""The ``"crs_note"`` member added to output from a terrain without a CRS."""

HEIGHT_REFERENCE = "the terrain's heights [m] above its own vertical datum (not the WGS 84 ellipsoid of RFC 7946)"
"""The ``"height_reference"`` property next to ``height_m``."""

_WGS84 = "EPSG:4326"


# --------------------------------------------------------------------------------------------------------------
# Helpers


def _rounded(values: np.ndarray, decimals: int) -> list:
    # Python's round() is correctly rounded, so the JSON text is short (np.round can leave ...0000001 tails).
    return [round(v, decimals) if math.isfinite(v) else None for v in np.asarray(values, dtype=float).tolist()]


class _Coords:
    """Turns map coordinates of one terrain into output positions (lon/lat, or rounded metres)."""

    def __init__(self, terrain: Terrain):
        self.crs = terrain.crs

    @property
    def lonlat(self) -> bool:
        return self.crs is not None

    def xy(self, x, y) -> tuple[list, list]:
        """Output (first, second) coordinate lists for map coordinates ``x``, ``y`` [m] (1-D arrays)."""
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
        if not self.lonlat:
            return _rounded(x, METRE_DECIMALS), _rounded(y, METRE_DECIMALS)
        if x.size == 0:
            return [], []
        from rasterio.warp import transform

        lon, lat = transform(self.crs, _WGS84, x.tolist(), y.tolist())
        return _rounded(lon, LONLAT_DECIMALS), _rounded(lat, LONLAT_DECIMALS)

    def positions(self, x, y) -> list:
        """[first, second] positions (two-dimensional: heights go in the properties, see the module docstring)."""
        u, v = self.xy(x, y)
        return [[a, b] for a, b in zip(u, v, strict=True)]

    def lonlat_of(self, x: float, y: float) -> dict:
        """``{"lon": .., "lat": ..}`` of one map point when converting, else ``{}``."""
        if not self.lonlat:
            return {}
        (lon,), (lat,) = self.xy([x], [y])
        return {"lon": lon, "lat": lat}

    def finish(self, obj: dict) -> dict:
        """Clean the features' properties (the coordinates are clean already: rounded floats or None) and add
        the ``"crs_note"`` without a CRS."""
        for feature in obj["features"] if obj["type"] == "FeatureCollection" else [obj]:
            feature["properties"] = jsonable(feature["properties"])
        if not self.lonlat:
            obj["crs_note"] = CRS_NOTE
        return obj


def _check_terrain(terrain) -> Terrain:
    if not isinstance(terrain, Terrain):
        raise PlannerError(f"'terrain' must be a planner.Terrain: {type(terrain).__name__}")
    return terrain


def _check_crs(what: str, crs, terrain: Terrain) -> None:
    if crs != terrain.crs:
        raise PlannerError(
            f"the {what}'s crs {crs!r} is not the terrain's {terrain.crs!r}: pass the terrain it was computed on"
        )


# --------------------------------------------------------------------------------------------------------------
# Routes


def route_feature(route: Route, terrain: Terrain, *, profile: bool = False) -> dict:
    """A GeoJSON Feature of a route: a LineString with one position per route vertex, ``[lon, lat]`` (or map
    ``[x, y]``), the heights in the ``height_m`` property.

    Parameters
    ----------
    route : A :class:`planner.Route` from :func:`planner.plan_route` on ``terrain``.
    terrain : The terrain it was planned on (it gives the CRS of the route's map coordinates).
    profile : Also put the per-vertex and per-segment arrays (``route.to_dict()["profile"]``: heights,
        cumulative energy, segment COT, ...) in the properties.

    Returns
    -------
    dict
        ``{"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[lon, lat], ...]},
        "properties": {...}}``: positions in lon/lat [deg] when the terrain has a CRS, else in map coordinates [m]
        with the top-level ``"crs_note"``. A one-vertex route (start == goal) is a Point. The properties are
        ``route.to_dict(profile=False)``: the totals (``energy_j``, ``distance_m``, ``duration_s``, ``mean_cot``,
        ...), ``objective``, ``connectivity``, ``vertices``, ``battery`` (None without one; its ``runs_out_at`` and
        ``point_of_no_return`` get ``lon``/``lat`` too), plus ``source_crs``, ``height_m`` (the terrain's height
        at each vertex, rounded to 0.1 mm) and ``height_reference``. NaN and inf become null.
    """
    terrain = _check_terrain(terrain)
    if not isinstance(route, Route):
        raise PlannerError(f"'route' must be a planner.Route: {type(route).__name__}")
    _check_crs("route", route.crs, terrain)
    cells = np.asarray(route.cells)
    nrows, ncols = terrain.shape
    if cells.size and (cells[:, 0].max() >= nrows or cells[:, 1].max() >= ncols):
        raise PlannerError(f"the route leaves the terrain's grid {terrain.shape}: pass the terrain it was planned on")
    coords = _Coords(terrain)
    positions = coords.positions(route.xy[:, 0], route.xy[:, 1])
    if len(positions) == 1:
        geometry = {"type": "Point", "coordinates": positions[0]}
    else:
        geometry = {"type": "LineString", "coordinates": positions}
    props = route.to_dict(profile=profile)
    props["source_crs"] = terrain.crs
    props["height_m"] = _rounded(route.z, METRE_DECIMALS)
    props["height_reference"] = HEIGHT_REFERENCE
    battery = props.get("battery")
    if battery and coords.lonlat:
        for key in ("runs_out_at", "point_of_no_return"):
            if battery.get(key):
                battery[key].update(coords.lonlat_of(battery[key]["x"], battery[key]["y"]))
    return coords.finish({"type": "Feature", "geometry": geometry, "properties": props})


# --------------------------------------------------------------------------------------------------------------
# Ranges


def _signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a closed ring (first point repeated last); > 0 counter-clockwise (x east, y north)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def mask_polygons(mask, terrain: Terrain) -> list[list[np.ndarray]]:
    """The outline of the True cells of ``mask`` as polygons in map coordinates [m].

    Cells are joined through their edges (4-connectivity), so cells touching only at a corner make separate
    polygons, which may share that corner. Each polygon is a list of closed rings, ``(n, 2)`` arrays of (x, y)
    with the first point repeated last: the exterior first, counter-clockwise, then the holes, clockwise
    (RFC 7946's right-hand rule). The polygons' areas add up to ``mask.sum() * dx * dy``.

    Parameters
    ----------
    mask : Boolean array of the terrain's shape (e.g. ``Range.reachable``).
    terrain : Gives the transform (:attr:`Terrain.affine`, pixel corners to map coordinates).
    """
    terrain = _check_terrain(terrain)
    mask = np.asarray(mask)
    if mask.dtype != bool:
        raise PlannerError(f"'mask' must be a boolean array: dtype {mask.dtype}")
    if mask.shape != terrain.shape:
        raise PlannerError(f"'mask' must have the terrain's shape {terrain.shape}: {mask.shape}")
    if not mask.any():
        return []
    from affine import Affine
    from rasterio.features import shapes

    polygons = []
    for geom, _ in shapes(mask.astype(np.uint8), mask=mask, connectivity=4, transform=Affine(*terrain.affine)):
        rings = []
        for i, ring in enumerate(geom["coordinates"]):
            ring = np.asarray(ring, dtype=float)
            if (_signed_area(ring) > 0) != (i == 0):
                ring = ring[::-1].copy()
            rings.append(ring)
        polygons.append(rings)
    return polygons


def _polygons_area(polygons) -> float:
    return sum(_signed_area(ring) for rings in polygons for ring in rings)


def range_features(rng: Range, terrain: Terrain) -> dict:
    """A GeoJSON FeatureCollection of a battery range: the reachable area, the start and the farthest point.

    Parameters
    ----------
    rng : A :class:`planner.Range` from :func:`planner.reachable` on ``terrain``.
    terrain : The terrain it was computed on (it gives the transform and the CRS).

    Returns
    -------
    dict
        A FeatureCollection of, in order:

        * ``role: "reachable_area"``: a Polygon (one connected piece) or MultiPolygon, outlining the reachable
          cells (:func:`mask_polygons`), with the range's summary as properties: ``area_m2`` (planimetric,
          ``rng.area_m2``), ``reachable_cells``, ``budget_j``, ``budget_wh``, ``round_trip``, ``flat_range_m``,
          ``farthest_distance_m``, ``battery``, ``source_crs``, ``objective`` and ``max_duration_s`` (a time range:
          ``battery`` and the budgets in J are null);
        * ``role: "start"``: a Point ``[x, y]`` with ``row``, ``col``, ``x_m``, ``y_m``, ``height_m``,
          ``height_reference``;
        * ``role: "farthest"`` (when a cell is reachable): a Point, the reachable cell farthest in a straight line
          from the start, with ``distance_m``, ``energy_j`` and ``duration_s`` (the least energy to get there and
          the time along that path; a time range: the least time, and ``energy_j`` along that fastest path),
          ``height_m``.

        Positions are in lon/lat [deg] when the terrain has a CRS, else in map coordinates [m] with the
        top-level ``"crs_note"``. NaN and inf become null.
    """
    terrain = _check_terrain(terrain)
    if not isinstance(rng, Range):
        raise PlannerError(f"'rng' must be a planner.Range: {type(rng).__name__}")
    _check_crs("range", rng.crs, terrain)
    coords = _Coords(terrain)
    polygons = mask_polygons(rng.reachable, terrain)

    # One transform call for every ring vertex, then split back.
    flat = np.concatenate([r for rings in polygons for r in rings]) if polygons else np.empty((0, 2))
    u, v = coords.xy(flat[:, 0], flat[:, 1])
    out_polygons, i = [], 0
    for rings in polygons:
        out_rings = []
        for ring in rings:
            out_rings.append([[a, b] for a, b in zip(u[i : i + len(ring)], v[i : i + len(ring)], strict=True)])
            i += len(ring)
        out_polygons.append(out_rings)
    if len(out_polygons) == 1:
        area_geometry = {"type": "Polygon", "coordinates": out_polygons[0]}
    else:
        area_geometry = {"type": "MultiPolygon", "coordinates": out_polygons}

    summary = rng.to_dict()
    far = rng.farthest
    area = {
        "type": "Feature",
        "geometry": area_geometry,
        "properties": {
            "role": "reachable_area",
            "area_m2": rng.area_m2,
            "reachable_cells": summary["reachable_cells"],
            "objective": rng.objective,
            "budget_j": rng.budget_j,
            "budget_wh": summary["budget_wh"],
            "max_duration_s": rng.max_duration_s,
            "round_trip": rng.round_trip,
            "flat_range_m": rng.flat_range_m,
            "farthest_distance_m": far.distance_m if far else None,
            "battery": summary["battery"],
            "note": summary["note"],
            "source_crs": terrain.crs,
        },
    }

    def point(role: str, row: int, col: int, x: float, y: float, extra: dict) -> dict:
        (z,) = _rounded(np.array([terrain.heights[row, col]]), METRE_DECIMALS)
        return {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": coords.positions([x], [y])[0]},
            "properties": {
                "role": role, "row": row, "col": col, "x_m": x, "y_m": y, "height_m": z,
                "height_reference": HEIGHT_REFERENCE, **extra,
            },
        }  # fmt: skip

    (srow, scol), (sx, sy) = rng.start, rng.start_xy
    features = [area, point("start", srow, scol, sx, sy, {})]
    if far:
        features.append(
            point(
                "farthest",
                far.row,
                far.col,
                far.x,
                far.y,
                {
                    "distance_m": far.distance_m,
                    "energy_j": far.energy_j,
                    "duration_s": far.duration_s,
                    "battery_j": far.battery_j,
                },
            )
        )
    return coords.finish({"type": "FeatureCollection", "features": features})


# --------------------------------------------------------------------------------------------------------------
# Writing


def write_geojson(obj: dict, path) -> Path:
    """Write a GeoJSON object (from :func:`route_feature` or :func:`range_features`) to ``path`` atomically.

    The text is compact UTF-8 JSON; NaN or inf anywhere raises PlannerError before anything is written.
    Returns the path.
    """
    path = Path(path)
    try:
        text = json.dumps(obj, allow_nan=False, ensure_ascii=False, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"'obj' is not JSON-able GeoJSON (NaN, inf or a non-JSON type): {exc}") from None

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.write("\n")

    atomic_write(path, write)
    return path
