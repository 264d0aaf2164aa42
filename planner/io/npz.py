"""NumPy .npz archives: every layer of a terrain (the legend as JSON), read without unpickling; the .npz writer."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TerrainError
from ..terrain import MAX_CELLS, Terrain
from ._common import PathLike, cell_size_of, check_size, reading, start, write_atomically
from .npy import npy_header

__all__ = ["NPZ_KEYS", "load_npz", "save_npz"]

NPZ_KEYS = (
    "heights",
    "cell_size",
    "mu",
    "k_s",
    "classes",
    "nodata",
    "transform",
    "crs",
    "legend_json",
    "name",
    "reprojection_json",
)
"""The members an .npz terrain may have; any other is refused."""


def _member_shape(archive: zipfile.ZipFile, member: str) -> tuple[tuple[int, ...], np.dtype]:
    with archive.open(member) as fh:
        shape, _, dtype = npy_header(fh)
    return shape, dtype


def _string(value: np.ndarray, key: str) -> str:
    if value.ndim != 0 or value.dtype.kind not in "US":
        raise TerrainError(f"'{key}' must be a string: dtype {value.dtype}, shape {value.shape}")
    item = value.item()
    return item.decode() if isinstance(item, bytes) else str(item)


def _scalar(value: np.ndarray, key: str) -> float:
    if value.size != 1 or value.dtype.kind not in "iuf":
        raise TerrainError(f"'{key}' must be a single number: dtype {value.dtype}, shape {value.shape}")
    return float(value.ravel()[0])


def load_npz(path: PathLike, *, name: str | None = None, max_cells: int = MAX_CELLS) -> Terrain:
    """Load a terrain from .npz (as written by :func:`save_npz`; never unpickling).

        Keys: ``heights`` (required, 2-D [m]); ``cell_size`` (a number or (dx, dy) [m]; required unless ``transform``
        is given); optional ``nodata``, ``transform`` (6 numbers), ``crs`` (string), ``name`` (string), per-cell
        ``mu`` [-] and ``k_s`` [N/m], or ``classes`` with ``legend_json`` (a JSON string
        ``{"class": {"mu", "k_s", "name"}}``), ``reprojection_json`` (how a geographic file was reprojected, a JSON
    string, see :attr:`Terrain.reprojection`). Unknown keys are refused (:data:`NPZ_KEYS` lists the known ones).

    Parameters
    ----------
    path : The .npz file.
    name : Label; defaults to the file's ``name`` entry, else its stem.
    max_cells : Refuse larger arrays, checked on the members' headers before loading them. [cells]

    Returns
    -------
    Terrain
        The terrain with every layer the archive holds.

    Raises
    ------
    TerrainError
        For a missing or non-zip file, unknown or pickled members, too large arrays, or an invalid terrain; the
        message names the file.
    """
    path, max_cells = start(path, max_cells)
    with reading(path):
        if not zipfile.is_zipfile(path):
            raise TerrainError(f"{path}: not an .npz (zip) archive")
        with np.load(path, allow_pickle=False) as npz:
            keys = set(npz.files)
            unknown = sorted(keys - set(NPZ_KEYS))
            if unknown:
                raise TerrainError(f"{path}: unknown key(s) {unknown}; valid: {list(NPZ_KEYS)}")
            if "heights" not in keys:
                raise TerrainError(f"{path}: the archive has no 'heights' array; keys: {sorted(keys)}")
            for key in ("heights", "mu", "k_s", "classes"):
                if key in keys:
                    shape, dtype = _member_shape(npz.zip, key + ".npy")
                    if dtype.hasobject:
                        raise TerrainError(f"{path}: '{key}' is an object array; pickled data are refused")
                    if len(shape) != 2:
                        raise TerrainError(f"{path}: '{key}' must be a 2-D array: shape {shape}")
                    check_size(path, shape[0], shape[1], max_cells)
            data = {key: npz[key] for key in keys}
        kwargs: dict[str, Any] = {}
        if "nodata" in data:
            kwargs["nodata"] = _scalar(data["nodata"], "nodata")
        if "transform" in data:
            kwargs["transform"] = tuple(np.asarray(data["transform"], dtype=float).ravel().tolist())
        if "crs" in data:
            kwargs["crs"] = _string(data["crs"], "crs")
        for key in ("mu", "k_s", "classes"):
            if key in data:
                kwargs[key] = data[key]
        if "legend_json" in data:
            text = _string(data["legend_json"], "legend_json")
            try:
                kwargs["legend"] = json.loads(text)
            except json.JSONDecodeError as exc:
                raise TerrainError(f"'legend_json' is not valid JSON: {exc}") from None
        if "reprojection_json" in data:
            text = _string(data["reprojection_json"], "reprojection_json")
            try:
                kwargs["reprojection"] = json.loads(text)
            except json.JSONDecodeError as exc:
                raise TerrainError(f"'reprojection_json' is not valid JSON: {exc}") from None
        if "cell_size" in data:
            cell_size = data["cell_size"].tolist()
        elif "transform" in kwargs:
            cell_size = cell_size_of(kwargs["transform"])
        else:
            raise TerrainError(f"{path}: the archive needs 'cell_size' or 'transform'")
        if name is None:
            name = _string(data["name"], "name") if "name" in data else path.stem
        return Terrain(data["heights"], cell_size, name=name, **kwargs)


def save_npz(terrain: Terrain, path: PathLike) -> None:
    """Write a terrain to a compressed .npz, atomically: every layer, the legend as JSON, nothing pickled.

    Parameters
    ----------
    terrain : The terrain: heights [m], cell size [m], and whichever of transform, CRS, nodata, name, per-cell
        ``mu`` [-] and ``k_s`` [N/m] or ``classes`` and legend it has.
    path : The .npz file to write (replaced if it exists); :func:`load_npz` reads it back unchanged.

    Raises
    ------
    TerrainError
        When the file cannot be written.
    """
    path = Path(path)
    arrays: dict[str, Any] = {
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
        legend = {str(k): dict(v) for k, v in (terrain.legend or {}).items()}
        arrays["legend_json"] = np.array(json.dumps(legend, sort_keys=True))
    if terrain.reprojection is not None:
        arrays["reprojection_json"] = np.array(json.dumps(terrain.reprojection_info(), sort_keys=True))

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    write_atomically(path, write)
