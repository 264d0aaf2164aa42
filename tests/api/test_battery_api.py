"""The battery's side in the service: robots carry an electrical model (POST /robots, GET /robots/{id}), requests
take "objective": "battery" and "idle_power_w", and every answer reports battery_j and energy_split, equal to the
planner's."""

from __future__ import annotations

import typing
import warnings

import pytest

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.schemas import ProvenanceKey
from hexcot.api.settings import Settings
from hexcot.costmodel import ElectricalModel
from hexcot.costmodel.electrical import PROVENANCE_KEYS
from hexcot.planner import Battery, Cell, load_terrain, plan_mission, plan_route, reachable

TERRAIN = "switchback_hill"
START, GOAL = {"row": 60, "col": 5}, {"row": 60, "col": 110}
FIELD = {"idle_power_w": 0.2, "efficiency": 0.5, "provenance": {"idle_power_w": "bench test, 2026"}}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("data"))))
    r = c.post("/robots", json={"name": "field-30g", "params": {}, "electrical": FIELD})
    assert r.status_code == 200, r.text  # the paper's mechanics: the shipped table, ready at once
    return c


@pytest.fixture(scope="module")
def hill():
    return load_terrain(TERRAIN)


def test_a_robot_carries_its_electrical_model_with_provenance(client):
    got = client.get("/robots/field-30g").json()
    assert got["electrical"] == FIELD
    assert "electrical" not in client.get("/robots/paper-30g").json()  # none: left out, as other nulls here
    dc = client.get("/robots/paper-30g-dc").json()["electrical"]
    assert set(dc["motor"]) == {"resistance_ohm", "torque_constant_nm_per_a", "gear_ratio", "gearbox_efficiency",
                                "shared_by"} and "motor.resistance_ohm" in dc["provenance"]  # fmt: skip


def test_a_bad_electrical_value_is_refused_by_its_full_name(client):
    r = client.post("/robots", json={"name": "bad", "params": {}, "electrical": {"idle_power_w": 0.1, "motor": {
        "resistance_ohm": 1.0, "torque_constant_nm_per_a": 1e-3}, "efficiency": 0.5}})  # fmt: skip
    assert r.status_code == 422 and "not both" in r.json()["error"]["message"]
    r = client.post("/robots", json={"name": "bad", "params": {}, "electrical": {"idle_power_w": -1}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "electrical.idle_power_w"


def test_the_schema_names_the_provenance_keys_the_model_accepts():
    assert set(typing.get_args(ProvenanceKey)) == set(PROVENANCE_KEYS)


def test_route_range_and_mission_report_what_the_battery_pays_as_the_planner_does(client, hill):
    model = ElectricalModel.from_dict(FIELD)
    body = {"terrain": TERRAIN, "start": START, "goal": GOAL, "robot": "field-30g", "objective": "battery",
            "battery": {"capacity_wh": 0.01}, "profile": False}  # fmt: skip
    r = client.post("/route", json=body).json()
    want = plan_route(hill, Cell(60, 5), Cell(60, 110), objective="battery", electrical=model, battery=Battery(0.01))
    assert r["battery_j"] == want.battery_j and r["energy_split"] == want.energy_split.to_dict()
    assert r["battery"]["used_j"] == want.battery_j and "battery_j is what the battery pays" in r["note"]
    split = r["energy_split"]
    assert split["legs_j"] + split["motor_losses_j"] + split["electronics_j"] == pytest.approx(r["battery_j"])
    rng = client.post(
        "/range", json={"terrain": TERRAIN, "start": START, "robot": "field-30g", "battery": {"capacity_wh": 5e-4}}
    ).json()
    want_r = reachable(hill, Cell(60, 5), Battery(5e-4), electrical=model)
    assert rng["objective"] == "battery" and rng["flat_range_m"] == want_r.flat_range_m
    assert rng["farthest"]["battery_j"] == want_r.farthest.battery_j
    wps = [{"row": 20, "col": 40}, {"row": 100, "col": 80}]
    mis = client.post(
        "/mission",
        json={"terrain": TERRAIN, "start": START, "waypoints": wps, "robot": "field-30g", "objective": "battery",
              "battery": {"capacity_wh": 0.01}},
    ).json()  # fmt: skip
    want_m = plan_mission(hill, Cell(60, 5), [Cell(20, 40), Cell(100, 80)], objective="battery", electrical=model,
                          battery=Battery(0.01))  # fmt: skip
    assert mis["battery_j"] == want_m.battery_j and mis["battery"]["left_j"] == want_m.battery_left_j()[-1]


def test_idle_power_w_with_a_battery_efficiency_is_that_drivetrain_and_those_electronics(client, hill):
    body = {"terrain": TERRAIN, "start": START, "goal": GOAL, "objective": "battery", "idle_power_w": 0.2,
            "battery": {"capacity_wh": 0.01, "efficiency": 0.5}, "profile": False}  # fmt: skip
    r = client.post("/route", json=body).json()
    want = plan_route(hill, Cell(60, 5), Cell(60, 110), objective="battery", electrical=ElectricalModel(0.2, 0.5))
    assert r["battery_j"] == want.battery_j
    # a robot whose model has its own drivetrain keeps it; a battery efficiency beside it is refused by name
    body.update(robot="field-30g")
    r = client.post("/route", json=body)
    assert r.status_code == 422 and r.json()["error"]["field"] == "battery"
    assert "'efficiency' must be 1" in r.json()["error"]["message"]
