"""One result schema: the service's answer, the CLI's ``--json`` and the library's ``to_dict()`` agree field for
field, and the response models are the planner's records (a field added to one is in the other)."""

import dataclasses
import json

import pytest
from fastapi.testclient import TestClient
from pydantic import BaseModel

from hexcot.api import schemas
from hexcot.api.app import create_app
from hexcot.api.cli import main
from hexcot.api.settings import Settings
from hexcot.costmodel.util import jsonable
from hexcot.planner import Battery, load_terrain, plan_route, reachable
from hexcot.planner.mission import MAX_WAYPOINTS, MissionSummary, plan_mission
from hexcot.planner.reach import RangeSummary
from hexcot.planner.records import Record, json_keys, quantity
from hexcot.planner.route import RouteSummary

TERRAIN = "switchback_hill"
START, GOAL = (0.25, 3.0), (3.0, 3.0)
WAYPOINTS = [(3.0, 3.0), (5.0, 1.0), (4.5, 5.0), (0.5, 5.5)]  # the README's mission
CLI_FIELDS = ("robot", "robot_params", "surface", "regen", "terrain", "written")  # plan/range --json's own
CLI_MISSION_FIELDS = ("robot", "surface", "terrain", "written")


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("data")))) as c:
        yield c


@pytest.fixture(scope="module")
def hill():
    return load_terrain(TERRAIN)


