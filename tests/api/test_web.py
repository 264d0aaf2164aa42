"""The web page (``GET /``): its hillshade endpoints in process, then the page itself end to end in headless
Chromium (playwright's sync API) against a real ``hexcot serve`` on a free loopback port.

The browser tests need Chromium and the playwright package. Without them they are skipped with a message saying
how to get them, except when the ``CI`` variable is set: there a missing piece fails them (``.ci/run`` installs
both). ``HEXCOT_WEB_FIGURE=docs/figures/web.png`` also saves the 1280 x 800 route screenshot of the README there.

The page runs under the service's Content-Security-Policy (no eval): a ``wait_for_function`` predicate is given as a
function, which playwright calls, never as an expression, which it would evaluate in the page each time it polls.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import re
import warnings
from pathlib import Path

import httpx
import numpy as np
import pytest
from live_server import LiveServer
from PIL import Image

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.images import MAX_IMAGE_PX, render_hillshade
from hexcot.api.routes.web import STATIC_DIR
from hexcot.api.settings import Settings
from hexcot.api.store import BUNDLED, BUNDLED_DIR
from hexcot.planner import Terrain, load_terrain

HOST = "127.0.0.1"
START_TIMEOUT_S = 30.0
WAIT_MS = 90_000  # a deadline, not a timing: the slowest step (a 108-point robot table build) takes ~2 s alone,
# and a machine running a second suite can make it 10x slower
DESKTOP = {"width": 1280, "height": 800}
PHONE = {"width": 390, "height": 844}
# The route of the README's first example: from the foot of the cone to its summit.
START, GOAL = (0.25, 3.0), (3.0, 3.0)
# The grid the served page's added robots are built on: 108 points, about two seconds; up to 0.45 rad, so that a
# route up the switchback hill exists.
ROBOT_GRID = {
    "incline_rad": [0, 0.15, 0.3, 0.45],
    "course_rad": [0, math.pi / 2, math.pi],
    "mu": [0.3, 0.5, 0.8],
    "k_s_n_per_m": [50, 100, 1000],
}


# --------------------------------------------------------------------------------------------------------------
# In process: the page's files and the hillshade endpoints


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("web-data"))))


def test_the_page_and_its_files_are_served_and_fetch_nothing_from_elsewhere(client):
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert '<canvas id="map"' in r.text
    files = sorted(p.name for p in STATIC_DIR.iterdir())
    assert {"index.html", "app.js", "style.css"} <= set(files)
    for name in files:
        text = (STATIC_DIR / name).read_text(encoding="utf-8")
        # no script, style, font or image from another host: no absolute URL, no protocol-relative one
        assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}/", text, flags=re.I), name
        assert "@import" not in text and "url(" not in text.replace("createObjectURL(", ""), name
        if name != "index.html":
            r = client.get(f"/static/{name}")
            assert r.status_code == 200 and r.content == (STATIC_DIR / name).read_bytes()
    r = client.get("/static/nope.js")
    assert r.status_code == 404 and r.json()["error"]["code"] == "not_found"


@pytest.mark.parametrize("name", list(BUNDLED))
def test_hillshade_covers_the_terrain_bounds(client, name):
    info = client.get(f"/terrains/{name}").json()
    meta = client.get(f"/terrains/{name}/hillshade.json")
    assert meta.status_code == 200, meta.text
    meta = meta.json()
    assert meta["bounds_m"] == info["bounds_m"]
    assert meta["image_bounds_m"] == info["bounds_m"]  # small terrains: one pixel per cell
    assert meta["stride"] == 1 and meta["image_size"] == info["shape"][::-1]
    assert meta["height_range_m"] == info["height_range_m"]
    assert len(meta["ramp"]) >= 2 and all(re.fullmatch(r"#[0-9a-f]{6}", c) for c in meta["ramp"])
    r = client.get(meta["png_url"])
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    image = Image.open(io.BytesIO(r.content))
    assert image.size == tuple(meta["image_size"]) and image.mode == "RGB"
    pixels = np.asarray(image)
    terrain = load_terrain(BUNDLED_DIR / BUNDLED[name])
    grey = tuple(int(meta["impassable_colour"][i : i + 2], 16) for i in (1, 3, 5))
    assert (np.all(pixels == grey, axis=-1) == ~terrain.passable).all()  # grey exactly on the impassable cells
    assert pixels.std() > 5  # shaded, not one flat colour
    # the second request is served from the cache, and a client holding it is told it has not changed
    again = client.get(meta["png_url"], headers={"If-None-Match": r.headers["etag"]})
    assert again.status_code == 304 and again.content == b""


def test_hillshade_of_a_large_terrain_is_drawn_at_a_stride():
    rng = np.random.default_rng(0)
    terrain = Terrain(np.cumsum(rng.normal(0.0, 0.01, (2100, 1000)), axis=0), 0.1)
    png, meta = render_hillshade(terrain)
    assert meta["stride"] == 3 and meta["image_size"] == [334, 700]  # ceil(2100 / 1024) = 3
    assert max(meta["image_size"]) <= MAX_IMAGE_PX
    xmin, ymin, xmax, ymax = terrain.bounds
    # 700 * 3 rows is exactly the grid; 334 * 3 = 1002 columns reach 2 cells past its east edge
    assert meta["image_bounds_m"] == [xmin, ymin, pytest.approx(xmax + 2 * 0.1, rel=1e-12), ymax]
    assert Image.open(io.BytesIO(png)).size == (334, 700)


def _decode_levels(png_base64: str) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(png_base64))), dtype=np.int64)


@pytest.mark.parametrize("name", ["jacksboro", "rubble"])
def test_heights_raster_gives_every_passable_height_within_half_a_level(client, name):
    r = client.get(f"/terrains/{name}/heights")
    assert r.status_code == 200, r.text
    body = r.json()
    terrain = load_terrain(BUNDLED_DIR / BUNDLED[name])
    assert body["terrain"] == name and body["format"] == "png" and body["shape"] == list(terrain.shape)
    levels = _decode_levels(body["png_base64"])
    assert levels.shape == terrain.shape
    assert ((levels == 0) == ~terrain.passable).all()  # level 0 exactly on the impassable cells
    lo, hi = terrain.height_range
    assert body["offset_m"] == lo and body["level_m"] == pytest.approx((hi - lo) / 65534, rel=1e-12)
    decoded = body["offset_m"] + (levels - 1) * body["level_m"]
    error = np.abs(decoded - terrain.heights)[terrain.passable]
    assert error.max() <= 0.5 * body["level_m"] * (1 + 1e-9)
    missing = client.get("/terrains/nope/heights")
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "not_found"


def test_hillshade_errors_are_the_standard_ones(client):
    for path in ("/terrains/nope/hillshade.png", "/terrains/nope/hillshade.json", "/terrains/NOT..valid/hillshade.png"):
        r = client.get(path)
        assert r.status_code == 404, path
        assert r.json() == {"error": {"code": "not_found", "message": r.json()["error"]["message"], "field": "terrain"}}
        assert "GET /terrains lists them" in r.json()["error"]["message"]
    spec = client.get("/openapi.json").json()["paths"]
    for path in ("/terrains/{terrain_id}/hillshade.png", "/terrains/{terrain_id}/hillshade.json"):
        responses = spec[path]["get"]["responses"]
        # as GET /terrains/{terrain_id}: FastAPI lists a 422 for any route with a parameter; ours has the error model
        assert {"404", "410", "422", "500"} <= set(responses) <= {"200", "304", "404", "410", "422", "500"}
        for code in ("404", "422", "500"):
            assert responses[code]["content"]["application/json"]["schema"]["$ref"].endswith("/ErrorResponse")
    assert "image/png" in spec["/terrains/{terrain_id}/hillshade.png"]["get"]["responses"]["200"]["content"]
    assert "/" not in spec  # the page is not an API endpoint


# --------------------------------------------------------------------------------------------------------------
# In the browser (the ``browser`` fixture: tests/conftest.py)


@pytest.fixture(scope="module")
def server(browser, tmp_path_factory):
    """``hexcot serve`` on a free loopback port with an empty data dir (robots' tables on a tiny grid); its base
    URL. Stopped at the end."""
    with LiveServer(tmp_path_factory.mktemp("web-e2e-data"), HEXCOT_ROBOT_GRID=json.dumps(ROBOT_GRID)) as srv:
        yield srv.base


@pytest.fixture
def page(browser, server):
    """A fresh tab on the page, loaded (switchback_hill shown); console errors and page errors fail the test."""
    tab = browser.new_page()
    tab.set_viewport_size(DESKTOP)
    problems = []
    tab.on("pageerror", lambda exc: problems.append(f"page error: {exc}"))
    tab.on("console", lambda msg: problems.append(f"console {msg.type}: {msg.text}") if msg.type == "error" else None)
    tab.problems = problems  # type: ignore[attr-defined]  # a test that expects an error clears it
    tab.set_default_timeout(WAIT_MS)
    tab.goto(f"{server}/")
    tab.wait_for_function(
        "() => window.hexcot && window.hexcot.state.terrain && document.body.dataset.state === 'ready'"
    )
    yield tab
    tab.close()
    # the no-route and invalid-input answers are 422s, which Chromium logs as failed resources: not our errors
    problems = [p for p in problems if "status of 422" not in p]
    assert not problems, problems


def _settled(tab) -> int:
    return int(tab.get_attribute("body", "data-seq"))


def _wait(tab, seq: int) -> str:
    """Wait until the page has finished an action begun after ``seq`` actions; its state ('ready' or 'error')."""
    tab.wait_for_function(
        "seq => Number(document.body.dataset.seq) > seq && document.body.dataset.state !== 'busy'", arg=seq
    )
    return tab.get_attribute("body", "data-state")


def _click_map(tab, x: float, y: float) -> None:
    """A real mouse click on the map at map coordinates (x, y) [m], scrolled into view first (as a person would,
    after typing a setting further down a phone's page)."""
    tab.evaluate("document.getElementById('map').scrollIntoView({block: 'nearest'})")
    point = tab.evaluate("([x, y]) => window.hexcot.toClient(x, y)", [x, y])
    tab.mouse.click(point["x"], point["y"])


def _act(tab, action) -> str:
    seq = _settled(tab)
    action()
    return _wait(tab, seq)


def _select_terrain(tab, terrain_id: str) -> None:
    assert _act(tab, lambda: tab.select_option("#terrain", terrain_id)) == "ready"
    assert tab.evaluate("window.hexcot.state.terrain.id") == terrain_id


def _set(tab, selector: str, value: str) -> None:
    tab.fill(selector, value)
    tab.dispatch_event(selector, "change")


def _shown(tab, root: str) -> dict[str, tuple[float | None, str]]:
    """The totals under ``root``: data-key -> (exact value, text shown)."""
    items = tab.eval_on_selector_all(
        f"{root} [data-key]", "els => els.map(e => [e.dataset.key, e.dataset.value, e.textContent])"
    )
    return {k: (float(v) if v else None, text) for k, v, text in items}


_PREFIX = {"G": 1e9, "M": 1e6, "k": 1e3, "": 1.0, "m": 1e-3, "µ": 1e-6, "n": 1e-9, "p": 1e-12}
_UNIT = {"J": 1.0, "Wh": 1.0, "m": 1.0, "m²": 1.0, "s": 1.0, "min": 60.0, "h": 3600.0, "%": 0.01, "rad": 1.0}


def _read(text: str) -> float:
    """The number a total's text shows, in SI units: '57.20 mJ' -> 0.0572, '65.3 %' -> 0.653, '2.5 min' -> 150."""
    text = text.replace("km²", "Mm²")  # km² = 1e6 m²
    m = re.fullmatch(r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)\s*(G|M|k|m|µ|n|p)?(J|Wh|m²|min|m|s|h|%|rad)?", text.strip())
    assert m, f"not a number with a unit: {text!r}"
    number, prefix, unit = m.groups()
    if unit is None and prefix == "m":  # a bare 'm' is metres
        prefix, unit = "", "m"
    return float(number) * _PREFIX[prefix or ""] * _UNIT.get(unit or "", 1.0)


def _pixel(tab, selector: str, fx: float, fy: float) -> list[int]:
    """The RGBA of a canvas at the fractions (fx, fy) of its width and height."""
    return tab.eval_on_selector(
        selector,
        """(c, [fx, fy]) => Array.from(
        c.getContext('2d').getImageData(Math.floor(c.width * fx), Math.floor(c.height * fy), 1, 1).data)""",
        [fx, fy],
    )


def _inked(tab, selector: str) -> float:
    """The fraction of a canvas's pixels that something was drawn on (not transparent)."""
    return tab.eval_on_selector(
        selector,
        """c => {
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 3; i < d.length; i += 4) n += d[i] > 0;
        return n / (c.width * c.height);
    }""",
    )


def _map_is_drawn(tab) -> None:
    """The map shows the terrain (not the empty background) in the middle of the canvas."""
    assert _pixel(tab, "#map", 0.5, 0.5)[:3] != [0xE9, 0xEC, 0xEE]


def test_route_on_the_page_shows_the_service_totals(page, server, tmp_path):
    assert page.input_value("#terrain") == "switchback_hill"  # the page opens on the cone
    _set(page, "#battery", "0.0003")
    _click_map(page, *START)
    assert page.evaluate("window.hexcot.state.start") is not None
    assert _act(page, lambda: _click_map(page, *GOAL)) == "ready"
    page.wait_for_selector("#route-totals [data-key='energy_j']")
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["terrain"] == "switchback_hill" and sent["battery"] == {"capacity_wh": 0.0003}
    assert math.dist((sent["start"]["x"], sent["start"]["y"]), START) < 0.05  # within a cell of the click
    assert math.dist((sent["goal"]["x"], sent["goal"]["y"]), GOAL) < 0.05
    want = httpx.post(f"{server}/route", json=sent, timeout=30)
    assert want.status_code == 200, want.text
    want = want.json()
    shown = _shown(page, "#route-totals")
    for key in (
        "energy_j",
        "energy_wh",
        "distance_m",
        "duration_s",
        "mean_cot",
        "climb_m",
        "max_incline_rad",
        "max_cross_slope_rad",
        "battery.used_fraction",
        "battery.budget_j",
        "battery.remaining_j",
    ):
        exact = want
        for part in key.split("."):
            exact = exact[part]
        value, text = shown[key]
        assert value == exact, key  # the same query, the same deterministic search: the same float
        if key != "mean_cot":
            # 4 significant digits (3 for a percentage): within half a unit of the last digit shown
            assert _read(text) == pytest.approx(exact, rel=1e-3 if key.startswith("battery.used") else 5e-4), (
                key,
                text,
            )
    assert 0.85 < shown["energy_j"][0] < 0.95  # the README's 0.909 J up the switchback hill
    assert page.is_hidden("#message")
    _map_is_drawn(page)
    assert _inked(page, "#profile") > 0.02  # the chart's axes, labels and two lines
    # The profile's ground strip draws the planes under the segments: the same steepest incline and roll.
    assert float(page.get_attribute("#profile", "data-max-incline")) == pytest.approx(want["max_incline_rad"])
    assert float(page.get_attribute("#profile", "data-max-cross-slope")) == pytest.approx(want["max_cross_slope_rad"])

    with page.expect_download() as dl:
        page.click("#dl-route")
    assert json.loads(Path(dl.value.path()).read_text()) == want["geojson"]
    with page.expect_download() as dl:
        page.click("#dl-png")
    png = Path(dl.value.path()).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and Image.open(io.BytesIO(png)).size[0] >= DESKTOP["width"] // 2

    page.mouse.move(0, 0)  # no hover readout in the picture
    page.screenshot(path=str(tmp_path / "route-1280x800.png"))
    figure = os.environ.get("HEXCOT_WEB_FIGURE")
    if figure:
        page.screenshot(path=figure)


def test_no_route_and_bad_input_are_readable_messages(page, server, tmp_path):
    # A flat field cut in two by a wall of nodata, uploaded from the page.
    heights = np.zeros((20, 30))
    heights[:, 15] = np.nan
    upload = tmp_path / "walled.npy"
    np.save(upload, heights)
    page.click("#upload summary")
    page.set_input_files("#upload-file", str(upload))
    page.fill("#upload-form input[name='cell_size']", "0.05")
    assert _act(page, lambda: page.click("#upload-button")) == "ready"
    page.wait_for_function("() => window.hexcot.state.terrain.id.startsWith('walled-')")
    terrain_id = page.evaluate("window.hexcot.state.terrain.id")
    assert page.get_attribute("#message", "data-code") == "uploaded"

    _click_map(page, 0.2, 0.5)
    assert _act(page, lambda: _click_map(page, 1.3, 0.5)) == "error"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["terrain"] == terrain_id
    want = httpx.post(f"{server}/route", json=sent, timeout=30)
    assert want.status_code == 422 and want.json()["error"]["code"] == "no_route"
    message = page.locator("#message")
    assert message.is_visible() and message.get_attribute("data-code") == "no_route"
    assert "No route" in message.inner_text() and want.json()["error"]["message"] in message.inner_text()
    assert "no route for these points" in page.inner_text("#route-totals")
    _map_is_drawn(page)  # the message sits above the map; the map stays
    page.screenshot(path=str(tmp_path / "no-route.png"))

    # A goal on one of rubble's holes.
    rubble = load_terrain(BUNDLED_DIR / BUNDLED["rubble"])
    hole = tuple(int(v) for v in np.argwhere(~rubble.passable)[len(np.argwhere(~rubble.passable)) // 2])
    _select_terrain(page, "rubble")
    _click_map(page, 0.3, 0.3)
    assert _act(page, lambda: _click_map(page, *rubble.xy_of(*hole))) == "error"
    assert page.get_attribute("#message", "data-code") == "no_route"
    assert "impassable" in page.inner_text("#message")

    # A battery the service refuses: its rule, word for word.
    assert _act(page, lambda: _set(page, "#battery", "-1")) == "error"
    assert page.get_attribute("#message", "data-code") == "invalid_input"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["battery"] == {"capacity_wh": -1}
    want = httpx.post(f"{server}/route", json=sent, timeout=30).json()["error"]
    assert want["field"] == "battery.capacity_wh"
    assert page.inner_text("#message") == f"Invalid input {want['message']}"
    _map_is_drawn(page)


def test_range_mode_draws_both_areas_and_reports_them(page, server, tmp_path):
    _set(page, "#battery", "0.00004")
    page.check("input[name='mode'][value='range']")
    assert page.is_hidden("#pick") and page.is_visible("#range-results")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    page.wait_for_selector("#range-totals [data-key='round_trip.area_m2']")
    shown = _shown(page, "#range-totals")
    for prefix, attribute, round_trip in (
        ("one_way", "data-request-one-way", False),
        ("round_trip", "data-request-round-trip", True),
    ):
        sent = json.loads(page.get_attribute("#range-totals", attribute))
        assert sent["round_trip"] is round_trip and sent["raster"] == "png"
        want = httpx.post(f"{server}/range", json=sent, timeout=30).json()
        area, text = shown[f"{prefix}.area_m2"]
        assert area == want["area_m2"] > 0
        assert _read(text) == pytest.approx(want["area_m2"], rel=5e-4)
        # the page decoded the 16-bit PNG itself: every reachable cell, no more, is drawn
        assert shown[f"{prefix}.drawn_cells"][0] == want["reachable_cells"] > 0
        assert shown[f"{prefix}.farthest_m"][0] == want["farthest"]["distance_m"]
    assert shown["one_way.area_m2"][0] > shown["round_trip.area_m2"][0]  # coming back costs
    assert shown["budget_j"][0] == pytest.approx(0.144, rel=1e-12)
    _map_is_drawn(page)
    for which in ("one-way", "round-trip"):
        with page.expect_download() as dl:
            page.click(f"#dl-range-{which}")
        features = json.loads(Path(dl.value.path()).read_text())["features"]
        assert features[0]["properties"]["role"] == "reachable_area"
        assert features[0]["properties"]["round_trip"] is (which == "round-trip")
    page.screenshot(path=str(tmp_path / "range-1280x800.png"))


def test_a_robot_is_added_built_and_planned_for_from_the_page(page, server, tmp_path):
    # The picker lists GET /robots, the default robot picked, with its key parameters and its table's state.
    listing = httpx.get(f"{server}/robots", timeout=30).json()["data"]
    assert page.eval_on_selector_all("#robot option", "os => os.map(o => o.value)") == [r["id"] for r in listing]
    assert page.input_value("#robot") == "paper-30g"
    shown = _shown(page, "#robot-info")
    paper = listing[0]["key_parameters"]
    assert shown["robot.mass_kg"] == (paper["mass_kg"], "30.0 g")
    assert shown["robot.leg_length_m"][0] == paper["leg_length_m"]
    assert shown["robot.nominal_speed_mps"][0] == paper["nominal_speed_mps"]
    assert page.get_attribute("#robot-table", "data-state") == "ready" and page.inner_text("#robot-table") == "ready"

    # A parameter the service refuses: its message, word for word, and nothing added.
    page.click("#add-robot summary")
    page.fill("#robot-name", "web-scout")
    page.fill("#robot-params", '{"mass": -1}')
    assert _act(page, lambda: page.click("#robot-button")) == "error"
    assert page.get_attribute("#message", "data-code") == "invalid_input"
    want = httpx.post(f"{server}/robots", json={"name": "web-scout", "params": {"mass": -1}}, timeout=30)
    assert want.status_code == 422 and want.json()["error"]["field"] == "params.mass"
    assert want.json()["error"]["message"] in page.inner_text("#message")
    assert httpx.get(f"{server}/robots/web-scout", timeout=30).status_code == 404

    # A robot from a JSON file: its build's progress is shown until the table is ready, then it is picked.
    robot_file = tmp_path / "web-scout.json"
    robot_file.write_text(
        json.dumps({"name": "web-scout", "params": {"mass": 0.045, "freq": 12}, "description": "a file"})
    )
    page.fill("#robot-name", "")
    page.set_input_files("#robot-file", str(robot_file))
    page.wait_for_function("() => document.getElementById('robot-params').value.includes('0.045')")
    page.evaluate(
        """() => { window.buildStates = [];
        new MutationObserver(() => window.buildStates.push(document.getElementById('robot-status').dataset.state))
          .observe(document.getElementById('robot-status'), {attributes: true, childList: true}); }"""
    )
    assert _act(page, lambda: page.click("#robot-button")) == "ready"
    states = page.evaluate("window.buildStates")
    assert states[-1] == "ready" and {"queued", "building"} & set(states), states
    assert page.get_attribute("#message", "data-code") == "robot_ready"
    assert page.input_value("#robot") == "web-scout"
    shown = _shown(page, "#robot-info")
    assert shown["robot.mass_kg"] == (0.045, "45.0 g") and page.get_attribute("#robot-table", "data-state") == "ready"
    robot = httpx.get(f"{server}/robots/web-scout", timeout=30).json()
    assert robot["description"] == "a file" and robot["table"] == {"state": "ready"}

    # Routes and ranges are asked for the picked robot, and show what the service answers for it.
    _click_map(page, *START)
    assert _act(page, lambda: _click_map(page, *GOAL)) == "ready"
    page.wait_for_selector("#route-totals [data-key='energy_j']")
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["robot"] == "web-scout"
    want = httpx.post(f"{server}/route", json=sent, timeout=30).json()
    assert want["robot"] == "web-scout"
    assert _shown(page, "#route-totals")["energy_j"][0] == want["energy_j"]
    paper_route = httpx.post(f"{server}/route", json={**sent, "robot": "paper-30g"}, timeout=30).json()
    assert paper_route["energy_j"] != want["energy_j"]  # another robot, another route cost
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    assert json.loads(page.get_attribute("#range-totals", "data-request-one-way"))["robot"] == "web-scout"
    page.screenshot(path=str(tmp_path / "robot-1280x800.png"))

    # Back to the default robot: the next request names it.
    page.check("input[name='mode'][value='route']")
    assert _act(page, lambda: page.select_option("#robot", "paper-30g")) == "ready"
    assert json.loads(page.get_attribute("#route-totals", "data-request"))["robot"] == "paper-30g"


def test_a_phone_width_window_fits_without_horizontal_scrolling(page, tmp_path):
    page.set_viewport_size(PHONE)
    page.evaluate("new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")  # re-laid out
    _click_map(page, *START)
    assert _act(page, lambda: _click_map(page, *GOAL)) == "ready"
    widths = page.evaluate("[document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth]")
    assert max(widths[:2]) <= widths[2] == PHONE["width"], widths
    boxes = {sel: page.locator(sel).bounding_box() for sel in ("#map-wrap", ".results", ".controls")}
    for sel, box in boxes.items():
        assert box["x"] >= 0 and box["x"] + box["width"] <= PHONE["width"] + 0.5, (sel, box)
    assert boxes["#map-wrap"]["height"] > 200  # the map keeps its (square) shape
    # the map, then the settings, then the results (issue 23: the settings came after all the results)
    assert boxes["#map-wrap"]["y"] + boxes["#map-wrap"]["height"] <= boxes[".controls"]["y"] <= boxes[".results"]["y"]
    _map_is_drawn(page)
    page.screenshot(path=str(tmp_path / "route-390x844.png"), full_page=True)


# --------------------------------------------------------------------------------------------------------------
# Zoom and pan, the hover readouts, typed points, the profile's hover, the overlaps (issue 13)


def _view(tab) -> dict:
    return tab.evaluate("window.hexcot.view()")


def _frame(tab) -> None:
    """Wait for the next frame (resize observers and redraws have run)."""
    tab.evaluate("new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")


def _client_of(tab, x: float, y: float) -> tuple[float, float]:
    """The page point of map coordinates (x, y) [m], from the view the page reports (its drawn transform); the map
    scrolled into view first (on a phone the settings and the results lie below it)."""
    tab.evaluate("document.getElementById('map').scrollIntoView({block: 'nearest'})")
    v = _view(tab)
    box = tab.locator("#map").bounding_box()
    return box["x"] + v["ox"] + (x - v["xmin"]) * v["s"], box["y"] + v["oy"] + (v["ymax"] - y) * v["s"]


def _drag(tab, dx: float, dy: float) -> None:
    """Drag the map by (dx, dy) [css px] from its centre, with the mouse."""
    box = tab.locator("#map").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    tab.mouse.move(x, y)
    tab.mouse.down()
    tab.mouse.move(x + dx, y + dy, steps=5)
    tab.mouse.up()


def _into_view(tab, x: float, y: float) -> None:
    """Drag the map so that map point (x, y) [m] lies a little left of the map's centre."""
    box = tab.locator("#map").bounding_box()
    cx, cy = _client_of(tab, x, y)
    _drag(tab, box["x"] + 0.4 * box["width"] - cx, box["y"] + 0.5 * box["height"] - cy)


def _intersect(a: dict, b: dict) -> bool:
    across = a["x"] < b["x"] + b["w"] and b["x"] < a["x"] + a["w"]
    return across and a["y"] < b["y"] + b["h"] and b["y"] < a["y"] + a["h"]


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_zoom_and_pan_by_wheel_drag_buttons_and_keys_and_a_click_picks_the_right_cell(page, viewport):
    page.set_viewport_size(viewport)
    _frame(page)
    terrain = load_terrain(BUNDLED_DIR / BUNDLED["switchback_hill"])
    assert _view(page)["k"] == 1
    # The wheel zooms about the cursor: the point under it stays under it.
    cx, cy = (round(v) for v in _client_of(page, 0.6, 3.1))  # whole pixels: what the mouse events carry
    anchor = page.evaluate("([x, y]) => window.hexcot.toMap(x, y)", [cx, cy])
    anchor = (anchor["x"], anchor["y"])
    page.mouse.move(cx, cy)
    page.mouse.wheel(0, -300)
    page.wait_for_function("() => window.hexcot.view().k > 2")
    here = page.evaluate("([x, y]) => window.hexcot.toMap(x, y)", [cx, cy])
    assert math.dist((here["x"], here["y"]), anchor) < 1e-6
    assert float(page.get_attribute("#map", "data-zoom")) == pytest.approx(math.e, rel=1e-6)
    # The buttons: in by 1.5, out by 1.5.
    k = _view(page)["k"]
    page.click("#zoom-in")
    assert _view(page)["k"] == pytest.approx(1.5 * k)
    page.click("#zoom-out")
    assert _view(page)["k"] == pytest.approx(k)
    # A drag pans by what the mouse moved, and sets no point.
    before = _view(page)
    box = page.locator("#map").bounding_box()
    _drag(page, 30, 20)
    after = _view(page)
    assert (after["tx"] - before["tx"], after["ty"] - before["ty"]) == pytest.approx((30, 20))
    assert page.evaluate("window.hexcot.state.start") is None
    # The keyboard, with the map focused: + zooms in, an arrow pans, - zooms out.
    page.focus("#map")
    page.keyboard.press("+")
    assert _view(page)["k"] == pytest.approx(1.5 * k)
    before = _view(page)
    page.keyboard.press("ArrowLeft")
    assert _view(page)["tx"] > before["tx"] and _view(page)["ty"] == before["ty"]
    page.keyboard.press("ArrowUp")
    assert _view(page)["ty"] > before["ty"]
    # Zoomed in and panned, a click still picks the cell under the mouse, and its marker is drawn there.
    _into_view(page, *START)
    view = _view(page)
    assert view["k"] > 3
    cx, cy = _client_of(page, *START)
    assert box["x"] < cx < box["x"] + box["width"] and box["y"] < cy < box["y"] + box["height"]
    page.mouse.click(cx, cy)
    start = page.evaluate("window.hexcot.state.start")
    assert math.dist((start["x"], start["y"]), START) < 0.01 / view["k"] + 0.001  # a hundredth of a cell at most
    assert tuple(terrain.cell_of(start["x"], start["y"])) == tuple(terrain.cell_of(*START))
    # the marker (green, #2ca02c) is drawn where the mouse clicked: the overlays follow the view
    dpr = page.evaluate("window.devicePixelRatio")
    rgba = page.eval_on_selector(
        "#map",
        "(c, [x, y]) => Array.from(c.getContext('2d').getImageData(x, y, 1, 1).data)",
        [int((cx - box["x"]) * dpr), int((cy - box["y"]) * dpr)],
    )
    assert rgba[:3] == [0x2C, 0xA0, 0x2C], rgba
    # The goal after more zoom: the route request names the clicked cells.
    page.keyboard.press("-")
    _into_view(page, *GOAL)
    cx, cy = _client_of(page, *GOAL)
    assert _act(page, lambda: page.mouse.click(cx, cy)) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert tuple(terrain.cell_of(sent["goal"]["x"], sent["goal"]["y"])) == tuple(terrain.cell_of(*GOAL))
    assert tuple(terrain.cell_of(sent["start"]["x"], sent["start"]["y"])) == tuple(terrain.cell_of(*START))
    # 0 shows the whole terrain again; so does the reset button.
    page.keyboard.press("0")
    assert _view(page) | {"k": 1, "tx": 0, "ty": 0} == _view(page)
    page.click("#zoom-in")
    page.click("#zoom-reset")
    assert _view(page)["k"] == 1


def test_the_readout_shows_the_cell_its_height_and_lon_lat_on_a_utm_terrain(page):
    from rasterio.warp import transform

    _select_terrain(page, "jacksboro")
    page.wait_for_function("() => document.getElementById('readout').dataset.heights === 'jacksboro'")
    terrain = load_terrain(BUNDLED_DIR / BUNDLED["jacksboro"])
    heights = httpx.get(f"{page.url.split('/?')[0].rstrip('/')}/terrains/jacksboro/heights", timeout=30).json()
    page.click("#zoom-in")  # the readout follows the view too
    for row, col in ((170, 160), (200, 190), (220, 210)):  # near the middle, in view zoomed in
        x, y = terrain.xy_of(row, col)
        page.mouse.move(*_client_of(page, x, y))
        data = page.eval_on_selector("#readout", "e => ({...e.dataset, text: e.textContent})")
        assert (int(data["row"]), int(data["col"])) == (row, col)
        assert float(data["height"]) == pytest.approx(terrain.heights[row, col], abs=0.5 * heights["level_m"] + 1e-9)
        (lon,), (lat,) = transform("EPSG:32616", "EPSG:4326", [float(data["x"])], [float(data["y"])])
        assert abs(float(data["lon"]) - lon) < 1e-6 and abs(float(data["lat"]) - lat) < 1e-6
        assert f"lon {float(data['lon']):.6f}°" in data["text"] and " m" in data["text"]
        shown = re.search(r"height ([0-9.]+ m)", data["text"]).group(1)
        assert _read(shown) == pytest.approx(terrain.heights[row, col], rel=5e-4)  # 4 digits, in metres
    # The page's own UTM against PROJ's, over the zone and both hemispheres: within 1e-6 degrees both ways.
    for crs, xs, ys in (
        ("EPSG:32616", [166000.0, 500000.0, 730939.2, 833000.0], [1000.0, 4036590.4, 4069226.2, 9300000.0]),
        ("EPSG:32733", [200000.0, 417714.0, 650000.0, 800000.0], [1200000.0, 7511608.5, 9000000.0, 9999000.0]),
    ):
        lons, lats = transform(crs, "EPSG:4326", xs, ys)
        for x, y, lon, lat in zip(xs, ys, lons, lats, strict=True):
            got = page.evaluate("([x, y, crs]) => window.hexcot.utmToLonLat(x, y, crs)", [x, y, crs])
            assert abs(got[0] - lon) < 1e-6 and abs(got[1] - lat) < 1e-6, (crs, x, y, got, lon, lat)
            back = page.evaluate("([lon, lat, crs]) => window.hexcot.lonLatToUtm(lon, lat, crs)", [lon, lat, crs])
            assert math.dist(back, (x, y)) < 1e-3, (crs, x, y, back)


def test_the_readout_shows_the_energy_to_reach_in_range_mode(page, server):
    _set(page, "#battery", "0.00004")
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    sent = json.loads(page.get_attribute("#range-totals", "data-request-one-way"))
    want = httpx.post(f"{server}/range", json={**sent, "raster": "array"}, timeout=30).json()
    png = httpx.post(f"{server}/range", json=sent, timeout=30).json()["raster"]
    energy = want["raster"]["energy_to_reach_j"]
    terrain = load_terrain(BUNDLED_DIR / BUNDLED["switchback_hill"])
    page.wait_for_function("() => document.getElementById('readout').dataset.heights === 'switchback_hill'")
    inside = [(r, c) for r, line in enumerate(energy) for c, v in enumerate(line) if v is not None and v > 0]
    for row, col in (inside[len(inside) // 3], inside[2 * len(inside) // 3]):
        page.mouse.move(*_client_of(page, *terrain.xy_of(row, col)))
        data = page.eval_on_selector("#readout", "e => ({...e.dataset, text: e.textContent})")
        assert (int(data["row"]), int(data["col"])) == (row, col)
        # the PNG raster's level: within half a level of the exact energy
        assert float(data["energy"]) == pytest.approx(energy[row][col], abs=0.5 * png["level_j"] * (1 + 1e-9))
        assert "J to get here" in data["text"] and "height" in data["text"]
        assert "lon" not in data and "lon" not in data["text"]  # switchback_hill has no CRS
    outside = next((r, c) for r, line in enumerate(energy) for c, v in enumerate(line) if v is None)
    page.mouse.move(*_client_of(page, *terrain.xy_of(*outside)))
    assert "out of range" in page.inner_text("#readout")
    assert page.get_attribute("#readout", "data-energy") is None


def test_typed_points_plan_a_route_and_bad_ones_are_refused(page, server):
    from rasterio.warp import transform

    assert page.is_hidden("#point-kind option[value='lonlat']")  # switchback_hill has no CRS
    page.fill("#start-input", f"{START[0]}, {START[1]}")
    page.fill("#goal-input", f"{GOAL[0]} {GOAL[1]}")
    assert _act(page, lambda: page.click("#points-button")) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["start"] == {"x": START[0], "y": START[1]} and sent["goal"] == {"x": GOAL[0], "y": GOAL[1]}
    assert _shown(page, "#route-totals")["energy_j"][0] == httpx.post(f"{server}/route", json=sent).json()["energy_j"]
    # Picked on the map, a point is shown in the inputs; as row, col too.
    _click_map(page, 1.0, 1.0)
    picked = page.evaluate("window.hexcot.state.start")
    assert page.input_value("#start-input") == f"{picked['x']:g}, {picked['y']:g}"
    page.select_option("#point-kind", "rowcol")
    terrain = load_terrain(BUNDLED_DIR / BUNDLED["switchback_hill"])
    assert page.input_value("#start-input") == "{}, {}".format(*terrain.cell_of(1.0, 1.0))
    page.fill("#start-input", "10, 20")
    page.fill("#goal-input", "60,60")
    assert _act(page, lambda: page.click("#points-button")) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["start"] == {"row": 10, "col": 20} and sent["goal"] == {"row": 60, "col": 60}
    # Typed mistakes: a visible message naming the point and the rule; nothing is asked.
    for kind, text, words in (
        ("rowcol", "abc", "start: give two numbers, 'row, col' (got 'abc')"),
        ("rowcol", "10, 500", "start: (row 10, col 500) is outside the terrain (rows 0 – 120, cols 0 – 120)"),
        ("rowcol", "1.5, 2", "start: row and col are whole cell numbers"),
        ("xy", "7, 1", "start: (x 7, y 1) m is outside the terrain (x -0.025 – 6.025 m, y -0.025 – 6.025 m)"),
        ("xy", "1, 2, 3", "start: give two numbers"),
    ):
        page.select_option("#point-kind", kind)
        page.fill("#start-input", text)
        seq = _settled(page)
        page.click("#points-button")
        assert page.is_visible("#points-message")
        assert words in page.inner_text("#points-message"), page.inner_text("#points-message")
        assert _settled(page) == seq and page.evaluate("window.hexcot.state.start") == {"row": 10, "col": 20}
    # lon, lat on a UTM terrain: converted to the terrain's metres in the page, then planned.
    _select_terrain(page, "jacksboro")
    jacksboro = load_terrain(BUNDLED_DIR / BUNDLED["jacksboro"])
    a, b = jacksboro.xy_of(100, 100), jacksboro.xy_of(140, 150)
    lons, lats = transform("EPSG:32616", "EPSG:4326", [a[0], b[0]], [a[1], b[1]])
    page.select_option("#point-kind", "lonlat")
    page.fill("#start-input", f"{lons[0]:.9f}, {lats[0]:.9f}")
    page.fill("#goal-input", f"{lons[1]:.9f}, {lats[1]:.9f}")
    assert page.is_hidden("#points-message")
    assert _act(page, lambda: page.click("#points-button")) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    cell = jacksboro.cell_size[0]
    for which, want, rc in (("start", a, (100, 100)), ("goal", b, (140, 150))):
        got = (sent[which]["x"], sent[which]["y"])
        assert math.dist(got, want) < 0.01 * cell  # rounded to a hundredth of a cell, as a click is
        assert tuple(jacksboro.cell_of(*got)) == rc
    page.fill("#start-input", "10, 50")
    page.click("#points-button")
    assert "start: (lon 10, lat 50) is outside the terrain" in page.inner_text("#points-message")


def test_the_profile_shows_what_is_under_the_pointer_and_readable_units(page, server):
    for terrain_id, start, goal, unit in (
        ("switchback_hill", {"x": START[0], "y": START[1]}, {"x": GOAL[0], "y": GOAL[1]}, "m"),
        ("jacksboro", {"row": 10, "col": 10}, {"row": 380, "col": 360}, "km"),
    ):
        if terrain_id != "switchback_hill":
            _select_terrain(page, terrain_id)
        page.select_option("#point-kind", "rowcol" if "row" in start else "xy")
        page.fill("#start-input", ", ".join(str(v) for v in start.values()))
        page.fill("#goal-input", ", ".join(str(v) for v in goal.values()))
        assert _act(page, lambda: page.click("#points-button")) == "ready"
        sent = json.loads(page.get_attribute("#route-totals", "data-request"))
        profile = httpx.post(f"{server}/route", json=sent, timeout=60).json()["profile"]
        ticks = json.loads(page.get_attribute("#profile", "data-x-ticks"))
        assert len(ticks) >= 2 and ticks[0] == "0", ticks
        for tick in ticks[1:]:
            number, got = tick.split(" ")
            assert got == unit and 0 < float(number) < 1000, ticks  # "12 km", never "12000 m"
        assert page.get_attribute("#profile", "data-e-unit").endswith("J")
        box = page.locator("#profile").bounding_box()
        for i in (len(profile["distance_m"]) // 3, len(profile["distance_m"]) - 1):
            x = page.evaluate("d => window.hexcot.profileClientX(d)", profile["distance_m"][i])
            page.mouse.move(x, box["y"] + box["height"] / 2)
            data = page.eval_on_selector("#profile-readout", "e => ({...e.dataset, text: e.textContent})")
            # the vertex under the pointer: i, or a neighbour drawn within the same pixel (a short last segment)
            got = int(data["index"])
            if got != i:
                x_got = page.evaluate("d => window.hexcot.profileClientX(d)", profile["distance_m"][got])
                assert abs(got - i) == 1 and abs(x_got - x) < 1.0, (got, i, x_got, x)
                i = got
            assert float(data["distance"]) == profile["distance_m"][i]
            assert float(data["height"]) == profile["z_m"][i]
            assert float(data["energy"]) == profile["energy_j"][i]
            assert float(data["slope"]) == profile["segment_slope_rad"][min(i, len(profile["segment_slope_rad"]) - 1)]
            along = data["text"].split(" along")[0]
            assert along.endswith(f" {unit}") and _read(along) == pytest.approx(profile["distance_m"][i], rel=5e-4)
            assert "height" in data["text"] and "rad" in data["text"] and "J used so far" in data["text"]
        page.mouse.move(0, 0)
        assert page.inner_text("#profile-readout") == ""


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_title_legend_and_markers_do_not_overlap(page, viewport, tmp_path):
    page.set_viewport_size(viewport)
    _frame(page)
    _set(page, "#battery", "0.00004")
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, 3.0, 1.0)) == "ready"
    boxes = page.evaluate("window.hexcot.boxes()")
    legend, title, scale = boxes["legend"], boxes["title"], boxes["scale"]
    assert legend and title and "range on" in title["text"]
    assert not _intersect(title, legend) and not _intersect(legend, scale) and not _intersect(title, scale)
    width = page.locator("#map").bounding_box()["width"]
    for box in (legend, title):
        assert 0 <= box["x"] and box["x"] + box["w"] <= width
    # The farthest point moved (by panning) to where the legend would sit: the legend goes elsewhere.
    map_box = page.locator("#map").bounding_box()
    far = next(b for b in boxes["markers"] if b["name"] == "farthest one way")
    page.mouse.move(map_box["x"] + far["x"] + far["w"] / 2, map_box["y"] + far["y"] + far["h"] / 2)
    page.mouse.wheel(0, -600)  # zoomed in about it: it stays in view, and the view can be panned far
    page.wait_for_function("() => window.hexcot.view().k > 5")
    far = next(b for b in page.evaluate("window.hexcot.boxes()")["markers"] if b["name"] == "farthest one way")
    # the top right corner's middle (below the title's strip)
    target = (map_box["width"] - 10 - 0.5 * legend["w"], legend["y"] + 0.5 * legend["h"])
    _drag(page, target[0] - (far["x"] + far["w"] / 2), target[1] - (far["y"] + far["h"] / 2))
    boxes = page.evaluate("window.hexcot.boxes()")
    far = next(b for b in boxes["markers"] if b["name"] == "farthest one way")
    top_right = {"x": map_box["width"] - 10 - legend["w"], "y": legend["y"], "w": legend["w"], "h": legend["h"]}
    assert _intersect(far, top_right)  # the legend's usual place is taken
    for marker in boxes["markers"]:
        assert not _intersect(boxes["legend"], marker), (boxes["legend"], marker)
        if boxes["title"]:
            assert not _intersect(boxes["title"], marker), (boxes["title"], marker)
    assert not _intersect(boxes["legend"], boxes["scale"])
    if boxes["title"]:
        assert not _intersect(boxes["title"], boxes["legend"])
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"range-moved-legend-{viewport['width']}.png"), full_page=True)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_a_bad_upload_names_the_file_once(page, tmp_path, viewport):
    page.set_viewport_size(viewport)
    bad = tmp_path / "not-a-dem.tif"
    bad.write_bytes(b"this is no TIFF")
    page.click("#upload summary")
    page.set_input_files("#upload-file", str(bad))
    assert _act(page, lambda: page.click("#upload-button")) == "error"
    text = page.inner_text("#message")
    assert page.get_attribute("#message", "data-code") == "bad_terrain"
    assert text.count("not-a-dem.tif") == 1, text
    assert page.locator("#message").is_visible()


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_an_unknown_terrain_in_the_address_is_said_and_the_default_shown(page, server, viewport):
    # Without a token file (this server) the unknown id gets the server's 404 page saying so, with a link to the
    # page (api/routes/web.py; with a token file the page opens and its script says so over the default terrain).
    page.set_viewport_size(viewport)
    answer = page.goto(f"{server}/?terrain=does-not-exist")
    assert answer is not None and answer.status == 404
    assert page.get_attribute("#message", "data-code") == "not_found"
    assert "does-not-exist" in page.inner_text("#message") and page.locator("#message").is_visible()
    page.problems[:] = [p for p in page.problems if "status of 404" not in p]  # the 404 page itself, as expected
    page.click("a[href='/']")
    page.wait_for_function(
        "() => window.hexcot && window.hexcot.state.terrain && document.body.dataset.state !== 'busy'"
    )
    assert page.input_value("#terrain") == "switchback_hill"
    _map_is_drawn(page)


# --------------------------------------------------------------------------------------------------------------
# Mission mode (issue 15): a start and waypoints clicked on the map, POST /mission, the legs numbered on the map

# Three waypoints on the switchback hill, A the summit: the best tour with return visits B first, then A, then C.
MISSION = [(3.0, 3.0), (1.0, 5.0), (5.0, 1.0)]


def _mission_clicked(tab, start, waypoints) -> None:
    """Mission mode, the start and then each waypoint set by a real click."""
    tab.check("input[name='mode'][value='mission']")
    assert tab.is_checked("input[name='pick'][value='start']") and tab.is_disabled("#mission-plan")
    _click_map(tab, *start)
    assert tab.is_checked("input[name='pick'][value='waypoint']")  # then each click adds a waypoint
    for point in waypoints:
        _click_map(tab, *point)
    assert tab.evaluate("window.hexcot.state.waypoints.length") == len(waypoints)


def _plan_mission(tab) -> tuple[str, dict]:
    """Press Plan mission: the page's state when done and the request body it sent."""
    done = _act(tab, lambda: tab.click("#mission-plan"))
    return done, json.loads(tab.get_attribute("#mission-totals", "data-request"))


def _waypoint_markers(tab) -> dict[str, dict]:
    """The waypoints' markers drawn on the map, by their letter."""
    markers = tab.evaluate("window.hexcot.boxes()")["markers"]
    return {b["name"].split(" ")[1]: b for b in markers if b["name"].startswith("waypoint ")}


def _segments(tab) -> list[dict]:
    return tab.eval_on_selector_all(
        "#battery-bar .leg", "els => els.map(e => ({...e.dataset, width: e.getBoundingClientRect().width}))"
    )


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_a_mission_of_clicked_waypoints_shows_the_services_order_totals_and_legs(page, server, viewport, tmp_path):
    page.set_viewport_size(viewport)
    _frame(page)
    _set(page, "#battery", "0.001")
    _mission_clicked(page, START, MISSION)
    assert page.is_visible("#mission-results") and page.is_hidden("#route-results")
    tags = page.eval_on_selector_all("#waypoint-list .wp-tag", "els => els.map(e => e.textContent)")
    assert tags == ["A", "B", "C"]
    assert page.is_checked("#mission-best") and page.is_checked("#mission-return")  # best order, back to the start
    done, sent = _plan_mission(page)
    assert done == "ready"
    assert sent["order"] == "best" and sent["return_to_start"] is True and sent["battery"] == {"capacity_wh": 0.001}
    assert math.dist((sent["start"]["x"], sent["start"]["y"]), START) < 0.05
    for got, clicked in zip(sent["waypoints"], MISSION, strict=True):
        assert math.dist((got["x"], got["y"]), clicked) < 0.05  # within a cell of the click
    want = httpx.post(f"{server}/mission", json=sent, timeout=30)
    assert want.status_code == 200, want.text
    want = want.json()
    assert want["order"] == [2, 0, 1] and want["order_method"] == "held-karp" and not want["dropped"]
    # The order and the totals: exactly the answer's.
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == want["order"]
    assert page.inner_text("#mission-order") == "start → C → A → B → start"
    assert want["battery"]  # so the battery's totals are checked too
    _assert_mission_totals(page, want)
    # The map: the waypoints numbered in visiting order, one numbered line per leg.
    markers = _waypoint_markers(page)
    assert {k: b["visit"] for k, b in markers.items()} == {"ABC"[i]: n + 1 for n, i in enumerate(want["order"])}
    assert [b["name"] for b in page.evaluate("window.hexcot.boxes()")["legs"]] == ["leg 1", "leg 2", "leg 3", "leg 4"]
    _map_is_drawn(page)
    # The legs table and the battery bar: a row and a segment per leg, with the battery left after each.
    legs = _shown(page, "#mission-legs")
    for i, leg in enumerate(want["legs"]):
        assert legs[f"legs.{i}.energy_j"][0] == leg["energy_j"]
        assert legs[f"legs.{i}.battery_left_j"][0] == leg["battery_left_j"]
    segments = _segments(page)
    assert [s["leg"] for s in segments] == [str(leg["leg"]) for leg in want["legs"]]
    assert [float(s["left"]) for s in segments] == [leg["battery_left_j"] for leg in want["legs"]]
    assert float(page.get_attribute("#battery-bar .rest", "data-left")) == want["battery"]["left_j"]
    bar = page.locator("#battery-bar").bounding_box()
    longest = max(range(len(segments)), key=lambda i: want["legs"][i]["energy_j"])  # the climb to the summit
    assert segments[longest]["width"] == pytest.approx(
        bar["width"] * want["legs"][longest]["energy_j"] / want["battery"]["budget_j"], abs=2
    )
    assert all(s["width"] >= 3 for s in segments)  # even a tiny leg shows
    with page.expect_download() as dl:
        page.click("#dl-mission")
    assert json.loads(Path(dl.value.path()).read_text()) == want["geojson"]
    if viewport is PHONE:
        widths = page.evaluate("[document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth]")
        assert max(widths[:2]) <= widths[2] == PHONE["width"], widths
        for sel in ("#mission-results", "#battery-bar", "#mission-legs", "#waypoint-list"):
            box = page.locator(sel).bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= PHONE["width"] + 0.5, (sel, box)
        assert page.locator("#map-wrap").bounding_box()["y"] < page.locator("#mission-results").bounding_box()["y"]
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"mission-{viewport['width']}.png"), full_page=True)

    # The given order: the plan leaves the page until it is asked again; then the legs go as listed.
    page.uncheck("#mission-best")
    assert "Plan mission again" in page.inner_text("#mission-totals")
    assert page.evaluate("window.hexcot.boxes()")["legs"] == [] and page.is_hidden("#mission-legs")
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["order"] == "given"
    given = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == given["order"] == [0, 1, 2]
    assert _shown(page, "#mission-totals")["energy_j"][0] == given["energy_j"] > want["energy_j"]
    assert len(_segments(page)) == len(given["legs"]) == 4


def test_a_waypoint_is_dragged_and_waypoints_are_removed_three_ways(page, server):
    _mission_clicked(page, START, [*MISSION, (1.0, 1.0)])
    done, before = _plan_mission(page)
    assert done == "ready"
    # Zoomed in about B, drag B from (1, 5) to (2, 5): B moves, the map does not pan, no waypoint is added.
    legs_at_1 = page.evaluate("window.hexcot.boxes()")["legs"]
    x0, y0 = (round(v) for v in _client_of(page, 1.0, 5.0))
    page.mouse.move(x0, y0)
    page.mouse.wheel(0, -300)
    page.wait_for_function("() => window.hexcot.view().k > 2")
    legs_zoomed = page.evaluate("window.hexcot.boxes()")["legs"]
    assert len(legs_zoomed) == len(legs_at_1) and legs_zoomed != legs_at_1  # the legs follow the view
    view = _view(page)
    x1, y1 = _client_of(page, 2.0, 5.0)
    page.mouse.down()
    page.mouse.move(x1, y1, steps=6)
    page.mouse.up()
    assert _view(page) == view
    waypoints = page.evaluate("window.hexcot.state.waypoints")
    assert len(waypoints) == 4 and math.dist((waypoints[1]["x"], waypoints[1]["y"]), (2.0, 5.0)) < 0.05
    assert waypoints[0] == before["waypoints"][0] and waypoints[2:] == before["waypoints"][2:]
    assert page.evaluate("window.hexcot.boxes()")["legs"] == []  # the old plan is off the map
    assert "Plan mission again" in page.inner_text("#mission-totals")
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["waypoints"] == waypoints and sent["waypoints"][1] != before["waypoints"][1]
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == want["order"]
    assert _shown(page, "#mission-totals")["energy_j"][0] == want["energy_j"]
    box = page.locator("#map").bounding_box()
    marker = _waypoint_markers(page)["B"]  # drawn where it was dropped, at this zoom: its disc's centre
    assert math.dist((box["x"] + marker["x"] + 11, box["y"] + marker["y"] + 11), (x1, y1)) < 1.5
    page.click("#zoom-reset")

    # Remove: A by shift-click, then (5, 1) by right-click, then (1, 1) by its button in the list.
    page.keyboard.down("Shift")
    page.mouse.click(*_client_of(page, *MISSION[0]))
    page.keyboard.up("Shift")
    assert page.evaluate("window.hexcot.state.waypoints") == waypoints[1:]
    page.mouse.click(*_client_of(page, *MISSION[2]), button="right")
    assert page.evaluate("window.hexcot.state.waypoints") == [waypoints[1], waypoints[3]]
    assert page.get_attribute("#waypoint-list li[data-index='1'] .wp-remove", "aria-label") == "remove waypoint B"
    page.click("#waypoint-list li[data-index='1'] .wp-remove")
    assert page.evaluate("window.hexcot.state.waypoints") == [waypoints[1]]
    page.mouse.click(*_client_of(page, waypoints[1]["x"], waypoints[1]["y"]))  # a click on a waypoint adds none
    assert page.evaluate("window.hexcot.state.waypoints") == [waypoints[1]]
    assert list(_waypoint_markers(page)) == ["A"]
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["waypoints"] == [waypoints[1]]
    assert page.inner_text("#mission-order") == "start → A → start" and len(_segments(page)) == 2


def test_a_battery_too_small_for_every_waypoint_shows_the_dropped_one_and_why(page, server, tmp_path):
    _set(page, "#battery", "0.0002")  # 0.72 J: not enough for the climb to the summit (A) and back
    _mission_clicked(page, START, MISSION)
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["battery"] == {"capacity_wh": 0.0002}
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    assert [d["index"] for d in want["dropped"]] == [0] and want["visited"] == 2
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == want["order"]
    assert page.inner_text("#mission-order") == "start → " + " → ".join("ABC"[i] for i in want["order"]) + " → start"
    # A is greyed in the list and on the map, and listed as dropped with the service's reason.
    assert page.get_attribute("#waypoint-list li[data-index='0']", "data-status") == "dropped"
    assert page.inner_text("#waypoint-list li[data-index='0'] .wp-status") == "dropped"
    markers = _waypoint_markers(page)
    assert markers["A"]["dropped"] is True and markers["A"]["visit"] is None
    assert [markers[k]["visit"] for k in "BC"] == [want["order"].index(i) + 1 for i in (1, 2)]
    assert page.is_visible("#mission-dropped")
    dropped = page.locator("#mission-dropped li")
    assert dropped.count() == 1 and dropped.get_attribute("data-index") == "0"
    assert want["dropped"][0]["reason"] in dropped.inner_text() and "cannot cover" in want["dropped"][0]["reason"]
    assert dropped.inner_text().startswith("A ")
    # The battery bar: one segment per leg, with what is left after each.
    segments = _segments(page)
    assert len(segments) == len(want["legs"]) == 3
    assert [float(s["left"]) for s in segments] == [leg["battery_left_j"] for leg in want["legs"]]
    assert _shown(page, "#mission-totals")["battery.left_j"][0] == want["battery"]["left_j"]
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / "mission-dropped.png"))


