"""The HTTP service in-process (FastAPI's TestClient): every endpoint, every documented error, results equal to
the planner's on the same inputs, uploads that survive a restart, and failed uploads that leave nothing."""

from __future__ import annotations

import asyncio
import base64
import hashlib
import io
import json
import math
import threading
import time
import warnings

import numpy as np
import pytest
from fuzzing import examples
from hypothesis import HealthCheck, given
from hypothesis import settings as hyp_settings
from hypothesis import strategies as st
from PIL import Image

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import BodyLimit, create_app
from hexcot.api.errors import SettingsError
from hexcot.api.settings import ENV, FORM_OVERHEAD_BYTES, Settings
from hexcot.api.store import BUNDLED, BUNDLED_DIR, LruCache
from hexcot.costmodel.errors import TableError
from hexcot.costmodel.params import ROBOTS, SURFACES, Surface
from hexcot.costmodel.table import MODEL_VERSION, CotTable
from hexcot.planner import Battery, Cell, Terrain, load_terrain, plan_route, reachable, save_terrain

REL = 1e-12  # the service calls the same planner functions: only float summation order could differ (it doesn't)


def _client(app, **kw) -> TestClient:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, **kw)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("hexcot-data")


@pytest.fixture(scope="module")
def app(data_dir):
    return create_app(Settings(data_dir=data_dir))


@pytest.fixture(scope="module")
def client(app):
    return _client(app)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """An app with tiny limits: 4 KiB uploads, 200 settled cells per search, 100-cell array rasters."""
    d = tmp_path_factory.mktemp("hexcot-small")
    app = create_app(
        Settings(data_dir=d, max_upload_bytes=4096, max_settled=200, max_raster_cells=100, graph_cache_size=2)
    )
    return _client(app), d


@pytest.fixture(scope="module")
def table():
    return CotTable.load()


def terrain(name: str) -> Terrain:
    return load_terrain(BUNDLED_DIR / BUNDLED[name])


def assert_error(r, status: int, code: str, field: str | None = None, reason: str | None = None) -> dict:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"}, body
    err = body["error"]
    assert err["code"] == code, err
    assert isinstance(err["message"], str) and err["message"]
    assert "Traceback" not in r.text and "/work/" not in r.text and "/tmp" not in r.text
    if field is not None:
        assert err.get("field") == field, err
        if field != "file":  # file errors name the client's file instead
            assert field.split(".")[-1] in err["message"], err  # the message names the field
    if reason is not None:
        assert err.get("reason") == reason, err
    return err


def npy_bytes(heights: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, heights)
    return buf.getvalue()


def asc_text(heights: np.ndarray, cell: float) -> str:
    rows, cols = heights.shape
    head = f"ncols {cols}\nnrows {rows}\nxllcorner 0\nyllcorner 0\ncellsize {cell}\nNODATA_value -9999\n"
    return head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in heights) + "\n"


def upload(client, filename: str, content: bytes, **form):
    return client.post("/terrains", files={"file": (filename, content)}, data={k: str(v) for k, v in form.items()})


def files_in(d) -> set[str]:
    return {p.name for p in (d / "terrains").iterdir()} if (d / "terrains").is_dir() else set()


# --------------------------------------------------------------------------------------------------------------
# health, catalog, cot


def test_health_reports_the_table_and_no_paths(client, data_dir, table):
    r = client.get("/health")
    assert r.status_code == 200
    h = r.json()
    assert h["status"] == "ok"
    assert h["table"]["model_version"] == MODEL_VERSION
    assert h["table"]["robot"]["mass"] == table.robot.mass
    assert h["table"]["grid"]["mu"] == [float(table.mus[0]), float(table.mus[-1]), int(table.mus.size)]
    assert h["table"]["checksum"] == table.metadata["checksum"]
    assert "path" not in h["table"] and str(data_dir) not in r.text and "cot_table" not in r.text
    assert set(h["graph_cache"]) == {"capacity", "size", "hits", "misses", "evictions"}
    assert h["limits"]["max_upload_bytes"] == 32 * 1024 * 1024 and h["limits"]["max_cells"] == 4096**2
    assert h["terrains"]["bundled"] == len(BUNDLED)


def test_openapi_documents_every_error_with_the_error_model(client):
    spec = client.get("/openapi.json").json()
    documented = {}
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            codes = {c for c in op["responses"] if c[0] in "45"}
            documented[(method.upper(), path)] = codes
            for c in codes:
                ref = op["responses"][c]["content"]["application/json"]["schema"]["$ref"]
                assert ref.endswith("/ErrorResponse"), (path, c)
    access = {"401", "403"}  # every route but /health: the token rule (docs/security.md)
    assert documented[("POST", "/route")] == access | {"404", "409", "410", "413", "415", "422", "429", "500"}
    assert documented[("POST", "/range")] == access | {"404", "409", "410", "413", "415", "422", "429", "500"}
    assert documented[("POST", "/terrains")] == access | {"413", "415", "422", "429", "500", "507"}
    assert documented[("DELETE", "/terrains/{terrain_id}")] == access | {"404", "422", "429", "500"}
    assert documented[("GET", "/terrains/{terrain_id}")] >= access | {"404", "500"}
    assert documented[("GET", "/cot")] == access | {"404", "409", "422", "500"}
    assert documented[("POST", "/robots")] == access | {"409", "413", "415", "422", "429", "500"}
    assert documented[("DELETE", "/robots/{robot_id}")] == access | {"404", "409", "422", "429", "500"}
    assert documented[("GET", "/robots/{robot_id}")] >= access | {"404", "409", "500"}
    assert documented[("GET", "/health")] == {"500"}
    assert "HTTPValidationError" not in json.dumps(spec["paths"])
    docs = client.get("/docs")
    assert docs.status_code == 200 and "swagger" in docs.text.lower()


def test_robots_and_surfaces_are_the_presets(client, table):
    robots = client.get("/robots").json()
    assert robots["count"] == len(ROBOTS)  # an empty data dir: the presets only
    paper = next(r for r in robots["data"] if r["name"] == "paper-30g")
    assert paper["table"] == {"state": "ready"} and paper["params"] == ROBOTS["paper-30g"].to_dict()
    assert paper["id"] == "paper-30g" and paper["default"] is True and paper["preset"] is True
    assert paper["key_parameters"] == {
        "mass_kg": 0.03,
        "leg_length_m": 0.02,
        "freq_hz": 10.0,
        "nominal_speed_mps": ROBOTS["paper-30g"].nominal_speed,
    }
    surfaces = client.get("/surfaces").json()
    assert surfaces["count"] == len(SURFACES)
    assert surfaces["data"] == [p.to_dict() for p in SURFACES.values()]
    assert {"mu", "k_s_n_per_m", "description", "source"} <= set(surfaces["data"][0])