def cli_json(capsys, argv):
    assert main([*argv, "--json"]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    return json.loads(out.out)


def pt(p):
    return {"x": p[0], "y": p[1]}


def without(d, keys):
    return {k: v for k, v in d.items() if k not in keys}


def same(got, want, where="answer"):
    """Equal JSON: the same keys at every level, floats to 1e-12 relative (one arithmetic; the service's cached
    graph and a fresh one may differ in the last bit)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), f"{where}: {sorted(set(got) ^ set(want))}"
        for k in want:
            same(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            same(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15), where
    else:
        assert got == want, where


def model_keys(value, model: type[BaseModel], where="answer"):
    """Every dict in ``value`` has exactly the keys of its model (nested models followed)."""
    assert set(value) == set(model.model_fields), f"{where}: {sorted(set(value) ^ set(model.model_fields))}"
    for name, info in model.model_fields.items():
        inner = _model_in(info.annotation)
        v = value[name]
        if inner is None or v is None:
            continue
        for i, item in enumerate(v if isinstance(v, list) else [v]):
            model_keys(item, inner, f"{where}.{name}[{i}]")


def _model_in(annotation):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def service_only(d: dict, model: type[BaseModel]) -> dict:
    """The service's answer without its own fields: what the planner's to_dict() gives."""
    return without(d, schemas.SERVICE_FIELDS[model.__name__])


def test_a_route_with_a_battery_agrees_everywhere(client, hill, capsys):
    lib = jsonable(plan_route(hill, START, GOAL, battery=Battery(0.0003)).to_dict())
    r = client.post(
        "/route", json={"terrain": TERRAIN, "start": pt(START), "goal": pt(GOAL), "battery": {"capacity_wh": 0.0003}}
    )
    assert r.status_code == 200, r.text
    api = r.json()
    cli = cli_json(capsys, ["plan", TERRAIN, "--start", "0.25,3.0", "--goal", "3.0,3.0", "--battery-wh", "0.0003"])
    model_keys(api, schemas.RouteOut)
    assert lib["battery"]["point_of_no_return"] is not None and lib["profile"]["row"]  # every part is there
    same(service_only(api, schemas.RouteOut), lib)
    same(without(cli, CLI_FIELDS), lib)
    assert lib["energy_j"] == pytest.approx(0.8732337097792628, rel=1e-12)  # the README's route


def test_an_out_and_back_range_agrees_everywhere(client, hill, capsys):
    lib = jsonable(reachable(hill, START, Battery(0.00004), round_trip=True).to_dict())
    body = {"terrain": TERRAIN, "start": pt(START), "battery": {"capacity_wh": 0.00004}, "round_trip": True}
    r = client.post("/range", json=body)
    assert r.status_code == 200, r.text
    api = r.json()
    cli = cli_json(capsys, ["range", TERRAIN, "--start", "0.25,3.0", "--battery-wh", "0.00004", "--return"])
    model_keys(api, schemas.RangeOut)
    assert lib["farthest"] is not None and lib["round_trip"] is True
    same(service_only(api, schemas.RangeOut), lib)
    same(without(cli, CLI_FIELDS), lib)
    assert lib["area_m2"] == pytest.approx(9.625, rel=1e-12)  # the README's range


def test_a_mission_agrees_everywhere(client, hill, capsys):
    battery = Battery(0.0002)
    lib = jsonable(plan_mission(hill, START, WAYPOINTS, return_to_start=True, battery=battery).to_dict(profile=True))
    body = {
        "terrain": TERRAIN,
        "start": pt(START),
        "waypoints": [pt(p) for p in WAYPOINTS],
        "return_to_start": True,
        "battery": {"capacity_wh": 0.0002},
        "profile": True,
    }
    r = client.post("/mission", json=body)
    assert r.status_code == 200, r.text
    api = r.json()
    wps = ";".join(f"{x},{y}" for x, y in WAYPOINTS)
    cli = cli_json(
        capsys, ["mission", TERRAIN, "--start", "0.25,3.0", "--waypoints", wps, "--return", "--battery-wh", "0.0002"]
    )
    model_keys(api, schemas.MissionOut)
    assert lib["dropped"] and lib["battery"] is not None and lib["legs"][0]["battery_left_j"] is not None
    assert all(leg["profile"]["row"] for leg in lib["legs"])  # the CLI's --json has the legs' profiles
    same(service_only(api, schemas.MissionOut), lib)
    same(without(cli, CLI_MISSION_FIELDS), lib)
    assert lib["order"] == [3, 2, 1] and lib["energy_j"] == pytest.approx(0.3349256611668144, rel=1e-12)


@pytest.mark.parametrize(
    "record, model",
    [(RouteSummary, schemas.RouteOut), (RangeSummary, schemas.RangeOut), (MissionSummary, schemas.MissionOut)],
)
def test_the_response_models_are_the_records_and_the_services_fields(record, model):
    service = schemas.SERVICE_FIELDS[model.__name__]
    assert set(model.model_fields) == {*json_keys(record), *service}
    assert not set(json_keys(record)) & set(service)


def test_a_field_added_to_a_record_is_a_field_of_its_model():
    @dataclasses.dataclass(frozen=True)
    class Part(Record):
        a_m: float = quantity("a length [m]")

    @dataclasses.dataclass(frozen=True)
    class Whole(Record):
        part: Part = quantity("a part", flatten=True)
        b_j: float = quantity("an energy [J]", finite=False)
        c: Part | None = quantity("another part", omit_none=True)

    model = schemas.record_model(Whole, "WholeOut")
    assert list(model.model_fields) == ["a_m", "b_j", "c"] == list(json_keys(Whole))
    assert model.model_fields["a_m"].description == "a length [m]"
    assert model.model_validate({"a_m": 1.0, "b_j": None}).c is None  # NaN-able: null allowed; omitted: optional
    assert Whole(Part(2.0), 3.0).to_dict() == {"a_m": 2.0, "b_j": 3.0}
    assert Whole(Part(2.0), 3.0, Part(1.0)).to_dict() == {"a_m": 2.0, "b_j": 3.0, "c": {"a_m": 1.0}}


def test_the_service_plans_fewer_waypoints_than_the_library():
    assert 1 <= schemas.SERVICE_MAX_WAYPOINTS <= MAX_WAYPOINTS
    limit = schemas.MissionRequest.model_fields["waypoints"].metadata
    assert any(getattr(m, "max_length", None) == schemas.SERVICE_MAX_WAYPOINTS for m in limit)