def test_a_mission_error_names_the_waypoint(page, server, tmp_path):
    rubble = load_terrain(BUNDLED_DIR / BUNDLED["rubble"])
    holes = np.argwhere(~rubble.passable)
    hole = tuple(int(v) for v in holes[len(holes) // 2])
    _select_terrain(page, "rubble")
    _mission_clicked(page, (0.3, 0.3), [(1.0, 1.0), rubble.xy_of(*hole)])
    done, sent = _plan_mission(page)
    assert done == "error"
    want = httpx.post(f"{server}/mission", json=sent, timeout=30)
    assert want.status_code == 422 and want.json()["error"]["field"] == "waypoints[1]"
    want = want.json()["error"]
    assert page.get_attribute("#message", "data-code") == want["code"] == "no_route"
    assert want["message"].startswith("'waypoints[1]': ")  # named by the service: the page adds only the letter
    title = "No route: a waypoint is on an impassable cell."
    assert page.inner_text("#message") == f"{title} waypoint B: {want['message']}"
    assert page.get_attribute("#waypoint-list li[data-index='1']", "data-error") == "true"
    assert page.get_attribute("#waypoint-list li[data-index='0']", "data-error") is None
    assert _waypoint_markers(page)["B"]["error"] is True
    page.screenshot(path=str(tmp_path / "mission-error.png"))
    # B removed: the message, which named a letter another waypoint may take, goes with it. A waypoint typed on
    # A's cell is refused as a duplicate, naming it (B again).
    page.click("#waypoint-list li[data-index='1'] .wp-remove")
    assert page.is_hidden("#message") and page.locator("#waypoint-list li[data-error]").count() == 0
    page.fill("#waypoint-input", "1, 1")
    page.click("#points-button")
    assert page.is_hidden("#points-message")
    assert page.evaluate("window.hexcot.state.waypoints")[1] == {"x": 1, "y": 1}
    done, sent = _plan_mission(page)
    assert done == "error"
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()["error"]
    assert want["code"] == "invalid_input" and want["field"] == "waypoints[1]"
    assert page.inner_text("#message") == f"Invalid input waypoint B (waypoints[1]): {want['message']}"
    assert page.get_attribute("#waypoint-list li[data-index='1']", "data-error") == "true"


# --------------------------------------------------------------------------------------------------------------
# Missions: an end point, priorities, the battery's usable fraction and efficiency

END = (5.5, 5.5)  # "end here": north-east of the hill, away from the start


def test_the_battery_fractions_show_the_services_defaults_and_bounds(client):
    """The page's usable fraction and efficiency start at the service's defaults, with its bounds as the inputs'
    range (the page sends a fraction only when it differs from that default)."""
    schema = client.get("/openapi.json").json()["components"]["schemas"]["BatterySpec"]["properties"]
    html = (STATIC_DIR / "index.html").read_text(encoding="utf-8")
    for name in ("usable_fraction", "efficiency"):
        tag = re.search(rf'<input id="{name}"[^>]*>', html, flags=re.S)
        assert tag, name
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', tag.group(0)))
        field = schema[name]
        assert float(attrs["value"]) == field["default"] == 1.0, name
        assert float(attrs["min"]) == field["minimum"] and float(attrs["max"]) == field["maximum"], name


def _assert_mission_totals(tab, want: dict) -> None:
    """Every total of #mission-totals carries exactly the answer's value, and its text rounds to it."""
    shown = _shown(tab, "#mission-totals")
    keys = ["energy_j", "energy_wh", "distance_m", "duration_s", "visited"]
    if want["battery"]:
        keys += ["battery.left_j", "battery.budget_j"]
    for key in keys:
        exact = want
        for part in key.split("."):
            exact = exact[part]
        value, text = shown[key]
        assert value == exact, key
        if key != "visited":
            assert _read(text) == pytest.approx(exact, rel=5e-4), (key, text)


def _canvas_rgb(tab, x: float, y: float) -> list[int]:
    """The map canvas's colour under map point (x, y) [m] (device pixels)."""
    return tab.evaluate(
        """([x, y]) => {
        const c = document.getElementById('map'), box = c.getBoundingClientRect(), p = window.hexcot.toClient(x, y);
        const k = c.width / box.width;
        return Array.from(c.getContext('2d').getImageData(
            Math.round((p.x - box.left) * k), Math.round((p.y - box.top) * k), 1, 1).data).slice(0, 3);
    }""",
        [x, y],
    )


def _fits_the_phone(tab) -> None:
    widths = tab.evaluate("[document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth]")
    assert max(widths[:2]) <= widths[2] == PHONE["width"], widths
    for sel in ("#mission-results", "#waypoint-list", ".battery-fields", "#message"):
        if tab.is_visible(sel):
            box = tab.locator(sel).bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= PHONE["width"] + 0.5, (sel, box)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_a_mission_that_ends_at_a_point_draws_its_last_leg_there(page, server, viewport, tmp_path):
    page.set_viewport_size(viewport)
    _frame(page)
    _set(page, "#battery", "0.001")
    _mission_clicked(page, START, MISSION)
    # "end here": the choice replaces "return to start"; with no end point yet the next click sets it.
    page.check("#mission-end")
    assert not page.is_checked("#mission-return") and not page.is_checked("#mission-open")
    assert page.is_checked("input[name='pick'][value='end']") and page.is_disabled("#mission-plan")
    assert "set the end" in page.inner_text("#mission-totals")
    _click_map(page, *END)
    end = page.evaluate("window.hexcot.state.end")
    assert math.dist((end["x"], end["y"]), END) < 0.05 and page.evaluate("window.hexcot.state.waypoints.length") == 3
    assert page.is_checked("input[name='pick'][value='waypoint']")  # the next click adds a waypoint again
    assert page.input_value("#end-input") == f"{end['x']}, {end['y']}"
    done, sent = _plan_mission(page)
    assert done == "ready"
    assert sent["end"] == end and sent["return_to_start"] is False and "priorities" not in sent
    want = httpx.post(f"{server}/mission", json=sent, timeout=30)
    assert want.status_code == 200, want.text
    want = want.json()
    assert want["return_to_start"] is False and not want["dropped"]
    assert [leg["to_point"] for leg in want["legs"]][-1] == "end" and len(want["legs"]) == 4
    # The order, the totals and the legs: the answer's.
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == want["order"]
    assert page.inner_text("#mission-order") == "start → " + " → ".join("ABC"[i] for i in want["order"]) + " → end"
    _assert_mission_totals(page, want)
    legs = _shown(page, "#mission-legs")
    for i, leg in enumerate(want["legs"]):
        assert legs[f"legs.{i}.energy_j"][0] == leg["energy_j"]
        assert legs[f"legs.{i}.battery_left_j"][0] == leg["battery_left_j"]
    last_row = page.locator("#mission-legs tbody tr").last
    assert last_row.get_attribute("data-leg") == "4" and "ABC"[want["order"][-1]] + " → end" in last_row.inner_text()
    assert [float(s["left"]) for s in _segments(page)] == [leg["battery_left_j"] for leg in want["legs"]]
    # The map: four numbered legs; the last one ends on the end point's cell, where the end's marker is drawn,
    # and is drawn in its colour (the legs table's swatch) along the way.
    boxes = page.evaluate("window.hexcot.boxes()")
    assert [b["name"] for b in boxes["legs"]] == ["leg 1", "leg 2", "leg 3", "leg 4"]
    p = want["legs"][-1]["profile"]
    cell = min(map(abs, page.evaluate("window.hexcot.state.terrain.cell_size_m")))
    assert math.dist((p["x_m"][-1], p["y_m"][-1]), (end["x"], end["y"])) <= cell  # the end's cell centre
    marker = next(b for b in boxes["markers"] if b["name"] == "end")
    client = page.evaluate("([x, y]) => window.hexcot.toClient(x, y)", [p["x_m"][-1], p["y_m"][-1]])
    box = page.locator("#map").bounding_box()
    centre = (box["x"] + marker["x"] + marker["w"] / 2, box["y"] + marker["y"] + marker["h"] / 2)
    assert math.dist(centre, (client["x"], client["y"])) < 0.5 * cell * _view(page)["s"] + 1
    swatch = page.eval_on_selector(
        "#mission-legs tbody tr:last-child .leg-tag", "e => getComputedStyle(e).backgroundColor"
    )
    colour = [int(v) for v in re.findall(r"\d+", swatch)[:3]]
    covered = [boxes["legend"], boxes["title"], boxes["scale"], *boxes["markers"], *boxes["legs"]]

    def clear(x: float, y: float) -> bool:
        c = page.evaluate("([x, y]) => window.hexcot.toClient(x, y)", [x, y])
        at = {"x": c["x"] - box["x"] - 4, "y": c["y"] - box["y"] - 4, "w": 8, "h": 8}
        return not any(b and _intersect(at, b) for b in covered)

    n = len(p["x_m"])
    on_leg = [k for k in range(n // 4, n - 2) if clear(p["x_m"][k], p["y_m"][k])]
    assert len(on_leg) >= 3, "the last leg is hidden under the map's boxes"
    for k in on_leg[:: max(1, len(on_leg) // 5)]:
        got = _canvas_rgb(page, p["x_m"][k], p["y_m"][k])
        assert max(abs(a - b) for a, b in zip(got, colour, strict=True)) < 40, (k, got, colour)
    if viewport is PHONE:
        _fits_the_phone(page)
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"mission-end-{viewport['width']}.png"), full_page=True)

    # Back to "return to start": the end is not sent, nor drawn; the plan is off until asked again.
    page.check("#mission-return")
    assert not page.is_checked("#mission-end") and "Plan mission again" in page.inner_text("#mission-totals")
    assert "end" not in [b["name"] for b in page.evaluate("window.hexcot.boxes()")["markers"]]
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["return_to_start"] is True and "end" not in sent
    back = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    assert page.inner_text("#mission-order").endswith("→ start")
    _assert_mission_totals(page, back)
    assert back["energy_j"] != want["energy_j"]
    # "End here" again: the end point kept meanwhile is drawn again; a shift-click on it removes it, and the
    # mission cannot be planned until another is set.
    page.check("#mission-end")
    assert "end" in [b["name"] for b in page.evaluate("window.hexcot.boxes()")["markers"]]
    page.keyboard.down("Shift")
    page.mouse.click(*_client_of(page, end["x"], end["y"]))
    page.keyboard.up("Shift")
    assert page.evaluate("window.hexcot.state.end") is None and page.is_disabled("#mission-plan")
    assert page.evaluate("window.hexcot.state.waypoints.length") == 3  # a click on the end adds no waypoint


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_priorities_change_which_waypoint_a_small_battery_drops(page, server, viewport, tmp_path):
    page.set_viewport_size(viewport)
    _frame(page)
    # 0.3 mWh of which 90 % usable: 0.972 J, enough for two of the three waypoints and home, not for all three.
    _set(page, "#battery", "0.0003")
    _set(page, "#usable_fraction", "0.9")
    _mission_clicked(page, START, MISSION)
    priorities = page.eval_on_selector_all("#waypoint-list .wp-priority", "els => els.map(e => e.value)")
    assert priorities == ["1", "1", "1"]  # equal by default
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["battery"] == {"capacity_wh": 0.0003, "usable_fraction": 0.9}
    assert "priorities" not in sent
    equal = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    assert equal["battery"]["budget_j"] == pytest.approx(0.0003 * 3600 * 0.9, rel=1e-12)
    # Equal priorities keep the most waypoints for the least energy: B and C; the summit A is dropped.
    assert [d["index"] for d in equal["dropped"]] == [0] and equal["visited"] == 2
    _assert_mission_totals(page, equal)
    assert page.get_attribute("#waypoint-list li[data-index='0']", "data-status") == "dropped"
    assert page.get_attribute("#mission-dropped li", "data-index") == "0"

    # A's priority 3, typed with the keyboard: the focus stays in the input while the page redraws.
    field = "#waypoint-list li[data-index='0'] .wp-priority"
    assert page.get_attribute(field, "aria-label") == "priority of waypoint A"
    page.focus(field)
    page.keyboard.press("Control+A")
    page.keyboard.type("3")
    assert page.evaluate("document.activeElement.getAttribute('aria-label')") == "priority of waypoint A"
    assert "Plan mission again" in page.inner_text("#mission-totals")
    page.keyboard.press("Tab")  # on to A's remove button
    assert page.evaluate("document.activeElement.getAttribute('aria-label')") == "remove waypoint A"
    done, sent = _plan_mission(page)
    assert done == "ready" and sent["priorities"] == [3, 1, 1]
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    # A (3) and one other (1) outweigh B and C (1 + 1): the summit is kept and C dropped.
    assert [d["index"] for d in want["dropped"]] == [2] and sorted(want["order"]) == [0, 1]
    assert json.loads(page.get_attribute("#mission-order", "data-order")) == want["order"]
    _assert_mission_totals(page, want)
    assert want["energy_j"] > equal["energy_j"] and want["energy_j"] <= want["battery"]["budget_j"]
    statuses = page.eval_on_selector_all("#waypoint-list li", "els => els.map(e => e.dataset.status)")
    assert statuses == ["visited", "visited", "dropped"]
    assert page.inner_text("#waypoint-list li[data-index='2'] .wp-status") == "dropped"
    markers = _waypoint_markers(page)
    assert markers["C"]["dropped"] is True and markers["C"]["visit"] is None
    assert [markers[k]["visit"] for k in "AB"] == [want["order"].index(i) + 1 for i in (0, 1)]
    dropped = page.locator("#mission-dropped li")
    assert dropped.count() == 1 and dropped.get_attribute("data-index") == "2"
    assert dropped.inner_text().startswith("C ") and want["dropped"][0]["reason"] in dropped.inner_text()
    segments = _segments(page)
    assert [float(s["left"]) for s in segments] == [leg["battery_left_j"] for leg in want["legs"]]
    # Removing B takes its priority with it: A keeps 3, C keeps 1.
    page.click("#waypoint-list li[data-index='1'] .wp-remove")
    assert page.eval_on_selector_all("#waypoint-list .wp-priority", "els => els.map(e => e.value)") == ["3", "1"]
    if viewport is PHONE:
        _fits_the_phone(page)
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"mission-priorities-{viewport['width']}.png"), full_page=True)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_a_bad_battery_fraction_or_priority_shows_the_services_message(page, server, viewport, tmp_path):
    page.set_viewport_size(viewport)
    _frame(page)
    _set(page, "#battery", "0.001")
    _mission_clicked(page, START, MISSION)
    # A usable fraction over 1: the browser marks the input; the service refuses it, naming the field.
    _set(page, "#usable_fraction", "1.5")
    assert page.eval_on_selector("#usable_fraction", "e => e.validity.rangeOverflow") is True
    done, sent = _plan_mission(page)
    assert done == "error" and sent["battery"] == {"capacity_wh": 0.001, "usable_fraction": 1.5}
    want = httpx.post(f"{server}/mission", json=sent, timeout=30)
    assert want.status_code == 422
    want = want.json()["error"]
    assert want["code"] == "invalid_input" and want["field"] == "battery.usable_fraction"
    assert want["message"] == "'battery.usable_fraction' must be <= 1.0: 1.5"
    assert page.inner_text("#message") == f"Invalid input {want['message']}"
    assert page.is_hidden("#mission-legs") and page.evaluate("window.hexcot.boxes()")["legs"] == []
    if viewport is PHONE:
        _fits_the_phone(page)
    page.screenshot(path=str(tmp_path / f"mission-bad-fraction-{viewport['width']}.png"))
    # An efficiency of 0 in route mode: the route is asked at once, and refused the same way.
    _set(page, "#usable_fraction", "1")
    _set(page, "#efficiency", "0")
    page.check("input[name='mode'][value='route']")
    page.check("input[name='pick'][value='goal']")
    assert _act(page, lambda: _click_map(page, *GOAL)) == "error"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["battery"] == {"capacity_wh": 0.001, "efficiency": 0}
    want = httpx.post(f"{server}/route", json=sent, timeout=30).json()["error"]
    assert want["field"] == "battery.efficiency" and "0.001" in want["message"]
    assert page.inner_text("#message") == f"Invalid input {want['message']}"
    # Back to the defaults: nothing but the capacity is sent, and the budget is the whole capacity.
    assert _act(page, lambda: _set(page, "#efficiency", "1")) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["battery"] == {"capacity_wh": 0.001} and page.is_hidden("#message")
    assert _shown(page, "#route-totals")["battery.budget_j"][0] == pytest.approx(3.6, rel=1e-12)
    # A priority left empty: sent as null, refused by the service for that waypoint, named by its letter.
    page.check("input[name='mode'][value='mission']")
    page.fill("#waypoint-list li[data-index='1'] .wp-priority", "")
    done, sent = _plan_mission(page)
    assert done == "error" and sent["priorities"] == [1, None, 1]
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()["error"]
    assert want["field"] == "priorities[1]"
    assert page.inner_text("#message") == f"Invalid input waypoint B: {want['message']}"
    assert page.get_attribute("#waypoint-list li[data-index='1']", "data-error") == "true"


# --------------------------------------------------------------------------------------------------------------
# The page's rough edges (issue 23), each at 1280 x 800 and 390 x 844: boxes checked by their rectangles


def _sized(tab, viewport: dict) -> None:
    tab.set_viewport_size(viewport)
    _frame(tab)


def _route_up_the_hill(tab, battery: str) -> None:
    _set(tab, "#battery", battery)
    _click_map(tab, *START)
    assert _act(tab, lambda: _click_map(tab, *GOAL)) == "ready"
    tab.wait_for_selector("#route-totals [data-key='energy_j']")


def _rect(box: dict) -> dict:
    """A playwright bounding box as {x, y, w, h}."""
    return {"x": box["x"], "y": box["y"], "w": box["width"], "h": box["height"]}


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_the_profiles_labels_sit_clear_of_the_plotted_lines(page, viewport):
    _sized(page, viewport)
    _route_up_the_hill(page, "0.0003")  # a 1.08 J budget over a 0.909 J route: the battery's line is in view
    plot = json.loads(page.get_attribute("#profile", "data-plot"))
    labels = json.loads(page.get_attribute("#profile", "data-labels"))
    texts = [label["text"] for label in labels]
    assert {"incline", "cross-slope (0..0.5 rad)", "battery"} <= set(texts), texts
    assert any(t.startswith("height") for t in texts) and any(t.startswith("energy used") for t in texts), texts
    width, height = page.eval_on_selector("#profile", "c => [c.clientWidth, c.clientHeight]")
    # Every line is drawn clipped to the plot: a label outside it is struck through by none.
    for label in labels:
        assert not _intersect(label, plot), (label, plot)
        assert 0 <= label["x"] and label["x"] + label["w"] <= width, (label, width)
        assert 0 <= label["y"] and label["y"] + label["h"] <= height, (label, height)
    for i, a in enumerate(labels):
        for b in labels[i + 1 :]:
            assert not _intersect(a, b), (a, b)
    assert plot["w"] > 0.5 * width and plot["h"] > 0.4 * height  # the legend leaves the plot most of the chart
    # The legend's swatches are drawn in the lines' colours, beside their words (pixels of the canvas).
    dpr = page.evaluate("window.devicePixelRatio")
    for label in labels:
        if label.get("swatch"):
            s = label["swatch"]
            rgba = page.eval_on_selector(
                "#profile",
                "(c, [x, y]) => Array.from(c.getContext('2d').getImageData(x, y, 1, 1).data)",
                [int((s["x"] + 2) * dpr), int((s["y"] + s["h"] / 2) * dpr)],  # a dash's start: never a gap
            )
            colour = [int(label["colour"][i : i + 2], 16) for i in (1, 3, 5)]
            assert max(abs(a - b) for a, b in zip(rgba[:3], colour, strict=True)) < 60, (label, rgba)


def _markers_clear_of_the_title(tab) -> dict:
    boxes = tab.evaluate("window.hexcot.boxes()")
    title = boxes["title"]
    assert title, boxes
    width = tab.locator("#map").bounding_box()["width"]
    assert 0 <= title["x"] and title["x"] + title["w"] <= width + 0.5
    for other in [*boxes["markers"], *boxes["legs"], boxes["legend"], boxes["scale"]]:
        assert not (other and _intersect(title, other)), (title, other)
    return boxes


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_the_maps_title_covers_no_marker_on_a_route_or_a_mission(page, server, viewport, tmp_path):
    _sized(page, viewport)
    _route_up_the_hill(page, "0.0003")
    boxes = _markers_clear_of_the_title(page)
    assert {"start", "goal"} <= {b["name"] for b in boxes["markers"]}
    title = boxes["title"]["text"].replace("\n", " ")
    assert "mJ" in title and "battery 80.9 %" in title and "…" not in title, title  # all of it shown
    page.click("#zoom-in")  # zoomed in, the markers may pass under the title's strip: none is drawn there
    _markers_clear_of_the_title(page)
    page.click("#zoom-reset")
    _set(page, "#battery", "0.001")
    page.click("#clear")  # the points gone, the next click sets the start again
    _mission_clicked(page, START, MISSION)
    done, _ = _plan_mission(page)
    assert done == "ready"
    boxes = _markers_clear_of_the_title(page)
    assert {"waypoint A", "waypoint B", "waypoint C", "start"} <= {b["name"] for b in boxes["markers"]}
    assert "3 of 3 waypoints" in boxes["title"]["text"].replace("\n", " ")
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"title-{viewport['width']}.png"))


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_the_battery_inputs_are_wide_enough_for_their_values(page, viewport):
    _sized(page, viewport)
    for selector, text in (
        ("#battery", "0.00004"),
        ("#usable_fraction", "0.001"),
        ("#efficiency", "0.001"),
        ("#idle_power_w", "0.0025"),
    ):
        page.fill(selector, text)
        scroll, client = page.eval_on_selector(selector, "e => [e.scrollWidth, e.clientWidth]")
        assert scroll <= client, (selector, text, scroll, client)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_a_route_over_its_budget_says_where_it_runs_out(page, server, viewport, tmp_path):
    _sized(page, viewport)
    _route_up_the_hill(page, "0.00001")  # 36 mJ for a 0.909 J climb: it runs out early
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    use = httpx.post(f"{server}/route", json=sent, timeout=30).json()["battery"]
    assert use["runs_out"] and use["remaining_j"] < 0 and use["used_fraction"] > 10
    shown = _shown(page, "#route-totals")
    value, text = shown["battery.used_fraction"]
    assert value == use["used_fraction"] and "e+" not in text  # "2525 %", the CLI's "2524.6%"
    assert _read(text) == pytest.approx(use["used_fraction"], rel=1e-3)
    # No negative "remaining": where it runs out, and how far short of the goal, as `hexcot plan` says.
    assert "battery.remaining_j" not in shown and "remaining" not in page.inner_text("#route-totals")
    where = use["runs_out_at"]
    value, text = shown["battery.runs_out_at.distance_m"]
    assert value == where["distance_m"] and _read(text) == pytest.approx(where["distance_m"], rel=5e-4)
    value, text = shown["battery.short_j"]
    assert value == -use["remaining_j"] > 0 and _read(text) == pytest.approx(-use["remaining_j"], rel=5e-4)
    words = page.inner_text("#route-totals")
    assert "RUNS OUT" in words and f"cell ({where['row']}, {where['col']})" in words and "short of the goal" in words
    assert not re.search(r"-\d", words), words
    title = page.evaluate("window.hexcot.boxes()")["title"]["text"].replace("\n", " ")
    assert "runs out" in title and "e+" not in title and "%" not in title, title
    assert "runs out" in [b["name"] for b in page.evaluate("window.hexcot.boxes()")["markers"]]
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"runs-out-{viewport['width']}.png"), full_page=True)


