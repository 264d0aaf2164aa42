"""NumPy .npy height arrays, read without unpickling (object arrays are refused), size checked on the header."""

from __future__ import annotations

from typing import IO

import numpy as np

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, cell_size_of, check_size, reading, start

__all__ = ["load_npy"]


def npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    """(shape, fortran_order, dtype) of the .npy stream ``fh``, read from its header alone."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    return np.lib.format.read_array_header_2_0(fh)


def load_npy(
    path: PathLike,
    *,
    cell_size: float | tuple[float, float] | None = None,
    nodata: float | None = None,
    transform: tuple[float, ...] | None = None,
    crs: str | None = None,
    name: str | None = None,
    max_cells: int = MAX_CELLS,
) -> Terrain:
    """Load a 2-D height array from .npy (never unpickling: object arrays are refused).

    Parameters
    ----------
    path : The .npy file of heights. [m]
    cell_size : One number or (dx, dy); required unless ``transform`` is given (then it is derived from it). [m]
    nodata : Height value meaning "no data" (impassable). [m]
    transform : Affine pixel-corner transform ``(a, b, c, d, e, f)``, north-up, as for :class:`Terrain`. [m]
    crs : The grid's metric CRS, e.g. ``'EPSG:32614'``.
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger arrays, checked on the header (memory-mapped) before loading. [cells]

    Returns
    -------
    Terrain
        The heights with the given georeferencing.

    Raises
    ------
    TerrainError
        For a missing, non-.npy, object, non-2-D or too large array, or bad options; the message names the file.
    """
    path, max_cells = start(path, max_cells)
    name = path.stem if name is None else name
    with reading(path):
        with open(path, "rb") as fh:
            if fh.read(6) != b"\x93NUMPY":
                raise TerrainError(f"{path}: not a .npy file (no NumPy magic number)")
            fh.seek(0)
            shape, _, dtype = npy_header(fh)
        if dtype.hasobject:
            raise TerrainError(
                f"{path}: object arrays and pickled data are refused (allow_pickle=False): dtype {dtype}"
            )
        if len(shape) != 2:
            raise TerrainError(f"{path}: 'heights' must be a 2-D array: shape {shape}")
        check_size(path, shape[0], shape[1], max_cells)  # on the header: before the data are mapped or read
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
        check_size(path, mapped.shape[0], mapped.shape[1], max_cells)
        if mapped.dtype.kind not in "iuf":
            raise TerrainError(f"{path}: 'heights' must be a real-valued array: dtype {mapped.dtype}")
        heights = np.array(mapped, dtype=np.float64)
        del mapped
        if cell_size is None:
            if transform is None:
                raise TerrainError(f"{path}: 'cell_size' [m] is required for .npy heightmaps")
            cell_size = cell_size_of(transform)
        # Terrain takes one number as (dx, dx): its field's annotation is the normalised pair
        return Terrain(
            heights,
            cell_size,
            nodata=nodata,
            transform=transform,
            crs=crs,
            name=name,
        )
