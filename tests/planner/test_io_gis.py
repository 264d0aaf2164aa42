"""Tests of the GIS inputs of planner.io and planner.crs: longitudes normalised before the UTM zone is chosen, .asc
with a .prj, band selection, the resampling choice, lon/lat points, and class rasters with a legend."""

import json
import math

import numpy as np
import pytest
import rasterio
from affine import Affine
from rasterio.warp import transform as warp_points

from hexcot.planner import (
    Battery,
    Cell,
    LonLat,
    OutOfTerrainError,
    Terrain,
    TerrainError,
    load_terrain,
    plan_route,
    prepare,
    reachable,
    sample_path,
    save_terrain,
)
from hexcot.planner.crs import normalise_lon, utm_epsg, utm_zones
from hexcot.planner.io import RESAMPLING, load_legend

WGS84_PRJ = (  # what ArcGIS writes beside a geographic grid (ESRI WKT)
    'GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],'
    'PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]]'
)
UTM16N_PRJ = (
    'PROJCS["WGS_1984_UTM_Zone_16N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,'
    '298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-87.0],'
    'PARAMETER["Scale_Factor",0.9996],PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]'
)
LEGEND = {"1": {"mu": 0.6, "k_s": 1e4, "name": "asphalt"}, "2": {"mu": 0.4, "k_s": 300.0, "name": "grass"}}


def hills(nrows, ncols, seed=0):
    """Smooth rolling ground plus a little noise, 100..900 m: every cell distinct."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:nrows, 0:ncols]
    return 500.0 + 300.0 * np.sin(r / 7.0) * np.cos(c / 9.0) + 50.0 * rng.random((nrows, ncols))


def write_tif(path, bands, *, transform, crs, nodata=None, dtype="float64"):
    if bands.ndim == 2:
        bands = bands[None]
    profile = dict(
        driver="GTiff",
        width=bands.shape[2],
        height=bands.shape[1],
        count=bands.shape[0],
        dtype=dtype,
        transform=transform,
        crs=crs,
        nodata=nodata,
    )
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(bands.astype(dtype))
    return path


def write_asc(path, heights, *, west, south, cell, nodata=-9999.0, prj=None):
    h = np.where(np.isnan(heights), nodata, heights)
    lines = [
        f"ncols {h.shape[1]}",
        f"nrows {h.shape[0]}",
        f"xllcorner {west!r}",
        f"yllcorner {south!r}",
        f"cellsize {cell!r}",
        f"NODATA_value {nodata!r}",
    ]
    lines += [" ".join(repr(float(v)) for v in row) for row in h]
    path.write_text("\n".join(lines) + "\n")
    if prj is not None:
        path.with_suffix(".prj").write_text(prj)
    return path


def geographic(path, west, *, north=36.6, nrows=60, ncols=80, d=0.01, heights=None):
    heights = hills(nrows, ncols) if heights is None else heights
    return write_tif(path, heights, transform=Affine(d, 0, west, 0, -d, north), crs="EPSG:4326")


# ---- longitudes and zones ---------------------------------------------------------------------------------


def test_zone_of_a_longitude_in_either_convention():
    assert normalise_lon(240.6) == pytest.approx(-119.4) and normalise_lon(-180.0) == -180.0
    assert normalise_lon(180.0) == -180.0 and normalise_lon(360.0) == 0.0
    assert utm_epsg(240.6, 36.3) == utm_epsg(-119.4, 36.3) == 32611
    assert utm_epsg(-119.4, -36.3) == 32711 and utm_epsg(-179.99, 10) == 32601 and utm_epsg(179.99, 10) == 32660
    assert utm_zones(-121.0, -115.0) == [10, 11] == utm_zones(239.0, 245.0)
    assert utm_zones(-120.0, -114.0) == [11]  # edges on zone boundaries close the zone
    assert utm_zones(178.0, 183.0) == [60, 1]  # across the antimeridian


def test_0_360_longitudes_give_the_same_terrain(tmp_path):
    """The issue's case: a GeoTIFF in 0..360 went to zone 60 (x ~ 4.4e6 m, half of it NaN)."""
    a = load_terrain(geographic(tmp_path / "west.tif", -119.4))
    b = load_terrain(geographic(tmp_path / "east.tif", 240.6))
    assert a.crs == b.crs == "EPSG:32611"
    assert a.shape == b.shape and a.transform == pytest.approx(b.transform, rel=1e-12, abs=1e-6)
    assert np.array_equal(a.passable, b.passable) and a.passable.mean() > 0.9
    # The same warp of the same samples: equal to float noise (well inside bilinear's own error of metres).
    assert np.nanmax(np.abs(a.heights - b.heights)) < 1e-6
    for t in (a, b):
        assert t.reprojection["utm_zone"] == "11N" and t.reprojection["zones_spanned"] == (11,)
    assert a.reprojection["from_crs"] == "EPSG:4326" and a.reprojection["resampling"] == "bilinear"