def _luma(rgb) -> float:
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_range_mode_fills_what_is_reachable_and_says_which_is_which(page, server, viewport, tmp_path):
    _sized(page, viewport)
    _set(page, "#battery", "0.00004")
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    rasters = {}
    for which, attribute in (("one_way", "data-request-one-way"), ("round_trip", "data-request-round-trip")):
        sent = json.loads(page.get_attribute("#range-totals", attribute))
        answer = httpx.post(f"{server}/range", json={**sent, "raster": "array"}, timeout=30).json()
        rasters[which] = np.array(
            [[v is not None for v in line] for line in answer["raster"]["energy_to_reach_j"]], dtype=bool
        )
    terrain = load_terrain(BUNDLED_DIR / BUNDLED["switchback_hill"])
    one, both = rasters["one_way"], rasters["round_trip"]
    assert both.sum() < one.sum() < terrain.passable.sum()
    # Cells well inside each class (their 5 x 5 block all of it), clear of the map's boxes.
    boxes = page.evaluate("window.hexcot.boxes()")
    covered = [boxes["legend"], boxes["title"], boxes["scale"], *boxes["markers"]]
    map_box = page.locator("#map").bounding_box()

    def inner(mask: np.ndarray) -> tuple[float, float]:
        rows, cols = mask.shape
        for r, c in sorted(np.argwhere(mask).tolist(), key=lambda rc: (rc[0] * 7919 + rc[1] * 104729) % 1009):
            if 2 <= r < rows - 2 and 2 <= c < cols - 2 and mask[r - 2 : r + 3, c - 2 : c + 3].all():
                x, y = terrain.xy_of(r, c)
                p = page.evaluate("([x, y]) => window.hexcot.toClient(x, y)", [x, y])
                at = {"x": p["x"] - map_box["x"] - 6, "y": p["y"] - map_box["y"] - 6, "w": 12, "h": 12}
                if not any(b and _intersect(at, b) for b in covered):
                    return x, y
        raise AssertionError("no such cell in view")

    cells = {
        "out and back": inner(both),
        "one way only": inner(one & ~both),
        "out of reach": inner(terrain.passable & ~one),
    }
    ranged = {k: _canvas_rgb(page, *xy) for k, xy in cells.items()}
    legend = page.evaluate("window.hexcot.boxes()")["legend"]["rows"]
    assert any(t.startswith("one way:") for t in legend) and any(t.startswith("out and back:") for t in legend)
    assert "out of reach" in legend, legend
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"range-fill-{viewport['width']}.png"))
    page.check("input[name='mode'][value='route']")  # the bare hillshade under the same cells
    bare = {k: _canvas_rgb(page, *xy) for k, xy in cells.items()}
    # Reachable one way: tinted blue (#0050c8); out and back: orange (#d9480f) over it; out of reach: greyed darker.
    blue = {k: (ranged[k][2] - ranged[k][0]) - (bare[k][2] - bare[k][0]) for k in cells}
    assert blue["one way only"] > 30, (ranged, bare)
    assert ranged["out and back"][0] - ranged["out and back"][2] > bare["out and back"][0] - bare["out and back"][2]
    assert _luma(ranged["out of reach"]) < 0.8 * _luma(bare["out of reach"]), (ranged, bare)
    assert _luma(ranged["one way only"]) > 0.8 * _luma(bare["one way only"]), (ranged, bare)
    # The results panel says the same with its swatches: a fill for each area, none of them white.
    swatches = page.eval_on_selector_all(
        "#range-totals .swatch", "els => els.map(e => getComputedStyle(e).backgroundColor)"
    )
    assert len(swatches) >= 2 and not any(s in ("rgb(255, 255, 255)", "rgba(0, 0, 0, 0)") for s in swatches), swatches


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_the_settings_come_before_the_results(page, viewport):
    _sized(page, viewport)
    _route_up_the_hill(page, "0.0003")
    box = {sel: _rect(page.locator(sel).bounding_box()) for sel in ("#map-wrap", "#terrain", "#battery", ".results")}
    results = box[".results"]
    for sel in ("#terrain", "#battery"):
        if viewport is PHONE:  # one column: the map, then the settings, then the results
            assert box["#map-wrap"]["y"] + box["#map-wrap"]["h"] <= box[sel]["y"], (sel, box)
            assert box[sel]["y"] + box[sel]["h"] <= results["y"], (sel, box)
        else:  # three columns: the settings left of the map (a column of their own), the results right of it
            assert box[sel]["x"] + box[sel]["w"] <= box["#map-wrap"]["x"] <= results["x"], (sel, box)
    if viewport is DESKTOP:
        assert box["#terrain"]["y"] + box["#terrain"]["h"] <= viewport["height"] and results["y"] < viewport["height"]