@pytest.mark.parametrize("slope, mu, ks", [(0.1, 0.5, 100.0), (-0.3, 0.8, 1e5), (0.55, 0.1, 1e5)])
def test_cot_point_is_the_table(client, table, slope, mu, ks):
    out = client.get("/cot", params={"slope": slope, "mu": mu, "ks": ks}).json()
    cot = table.cot(slope, mu, ks)
    assert out["feasible"] is math.isfinite(cot)
    for key, want in (
        ("cot", cot),
        ("cot_regen", table.cot(slope, mu, ks, regen=True)),
        ("coc", table.coc(slope, mu, ks)),
    ):
        assert out[key] == (want if math.isfinite(want) else None), key  # inf -> null
    assert out["speed_mps"] == table.speed(slope, mu, ks)
    assert out["critical_slope_rad"] == table.critical_slope(mu, ks)


@pytest.mark.parametrize("incline, course", [(0.3, math.pi / 2), (0.25, -1.0), (0.5, 1.0), (0.0, 2.0)])
def test_cot_on_a_plane_is_the_table(client, table, incline, course):
    out = client.get("/cot", params={"slope": incline, "course": course, "mu": 0.5, "ks": 100.0}).json()
    point = (incline, course, 0.5, 100.0)
    cot = table.cot(*point)
    assert out["feasible"] is math.isfinite(cot) and out["reason"] == table.reason(*point)
    assert out["incline_rad"] == incline and out["course_rad"] == course
    assert out["slope_rad"] == pytest.approx(math.atan(math.tan(incline) * math.cos(course)), abs=1e-15)
    assert out["cot"] == (cot if math.isfinite(cot) else None)
    crab = table.crab(*point)
    assert out["crab_rad"] == (crab if math.isfinite(crab) else None)
    assert out["critical_incline_rad"] == table.critical_incline(course, 0.5, 100.0)
    if incline == 0.5:
        assert out["reason"] == "slides" and out["cot"] is None


def test_cot_with_a_course_needs_a_nonnegative_incline(client):
    r = client.get("/cot", params={"slope": -0.1, "course": 1.0, "mu": 0.5, "ks": 100.0})
    assert r.status_code == 422 and r.json()["error"]["field"] == "slope"
    assert "incline" in r.json()["error"]["message"]


def test_an_impassable_slope_has_null_costs(client):
    out = client.get("/cot", params={"slope": 0.55, "mu": 0.1, "ks": 1e5}).json()  # ice, far above critical
    assert out["feasible"] is False and out["cot"] is None and out["coc"] is None and out["speed_mps"] == 0.0


def test_cot_curve_is_the_table_curve(client, table):
    out = client.get("/cot/curve", params={"mu": 0.45, "ks": 2000}).json()
    assert out == {"robot": "paper-30g", **json.loads(json.dumps(table.curve(0.45, 2000.0)))}


@pytest.mark.parametrize(
    "params, field",
    [
        ({"slope": "nan", "mu": 0.5, "ks": 100}, "slope"),
        ({"slope": "inf", "mu": 0.5, "ks": 100}, "slope"),
        ({"slope": "true", "mu": 0.5, "ks": 100}, "slope"),
        ({"slope": 2.0, "mu": 0.5, "ks": 100}, "slope"),
        ({"slope": 0.1, "mu": 5.0, "ks": 100}, "mu"),
        ({"slope": 0.1, "mu": -1, "ks": 100}, "mu"),
        ({"slope": 0.1, "mu": 0.5, "ks": 1e7}, "ks"),
        ({"slope": 0.1, "ks": 100}, "mu"),
    ],
)
def test_cot_rejects_bad_queries(client, params, field):
    assert_error(client.get("/cot", params=params), 422, "invalid_input", field)


def test_cot_curve_rejects_out_of_table_surface(client):
    err = assert_error(client.get("/cot/curve", params={"mu": 0.05, "ks": 100}), 422, "invalid_input", "mu")
    assert "[0.1, 1.2]" in err["message"]


# --------------------------------------------------------------------------------------------------------------
# terrains


def test_bundled_terrains_are_listed_with_their_info(client):
    out = client.get("/terrains").json()
    ids = [t["id"] for t in out["data"]]
    assert ids[: len(BUNDLED)] == list(BUNDLED)
    for tid in BUNDLED:
        one = client.get(f"/terrains/{tid}").json()
        info = terrain(tid).info()
        assert one["kind"] == "bundled" and one["id"] == tid
        for key, value in info.items():
            numbers = isinstance(value, list) and all(isinstance(v, (int, float)) for v in value)
            assert one[key] == pytest.approx(value) if numbers else one[key] == value, key
    rubble = client.get("/terrains/rubble").json()
    assert [c["class_id"] for c in rubble["surface_classes"]] == [0, 1, 2]
    assert client.get("/terrains/jacksboro").json()["crs"] == "EPSG:32616"


@pytest.mark.parametrize("tid", ["nope", "Cone_Hill", "%2E%2E", "a" * 65, "-x", "switchback_hill.npz", "%2e%2e%2fetc"])
def test_unknown_or_invalid_terrain_ids_are_404(client, app, monkeypatch, tid):
    if tid != "nope":  # an invalid id must not reach the filesystem

        def untouchable(*a, **k):
            raise AssertionError("the store touched the filesystem for an invalid id")

        monkeypatch.setattr(app.state.store, "_sidecar", untouchable)
        monkeypatch.setattr(app.state.store, "_bundled_path", untouchable)
    assert_error(
        client.get(f"/terrains/{tid}"), 404, "not_found"
    )  # (a literal ".." would be resolved to / by the client)
    body = {"terrain": tid, "start": {"row": 0, "col": 0}, "goal": {"row": 1, "col": 1}}
    assert_error(client.post("/route", json=body), 404, "not_found", "terrain")