def test_jacksboro_in_0_360_is_the_shipped_terrain(tmp_path):
    with rasterio.open(sample_path("jacksboro")) as ds:
        profile, data = ds.profile, ds.read()
    t = profile["transform"]
    profile["transform"] = Affine(t.a, t.b, t.c + 360.0, t.d, t.e, t.f)  # 84.4 W as 275.6 E
    with rasterio.open(tmp_path / "east.tif", "w", **profile) as ds:
        ds.write(data)
    shipped, east = load_terrain(sample_path("jacksboro")), load_terrain(tmp_path / "east.tif")
    assert east.crs == shipped.crs == "EPSG:32616" and east.shape == shipped.shape
    assert east.passable.mean() == shipped.passable.mean() > 0.9
    assert np.nanmax(np.abs(east.heights - shipped.heights)) < 1e-6  # metres, of heights 236..1076 m


def test_a_file_spanning_two_zones_goes_to_its_centre_zone(tmp_path):
    # 123.0..117.1 W (0.1 deg cells): zones 10 (126-120 W) and 11 (120-114 W); the centre, 120.05 W, is in 10.
    t = load_terrain(geographic(tmp_path / "wide.tif", -123.0, ncols=59, nrows=30, d=0.1))
    assert t.crs == "EPSG:32610" and t.info()["reprojection"]["zones_spanned"] == [10, 11]
    u = load_terrain(geographic(tmp_path / "wide360.tif", 237.0, ncols=59, nrows=30, d=0.1))
    assert u.crs == t.crs and np.nanmax(np.abs(u.heights - t.heights)) < 1e-6


def test_a_file_across_the_antimeridian(tmp_path):
    # 179.6 E .. 180.4 E (= 179.6 W): the centre, 180, is normalised to -180: zone 1
    t = load_terrain(geographic(tmp_path / "dateline.tif", 179.6, north=-16.0))
    assert t.crs == "EPSG:32701" and t.reprojection["zones_spanned"] == (60, 1)
    assert t.passable.mean() > 0.9  # GDAL reads the source on both sides of the line


# ---- ESRI ASCII grids with their .prj ---------------------------------------------------------------------


def test_degree_asc_with_prj_equals_the_same_data_as_geotiff(tmp_path):
    h = hills(60, 80)
    h[5, 7] = np.nan
    geo = Affine(0.01, 0, -84.5, 0, -0.01, 36.8)
    tif = load_terrain(write_tif(tmp_path / "g.tif", h, transform=geo, crs="EPSG:4326", nodata=-9999))
    asc_path = write_asc(tmp_path / "g.asc", h, west=-84.5, south=36.8 - 0.6, cell=0.01, prj=WGS84_PRJ)
    asc = load_terrain(asc_path)
    assert asc.crs == tif.crs == "EPSG:32616" and asc.transform == pytest.approx(tif.transform, abs=1e-6)
    assert asc.shape == tif.shape and np.array_equal(asc.passable, tif.passable)
    np.testing.assert_allclose(asc.heights, tif.heights, rtol=0, atol=1e-9, equal_nan=True)
    assert asc.reprojection_info() == tif.reprojection_info()
    assert 800.0 < asc.dx < 1000.0  # 0.01 deg is ~890 m east-west and 1112 m north-south at 36.5 N, not 0.01 m

    # crs given explicitly (overrides the .prj, as gdal's -a_srs does)
    same = load_terrain(asc_path, crs="EPSG:4326")
    np.testing.assert_array_equal(same.heights, asc.heights)
    # without the .prj nor a crs: refused, naming the rule, the value and the advice
    asc_path.with_suffix(".prj").unlink()
    with pytest.raises(TerrainError, match=r"no CRS.*look like degrees.*\.prj.*'crs'") as info:
        load_terrain(asc_path)
    assert "0.01 x 0.01" in str(info.value) and "(-84.5, 36.2)" in str(info.value)