# --------------------------------------------------------------------------------------------------------------
# The battery's side (issue 25): the electrical model in the robot panel, the battery objective, the electronics'
# power, and every result's energy split into legs, motor losses and electronics

VOLT = {"idle_power_w": 0.2, "efficiency": 0.5, "provenance": {"idle_power_w": "measured on the bench"}}
SPLIT = ("legs_j", "motor_losses_j", "electronics_j")


@pytest.fixture(scope="module")
def electric_robot(server):
    """A robot with an electrical model (0.2 W of electronics, efficiency 0.5) on the paper's mechanics, whose table
    is the shipped one: ready at once. Its id."""
    r = httpx.post(f"{server}/robots", json={"name": "web-volt-api", "params": {}, "electrical": VOLT}, timeout=30)
    assert r.status_code in (200, 201), r.text
    assert r.json()["table"]["state"] == "ready"
    return "web-volt-api"


def _assert_split(tab, root: str, key: str, want: dict) -> None:
    """Under ``root``: the battery's energy ``key`` (data-key) and its three parts as the answer ``want`` has them,
    the parts adding up to it, their texts rounding to them and their shares to 100 %."""
    prefix = key.removesuffix("battery_j")
    shown = _shown(tab, root)
    value, text = shown[key]
    assert value == want["battery_j"] and _read(text) == pytest.approx(value, rel=5e-4), (key, text)
    parts = [shown[f"{prefix}energy_split.{part}"] for part in SPLIT]
    assert [v for v, _ in parts] == [want["energy_split"][part] for part in SPLIT]
    assert sum(v for v, _ in parts) == pytest.approx(want["battery_j"], rel=1e-12)
    for v, text in parts:
        assert _read(text) == pytest.approx(v, rel=5e-4, abs=1e-12), text
    shares = tab.eval_on_selector_all(
        f"{root} .split-parts [data-share]", "els => els.map(e => Number(e.dataset.share))"
    )
    assert sum(shares[-3:]) == pytest.approx(1.0, rel=1e-12)