def test_unknown_endpoint_and_method_use_the_error_shape(client):
    assert_error(client.get("/nowhere"), 404, "not_found")
    assert_error(client.post("/health"), 405, "method_not_allowed")


# --------------------------------------------------------------------------------------------------------------
# /route


ROUTE_CASES = [
    # (terrain, start, goal, request extras, planner kwargs)
    ("switchback_hill", {"row": 60, "col": 5}, {"row": 60, "col": 60}, {}, {}),
    (
        "switchback_hill",
        {"x": 0.25, "y": 3.0},
        {"x": 4.0, "y": 5.0},
        {"surface": {"preset": "concrete"}, "connectivity": 8, "battery": {"capacity_wh": 0.0002}},
        {"surface": SURFACES["concrete"].surface, "connectivity": 8, "battery": Battery(0.0002)},
    ),
    (
        "switchback_hill",
        {"row": 60, "col": 5},
        {"row": 60, "col": 115},
        {"surface": {"mu": 0.6, "k_s": 500}, "regen": True},
        {"surface": Surface(0.6, 500.0), "regen": True},
    ),
    (
        "switchback_hill",
        {"row": 10, "col": 10},
        {"row": 100, "col": 70},
        {"objective": "time", "battery": {"capacity_wh": 0.001, "usable_fraction": 0.8, "efficiency": 0.5}},
        {"objective": "time", "battery": Battery(0.001, 0.8, 0.5)},
    ),
    ("rubble", {"row": 5, "col": 5}, {"row": 120, "col": 120}, {}, {}),
    ("jacksboro", {"row": 100, "col": 100}, {"row": 300, "col": 300}, {"connectivity": 32}, {"connectivity": 32}),
]


def _planner_point(p):
    return Cell(p["row"], p["col"]) if "row" in p else (p["x"], p["y"])


@pytest.mark.parametrize("tid, start, goal, extra, kwargs", ROUTE_CASES)
def test_route_equals_the_planner(client, tid, start, goal, extra, kwargs):
    r = client.post("/route", json={"terrain": tid, "start": start, "goal": goal, **extra})
    assert r.status_code == 200, r.text
    out = r.json()
    t = terrain(tid)
    want = plan_route(t, _planner_point(start), _planner_point(goal), **kwargs)
    assert out["energy_j"] == pytest.approx(want.energy_j, rel=REL)
    assert out["energy_wh"] == pytest.approx(want.energy_wh, rel=REL)
    assert out["distance_m"] == pytest.approx(want.distance_m, rel=REL)
    assert out["duration_s"] == pytest.approx(want.duration_s, rel=REL)
    assert out["mean_cot"] == pytest.approx(want.mean_cot, rel=REL)
    assert out["climb_m"] == pytest.approx(want.climb_m, rel=REL, abs=1e-15)
    assert out["vertices"] == len(want.cells)
    assert out["profile"]["row"] == want.cells[:, 0].tolist()
    assert out["profile"]["energy_j"][-1] == pytest.approx(want.energy_j, rel=REL)
    if "battery" in kwargs:
        assert out["battery"]["used_j"] == pytest.approx(want.battery.used_j, rel=REL)
        assert out["battery"]["runs_out"] is want.battery.runs_out
    else:
        assert out["battery"] is None
    feature = out["geojson"]
    assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
    assert len(feature["geometry"]["coordinates"]) == len(want.cells)
    assert feature["properties"]["energy_j"] == pytest.approx(want.energy_j, rel=REL)
    if t.crs:  # lon/lat near Jacksboro, Tennessee
        lon, lat = feature["geometry"]["coordinates"][0]  # RFC 7946: no height as a third coordinate
        assert -85 < lon < -83 and 36 < lat < 37
    assert feature["properties"]["height_m"] == pytest.approx(want.z.tolist(), abs=5.1e-5)


def test_route_default_surface_is_layers_or_paper(client):
    cone = client.post(
        "/route",
        json={
            "terrain": "switchback_hill",
            "start": {"row": 60, "col": 5},
            "goal": {"row": 60, "col": 60},
            "profile": False,
        },
    ).json()
    assert cone["surface"] == {"kind": "uniform", "preset": "paper", "mu": 0.5, "k_s_n_per_m": 100.0}
    assert cone["profile"] is None
    rubble = client.post(
        "/route",
        json={
            "terrain": "rubble",
            "start": {"row": 5, "col": 5},
            "goal": {"row": 9, "col": 9},
            "surface": {"layers": True},
        },
    ).json()
    assert rubble["surface"] == {"kind": "layers", "preset": None, "mu": None, "k_s_n_per_m": None}


def test_a_zero_length_route_has_null_mean_cot(client):
    out = client.post(
        "/route", json={"terrain": "switchback_hill", "start": {"row": 3, "col": 3}, "goal": {"x": 0.15, "y": 5.85}}
    ).json()
    assert out["energy_j"] == 0.0 and out["distance_m"] == 0.0 and out["mean_cot"] is None
    assert out["geojson"]["geometry"]["type"] == "Point"


def test_the_second_query_reuses_the_cached_graph(data_dir, tmp_path):
    c = _client(create_app(Settings(data_dir=tmp_path, graph_cache_size=2)))
    body = {
        "terrain": "switchback_hill",
        "start": {"row": 60, "col": 5},
        "goal": {"row": 60, "col": 60},
        "profile": False,
    }
    first = c.post("/route", json=body).json()
    assert c.get("/health").json()["graph_cache"] == {"capacity": 2, "size": 1, "hits": 0, "misses": 1, "evictions": 0}
    second = c.post("/route", json={**body, "goal": {"row": 30, "col": 90}}).json()
    assert c.get("/health").json()["graph_cache"]["hits"] == 1  # same terrain and settings: same graph
    # a range on the same terrain, surface and connectivity shares the energy graph too
    c.post(
        "/range", json={"terrain": "switchback_hill", "start": {"row": 60, "col": 5}, "battery": {"capacity_wh": 1e-5}}
    )
    stats = c.get("/health").json()["graph_cache"]
    assert stats["hits"] == 2 and stats["misses"] == 1
    assert first["energy_j"] != second["energy_j"]
    # other settings are other graphs; the LRU keeps at most 2
    for conn in (4, 8):
        c.post("/route", json={**body, "connectivity": conn})
    stats = c.get("/health").json()["graph_cache"]
    assert stats["misses"] == 3 and stats["size"] == 2 and stats["evictions"] == 1


