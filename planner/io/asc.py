"""ESRI ASCII grids (.asc), parsed strictly and read in pieces (memory ~8 bytes per declared cell), with the CRS of
a sibling .prj (WKT); geographic ones are reprojected to UTM as GeoTIFFs are."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, check_size, reading, start
from ._georef import DEFAULT_RESAMPLING, Grid, check_not_degrees, check_resampling, finish

__all__ = ["ASC_KEYS", "PRJ_MAX_BYTES", "load_asc", "prj_path", "parse_crs"]

PRJ_MAX_BYTES = 65536
"""The largest .prj sidecar read [bytes] (a WKT CRS is well under 4 KiB)."""

ASC_KEYS = (
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "dx",
    "dy",
    "nodata_value",
)
"""The header keys an .asc file may have (case-insensitive); any other is refused."""


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


_CHUNK = 1 << 18


def _values(fh: TextIO, count: int, path: Path) -> np.ndarray:
    """The whitespace-separated numbers after an .asc header, into one array of ``count`` float64 (already
    checked against max_cells), read in pieces of 256 Ki characters: memory stays ~8 bytes per declared cell plus
    one piece, however long the file (``np.loadtxt`` held ~25x the text). More values than declared stop the
    reading with TerrainError; fewer give a shorter array (the caller names both counts)."""
    out = np.empty(count, dtype=np.float64)
    n = 0
    tail = ""
    while True:
        chunk = fh.read(_CHUNK)
        text = tail + chunk
        if chunk:
            cut = max(text.rfind(" "), text.rfind("\n"), text.rfind("\t"), text.rfind("\r"))
            if cut < 0:  # one token longer than a piece: no number is that long
                if len(text) > 2 * _CHUNK:
                    raise TerrainError(f"{path}: a data value is longer than {2 * _CHUNK} characters")
                tail = text
                continue
            text, tail = text[:cut], text[cut:]
        else:
            tail = ""
        tokens = text.split()
        if tokens:
            if n + len(tokens) > count:
                raise TerrainError(
                    f"{path}: the data have more than the ncols * nrows = {count} values the header declares"
                )
            try:
                out[n : n + len(tokens)] = np.array(tokens, dtype=np.float64)
            except ValueError:
                bad = next(t for t in tokens if not _is_number(t))
                raise TerrainError(f"{path}: could not be read: the data must be numbers: {bad[:40]!r}") from None
            n += len(tokens)
        if not chunk:
            return out[:n]


def prj_path(path: Path) -> Path | None:
    """The .prj sidecar of ``path`` (same stem, suffix .prj or .PRJ), or None."""
    for suffix in (".prj", ".PRJ"):
        candidate = path.with_suffix(suffix)
        if candidate.is_file():
            return candidate
    return None


def parse_crs(text: str, what: str) -> Any:  # a rasterio.crs.CRS (rasterio is imported lazily)
    """A rasterio CRS from a user's text: 'EPSG:4326', a PROJ string, or WKT (OGC or ESRI, as in .prj files);
    TerrainError naming ``what`` otherwise."""
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    if not isinstance(text, str) or not text.strip():
        raise TerrainError(f"{what} must be a CRS (e.g. 'EPSG:32614', or WKT): {text!r}")
    try:
        return CRS.from_user_input(" ".join(text.split()))
    except (CRSError, ValueError) as exc:
        raise TerrainError(f"{what} is not a CRS rasterio understands: {text[:200]!r} ({exc})") from None


def _read_prj(path: Path):
    with reading(path):
        if path.stat().st_size > PRJ_MAX_BYTES:
            raise TerrainError(f"{path}: a .prj must be at most {PRJ_MAX_BYTES} bytes")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise TerrainError(f"{path}: a .prj must be text (WKT)") from None
        return parse_crs(text, f"{path}: the .prj")


def load_asc(
    path: PathLike,
    *,
    crs: str | None = None,
    resampling: str = DEFAULT_RESAMPLING,
    classes: PathLike | None = None,
    legend: PathLike | Mapping | None = None,
    name: str | None = None,
    max_cells: int = MAX_CELLS,
) -> Terrain:
    """Load an ESRI ASCII grid (.asc), parsed strictly, with its CRS.

    The header (case-insensitive keys, one per line) must give ``ncols``, ``nrows``, ``xllcorner`` or
    ``xllcenter``, ``yllcorner`` or ``yllcenter``, and ``cellsize`` or both ``dx`` and ``dy``; ``NODATA_value``
    is optional. Data follow, row 0 first (north); their count must equal ncols * nrows. The transform follows
    from the header. The CRS is ``crs`` if given, else the sibling .prj's (same stem; WKT, OGC or ESRI dialect),
    else none. A GEOGRAPHIC CRS (degrees) is reprojected to UTM exactly as :func:`load_geotiff` does. Without a
    CRS the grid is taken to be in metres, unless its cells and bounds look like degrees and its slopes read as
    metres would be absurd (a tenth of them over 89.4 deg): that is refused, asking for the CRS.

    Parameters
    ----------
    path : The .asc file; heights [m], lower-left corner and cell sizes (the CRS's units) in its header.
    crs : The grid's CRS, e.g. ``'EPSG:32614'`` or ``'EPSG:4326'`` or WKT; overrides a .prj (as gdal's
        ``-a_srs`` does).
    resampling : For the reprojection of a geographic grid: ``"nearest"``, ``"bilinear"`` (default), ``"cubic"``.
    classes, legend : An aligned GeoTIFF class raster and its legend, as for :func:`load_geotiff`.
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger grids, checked on the header before reading the data. [cells]

    Returns
    -------
    Terrain
        The heights with the header's transform and CRS (or the reprojection's).

    Raises
    ------
    TerrainError
        For a missing or non-ASCII file, a bad header, too many cells, or a data count that does not match the
        header; the message names the file.
    """
    path, max_cells = start(path, max_cells)
    name = path.stem if name is None else name
    resampling = check_resampling(resampling)
    if crs is not None:
        src_crs = parse_crs(crs, "'crs'")
    else:
        prj = prj_path(path) if path.is_file() else None
        src_crs = _read_prj(prj) if prj is not None else None
    with reading(path):
        with open(path, encoding="ascii", errors="strict") as fh:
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
                if not tokens[0][0].isalpha() or tokens[0].lower() not in ASC_KEYS and _is_number(tokens[0]):
                    data_start = pos  # data, also a first value 'nan' or 'inf'
                    break
                key = tokens[0].lower()
                if key not in ASC_KEYS:
                    raise TerrainError(f"{path}: unknown .asc header key {tokens[0]!r}; valid: {list(ASC_KEYS)}")
                if len(tokens) != 2:
                    raise TerrainError(f"{path}: header line must be 'key value': {line.strip()!r}")
                if key in header:
                    raise TerrainError(f"{path}: header key {tokens[0]!r} given twice")
                header[key] = tokens[1]
                if len(header) > len(ASC_KEYS):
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
            check_size(path, nrows, ncols, max_cells)
            x0 = number("xllcorner") if "xllcorner" in header else number("xllcenter") - 0.5 * dx
            y0 = number("yllcorner") if "yllcorner" in header else number("yllcenter") - 0.5 * dy
            if not (math.isfinite(x0) and math.isfinite(y0)):
                raise TerrainError(f"{path}: the lower-left corner must be finite: ({x0!r}, {y0!r})")
            nodata = number("nodata_value") if "nodata_value" in header else None
            if data_start is None:
                raise TerrainError(f"{path}: the file has a header but no data")
            fh.seek(data_start)
            values = _values(fh, nrows * ncols, path)
        if values.size != nrows * ncols:
            raise TerrainError(
                f"{path}: the header declares ncols * nrows = {ncols} * {nrows} = {ncols * nrows} values, the data "
                f"have {values.size}"
            )
        heights = values.reshape(nrows, ncols)
        transform = (dx, 0.0, x0, 0.0, -dy, y0 + nrows * dy)
        grid = Grid(heights, transform, src_crs, nodata)
        check_not_degrees(
            path, grid, "a .prj file beside it (same name; upload field 'prj'), or 'crs' (e.g. 'EPSG:4326'; CLI --crs)"
        )
        return finish(
            path,
            grid,
            resampling=resampling,
            classes=classes,
            legend=legend,
            name=name,
            max_cells=max_cells,
        )
