"""Images the service sends: a range's raster (a PNG, or a GeoTIFF through planner.georaster), a terrain's
heights and its hillshade (Pillow, one pixel per cell or per stride of cells, no figure layout)."""

from __future__ import annotations

import base64
import io
import math

import numpy as np

from hexcot.costmodel.util import jsonable
from hexcot.planner import Range, Terrain

PNG_LEVELS = 65534
"""16-bit levels 1..65535 for energies; 0 marks cells outside the range."""

MAX_IMAGE_PX = 1024
"""A terrain with more rows or columns than this is drawn at a stride (every n-th cell) that brings it under it."""

RAMP_STOPS = 9
"""Colours of the height ramp given to the page for its legend (low to high)."""


def range_raster(rng: Range, kind: str, terrain: Terrain) -> dict:
    """A range's raster for the JSON response, with the grid's shape: ``kind`` "array" (rows of J, None outside
    the range; a time range adds rows of s), "png" (a 16-bit grey PNG of the cost to reach, base64: level 0
    outside the range, else ``cost = offset + (level - 1) * level``, in J (``offset_j``, ``level_j``) or, for a
    time range, s (``offset_s``, ``level_s``)) or "geotiff" (:func:`hexcot.planner.georaster.range_geotiff`,
    base64, with its bands' names)."""
    shape = list(rng.reachable.shape)
    if kind == "geotiff":
        from hexcot.planner.georaster import range_bands, range_geotiff

        return {
            "format": "geotiff",
            "shape": shape,
            "geotiff_base64": base64.b64encode(range_geotiff(rng, terrain)).decode("ascii"),
            "bands": [name for name, _, _ in range_bands(rng)],
        }
    time = rng.objective == "time"
    energy = np.where(rng.reachable, rng.energy_to_reach, np.nan)
    if kind == "array":
        out = {"format": "array", "shape": shape, "energy_to_reach_j": jsonable(energy)}
        if time:
            out["duration_to_reach_s"] = jsonable(np.where(rng.reachable, rng.cost_to_reach, np.nan))
        return out
    cost = np.where(rng.reachable, rng.cost_to_reach, np.nan)
    ok = np.isfinite(cost)
    offset = min(0.0, float(cost[ok].min())) if ok.any() else 0.0  # < 0 only with regen
    level = (rng.budget - offset) / PNG_LEVELS
    if not (math.isfinite(level) and level > 0):  # a budget so small that a level underflows to 0
        level = float(np.finfo(float).tiny)
    levels = np.zeros(cost.shape, dtype=np.uint16)
    levels[ok] = np.clip(1 + np.rint((cost[ok] - offset) / level), 1, PNG_LEVELS + 1).astype(np.uint16)
    unit = "s" if time else "j"
    return {
        "format": "png",
        "shape": shape,
        "png_base64": _grey_png(levels),
        f"offset_{unit}": offset,
        f"level_{unit}": level,
    }


def _grey_png(levels: np.ndarray) -> str:
    """A 16-bit greyscale PNG of ``levels``, base64."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(levels).save(buf, format="PNG", optimize=False)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def height_raster(terrain: Terrain) -> dict:
    """The terrain's heights as a 16-bit greyscale PNG (base64) at full resolution, row 0 at the north edge: level 0
    on impassable cells, else ``height_m = offset_m + (level - 1) * level_m`` (the passable heights' range over
    65534 levels, so a level is (max - min) / 65534 and a decoded height is within half of that)."""
    ok = terrain.passable
    lo, hi = terrain.height_range
    level = (hi - lo) / PNG_LEVELS if hi > lo else 1.0
    levels = np.zeros(terrain.shape, dtype=np.uint16)
    levels[ok] = np.clip(1 + np.rint((terrain.heights[ok] - lo) / level), 1, PNG_LEVELS + 1).astype(np.uint16)
    return {
        "format": "png",
        "shape": [int(n) for n in terrain.shape],
        "png_base64": _grey_png(levels),
        "offset_m": float(lo),
        "level_m": float(level),
    }


def _hex(rgb) -> str:
    return "#" + "".join(f"{round(float(c) * 255):02x}" for c in rgb[:3])


def render_hillshade(terrain: Terrain) -> tuple[bytes, dict]:
    """The terrain as a hillshade tinted by height (planner.plot's ramp and lighting, so the page looks like
    ``hexcot plan --plot``), one pixel per cell or per ``stride`` cells, as PNG bytes, and where it lies.

    Encoded with Pillow straight from the shaded array: one pixel per sample exactly, with no figure layout.
    """
    from PIL import Image

    from hexcot.planner.plot import IMPASSABLE_RGBA, shaded_relief

    nrows, ncols = terrain.shape
    rgba, stride, cmap, (lo, hi) = shaded_relief(terrain, MAX_IMAGE_PX)
    rgb = rgba[..., :3]
    pixels = np.ascontiguousarray(np.rint(rgb * 255.0), dtype=np.uint8)
    buf = io.BytesIO()
    Image.fromarray(pixels, mode="RGB").save(buf, format="PNG", compress_level=3)
    height_px, width_px = pixels.shape[:2]
    xmin, ymin, xmax, ymax = terrain.bounds
    # the last row / column of samples stands for a whole block of cells, which may reach past the edge
    image_bounds = [
        xmin,
        ymin if height_px * stride == nrows else ymax - height_px * stride * terrain.dy,
        xmax if width_px * stride == ncols else xmin + width_px * stride * terrain.dx,
        ymax,
    ]
    meta = {
        "bounds_m": [float(v) for v in terrain.bounds],
        "image_bounds_m": [float(v) for v in image_bounds],
        "image_size": [int(width_px), int(height_px)],
        "stride": int(stride),
        "height_range_m": [float(lo), float(hi)],
        "ramp": [_hex(cmap(i / (RAMP_STOPS - 1))) for i in range(RAMP_STOPS)],
        "impassable_colour": _hex(IMPASSABLE_RGBA),
    }
    return buf.getvalue(), meta