def test_asc_with_a_projected_prj_and_robot_scale_asc_without_one(tmp_path):
    h = hills(20, 30)
    t = load_terrain(write_asc(tmp_path / "u.asc", h, west=700000.0, south=4050000.0, cell=30.0, prj=UTM16N_PRJ))
    assert t.crs == "EPSG:32616" and t.reprojection is None and t.dx == 30.0
    np.testing.assert_array_equal(t.heights, h)
    # The shipped robot-scale terrains (5 and 2 cm cells near the origin) have no CRS and must still load from .asc.
    for sample in ("cone_hill", "switchback_hill", "rubble"):
        s = load_terrain(sample_path(sample))
        path = write_asc(tmp_path / f"{sample}.asc", s.heights, west=-0.5 * s.dx, south=-0.5 * s.dy, cell=s.dx)
        u = load_terrain(path)
        assert u.crs is None and np.array_equal(u.passable, s.passable)
    with pytest.raises(TerrainError, match="'crs' is not a CRS"):
        load_terrain(path, crs="EPSG:999999")
    path.with_suffix(".prj").write_text("not a CRS")
    with pytest.raises(TerrainError, match=r"\.prj is not a CRS"):
        load_terrain(path)


# ---- bands -------------------------------------------------------------------------------------------------


def test_multi_band_rasters_need_a_band(tmp_path):
    rgb = np.stack([np.full((4, 5), 10.0 * (i + 1)) + np.arange(5) for i in range(3)])
    path = write_tif(tmp_path / "rgb.tif", rgb, transform=Affine(1, 0, 0, 0, -1, 4), crs="EPSG:32614", dtype="uint8")
    with pytest.raises(TerrainError, match=r"3 bands .*'band' 1\.\.3 \(CLI --band N, upload field 'band'\)"):
        load_terrain(path)
    for band in (1, 2, 3):
        t = load_terrain(path, band=band)
        np.testing.assert_array_equal(t.heights, rgb[band - 1])
    for bad in (4, 0, True, 1.5):
        with pytest.raises(TerrainError, match="'band'"):
            load_terrain(path, band=bad)
    one = write_tif(tmp_path / "one.tif", rgb[1], transform=Affine(1, 0, 0, 0, -1, 4), crs="EPSG:32614")
    np.testing.assert_array_equal(load_terrain(one, band=1).heights, load_terrain(one).heights)
    with pytest.raises(TerrainError, match=r"'band' must be in 1\.\.1"):
        load_terrain(one, band=2)
    with pytest.raises(TerrainError, match="unknown option"):
        load_terrain(sample_path("cone_hill"), band=1)


# ---- resampling --------------------------------------------------------------------------------------------


def test_resampling_choice_and_the_peak_height(tmp_path):
    """A ridge of two cells at 2000 m on 1000 m ground, near zone 31's central meridian (3 E) at the equator:
    cells 0.001 x 0.0012 deg (111 x 133 m), so the ~121 m UTM cells sample every source row and, within the
    ridge, at least one cell centre."""
    nrows, ncols = 41, 41
    h = np.full((nrows, ncols), 1000.0) + np.add.outer(np.arange(nrows), np.arange(ncols)) * 0.1
    h[20, 20:22] = 2000.0
    path = write_tif(tmp_path / "peak.tif", h, transform=Affine(0.001, 0, 2.98, 0, -0.0012, 0.5), crs="EPSG:4326")
    peaks = {}
    for how in RESAMPLING:
        t = load_terrain(path, resampling=how)
        assert t.crs == "EPSG:32631" and t.info()["reprojection"]["resampling"] == how
        peaks[how] = t.height_range[1]
    assert peaks["nearest"] == 2000.0  # a sample of the file, exactly
    nearest = load_terrain(path, resampling="nearest")
    assert set(np.unique(nearest.heights[nearest.passable])) <= set(np.unique(h))
    # interpolating lowers the one-cell-wide ridge (measured: bilinear 1702.6 m, cubic 1849.9 m)
    assert peaks["bilinear"] < 2000.0 - 50.0
    assert peaks["cubic"] != peaks["bilinear"]
    assert load_terrain(path).height_range[1] == peaks["bilinear"]  # the default
    with pytest.raises(TerrainError, match="'resampling' must be one of nearest, bilinear, cubic: 'lanczos'"):
        load_terrain(path, resampling="lanczos")
    # recorded through an .npz round trip (uploads are stored so)
    save_terrain(nearest, tmp_path / "n.npz")
    back = load_terrain(tmp_path / "n.npz")
    assert back.info()["reprojection"] == nearest.info()["reprojection"] and json.dumps(back.info())


