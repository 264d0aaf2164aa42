"""Terrain grids for the planner: heights, passability, optional surface layers, and their map coordinates.

Conventions (SI units throughout):

* ``heights[row, col]`` [m]. Row 0 is the NORTH edge (image / GeoTIFF order); columns go east.
* Map coordinates (x, y) [m]: x east, y north, in the terrain's metric CRS when it has one.
* With a ``transform`` (rasterio / ``affine`` order ``(a, b, c, d, e, f)``), the pixel CORNER (col, row) maps to
  ``x = a*col + b*row + c``, ``y = d*col + e*row + f``; only north-up transforms (b == d == 0, a > 0, e < 0) are
  supported, so the centre of cell (row, col) is ``(c + (col + 0.5)*a, f + (row + 0.5)*e)``.
* Without a transform, the origin is the centre of the LOWER-LEFT (south-west) cell:
  ``x = col*dx``, ``y = (nrows - 1 - row)*dy``.
* A cell is impassable when its height is NaN or equals ``nodata``.

This module is the model only. Files are read and written by :mod:`hexcot.planner.io` (:func:`load_terrain`,
:func:`save_terrain` and one module per format), whose loaders check the size a file declares against
``max_cells`` (default :data:`MAX_CELLS`) before reading its data. Physical sanity bounds hold for every terrain
however it was made: cell sizes within [:data:`MIN_CELL_SIZE`, :data:`MAX_CELL_SIZE`], passable heights within
+/-:data:`MAX_ABS_HEIGHT` and map bounds within +/-:data:`MAX_ABS_COORDINATE` (beyond them the search's arithmetic
over- or underflows).
"""

from __future__ import annotations

import math
import numbers
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import Surface
from hexcot.costmodel.util import is_real

from .errors import ImpassableError, OutOfTerrainError, TerrainError

__all__ = [
    "MAX_CELLS",
    "MIN_CELL_SIZE",
    "MAX_CELL_SIZE",
    "MAX_ABS_HEIGHT",
    "MAX_ABS_COORDINATE",
    "Cell",
    "LonLat",
    "Terrain",
]

MAX_CELLS = 16_777_216
"""Largest grid (rows x cols) a loader accepts unless told otherwise: 4096^2 cells, 128 MiB of float64."""

MIN_CELL_SIZE = 1e-4
MAX_CELL_SIZE = 1e5
"""Cell sizes outside [0.1 mm, 100 km] are refused: a 5e-324 m cell divides by zero in the search, a 1e300 m one
overflows the range's area (both found by tests/api/test_bad_input.py)."""
MAX_ABS_HEIGHT = 1e5
"""Passable heights must lie within +/-100 km: m g z of a 1e308 m height is infinite."""
MAX_ABS_COORDINATE = 1e9
"""Map bounds must lie within +/-1e9 m (projected coordinates reach ~2e7 m)."""

_LEGEND_KEYS = ("mu", "k_s", "name")


class Cell(NamedTuple):
    """A grid index: ``row`` counts from the north edge, ``col`` from the west edge.

    Being a tuple, a Cell indexes arrays directly: ``terrain.heights[cell]``.
    """

    row: int
    col: int


class LonLat(NamedTuple):
    """A WGS 84 longitude / latitude [deg], for a terrain with a CRS: :meth:`Terrain.resolve` projects it to the
    terrain's map coordinates with the same PROJ code that reprojects geographic rasters on load. ``lon`` may be
    given in -180..180 or 0..360."""

    lon: float
    lat: float


Point = Cell | LonLat | tuple[float, float]
"""A point of a query (:meth:`Terrain.resolve`): a :class:`Cell`, a :class:`LonLat`, or an (x, y) pair of map
coordinates [m]."""


# --------------------------------------------------------------------------------------------------------------
# Validation helpers


