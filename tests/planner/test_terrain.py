"""Tests of planner.terrain and planner.io: the Terrain grid, its coordinates, the loaders and writers and their
registry, and the sample terrains."""

import inspect
import json
import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from fuzzing import examples
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from hexcot.planner import (
    Cell,
    ImpassableError,
    NoRouteError,
    OutOfTerrainError,
    PlannerError,
    Terrain,
    TerrainError,
    load_terrain,
    save_terrain,
)
from hexcot.planner import io as terrain_io
from hexcot.planner.terrain import MAX_CELLS

SAMPLES = Path(__file__).resolve().parents[2] / "data" / "terrains"
LEGEND = {0: {"mu": 0.6, "k_s": 1e4, "name": "concrete"}, 1: {"mu": 0.4, "k_s": 300.0}}


def ramp(nrows=4, ncols=5):
    """Heights 10*row + col [m]: every cell distinct, so a flipped or transposed load cannot pass."""
    return np.add.outer(10.0 * np.arange(nrows), np.arange(ncols))


def from_origin(west, north, dx, dy):
    """rasterio.transform.from_origin without its deprecated Affine '*' (affine 3)."""
    return Affine(dx, 0.0, west, 0.0, -dy, north)


def write_tif(path, heights, *, transform, crs="EPSG:32614", nodata=None, dtype="float64"):
    profile = dict(
        driver="GTiff",
        width=heights.shape[1],
        height=heights.shape[0],
        count=1,
        dtype=dtype,
        transform=transform,
        crs=crs,
        nodata=nodata,
    )
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(heights.astype(dtype), 1)


# ---- the Terrain object ---------------------------------------------------------------------------------------


def test_no_transform_convention_origin_at_lower_left_cell_centre_y_north():
    t = Terrain(ramp(3, 4), (0.5, 0.25))
    assert t.shape == (3, 4) and (t.dx, t.dy) == (0.5, 0.25)
    assert t.xy_of(2, 0) == (0.0, 0.0)  # the south-west cell centre is the origin
    assert t.xy_of(0, 0) == (0.0, 0.5)  # row 0 is north: y grows towards row 0
    assert t.xy_of(2, 3) == (1.5, 0.0)  # columns go east
    assert t.bounds == (-0.25, -0.125, 1.75, 0.625)
    assert t.cell_of(0.0, 0.0) == Cell(2, 0)
    assert t.heights[t.cell_of(1.5, 0.5)] == 3.0  # a Cell indexes arrays: row 0, col 3


def test_heights_are_a_read_only_float64_copy():
    src = ramp().astype(np.int32)
    t = Terrain(src, 1.0)
    assert t.heights.dtype == np.float64 and t.heights.flags.c_contiguous and not t.heights.flags.writeable
    src[0, 0] = 99
    assert t.heights[0, 0] == 0.0
    with pytest.raises(ValueError):
        t.heights[0, 0] = 1.0
    with pytest.raises(AttributeError):
        t.name = "other"


def test_xy_of_and_cell_of_are_inverse_with_a_transform():
    t = Terrain(ramp(6, 7), (2.0, 3.0), transform=Affine(2.0, 0.0, 500.0, 0.0, -3.0, 1000.0), crs="EPSG:32614")
    assert t.transform == (2.0, 0.0, 500.0, 0.0, -3.0, 1000.0)
    rows, cols = np.meshgrid(np.arange(6), np.arange(7), indexing="ij")
    x, y = t.xy_of(rows, cols)
    assert x[0, 0] == 501.0 and y[0, 0] == 998.5  # corner (500, 1000) plus half a cell
    for r, c, xx, yy in zip(rows.ravel(), cols.ravel(), x.ravel(), y.ravel(), strict=True):
        assert t.cell_of(float(xx), float(yy)) == Cell(r, c)
        # any point inside the cell maps to it
        assert t.cell_of(float(xx) + 0.99, float(yy) - 1.49) == Cell(r, c)
    assert t.bounds == (500.0, 982.0, 514.0, 1000.0)
    assert t.cell_of(514.0, 982.0) == Cell(5, 6)  # the outer edge belongs to the edge cell