def test_jacksboro_peak_by_resampling():
    """The shipped DEM's summit (1076 m in the file): nearest keeps it, bilinear and cubic lower it."""
    peaks = {how: load_terrain(sample_path("jacksboro"), resampling=how).height_range[1] for how in RESAMPLING}
    assert peaks["nearest"] == 1076.0
    assert 1065.0 < peaks["bilinear"] < peaks["cubic"] < 1076.0  # measured 1071.9 and 1074.1


# ---- lon/lat points ----------------------------------------------------------------------------------------


def test_route_from_lonlat_equals_route_from_the_projected_point():
    t = load_terrain(sample_path("jacksboro"))
    start_ll, goal_ll = (-84.30, 36.55), (-84.20, 36.62)
    (x0, x1), (y0, y1) = warp_points("EPSG:4326", t.crs, [start_ll[0], goal_ll[0]], [start_ll[1], goal_ll[1]])
    a = plan_route(t, LonLat(*start_ll), LonLat(*goal_ll))
    b = plan_route(t, (x0, y0), (x1, y1))
    assert np.array_equal(a.cells, b.cells) and a.totals()["energy_j"] == b.totals()["energy_j"]
    assert t.resolve(LonLat(start_ll[0] + 360.0, start_ll[1])) == t.cell_of(x0, y0)  # 0..360 too
    assert t.xy_of_lonlat(*start_ll) == pytest.approx((x0, y0), abs=1e-6)


def test_lonlat_points_are_checked():
    t = load_terrain(sample_path("jacksboro"))
    # reported in degrees, with the terrain's lon/lat box, then in map metres
    box = "which lies within lon -84.423286 .. -84.066866, lat 36.438817 .. 36.740689 deg"
    with pytest.raises(OutOfTerrainError) as exc:
        t.resolve(LonLat(-80.0, 36.55))
    assert str(exc.value).startswith(f"point (lon, lat) = (-80.0, 36.55) deg is outside the terrain 'jacksboro', {box}")
    assert "(in map metres: (x, y) = (1126938.718, 4067827.141) m, bounds (xmin, ymin, xmax, ymax) = (730939" in str(
        exc.value
    )
    with pytest.raises(OutOfTerrainError) as exc:
        t.resolve(LonLat(0.0, 0.0))  # 84 deg from zone 16's meridian: PROJ refuses (found by the fuzzer)
    assert str(exc.value).endswith(f"{box}; it cannot be projected to EPSG:32616")
    assert t.lonlat_bounds() == pytest.approx((-84.423286, 36.438817, -84.066866, 36.740689), abs=1e-6)
    assert t.resolve(LonLat(-84.3, 36.55)) == t.cell_of(*t.xy_of_lonlat(-84.3, 36.55))  # inside the box: on it
    with pytest.raises(TerrainError, match="'lat' must be within"):
        t.resolve(LonLat(-84.3, 91.0))
    with pytest.raises(TerrainError, match="'lon' must be within"):
        t.resolve(LonLat(-184.3, 36.0))
    cone = load_terrain(sample_path("cone_hill"))
    with pytest.raises(TerrainError, match="needs a terrain with a CRS; the terrain 'cone_hill' has none"):
        cone.resolve(LonLat(0.0, 0.0))


# ---- class rasters -----------------------------------------------------------------------------------------


def _class_files(tmp_path, *, crs="EPSG:32614", transform=None, shape=(12, 16)):
    h = hills(*shape) * 0.001  # gentle: 0.5..0.9 m over 0.5 m cells
    transform = transform or Affine(0.5, 0, 600000.0, 0, -0.5, 4100000.0)
    classes = np.where(np.add.outer(np.arange(shape[0]), np.arange(shape[1])) % 5 < 2, 1, 2).astype(np.uint8)
    dem = write_tif(tmp_path / "dem.tif", h, transform=transform, crs=crs)
    cls = write_tif(tmp_path / "cls.tif", classes, transform=transform, crs=crs, dtype="uint8")
    legend = tmp_path / "legend.json"
    legend.write_text(json.dumps(LEGEND))
    return h, classes, dem, cls, legend, transform


