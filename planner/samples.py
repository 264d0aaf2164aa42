"""The sample terrains shipped with hexcot (data/terrains/, see data/README.md), by name.

``hexcot plan cone_hill ...`` and the service's bundled terrains both resolve names here, so a name means the same
file everywhere; the files are found through ``importlib.resources`` and work from an installed wheel.
"""

from __future__ import annotations

import os
from pathlib import Path

from hexcot.costmodel.util import data_file

from .errors import TerrainError

SAMPLES: dict[str, str] = {
    "switchback_hill": "switchback_hill.npz",
    "cone_hill": "cone_hill.npz",
    "rubble": "rubble.npz",
    "jacksboro": "jacksboro.tif",
}
"""Sample terrain name -> file in the ``hexcot.data`` package's ``terrains/`` folder."""


def samples_dir() -> Path:
    """The folder that holds the sample terrain files."""
    return data_file("terrains")


def sample_path(name: str) -> Path:
    """The file of the sample terrain ``name`` (one of :data:`SAMPLES`); TerrainError naming the valid names."""
    try:
        return samples_dir() / SAMPLES[name]
    except (KeyError, TypeError):
        raise TerrainError(f"unknown sample terrain {name!r}; valid: {sorted(SAMPLES)}") from None


def terrain_source(source: str | os.PathLike[str]) -> Path:
    """The file a terrain argument names, the same rule everywhere (the library's :func:`load_terrain`, the CLI,
    study specs): a path that exists wins; else the file of the sample terrain of that name (:data:`SAMPLES`);
    else a path with a suffix as it is (its loader says what is wrong with it), and TerrainError for a bare name,
    saying there is no such file nor sample, with the valid names.

    Examples
    --------
    >>> terrain_source("cone_hill").name
    'cone_hill.npz'
    """
    path = Path(source)
    if path.exists():
        return path
    if isinstance(source, str) and source in SAMPLES:
        return sample_path(source)
    if path.suffix:
        return path
    raise TerrainError(f"{source}: no such file, nor a sample terrain (valid names: {', '.join(sorted(SAMPLES))})")
