"""The terrain file formats by suffix (:data:`FORMATS`), and :func:`load_terrain` / :func:`save_terrain`, which
dispatch on a file's suffix through it."""

from __future__ import annotations

import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import TerrainError
from ..samples import terrain_source
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike
from .asc import load_asc
from .geotiff import load_geotiff, save_geotiff
from .npy import load_npy
from .npz import load_npz, save_npz
from .png import load_png

__all__ = ["Format", "FORMATS", "load_terrain", "save_terrain"]


@dataclass(frozen=True)
class Format:
    """One terrain file format: the suffixes that select it, its loader's options, its loader and its writer.

    Parameters
    ----------
    name : What the format is called, e.g. ``"GeoTIFF"``.
    suffixes : The lower-case file suffixes that select it, with their dot: ``(".tif", ".tiff")``.
    load : ``load(path, *, max_cells, **options) -> Terrain``.
    options : The keyword options ``load`` takes besides ``max_cells``; :func:`load_terrain` refuses others.
    save : ``save(terrain, path)``, or None when hexcot does not write the format.
    required : Groups of options of which ``load`` needs at least one whatever the file holds, e.g.
        ``(("cell_size", "transform"),)`` for .npy; front ends (the service's upload form) check them up front.
        Options a file may or may not need (a .tif's ``cell_size``) are not listed.
    """

    name: str
    suffixes: tuple[str, ...]
    load: Callable[..., Terrain]
    options: tuple[str, ...]
    save: Callable[[Terrain, PathLike], None] | None = None
    required: tuple[tuple[str, ...], ...] = ()

    def __post_init__(self):
        for suffix in self.suffixes:
            if not (suffix.startswith(".") and suffix == suffix.lower()):
                raise ValueError(f"'suffixes' must be lower-case and start with '.': {suffix!r}")
        for group in self.required:
            if not set(group) <= set(self.options):
                raise ValueError(f"'required' must name options of the format: {group!r} not in {self.options!r}")


_ALL = (
    Format(
        "GeoTIFF",
        (".tif", ".tiff"),
        load_geotiff,
        ("z_scale", "cell_size", "band", "resampling", "classes", "legend", "name"),
        save=save_geotiff,
    ),
    Format(
        "PNG heightmap",
        (".png",),
        load_png,
        ("cell_size", "z_scale", "z_offset", "nodata", "name"),
        required=(("cell_size",), ("z_scale",)),
    ),
    Format(
        "NumPy array",
        (".npy",),
        load_npy,
        ("cell_size", "nodata", "transform", "crs", "name"),
        required=(("cell_size", "transform"),),
    ),
    Format("NumPy archive", (".npz",), load_npz, ("name",), save=save_npz),
    Format("ESRI ASCII grid", (".asc",), load_asc, ("crs", "resampling", "classes", "legend", "name")),
)

FORMATS: Mapping[str, Format] = types.MappingProxyType({s: fmt for fmt in _ALL for s in fmt.suffixes})
"""The terrain formats by lower-case suffix: .asc, .npy, .npz, .png, .tif and .tiff (read-only)."""


def load_terrain(path: PathLike, *, max_cells: int = MAX_CELLS, **options: Any) -> Terrain:
    """Load a terrain file, choosing the loader by its suffix (.tif/.tiff, .png, .npy, .npz, .asc).

    Parameters
    ----------
    path : The file, or the name of a sample terrain (:data:`hexcot.planner.SAMPLES`; a file of that name wins);
        its suffix (any case) selects the format in :data:`FORMATS`.
    max_cells : Refuse grids whose declared rows x cols exceed this, before reading their data; an integer >= 4.
        [cells]
    **options : Passed to the format's loader (see :func:`~hexcot.planner.io.load_geotiff`,
        :func:`~hexcot.planner.io.load_png`, :func:`~hexcot.planner.io.load_npy`,
        :func:`~hexcot.planner.io.load_npz`, :func:`~hexcot.planner.io.load_asc`).

    Returns
    -------
    Terrain
        Heights [m] and whatever georeferencing and surface layers the file (and the options) give.

    Raises
    ------
    TerrainError
        For no such file nor sample terrain, an unsupported suffix, an option the format does not take, or a
        file the loader refuses; the message starts with the file's path.

    Examples
    --------
    >>> load_terrain("cone_hill").shape
    (121, 121)
    """
    path = terrain_source(path)
    suffix = path.suffix.lower()
    fmt = FORMATS.get(suffix)
    if fmt is None:
        raise TerrainError(f"{path}: unsupported terrain suffix {path.suffix!r}; supported: {sorted(FORMATS)}")
    unknown = sorted(set(options) - set(fmt.options))
    if unknown:
        raise TerrainError(f"{path}: unknown option(s) {unknown} for {suffix} files; valid: {sorted(fmt.options)}")
    return fmt.load(path, max_cells=max_cells, **options)


def save_terrain(terrain: Terrain, path: PathLike) -> None:
    """Write a terrain to .npz (every layer, the legend as JSON, no pickle) or .tif (heights only), atomically.

    A .tif gets band 1 as float64 with the terrain's transform (the implied one when it has none), CRS and nodata
    (NaN when the terrain has NaN cells but no nodata value). A .tif cannot hold the surface layers: saving a
    terrain that has them to .tif raises TerrainError (use .npz).

    Parameters
    ----------
    terrain : The terrain to write.
    path : The file; its suffix (any case) selects the writer: .npz, .tif or .tiff. It is replaced if it exists,
        and never left half-written.

    Raises
    ------
    TerrainError
        For something other than a Terrain, a suffix hexcot does not write, surface layers bound for a .tif, or
        a file that cannot be written.
    """
    if not isinstance(terrain, Terrain):
        raise TerrainError(f"'terrain' must be a Terrain: {type(terrain).__name__}")
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None or fmt.save is None:
        writable = " or ".join(sorted({f.suffixes[0] for f in FORMATS.values() if f.save is not None}))
        raise TerrainError(f"{path}: save_terrain writes {writable}, not {path.suffix!r}")
    fmt.save(terrain, path)
