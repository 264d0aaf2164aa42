"""8- or 16-bit greyscale PNG heightmaps through Pillow: height = grey level * z_scale + z_offset."""

from __future__ import annotations

import numpy as np

from hexcot.costmodel.util import check_number, is_real

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, check_size, check_z_scale, reading, start

__all__ = ["load_png"]


def load_png(
    path: PathLike,
    *,
    cell_size: float | tuple[float, float] | None = None,
    z_scale: float | None = None,
    z_offset: float = 0.0,
    nodata: float | None = None,
    name: str | None = None,
    max_cells: int = MAX_CELLS,
) -> Terrain:
    """Load an 8- or 16-bit greyscale PNG heightmap: height = grey level * z_scale + z_offset.

    A PNG carries neither a horizontal nor a vertical scale, so both ``cell_size`` and ``z_scale`` are REQUIRED
    (no default is safe: 1 m per grey level would turn a 16-bit image into a 65 km mountain). Colour or palette
    images are refused (convert them to greyscale yourself, choosing the mapping). The grid uses the
    no-transform convention.

    Parameters
    ----------
    path : The .png file.
    cell_size : One number or (dx, dy). Required. [m]
    z_scale : Height per grey level; finite and > 0. Required. [m]
    z_offset : Height of grey level 0; finite. [m]
    nodata : A grey level (before scaling) that means "no data", e.g. 0; such cells become NaN. [grey level]
    name : Label; defaults to the file's stem.
    max_cells : Refuse larger images, checked on the header before decoding. [cells]

    Returns
    -------
    Terrain
        Heights [m] without a transform or CRS.

    Raises
    ------
    TerrainError
        For a missing option, a missing, unreadable, colour or too large image; the message names the file.
    """
    from PIL import Image

    path, max_cells = start(path, max_cells)
    if cell_size is None:
        raise TerrainError(f"{path}: 'cell_size' [m] is required for PNG heightmaps (a PNG has no scale)")
    if z_scale is None:
        raise TerrainError(f"{path}: 'z_scale' [m per grey level] is required for PNG heightmaps")
    z_scale = check_z_scale(z_scale)
    z_offset = check_number("z_offset", z_offset, error=TerrainError)
    if nodata is not None and not is_real(nodata):
        raise TerrainError(f"'nodata' must be a grey level (a number) or None: {nodata!r}")
    name = path.stem if name is None else name
    with reading(path):
        try:
            im = Image.open(path)
        except Image.DecompressionBombError as exc:
            with open(path, "rb") as fh:  # name the declared size and max_cells, as the other formats do
                head = fh.read(24)
            if head[12:16] == b"IHDR":
                ncols, nrows = (int.from_bytes(head[i : i + 4], "big") for i in (16, 20))
                check_size(path, nrows, ncols, max_cells)
            raise TerrainError(f"{path}: the image is too large to decode safely: {exc}") from None
        with im:
            if im.format != "PNG":
                raise TerrainError(f"{path}: not a PNG file (Pillow reads it as {im.format!r})")
            ncols, nrows = im.size
            check_size(path, nrows, ncols, max_cells)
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
        # Terrain takes one number as (dx, dx): its field's annotation is the normalised pair
        return Terrain(heights, cell_size, name=name)
