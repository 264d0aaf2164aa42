"""A range as a GeoTIFF (rasterio): the cost to reach (one way, and out and back), the movement direction and the
reachable mask, on the terrain's grid with its transform and CRS: :func:`range_bands`, :func:`range_geotiff`,
:func:`write_range_geotiff`.

One multi-band float64 file, deflate-compressed, nodata NaN, each band named (its GDAL description, what
``rasterio``'s ``descriptions`` and QGIS show) with its unit (``units``); the range's settings are dataset tags
(``HEXCOT_*``). The bands, in order:

* ``energy_to_reach_j`` [J] (energy ranges) or ``duration_to_reach_s`` [s] (time ranges): the least cost from the
  start to each cell, where it is within the budget (the cells a one-way range reaches); NaN elsewhere. The same
  numbers as :attr:`Range.energy_to_reach` / :attr:`Range.duration_to_reach` there.
* round trips, ``energy_out_and_back_j`` / ``duration_out_and_back_s``: the least cost out plus the least cost
  back, on the cells the round trip reaches (:attr:`Range.reachable`); NaN elsewhere.
* time ranges, ``energy_to_reach_j`` (and for round trips ``energy_out_and_back_j``): the energy spent along those
  fastest paths [J].
* With an electrical model (:mod:`hexcot.costmodel.electrical`) the energy bands are the battery's and named so:
  ``battery_to_reach_j``, ``battery_out_and_back_j``.
* ``movement_direction_deg`` [deg]: the direction of the move into each cell on its best way out from the start,
  counter-clockwise from east in [0, 360) (:meth:`Range.movement_direction_deg`, as GRASS r.walk's ``outdir``); NaN
  at the start and where the first band is NaN. Following the moves backwards from any cell leads to the start.
* ``reachable`` [1 / 0]: the range's mask (1: reachable within the budget, out and back for a round trip).
* A Monte Carlo range (``hexcot range --samples N``, :mod:`hexcot.planner.uncertainty`) adds
  ``probability_reach`` [1] and, for a round trip, ``probability_return`` [1]: the share of the samples in which
  the cell is reached (and returned from) within the sample's battery.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hexcot.costmodel.util import atomic_write_bytes

from .errors import PlannerError
from .reach import Range
from .terrain import Terrain

__all__ = ["range_bands", "range_geotiff", "write_range_geotiff"]


def range_bands(rng: Range) -> list[tuple[str, str, np.ndarray]]:
    """The bands of a range's GeoTIFF (see the module docstring): (description, unit, float64 H x W array)."""
    if not isinstance(rng, Range):
        raise PlannerError(f"'rng' must be a planner.Range: {type(rng).__name__}")
    budget = rng.budget
    cost = rng.cost_to_reach
    within = cost <= budget
    time = rng.objective == "time"
    paid = "battery" if rng.electrical is not None else "energy"  # the battery's energy with an electrical model
    name, unit = ("duration", "s") if time else (paid, "J")
    bands = [(f"{name}_to_reach_{unit.lower()}", unit, np.where(within, cost, np.nan))]
    back = rng.cost_to_return
    if rng.round_trip and back is not None:
        bands.append((f"{name}_out_and_back_{unit.lower()}", unit, np.where(rng.reachable, cost + back, np.nan)))
    if time:
        bands.append((f"{paid}_to_reach_j", "J", np.where(within, rng.energy_to_reach, np.nan)))
        if rng.round_trip and rng.energy_to_return is not None:
            both = rng.energy_to_reach + rng.energy_to_return
            bands.append((f"{paid}_out_and_back_j", "J", np.where(rng.reachable, both, np.nan)))
    direction = np.where(within, rng.movement_direction_deg(), np.nan)
    bands.append(("movement_direction_deg", "deg", direction))
    bands.append(("reachable", "1", rng.reachable.astype(np.float64)))
    return bands


def _tags(rng: Range) -> dict[str, str]:
    out = {
        "HEXCOT_OBJECTIVE": rng.objective,
        "HEXCOT_ROUND_TRIP": str(rng.round_trip).lower(),
        "HEXCOT_START_ROW_COL": f"{rng.start[0]},{rng.start[1]}",
        "HEXCOT_START_XY_M": f"{rng.start_xy[0]!r},{rng.start_xy[1]!r}",
        "HEXCOT_DIRECTION": "movement_direction_deg: direction of the move into the cell on its best way out, "
        "degrees counter-clockwise from east (90 = north), as GRASS r.walk outdir",
    }
    if rng.objective == "time":
        out["HEXCOT_MAX_DURATION_S"] = repr(rng.max_duration_s)
    else:
        out["HEXCOT_BUDGET_J"] = repr(rng.budget_j)
        out["HEXCOT_NOTE"] = "energies are mechanical energy at the legs [J]"
    if rng.electrical is not None:
        out["HEXCOT_NOTE"] = f"energies are the battery's [J]: {rng.electrical.describe()}"
    return out


def range_geotiff(rng: Range, terrain: Terrain, extra_bands: tuple = ()) -> bytes:
    """The GeoTIFF file of a range (the module docstring's bands) on ``terrain``'s grid, transform and CRS (none
    for a terrain without one: then the transform of its map metres), as bytes. ``extra_bands``: more
    (description, unit, H x W array) bands after those, e.g. a Monte Carlo range's ``probability_reach`` and
    ``probability_return`` (:mod:`hexcot.planner.uncertainty`)."""
    if not isinstance(terrain, Terrain):
        raise PlannerError(f"'terrain' must be a planner.Terrain: {type(terrain).__name__}")
    bands = range_bands(rng) + [(d, u, np.asarray(a, dtype=np.float64)) for d, u, a in extra_bands]
    if rng.reachable.shape != terrain.shape or rng.crs != terrain.crs:
        raise PlannerError(
            f"the range was not computed on this terrain: mask shape {rng.reachable.shape}, crs {rng.crs!r}; "
            f"terrain {terrain.shape}, crs {terrain.crs!r}"
        )
    from affine import Affine
    from rasterio.io import MemoryFile

    profile = dict(
        driver="GTiff",
        width=terrain.shape[1],
        height=terrain.shape[0],
        count=len(bands),
        dtype="float64",
        transform=Affine(*terrain.affine),
        crs=terrain.crs,
        nodata=float("nan"),
        compress="deflate",
        predictor=3,
        tiled=True,
        blockxsize=256,
        blockysize=256,
    )
    if terrain.shape[0] < 256 or terrain.shape[1] < 256:
        del profile["tiled"], profile["blockxsize"], profile["blockysize"]
    with MemoryFile() as mem:
        with mem.open(**profile) as ds:
            for i, (description, unit, data) in enumerate(bands, start=1):
                ds.write(data, i)
                ds.set_band_description(i, description)
                ds.set_band_unit(i, unit)
            ds.update_tags(**_tags(rng))
        return bytes(mem.read())


def write_range_geotiff(rng: Range, terrain: Terrain, path, extra_bands: tuple = ()) -> Path:
    """Write :func:`range_geotiff` to ``path`` atomically (a temporary name beside it, renamed over it)."""
    path = Path(path)
    atomic_write_bytes(path, range_geotiff(rng, terrain, extra_bands))
    return path