def _boxes_apart(tab, selector: str, inside: str) -> list[dict]:
    """The boxes of ``selector``'s elements, pairwise apart and each inside the box of its closest ``inside``."""
    found = tab.eval_on_selector_all(
        selector,
        """(els, inside) => els.map(e => [e.getBoundingClientRect().toJSON(),
                                          e.closest(inside).getBoundingClientRect().toJSON()])""",
        inside,
    )
    boxes = [_rect(b) for b, _ in found]
    for a, (_, box) in zip(boxes, found, strict=True):
        out = _rect(box)
        assert a["w"] > 0 and out["x"] <= a["x"] and a["x"] + a["w"] <= out["x"] + out["w"] + 0.5, (selector, a, out)
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not _intersect(a, b), (selector, a, b)
    return boxes


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_the_electronics_power_splits_the_routes_battery_energy(page, server, viewport, tmp_path):
    _sized(page, viewport)
    options = page.eval_on_selector_all("#objective option", "os => os.map(o => [o.value, o.textContent])")
    assert ["battery", "least battery energy"] in options, options
    page.select_option("#objective", "battery")
    page.fill("#idle_power_w", "0.01")
    _route_up_the_hill(page, "0.0004")  # 1.44 J for about 1.11 J: the budget's line is in the profile's view
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["objective"] == "battery" and sent["idle_power_w"] == 0.01
    want = httpx.post(f"{server}/route", json=sent, timeout=30).json()
    # The electronics draw 0.01 W for the route's time; the legs' work passes a drivetrain of efficiency 1.
    assert want["energy_split"]["electronics_j"] == pytest.approx(0.01 * want["duration_s"], rel=1e-9)
    assert want["energy_split"]["legs_j"] == want["energy_j"] and want["energy_split"]["motor_losses_j"] == 0
    _assert_split(page, "#route-totals", "battery_j", want)
    shown = _shown(page, "#route-totals")
    assert shown["energy_j"][0] == want["energy_j"] < want["battery_j"]  # the legs' work is kept beside it
    assert shown["battery.used_fraction"][0] == want["battery"]["used_fraction"]
    assert want["battery"]["used_j"] == want["battery_j"]  # the battery's use is in the battery's energy
    assert want["note"] in page.inner_text("#route-totals")
    assert page.get_attribute("#battery-hint", "data-model") == "electrical"
    # The profile draws the battery's energy beside the legs' work, named in the legend, clear of the lines.
    assert page.get_attribute("#profile", "data-battery-line") == "true"
    plot = json.loads(page.get_attribute("#profile", "data-plot"))
    labels = json.loads(page.get_attribute("#profile", "data-labels"))
    assert {"legs' work", "from the battery", "battery"} <= {label["text"] for label in labels}
    for i, a in enumerate(labels):
        assert not _intersect(a, plot), (a, plot)
        for b in labels[i + 1 :]:
            assert not _intersect(a, b), (a, b)
    assert plot["h"] > 0.4 * page.eval_on_selector("#profile", "c => c.clientHeight")
    i = len(want["profile"]["distance_m"]) // 2  # the hover reads both energies at a vertex
    page.locator("#profile").scroll_into_view_if_needed()
    x = page.evaluate("d => window.hexcot.profileClientX(d)", want["profile"]["distance_m"][i])
    box = page.locator("#profile").bounding_box()
    page.mouse.move(x, box["y"] + box["height"] / 2)
    data = page.eval_on_selector("#profile-readout", "e => ({...e.dataset, text: e.textContent})")
    assert int(data["index"]) == i and float(data["battery"]) == want["profile"]["battery_j"][i]
    assert float(data["energy"]) == want["profile"]["energy_j"][i] < float(data["battery"])
    assert "from the battery so far" in data["text"]
    # The split's bar and its three parts: in the results' column, none over another, nothing scrolls sideways.
    results = _rect(page.locator(".results").bounding_box())
    bar = _rect(page.locator("#route-totals .split-bar").bounding_box())
    assert results["x"] <= bar["x"] and bar["x"] + bar["w"] <= results["x"] + results["w"] and bar["w"] > 50
    _boxes_apart(page, "#route-totals .split-parts li", ".split")
    _boxes_apart(page, "#route-totals dd", ".results")
    widths = page.evaluate("[document.documentElement.scrollWidth, window.innerWidth]")
    assert widths[0] <= widths[1], widths
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"battery-route-{viewport['width']}.png"), full_page=True)

    # A bad power: named in the message area, nothing sent, the route taken off.
    asked = []
    page.on("request", lambda req: asked.append(req.url) if req.method == "POST" else None)
    assert _act(page, lambda: _set(page, "#idle_power_w", "-1")) == "error"
    assert page.get_attribute("#message", "data-field") == "idle_power_w"
    assert page.inner_text("#message") == "Invalid input 'idle_power_w' (electronics [W]) must be >= 0: -1"
    assert asked == [] and "battery_j" not in _shown(page, "#route-totals")
    # Emptied: the robot's own (none), asked again; the battery pays the legs' work and the page says why.
    assert _act(page, lambda: _set(page, "#idle_power_w", "")) == "ready"
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert "idle_power_w" not in sent and len(asked) == 1 and page.is_hidden("#message")
    shown = _shown(page, "#route-totals")
    assert shown["battery_j"][0] == shown["energy_j"][0] and page.locator("#route-totals .split").count() == 0
    assert "no electrical model" in page.inner_text("#route-totals")
    assert page.get_attribute("#profile", "data-battery-line") == "false"
    assert page.get_attribute("#battery-hint", "data-model") == "none"


