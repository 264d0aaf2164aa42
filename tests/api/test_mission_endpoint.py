"""POST /mission: the library's mission, its GeoJSON, the waypoint cap and errors that name the waypoint."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

import hexcot.planner as planner
from hexcot.api.app import create_app
from hexcot.api.schemas import SERVICE_MAX_WAYPOINTS
from hexcot.api.settings import Settings
from hexcot.planner.mission import plan_mission

WAYPOINTS = [(60, 60), (100, 100), (20, 90), (10, 10)]  # the first is the summit of the switchback hill
BODY = {
    "terrain": "switchback_hill",
    "start": {"row": 60, "col": 5},
    "waypoints": [{"row": r, "col": c} for r, c in WAYPOINTS],
    "return_to_start": True,
}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("mission"), rate_queries="100000/s")
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture(scope="module")
def hill():
    terrain = planner.load_terrain(planner.sample_path("switchback_hill"))
    return terrain, planner.prepare(terrain)


def test_a_mission_equals_the_librarys(client, hill):
    terrain, graph = hill
    r = client.post("/mission", json=BODY)
    assert r.status_code == 200, r.text
    got = r.json()
    want = plan_mission(graph, planner.Cell(60, 5), [planner.Cell(*p) for p in WAYPOINTS], return_to_start=True)
    assert got["order"] == list(want.order) and got["order_method"] == "held-karp"
    assert got["energy_j"] == pytest.approx(want.energy_j, rel=1e-12)
    assert [leg["energy_j"] for leg in got["legs"]] == pytest.approx([leg.energy_j for leg in want.legs], rel=1e-12)
    assert got["legs"][0]["from_point"] == "start" and got["legs"][-1]["to_point"] == "start"
    feats = got["geojson"]["features"]
    assert [f["geometry"]["type"] for f in feats].count("LineString") == len(WAYPOINTS) + 1
    assert sorted(f["properties"]["visit"] for f in feats if f["properties"].get("kind") == "waypoint") == [1, 2, 3, 4]


def test_a_small_battery_drops_waypoints_and_reports_what_is_left(client, hill):
    r = client.post("/mission", json={**BODY, "battery": {"capacity_wh": 0.0002}})
    assert r.status_code == 200, r.text
    got = r.json()
    assert [d["index"] for d in got["dropped"]] == [0] and got["visited"] == 3
    assert got["energy_j"] <= got["battery"]["budget_j"]
    assert got["battery"]["left_j"] == pytest.approx(got["battery"]["budget_j"] - got["energy_j"], rel=1e-12)
    assert got["legs"][-1]["battery_left_j"] == pytest.approx(got["battery"]["left_j"], rel=1e-12)
    # priorities: a battery that covers the summit and back but not much more; worth more than the other three
    # together, the summit is the one kept
    terrain, graph = hill
    full = plan_mission(graph, planner.Cell(60, 5), [planner.Cell(*p) for p in WAYPOINTS], return_to_start=True)
    e = full.energy_matrix
    wh = (e[0, 1] + e[1, 0]) * 1.02 / 3600
    plain = client.post("/mission", json={**BODY, "battery": {"capacity_wh": wh}}).json()
    kept = client.post("/mission", json={**BODY, "battery": {"capacity_wh": wh}, "priorities": [10, 1, 1, 1]}).json()
    assert 0 not in plain["order"] and len(plain["order"]) >= 2
    assert kept["order"] == [0] and kept["energy_j"] <= kept["battery"]["budget_j"]


@pytest.mark.parametrize(
    "change, code, field",
    [
        ({"waypoints": [{"row": 60, "col": 60}, {"row": 60, "col": 60}]}, "invalid_input", "waypoints[1]"),
        ({"waypoints": [{"row": 60, "col": 60}, {"row": 600, "col": 6}]}, "out_of_terrain", "waypoints[1]"),
        ({"waypoints": [{"row": 60, "col": 5}]}, "invalid_input", "waypoints[0]"),
        ({"waypoints": [{"row": 1, "col": i} for i in range(SERVICE_MAX_WAYPOINTS + 1)]}, "invalid_input", "waypoints"),
        ({"waypoints": []}, "invalid_input", "waypoints"),
        ({"end": {"row": 10, "col": 10}}, "invalid_input", None),
        ({"priorities": [1, 2]}, "invalid_input", None),
        ({"terrain": "nope"}, "not_found", None),
    ],
)
def test_bad_missions_are_refused_naming_the_field(client, change, code, field):
    r = client.post("/mission", json={**BODY, **change})
    assert r.status_code in (404, 422), r.text
    err = r.json()["error"]
    assert err["code"] == code
    if field is not None:
        assert err["field"] == field


def test_an_impassable_waypoint_is_no_route_with_the_planners_reason(client):
    body = {"terrain": "rubble", "start": {"row": 0, "col": 0}, "waypoints": [{"row": 0, "col": 1}]}
    import numpy as np

    rubble = planner.load_terrain(planner.sample_path("rubble"))
    r, c = (int(v[0]) for v in np.nonzero(~rubble.passable))
    body["waypoints"].append({"row": r, "col": c})
    err = client.post("/mission", json=body).json()["error"]
    assert err["code"] == "no_route" and err["field"] == "waypoints[1]" and err["reason"] == "waypoint_impassable"


def test_a_waypoint_on_an_island_is_no_route_naming_it(client):
    import io

    import numpy as np

    h = np.zeros((20, 20), dtype=np.float32)
    h[8:13, 8:13] = np.nan
    h[10, 10] = 0.0
    buf = io.BytesIO()
    np.save(buf, h)
    up = client.post("/terrains", files={"file": ("island.npy", buf.getvalue())}, data={"cell_size": "0.05"})
    assert up.status_code == 201, up.text
    body = {"terrain": up.json()["id"], "start": {"row": 0, "col": 0},
            "waypoints": [{"row": 19, "col": 19}, {"row": 10, "col": 10}]}  # fmt: skip
    r = client.post("/mission", json=body)
    err = r.json()["error"]
    assert r.status_code == 422 and err["code"] == "no_route" and err["field"] == "waypoints[1]"
    assert err["reason"] == "waypoint_unreachable"


def test_a_mission_under_uncertainty_is_the_librarys_and_a_confidence_drops_waypoints(client, hill):
    from hexcot.costmodel.params import surface_preset
    from hexcot.planner.uncertainty import Uncertainty, uncertain_mission

    terrain, _ = hill
    body = {**BODY, "waypoints": BODY["waypoints"][1:], "surface": {"preset": "grass"}}
    nominal = client.post("/mission", json=body).json()
    wh = nominal["battery_j"] / 3600.0  # a battery that just covers the tour
    unc = {"samples": 12, "seed": 3, "mu_sd": 0.05, "capacity_rel_sd": 0.1}
    body = {**body, "battery": {"capacity_wh": wh}, "uncertainty": unc}
    r = client.post("/mission", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    wps = [planner.Cell(r, c) for r, c in WAYPOINTS[1:]]
    lib_unc = Uncertainty.of(samples=12, seed=3, surface=surface_preset("grass"), mu_sd=0.05, capacity_rel_sd=0.1)
    q = planner.Query.of(surface="grass")
    lib = uncertain_mission(terrain, planner.Cell(60, 5), wps, lib_unc, query=q, battery=planner.Battery(wh),
                            return_to_start=True)  # fmt: skip
    assert out["success_probability"] == lib.success_probability < 0.9 and not out["dropped"]
    assert out["energy_quantiles_j"]["p95"] == pytest.approx(lib.quantiles.p95, rel=1e-12)
    assert out["uncertainty"]["samples"] == 12 and out["uncertainty"]["mu"]["sd"] == 0.05
    sure = client.post("/mission", json={**body, "confidence": 0.9}).json()
    assert sure["success_probability"] >= 0.9 and sure["dropped"]
    assert all("at confidence 0.9" in d["reason"] for d in sure["dropped"])
    assert "success_probability" not in nominal or nominal["success_probability"] is None
    bad = client.post("/mission", json={**BODY, "confidence": 0.9})
    assert bad.status_code == 422 and "'confidence' needs 'uncertainty' and 'battery'" in bad.text