GOOD = {"terrain": "switchback_hill", "start": {"row": 60, "col": 5}, "goal": {"row": 60, "col": 60}}


def test_concurrent_queries_agree_with_sequential_ones(tmp_path):
    c = _client(create_app(Settings(data_dir=tmp_path, max_concurrent_queries=1, graph_cache_size=4)))
    bodies = [
        {**GOOD, "profile": False, "goal": {"row": 60, "col": 60 + k}, "terrain": tid}
        for k in range(4)
        for tid in ("switchback_hill", "rubble")
    ]
    want = [c.post("/route", json=b).json()["energy_j"] for b in bodies]
    got = [None] * len(bodies)

    def ask(i):
        got[i] = c.post("/route", json=bodies[i]).json()["energy_j"]

    threads = [threading.Thread(target=ask, args=(i,)) for i in range(len(bodies))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == want
    stats = c.get("/health").json()
    assert stats["graph_cache"]["misses"] == 2 and stats["limits"]["max_concurrent_queries"] == 1


def test_cached_graphs_keep_their_edge_tables_within_the_allowance_and_answer_the_same(tmp_path):
    # Settings.edge_table_bytes: a cached graph whose move weights fit keeps them (GridGraph.tabulate), which
    # changes the speed of its searches and nothing in the answers.
    body = {**GOOD, "profile": True}
    answers, tables = [], []
    for allowance in (16 * 2**20, 0):
        c = _client(create_app(Settings(data_dir=tmp_path / str(allowance), edge_table_bytes=allowance)))
        answers.append(c.post("/route", json=body).json())
        graphs = list(c.app.state.graphs._data.values())
        tables.append(sorted(k for g in graphs for k in g.tables))
    assert tables == [[False, True], []]
    assert answers[0]["energy_j"] == answers[1]["energy_j"] and answers[0]["profile"] == answers[1]["profile"]


@pytest.mark.parametrize(
    "change, field",
    [
        ({"start": {"x": True, "y": 1.0}}, "start.x"),
        ({"start": {"row": True, "col": 3}}, "start.row"),
        ({"start": {"row": 1.5, "col": 3}}, "start.row"),
        ({"start": {"x": "1", "y": 1.0}}, "start.x"),
        ({"start": {"x": 1.0}}, "start"),
        ({"start": {"x": 1.0, "y": 1.0, "row": 2, "col": 2}}, "start"),
        ({"start": {}}, "start"),
        ({"start": {"row": -1, "col": 3}}, "start.row"),
        ({"goal": None}, "goal"),
        ({"connectivity": 12}, "connectivity"),
        ({"connectivity": True}, "connectivity"),
        ({"connectivity": "16"}, "connectivity"),
        ({"battery": {"capacity_wh": True}}, "battery.capacity_wh"),
        ({"battery": {"capacity_wh": 0}}, "battery.capacity_wh"),
        ({"battery": {"capacity_wh": 1, "usable_fraction": 1.5}}, "battery.usable_fraction"),
        ({"battery": {"capacity_wh": 1, "efficiency": 0}}, "battery.efficiency"),
        ({"battery": {"capacity_wh": 1, "volts": 3.7}}, "battery.volts"),
        ({"regen": 1}, "regen"),
        ({"profile": "yes"}, "profile"),
        ({"objective": "fast"}, "objective"),
        ({"objective": "mix"}, "time_cost_w"),
        ({"time_cost_w": 1.0}, "time_cost_w"),
        ({"surface": {"preset": "lava"}}, "surface.preset"),
        ({"surface": {"mu": 0.5}}, "surface"),
        ({"surface": {"mu": True, "k_s": 100}}, "surface.mu"),
        ({"surface": {"mu": 0.05, "k_s": 100}}, "surface.mu"),
        ({"surface": {"mu": 0.5, "k_s": 1e9}}, "surface.k_s"),
        ({"surface": {"preset": "ice", "mu": 0.5, "k_s": 100}}, "surface"),
        ({"surface": {"layers": False}}, "surface.layers"),
        ({"surface": {"layers": True}}, "surface.layers"),  # switchback_hill has none
        ({"robot": 7}, "robot"),  # an unknown robot id is 404, as an unknown terrain id (tests/api/test_robots.py)
        ({"terrain": 7}, "terrain"),
        ({"speed": 3}, "speed"),
    ],
)
def test_route_rejects_invalid_input(client, change, field):
    body = {**GOOD, **change}
    if change.get("goal", 0) is None:
        del body["goal"]
    assert_error(client.post("/route", json=body), 422, "invalid_input", field)


@pytest.mark.parametrize(
    "text",
    [
        '{"terrain": "switchback_hill", "start": {"x": NaN, "y": 1}, "goal": {"row": 60, "col": 60}}',
        '{"terrain": "switchback_hill", "start": {"x": Infinity, "y": 1}, "goal": {"row": 60, "col": 60}}',
        '{"terrain": "switchback_hill", "start": {"x": 1, "y": 1}, "goal": {"row": 60, "col": 60}, '
        '"battery": {"capacity_wh": -Infinity}}',
    ],
)
def test_route_rejects_nan_and_infinity(client, text):
    r = client.post("/route", content=text, headers={"content-type": "application/json"})
    err = assert_error(r, 422, "invalid_input")
    assert "finite" in err["message"]


@pytest.mark.parametrize("text", ['{"terrain": ', "[1, 2]", "null"])
def test_route_rejects_a_body_that_is_not_an_object(client, text):
    r = client.post("/route", content=text, headers={"content-type": "application/json"})
    assert_error(r, 422, "invalid_input")


@pytest.mark.parametrize(
    "point, field",
    [
        ({"x": 100.0, "y": 1.0}, "start"),
        ({"x": -1.0, "y": 1.0}, "start"),
        ({"row": 121, "col": 0}, "goal"),
        ({"row": 0, "col": 500}, "goal"),
    ],
)
def test_a_point_outside_the_terrain_is_out_of_terrain(client, point, field):
    body = {**GOOD, field: point}
    err = assert_error(client.post("/route", json=body), 422, "out_of_terrain", field)
    assert "outside the terrain" in err["message"]


def test_no_route_when_every_way_is_too_steep(client):
    # On ice (mu 0.1) the hill's 0.38 rad flanks are steeper than atan(mu): the robot cannot even stand there.
    body = {**GOOD, "start": {"row": 100, "col": 20}, "surface": {"preset": "ice"}}
    err = assert_error(client.post("/route", json=body), 422, "no_route", reason="too_steep_to_stand")
    assert "too steep to stand on" in err["message"] and "atan(mu) = 0.100 rad" in err["message"]
    # The cone's 0.59 rad flanks on the default surface (mu 0.5, atan = 0.464 rad) likewise.
    body = {**GOOD, "terrain": "cone_hill"}
    assert_error(client.post("/route", json=body), 422, "no_route", reason="too_steep_to_stand")
    # On mu 0.42 the 0.38 rad flanks hold the robot (atan(mu) = 0.398 rad) but it cannot walk up them on any course
    # (its limit there is 0.368 rad at most). On gravel (mu 0.45) it walks them across, 0.002 rad below its limit.
    body = {**GOOD, "goal": {"row": 20, "col": 80}, "surface": {"mu": 0.42, "k_s": 2000.0}}
    assert_error(client.post("/route", json=body), 422, "no_route", reason="too_steep")


def test_no_route_on_a_blocked_uploaded_terrain(client, data_dir):
    heights = np.zeros((20, 20))
    heights[:, 10] = np.nan  # a wall of holes from edge to edge
    r = upload(client, "walled.npy", npy_bytes(heights), cell_size=0.05)
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    body = {"terrain": tid, "start": {"row": 5, "col": 2}, "goal": {"row": 5, "col": 17}}
    assert_error(client.post("/route", json=body), 422, "no_route", reason="blocked")
    err = assert_error(
        client.post("/route", json={**body, "start": {"row": 3, "col": 10}}), 422, "no_route", reason="start_impassable"
    )
    assert err["field"] == "start"
    assert_error(
        client.post("/route", json={**body, "goal": {"row": 3, "col": 10}}), 422, "no_route", reason="goal_impassable"
    )
    rng = {"terrain": tid, "start": {"row": 3, "col": 10}, "battery": {"capacity_wh": 1e-4}}
    assert_error(client.post("/range", json=rng), 422, "no_route", reason="start_impassable")
    ok = client.post("/range", json={**rng, "start": {"row": 5, "col": 2}}).json()
    assert ok["reachable_cells"] == 20 * 10  # the near side only


def test_over_the_per_query_search_limit(small):
    c, _ = small
    err = assert_error(c.post("/route", json=GOOD), 422, "over_limit")
    assert "max_settled" in err["message"]
    rng = {"terrain": "switchback_hill", "start": {"row": 60, "col": 5}, "battery": {"capacity_wh": 1.0}}
    assert_error(c.post("/range", json=rng), 422, "over_limit")
    near = c.post("/route", json={**GOOD, "goal": {"row": 60, "col": 7}})
    assert near.status_code == 200  # a query within the limit still runs


@hyp_settings(max_examples=examples(40), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    point=st.one_of(
        st.dictionaries(
            st.sampled_from(["x", "y", "row", "col", "z"]),
            st.one_of(
                st.none(),
                st.booleans(),
                st.integers(-5, 200),
                st.floats(allow_nan=False, allow_infinity=False, min_value=-10, max_value=10),
                st.text(max_size=3),
            ),
            max_size=4,
        ),
        st.integers(),
        st.text(max_size=5),
        st.lists(st.integers(), max_size=2),
    ),
    connectivity=st.one_of(st.sampled_from([4, 8, 16, 32, 5]), st.booleans(), st.floats(0, 40)),
)
def test_arbitrary_points_never_give_a_server_error(client, point, connectivity):
    r = client.post("/route", json={**GOOD, "goal": point, "connectivity": connectivity, "profile": False})
    assert r.status_code in (200, 422), r.text
    body = r.json()
    assert (
        ("energy_j" in body)
        if r.status_code == 200
        else body["error"]["code"] in ("invalid_input", "out_of_terrain", "no_route")
    )


# --------------------------------------------------------------------------------------------------------------
# /range


@pytest.mark.parametrize("round_trip", [False, True])
def test_range_equals_the_planner(client, round_trip):
    body = {
        "terrain": "switchback_hill",
        "start": {"row": 60, "col": 5},
        "battery": {"capacity_wh": 5e-5},
        "round_trip": round_trip,
    }
    r = client.post("/range", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    want = reachable(terrain("switchback_hill"), Cell(60, 5), Battery(5e-5), round_trip=round_trip)
    assert out["area_m2"] == pytest.approx(want.area_m2, rel=REL)
    assert out["reachable_cells"] == int(want.reachable.sum())
    assert out["flat_range_m"] == pytest.approx(want.flat_range_m, rel=REL)
    assert out["farthest"]["distance_m"] == pytest.approx(want.farthest["distance_m"], rel=REL)
    assert out["budget_j"] == pytest.approx(5e-5 * 3600, rel=REL)
    assert out["raster"] is None
    roles = [f["properties"]["role"] for f in out["geojson"]["features"]]
    assert out["geojson"]["type"] == "FeatureCollection" and roles == ["reachable_area", "start", "farthest"]
    assert out["geojson"]["features"][0]["properties"]["area_m2"] == pytest.approx(want.area_m2, rel=REL)


def test_range_rasters_array_and_png(client):
    body = {"terrain": "switchback_hill", "start": {"row": 60, "col": 5}, "battery": {"capacity_wh": 5e-5}}
    want = reachable(terrain("switchback_hill"), Cell(60, 5), Battery(5e-5))
    energy = np.where(want.reachable, want.energy_to_reach, np.nan)

    arr = client.post("/range", json={**body, "raster": "array"}).json()["raster"]
    assert arr["format"] == "array" and arr["shape"] == [121, 121]
    got = np.array([[np.nan if v is None else v for v in row] for row in arr["energy_to_reach_j"]])
    np.testing.assert_array_equal(np.isnan(got), ~want.reachable)  # null outside the range
    np.testing.assert_allclose(got[want.reachable], energy[want.reachable], rtol=REL)

    png = client.post("/range", json={**body, "raster": "png"}).json()["raster"]
    levels = np.asarray(Image.open(io.BytesIO(base64.b64decode(png["png_base64"]))))
    assert levels.shape == (121, 121) and levels.dtype == np.uint16
    np.testing.assert_array_equal(levels > 0, want.reachable)
    decoded = png["offset_j"] + (levels[want.reachable].astype(float) - 1) * png["level_j"]
    # 16-bit quantisation: within half a level of the true energy
    np.testing.assert_allclose(decoded, energy[want.reachable], atol=0.5 * png["level_j"] * (1 + 1e-9))


def test_range_limits_and_required_fields(client, small):
    body = {"terrain": "switchback_hill", "start": {"row": 60, "col": 5}, "battery": {"capacity_wh": 1e-5}}
    assert_error(
        client.post("/range", json={k: v for k, v in body.items() if k != "battery"}), 422, "invalid_input", "battery"
    )
    assert_error(client.post("/range", json={**body, "raster": "tiff"}), 422, "invalid_input", "raster")
    assert_error(client.post("/range", json={**body, "round_trip": "yes"}), 422, "invalid_input", "round_trip")
    assert_error(client.post("/range", json={**body, "start": {"x": 9.0, "y": 1.0}}), 422, "out_of_terrain", "start")
    c, _ = small  # max_raster_cells = 100 < 121^2
    assert_error(c.post("/range", json={**body, "raster": "array"}), 422, "over_limit", "raster")


# --------------------------------------------------------------------------------------------------------------
# uploads


def test_upload_round_trip_survives_a_restart(tmp_path):
    data = tmp_path / "data"
    heights = np.add.outer(np.linspace(0.15, 0.0, 12), np.linspace(0.0, 0.1, 15))
    asc = tmp_path / "ramp.asc"
    asc.write_text(asc_text(heights, 0.05))
    c1 = _client(create_app(Settings(data_dir=data)))
    r = upload(c1, "ramp.asc", asc.read_bytes(), name="A ramp")
    assert r.status_code == 201, r.text
    made = r.json()
    tid = made["id"]
    assert tid.startswith("a-ramp-") and made["kind"] == "uploaded" and made["name"] == "A ramp"
    assert made["source_filename"] == "ramp.asc" and made["size_bytes"] == asc.stat().st_size
    assert made["shape"] == [12, 15] and made["cell_size_m"] == [0.05, 0.05]
    assert files_in(data) == {f"{tid}.npz", f"{tid}.json"}
    sidecar = json.loads((data / "terrains" / f"{tid}.json").read_text())
    stored = (data / "terrains" / f"{tid}.npz").read_bytes()
    assert sidecar["sha256"] == made["sha256"] == hashlib.sha256(stored).hexdigest()

    body = {"terrain": tid, "start": {"row": 11, "col": 0}, "goal": {"x": 0.6, "y": 0.5}}
    want = plan_route(load_terrain(asc), Cell(11, 0), (0.6, 0.5))
    assert c1.post("/route", json=body).json()["energy_j"] == pytest.approx(want.energy_j, rel=REL)

    c2 = _client(create_app(Settings(data_dir=data)))  # a restart: a new app on the same data dir
    listed = c2.get("/terrains").json()
    assert [t["id"] for t in listed["data"]][-1] == tid
    assert c2.get(f"/terrains/{tid}").json() == made
    assert c2.post("/route", json=body).json()["energy_j"] == pytest.approx(want.energy_j, rel=REL)


def test_uploads_of_each_format(client, tmp_path):
    levels = np.arange(64, dtype=np.uint16).reshape(8, 8) * 100
    buf = io.BytesIO()
    Image.fromarray(levels).save(buf, format="PNG")
    r = upload(client, "hill.png", buf.getvalue(), cell_size=0.05, z_scale=0.001)
    assert r.status_code == 201, r.text
    assert r.json()["height_range_m"] == pytest.approx([0.0, 6.3])

    tif = tmp_path / "utm.tif"
    save_terrain(
        Terrain(np.zeros((6, 7)), 10.0, transform=(10.0, 0.0, 730000.0, 0.0, -10.0, 4040000.0), crs="EPSG:32616"), tif
    )
    r = upload(client, "utm.tif", tif.read_bytes())
    assert r.status_code == 201, r.text
    assert r.json()["crs"] == "EPSG:32616" and r.json()["bounds_m"] == [730000.0, 4039940.0, 730070.0, 4040000.0]

    rubble = (BUNDLED_DIR / "rubble.npz").read_bytes()
    r = upload(client, "rubble.npz", rubble)
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    assert r.json()["has_surface_layers"] is True and len(r.json()["surface_classes"]) == 3
    body = {"terrain": tid, "start": {"row": 5, "col": 5}, "goal": {"row": 60, "col": 90}}
    want = plan_route(terrain("rubble"), Cell(5, 5), Cell(60, 90))  # the terrain's own layers by default
    assert client.post("/route", json=body).json()["energy_j"] == pytest.approx(want.energy_j, rel=REL)


def _rgb_png() -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), (10, 20, 30)).save(buf, format="PNG")
    return buf.getvalue()