def _cell_size_pair(cell_size) -> tuple[float, float]:
    if is_real(cell_size):
        pair = [cell_size, cell_size]
    else:
        arr = None if isinstance(cell_size, (str, bytes)) else np.asarray(cell_size)
        if arr is None or arr.dtype.kind not in "iuf" or arr.size not in (1, 2) or arr.ndim > 1:
            raise TerrainError(f"'cell_size' must be a number or a (dx, dy) pair [m]: {cell_size!r}")
        pair = arr.ravel().tolist() * (2 // arr.size)
    dx, dy = (float(v) for v in pair)
    if not (math.isfinite(dx) and dx > 0 and math.isfinite(dy) and dy > 0):
        raise TerrainError(f"'cell_size' must be finite and > 0: {cell_size!r}")
    if not (MIN_CELL_SIZE <= dx <= MAX_CELL_SIZE and MIN_CELL_SIZE <= dy <= MAX_CELL_SIZE):
        raise TerrainError(f"'cell_size' must be within [{MIN_CELL_SIZE:g}, {MAX_CELL_SIZE:g}] m: {cell_size!r}")
    return dx, dy


def _transform_tuple(transform) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in transform)
    except (TypeError, ValueError):
        raise TerrainError(f"'transform' must be 6 numbers (a, b, c, d, e, f): {transform!r}") from None
    if len(values) == 9 and values[6:] == (0.0, 0.0, 1.0):  # an affine.Affine iterates over all 9 entries
        values = values[:6]
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise TerrainError(f"'transform' must be 6 finite numbers (a, b, c, d, e, f): {transform!r}")
    a, b, c, d, e, f = values
    if b != 0 or d != 0 or a <= 0 or e >= 0:
        raise TerrainError(
            "'transform' must be north-up (b == d == 0, a > 0, e < 0); rotated or flipped grids are not "
            f"supported: {values!r}"
        )
    return values


def _crs_string(crs) -> str:
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    try:
        parsed = CRS.from_user_input(crs)
    except (CRSError, TypeError, ValueError) as exc:
        raise TerrainError(f"'crs' must be a CRS rasterio understands (e.g. 'EPSG:32614'): {crs!r} ({exc})") from None
    if parsed.is_geographic or not parsed.is_projected:
        raise TerrainError(
            f"'crs' must be a projected CRS in metres, not geographic (degrees); reproject first, or load the file "
            f"with load_geotiff, which does: {crs!r}"
        )
    unit, factor = parsed.linear_units_factor
    if not math.isclose(factor, 1.0, rel_tol=1e-12):
        raise TerrainError(f"'crs' must have metre units, not {unit!r}: {crs!r}")
    return parsed.to_string()


_REPROJECTION_KEYS = ("from_crs", "to_crs", "utm_zone", "zones_spanned", "resampling")


def _reprojection(value) -> Mapping[str, Any]:
    if not isinstance(value, Mapping) or set(value) != set(_REPROJECTION_KEYS):
        raise TerrainError(f"'reprojection' must be a mapping with keys {list(_REPROJECTION_KEYS)}: {value!r}")
    out: dict[str, Any] = {}
    for key in _REPROJECTION_KEYS:
        item = value[key]
        if key == "zones_spanned":
            if isinstance(item, (str, bytes)) or not all(isinstance(z, int) and 1 <= z <= 60 for z in item):
                raise TerrainError(f"'reprojection[zones_spanned]' must be UTM zone numbers 1..60: {item!r}")
            item = tuple(int(z) for z in item)
        elif not isinstance(item, str) or not item:
            raise TerrainError(f"'reprojection[{key}]' must be a non-empty string: {item!r}")
        out[key] = item
    return types.MappingProxyType(out)


def _layer(name: str, value, shape, *, integer: bool = False) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != shape:
        raise TerrainError(f"'{name}' must have the heights' shape {shape}: {arr.shape}")
    if integer:
        if arr.dtype.kind not in "iu":
            raise TerrainError(f"'{name}' must be an integer array: dtype {arr.dtype}")
        out = np.array(arr, dtype=np.int64, order="C")
    else:
        if arr.dtype.kind not in "iuf":
            raise TerrainError(f"'{name}' must be a real-valued array: dtype {arr.dtype}")
        out = np.array(arr, dtype=np.float64, order="C")
    out.setflags(write=False)
    return out