@settings(max_examples=examples(60))
@given(
    nrows=st.integers(2, 30),
    ncols=st.integers(2, 30),
    dx=st.floats(1e-3, 1e3),
    dy=st.floats(1e-3, 1e3),
    x0=st.floats(-1e6, 1e6),
    y0=st.floats(-1e6, 1e6),
    frac=st.tuples(st.floats(0.01, 0.99), st.floats(0.01, 0.99)),
    data=st.data(),
)
def test_cell_of_inverts_xy_of_property(nrows, ncols, dx, dy, x0, y0, frac, data):
    transform = data.draw(st.sampled_from([None, (dx, 0.0, x0, 0.0, -dy, y0)]))
    t = Terrain(np.zeros((nrows, ncols)), (dx, dy), transform=transform)
    row, col = data.draw(st.integers(0, nrows - 1)), data.draw(st.integers(0, ncols - 1))
    x, y = t.xy_of(row, col)
    assert t.cell_of(x, y) == Cell(row, col)
    # a point anywhere inside the cell (away from its edges, by a rounding-safe margin) maps to the same cell
    assert t.cell_of(x + (frac[0] - 0.5) * dx, y + (frac[1] - 0.5) * dy) == Cell(row, col)
    xmin, ymin, xmax, ymax = t.bounds
    assert xmin < x < xmax and ymin < y < ymax
    assert xmax - xmin == pytest.approx(ncols * dx) and ymax - ymin == pytest.approx(nrows * dy)


@pytest.mark.parametrize("point", [(-0.26, 0.0), (0.0, 1.3), (2.0, 0.0), (math.nan, 0.0)])
def test_points_outside_raise_out_of_terrain(point):
    t = Terrain(ramp(3, 4), 0.5, name="flat")
    with pytest.raises(OutOfTerrainError, match="outside the terrain 'flat'.*bounds|finite"):
        t.cell_of(*point)
    with pytest.raises(OutOfTerrainError):
        t.resolve(point)


def test_resolve_accepts_cells_and_map_points_and_refuses_nodata():
    h = ramp(3, 4)
    h[1, 2] = -9999.0
    h[0, 0] = np.nan
    t = Terrain(h, 1.0, nodata=-9999.0)
    assert t.passable.sum() == 10 and not t.passable[1, 2] and not t.passable[0, 0]
    assert t.resolve(Cell(2, 3)) == Cell(2, 3)
    assert t.resolve((3.0, 0.0)) == Cell(2, 3)
    assert t.resolve((np.float64(3.0), np.float64(0.0))) == Cell(2, 3)
    with pytest.raises(ImpassableError, match=r"cell \(1, 2\).*impassable"):
        t.resolve(Cell(1, 2))
    with pytest.raises(ImpassableError, match=r"point \(x, y\) = \(2.0, 1.0\)"):
        t.resolve((2.0, 1.0))
    with pytest.raises(ImpassableError):
        t.resolve(Cell(0, 0))
    with pytest.raises(OutOfTerrainError, match="shape"):
        t.resolve(Cell(3, 0))
    with pytest.raises(TerrainError, match="Cell"):
        t.resolve("a")
    assert t.height_range == (1.0, 23.0)


def test_errors_form_one_tree():
    for cls in (TerrainError, OutOfTerrainError, ImpassableError, NoRouteError):
        assert issubclass(cls, PlannerError) and issubclass(cls, ValueError)
    err = NoRouteError("no route from A to B", "too_steep")
    assert err.reason == "too_steep"
    with pytest.raises(ValueError, match="reason"):
        NoRouteError("x", "lost")