def _bad_layers_npz(tmp_path) -> bytes:
    path = tmp_path / "slippery.npz"
    save_terrain(Terrain(np.zeros((5, 5)), 0.1, mu=np.full((5, 5), 5.0), k_s=np.full((5, 5), 100.0)), path)
    return path.read_bytes()


FLAT = npy_bytes(np.zeros((10, 10)))


@pytest.mark.parametrize(
    "filename, content, form, status, code, field",
    [
        ("junk.npy", b"not a numpy file", {"cell_size": 1}, 422, "bad_terrain", "file"),
        ("junk.npz", b"PK\x03\x04 broken zip", {}, 422, "bad_terrain", "file"),
        ("junk.tif", b"II*\x00 broken tiff", {}, 422, "bad_terrain", "file"),
        (
            "junk.asc",
            b"ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n",
            {},
            422,
            "bad_terrain",
            "file",
        ),
        ("colour.png", _rgb_png(), {"cell_size": 1, "z_scale": 1}, 422, "bad_terrain", "file"),
        ("picture.jpg", b"\xff\xd8\xff", {}, 422, "bad_terrain", "file"),
        ("noext", FLAT, {}, 422, "bad_terrain", "file"),
        ("empty.npy", b"", {"cell_size": 1}, 422, "bad_terrain", "file"),
        ("flat.npy", FLAT, {}, 422, "invalid_input", "cell_size"),
        ("flat.npy", FLAT, {"cell_size": "nan"}, 422, "invalid_input", "cell_size"),
        ("flat.npy", FLAT, {"cell_size": "true"}, 422, "invalid_input", "cell_size"),
        ("flat.npy", FLAT, {"cell_size": -1}, 422, "invalid_input", "cell_size"),
        ("flat.npy", FLAT, {"cell_size": 1, "z_scale": 2}, 422, "invalid_input", "z_scale"),
        ("flat.png", FLAT, {"cell_size": 1}, 422, "invalid_input", "z_scale"),
        ("flat.npy", FLAT, {"cell_size": 1, "name": "bad\x01name"}, 422, "invalid_input", "name"),
        ("flat.npy", npy_bytes(np.zeros((70, 70))), {"cell_size": 1}, 422, "bad_terrain", "file"),  # > max_cells
    ],
)
def test_failed_uploads_leave_nothing_behind(tmp_path, filename, content, form, status, code, field):
    data = tmp_path / "data"
    c = _client(create_app(Settings(data_dir=data, max_cells=64 * 64)))
    err = assert_error(upload(c, filename, content, **form), status, code, field)
    assert str(data) not in err["message"] and ".upload-" not in err["message"]
    assert files_in(data) == set()
    assert c.get("/terrains").json()["count"] == len(BUNDLED)


