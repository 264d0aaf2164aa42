"""POST /range and POST /route with 'uncertainty': the Monte Carlo answers agree with the library, N is bounded,
and bad spreads are 422s naming the field."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.schemas import SERVICE_MAX_SAMPLES
from hexcot.api.settings import Settings
from hexcot.costmodel.params import surface_preset
from hexcot.planner import Battery, Cell, Query, load_terrain
from hexcot.planner.uncertainty import Uncertainty, uncertain_range, uncertain_route

TERRAIN = "switchback_hill"
START, GOAL = {"x": 0.25, "y": 3.0}, {"x": 1.5, "y": 3.0}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("data")))) as c:
        yield c


def test_range_probabilities_match_the_library(client):
    unc = {"samples": 6, "seed": 2, "mu_sd": 0.1, "capacity_rel_sd": 0.05}
    body = {"terrain": TERRAIN, "start": START, "battery": {"capacity_wh": 0.00004}, "round_trip": True,
            "surface": {"preset": "grass"}, "uncertainty": unc}  # fmt: skip
    r = client.post("/range", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    hill = load_terrain(TERRAIN)
    q = Query.of(surface="grass")
    lib = uncertain_range(
        hill, (0.25, 3.0), Battery(0.00004),
        Uncertainty.of(samples=6, seed=2, surface=surface_preset("grass"), mu_sd=0.1, capacity_rel_sd=0.05),
        query=q, round_trip=True,
    )  # fmt: skip
    for level, c in out["probability_contours"].items():
        assert c["cells"] == int((lib.probability_return >= float(level)).sum())
    assert out["uncertainty"]["samples"] == 6
    assert out["standard_error"]["probability_max"] == pytest.approx(float(lib.standard_error().max()))
    assert out["reachable_cells"] == int(lib.nominal.reachable.sum())
    plain = client.post("/range", json={k: v for k, v in body.items() if k != "uncertainty"}).json()
    assert plain["probability_contours"] is None and plain["reachable_cells"] == out["reachable_cells"]


def test_route_quantiles_match_the_library(client):
    body = {"terrain": TERRAIN, "start": START, "goal": GOAL, "battery": {"capacity_wh": 0.0001}, "profile": False,
            "surface": {"preset": "grass"}, "uncertainty": {"samples": 5, "seed": 3, "mu_sd": 0.05}}  # fmt: skip
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    lib = uncertain_route(
        load_terrain(TERRAIN), (0.25, 3.0), (1.5, 3.0),
        Uncertainty.of(samples=5, seed=3, surface=surface_preset("grass"), mu_sd=0.05),
        query=Query.of(surface="grass"), battery=Battery(0.0001),
    )  # fmt: skip
    assert out["energy_quantiles_j"]["p50"] == pytest.approx(lib.quantiles.p50, rel=1e-12)
    assert out["success_probability"] == lib.success_probability


@pytest.mark.parametrize(
    ("unc", "field"),
    [
        ({"samples": SERVICE_MAX_SAMPLES + 1}, "samples"),
        ({"samples": 4, "mu_sd": -0.1}, "mu_sd"),
        ({"samples": 4, "capacity_rel_sd": 0.5}, "capacity_rel_sd"),
        ({"samples": 0}, "samples"),
    ],
)
def test_refusals_are_422_naming_the_field(client, unc, field):
    body = {"terrain": TERRAIN, "start": START, "battery": {"capacity_wh": 0.00004}, "surface": {"preset": "grass"},
            "uncertainty": unc}  # fmt: skip
    r = client.post("/range", json=body)
    assert r.status_code == 422, r.text
    assert field in r.text and "uncertainty" in r.text


def test_a_robust_route_is_the_librarys_and_needs_uncertainty(client):
    body = {"terrain": TERRAIN, "start": START, "goal": GOAL, "battery": {"capacity_wh": 0.0001}, "profile": False,
            "surface": {"preset": "grass"}, "uncertainty": {"samples": 5, "seed": 3, "mu_sd": 0.1},
            "robust": True}  # fmt: skip
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    lib = uncertain_route(
        load_terrain(TERRAIN), (0.25, 3.0), (1.5, 3.0),
        Uncertainty.of(samples=5, seed=3, surface=surface_preset("grass"), mu_sd=0.1),
        query=Query.of(surface="grass"), battery=Battery(0.0001), robust=True,
    )  # fmt: skip
    assert lib.robust is not None
    assert out["robust"]["source"] == lib.robust.source and out["robust"]["candidates"] == lib.robust.candidates
    assert out["robust"]["success_probability"] == lib.robust.success_probability
    assert out["energy_j"] == pytest.approx(lib.route.energy_j, rel=1e-12)  # the answer is the route to follow
    assert out["robust"]["success_probability"] >= out["robust"]["nominal_success_probability"]
    assert client.post("/route", json={**body, "robust": False}).json()["robust"] is None
    r = client.post("/route", json={k: v for k, v in body.items() if k != "uncertainty"})
    assert r.status_code == 422 and "'robust' needs 'uncertainty'" in r.text, r.text


def test_a_confident_point_of_no_return_is_the_librarys_and_needs_a_battery(client):
    body = {"terrain": TERRAIN, "start": START, "goal": GOAL, "battery": {"capacity_wh": 0.00002}, "profile": False,
            "surface": {"preset": "grass"}, "uncertainty": {"samples": 6, "seed": 2, "mu_sd": 0.1},
            "confidence": 0.8}  # fmt: skip
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    out = r.json()["no_return"]
    lib = uncertain_route(
        load_terrain(TERRAIN), (0.25, 3.0), (1.5, 3.0),
        Uncertainty.of(samples=6, seed=2, surface=surface_preset("grass"), mu_sd=0.1),
        query=Query.of(surface="grass"), battery=Battery(0.00002), confidence=0.8,
    )  # fmt: skip
    assert out["return_probability"] == list(lib.no_return.probability)
    assert (out["point_of_no_return"] or {}).get("index") == lib.no_return.index
    r = client.post("/route", json={k: v for k, v in body.items() if k != "battery"})
    assert r.status_code == 422 and "'confidence' needs 'uncertainty' and 'battery'" in r.text, r.text
    r = client.post("/route", json={**body, "confidence": 0})
    assert r.status_code == 422 and "confidence" in r.text, r.text


def test_range_with_legend_class_spreads_matches_the_library(client):
    # rubble's legend: 0 concrete-like (mu 0.6), 1 gravel (0.45), 2 sand (0.4); gravel and sand uncertain
    classes = {"1": {"mu": {"mean": 0.45, "sd": 0.08, "min": 0.3, "max": 0.6}}, "2": {"mu": {"uniform": [0.3, 0.5]}}}
    hill = load_terrain("rubble")
    start = {"row": 64, "col": 64}
    for vary in ("independently", "together"):
        unc = {"samples": 6, "seed": 4, "classes": classes, "classes_vary": vary}
        body = {"terrain": "rubble", "start": start, "battery": {"capacity_wh": 0.0002}, "uncertainty": unc}
        r = client.post("/range", json=body)
        assert r.status_code == 200, r.text
        out = r.json()
        lib = uncertain_range(hill, Cell(64, 64),
                              Battery(0.0002), Uncertainty(samples=6, seed=4, classes=classes,
                                                           together=vary == "together"), query=Query.of())  # fmt: skip
        p = lib.probability_reach
        assert 0 < ((p > 0) & (p < 1)).sum()  # the spreads move the edge of the range
        for level, c in out["probability_contours"].items():
            assert c["cells"] == int((p >= float(level)).sum())
        assert out["uncertainty"]["classes_vary"] == vary
        assert out["uncertainty"]["classes"]["2"]["mu"] == {"uniform": [0.3, 0.5]}


@pytest.mark.parametrize(
    "unc, field, text",
    [
        ({"classes": {"1": {"mu": {"mean": 0.45, "sd": -0.1}}}}, "uncertainty.classes", "'classes[1].mu.sd' must be"),
        ({"classes": {"7": {"mu": [0.4, 0.5]}}}, "uncertainty.classes", "the terrain's legend has no class 7"),
        ({"classes": {"1": {"mu": {"uniform": [0.05, 0.5]}}}}, "uncertainty.classes", "within the COT table's mu axis"),
        ({"classes_vary": "together"}, "uncertainty.classes_vary", "needs class spreads"),
    ],
)
def test_bad_class_spreads_are_422s_naming_the_field(client, unc, field, text):
    body = {"terrain": "rubble", "start": {"row": 64, "col": 64}, "battery": {"capacity_wh": 0.0002},
            "uncertainty": {"samples": 2, **unc}}  # fmt: skip
    r = client.post("/range", json=body)
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["field"] == field and text in err["message"], err


def test_a_spread_on_a_terrains_own_surfaces_shifts_them_all_as_the_library_does(client):
    body = {"terrain": "rubble", "start": {"row": 64, "col": 64}, "battery": {"capacity_wh": 0.0002},
            "uncertainty": {"samples": 6, "seed": 5, "mu_sd": 0.05, "ks_rel_sd": 0.2}}  # fmt: skip
    r = client.post("/range", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["uncertainty"]["layers"] == {"mu_sd": 0.05, "ks_rel_sd": 0.2}
    lib = uncertain_range(load_terrain("rubble"), Cell(64, 64), Battery(0.0002),
                          Uncertainty.of(samples=6, seed=5, mu_sd=0.05, ks_rel_sd=0.2), query=Query.of())  # fmt: skip
    p = lib.probability_reach
    assert ((p > 0) & (p < 1)).sum() > 0
    for level, c in out["probability_contours"].items():
        assert c["cells"] == int((p >= float(level)).sum())
    r = client.post("/range", json={**body, "uncertainty": {"samples": 2, "ks_rel_sd": 0.5}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "uncertainty.ks_rel_sd"
