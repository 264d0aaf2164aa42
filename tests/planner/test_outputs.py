"""Tests of the route / range outputs: planner.geojson (GeoJSON, RFC 7946) and planner.plot (PNG maps)."""

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from rasterio.warp import transform as warp

from hexcot.planner import Battery, Cell, PlannerError, Terrain, load_terrain, plan_route, reachable
from hexcot.planner.geojson import (
    CRS_NOTE,
    HEIGHT_REFERENCE,
    mask_polygons,
    range_features,
    route_feature,
    write_geojson,
)
from hexcot.planner.plot import plot_route

SAMPLES = Path(__file__).resolve().parents[2] / "data" / "terrains"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
UTM = "EPSG:32616"


def shoelace(ring) -> float:
    """Signed area of a closed ring of (x, y) [m^2]; > 0 counter-clockwise."""
    r = np.asarray(ring, dtype=float)[:, :2]
    return 0.5 * float(np.dot(r[:-1, 0], r[1:, 1]) - np.dot(r[1:, 0], r[:-1, 1]))


def polygons_of(geometry) -> list:
    if geometry["type"] == "Polygon":
        return [geometry["coordinates"]]
    assert geometry["type"] == "MultiPolygon"
    return geometry["coordinates"]


def default_mode() -> int:
    """Permissions a newly created file gets here (0o666 less the umask), as an atomic write must keep."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def strict_json(obj) -> str:
    return json.dumps(obj, allow_nan=False)  # raises ValueError on NaN / inf anywhere


@pytest.fixture(scope="module")
def cone():
    return load_terrain(SAMPLES / "switchback_hill.npz")


@pytest.fixture(scope="module")
def cone_route(cone):
    # a battery too small for the whole climb, so runs_out_at and point_of_no_return are set
    return plan_route(cone, Cell(5, 5), Cell(60, 60), battery=Battery(0.0001))


@pytest.fixture(scope="module")
def cone_range(cone):
    rng = reachable(cone, Cell(5, 5), Battery(0.00004))
    assert 0 < rng.reachable.mean() < 1, "the test wants a partial range on the cone"
    return rng


@pytest.fixture(scope="module")
def utm():
    """A small gentle bowl in UTM zone 16N (near Jacksboro, TN), 0.5 m cells, with one impassable cell."""
    yy, xx = np.mgrid[0:24, 0:30] * 0.5
    heights = 0.01 * ((xx - 7.0) ** 2 + (yy - 6.0) ** 2) ** 0.5
    heights[12, 15] = np.nan
    return Terrain(heights, 0.5, transform=(0.5, 0.0, 745000.0, 0.0, -0.5, 4052000.0), crs=UTM, name="utm-bowl")


# ---- route Feature ----------------------------------------------------------------------------------------------


def test_route_feature_without_crs_is_a_linestring_in_map_metres(cone, cone_route):
    f = route_feature(cone_route, cone)
    strict_json(f)
    assert f["type"] == "Feature" and f["geometry"]["type"] == "LineString"
    coords = np.array(f["geometry"]["coordinates"])
    assert coords.shape == (len(cone_route.cells), 2)  # RFC 7946: no third coordinate for non-ellipsoidal heights
    # map coordinates as they are, rounded to 4 decimals (0.1 mm)
    np.testing.assert_allclose(coords, cone_route.xy, rtol=0, atol=5.1e-5)
    np.testing.assert_allclose(f["properties"]["height_m"], cone_route.z, rtol=0, atol=5.1e-5)
    assert f["properties"]["height_reference"] == HEIGHT_REFERENCE
    assert f["crs_note"] == CRS_NOTE
    props = f["properties"]
    for key, value in cone_route.totals().items():
        assert props[key] == pytest.approx(value, rel=1e-12), key
    assert props["objective"] == "energy" and props["connectivity"] == cone_route.connectivity
    assert props["vertices"] == len(cone_route.cells) and props["source_crs"] is None
    assert props["battery"]["runs_out"] is True
    assert props["battery"]["runs_out_at"]["index"] == cone_route.battery.runs_out_at
    assert "lon" not in props["battery"]["runs_out_at"]  # no CRS, no lon/lat
    assert "profile" not in props
    assert len(route_feature(cone_route, cone, profile=True)["properties"]["profile"]["segment_cot"]) == len(
        cone_route.seg_cot
    )


def test_one_vertex_route_is_a_point_and_its_nan_mean_cot_is_null(cone):
    route = plan_route(cone, Cell(5, 5), Cell(5, 5))
    assert math.isnan(route.mean_cot)  # zero distance: the JSON must not carry the NaN
    f = route_feature(route, cone)
    strict_json(f)
    assert f["geometry"] == {"type": "Point", "coordinates": [*cone.xy_of(5, 5)]}
    assert f["properties"]["height_m"] == [0.0]
    assert f["properties"]["mean_cot"] is None


def test_route_feature_with_crs_is_lon_lat_and_round_trips_to_map_metres(utm):
    route = plan_route(utm, Cell(2, 2), Cell(20, 27), battery=Battery(5e-5))
    f = route_feature(route, utm)
    strict_json(f)
    assert "crs_note" not in f
    coords = np.array(f["geometry"]["coordinates"])
    assert coords.shape == (len(route.cells), 2)  # lon, lat only: the DEM's heights are not ellipsoidal
    lon, lat = coords[:, 0], coords[:, 1]
    assert np.all((-84.3 < lon) & (lon < -84.2)) and np.all((36.5 < lat) & (lat < 36.7))  # near Jacksboro, TN
    assert np.all(np.diff(lon)[np.diff(route.xy[:, 0]) > 0] > 0)  # east is increasing longitude
    x, y = warp("EPSG:4326", UTM, lon.tolist(), lat.tolist())
    # 8 decimals of a degree move a point by < 0.6 mm per axis; the projection round trip is exact to ~1e-9 m
    np.testing.assert_allclose(np.column_stack([x, y]), route.xy, rtol=0, atol=1e-3)
    np.testing.assert_allclose(f["properties"]["height_m"], route.z, rtol=0, atol=5.1e-5)  # heights stay metres
    props = f["properties"]
    assert props["source_crs"] == UTM
    out = props["battery"]["runs_out_at"]
    assert route.battery.runs_out and out is not None
    bx, by = warp("EPSG:4326", UTM, [out["lon"]], [out["lat"]])
    assert (bx[0], by[0]) == (pytest.approx(out["x"], abs=1e-3), pytest.approx(out["y"], abs=1e-3))


def test_route_feature_refuses_another_terrain(cone, cone_route, utm):
    with pytest.raises(PlannerError, match="crs"):
        route_feature(cone_route, utm)
    with pytest.raises(PlannerError, match="Route"):
        route_feature({"type": "Feature"}, cone)


# ---- range FeatureCollection ------------------------------------------------------------------------------------


def test_range_polygons_area_equals_area_m2_without_crs(cone, cone_range):
    fc = range_features(cone_range, cone)
    strict_json(fc)
    assert fc["type"] == "FeatureCollection" and fc["crs_note"] == CRS_NOTE
    area, start, far = fc["features"]
    assert [f["properties"]["role"] for f in fc["features"]] == ["reachable_area", "start", "farthest"]
    # no CRS: the output coordinates are the map coordinates, so the shoelace area is in m^2
    polys = polygons_of(area["geometry"])
    total = sum(shoelace(ring) for poly in polys for ring in poly)
    assert total == pytest.approx(cone_range.area_m2, rel=1e-6)
    for poly in polys:  # RFC 7946 right-hand rule: exterior counter-clockwise, holes clockwise
        assert shoelace(poly[0]) > 0 and all(shoelace(hole) < 0 for hole in poly[1:])
        assert all(ring[0] == ring[-1] for ring in poly)
    p = area["properties"]
    assert p["area_m2"] == cone_range.area_m2 and p["budget_j"] == cone_range.budget_j
    assert p["round_trip"] is False and p["flat_range_m"] == cone_range.flat_range_m
    assert p["farthest_distance_m"] == cone_range.farthest["distance_m"]
    assert start["geometry"]["coordinates"] == list(cone_range.start_xy)  # two-dimensional (RFC 7946)
    assert start["properties"]["height_m"] == round(float(cone.heights[cone_range.start]), 4)
    assert far["geometry"]["coordinates"] == pytest.approx(
        [cone_range.farthest["x"], cone_range.farthest["y"]], abs=5.1e-5
    )
    assert far["properties"]["distance_m"] == cone_range.farthest["distance_m"]
    assert far["properties"]["duration_s"] == cone_range.farthest["duration_s"] > 0  # an energy range's too


def test_range_with_crs_is_lon_lat_and_its_map_polygons_carry_the_area(utm):
    rng = reachable(utm, Cell(6, 6), Battery(5e-5), round_trip=True)
    assert 0 < rng.reachable.mean() < 1
    fc = range_features(rng, utm)
    strict_json(fc)
    assert "crs_note" not in fc
    # the area, in map coordinates before the lon/lat conversion
    polys = mask_polygons(rng.reachable, utm)
    assert sum(shoelace(r) for poly in polys for r in poly) == pytest.approx(rng.area_m2, rel=1e-6)
    out = polygons_of(fc["features"][0]["geometry"])
    assert [len(r) for p in out for r in p] == [len(r) for p in polys for r in p]
    lonlat = np.concatenate([np.asarray(r) for p in out for r in p])
    assert np.all((-84.3 < lonlat[:, 0]) & (lonlat[:, 0] < -84.2) & (36.5 < lonlat[:, 1]) & (lonlat[:, 1] < 36.7))
    x, y = warp("EPSG:4326", UTM, lonlat[:, 0].tolist(), lonlat[:, 1].tolist())
    np.testing.assert_allclose(
        np.column_stack([x, y]), np.concatenate([r for p in polys for r in p]), rtol=0, atol=1e-3
    )
    assert fc["features"][0]["properties"]["round_trip"] is True


def test_infinite_values_become_null(cone, cone_range):
    odd = dataclasses.replace(cone_range, flat_range_m=math.inf)
    fc = range_features(odd, cone)
    strict_json(fc)
    assert fc["features"][0]["properties"]["flat_range_m"] is None


def test_mask_polygons_area_and_orientation_on_random_masks():
    # random masks have holes, islands and cells touching only at a corner
    gen = np.random.default_rng(0)
    t = Terrain(np.zeros((17, 23)), (0.3, 0.7), transform=(0.3, 0.0, 100.0, 0.0, -0.7, 50.0))
    for _ in range(20):
        mask = gen.random(t.shape) < gen.uniform(0.2, 0.8)
        polys = mask_polygons(mask, t)
        areas = [shoelace(r) for p in polys for r in p]
        assert sum(areas) == pytest.approx(mask.sum() * 0.3 * 0.7, rel=1e-9)
        for p in polys:
            assert shoelace(p[0]) > 0 and all(shoelace(h) < 0 for h in p[1:])
    assert mask_polygons(np.zeros(t.shape, bool), t) == []
    with pytest.raises(PlannerError, match="shape"):
        mask_polygons(np.ones((3, 3), bool), t)


# ---- writing ----------------------------------------------------------------------------------------------------


def test_write_geojson_is_atomic_and_strict(tmp_path, cone, cone_route):
    f = route_feature(cone_route, cone)
    path = write_geojson(f, tmp_path / "route.geojson")
    assert json.loads(path.read_text(encoding="utf-8")) == f
    assert path.stat().st_mode & 0o777 == default_mode()
    assert [p.name for p in tmp_path.iterdir()] == ["route.geojson"]  # no temporary file left behind
    with pytest.raises(PlannerError, match="NaN"):
        write_geojson({"type": "Feature", "properties": {"x": math.nan}}, tmp_path / "bad.geojson")
    assert [p.name for p in tmp_path.iterdir()] == ["route.geojson"]


# ---- plots ------------------------------------------------------------------------------------------------------


def is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize("what", ["route", "range", "both"])
def test_plot_writes_a_png(tmp_path, cone, cone_route, cone_range, what):
    route = cone_route if what in ("route", "both") else None
    rng = cone_range if what in ("range", "both") else None
    path = plot_route(cone, route, rng, path=tmp_path / f"{what}.png")
    assert path == tmp_path / f"{what}.png" and is_png(path)
    assert path.stat().st_size > 10_000 and path.stat().st_mode & 0o777 == default_mode()
    assert [p.name for p in tmp_path.iterdir()] == [f"{what}.png"]


def test_plot_with_crs_holes_and_a_title(tmp_path, utm):
    route = plan_route(utm, Cell(2, 2), Cell(20, 27))
    rng = reachable(utm, Cell(20, 27), Battery(5e-5))
    path = plot_route(utm, route, rng, path=tmp_path / "utm.png", title="a bowl")
    assert is_png(path) and path.stat().st_size > 10_000


def test_plot_refuses_a_range_of_another_terrain(tmp_path, cone, utm, cone_range):
    with pytest.raises(PlannerError, match="rng"):
        plot_route(utm, rng=cone_range, path=tmp_path / "x.png")
    assert not any(tmp_path.iterdir())