def test_an_upload_needs_a_file_part(client):
    multipart = {"file": (None, "heights"), "cell_size": (None, "1")}  # (None, text): a plain field, no file name
    assert_error(client.post("/terrains", files=multipart), 422, "invalid_input", "file")
    assert_error(client.post("/terrains", files={"cell_size": (None, "1")}), 422, "invalid_input", "file")
    # the same fields url-encoded: not a multipart form at all (api/protocol.py)
    assert_error(client.post("/terrains", data={"cell_size": "1"}), 415, "unsupported_media_type")


def test_an_upload_with_layers_outside_the_table_is_refused(client, data_dir, tmp_path):
    before = files_in(data_dir)
    err = assert_error(upload(client, "slippery.npz", _bad_layers_npz(tmp_path)), 422, "bad_terrain", "file")
    assert "'mu'" in err["message"] and "[0.1, 1.2]" in err["message"]
    assert files_in(data_dir) == before


def test_too_large_uploads_are_413_and_leave_nothing(small):
    c, d = small
    before = files_in(d)
    # the file is over max_upload_bytes (4096) but the body is within the form's overhead: counted on copy
    err = assert_error(upload(c, "big.npy", npy_bytes(np.zeros((30, 30))), cell_size=1), 413, "too_large", "file")
    assert "4096" in err["message"]
    # the body is over max_upload_bytes + FORM_OVERHEAD_BYTES: refused on its Content-Length
    assert_error(upload(c, "huge.npy", b"\x00" * (4096 + FORM_OVERHEAD_BYTES + 1), cell_size=1), 413, "too_large")
    assert_error(
        c.post(
            "/route",
            content=b"{" + b" " * (4096 + FORM_OVERHEAD_BYTES) + b"}",
            headers={"content-type": "application/json"},
        ),
        413,
        "too_large",
    )
    assert files_in(d) == before
    ok = upload(c, "tiny.npy", npy_bytes(np.zeros((5, 5))), cell_size=1)  # small files still go through
    assert ok.status_code == 201