def test_the_robot_panel_shows_the_electrical_model_and_a_robot_file_adds_one(page, server, tmp_path):
    # No model: the panel says so.
    assert page.input_value("#robot") == "paper-30g"
    assert page.get_attribute("#robot-electrical", "data-model") == "none"
    assert page.inner_text("#robot-electrical") == "none: energies are the legs' mechanical work (the paper's)"
    # The preset with a DC motor: its constants, which legs share it, and where each value comes from.
    dc = httpx.get(f"{server}/robots/paper-30g-dc", timeout=30).json()["electrical"]
    page.select_option("#robot", "paper-30g-dc")
    shown = _shown(page, "#robot-info")
    assert shown["robot.electrical.idle_power_w"] == (dc["idle_power_w"], "100.0 mW")
    for field in ("resistance_ohm", "torque_constant_nm_per_a", "gear_ratio", "gearbox_efficiency"):
        assert shown[f"robot.electrical.motor.{field}"][0] == dc["motor"][field], field
    shared = page.locator("[data-key='robot.electrical.motor.shared_by']")
    assert shared.inner_text() == "one motor for all six legs" and shared.get_attribute("data-shared-by") == "robot"
    title = page.get_attribute("[data-key='robot.electrical.motor.resistance_ohm']", "title")
    assert title == dc["provenance"]["motor.resistance_ohm"]
    items = page.eval_on_selector_all("#robot-provenance li", "els => els.map(e => [e.dataset.field, e.textContent])")
    assert [f for f, _ in items] == list(dc["provenance"]) and all(t.endswith(dc["provenance"][f]) for f, t in items)
    # A robot file with "electrical": read into the form, sent with POST /robots, shown once it is picked.
    robot_file = tmp_path / "web-volt.json"
    robot_file.write_text(json.dumps({"name": "web-volt", "params": {}, "electrical": VOLT}))
    page.click("#add-robot summary")
    page.set_input_files("#robot-file", str(robot_file))
    page.wait_for_function("() => document.getElementById('robot-params').value.includes('electrical')")
    assert _act(page, lambda: page.click("#robot-button")) == "ready"
    assert page.input_value("#robot") == "web-volt"
    assert httpx.get(f"{server}/robots/web-volt", timeout=30).json()["electrical"] == VOLT
    shown = _shown(page, "#robot-info")
    assert shown["robot.electrical.idle_power_w"] == (0.2, "200.0 mW")
    assert shown["robot.electrical.efficiency"] == (0.5, "0.5")
    assert page.get_attribute("[data-key='robot.electrical.idle_power_w']", "title") == "measured on the bench"
    assert page.get_attribute("#battery-hint", "data-model") == "electrical"
    page.locator("#robot-info").scroll_into_view_if_needed()
    page.screenshot(path=str(tmp_path / "robot-electrical-1280x800.png"))
    # Its route: what the battery pays is the legs' work / 0.5 plus 0.2 W for the route's time, as shown.
    page.select_option("#objective", "battery")
    _route_up_the_hill(page, "0.01")
    sent = json.loads(page.get_attribute("#route-totals", "data-request"))
    assert sent["robot"] == "web-volt" and "idle_power_w" not in sent
    want = httpx.post(f"{server}/route", json=sent, timeout=30).json()
    assert want["battery_j"] == pytest.approx(want["energy_j"] / 0.5 + 0.2 * want["duration_s"], rel=1e-9)
    _assert_split(page, "#route-totals", "battery_j", want)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1280x800", "390x844"])
