"""POST /range for GIS users: the GeoTIFF (``Accept: image/tiff``, or ``"raster": "geotiff"`` in the JSON) with the
terrain's CRS and transform and the planner's numbers; time ranges (``objective: "time"``, ``max_duration_s``)."""

from __future__ import annotations

import base64
import warnings

import numpy as np
import pytest
from rasterio.io import MemoryFile

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.routes.plan import wants_tiff
from hexcot.api.settings import Settings
from hexcot.api.store import BUNDLED, BUNDLED_DIR
from hexcot.planner import Battery, Cell, load_terrain, reachable

REL = 1e-12


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("hexcot-gis"))))


@pytest.fixture(scope="module")
def jacksboro():
    return load_terrain(BUNDLED_DIR / BUNDLED["jacksboro"])


def tiff(data: bytes) -> dict:
    with MemoryFile(data) as mem, mem.open() as ds:
        return {
            "crs": ds.crs,
            "transform": tuple(ds.transform)[:6],
            "shape": (ds.height, ds.width),
            "bands": {d: ds.read(i + 1) for i, d in enumerate(ds.descriptions)},
            "tags": ds.tags(),
        }


def start_of(t):
    return {"row": t.shape[0] // 2, "col": t.shape[1] // 2}


def test_accept_image_tiff_answers_the_range_geotiff(client, jacksboro):
    s = start_of(jacksboro)
    body = {"terrain": "jacksboro", "start": s, "battery": {"capacity_wh": 0.05}, "round_trip": True}
    r = client.post("/range", json=body, headers={"Accept": "image/tiff"})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/tiff" and r.headers["vary"] == "Accept"
    assert r.headers["content-disposition"] == 'attachment; filename="jacksboro-range-energy-out-and-back.tif"'
    got = tiff(r.content)
    assert got["crs"].to_string() == jacksboro.crs and got["transform"] == jacksboro.affine
    assert got["shape"] == jacksboro.shape
    want = reachable(jacksboro, Cell(s["row"], s["col"]), Battery(0.05), round_trip=True)
    assert 0 < want.reachable.mean() < 1
    within = want.energy_to_reach <= want.budget_j
    e = got["bands"]["energy_to_reach_j"]
    np.testing.assert_array_equal(np.isnan(e), ~within)
    np.testing.assert_allclose(e[within], want.energy_to_reach[within], rtol=REL)
    np.testing.assert_array_equal(got["bands"]["reachable"], want.reachable.astype(float))
    assert set(got["bands"]) == {"energy_to_reach_j", "energy_out_and_back_j", "movement_direction_deg", "reachable"}
    # the JSON form carries the same file
    js = client.post("/range", json={**body, "raster": "geotiff"})
    assert js.status_code == 200 and js.headers["vary"] == "Accept"
    raster = js.json()["raster"]
    assert raster["format"] == "geotiff" and raster["shape"] == list(jacksboro.shape)
    assert raster["bands"] == ["energy_to_reach_j", "energy_out_and_back_j", "movement_direction_deg", "reachable"]
    again = tiff(base64.b64decode(raster["geotiff_base64"]))
    for name, band in got["bands"].items():
        np.testing.assert_array_equal(again["bands"][name], band)


def test_time_range_over_http_is_the_planners(client, jacksboro):
    s = start_of(jacksboro)
    body = {"terrain": "jacksboro", "start": s, "objective": "time", "max_duration_s": 7200.0}
    r = client.post("/range", json={**body, "raster": "array"})
    assert r.status_code == 200, r.text
    out = r.json()
    want = reachable(jacksboro, Cell(s["row"], s["col"]), objective="time", max_duration_s=7200.0)
    assert 0 < want.reachable.mean() < 1  # two hours: ~2 km of 82 m cells, not the whole map
    assert out["objective"] == "time" and out["max_duration_s"] == 7200.0
    assert out["battery"] is None and out["budget_j"] is None and out["budget_wh"] is None
    assert out["reachable_cells"] == int(want.reachable.sum())
    assert out["area_m2"] == pytest.approx(want.area_m2, rel=REL)
    assert out["farthest"]["duration_s"] == pytest.approx(want.farthest["duration_s"], rel=REL)
    assert out["farthest"]["energy_j"] == pytest.approx(want.farthest["energy_j"], rel=REL)
    assert out["flat_range_m"] == pytest.approx(want.flat_range_m, rel=REL)
    got = np.array([[np.nan if v is None else v for v in row] for row in out["raster"]["duration_to_reach_s"]])
    np.testing.assert_array_equal(np.isnan(got), ~want.reachable)
    np.testing.assert_allclose(got[want.reachable], want.duration_to_reach[want.reachable], rtol=REL)
    area = out["geojson"]["features"][0]["properties"]
    assert area["objective"] == "time" and area["max_duration_s"] == 7200.0
    for f in out["geojson"]["features"][1:]:
        assert len(f["geometry"]["coordinates"]) == 2 and "height_m" in f["properties"]  # RFC 7946: 2-D
    t = client.post("/range", json={**body, "round_trip": True}, headers={"Accept": "image/tiff"})
    assert t.status_code == 200 and t.headers["content-type"] == "image/tiff"
    bands = tiff(t.content)["bands"]
    assert list(bands)[:2] == ["duration_to_reach_s", "duration_out_and_back_s"]
    png = client.post("/range", json={**body, "raster": "png"}).json()["raster"]
    assert png["format"] == "png" and png["level_s"] == pytest.approx(7200.0 / 65534, rel=1e-12)


@pytest.mark.parametrize(
    "extra, field",
    [
        ({"objective": "time"}, "max_duration_s"),
        ({"objective": "time", "max_duration_s": 60, "battery": {"capacity_wh": 1e-3}}, "battery"),
        ({"max_duration_s": 60, "battery": {"capacity_wh": 1e-3}}, "max_duration_s"),
        ({"objective": "time", "max_duration_s": 0}, "max_duration_s"),
        ({"objective": "time", "max_duration_s": "60"}, "max_duration_s"),
        ({"objective": "mix", "battery": {"capacity_wh": 1e-3}}, "objective"),
        ({"battery": {"capacity_wh": 1e-3}, "raster": "tiff"}, "raster"),
    ],
)
def test_range_budget_rules_over_http(client, extra, field):
    r = client.post("/range", json={"terrain": "cone_hill", "start": {"row": 60, "col": 5}, **extra})
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "invalid_input" and err["field"] == field, err
    assert field in err["message"] and "Traceback" not in r.text


def test_geotiff_is_limited_like_the_array_raster(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        small = TestClient(create_app(Settings(data_dir=tmp_path, max_raster_cells=100)))
    body = {"terrain": "cone_hill", "start": {"row": 60, "col": 5}, "battery": {"capacity_wh": 1e-5}}
    for kw in ({"headers": {"Accept": "image/tiff"}}, {"json": {**body, "raster": "geotiff"}}):
        r = small.post("/range", **{"json": body, **kw})
        assert r.status_code == 422 and r.headers["content-type"].startswith("application/json")
        assert r.json()["error"]["code"] == "over_limit" and "max_raster_cells" in r.json()["error"]["message"]


@pytest.mark.parametrize(
    "accept, want",
    [
        (None, False),
        ("application/json", False),
        ("*/*", False),
        ("image/tiff", True),
        ("image/tiff, application/json;q=0.5", True),
        ("application/json, image/tiff;q=0.5", False),
        ("image/tiff;q=0", False),
        ("image/*", True),
        ("text/html", False),
    ],
)
def test_accept_negotiation(accept, want):
    assert wants_tiff(accept) is want


def test_openapi_declares_the_tiff_answer(client):
    spec = client.get("/openapi.json").json()
    ok = spec["paths"]["/range"]["post"]["responses"]["200"]["content"]
    assert "image/tiff" in ok and "application/json" in ok


# ---- the CLI: hexcot range --raster, --duration-s -------------------------------------------------------------


def test_cli_range_raster_and_duration(capsys, tmp_path, jacksboro):
    import json

    from hexcot.api.cli import main

    s = start_of(jacksboro)
    x, y = (float(v) for v in jacksboro.xy_of(s["row"], s["col"]))
    out = tmp_path / "two-hours.tif"
    argv = ["range", "jacksboro", "--start", f"{x!r},{y!r}", "--duration-s", "7200", "--return", "--raster", str(out)]
    assert main([*argv, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["objective"] == "time" and printed["max_duration_s"] == 7200.0 and printed["round_trip"] is True
    assert printed["written"] == {"raster": str(out)}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two-hours.tif"]  # no temporary left behind
    want = reachable(jacksboro, (x, y), objective="time", max_duration_s=7200.0, round_trip=True)
    got = tiff(out.read_bytes())
    assert got["crs"].to_string() == jacksboro.crs and got["transform"] == jacksboro.affine
    within = want.duration_to_reach <= 7200.0
    np.testing.assert_array_equal(got["bands"]["duration_to_reach_s"][within], want.duration_to_reach[within])
    np.testing.assert_array_equal(got["bands"]["reachable"], want.reachable.astype(float))
    assert printed["reachable_cells"] == int(want.reachable.sum())

    assert main(["range", "jacksboro", "--start", f"{x!r},{y!r}", "--battery-wh", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "battery" in text and "reachable" in text
    assert main(["range", "jacksboro", "--start", f"{x!r},{y!r}", "--duration-s", "60"]) == 0
    text = capsys.readouterr().out
    assert "by least time" in text and "time         60 s" in text


@pytest.mark.parametrize(
    "extra, message",
    [
        ([], "give --battery-wh WH"),
        (["--battery-wh", "1", "--duration-s", "60"], "one of the two"),
        (["--duration-s", "60", "--raster", "out.png"], "--raster must name a GeoTIFF file (.tif or .tiff)"),
        (["--duration-s", "60", "--raster", "no-such-dir/out.tif"], "does not exist"),
        (["--duration-s", "-5"], "--duration-s"),
    ],
)
def test_cli_range_flags_are_checked(capsys, tmp_path, extra, message, monkeypatch):
    from hexcot.api.cli import main

    monkeypatch.chdir(tmp_path)
    try:
        code = main(["range", "cone_hill", "--start", "0.25,3.0", *extra])
    except SystemExit as exc:  # argparse's own refusals (a flag's type)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