def _legend_mapping(legend) -> Mapping[int, Mapping[str, Any]]:
    if not isinstance(legend, Mapping) or not legend:
        raise TerrainError(f"'legend' must be a non-empty mapping {{class: {{'mu', 'k_s', 'name'}}}}: {legend!r}")
    out = {}
    for key, entry in legend.items():
        try:
            if isinstance(key, bool):
                raise ValueError
            cls = int(key)
            if (not isinstance(key, str) and cls != key) or (isinstance(key, str) and str(cls) != key.strip()):
                raise ValueError
        except (TypeError, ValueError):
            raise TerrainError(f"'legend' keys must be integer class codes: {key!r}") from None
        if cls in out:
            raise TerrainError(f"'legend' has class {cls} twice")
        if not isinstance(entry, Mapping):
            raise TerrainError(f"'legend[{cls}]' must be a mapping with 'mu', 'k_s' and optionally 'name': {entry!r}")
        unknown = sorted(set(entry) - set(_LEGEND_KEYS))
        if unknown or "mu" not in entry or "k_s" not in entry:
            raise TerrainError(
                f"'legend[{cls}]' must have keys 'mu' and 'k_s' (and optionally 'name'), got {sorted(entry)}"
            )
        try:
            surface = Surface(mu=entry["mu"], k_s=entry["k_s"])
        except ParameterError as exc:
            raise TerrainError(f"'legend[{cls}]': {exc}") from None
        name = entry.get("name")
        if name is not None and not isinstance(name, str):
            raise TerrainError(f"'legend[{cls}]['name']' must be a string: {name!r}")
        item: dict[str, Any] = {"mu": float(surface.mu), "k_s": float(surface.k_s)}
        if name is not None:
            item["name"] = name
        out[cls] = types.MappingProxyType(item)
    return types.MappingProxyType(dict(sorted(out.items())))


# --------------------------------------------------------------------------------------------------------------
# The terrain