def test_range_and_mission_show_the_battery_energy_split(page, server, electric_robot, viewport, tmp_path):
    _sized(page, viewport)
    page.select_option("#robot", electric_robot)
    _boxes_apart(page, "#robot-info dd", ".controls")  # the electrical model's rows fit the settings' column
    page.click("#robot-provenance summary")
    _boxes_apart(page, "#robot-provenance li", ".controls")
    _set(page, "#battery", "0.0001")
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    page.wait_for_selector("#range-totals [data-key='round_trip.farthest.battery_j']")
    for prefix, attribute in (("one_way", "data-request-one-way"), ("round_trip", "data-request-round-trip")):
        sent = json.loads(page.get_attribute("#range-totals", attribute))
        want = httpx.post(f"{server}/range", json=sent, timeout=30).json()
        assert want["objective"] == "battery"
        _assert_split(page, "#range-totals", f"{prefix}.farthest.battery_j", want["farthest"])
    words = page.inner_text("#range-totals")
    assert "in the battery's energy" in words and want["note"] in words  # what flat_range_m is
    assert _shown(page, "#range-totals")["flat_range_m"][0] == want["flat_range_m"]
    _boxes_apart(page, "#range-totals dd", ".results")
    _boxes_apart(page, "#range-totals .split-parts li", ".split")
    page.screenshot(path=str(tmp_path / f"battery-range-{viewport['width']}.png"), full_page=True)
    # A mission: its battery energy split, each leg's battery energy, and the battery bar in the battery's energy.
    assert _act(page, lambda: _set(page, "#battery", "0.001")) == "ready"
    page.click("#clear")  # the next click sets the start again
    _mission_clicked(page, START, MISSION)
    done, sent = _plan_mission(page)
    assert done == "ready"
    want = httpx.post(f"{server}/mission", json=sent, timeout=30).json()
    _assert_split(page, "#mission-totals", "battery_j", want)
    _boxes_apart(page, "#mission-totals .split-parts li", ".split")
    legs = _shown(page, "#mission-legs")
    assert page.is_visible("#mission-legs th.battery-col")
    for i, leg in enumerate(want["legs"]):
        assert legs[f"legs.{i}.battery_j"][0] == leg["battery_j"] > leg["energy_j"]
    segments = _segments(page)
    assert [float(s["battery"]) for s in segments] == [leg["battery_j"] for leg in want["legs"]]
    bar = page.locator("#battery-bar").bounding_box()
    used = 1 - want["battery"]["left_j"] / want["battery"]["budget_j"]
    assert sum(s["width"] for s in segments) == pytest.approx(used * (bar["width"] - 2), abs=len(segments) * 3 + 1)
    if viewport is PHONE:
        _fits_the_phone(page)
        table = page.locator("#mission-legs").bounding_box()
        assert table["x"] >= 0 and table["x"] + table["width"] <= PHONE["width"] + 0.5
    page.mouse.move(0, 0)
    page.screenshot(path=str(tmp_path / f"battery-mission-{viewport['width']}.png"), full_page=True)


