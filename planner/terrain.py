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

Loaders: :func:`load_terrain` dispatches on the suffix to :func:`load_geotiff` (.tif/.tiff), :func:`load_png`,
:func:`load_npy`, :func:`load_npz` and :func:`load_asc`; :func:`save_terrain` writes .npz or .tif atomically.
Every loader checks the size a file declares against ``max_cells`` (default :data:`MAX_CELLS`) before reading
its data, and never unpickles anything. Physical sanity bounds hold for every terrain however it was made: cell
sizes within [:data:`MIN_CELL_SIZE`, :data:`MAX_CELL_SIZE`], passable heights within +/-:data:`MAX_ABS_HEIGHT`
and map bounds within +/-:data:`MAX_ABS_COORDINATE` (beyond them the search's arithmetic over- or underflows).
"""

from __future__ import annotations

import json
import math
import numbers
import os
import secrets
import types
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, NamedTuple

import numpy as np

from hexcot.costmodel.util import atomic_write
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import Surface

from .errors import ImpassableError, OutOfTerrainError, TerrainError

__all__ = [
    "MAX_CELLS",
    "MIN_CELL_SIZE",
    "MAX_CELL_SIZE",
    "MAX_ABS_HEIGHT",
    "MAX_ABS_COORDINATE",
    "Cell",
    "Terrain",
    "load_terrain",
    "load_geotiff",
    "load_png",
    "load_npy",
    "load_npz",
    "load_asc",
    "save_terrain",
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
_NPZ_KEYS = ("heights", "cell_size", "mu", "k_s", "classes", "nodata", "transform", "crs", "legend_json", "name")


class Cell(NamedTuple):
    """A grid index: ``row`` counts from the north edge, ``col`` from the west edge.

    Being a tuple, a Cell indexes arrays directly: ``terrain.heights[cell]``.
    """

    row: int
    col: int


# --------------------------------------------------------------------------------------------------------------
# Validation helpers


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _cell_size_pair(cell_size) -> tuple[float, float]:
    if _real(cell_size):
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
        item = {"mu": float(surface.mu), "k_s": float(surface.k_s)}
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

    Attributes
    ----------
    passable : Read-only boolean mask of the cells that can be entered.
    """

    heights: np.ndarray
    cell_size: tuple[float, float]
    transform: tuple[float, ...] | None = field(default=None, kw_only=True)
    crs: str | None = field(default=None, kw_only=True)
    nodata: float | None = field(default=None, kw_only=True)
    mu: np.ndarray | None = field(default=None, kw_only=True)
    k_s: np.ndarray | None = field(default=None, kw_only=True)
    classes: np.ndarray | None = field(default=None, kw_only=True)
    legend: Mapping[int, Mapping[str, Any]] | None = field(default=None, kw_only=True)
    name: str | None = field(default=None, kw_only=True)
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
            if not _real(nodata):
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
            missing = sorted(set(used.tolist()) - set(legend))
            if missing:
                raise TerrainError(
                    f"'legend' must cover every class on passable cells; missing {missing}, legend has {list(legend)}"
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
        return self.cell_size[0]

    @property
    def dy(self) -> float:
        """Cell size north-south. [m]"""
        return self.cell_size[1]

    @property
    def affine(self) -> tuple[float, float, float, float, float, float]:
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

    def xy_of(self, row, col):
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
        if not (_real(x) and _real(y)) or not (math.isfinite(x) and math.isfinite(y)):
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

    def resolve(self, point) -> Cell:
        """The passable cell a point names: a :class:`Cell` (grid index), or an (x, y) pair of map coordinates [m].

        A plain tuple is always read as (x, y); wrap grid indices in ``Cell(row, col)``. Raises
        :class:`OutOfTerrainError` outside the grid and :class:`ImpassableError` on a nodata/NaN cell.
        """
        if isinstance(point, Cell):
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
        return self._surface is not None

    def info(self) -> dict:
        """A JSON-able summary (lists, floats, strings)."""
        return {
            "name": self.name,
            "shape": list(self.shape),
            "cell_size_m": [self.dx, self.dy],
            "bounds_m": list(self.bounds),
            "crs": self.crs,
            "height_range_m": list(self.height_range),
            "passable_fraction": float(self.passable.mean()),
            "has_surface_layers": self.has_surface_layers,
        }

    def _label(self) -> str:
        return f" {self.name!r}" if self.name else ""

    def __repr__(self) -> str:
        return (
            f"Terrain(name={self.name!r}, shape={self.shape}, cell_size={self.cell_size}, crs={self.crs!r}, "
            f"surface_layers={self.has_surface_layers})"
        )


# --------------------------------------------------------------------------------------------------------------
# Loaders


class _about:
    """Context manager: re-raise a TerrainError (or a reader's own error) with the file named in front."""

    def __init__(self, path: Path, what: str = "could not be read"):
        self.path = path
        self.what = what

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if exc is None:
            return False
        prefix = f"{self.path}: "
        if isinstance(exc, TerrainError):
            if str(exc).startswith(prefix):
                return False
            raise TerrainError(prefix + str(exc)) from exc
        if isinstance(exc, (OSError, ValueError, EOFError, zipfile.BadZipFile, SyntaxError)):
            # Only readers' errors reach here: our own checks raise TerrainError. OSError covers rasterio's
            # RasterioIOError and Pillow's truncated-file error.
            detail = str(exc)
            if exc.__cause__ is not None and str(exc.__cause__) not in detail:
                detail += f" ({exc.__cause__})"
            raise TerrainError(f"{prefix}{self.what}: {type(exc).__name__}: {detail}") from exc
        return False


def _check_size(path: Path, nrows: int, ncols: int, max_cells: int) -> None:
    if nrows < 1 or ncols < 1:
        raise TerrainError(f"{path}: the grid must have rows and columns: {nrows} x {ncols}")
    if nrows * ncols > max_cells:
        raise TerrainError(
            f"{path}: the grid declares {nrows} x {ncols} = {nrows * ncols} cells, more than max_cells = {max_cells}"
        )


def _check_max_cells(max_cells) -> int:
    if not isinstance(max_cells, numbers.Integral) or isinstance(max_cells, bool) or max_cells < 4:
        raise TerrainError(f"'max_cells' must be an integer >= 4: {max_cells!r}")
    return int(max_cells)


def _check_scale(name: str, value, *, positive: bool) -> float:
    if not _real(value) or not math.isfinite(value) or (positive and value <= 0):
        rule = "finite and > 0" if positive else "finite"
        raise TerrainError(f"'{name}' must be {rule}: {value!r}")
    return float(value)


def _scaled(heights: np.ndarray, nodata, z_scale: float, z_offset: float = 0.0) -> np.ndarray:
    """heights * z_scale + z_offset on the cells that are not nodata (so the nodata value keeps its meaning)."""
    if z_scale == 1.0 and z_offset == 0.0:
        return heights
    valid = np.ones(heights.shape, bool) if nodata is None or math.isnan(nodata) else heights != nodata
    out = heights.copy()
    out[valid] = heights[valid] * z_scale + z_offset
    return out


_LOADER_OPTIONS = {
    ".tif": ("z_scale", "cell_size", "name"),
    ".tiff": ("z_scale", "cell_size", "name"),
    ".png": ("cell_size", "z_scale", "z_offset", "nodata", "name"),
    ".npy": ("cell_size", "nodata", "transform", "crs", "name"),
    ".npz": ("name",),
    ".asc": ("crs", "name"),
}


def load_terrain(path, *, max_cells: int = MAX_CELLS, **options) -> Terrain:
    """Load a terrain file, choosing the loader by its suffix (.tif/.tiff, .png, .npy, .npz, .asc).

    Parameters
    ----------
    path : The file.
    max_cells : Refuse grids whose declared rows x cols exceed this, before reading their data.
    **options : Passed to the format's loader (see :func:`load_geotiff`, :func:`load_png`, :func:`load_npy`,
        :func:`load_npz`, :func:`load_asc`); an option the format does not take raises TerrainError.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _LOADER_OPTIONS:
        raise TerrainError(f"{path}: unsupported terrain suffix {path.suffix!r}; supported: {sorted(_LOADER_OPTIONS)}")
    unknown = sorted(set(options) - set(_LOADER_OPTIONS[suffix]))
    if unknown:
        raise TerrainError(
            f"{path}: unknown option(s) {unknown} for {suffix} files; valid: {sorted(_LOADER_OPTIONS[suffix])}"
        )
    loader = {
        ".tif": load_geotiff,
        ".tiff": load_geotiff,
        ".png": load_png,
        ".npy": load_npy,
        ".npz": load_npz,
        ".asc": load_asc,
    }[suffix]
    return loader(path, max_cells=max_cells, **options)


def _utm_crs(lon: float, lat: float):
    """The WGS 84 UTM zone CRS for a point, or UPS beyond 84 N / 80 S (where UTM is not defined)."""
    from rasterio.crs import CRS

    if lat > 84.0:
        return CRS.from_epsg(32661)
    if lat < -80.0:
        return CRS.from_epsg(32761)
    zone = min(max(int(math.floor((lon + 180.0) / 6.0)) + 1, 1), 60)
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


def load_geotiff(path, *, z_scale: float = 1.0, cell_size=None, name: str | None = None,
                 max_cells: int = MAX_CELLS) -> Terrain:
    """Load band 1 of a GeoTIFF with its nodata, transform and CRS.

    A GEOGRAPHIC CRS (degrees, e.g. EPSG:4326) is never taken as metres: the grid is reprojected explicitly to the
    WGS 84 UTM zone of the raster's centre (UPS near the poles) with ``rasterio.warp.calculate_default_transform``
    and ``reproject`` (bilinear, square cells, nodata kept as NaN), and the terrain records the new CRS. Projected
    CRSs must be in metres. A file with a transform but no CRS is taken to be in metres. A TIFF without any
    georeferencing needs ``cell_size`` and then follows the no-transform convention.

    Parameters
    ----------
    path : The .tif/.tiff file.
    z_scale : Multiplies the heights (e.g. 0.3048 for a DEM in feet). [m per file unit]
    cell_size : Only for un-georeferenced TIFFs. [m]
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger grids (checked on the header, and on the reprojected size) before reading.
    """
    import rasterio
    from rasterio.enums import MaskFlags, Resampling
    from rasterio.errors import NotGeoreferencedWarning
    from rasterio.warp import calculate_default_transform, reproject

    path = Path(path)
    max_cells = _check_max_cells(max_cells)
    z_scale = _check_scale("z_scale", z_scale, positive=True)
    name = path.stem if name is None else name
    with _about(path), warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        with rasterio.open(path) as ds:
            if ds.count < 1:
                raise TerrainError(f"{path}: the file has no raster band")
            _check_size(path, ds.height, ds.width, max_cells)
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
            return Terrain(_scaled(heights, nodata, z_scale), cell_size, nodata=nodata, name=name)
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
            _check_size(path, height, width, max_cells)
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
            _scaled(heights, nodata, z_scale),
            (t[0], -t[4]),
            transform=t,
            crs=crs_out,
            nodata=nodata,
            name=name,
        )


def load_png(path, *, cell_size=None, z_scale=None, z_offset: float = 0.0, nodata=None, name: str | None = None,
             max_cells: int = MAX_CELLS) -> Terrain:
    """Load an 8- or 16-bit greyscale PNG heightmap: height = grey level * z_scale + z_offset.

    A PNG carries neither a horizontal nor a vertical scale, so both ``cell_size`` and ``z_scale`` are REQUIRED
    (no default is safe: 1 m per grey level would turn a 16-bit image into a 65 km mountain). Colour or palette
    images are refused (convert them to greyscale yourself, choosing the mapping). The grid uses the
    no-transform convention.

    Parameters
    ----------
    path : The .png file.
    cell_size : One number or (dx, dy). [m]
    z_scale : Height per grey level. [m]
    z_offset : Height of grey level 0. [m]
    nodata : A grey level (before scaling) that means "no data", e.g. 0.
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger images, checked on the header before decoding.
    """
    from PIL import Image

    path = Path(path)
    max_cells = _check_max_cells(max_cells)
    if cell_size is None:
        raise TerrainError(f"{path}: 'cell_size' [m] is required for PNG heightmaps (a PNG has no scale)")
    if z_scale is None:
        raise TerrainError(f"{path}: 'z_scale' [m per grey level] is required for PNG heightmaps")
    z_scale = _check_scale("z_scale", z_scale, positive=True)
    z_offset = _check_scale("z_offset", z_offset, positive=False)
    if nodata is not None and not _real(nodata):
        raise TerrainError(f"'nodata' must be a grey level (a number) or None: {nodata!r}")
    name = path.stem if name is None else name
    with _about(path):
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        try:
            im = Image.open(path)
        except Image.DecompressionBombError as exc:
            with open(path, "rb") as fh:  # name the declared size and max_cells, as the other formats do
                head = fh.read(24)
            if head[12:16] == b"IHDR":
                ncols, nrows = (int.from_bytes(head[i:i + 4], "big") for i in (16, 20))
                _check_size(path, nrows, ncols, max_cells)
            raise TerrainError(f"{path}: the image is too large to decode safely: {exc}") from None
        with im:
            if im.format != "PNG":
                raise TerrainError(f"{path}: not a PNG file (Pillow reads it as {im.format!r})")
            ncols, nrows = im.size
            _check_size(path, nrows, ncols, max_cells)
            if im.mode not in ("L", "I;16", "I;16B", "I;16L", "I"):
                raise TerrainError(
                    f"{path}: the PNG must be 8- or 16-bit greyscale (mode 'L' or 'I;16'), not mode {im.mode!r}; "
                    "convert colour images to greyscale first"
                )
            im.load()
            levels = np.asarray(im).astype(np.float64)
        if levels.shape != (nrows, ncols):
            raise TerrainError(f"{path}: decoded {levels.shape}, header says {(nrows, ncols)}")
        heights = levels * z_scale + z_offset
        if nodata is not None:
            heights[levels == nodata] = np.nan
        return Terrain(heights, cell_size, name=name)


def load_npy(path, *, cell_size=None, nodata=None, transform=None, crs=None, name: str | None = None,
             max_cells: int = MAX_CELLS) -> Terrain:
    """Load a 2-D height array from .npy (never unpickling: object arrays are refused).

    Parameters
    ----------
    path : The .npy file.
    cell_size : Required unless ``transform`` is given (then it is derived from it). [m]
    nodata, transform, crs : As for :class:`Terrain`.
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger arrays, checked on the header (memory-mapped) before loading.
    """
    path = Path(path)
    max_cells = _check_max_cells(max_cells)
    name = path.stem if name is None else name
    with _about(path):
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        with open(path, "rb") as fh:
            if fh.read(6) != b"\x93NUMPY":
                raise TerrainError(f"{path}: not a .npy file (no NumPy magic number)")
            fh.seek(0)
            shape, _, dtype = _npy_header(fh)
        if dtype.hasobject:
            raise TerrainError(
                f"{path}: object arrays and pickled data are refused (allow_pickle=False): dtype {dtype}"
            )
        if len(shape) != 2:
            raise TerrainError(f"{path}: 'heights' must be a 2-D array: shape {shape}")
        _check_size(path, *shape, max_cells)  # on the header: before the data are mapped or read
        try:
            mapped = np.load(path, mmap_mode="r", allow_pickle=False)
        except ValueError as exc:
            if "pickle" in str(exc) or "Python objects" in str(exc) or "object" in str(exc):
                raise TerrainError(
                    f"{path}: object arrays and pickled data are refused (allow_pickle=False): {exc}"
                ) from exc
            raise
        if not isinstance(mapped, np.ndarray):
            raise TerrainError(f"{path}: not a single .npy array (got {type(mapped).__name__})")
        if mapped.ndim != 2:
            raise TerrainError(f"{path}: 'heights' must be a 2-D array: shape {mapped.shape}")
        _check_size(path, *mapped.shape, max_cells)
        if mapped.dtype.kind not in "iuf":
            raise TerrainError(f"{path}: 'heights' must be a real-valued array: dtype {mapped.dtype}")
        heights = np.array(mapped, dtype=np.float64)
        del mapped
        if cell_size is None:
            if transform is None:
                raise TerrainError(f"{path}: 'cell_size' [m] is required for .npy heightmaps")
            t = _transform_tuple(transform)
            cell_size = (t[0], -t[4])
        return Terrain(heights, cell_size, nodata=nodata, transform=transform, crs=crs, name=name)


def _npy_header(fh) -> tuple[tuple[int, ...], bool, np.dtype]:
    """(shape, fortran_order, dtype) of the .npy stream ``fh``, read from its header alone."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    return np.lib.format.read_array_header_2_0(fh)


def _npz_member_shape(archive: zipfile.ZipFile, member: str) -> tuple[tuple[int, ...], np.dtype]:
    with archive.open(member) as fh:
        shape, _, dtype = _npy_header(fh)
    return shape, dtype


def _npz_string(value: np.ndarray, key: str) -> str:
    if value.ndim != 0 or value.dtype.kind not in "US":
        raise TerrainError(f"'{key}' must be a string: dtype {value.dtype}, shape {value.shape}")
    item = value.item()
    return item.decode() if isinstance(item, bytes) else str(item)


def _npz_scalar(value: np.ndarray, key: str) -> float:
    if value.size != 1 or value.dtype.kind not in "iuf":
        raise TerrainError(f"'{key}' must be a single number: dtype {value.dtype}, shape {value.shape}")
    return float(value.ravel()[0])


def load_npz(path, *, name: str | None = None, max_cells: int = MAX_CELLS) -> Terrain:
    """Load a terrain from .npz (as written by :func:`save_terrain`; never unpickling).

    Keys: ``heights`` (required, 2-D [m]); ``cell_size`` (a number or (dx, dy) [m]; required unless ``transform``
    is given); optional ``nodata``, ``transform`` (6 numbers), ``crs`` (string), ``name`` (string), per-cell
    ``mu`` and ``k_s``, or ``classes`` with ``legend_json`` (a JSON string ``{"class": {"mu", "k_s", "name"}}``).
    Unknown keys are refused.

    Parameters
    ----------
    path : The .npz file.
    name : Label; defaults to the file's ``name`` entry, else its stem.
    max_cells : Refuse larger arrays, checked on the members' headers before loading them.
    """
    path = Path(path)
    max_cells = _check_max_cells(max_cells)
    with _about(path):
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        if not zipfile.is_zipfile(path):
            raise TerrainError(f"{path}: not an .npz (zip) archive")
        with np.load(path, allow_pickle=False) as npz:
            keys = set(npz.files)
            unknown = sorted(keys - set(_NPZ_KEYS))
            if unknown:
                raise TerrainError(f"{path}: unknown key(s) {unknown}; valid: {list(_NPZ_KEYS)}")
            if "heights" not in keys:
                raise TerrainError(f"{path}: the archive has no 'heights' array; keys: {sorted(keys)}")
            for key in ("heights", "mu", "k_s", "classes"):
                if key in keys:
                    shape, dtype = _npz_member_shape(npz.zip, key + ".npy")
                    if dtype.hasobject:
                        raise TerrainError(f"{path}: '{key}' is an object array; pickled data are refused")
                    if len(shape) != 2:
                        raise TerrainError(f"{path}: '{key}' must be a 2-D array: shape {shape}")
                    _check_size(path, *shape, max_cells)
            data = {key: npz[key] for key in keys}
        kwargs: dict[str, Any] = {}
        if "nodata" in data:
            kwargs["nodata"] = _npz_scalar(data["nodata"], "nodata")
        if "transform" in data:
            kwargs["transform"] = tuple(np.asarray(data["transform"], dtype=float).ravel().tolist())
        if "crs" in data:
            kwargs["crs"] = _npz_string(data["crs"], "crs")
        for key in ("mu", "k_s", "classes"):
            if key in data:
                kwargs[key] = data[key]
        if "legend_json" in data:
            text = _npz_string(data["legend_json"], "legend_json")
            try:
                kwargs["legend"] = json.loads(text)
            except json.JSONDecodeError as exc:
                raise TerrainError(f"'legend_json' is not valid JSON: {exc}") from None
        if "cell_size" in data:
            cell_size = data["cell_size"].tolist()
        elif "transform" in kwargs:
            t = _transform_tuple(kwargs["transform"])
            cell_size = (t[0], -t[4])
        else:
            raise TerrainError(f"{path}: the archive needs 'cell_size' or 'transform'")
        if name is None:
            name = _npz_string(data["name"], "name") if "name" in data else path.stem
        return Terrain(data["heights"], cell_size, name=name, **kwargs)


_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "dx", "dy",
             "nodata_value")


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


_ASC_CHUNK = 1 << 18


def _asc_values(fh, count: int, path: Path) -> np.ndarray:
    """The whitespace-separated numbers after an .asc header, into one array of ``count`` float64 (already
    checked against max_cells), read in 1 MiB pieces: memory stays ~8 bytes per declared cell plus one piece,
    however long the file (``np.loadtxt`` held ~25x the text). More values than declared stop the reading with
    TerrainError; fewer give a shorter array (the caller names both counts)."""
    out = np.empty(count, dtype=np.float64)
    n = 0
    tail = ""
    while True:
        chunk = fh.read(_ASC_CHUNK)
        text = tail + chunk
        if chunk:
            cut = max(text.rfind(" "), text.rfind("\n"), text.rfind("\t"), text.rfind("\r"))
            if cut < 0:  # one token longer than a piece: no number is that long
                if len(text) > 2 * _ASC_CHUNK:
                    raise TerrainError(f"{path}: a data value is longer than {2 * _ASC_CHUNK} characters")
                tail = text
                continue
            text, tail = text[:cut], text[cut:]
        else:
            tail = ""
        tokens = text.split()
        if tokens:
            if n + len(tokens) > count:
                raise TerrainError(f"{path}: the data have more than the ncols * nrows = {count} values the header "
                                   "declares")
            try:
                out[n:n + len(tokens)] = np.array(tokens, dtype=np.float64)
            except ValueError:
                bad = next(t for t in tokens if not _is_number(t))
                raise TerrainError(f"{path}: could not be read: the data must be numbers: {bad[:40]!r}") from None
            n += len(tokens)
        if not chunk:
            return out[:n]


def load_asc(path, *, crs=None, name: str | None = None, max_cells: int = MAX_CELLS) -> Terrain:
    """Load an ESRI ASCII grid (.asc), parsed strictly.

    The header (case-insensitive keys, one per line) must give ``ncols``, ``nrows``, ``xllcorner`` or
    ``xllcenter``, ``yllcorner`` or ``yllcenter``, and ``cellsize`` or both ``dx`` and ``dy``; ``NODATA_value``
    is optional. Data follow, row 0 first (north); their count must equal ncols * nrows. The transform follows
    from the header. The format has no CRS (a .prj sidecar is not read): pass ``crs`` to record one.

    Parameters
    ----------
    path : The .asc file.
    crs : The grid's metric CRS, if known.
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger grids, checked on the header before reading the data.
    """
    path = Path(path)
    max_cells = _check_max_cells(max_cells)
    name = path.stem if name is None else name
    with _about(path):
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        with open(path, "r", encoding="ascii", errors="strict") as fh:
            header: dict[str, str] = {}
            data_start = None
            while True:
                pos = fh.tell()
                line = fh.readline()
                if not line:
                    break
                tokens = line.split()
                if not tokens:
                    continue
                if not tokens[0][0].isalpha() or tokens[0].lower() not in _ASC_KEYS and _is_number(tokens[0]):
                    data_start = pos  # data, also a first value 'nan' or 'inf'
                    break
                key = tokens[0].lower()
                if key not in _ASC_KEYS:
                    raise TerrainError(f"{path}: unknown .asc header key {tokens[0]!r}; valid: {list(_ASC_KEYS)}")
                if len(tokens) != 2:
                    raise TerrainError(f"{path}: header line must be 'key value': {line.strip()!r}")
                if key in header:
                    raise TerrainError(f"{path}: header key {tokens[0]!r} given twice")
                header[key] = tokens[1]
                if len(header) > len(_ASC_KEYS):
                    break

            def number(key, kind=float):
                text = header[key]
                try:
                    return kind(text)
                except ValueError:
                    raise TerrainError(f"{path}: header '{key}' must be {kind.__name__}: {text!r}") from None

            for key in ("ncols", "nrows"):
                if key not in header:
                    raise TerrainError(f"{path}: the .asc header has no '{key}'")
            ncols, nrows = number("ncols", int), number("nrows", int)
            for axis in ("x", "y"):
                given = [k for k in (f"{axis}llcorner", f"{axis}llcenter") if k in header]
                if len(given) != 1:
                    raise TerrainError(
                        f"{path}: the header needs exactly one of '{axis}llcorner' and '{axis}llcenter': {given}"
                    )
            if "cellsize" in header and ("dx" in header or "dy" in header):
                raise TerrainError(f"{path}: give 'cellsize' or 'dx' and 'dy', not both")
            if "cellsize" in header:
                dx = dy = number("cellsize")
            elif "dx" in header and "dy" in header:
                dx, dy = number("dx"), number("dy")
            else:
                raise TerrainError(f"{path}: the header needs 'cellsize' (or both 'dx' and 'dy')")
            if not (math.isfinite(dx) and dx > 0 and math.isfinite(dy) and dy > 0):
                raise TerrainError(f"{path}: 'cellsize' must be finite and > 0: ({dx!r}, {dy!r})")
            _check_size(path, nrows, ncols, max_cells)
            x0 = number("xllcorner") if "xllcorner" in header else number("xllcenter") - 0.5 * dx
            y0 = number("yllcorner") if "yllcorner" in header else number("yllcenter") - 0.5 * dy
            if not (math.isfinite(x0) and math.isfinite(y0)):
                raise TerrainError(f"{path}: the lower-left corner must be finite: ({x0!r}, {y0!r})")
            nodata = number("nodata_value") if "nodata_value" in header else None
            if data_start is None:
                raise TerrainError(f"{path}: the file has a header but no data")
            fh.seek(data_start)
            values = _asc_values(fh, nrows * ncols, path)
        if values.size != nrows * ncols:
            raise TerrainError(
                f"{path}: the header declares ncols * nrows = {ncols} * {nrows} = {ncols * nrows} values, the data "
                f"have {values.size}"
            )
        heights = values.reshape(nrows, ncols)
        transform = (dx, 0.0, x0, 0.0, -dy, y0 + nrows * dy)
        return Terrain(heights, (dx, dy), transform=transform, crs=crs, nodata=nodata, name=name)


# --------------------------------------------------------------------------------------------------------------
# Writers


def save_terrain(terrain: Terrain, path) -> None:
    """Write a terrain to .npz (every layer, the legend as JSON, no pickle) or .tif (heights only), atomically.

    A .tif gets band 1 as float64 with the terrain's transform (the implied one when it has none), CRS and nodata
    (NaN when the terrain has NaN cells but no nodata value). A .tif cannot hold the surface layers: saving a
    terrain that has them to .tif raises TerrainError (use .npz).
    """
    if not isinstance(terrain, Terrain):
        raise TerrainError(f"'terrain' must be a Terrain: {type(terrain).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        arrays: dict[str, np.ndarray] = {
            "heights": terrain.heights,
            "cell_size": np.array(terrain.cell_size),
        }
        if terrain.transform is not None:
            arrays["transform"] = np.array(terrain.transform)
        if terrain.crs is not None:
            arrays["crs"] = np.array(terrain.crs)
        if terrain.nodata is not None:
            arrays["nodata"] = np.array(terrain.nodata)
        if terrain.name is not None:
            arrays["name"] = np.array(terrain.name)
        if terrain.mu is not None:
            arrays["mu"] = terrain.mu
            arrays["k_s"] = terrain.k_s
        if terrain.classes is not None:
            arrays["classes"] = terrain.classes
            legend = {str(k): dict(v) for k, v in terrain.legend.items()}
            arrays["legend_json"] = np.array(json.dumps(legend, sort_keys=True))

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

    elif suffix in (".tif", ".tiff"):
        if terrain.has_surface_layers:
            raise TerrainError(f"{path}: a GeoTIFF holds heights only; save terrains with surface layers as .npz")
        import rasterio
        from affine import Affine

        nodata = terrain.nodata
        if nodata is None and np.isnan(terrain.heights).any():
            nodata = float("nan")

        def write(tmp):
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

    else:
        raise TerrainError(f"{path}: save_terrain writes .npz or .tif, not {path.suffix!r}")
    with _about(path, "could not be written"):
        atomic_write(path, write)
