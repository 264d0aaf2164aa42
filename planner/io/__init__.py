"""hexcot.planner.io: terrain files. One loader (and writer) per format behind one registry, :data:`FORMATS`.

:func:`load_terrain` chooses the loader by the file's suffix (:mod:`.geotiff` for .tif/.tiff, :mod:`.png`,
:mod:`.npy`, :mod:`.npz`, :mod:`.asc`) and refuses options the format does not take (geographic .tif and .asc
grids are reprojected to UTM with a choice of :data:`RESAMPLING`; an aligned class raster and a legend,
:func:`load_legend`, give surface classes); :func:`save_terrain` writes
.npz or .tif atomically. Every loader checks the size a file declares against ``max_cells`` (default
:data:`~hexcot.planner.terrain.MAX_CELLS`) before reading its data, never unpickles anything, and raises
:class:`~hexcot.planner.TerrainError` with the file's path in front of the message.
"""

from ._georef import DEFAULT_RESAMPLING, RESAMPLING, load_legend, read_legend_json
from .asc import load_asc
from .geotiff import load_geotiff, save_geotiff
from .npy import load_npy
from .npz import load_npz, save_npz
from .png import load_png
from .registry import FORMATS, Format, load_terrain, save_terrain

__all__ = [
    "FORMATS",
    "Format",
    "load_terrain",
    "save_terrain",
    "load_geotiff",
    "load_png",
    "load_npy",
    "load_npz",
    "load_asc",
    "save_geotiff",
    "save_npz",
    "load_legend",
    "read_legend_json",
    "RESAMPLING",
    "DEFAULT_RESAMPLING",
]