def test_a_monte_carlo_range_draws_its_contours_at_the_chosen_confidence(page, server, tmp_path):
    # issue 27's page: N samples of mu, each an exact range; the dashed lines at the slider's confidence are the
    # service's contours, and the totals give their areas exactly as answered.
    _set(page, "#battery", "0.00004")
    page.select_option("#surface", "grass")
    page.check("input[name='mode'][value='range']")
    assert _act(page, lambda: _click_map(page, *START)) == "ready"
    assert page.get_attribute("#range-totals", "data-contours") is None  # 0 samples: off
    assert page.evaluate("window.hexcot.contours()") == []
    page.fill("#mc-mu-sd", "0.1")
    assert _act(page, lambda: _set(page, "#mc-samples", "6")) == "ready"
    sent = json.loads(page.get_attribute("#range-totals", "data-request-round-trip"))
    assert sent["uncertainty"] == {"samples": 6, "seed": 0, "mu_sd": 0.1}
    want = httpx.post(f"{server}/range", json=sent, timeout=60).json()["probability_contours"]
    one_way = json.loads(page.get_attribute("#range-totals", "data-request-one-way"))
    want_one = httpx.post(f"{server}/range", json=one_way, timeout=60).json()["probability_contours"]
    shown = json.loads(page.get_attribute("#range-totals", "data-contours"))
    assert shown == {"level": 0.9, "one_way": want_one["0.9"]["cells"], "round_trip": want["0.9"]["cells"]}
    totals = _shown(page, "#range-totals")
    assert totals["round_trip.contour_area_m2"][0] == want["0.9"]["area_m2"] > 0
    drawn = page.evaluate("window.hexcot.contours()")
    assert [d["prefix"] for d in drawn] == ["one_way", "round_trip"]
    rings = sum(len(polygon) for polygon in want["0.9"]["geometry"]["coordinates"])
    assert drawn[1]["rings"] == rings and drawn[1]["text"] == "back with p ≥ 0.9"
    assert "back with p ≥ 0.9" in page.evaluate("window.hexcot.boxes().legend.rows")
    # The slider redraws from the same answers (no new request): 0.5 is a wider line than 0.95.
    seq = page.evaluate("Number(document.body.dataset.seq)")
    page.fill("#mc-confidence", "0")
    page.dispatch_event("#mc-confidence", "input")
    assert page.inner_text("#mc-confidence-value") == "0.5"
    assert json.loads(page.get_attribute("#range-totals", "data-contours"))["round_trip"] == want["0.5"]["cells"]
    assert page.evaluate("Number(document.body.dataset.seq)") == seq
    assert want["0.5"]["cells"] >= want["0.9"]["cells"] >= want["0.95"]["cells"]
    _map_is_drawn(page)
    page.screenshot(path=str(tmp_path / "range-mc-1280x800.png"))