def _asgi_call(app, headers, chunks):
    """Drive an ASGI app with a POST of ``chunks``; return (status, body, number of body chunks received)."""
    pulled = 0
    sent = []

    async def receive():
        nonlocal pulled
        if pulled < len(chunks):
            pulled += 1
            return {"type": "http.request", "body": chunks[pulled - 1], "more_body": pulled < len(chunks)}
        await asyncio.sleep(0)
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {
        "type": "http",
        "method": "POST",
        "path": "/terrains",
        "headers": headers,
        "query_string": b"",
        "http_version": "1.1",
        "scheme": "http",
        "server": ("127.0.0.1", 80),
        "client": ("127.0.0.1", 1),
        "root_path": "",
        "raw_path": b"/terrains",
    }
    asyncio.run(app(scope, receive, send))
    status = next(m["status"] for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    return status, json.loads(body), pulled


def test_the_body_limit_stops_reading_early():
    async def reader(scope, receive, send):  # reads the whole body, as a form parser would
        while True:
            message = await receive()
            if message["type"] != "http.request" or not message.get("more_body"):
                break
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"{}"})

    limited = BodyLimit(reader, max_bytes=1000)
    chunks = [b"x" * 400] * 50
    # a declared Content-Length over the limit: refused before any of the body is read
    status, body, pulled = _asgi_call(limited, [(b"content-length", b"20000")], chunks)
    assert status == 413 and body["error"]["code"] == "too_large" and pulled == 0
    # no Content-Length (chunked): cut off as soon as the count passes the limit
    status, body, pulled = _asgi_call(limited, [], chunks)
    assert status == 413 and body["error"]["code"] == "too_large" and pulled == 3
    # within the limit: untouched
    status, body, pulled = _asgi_call(limited, [], [b"x" * 400, b"x" * 400])
    assert status == 200 and pulled == 2


# --------------------------------------------------------------------------------------------------------------
# failures, settings, startup


def test_an_unexpected_failure_is_a_bare_500(app, monkeypatch):
    def broken():
        raise RuntimeError("secret detail at /srv/hexcot/data")

    monkeypatch.setattr(app.state.store, "records", broken)
    r = _client(app, raise_server_exceptions=False).get("/terrains")
    assert r.status_code == 500
    assert r.json() == {"error": {"code": "internal", "message": "internal error"}}
    assert "secret" not in r.text


def test_the_app_refuses_a_missing_or_corrupt_table(tmp_path):
    with pytest.raises(TableError, match="hexcot table build"):
        create_app(Settings(data_dir=tmp_path, table_path=tmp_path / "missing.npz"))
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a table")
    with pytest.raises(TableError, match="hexcot table build"):
        create_app(Settings(data_dir=tmp_path, table_path=bad))