@pytest.mark.parametrize(
    "heights, kwargs, match",
    [
        (np.zeros((1, 5)), {}, "at least 2 x 2"),
        (np.zeros(5), {}, "2-D"),
        (np.full((3, 3), -9999.0), {"nodata": -9999.0}, "no passable cell"),
        (np.full((3, 3), np.nan), {}, "no passable cell"),
        (np.array([[0.0, np.inf], [0.0, 0.0]]), {}, "finite"),
        (np.zeros((3, 3)), {"cell_size": math.inf}, "'cell_size' must be finite and > 0"),
        (np.zeros((3, 3)), {"cell_size": (1.0, 0.0)}, "'cell_size' must be finite and > 0"),
        (np.zeros((3, 3)), {"cell_size": "1"}, "'cell_size'"),
        (np.zeros((3, 3)), {"transform": (1.0, 0.1, 0.0, 0.0, -1.0, 3.0)}, "north-up"),
        (np.zeros((3, 3)), {"transform": (2.0, 0.0, 0.0, 0.0, -2.0, 3.0)}, "must match the transform"),
        (np.zeros((3, 3)), {"transform": (1.0, 0.0, 0.0, 0.0, -1.0, 3.0, 0.0)}, "6 finite numbers"),
        (np.zeros((3, 3)), {"crs": "EPSG:4326"}, "geographic"),
        (np.zeros((3, 3)), {"crs": "EPSG:2277"}, "metre units"),
        (np.zeros((3, 3)), {"mu": np.ones((3, 3))}, "'k_s' is missing"),
        (np.zeros((3, 3)), {"mu": np.ones((3, 3)), "k_s": np.zeros((3, 3))}, "'k_s' must be finite and > 0"),
        (np.zeros((3, 3)), {"mu": np.ones((2, 3)), "k_s": np.ones((3, 3))}, "'mu' must have the heights' shape"),
        (np.zeros((3, 3)), {"classes": np.full((3, 3), 2), "legend": LEGEND}, r"missing \[2\]"),
        (np.zeros((3, 3)), {"classes": np.zeros((3, 3)), "legend": LEGEND}, "integer array"),
        (np.zeros((3, 3)), {"classes": np.zeros((3, 3), int), "legend": {0: {"mu": -1, "k_s": 1}}}, "legend.0.*mu"),
    ],
)
def test_bad_terrain_arrays(heights, kwargs, match):
    kwargs = {"cell_size": 1.0, **kwargs}
    cell_size = kwargs.pop("cell_size")
    with pytest.raises(TerrainError, match=match):
        Terrain(heights, cell_size, **kwargs)


def test_surface_layers_per_cell_and_by_class():
    h = ramp(3, 3)
    h[0, 0] = np.nan
    assert Terrain(h, 1.0).surface_arrays() is None
    mu = np.full((3, 3), 0.5)
    mu[0, 0] = 0.0  # ignored: impassable
    t = Terrain(h, 1.0, mu=mu, k_s=np.full((3, 3), 200.0))
    mu_out, ks_out = t.surface_arrays()
    assert np.isnan(mu_out[0, 0]) and mu_out[1, 1] == 0.5 and ks_out[2, 2] == 200.0

    classes = np.array([[7, 0, 1], [0, 0, 1], [1, 1, 1]])  # class 7 only on the impassable cell
    t = Terrain(h, 1.0, classes=classes, legend={str(k): v for k, v in LEGEND.items()})  # JSON-style keys
    mu_out, ks_out = t.surface_arrays()
    assert mu_out[0, 1] == 0.6 and ks_out[0, 2] == 300.0 and np.isnan(mu_out[0, 0])
    assert list(t.legend) == [0, 1] and t.legend[0]["name"] == "concrete"
    info = t.info()
    assert json.loads(json.dumps(info)) == info
    assert info["has_surface_layers"] and info["passable_fraction"] == pytest.approx(8 / 9)


# ---- loaders: round trips -------------------------------------------------------------------------------------


def test_npz_round_trip_keeps_every_layer(tmp_path):
    h = ramp()
    h[1, 1] = -1.0
    classes = np.zeros(h.shape, int)
    classes[2:] = 1
    t = Terrain(
        h,
        (0.5, 0.25),
        transform=(0.5, 0, 100.0, 0, -0.25, 200.0),
        crs="EPSG:32614",
        nodata=-1.0,
        classes=classes,
        legend=LEGEND,
        name="r",
    )
    save_terrain(t, tmp_path / "r.npz")
    u = load_terrain(tmp_path / "r.npz")
    assert np.array_equal(u.heights, t.heights) and u.cell_size == (0.5, 0.25) and u.transform == t.transform
    assert u.crs == "EPSG:32614" and u.nodata == -1.0 and not u.passable[1, 1] and u.name == "r"
    assert np.array_equal(u.classes, classes) and dict(u.legend[0]) == LEGEND[0]
    assert np.array_equal(u.surface_arrays()[1], t.surface_arrays()[1], equal_nan=True)
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]  # no temporary file left behind

    per_cell = Terrain(ramp(), 1.0, mu=np.full((4, 5), 0.3), k_s=np.full((4, 5), 50.0))
    save_terrain(per_cell, tmp_path / "p.npz")
    assert load_terrain(tmp_path / "p.npz").surface_arrays()[0][0, 0] == 0.3
    with np.load(tmp_path / "r.npz", allow_pickle=False) as npz:  # readable without pickle, legend as JSON
        assert json.loads(str(npz["legend_json"]))["1"]["k_s"] == 300.0