def test_class_raster_and_legend_give_the_npz_layers_costs(tmp_path):
    h, classes, dem, cls, legend, transform = _class_files(tmp_path)
    t = load_terrain(dem, classes=cls, legend=legend)
    ref = Terrain(h, 0.5, transform=tuple(transform)[:6], crs="EPSG:32614", classes=classes, legend=LEGEND)
    save_terrain(ref, tmp_path / "ref.npz")
    ref = load_terrain(tmp_path / "ref.npz")
    np.testing.assert_array_equal(t.classes, ref.classes)
    assert dict(t.legend) == dict(ref.legend) and t.legend[1]["name"] == "asphalt"
    g, gr = prepare(t), prepare(ref)
    np.testing.assert_array_equal(g.classes, gr.classes)
    battery = Battery(5e-3)
    a, b = reachable(t, Cell(6, 8), battery), reachable(ref, Cell(6, 8), battery)
    np.testing.assert_array_equal(a.energy_to_reach, b.energy_to_reach)  # every cell's cost, bit for bit
    assert np.isfinite(a.energy_to_reach).sum() > 150  # of 192: most of the grid is costed
    r1, r2 = plan_route(t, Cell(0, 0), Cell(11, 15)), plan_route(ref, Cell(0, 0), Cell(11, 15))
    assert r1.totals()["energy_j"] == r2.totals()["energy_j"]
    # the surfaces matter: the same DEM on one surface everywhere costs something else
    plain = load_terrain(dem)
    assert plan_route(plain, Cell(0, 0), Cell(11, 15)).totals()["energy_j"] != r1.totals()["energy_j"]


def test_class_raster_nodata_is_impassable_and_geographic_classes_stay_classes(tmp_path):
    h, classes, dem, _, legend, transform = _class_files(tmp_path)
    cls = write_tif(tmp_path / "holes.tif", classes, transform=transform, crs="EPSG:32614", dtype="uint8", nodata=0)
    with rasterio.open(cls, "r+") as ds:
        data = ds.read(1)
        data[3, 4] = 0
        ds.write(data, 1)
    t = load_terrain(dem, classes=cls, legend=legend)
    assert not t.passable[3, 4] and t.passable.sum() == h.size - 1

    geo = Affine(0.001, 0, -84.5, 0, -0.001, 36.6)
    write_tif(tmp_path / "gdem.tif", hills(30, 40), transform=geo, crs="EPSG:4326")
    gcls = (np.arange(30 * 40).reshape(30, 40) % 2 + 1).astype(np.uint8)
    write_tif(tmp_path / "gcls.tif", gcls, transform=geo, crs="EPSG:4326", dtype="uint8")
    g = load_terrain(tmp_path / "gdem.tif", classes=tmp_path / "gcls.tif", legend=legend, resampling="cubic")
    assert g.crs == "EPSG:32616" and g.classes.shape == g.shape
    assert set(np.unique(g.classes[g.passable])) == {1, 2}  # nearest, whatever the heights' resampling


def test_misaligned_class_raster_is_refused(tmp_path):
    h, classes, dem, cls, legend, transform = _class_files(tmp_path)
    half_cell_east = Affine(0.5, 0, 600000.25, 0, -0.5, 4100000.0)
    shifted = write_tif(tmp_path / "shifted.tif", classes, transform=half_cell_east, crs="EPSG:32614", dtype="uint8")
    other_crs = write_tif(tmp_path / "crs.tif", classes, transform=transform, crs="EPSG:32615", dtype="uint8")
    small = write_tif(tmp_path / "small.tif", classes[:-1], transform=transform, crs="EPSG:32614", dtype="uint8")
    floats = write_tif(tmp_path / "floats.tif", classes + 0.5, transform=transform, crs="EPSG:32614")
    for path, match in (
        (shifted, r"must be aligned with the DEM dem\.tif.*transform"),
        (other_crs, r"CRS EPSG:32615 != the DEM's EPSG:32614"),
        (small, r"shape \(11, 16\) != the DEM's \(12, 16\)"),
        (floats, "must hold integer class codes: dtype float64"),
    ):
        with pytest.raises(TerrainError, match=match) as info:
            load_terrain(dem, classes=path, legend=legend)
        assert f"{dem}: 'classes' {path}: " in str(info.value)  # the message names both files
    with pytest.raises(TerrainError, match="'classes' .* and 'legend' go together: 'legend' is missing"):
        load_terrain(dem, classes=cls)
    one_class = tmp_path / "one.json"
    one_class.write_text(json.dumps({"1": LEGEND["1"]}))
    with pytest.raises(TerrainError, match=r"'legend' must cover every class on passable cells; missing \[2\]"):
        load_terrain(dem, classes=cls, legend=one_class)
    bad = tmp_path / "bad.json"
    bad.write_text('{"1": {"mu": -1, "k_s": 100}}')
    with pytest.raises(TerrainError, match=r"legend\[1\]"):
        load_legend(bad)
    bad.write_text("{not json")
    with pytest.raises(TerrainError, match="must be a JSON object"):
        load_legend(bad)
    assert math.isclose(load_legend(legend)[2]["k_s"], 300.0)
