"""Range outputs for GIS: the range GeoTIFF (cost to reach, movement direction, reachable mask) with the terrain's
transform and CRS; time isochrones (objective "time" with a duration budget), one way and out and back."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio
from rasterio.io import MemoryFile

from hexcot.planner import Battery, BudgetError, Cell, PlannerError, Terrain, plan_route, prepare, reachable
from hexcot.planner.geojson import range_features
from hexcot.planner.georaster import range_bands, range_geotiff, write_range_geotiff
from hexcot.planner.graph import default_table
from hexcot.planner.neighbours import max_length_error

UTM = "EPSG:32616"


@pytest.fixture(scope="module")
def rough():
    """A rough, partly impassable UTM terrain (0.05 m cells): costs without ties, some cells out of reach."""
    rng = np.random.default_rng(7)
    z = np.cumsum(rng.normal(0.0, 0.004, (48, 56)), axis=1) + rng.normal(0.0, 0.002, (48, 56))
    z[20:28, 30] = np.nan  # a wall with a gap
    z[5, 5] = np.nan
    return Terrain(z, 0.05, transform=(0.05, 0.0, 745000.0, 0.0, -0.05, 4052000.0), crs=UTM, name="rough")


def read_tiff(data: bytes):
    with MemoryFile(data) as mem, mem.open() as ds:
        return {
            "crs": ds.crs,
            "transform": ds.transform,
            "descriptions": ds.descriptions,
            "units": ds.units,
            "nodata": ds.nodata,
            "tags": ds.tags(),
            "bands": {d: ds.read(i + 1) for i, d in enumerate(ds.descriptions)},
            "shape": (ds.height, ds.width),
        }


# ---- the GeoTIFF ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("round_trip", [False, True])
def test_range_geotiff_reads_back_with_the_terrains_crs_transform_and_energies(rough, round_trip, tmp_path):
    rng = reachable(rough, Cell(24, 10), Battery(2e-5), round_trip=round_trip)
    assert 0.05 < rng.reachable.mean() < 0.9  # a partial range: cells in, cells out
    path = write_range_geotiff(rng, rough, tmp_path / "range.tif")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["range.tif"]  # written to a temporary name and renamed
    with rasterio.open(path) as ds:
        assert ds.crs == rasterio.crs.CRS.from_string(UTM)
        assert tuple(ds.transform)[:6] == rough.transform
        assert (ds.height, ds.width) == rough.shape and ds.dtypes[0] == "float64"
        want = ["energy_to_reach_j", "movement_direction_deg", "reachable"]
        if round_trip:
            want.insert(1, "energy_out_and_back_j")
        assert list(ds.descriptions) == want
        assert ds.units[0] == "J" and ds.units[want.index("movement_direction_deg")] == "deg"
        bands = {d: ds.read(i + 1) for i, d in enumerate(ds.descriptions)}
        assert math.isnan(ds.nodata)
        assert ds.tags()["HEXCOT_OBJECTIVE"] == "energy" and float(ds.tags()["HEXCOT_BUDGET_J"]) == rng.budget_j
    within = rng.energy_to_reach <= rng.budget_j
    energy = bands["energy_to_reach_j"]
    np.testing.assert_array_equal(np.isnan(energy), ~within)  # nodata where not reached within the budget
    np.testing.assert_array_equal(energy[within], rng.energy_to_reach[within])  # the same float64 numbers
    np.testing.assert_array_equal(bands["reachable"], rng.reachable.astype(float))
    if round_trip:
        both = bands["energy_out_and_back_j"]
        assert rng.energy_to_return is not None
        np.testing.assert_array_equal(np.isnan(both), ~rng.reachable)
        np.testing.assert_array_equal(both[rng.reachable], (rng.energy_to_reach + rng.energy_to_return)[rng.reachable])
        assert np.all(both[rng.reachable] <= rng.budget_j)
        assert rng.reachable.sum() < within.sum()  # out and back reaches less than one way


def test_range_geotiff_replaces_a_file_and_keeps_a_terrain_without_crs_in_map_metres(tmp_path):
    t = Terrain(np.zeros((9, 12)), 0.5)
    rng = reachable(t, Cell(4, 6), Battery(2e-5))
    out = tmp_path / "r.tif"
    out.write_bytes(b"old")
    write_range_geotiff(rng, t, out)
    got = read_tiff(out.read_bytes())
    assert got["crs"] is None and tuple(got["transform"])[:6] == t.affine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.tif"]
    with pytest.raises(PlannerError, match="not computed on this terrain"):
        range_geotiff(rng, Terrain(np.zeros((9, 13)), 0.5))


def test_movement_direction_follows_the_predecessor_moves_back_to_the_start(rough):
    g = prepare(rough)
    rng = g.reach(Cell(24, 10), Battery(2e-5))
    got = read_tiff(range_geotiff(rng, rough))["bands"]["movement_direction_deg"]
    np.testing.assert_array_equal(
        got, np.where(rng.energy_to_reach <= rng.budget_j, rng.movement_direction_deg(), np.nan)
    )
    offs = g.nbr.offsets
    angles = np.degrees(np.arctan2(-offs[:, 0] * rough.dy, offs[:, 1] * rough.dx)) % 360.0
    assert len(set(np.round(angles, 9))) == len(offs)  # each direction names one move
    res = g.search(24 * rough.shape[1] + 10, max_cost=rng.budget_j)
    W = rough.shape[1]
    rows, cols = np.nonzero(rng.reachable)
    picks = np.random.default_rng(0).choice(rows.size, 60, replace=False)
    for i in picks:
        r, c = int(rows[i]), int(cols[i])
        walked = [(r, c)]
        while (r, c) != (24, 10):  # follow the directions backwards: step against the move into each cell
            assert 0.0 <= got[r, c] < 360.0
            k = int(np.argmin(np.abs((angles - got[r, c] + 180.0) % 360.0 - 180.0)))
            r, c = r - int(offs[k, 0]), c - int(offs[k, 1])
            # costs fall towards the start (to the last bit: the reweighted sums may round 1 ulp the other way)
            assert rng.energy_to_reach[r, c] <= rng.energy_to_reach[walked[-1]] * (1 + 1e-12)
            walked.append((r, c))
        path = g.path(res, int(rows[i]) * W + int(cols[i]))
        assert [tuple(p) for p in path] == walked[::-1]  # the best path, as the search's predecessors give it
    assert math.isnan(got[24, 10])  # the start: no move into it


def test_movement_direction_is_counter_clockwise_from_east():
    t = Terrain(np.zeros((11, 11)), 1.0)
    d = reachable(t, Cell(5, 5), Battery(1.0), connectivity=16).movement_direction_deg()
    assert d[5, 8] == 0.0 and d[2, 5] == 90.0 and d[5, 2] == 180.0 and d[8, 5] == 270.0  # east, north, west, south
    assert d[4, 7] == pytest.approx(math.degrees(math.atan2(1, 2)))  # a knight move, 1 north and 2 east: 26.57
    assert d[2, 2] == pytest.approx(135.0)  # north-west
    assert math.isnan(d[5, 5])


# ---- time isochrones ----------------------------------------------------------------------------------------------


def test_time_isochrone_on_flat_ground_is_the_disc_of_speed_times_budget():
    n, cell = 121, 0.05
    t = Terrain(np.zeros((n, n)), cell)
    budget = 6.0
    rng = reachable(t, Cell(60, 60), objective="time", max_duration_s=budget)
    table = default_table()
    speed = float(np.asarray(table.speed(0.0, 0.0, 0.5, 100.0)))  # the paper's surface on level ground [m/s]
    radius = speed * budget
    assert rng.flat_range_m == pytest.approx(radius, rel=1e-12)
    assert 1.0 < radius < 0.5 * (n - 1) * cell  # the disc fits on the grid
    r, c = np.mgrid[0:n, 0:n]
    dist = np.hypot(r - 60, c - 60) * cell
    # A grid path is at least the straight line and at most max_length_error(16) = 1.028 times it:
    inner, outer = radius / max_length_error(16), radius
    assert np.all(rng.reachable[dist <= inner * (1 - 1e-12)])
    assert not np.any(rng.reachable[dist > outer * (1 + 1e-12)])
    np.testing.assert_allclose(rng.duration_to_reach[rng.reachable] * speed, dist[rng.reachable] * 1.0, rtol=0.03)
    assert np.all(rng.duration_to_reach[rng.reachable] * speed >= dist[rng.reachable] * (1 - 1e-12))
    assert rng.area_m2 == pytest.approx(math.pi * radius**2, rel=0.04)
    assert rng.farthest["duration_s"] <= budget and rng.farthest["distance_m"] > inner
    # the energy along the fastest paths: on level ground, COT(0) m g times the length walked
    per_m = float(np.asarray(table.cot(0.0, 0.0, 0.5, 100.0))) * table.robot.mass * 9.81
    np.testing.assert_allclose(
        rng.energy_to_reach[rng.reachable], rng.duration_to_reach[rng.reachable] * speed * per_m, rtol=1e-3
    )
    back = reachable(t, Cell(60, 60), objective="time", max_duration_s=budget, round_trip=True)
    assert np.all(back.reachable[dist <= 0.5 * inner * (1 - 1e-12)])  # out and back on level ground: half way
    assert not np.any(back.reachable[dist > 0.5 * outer * (1 + 1e-12)])


def test_time_range_matches_least_time_routes_and_keeps_its_energy(rough):
    rng = reachable(rough, Cell(24, 10), objective="time", max_duration_s=4.0, round_trip=True)
    assert rng.objective == "time" and rng.battery is None and rng.budget_j is None
    assert 0.05 < rng.reachable.mean() < 0.9
    within = rng.duration_to_reach <= 4.0
    pick = np.random.default_rng(1)
    goals = [tuple(int(v) for v in np.argwhere(m)[pick.integers(m.sum())]) for m in (rng.reachable,) * 3]
    goals += [tuple(int(v) for v in np.argwhere(m)[pick.integers(m.sum())]) for m in (within & ~rng.reachable,) * 3]
    for goal in goals:
        route = plan_route(rough, Cell(24, 10), Cell(*goal), objective="time")
        assert rng.duration_to_reach[goal] == pytest.approx(route.duration_s, rel=1e-9)
        assert rng.energy_to_reach[goal] == pytest.approx(route.energy_j, rel=1e-9)  # energy along that path
        if rng.reachable[goal]:  # the first three
            way_back = plan_route(rough, Cell(*goal), Cell(24, 10), objective="time")
            assert rng.duration_to_return[goal] == pytest.approx(way_back.duration_s, rel=1e-9)
            assert rng.energy_to_return[goal] == pytest.approx(way_back.energy_j, rel=1e-9)
    d = rng.to_dict()
    assert d["objective"] == "time" and d["max_duration_s"] == 4.0 and d["battery"] is None
    assert d["budget_j"] is None and d["farthest"]["duration_s"] <= 4.0
    bands = read_tiff(range_geotiff(rng, rough))
    assert list(bands["descriptions"]) == [
        "duration_to_reach_s", "duration_out_and_back_s", "energy_to_reach_j", "energy_out_and_back_j",
        "movement_direction_deg", "reachable",
    ]  # fmt: skip
    within = rng.duration_to_reach <= 4.0
    np.testing.assert_array_equal(bands["bands"]["duration_to_reach_s"][within], rng.duration_to_reach[within])
    assert bands["units"][0] == "s" and bands["tags"]["HEXCOT_MAX_DURATION_S"] == "4.0"
    feature = range_features(rng, rough)["features"][0]["properties"]
    assert feature["objective"] == "time" and feature["max_duration_s"] == 4.0 and feature["budget_j"] is None
    assert [name for name, _, _ in range_bands(rng)] == list(bands["descriptions"])


def test_a_prepared_energy_graph_answers_a_time_range_too(rough):
    g = prepare(rough)
    assert g.objective == "energy"
    a = g.reach(Cell(24, 10), max_duration_s=12.0)
    b = reachable(rough, Cell(24, 10), objective="time", max_duration_s=12.0)
    np.testing.assert_array_equal(a.duration_to_reach, b.duration_to_reach)
    np.testing.assert_array_equal(a.reachable, b.reachable)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"objective": "time"}, r"'max_duration_s' must be a finite number > 0 \[s\]: None"),
        ({"objective": "time", "max_duration_s": -1.0}, r"'max_duration_s' must be .*: -1.0"),
        ({"objective": "time", "max_duration_s": math.nan}, r"'max_duration_s' must be .*: nan"),
        ({"objective": "time", "max_duration_s": True}, r"'max_duration_s' must be .*: True"),
        (
            {"objective": "time", "max_duration_s": 5.0, "battery": Battery(1e-5)},
            "takes 'max_duration_s', not 'battery'",
        ),
        ({"max_duration_s": 5.0, "battery": Battery(1e-5)}, "'max_duration_s' goes with objective 'time'"),
        ({}, "'battery' must be a planner.Battery"),
    ],
)
def test_range_budgets_are_checked(kwargs, match):
    t = Terrain(np.zeros((5, 5)), 0.05)
    with pytest.raises(BudgetError, match=match):
        reachable(t, Cell(2, 2), **kwargs)


def test_a_range_objective_other_than_energy_or_time_is_refused():
    with pytest.raises(
        PlannerError, match=r"a range's 'objective' must be one of \['energy', 'battery', 'time'\]: 'mix'"
    ):
        reachable(Terrain(np.zeros((5, 5)), 0.05), Cell(2, 2), Battery(1e-5), objective="mix")