def test_npy_round_trip(tmp_path):
    np.save(tmp_path / "h.npy", ramp().astype(np.float32))
    t = load_terrain(tmp_path / "h.npy", cell_size=(0.1, 0.2), nodata=23.0)
    assert np.array_equal(t.heights, ramp()) and t.cell_size == (0.1, 0.2) and not t.passable[2, 3]
    assert t.name == "h" and t.transform is None


def test_tif_round_trip_keeps_transform_crs_and_nodata(tmp_path):
    h = ramp()
    h[0, 4] = -9999.0
    write_tif(tmp_path / "a.tif", h, transform=from_origin(300000.0, 4100000.0, 2.0, 3.0), nodata=-9999.0)
    t = load_terrain(tmp_path / "a.tif")
    assert np.array_equal(t.heights, h) and t.cell_size == (2.0, 3.0) and t.nodata == -9999.0
    assert t.bounds == (300000.0, 4100000.0 - 12.0, 300010.0, 4100000.0) and t.crs == "EPSG:32614"
    assert t.xy_of(0, 0) == (300001.0, 4099998.5) and not t.passable[0, 4]
    save_terrain(t, tmp_path / "b.tif")
    u = load_terrain(tmp_path / "b.tif")
    assert np.array_equal(u.heights, h) and u.transform == t.transform and u.crs == t.crs and u.nodata == -9999.0
    assert load_terrain(tmp_path / "a.tif", z_scale=0.5).heights[3, 4] == pytest.approx(17.0)


def test_tif_without_transform_keeps_coordinates(tmp_path):
    h = ramp()
    h[2, 2] = np.nan
    t = Terrain(h, 0.05)
    save_terrain(t, tmp_path / "c.tif")
    u = load_terrain(tmp_path / "c.tif")
    assert u.bounds == pytest.approx(t.bounds) and u.xy_of(3, 0) == pytest.approx((0.0, 0.0))
    assert not u.passable[2, 2] and u.passable.sum() == 19
    with pytest.raises(TerrainError, match="npz"):
        save_terrain(Terrain(h, 1.0, mu=np.ones(h.shape), k_s=np.ones(h.shape)), tmp_path / "d.tif")


@pytest.mark.parametrize("bits", [8, 16])
def test_png_round_trip(tmp_path, bits):
    dtype = np.uint8 if bits == 8 else np.uint16
    levels = (ramp() * (1 if bits == 8 else 1000)).astype(dtype)
    Image.fromarray(levels).save(tmp_path / "g.png")
    t = load_terrain(tmp_path / "g.png", cell_size=0.01, z_scale=0.001, z_offset=2.0, nodata=0)
    assert np.allclose(t.heights[t.passable], levels[t.passable] * 0.001 + 2.0)
    assert not t.passable[0, 0] and t.passable.sum() == 19 and t.cell_size == (0.01, 0.01)
    assert t.height_range[1] == pytest.approx(2.0 + 0.001 * levels.max())


def test_asc_round_trip(tmp_path):
    text = "ncols 3\nNROWS 2\nxllcenter 100.5\nyllcorner 200\ncellsize 1.0\nNODATA_value -9999\n1 2 3\n4 -9999 6\n"
    (tmp_path / "g.asc").write_text(text)
    t = load_terrain(tmp_path / "g.asc", crs="EPSG:32614")
    assert np.array_equal(t.heights, [[1, 2, 3], [4, -9999, 6]]) and not t.passable[1, 1]
    assert t.bounds == (100.0, 200.0, 103.0, 202.0) and t.xy_of(1, 0) == (100.5, 200.5)
    assert t.crs == "EPSG:32614" and t.nodata == -9999.0


# ---- loaders: bad files ---------------------------------------------------------------------------------------


