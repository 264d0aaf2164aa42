"""Robots as data in the service: ``POST /robots`` stores a robot and builds its COT table in the background (202,
then queued / building / ready), routes, ranges and COT queries name it, and their answers equal the planner's
with a table built by ``build_table`` for that robot, to the last bit. The second time nothing is rebuilt; tables
are kept in memory within their budget; a table not ready is a 409 with its state; a full queue is a 429; bad
parameters are 422 naming the field; robots and their tables survive a restart, ``kill -9`` during a build leaves
no table and the restart builds it again; a corrupt table is a 409 with its rebuild, never a 500.

Every app here builds on a tiny grid (108 points, about a second); the kill -9 test on one twice that size.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import signal
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest
from live_server import LiveServer

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.errors import SettingsError
from hexcot.api.robots import table_nbytes
from hexcot.api.settings import Settings
from hexcot.costmodel.catalog import grid_dict, grid_from_dict
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import ROBOT_PRESETS, RobotParams
from hexcot.costmodel.table import CotTable, build_table
from hexcot.costmodel.util import jsonable
from hexcot.planner import Battery, Cell, load_terrain, plan_route, reachable

GRID = grid_from_dict(
    {
        "incline_rad": [0, 0.1, 0.2, 0.3],
        "course_rad": [0, math.pi / 2, math.pi],
        "mu": [0.3, 0.5, 0.8],
        "k_s_n_per_m": [50, 100, 1000],
    }
)
SCOUT = {"mass": 0.045, "freq": 12.0}
SLOW = {"mass": 0.035, "freq": 8.0, "leg_length": 0.025}
TIMEOUT_S = 120.0
LEAKS = ("Traceback", "/tmp", "/work/", "site-packages", 'File "')


def _client(app) -> TestClient:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, raise_server_exceptions=False)


def make_app(data_dir: Path, *, executor=None, **settings):
    return create_app(Settings(data_dir=data_dir, robot_grid=GRID, **settings), executor=executor)


def assert_error(r, status: int, code: str, field: str | None = None, reason: str | None = None) -> dict:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"}, body
    err = body["error"]
    assert err["code"] == code, err
    assert isinstance(err["message"], str) and err["message"]
    for leak in LEAKS:
        assert leak not in r.text, (leak, r.text)
    if field is not None:
        assert err.get("field") == field, err
        assert field.split(".")[-1] in err["message"], err  # the message names the field
    if reason is not None:
        assert err.get("reason") == reason, err
    return err


def wait_settled(client, name: str, timeout: float = TIMEOUT_S) -> dict:
    """Poll GET /robots/{name} until its table is no longer queued or building; its table state."""
    deadline = time.monotonic() + timeout
    while True:
        r = client.get(f"/robots/{name}")
        assert r.status_code == 200, r.text
        table = r.json()["table"]
        if table["state"] not in ("queued", "building"):
            return table
        assert time.monotonic() < deadline, f"{name}: still {table} after {timeout} s"
        time.sleep(0.1)


def add_and_build(client, name: str, params: dict) -> dict:
    r = client.post("/robots", json={"name": name, "params": params, "description": f"test robot {name}"})
    assert r.status_code == 202, r.text
    body = r.json()
    assert body == {"id": name, "state": body["state"], "status_url": f"/robots/{name}"}
    assert body["state"] in ("queued", "building") and r.headers["location"] == f"/robots/{name}"
    assert wait_settled(client, name) == {"state": "ready"}
    return body


def gentle_hill() -> np.ndarray:
    """40 x 40 cells of 5 cm: a bump 10 cm high, no slope over 0.16 rad (within the tiny grid's 0.3 rad)."""
    y, x = np.mgrid[0:40, 0:40] * 0.05
    return 0.1 * np.exp(-((x - 1.0) ** 2 + (y - 1.0) ** 2) / (2 * 0.4**2))


def upload_hill(client) -> str:
    buf = io.BytesIO()
    np.save(buf, gentle_hill())
    r = client.post("/terrains", files={"file": ("hill.npy", buf.getvalue())}, data={"cell_size": "0.05"})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def table_files(data_dir: Path) -> set[str]:
    d = data_dir / "tables"
    return {p.name for p in d.iterdir() if p.name != ".build.lock"} if d.is_dir() else set()


class GatedExecutor(ThreadPoolExecutor):
    """A build executor whose chunks wait for ``gate`` (so a test can look at a build in flight), and then run,
    or fail as a lost cluster would (``fail``)."""

    def __init__(self, gate: threading.Event, *, fail: bool = False):
        super().__init__(max_workers=2)
        self.gate = gate
        self.fail = fail
        self.chunks = 0

    def submit(self, fn, /, *args, **kwargs):
        return super().submit(self._gated, fn, *args, **kwargs)

    def _gated(self, fn, *args, **kwargs):
        self.chunks += 1
        if not self.gate.wait(TIMEOUT_S):
            raise TimeoutError("the test never opened the gate")
        if self.fail:
            raise RuntimeError("the cluster at /srv/secret/scheduler went away")
        return fn(*args, **kwargs)


# --------------------------------------------------------------------------------------------------------------
# One service with two robots built through the API


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(app, client, data dir, terrain id): scout-45g and slow-8hz added and built through the API."""
    data_dir = tmp_path_factory.mktemp("robots-built")
    app = make_app(data_dir)
    client = _client(app)
    terrain_id = upload_hill(client)
    for name, params in (("scout-45g", SCOUT), ("slow-8hz", SLOW)):
        add_and_build(client, name, params)
    yield app, client, data_dir, terrain_id
    app.state.robots.close()


@pytest.fixture(scope="module")
def direct():
    """The tables of the two robots built directly by build_table, as a script would."""
    return {name: build_table(RobotParams(**p), GRID) for name, p in (("scout-45g", SCOUT), ("slow-8hz", SLOW))}


ROUTE = {"start": {"row": 35, "col": 3}, "goal": {"row": 4, "col": 36}}


def test_a_custom_robot_routes_and_ranges_exactly_as_the_planner_with_its_own_table(built, direct):
    app, client, data_dir, tid = built
    terrain = load_terrain(data_dir / "terrains" / f"{tid}.npz")
    for name, params in (("scout-45g", SCOUT), ("slow-8hz", SLOW)):
        robot, table = RobotParams(**params), direct[name]
        # the stored table is the direct build's, array for array
        stored = CotTable.load(
            data_dir / "tables" / f"{app.state.robots.catalog.key(app.state.robots.robot(name))}.npz"
        )
        assert stored.metadata["checksum"] == table.metadata["checksum"] and stored.robot == robot

        r = client.post("/route", json={"terrain": tid, **ROUTE, "robot": name, "battery": {"capacity_wh": 1e-4}})
        assert r.status_code == 200, r.text
        out = r.json()
        want = plan_route(terrain, Cell(35, 3), Cell(4, 36), robot=robot, table=table, battery=Battery(1e-4))
        assert out["robot"] == name
        expected = jsonable(want.to_dict())
        for key, value in expected.items():  # every total, the battery and the profile: the same floats
            assert out[key] == value, (name, key)
        assert out["energy_j"] == want.energy_j and out["battery"]["used_j"] == want.battery.used_j

        for round_trip in (False, True):
            body = {"terrain": tid, "start": {"row": 20, "col": 20}, "robot": name, "round_trip": round_trip}
            r = client.post("/range", json={**body, "battery": {"capacity_wh": 2e-5}})
            assert r.status_code == 200, r.text
            out = r.json()
            rng = reachable(terrain, Cell(20, 20), Battery(2e-5), round_trip=round_trip, robot=robot, table=table)
            assert out["robot"] == name and out["area_m2"] == rng.area_m2 > 0
            for key, value in jsonable(rng.to_dict()).items():
                assert out[key] == value, (name, round_trip, key)
            assert out["reachable_cells"] == int(rng.reachable.sum())

        cot = client.get("/cot", params={"slope": 0.15, "mu": 0.5, "ks": 100, "robot": name}).json()
        assert cot["robot"] == name and cot["cot"] == table.cot(0.15, 0.5, 100.0)
        curve = client.get("/cot/curve", params={"mu": 0.5, "ks": 100, "robot": name}).json()
        assert curve["cot"] == json.loads(json.dumps(table.curve(0.5, 100.0)["cot"]))

    # the robots differ from each other and from the default robot on the same query
    energies = {
        name: client.post("/route", json={"terrain": tid, **ROUTE, **({"robot": name} if name else {})}).json()[
            "energy_j"
        ]
        for name in (None, "paper-30g", "scout-45g", "slow-8hz")
    }
    assert energies[None] == energies["paper-30g"]
    assert len({energies["paper-30g"], energies["scout-45g"], energies["slow-8hz"]}) == 3


def test_two_robots_never_share_a_prepared_graph(built):
    _, client, _, tid = built
    before = client.get("/health").json()["graph_cache"]
    body = {"terrain": tid, **ROUTE, "connectivity": 8, "profile": False}
    a = client.post("/route", json={**body, "robot": "scout-45g"}).json()
    b = client.post("/route", json={**body, "robot": "slow-8hz"}).json()
    again = client.post("/route", json={**body, "robot": "scout-45g"}).json()
    after = client.get("/health").json()["graph_cache"]
    assert after["misses"] - before["misses"] == 2 and after["hits"] - before["hits"] == 1
    assert a["energy_j"] != b["energy_j"] and again["energy_j"] == a["energy_j"]


def test_the_second_time_nothing_is_rebuilt_and_the_table_comes_from_memory(built):
    app, client, data_dir, tid = built
    registry = app.state.robots
    path = registry.catalog.table_path(registry.robot("scout-45g"))
    st = path.stat()
    files = table_files(data_dir)
    builds = registry.builds
    assert builds == 2  # the two of the fixture, one each

    r = client.post("/robots", json={"name": "scout-45g", "params": SCOUT})
    assert r.status_code == 200, r.text  # the same robot again: ready, nothing queued
    assert r.json()["table"] == {"state": "ready"} and r.json()["params"] == RobotParams(**SCOUT).to_dict()
    time.sleep(0.3)  # had a build been queued, the worker would have started it by now
    assert registry.builds == builds and registry.stats()["queued"] == 0 and registry.stats()["building"] == 0
    assert (path.stat().st_ino, path.stat().st_mtime_ns) == (st.st_ino, st.st_mtime_ns)
    assert table_files(data_dir) == files

    cache = client.get("/health").json()["table_cache"]
    for _ in range(2):
        assert client.post("/route", json={"terrain": tid, **ROUTE, "robot": "scout-45g"}).status_code == 200
    now = client.get("/health").json()["table_cache"]
    assert now["hits"] == cache["hits"] + 2 and now["loads"] == cache["loads"]  # from memory, not from disk
    assert now["size"] == 2 and now["bytes"] <= now["budget_bytes"]  # both robots' tables held at once

    # another name for the same parameters shares the table: stored, ready at once
    r = client.post("/robots", json={"name": "scout-twin", "params": SCOUT})
    assert r.status_code == 200 and r.json()["table"] == {"state": "ready"}
    assert registry.builds == builds and table_files(data_dir) == files


def test_robots_and_their_tables_survive_a_restart(built):
    _, client, data_dir, tid = built
    first = client.post("/route", json={"terrain": tid, **ROUTE, "robot": "slow-8hz"}).json()
    restarted = make_app(data_dir)
    try:
        c = _client(restarted)
        robot = c.get("/robots/slow-8hz").json()
        assert robot["table"] == {"state": "ready"} and robot["params"] == RobotParams(**SLOW).to_dict()
        assert robot["description"] == "test robot slow-8hz" and robot["preset"] is False
        assert restarted.state.robots.stats()["queued"] == 0  # nothing to resume
        again = c.post("/route", json={"terrain": tid, **ROUTE, "robot": "slow-8hz"}).json()
        assert again["energy_j"] == first["energy_j"]
        assert restarted.state.robots.builds == 0 and restarted.state.robots.loads == 1
    finally:
        restarted.state.robots.close()


def test_the_listing_shows_each_robot_its_key_parameters_and_its_table(built):
    _, client, _, _ = built
    listing = client.get("/robots").json()
    names = [r["id"] for r in listing["data"]]
    assert names[: len(ROBOT_PRESETS)] == list(ROBOT_PRESETS) and listing["count"] == len(names)
    assert {"scout-45g", "slow-8hz"} <= set(names)
    scout = next(r for r in listing["data"] if r["id"] == "scout-45g")
    params = RobotParams(**SCOUT)
    assert scout["key_parameters"] == {
        "mass_kg": 0.045,
        "leg_length_m": params.leg_length,
        "freq_hz": 12.0,
        "nominal_speed_mps": params.nominal_speed,
    }
    assert scout["table"] == {"state": "ready"} and scout["default"] is False and scout["name"] == "scout-45g"
    assert client.get("/robots/scout-45g").json() == scout
    for path in ("/robots/nope", "/robots/..secret", "/robots/NOPE", "/robots/" + "a" * 300):
        assert_error(client.get(path), 404, "not_found", "robot")
    health = client.get("/health").json()
    assert health["limits"]["max_build_queue"] == 4 and health["limits"]["table_cache_bytes"] == 256 * 1024**2


@pytest.mark.parametrize(
    "request_",
    [
        ("POST", "/route", {"start": {"row": 1, "col": 1}, "goal": {"row": 2, "col": 2}}),
        ("POST", "/range", {"start": {"row": 1, "col": 1}, "battery": {"capacity_wh": 1e-5}}),
    ],
)
def test_an_unknown_robot_is_404_naming_it(built, request_):
    _, client, _, tid = built
    _, path, body = request_
    for robot in ("hexapod-9000", "../../etc/passwd", ""):
        assert_error(client.post(path, json={"terrain": tid, **body, "robot": robot}), 404, "not_found", "robot")
    assert_error(client.get("/cot", params={"slope": 0, "mu": 0.5, "ks": 100, "robot": "nope"}), 404, "not_found")


def test_a_custom_robots_table_range_is_its_own(built):
    _, client, _, tid = built
    err = assert_error(
        client.get("/cot", params={"slope": 0, "mu": 1.0, "ks": 100, "robot": "scout-45g"}), 422, "invalid_input", "mu"
    )
    assert "[0.3, 0.8]" in err["message"]
    assert client.get("/cot", params={"slope": 0, "mu": 1.0, "ks": 100}).status_code == 200  # the default's is wider


def test_the_table_cache_stays_within_its_budget_and_reloads_on_demand(built):
    app, _, data_dir, tid = built
    one = table_nbytes(app.state.robots.table_for("scout-45g").table)  # both robots' tables are the same size
    small = make_app(data_dir, table_cache_bytes=one + one // 2)  # room for one
    try:
        c = _client(small)
        seen = {}
        for name in ("scout-45g", "slow-8hz", "scout-45g", "slow-8hz"):
            r = c.post("/route", json={"terrain": tid, **ROUTE, "robot": name, "profile": False})
            assert r.status_code == 200, r.text
            assert seen.setdefault(name, r.json()["energy_j"]) == r.json()["energy_j"]
        stats = c.get("/health").json()["table_cache"]
        assert stats["size"] == 1 and stats["bytes"] <= stats["budget_bytes"]
        assert stats["loads"] == 4 and stats["evictions"] == 3 and stats["builds"] == 0
    finally:
        small.state.robots.close()


# --------------------------------------------------------------------------------------------------------------
# Refused robots


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    d = tmp_path_factory.mktemp("robots-plain")
    app = make_app(d)
    yield _client(app), d
    app.state.robots.close()


BAD_PARAMS = [
    ({"mass": -0.03}, "params.mass"),
    ({"mass": 0}, "params.mass"),
    ({"k_l": 0}, "params.k_l"),
    ({"k_r": -1}, "params.k_r"),
    ({"alpha_0": -1.0, "alpha_step": 3.0}, "params.alpha_0"),  # the legs would cross the body
    ({"alpha_0": -2.0}, "params.alpha_0"),
    ({"alpha_step": 0}, "params.alpha_step"),
    ({"mass": 50}, "params.mass"),  # grams for kilograms
    ({"mass": 5e-324}, "params.mass"),  # a ZeroDivisionError in the simulator, HTTP 500, before ROBOT_LIMITS' minima
    ({"hip_spacing": 1e-300}, "params.hip_spacing"),
    ({"leg_length": 20}, "params.leg_length"),  # mm for m
    ({"k_l": 1e12}, "params.k_l"),
    ({"freq": 1000}, "params.freq"),
    ({"hip_spacing": 0.3, "body_length": 0.5}, "params.hip_spacing"),
    ({"com_height": -0.01}, "params.com_height"),
    ({"inertia": 0}, "params.inertia"),
    ({"speed": 1.0}, "params.speed"),  # unknown field
    ({"mass": "0.03"}, "params.mass"),
    ({"mass": True}, "params.mass"),
    ({"mass": None}, "params.mass"),
    ({"freq": [10]}, "params.freq"),
]


@pytest.mark.parametrize("params, field", BAD_PARAMS)
def test_bad_parameters_are_422_naming_the_field_and_store_nothing(plain, params, field):
    client, d = plain
    err = assert_error(
        client.post("/robots", json={"name": "bad-robot", "params": params}), 422, "invalid_input", field
    )
    assert err["message"].startswith(f"'{field}'"), err  # the field, then its rule (and the value, for a number)
    assert not (d / "robots").is_dir() or not list((d / "robots").glob("bad-robot*"))
    assert_error(client.get("/robots/bad-robot"), 404, "not_found", "robot")


@pytest.mark.parametrize(
    "params, message",
    [
        ({"mass": 5e-324}, "'mass' must be finite and >= 0.001 and <= 5 [kg]: 5e-324"),
        ({"mass": 50}, "'mass' must be finite and >= 0.001 and <= 5 [kg]: 50"),
        ({"k_r": 0}, "'k_r' must be finite and >= 1e-06 and <= 1000 [N m/rad]: 0"),
        ({"freq": "10"}, "'freq' must be a number [Hz]: '10'"),
    ],
)
def test_a_refused_parameter_reads_as_the_costmodels_message(plain, params, message):
    from hexcot.costmodel.params import RobotParams

    client, _ = plain
    err = assert_error(client.post("/robots", json={"name": "bad-robot", "params": params}), 422, "invalid_input")
    with pytest.raises(ParameterError) as exc:  # what the CLI prints, from RobotParams itself
        RobotParams.from_dict(params)
    assert str(exc.value) == message
    assert err["message"] == "'params." + message[1:]  # the same words, the field named by its JSON path


@pytest.mark.parametrize(
    "body, field",
    [
        ({"name": "../x", "params": {}}, "name"),
        ({"name": "", "params": {}}, "name"),
        ({"name": "a" * 200, "params": {}}, "name"),
        ({"name": "Scout", "params": {}}, "name"),
        ({"name": "scout\n", "params": {}}, "name"),
        ({"name": "x y", "params": {}}, "name"),
        ({"name": 7, "params": {}}, "name"),
        ({"params": {}}, "name"),
        ({"name": "ok"}, "params"),
        ({"name": "ok", "params": [1, 2]}, "params"),
        ({"name": "ok", "params": {}, "description": "evil\u202etxt"}, "description"),
        ({"name": "ok", "params": {}, "description": "x" * 501}, "description"),
        ({"name": "ok", "params": {}, "colour": "red"}, "colour"),
    ],
)
def test_bad_robot_bodies_are_422_naming_the_field(plain, body, field):
    client, d = plain
    assert_error(client.post("/robots", json=body), 422, "invalid_input", field)
    assert not (d / "robots").is_dir() or not [p for p in (d / "robots").iterdir() if not p.name.startswith(".")]


def test_a_robot_that_cannot_walk_is_refused_before_it_is_stored(plain):
    client, d = plain
    r = client.post("/robots", json={"name": "stuck", "params": {"mass": 4.0, "k_l": 1.0, "k_r": 1e-5}})
    err = assert_error(r, 422, "invalid_input", "params", "cannot_walk")
    assert "cannot walk on level ground" in err["message"]
    assert_error(client.get("/robots/stuck"), 404, "not_found")
    assert not (d / "robots" / "stuck.json").exists()


def test_a_taken_name_is_409(plain):
    client, _ = plain
    r = client.post("/robots", json={"name": "paper-30g", "params": {"mass": 0.031}})
    assert "preset" in assert_error(r, 409, "name_taken", "name")["message"]
    r = client.post("/robots", json={"name": "paper-30g", "params": {}})  # the preset itself: ready, nothing to do
    assert r.status_code == 200 and r.json()["preset"] is True and r.json()["table"] == {"state": "ready"}
    r = client.post("/robots", json={"name": "twin-paper", "params": {}})  # the paper's robot under another name
    assert r.status_code == 200 and r.json()["table"] == {"state": "ready"} and r.json()["preset"] is False
    assert_error(client.post("/robots", json={"name": "twin-paper", "params": {"freq": 11}}), 409, "name_taken")


# --------------------------------------------------------------------------------------------------------------
# Builds in flight: 409 while not ready, the queue limit, failures


def test_409_while_queued_or_building_and_429_when_the_queue_is_full(tmp_path):
    gate = threading.Event()
    executor = GatedExecutor(gate)
    app = make_app(tmp_path, executor=executor, max_build_queue=1)
    client = _client(app)
    try:
        tid = upload_hill(client)
        assert client.post("/robots", json={"name": "first", "params": SCOUT}).status_code == 202
        deadline = time.monotonic() + 30
        while client.get("/robots/first").json()["table"]["state"] != "building":
            assert time.monotonic() < deadline
            time.sleep(0.02)
        assert client.get("/robots/first").json()["table"] == {
            "state": "building",
            "progress": {"done": 0, "total": GRID.size},
        }
        r = client.post("/robots", json={"name": "second", "params": SLOW})
        assert r.status_code == 202 and r.json()["state"] == "queued"
        assert client.get("/robots/second").json()["table"] == {"state": "queued", "queue_position": 1}

        r = client.post("/robots", json={"name": "third", "params": {"mass": 0.04}})
        err = assert_error(r, 429, "queue_full")
        assert "max_build_queue" in err["message"] and int(r.headers["retry-after"]) >= 1
        assert_error(client.get("/robots/third"), 404, "not_found")  # a refused robot is not stored
        assert not (tmp_path / "robots" / "third.json").exists()
        # the same robot again is not a new build: it is answered with its state, never 429
        assert client.post("/robots", json={"name": "second", "params": SLOW}).json()["state"] == "queued"

        route = {"terrain": tid, **ROUTE}
        err = assert_error(client.post("/route", json={**route, "robot": "first"}), 409, "robot_not_ready", "robot")
        assert err["reason"] == "building" and "GET /robots/first" in err["message"]
        err = assert_error(client.post("/route", json={**route, "robot": "second"}), 409, "robot_not_ready", "robot")
        assert err["reason"] == "queued"
        body = {"terrain": tid, "start": ROUTE["start"], "robot": "second", "battery": {"capacity_wh": 1e-5}}
        assert_error(client.post("/range", json=body), 409, "robot_not_ready", "robot", "queued")
        r = client.get("/cot", params={"slope": 0, "mu": 0.5, "ks": 100, "robot": "first"})
        assert_error(r, 409, "robot_not_ready", "robot", "building")
        assert client.post("/route", json=route).status_code == 200  # the default robot is not held up

        gate.set()
        assert wait_settled(client, "first") == {"state": "ready"}
        assert wait_settled(client, "second") == {"state": "ready"}
        assert client.post("/route", json={**route, "robot": "second"}).status_code == 200
        assert app.state.robots.builds == 2 and executor.chunks > 0  # the builds ran on the executor given
    finally:
        gate.set()
        app.state.robots.close()
        executor.shutdown()


def test_two_workers_of_one_data_dir_build_a_table_once(tmp_path):
    gate = threading.Event()
    executor = GatedExecutor(gate)
    first, second = make_app(tmp_path, executor=executor), make_app(tmp_path)
    a, b = _client(first), _client(second)
    try:
        assert a.post("/robots", json={"name": "shared", "params": SCOUT}).status_code == 202
        deadline = time.monotonic() + 30
        while a.get("/robots/shared").json()["table"]["state"] != "building":
            assert time.monotonic() < deadline
            time.sleep(0.02)
        # the other worker sees the robot (files are shared) but not the build (memory is not); asked to build it,
        # it waits for the first one's lock instead of building alongside
        assert b.get("/robots/shared").json()["table"] == {"state": "missing"}
        assert b.post("/robots", json={"name": "shared", "params": SCOUT}).status_code == 202
        time.sleep(0.5)
        assert b.get("/robots/shared").json()["table"] == {"state": "queued"}  # next, no place: it waits
        err = assert_error(
            b.post("/route", json={"terrain": "switchback_hill", **ROUTE, "robot": "shared"}),
            409,
            "robot_not_ready",
            "robot",
            "queued",
        )
        assert "another worker" in err["message"]
        gate.set()
        assert wait_settled(a, "shared") == {"state": "ready"}
        assert wait_settled(b, "shared") == {"state": "ready"}
        assert first.state.robots.builds == 1 and second.state.robots.builds == 0  # found it built, skipped
    finally:
        gate.set()
        first.state.robots.close()
        second.state.robots.close()
        executor.shutdown()


def test_a_failed_build_says_why_survives_a_restart_and_is_retried_when_posted_again(tmp_path):
    gate = threading.Event()
    gate.set()
    broken = GatedExecutor(gate, fail=True)
    app = make_app(tmp_path, executor=broken)
    client = _client(app)
    try:
        assert client.post("/robots", json={"name": "unlucky", "params": SCOUT}).status_code == 202
        table = wait_settled(client, "unlucky")
        assert table["state"] == "failed" and "RuntimeError" in table["reason"] and "/srv" not in table["reason"]
        assert (tmp_path / "robots" / "unlucky.json").is_file()
        assert not [n for n in table_files(tmp_path) if n.endswith(".npz")]
    finally:
        app.state.robots.close()
        broken.shutdown()

    restarted = make_app(tmp_path)  # a healthy executor now; a failed build is not retried on its own
    client = _client(restarted)
    try:
        assert restarted.state.robots.stats()["queued"] == 0
        assert client.get("/robots/unlucky").json()["table"] == table
        tid = upload_hill(client)
        err = assert_error(
            client.post("/route", json={"terrain": tid, **ROUTE, "robot": "unlucky"}), 409, "robot_not_ready", "robot"
        )
        assert err["reason"] == "failed" and "RuntimeError" in err["message"] and "POST /robots" in err["message"]
        r = client.post("/robots", json={"name": "unlucky", "params": SCOUT})  # asked again: built again
        assert r.status_code == 202
        assert wait_settled(client, "unlucky") == {"state": "ready"}
        assert not [n for n in table_files(tmp_path) if n.endswith(".failed.json")]
        assert client.post("/route", json={"terrain": tid, **ROUTE, "robot": "unlucky"}).status_code == 200
    finally:
        restarted.state.robots.close()


# --------------------------------------------------------------------------------------------------------------
# Faults: a corrupt table, kill -9 during a build


def test_a_corrupt_table_is_409_with_its_rebuild_never_a_500(built, tmp_path):
    _, _, source, tid = built
    data_dir = tmp_path / "data"
    shutil.copytree(source, data_dir)
    app = make_app(data_dir)
    client = _client(app)
    try:
        registry = app.state.robots
        path = registry.catalog.table_path(registry.robot("scout-45g"))
        good = client.post("/route", json={"terrain": tid, **ROUTE, "robot": "scout-45g"}).json()  # now in memory
        for garbage in (b"not a table at all", path.read_bytes()[:2000]):
            path.write_bytes(garbage)
            table = client.get("/robots/scout-45g").json()["table"]
            assert table["state"] == "corrupt" and "corrupt" in table["reason"], table
            for leak in LEAKS:
                assert leak not in json.dumps(table)
            r = client.post("/route", json={"terrain": tid, **ROUTE, "robot": "scout-45g"})
            err = assert_error(r, 409, "robot_not_ready", "robot", "corrupt")
            assert "POST /robots again" in err["message"] and "hexcot robot build scout-45g" in err["message"]
            r = client.get("/cot", params={"slope": 0, "mu": 0.5, "ks": 100, "robot": "scout-45g"})
            assert_error(r, 409, "robot_not_ready", "robot", "corrupt")
            listing = client.get("/robots")
            assert listing.status_code == 200
            assert next(x for x in listing.json()["data"] if x["id"] == "scout-45g")["table"]["state"] == "corrupt"
        assert client.post("/route", json={"terrain": tid, **ROUTE, "robot": "slow-8hz"}).status_code == 200

        # the rebuild the message names
        r = client.post("/robots", json={"name": "scout-45g", "params": SCOUT})
        assert r.status_code == 202, r.text
        assert wait_settled(client, "scout-45g") == {"state": "ready"}
        again = client.post("/route", json={"terrain": tid, **ROUTE, "robot": "scout-45g"}).json()
        assert again["energy_j"] == good["energy_j"] and again["profile"] == good["profile"]
    finally:
        app.state.robots.close()


def test_an_unreadable_robot_entry_is_left_out_and_can_be_added_again(built, tmp_path):
    _, _, source, _ = built
    data_dir = tmp_path / "data"
    shutil.copytree(source, data_dir)
    (data_dir / "robots" / "slow-8hz.json").write_text("{ not json")
    app = make_app(data_dir)
    client = _client(app)
    try:
        listing = client.get("/robots")
        assert listing.status_code == 200 and "slow-8hz" not in [r["id"] for r in listing.json()["data"]]
        assert_error(client.get("/robots/slow-8hz"), 409, "robot_not_ready", "robot", "corrupt")
        r = client.post("/robots", json={"name": "slow-8hz", "params": SLOW})
        assert r.status_code == 200 and r.json()["table"] == {"state": "ready"}  # its table was there all along
    finally:
        app.state.robots.close()


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux /proc)."""
    pids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        pids += [int(p) for p in (task / "children").read_text().split()]
    return pids


KILL_GRID = {**grid_dict(GRID), "incline_rad": [0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35]}  # 216 points


def test_kill_9_during_a_build_leaves_no_table_and_the_restart_builds_it(tmp_path):
    data_dir = tmp_path / "data"
    env = {"HEXCOT_ROBOT_GRID": json.dumps(KILL_GRID)}
    server = LiveServer(data_dir, **env)
    try:
        with httpx.Client(base_url=server.base, timeout=30) as http:
            r = http.post("/robots", json={"name": "crasher", "params": SCOUT})
            assert r.status_code == 202, r.text
            deadline = time.monotonic() + TIMEOUT_S
            while True:  # well into the build: some chunks done, not all
                table = http.get("/robots/crasher").json()["table"]
                assert table["state"] in ("queued", "building"), table
                if table["state"] == "building" and table["progress"]["done"] > 0:
                    break
                assert time.monotonic() < deadline, table
                time.sleep(0.05)
            assert table["progress"]["done"] < table["progress"]["total"] == 216
        workers = _children(server.proc.pid)  # the build runs in a worker process under the supervisor
        assert workers, "no worker process found"
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        server.kill()
    finally:
        if server.proc.poll() is None:
            server.kill()

    assert table_files(data_dir) == set()  # no table, no half-written one, no temporary
    assert json.loads((data_dir / "robots" / "crasher.json").read_text())["params"]["mass"] == 0.045

    server = LiveServer(data_dir, **env)
    try:
        with httpx.Client(base_url=server.base, timeout=30) as http:
            assert http.get("/robots/crasher").json()["table"]["state"] in ("queued", "building")  # resumed
            deadline = time.monotonic() + TIMEOUT_S
            while (table := http.get("/robots/crasher").json()["table"])["state"] != "ready":
                assert table["state"] in ("queued", "building") and time.monotonic() < deadline, table
                time.sleep(0.2)
            assert http.get("/health").json()["table_cache"]["builds"] == 1
            tid = upload_hill(http)
            r = http.post("/route", json={"terrain": tid, **ROUTE, "robot": "crasher"})
            assert r.status_code == 200, r.text
    finally:
        server.kill()  # the table is on disk by now; how the service stops is tests/api/test_e2e.py's business
    names = table_files(data_dir)
    assert len(names) == 1 and all(not n.startswith(".") for n in names), names
    table = CotTable.load(data_dir / "tables" / names.pop())
    assert table.robot == RobotParams(**SCOUT) and table.inclines.size == 8
    assert (data_dir / "robots" / "crasher.json").is_file()


def test_the_robot_settings_come_from_the_environment_and_bad_values_name_the_variable():
    env = {
        "HEXCOT_ROBOT_GRID": json.dumps(grid_dict(GRID)),
        "HEXCOT_MAX_BUILD_QUEUE": "2",
        "HEXCOT_TABLE_CACHE_BYTES": "1_000_000",
    }
    s = Settings.from_env(env)
    assert s.robot_grid == GRID and s.max_build_queue == 2 and s.table_cache_bytes == 1_000_000
    assert Settings(robot_grid=grid_dict(GRID)).robot_grid == GRID  # a dict of axes is taken too
    for var, text in (
        ("HEXCOT_ROBOT_GRID", "nope"),
        ("HEXCOT_ROBOT_GRID", '{"mu": [1]}'),
        ("HEXCOT_ROBOT_GRID", '{"speed": [1, 2]}'),
        ("HEXCOT_MAX_BUILD_QUEUE", "0"),
        ("HEXCOT_TABLE_CACHE_BYTES", "lots"),
    ):
        with pytest.raises(SettingsError, match=var):
            Settings.from_env({var: text})