@dataclass(frozen=True, eq=False, repr=False)
class Terrain:
    """A height grid with its cell size, passability, map coordinates and optional surface layers.

    Parameters
    ----------
    heights : 2-D array, at least 2 x 2, row 0 at the NORTH edge, columns going east. [m]
        Stored as a read-only C-contiguous float64 copy. NaN cells and cells equal to ``nodata`` are impassable;
        +/-inf elsewhere is an error, and so is a grid with no passable cell.
    cell_size : Cell size, one number or a (dx, dy) pair: dx east-west, dy north-south (they may differ). [m]
        Stored as the pair ``(dx, dy)``. With a transform it must equal ``(a, -e)``.
    transform : Affine transform from pixel CORNER (col, row) to map (x, y), a 6-tuple ``(a, b, c, d, e, f)`` with
        ``x = a*col + b*row + c``, ``y = d*col + e*row + f`` (rasterio / affine order; an ``affine.Affine`` is
        accepted). Only north-up transforms (b == d == 0, a > 0, e < 0) are supported.
        When None, the map origin is the centre of the lower-left cell: ``x = col*dx``, ``y = (nrows-1-row)*dy``.
    crs : The map CRS as a string ('EPSG:32614', WKT, ...). It must be projected, in metres; a geographic CRS
        (degrees) is refused -- :func:`load_geotiff` reprojects such files. Stored normalised (``'EPSG:32614'``).
    nodata : Height value meaning "no data" (impassable).
    mu, k_s : Optional per-cell Coulomb friction coefficient [-] and surface tangential stiffness [N/m], both of the
        heights' shape, finite and > 0 on passable cells.
    classes, legend : Alternatively, an integer class map of the heights' shape and a legend
        ``{class: {"mu": .., "k_s": .., "name": ..}}`` covering every class found on passable cells.
    name : Optional label, e.g. the file's stem.
    reprojection : How a loader made this grid from a geographic file (None: the file's own grid): ``from_crs``,
        ``to_crs``, ``utm_zone`` (e.g. ``"11N"``), ``zones_spanned`` (the UTM zone numbers the file covers) and
        ``resampling`` (``"nearest"``, ``"bilinear"`` or ``"cubic"``). Reported by :meth:`info`.

    Attributes
    ----------
    passable : Read-only boolean mask of the cells that can be entered.
    """

    heights: np.ndarray
    cell_size: tuple[float, float] | float  # one number is normalised to (dx, dy) in __post_init__
    transform: tuple[float, ...] | None = field(default=None, kw_only=True)
    crs: str | None = field(default=None, kw_only=True)
    nodata: float | None = field(default=None, kw_only=True)
    mu: np.ndarray | None = field(default=None, kw_only=True)
    k_s: np.ndarray | None = field(default=None, kw_only=True)
    classes: np.ndarray | None = field(default=None, kw_only=True)
    legend: Mapping[int, Mapping[str, Any]] | None = field(default=None, kw_only=True)
    name: str | None = field(default=None, kw_only=True)
    reprojection: Mapping[str, Any] | None = field(default=None, kw_only=True)
    passable: np.ndarray = field(init=False)
    _surface: tuple[np.ndarray, np.ndarray] | None = field(init=False)

    def __post_init__(self):
        put = object.__setattr__
        raw = np.asarray(self.heights)
        if raw.dtype.kind not in "iuf":
            raise TerrainError(f"'heights' must be a real-valued array: dtype {raw.dtype}")
        if raw.ndim != 2:
            raise TerrainError(f"'heights' must be a 2-D array: shape {raw.shape}")
        if raw.shape[0] < 2 or raw.shape[1] < 2:
            raise TerrainError(f"'heights' must be at least 2 x 2 cells: shape {raw.shape}")
        heights = np.array(raw, dtype=np.float64, order="C", copy=True)
        heights.setflags(write=False)
        put(self, "heights", heights)
        shape = heights.shape

        nodata = self.nodata
        if nodata is not None:
            if not is_real(nodata):
                raise TerrainError(f"'nodata' must be a number or None: {nodata!r}")
            nodata = float(nodata)
            put(self, "nodata", nodata)
        passable = ~np.isnan(heights)
        if nodata is not None and not math.isnan(nodata):
            passable &= heights != nodata
        if np.isinf(heights[passable]).any():
            bad = np.argwhere(np.isinf(heights) & passable)[0]
            raise TerrainError(
                f"'heights' must be finite (or NaN / nodata for impassable cells): {heights[tuple(bad)]!r} at "
                f"cell ({bad[0]}, {bad[1]})"
            )
        if not passable.any():
            raise TerrainError(f"'heights' has no passable cell: all {heights.size} cells are nodata or NaN")
        if np.abs(heights[passable]).max() > MAX_ABS_HEIGHT:
            bad = np.argwhere((np.abs(heights) > MAX_ABS_HEIGHT) & passable)[0]
            raise TerrainError(
                f"'heights' must lie within +/-{MAX_ABS_HEIGHT:g} m on passable cells (check 'z_scale', or mark "
                f"no-data cells with 'nodata'): {float(heights[tuple(bad)])!r} at cell ({bad[0]}, {bad[1]})"
            )
        passable.setflags(write=False)
        put(self, "passable", passable)

        dx, dy = _cell_size_pair(self.cell_size)
        put(self, "cell_size", (dx, dy))
        if self.transform is not None:
            t = _transform_tuple(self.transform)
            if not (math.isclose(t[0], dx, rel_tol=1e-9) and math.isclose(-t[4], dy, rel_tol=1e-9)):
                raise TerrainError(
                    f"'cell_size' must match the transform's pixel size (|a|, |e|) = ({t[0]!r}, {-t[4]!r}): "
                    f"({dx!r}, {dy!r})"
                )
            put(self, "transform", t)
        bounds = self.bounds
        if not all(math.isfinite(b) and abs(b) <= MAX_ABS_COORDINATE for b in bounds):
            raise TerrainError(f"the terrain's bounds must lie within +/-{MAX_ABS_COORDINATE:g} m: {bounds!r}")
        if self.crs is not None:
            put(self, "crs", _crs_string(self.crs))
        if self.name is not None and not isinstance(self.name, str):
            raise TerrainError(f"'name' must be a string or None: {self.name!r}")
        if self.reprojection is not None:
            put(self, "reprojection", _reprojection(self.reprojection))

        put(self, "_surface", None)
        per_cell = self.mu is not None or self.k_s is not None
        by_class = self.classes is not None or self.legend is not None
        if per_cell and by_class:
            raise TerrainError("give either per-cell 'mu' and 'k_s', or 'classes' and 'legend', not both")
        if per_cell:
            if self.mu is None or self.k_s is None:
                missing = "k_s" if self.k_s is None else "mu"
                raise TerrainError(f"'mu' and 'k_s' go together: '{missing}' is missing")
            layers = []
            for key in ("mu", "k_s"):
                arr = _layer(key, getattr(self, key), shape)
                vals = arr[passable]
                bad = ~(np.isfinite(vals) & (vals > 0))
                if bad.any():
                    raise TerrainError(f"'{key}' must be finite and > 0 on passable cells: {vals[bad][0]!r}")
                put(self, key, arr)
                surface = arr.copy()
                surface[~passable] = np.nan
                surface.setflags(write=False)
                layers.append(surface)
            put(self, "_surface", tuple(layers))
        elif by_class:
            if self.classes is None or self.legend is None:
                missing = "legend" if self.legend is None else "classes"
                raise TerrainError(f"'classes' and 'legend' go together: '{missing}' is missing")
            classes = _layer("classes", self.classes, shape, integer=True)
            legend = _legend_mapping(self.legend)
            used = np.unique(classes[passable])
            uncovered = sorted(set(used.tolist()) - set(legend))
            if uncovered:
                raise TerrainError(
                    f"'legend' must cover every class on passable cells; missing {uncovered}, legend has {list(legend)}"
                )
            put(self, "classes", classes)
            put(self, "legend", legend)
            mu = np.full(shape, np.nan)
            k_s = np.full(shape, np.nan)
            for cls, entry in legend.items():
                sel = (classes == cls) & passable
                mu[sel] = entry["mu"]
                k_s[sel] = entry["k_s"]
            mu.setflags(write=False)
            k_s.setflags(write=False)
            put(self, "_surface", (mu, k_s))

    # ---- geometry --------------------------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """(nrows, ncols)."""
        return self.heights.shape

    @property
    def dx(self) -> float:
        """Cell size east-west. [m]"""
        return self.cell_size[0]  # type: ignore[index]  # always a pair after __post_init__

    @property
    def dy(self) -> float:
        """Cell size north-south. [m]"""
        return self.cell_size[1]  # type: ignore[index]  # always a pair after __post_init__

    @property
    def affine(self) -> tuple[float, ...]:
        """The transform in effect: :attr:`transform`, or the one the no-transform convention implies
        (pixel corner (0, 0) at (-dx/2, (nrows - 1/2) dy))."""
        if self.transform is not None:
            return self.transform
        return (self.dx, 0.0, -0.5 * self.dx, 0.0, -self.dy, (self.shape[0] - 0.5) * self.dy)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the outer cell edges in map coordinates. [m]"""
        nrows, ncols = self.shape
        if self.transform is None:  # computed from the convention directly, so the edges are exact halves
            return (-0.5 * self.dx, -0.5 * self.dy, (ncols - 0.5) * self.dx, (nrows - 0.5) * self.dy)
        a, _, c, _, e, f = self.transform
        return (c, f + nrows * e, c + ncols * a, f)

    @property
    def height_range(self) -> tuple[float, float]:
        """(min, max) height over the passable cells. [m]"""
        vals = self.heights[self.passable]
        return float(vals.min()), float(vals.max())

    def xy_of(self, row: float | np.ndarray, col: float | np.ndarray) -> tuple[Any, Any]:
        """Map coordinates (x, y) of cell centres [m]; vectorised over array-like ``row`` and ``col``.

        >>> t = Terrain(np.zeros((3, 4)), 0.5)
        >>> t.xy_of(2, 0), t.xy_of(0, 3)
        ((0.0, 0.0), (1.5, 1.0))
        """
        r = np.asarray(row)
        c = np.asarray(col)
        nrows, ncols = self.shape
        for name, idx, n in (("row", r, nrows), ("col", c, ncols)):
            if idx.dtype.kind not in "iu":
                raise TerrainError(f"'{name}' must be an integer index: {idx!r}")
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise OutOfTerrainError(f"'{name}' must be in [0, {n - 1}]: {idx.tolist()!r}")
        if self.transform is None:
            x = c * self.dx
            y = (nrows - 1 - r) * self.dy
        else:
            a, _, c0, _, e, f = self.transform
            x = c0 + (c + 0.5) * a
            y = f + (r + 0.5) * e
        if x.ndim == 0 and y.ndim == 0:
            return float(x), float(y)
        return x, y

    def cell_of(self, x: float, y: float) -> Cell:
        """The cell whose centre is nearest to the map point (x, y) [m], i.e. the cell containing it.

        Points on the outer edges belong to the edge cells; points outside :attr:`bounds` raise
        :class:`OutOfTerrainError`.
        """
        if not (is_real(x) and is_real(y)) or not (math.isfinite(x) and math.isfinite(y)):
            raise OutOfTerrainError(f"point (x, y) must be finite numbers [m]: ({x!r}, {y!r})")
        xmin, ymin, xmax, ymax = self.bounds
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            raise OutOfTerrainError(
                f"point (x, y) = ({x!r}, {y!r}) m is outside the terrain{self._label()}: bounds (xmin, ymin, xmax, "
                f"ymax) = ({xmin!r}, {ymin!r}, {xmax!r}, {ymax!r}) m"
            )
        nrows, ncols = self.shape
        if self.transform is None:
            col_f, row_f = x / self.dx + 0.5, (nrows - 0.5) - y / self.dy
        else:
            a, _, c0, _, e, f = self.transform
            col_f, row_f = (x - c0) / a, (y - f) / e
        col = min(max(int(math.floor(col_f)), 0), ncols - 1)
        row = min(max(int(math.floor(row_f)), 0), nrows - 1)
        return Cell(row, col)

    def xy_of_lonlat(self, lon: float, lat: float) -> tuple[float, float]:
        """Map coordinates (x, y) [m] of a WGS 84 longitude / latitude [deg] (lon in -180..180 or 0..360).

        TerrainError when the terrain has no CRS (its map metres are not tied to the Earth) or the numbers are
        not a longitude and a latitude.
        """
        from .crs import lonlat_to_xy

        if self.crs is None:
            raise TerrainError(
                f"a (lon, lat) point needs a terrain with a CRS; the terrain{self._label()} has none (local map "
                "metres): give the point as (x, y) [m] or as a grid cell (row, col)"
            )
        return lonlat_to_xy(self.crs, lon, lat)

    def lonlat_bounds(self) -> tuple[float, float, float, float] | None:
        """(west, south, east, north) [deg], WGS 84, of the lon/lat box around the terrain (:attr:`bounds` through
        :func:`~hexcot.planner.crs.lonlat_bounds`); None without a CRS."""
        if self.crs is None:
            return None
        from .crs import lonlat_bounds

        return lonlat_bounds(self.crs, self.bounds)

    def resolve(self, point: Point) -> Cell:
        """The passable cell a point names: a :class:`Cell` (grid index), a :class:`LonLat` (WGS 84 degrees, on a
        terrain with a CRS), or an (x, y) pair of map coordinates [m].

        A plain tuple is always read as (x, y); wrap grid indices in ``Cell(row, col)`` and degrees in
        ``LonLat(lon, lat)``. Raises :class:`OutOfTerrainError` outside the grid, :class:`ImpassableError` on a
        nodata/NaN cell, and TerrainError for a LonLat on a terrain without a CRS.
        """
        if isinstance(point, LonLat):
            outside = (
                f"point (lon, lat) = ({point.lon!r}, {point.lat!r}) deg is outside the terrain{self._label()}, which "
                "lies within lon {:.6f} .. {:.6f}, lat {:.6f} .. {:.6f} deg"
            )  # in degrees first, as the point was given; then the map metres
            try:
                x, y = self.xy_of_lonlat(point.lon, point.lat)
            except OutOfTerrainError:  # PROJ cannot take it: far outside
                w, s, e, n = self.lonlat_bounds() or (math.nan,) * 4  # a LonLat needs a CRS: checked above
                raise OutOfTerrainError(f"{outside.format(w, e, s, n)}; it cannot be projected to {self.crs}") from None
            try:
                cell = self.cell_of(x, y)
            except OutOfTerrainError:
                w, s, e, n = self.lonlat_bounds() or (math.nan,) * 4  # a LonLat needs a CRS: checked above
                xmin, ymin, xmax, ymax = self.bounds
                raise OutOfTerrainError(
                    f"{outside.format(w, e, s, n)} (in map metres: (x, y) = ({x:.10g}, {y:.10g}) m, bounds (xmin, "
                    f"ymin, xmax, ymax) = ({xmin:.10g}, {ymin:.10g}, {xmax:.10g}, {ymax:.10g}) m)"
                ) from None
            where = f"point (lon, lat) = ({point.lon!r}, {point.lat!r}) deg, cell {tuple(cell)!r},"
        elif isinstance(point, Cell):
            row, col = point
            if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in (row, col)):
                raise TerrainError(f"a Cell's row and col must be integers: {point!r}")
            nrows, ncols = self.shape
            if not (0 <= row < nrows and 0 <= col < ncols):
                raise OutOfTerrainError(
                    f"cell {tuple(point)!r} is outside the terrain{self._label()}: shape {self.shape}"
                )
            cell = Cell(int(row), int(col))
            where = f"cell {tuple(cell)!r}"
        else:
            try:
                if isinstance(point, (str, bytes)):
                    raise TypeError
                x, y = point
            except (TypeError, ValueError):
                raise TerrainError(f"a point must be a Cell(row, col) or an (x, y) pair [m]: {point!r}") from None
            if isinstance(x, np.generic):
                x = x.item()
            if isinstance(y, np.generic):
                y = y.item()
            cell = self.cell_of(x, y)
            where = f"point (x, y) = ({x!r}, {y!r}) m, cell {tuple(cell)!r},"
        if not self.passable[cell]:
            raise ImpassableError(f"{where} is impassable (nodata or NaN) in the terrain{self._label()}")
        return cell

    # ---- surface and summary ---------------------------------------------------------------------------------

    def surface_arrays(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Per-cell (mu [-], k_s [N/m]) read-only arrays, NaN on impassable cells; None when the terrain has no
        surface layers (the caller's default Surface then applies everywhere)."""
        return self._surface

    @property
    def has_surface_layers(self) -> bool:
        """Whether the terrain carries its own surface layers (a class map or mu and k_s arrays)."""
        return self._surface is not None

    def info(self) -> dict:
        """A JSON-able summary (lists, floats, strings): shape, cell size [m], bounds [m], CRS, height range [m],
        passable fraction, surface layers, the class legend (``surface_classes``, None without a class map) and
        how the grid was reprojected from a geographic file (``reprojection``, None when it is the file's own)."""
        return {
            "name": self.name,
            "shape": list(self.shape),
            "cell_size_m": [self.dx, self.dy],
            "bounds_m": list(self.bounds),
            "crs": self.crs,
            "height_range_m": list(self.height_range),
            "passable_fraction": float(self.passable.mean()),
            "has_surface_layers": self.has_surface_layers,
            "surface_classes": None
            if self.legend is None
            else [
                {"class_id": int(k), "mu": float(v["mu"]), "k_s_n_per_m": float(v["k_s"]), "name": v.get("name")}
                for k, v in self.legend.items()
            ],
            "reprojection": self.reprojection_info(),
        }

    def reprojection_info(self) -> dict | None:
        """:attr:`reprojection` as a JSON-able dict (None when the grid is the file's own)."""
        if self.reprojection is None:
            return None
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.reprojection.items()}

    def _label(self) -> str:
        return f" {self.name!r}" if self.name else ""

    def __repr__(self) -> str:
        return (
            f"Terrain(name={self.name!r}, shape={self.shape}, cell_size={self.cell_size}, crs={self.crs!r}, "
            f"surface_layers={self.has_surface_layers})"
        )