def test_truncated_and_fake_tif_name_the_file(tmp_path):
    write_tif(tmp_path / "ok.tif", np.random.default_rng(0).random((64, 64)), transform=from_origin(0, 64, 1, 1))
    data = (tmp_path / "ok.tif").read_bytes()
    (tmp_path / "cut.tif").write_bytes(data[: len(data) // 2])
    with pytest.raises(TerrainError, match="cut.tif"):
        load_terrain(tmp_path / "cut.tif")
    (tmp_path / "text.tif").write_text("this is not a GeoTIFF\n")
    with pytest.raises(TerrainError, match="text.tif.*not recognized"):
        load_terrain(tmp_path / "text.tif")
    with pytest.raises(TerrainError, match="missing.tif: no such file"):
        load_terrain(tmp_path / "missing.tif")


def test_tif_rotated_or_degenerate(tmp_path):
    write_tif(tmp_path / "rot.tif", ramp(), transform=Affine.rotation(10.0) @ Affine.scale(1.0, -1.0))
    with pytest.raises(TerrainError, match="rot.tif.*rotated"):
        load_terrain(tmp_path / "rot.tif")
    write_tif(tmp_path / "row.tif", np.zeros((1, 6)), transform=from_origin(0, 1, 1, 1))
    with pytest.raises(TerrainError, match="row.tif.*2 x 2"):
        load_terrain(tmp_path / "row.tif")
    write_tif(tmp_path / "nd.tif", np.full((3, 3), -1.0), transform=from_origin(0, 3, 1, 1), nodata=-1.0)
    with pytest.raises(TerrainError, match="nd.tif.*no passable cell"):
        load_terrain(tmp_path / "nd.tif")
    write_tif(tmp_path / "big.tif", np.zeros((10, 10)), transform=from_origin(0, 10, 1, 1))
    with pytest.raises(TerrainError, match="big.tif.*max_cells = 50"):
        load_terrain(tmp_path / "big.tif", max_cells=50)


def test_asc_huge_header_is_refused_before_allocating(tmp_path):
    path = tmp_path / "huge.asc"
    path.write_text("ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n1 2 3\n")
    tracemalloc.start()  # numpy reports its buffers to tracemalloc: memory, not time, shows nothing was allocated
    try:
        with pytest.raises(TerrainError, match=r"huge.asc.*100000 x 100000.*max_cells"):
            load_terrain(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20  # 1e10 cells would be 80 GB


@pytest.mark.parametrize(
    "text, match",
    [
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5\n", "header declares|columns"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n7 8 9\n", "header declares"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize nan\n1 2 3\n4 5 6\n", "finite and > 0"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2 3\n4 5 6\n", "finite and > 0"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\n1 2 3\n4 5 6\n", "cellsize"),
        ("ncols 3\nnrows 2\nxllcorner 0\nxllcenter 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n", "exactly one"),
        ("ncols 3.5\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n", "'ncols' must be int"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\ncolour red\n1 2 3\n4 5 6\n", "unknown"),
        ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 x\n4 5 6\n", "could not be read"),
        ("ncols 3\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n", "2 x 2"),
        ("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value 0\n0 0\n0 0\n", "no passable"),
    ],
)
def test_bad_asc_files_name_the_file(tmp_path, text, match):
    (tmp_path / "bad.asc").write_text(text)
    with pytest.raises(TerrainError, match=r"bad\.asc.*(" + match + ")"):
        load_terrain(tmp_path / "bad.asc")


def test_bad_npy_and_npz_files(tmp_path):
    np.save(tmp_path / "obj.npy", np.array([[{"a": 1}, None], [1, 2]], dtype=object), allow_pickle=True)
    with pytest.raises(TerrainError, match="obj.npy.*pickle"):
        load_terrain(tmp_path / "obj.npy", cell_size=1.0)
    np.save(tmp_path / "h.npy", ramp())
    with pytest.raises(TerrainError, match="h.npy.*'cell_size'"):
        load_terrain(tmp_path / "h.npy")
    with pytest.raises(TerrainError, match="h.npy.*'cell_size' must be finite and > 0"):
        load_terrain(tmp_path / "h.npy", cell_size=math.nan)
    np.save(tmp_path / "line.npy", np.zeros(7))
    with pytest.raises(TerrainError, match="line.npy.*2-D"):
        load_terrain(tmp_path / "line.npy", cell_size=1.0)
    with pytest.raises(TerrainError, match="h.npy.*max_cells"):
        load_terrain(tmp_path / "h.npy", cell_size=1.0, max_cells=10)
    (tmp_path / "junk.npy").write_bytes(b"\x00garbage" * 10)
    with pytest.raises(TerrainError, match="junk.npy: not a .npy file"):
        load_terrain(tmp_path / "junk.npy", cell_size=1.0)

    np.savez(tmp_path / "inf.npz", heights=ramp(), cell_size=np.inf)
    with pytest.raises(TerrainError, match="inf.npz.*'cell_size' must be finite and > 0"):
        load_terrain(tmp_path / "inf.npz")
    np.savez(tmp_path / "nokey.npz", elevation=ramp())
    with pytest.raises(TerrainError, match="nokey.npz.*unknown key"):
        load_terrain(tmp_path / "nokey.npz")
    np.savez(tmp_path / "objz.npz", heights=np.array([[None, 1], [2, 3]], dtype=object), cell_size=1.0)
    with pytest.raises(TerrainError, match="objz.npz.*(pickle|object)"):
        load_terrain(tmp_path / "objz.npz")
    (tmp_path / "zip.npz").write_text("not a zip")
    with pytest.raises(TerrainError, match="zip.npz: not an .npz"):
        load_terrain(tmp_path / "zip.npz")


def test_bad_png_files(tmp_path):
    Image.fromarray(ramp().astype(np.uint8)).save(tmp_path / "g.png")
    with pytest.raises(TerrainError, match="g.png.*'cell_size'.*required"):
        load_terrain(tmp_path / "g.png", z_scale=0.01)
    with pytest.raises(TerrainError, match="g.png.*'z_scale'.*required"):
        load_terrain(tmp_path / "g.png", cell_size=0.01)
    with pytest.raises(TerrainError, match="g.png.*max_cells"):
        load_terrain(tmp_path / "g.png", cell_size=0.01, z_scale=0.01, max_cells=10)
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(TerrainError, match="rgb.png.*greyscale.*'RGB'"):
        load_terrain(tmp_path / "rgb.png", cell_size=0.01, z_scale=0.01)
    data = (tmp_path / "g.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(TerrainError, match="cut.png"):
        load_terrain(tmp_path / "cut.png", cell_size=0.01, z_scale=0.01)


def test_load_terrain_refuses_unknown_suffixes_and_options(tmp_path):
    with pytest.raises(TerrainError, match=r"x.csv.*unsupported.*'.asc'"):
        load_terrain(tmp_path / "x.csv")
    with pytest.raises(TerrainError, match=r"x.png.*unknown option.*'zscale'"):
        load_terrain(tmp_path / "x.png", zscale=1)
    assert MAX_CELLS == 4096**2


def test_registry_matches_the_loaders():
    """Each format's declared options are exactly its loader's keyword options (besides max_cells), so
    load_terrain and the service's upload form refuse and accept the same options the loader does."""
    assert sorted(terrain_io.FORMATS) == [".asc", ".npy", ".npz", ".png", ".tif", ".tiff"]
    assert terrain_io.FORMATS[".tif"] is terrain_io.FORMATS[".tiff"]
    for suffix, fmt in terrain_io.FORMATS.items():
        params = inspect.signature(fmt.load).parameters
        keywords = [k for k, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
        assert keywords == [*fmt.options, "max_cells"], suffix
        assert params["max_cells"].default == MAX_CELLS
    assert {s for s, f in terrain_io.FORMATS.items() if f.save is not None} == {".npz", ".tif", ".tiff"}
    for name in ("load_geotiff", "load_png", "load_npy", "load_npz", "load_asc", "load_terrain", "save_terrain"):
        assert callable(getattr(terrain_io, name))


def test_loaders_check_their_arguments(tmp_path):
    np.save(tmp_path / "h.npy", ramp())
    with pytest.raises(TerrainError, match="'max_cells' must be an integer >= 4: 3"):
        load_terrain(tmp_path / "h.npy", cell_size=1.0, max_cells=3)
    with pytest.raises(TerrainError, match="'max_cells' must be an integer"):
        load_terrain(tmp_path / "h.npy", cell_size=1.0, max_cells=True)
    Image.fromarray(ramp().astype(np.uint8)).save(tmp_path / "g.png")
    with pytest.raises(TerrainError, match="'z_scale' must be finite and > 0: -1"):
        load_terrain(tmp_path / "g.png", cell_size=1.0, z_scale=-1)
    with pytest.raises(TerrainError, match="'z_offset' must be finite: inf"):
        load_terrain(tmp_path / "g.png", cell_size=1.0, z_scale=1.0, z_offset=math.inf)
    with pytest.raises(TerrainError, match="'nodata' must be a grey level"):
        load_terrain(tmp_path / "g.png", cell_size=1.0, z_scale=1.0, nodata="0")
    with pytest.raises(TerrainError, match=r"x.csv: save_terrain writes .npz or .tif, not '.csv'"):
        save_terrain(Terrain(ramp(), 1.0), tmp_path / "x.csv")
    with pytest.raises(TerrainError, match="'terrain' must be a Terrain"):
        save_terrain(ramp(), tmp_path / "x.npz")


# ---- the sample terrains --------------------------------------------------------------------------------------


def test_jacksboro_is_reprojected_to_metres():
    with rasterio.open(SAMPLES / "jacksboro.tif") as ds:
        assert ds.crs.is_geographic  # the file itself is in degrees ...
    t = load_terrain(SAMPLES / "jacksboro.tif")
    from rasterio.crs import CRS

    crs = CRS.from_user_input(t.crs)
    assert crs.is_projected and not crs.is_geographic and t.crs == "EPSG:32616"  # ... the terrain in UTM 16N
    # 3 arc-seconds is ~93 m north-south and ~74 m east-west at 36.6 N; the square output cell lies between.
    assert 70.0 < t.dx < 95.0 and t.dx == pytest.approx(t.dy)
    lo, hi = t.height_range
    assert 200.0 < lo < 300.0 and 1000.0 < hi < 1100.0  # the source grid spans 236 .. 1076 m
    assert 0.9 < t.passable.mean() < 1.0  # NaN slivers where the rotated UTM grid overhangs the source
    xmin, ymin, xmax, ymax = t.bounds
    assert 25e3 < xmax - xmin < 40e3 and 25e3 < ymax - ymin < 40e3


def test_jacksboro_reprojection_keeps_places():
    """The highest point of the source grid, found in degrees, is still (about) the highest in UTM metres."""
    from rasterio.warp import transform as warp_points

    with rasterio.open(SAMPLES / "jacksboro.tif") as ds:
        src = ds.read(1)
        r, c = np.unravel_index(np.argmax(src), src.shape)
        lon, lat = ds.xy(r, c)
    t = load_terrain(SAMPLES / "jacksboro.tif")
    (x,), (y,) = warp_points("EPSG:4326", t.crs, [lon], [lat])
    # Bilinear resampling onto 83 m cells smooths a 1076 m summit by a few metres; 20 m is a loose bound for that.
    assert t.heights[t.cell_of(x, y)] > src.max() - 20.0
    assert 35.0 < lat < 37.0 and -85.0 < lon < -84.0  # Campbell County, Tennessee


def test_robot_scale_samples():
    cone = load_terrain(SAMPLES / "cone_hill.npz")
    assert cone.shape == (121, 121) and cone.cell_size == (0.05, 0.05)
    assert cone.heights[cone.cell_of(3.0, 3.0)] == 1.5 and cone.height_range == (0.0, 1.5)
    assert cone.heights[60, 65] == 1.5  # flat summit of radius 0.25 m
    slope = math.atan((cone.heights[60, 70] - cone.heights[60, 80]) / (10 * 0.05))
    assert slope == pytest.approx(math.atan(1.5 / 2.25))

    rubble = load_terrain(SAMPLES / "rubble.npz")
    assert rubble.shape == (128, 128) and rubble.dx == 0.02
    assert 0 < (~rubble.passable).sum() < 50
    mu, k_s = rubble.surface_arrays()
    assert set(np.unique(mu[rubble.passable])) == {0.4, 0.45, 0.6}
    assert all("assumed" in entry["name"] for entry in rubble.legend.values())
    for sample in ("jacksboro.tif", "cone_hill.npz", "rubble.npz"):
        assert (SAMPLES / sample).stat().st_size < 2_000_000
