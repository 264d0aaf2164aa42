"""What every terrain loader and writer starts with: argument checks, the file's existence, the size it declares
against ``max_cells``, error messages that name the file, z scaling, and atomic writes."""

from __future__ import annotations

import math
import os
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from hexcot.costmodel.util import atomic_write, check_number

from ..errors import TerrainError
from ..terrain import _transform_tuple

PathLike = str | os.PathLike[str]
"""What the loaders and writers accept as a file name."""


class about:
    """Context manager: re-raise a TerrainError (or a reader's own error) with the file named in front.

    Parameters
    ----------
    path : The file the errors are about.
    what : What failed, for a reader's own error (OSError, ValueError, ...): "could not be read" or
        "could not be written".
    """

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
            # the prefix names the file: a reader's message that names it again ("'x.tif' not recognized") says
            # "the file" instead, so that a message names it once
            detail = detail.replace(f"'{self.path}'", "the file").replace(str(self.path), "the file")
            raise TerrainError(f"{prefix}{self.what}: {type(exc).__name__}: {detail}") from exc
        return False


def start(path: PathLike, max_cells: object) -> tuple[Path, int]:
    """A loader's first line: ``path`` as a Path and ``max_cells`` checked (an integer >= 4)."""
    return Path(path), int(check_number("max_cells", max_cells, integer=True, ge=4, error=TerrainError))


@contextmanager
def reading(path: Path) -> Iterator[None]:
    """Around a loader's reading: the file must exist, and every error raised inside names it (see :class:`about`)."""
    with about(path):
        if not path.is_file():
            raise TerrainError(f"{path}: no such file")
        yield


def check_size(path: Path, nrows: int, ncols: int, max_cells: int) -> None:
    """Refuse a grid that declares no rows or columns, or more than ``max_cells`` cells, before its data are read."""
    if nrows < 1 or ncols < 1:
        raise TerrainError(f"{path}: the grid must have rows and columns: {nrows} x {ncols}")
    if nrows * ncols > max_cells:
        raise TerrainError(
            f"{path}: the grid declares {nrows} x {ncols} = {nrows * ncols} cells, more than max_cells = {max_cells}"
        )


def check_z_scale(z_scale: object) -> float:
    """``z_scale`` [m per file unit] as a float; TerrainError unless it is a finite number > 0."""
    return check_number("z_scale", z_scale, gt=0, error=TerrainError)


def scaled(heights: np.ndarray, nodata: float | None, z_scale: float, z_offset: float = 0.0) -> np.ndarray:
    """``heights * z_scale + z_offset`` on the cells that are not ``nodata`` (so the nodata value keeps its meaning).

    Parameters
    ----------
    heights : The file's values. [file unit]
    nodata : The value meaning "no data" (None or NaN: every cell is scaled; NaN stays NaN). [file unit]
    z_scale : Height per file unit. [m]
    z_offset : Height of the value 0. [m]

    Returns
    -------
    The heights [m]: ``heights`` itself when the scaling is the identity, else a new array.
    """
    if z_scale == 1.0 and z_offset == 0.0:
        return heights
    valid = np.ones(heights.shape, bool) if nodata is None or math.isnan(nodata) else heights != nodata
    out = heights.copy()
    out[valid] = heights[valid] * z_scale + z_offset
    return out


def cell_size_of(transform: object) -> tuple[float, float]:
    """The (dx, dy) [m] a north-up transform implies: ``(a, -e)`` (TerrainError for a bad transform)."""
    t = _transform_tuple(transform)
    return t[0], -t[4]


def write_atomically(path: Path, write: Callable[[str], object]) -> None:
    """``write(tmp)`` on a temporary name beside ``path``, then renamed over it; errors name ``path``."""
    with about(path, "could not be written"):
        atomic_write(path, write)