def test_serve_refuses_to_start_without_a_table(tmp_path, monkeypatch):
    import uvicorn

    from hexcot.api.server import serve

    monkeypatch.setattr(uvicorn, "run", lambda *a, **k: pytest.fail("uvicorn must not start"))
    monkeypatch.setenv(ENV["table_path"], str(tmp_path / "missing.npz"))
    with pytest.raises(SystemExit) as exc:
        serve(port=8123, data_dir=tmp_path)
    assert isinstance(exc.value.code, str) and "COT table not found" in exc.value.code
    assert "hexcot table build" in exc.value.code
    with pytest.raises(SystemExit, match="'port' must be an integer"):
        serve(port=True)


def test_serve_runs_the_factory_with_the_data_dir(tmp_path, monkeypatch):
    import os

    from hexcot.api import server

    seen = {}
    monkeypatch.setenv(ENV["data_dir"], "/nonexistent-before")
    monkeypatch.setattr(
        server, "run_supervised", lambda host, port, workers: seen.update(env=os.environ[ENV["data_dir"]], **locals())
    )
    # The workers run under gunicorn's supervisor (tests/api/test_supervision.py runs it for real).
    server.serve(host="127.0.0.1", port=8124, workers=1, data_dir=tmp_path / "d")
    assert seen["workers"] == 1 and seen["port"] == 8124 and seen["host"] == "127.0.0.1"
    assert seen["env"] == str((tmp_path / "d").resolve()) and (tmp_path / "d" / "terrains").is_dir()
    options = server.gunicorn_options("::1", 8124, 3)
    assert options["bind"] == ["[::1]:8124"] and options["workers"] == 3 and options["reuse_port"]
    assert options["worker_class"] == "uvicorn_worker.UvicornWorker" and options["accesslog"] is None


def test_settings_from_the_environment(tmp_path):
    env = {
        ENV["data_dir"]: str(tmp_path),
        ENV["max_upload_bytes"]: "1_000",
        ENV["graph_cache_size"]: "3",
        ENV["max_settled"]: "99",
        ENV["max_cells"]: "",
        "XDG_DATA_HOME": "/ignored",
    }
    s = Settings.from_env(env)
    assert s.data_dir == tmp_path and s.max_upload_bytes == 1000 and s.graph_cache_size == 3
    assert s.max_settled == 99 and s.max_cells == 4096**2 and s.table_path is None
    assert Settings.from_env({}, max_settled=5).max_settled == 5
    with pytest.raises(SettingsError, match=ENV["max_settled"]):
        Settings.from_env({ENV["max_settled"]: "lots"})
    with pytest.raises(SettingsError, match=ENV["graph_cache_size"]):
        Settings.from_env({ENV["graph_cache_size"]: "0"})
    with pytest.raises(SettingsError, match="max_upload_bytes"):
        Settings(max_upload_bytes=True)


def test_settings_read_the_environment_only_in_from_env_by_their_variables(tmp_path, monkeypatch):
    # pydantic-settings finds the variables (prefix, the two aliases, blanks as unset); the constructor reads none.
    monkeypatch.setenv("HEXCOT_MAX_SETTLED", "77")
    monkeypatch.setenv("HEXCOT_MAX_QUERIES", "3")
    assert Settings(data_dir=tmp_path).max_settled == 20_000_000  # the constructor: its arguments and defaults
    s = Settings.from_env()  # os.environ
    assert s.max_settled == 77 and s.max_concurrent_queries == 3
    assert ENV["max_concurrent_queries"] == "HEXCOT_MAX_QUERIES" and ENV["table_path"] == "HEXCOT_TABLE"
    s = Settings.from_env(
        {"HEXCOT_TABLE": str(tmp_path / "t.npz"), "HEXCOT_MAX_CELLS": "  ", "hexcot_max_settled": "5"}
    )
    assert s.table_path == tmp_path / "t.npz" and s.max_cells == 4096**2 and s.max_settled == 20_000_000
    with pytest.raises(SettingsError, match=r"^HEXCOT_MAX_QUERIES must be an integer >= 1: '0'$"):
        Settings.from_env({"HEXCOT_MAX_QUERIES": "0"})
    with pytest.raises(SettingsError, match=r"^'max_settled' must be an integer: 2.0$"):
        Settings(max_settled=2.0)  # no coercion by the model: the field's own rule
    with pytest.raises(SettingsError, match="bogus"):
        Settings(bogus=1)
    s = Settings(data_dir=tmp_path, cors_origins=["https://a.example"])
    assert s.cors_origins == ("https://a.example",) and hash(s) == hash(
        Settings(data_dir=tmp_path, cors_origins=("https://a.example",))
    )
    with pytest.raises(ValueError):  # frozen
        s.max_settled = 1  # type: ignore[misc]


def test_the_lru_cache_builds_once_and_evicts_the_oldest():
    cache = LruCache(2)
    builds = []

    def slow(key):
        def build():
            builds.append(key)
            time.sleep(0.05)
            return key * 2

        return build

    threads = [threading.Thread(target=cache.get_or_build, args=("a", slow("a"))) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert builds == ["a"] and cache.stats()["misses"] == 1 and cache.stats()["hits"] == 5
    assert cache.get_or_build("b", slow("b")) == ("bb", False)
    assert cache.get_or_build("a", slow("a")) == ("aa", True)  # a is now the most recent
    cache.get_or_build("c", slow("c"))  # evicts b
    assert cache.get_or_build("b", slow("b"))[1] is False
    assert cache.stats()["evictions"] == 2 and len(cache) == 2
    with pytest.raises(ZeroDivisionError):
        cache.get_or_build("z", lambda: 1 / 0)
    assert cache.get_or_build("z", lambda: 1) == (1, False)  # a failed build is not cached


def test_a_course_of_any_finite_value_wraps(client):
    base = client.get("/cot", params={"slope": 0.3, "course": 1.0, "mu": 0.5, "ks": 100.0})
    assert base.status_code == 200, base.text
    for course in (1.0 + 2 * math.pi, 1.0 - 4 * math.pi, -1.0):  # -1.0: the mirror image, the same plane walk
        r = client.get("/cot", params={"slope": 0.3, "course": course, "mu": 0.5, "ks": 100.0})
        assert r.status_code == 200, r.text
        assert r.json()["cot"] == pytest.approx(base.json()["cot"], rel=1e-12)
    assert client.get("/cot", params={"slope": 0.3, "course": "inf", "mu": 0.5, "ks": 100.0}).status_code == 422
