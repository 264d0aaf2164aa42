"""HTTP semantics (api/protocol.py and the routes): HEAD on every GET route, 415 for a body of the wrong type, blank
names refused, and the page's answer for an unknown ``?terrain=``."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pytest
from starlette.routing import Mount

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api import security
from hexcot.api.app import create_app
from hexcot.api.auth import new_token
from hexcot.api.routes.web import STATIC_DIR
from hexcot.api.settings import Settings


def _client(app) -> TestClient:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, raise_server_exceptions=False)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    return create_app(Settings(data_dir=tmp_path_factory.mktemp("http-data")))


@pytest.fixture(scope="module")
def client(app):
    return _client(app)


def _routes(router_routes):
    """Every route of the app, through FastAPI's included routers (``effective_route_contexts`` in FastAPI >=
    0.16x; ``routes`` before)."""
    for route in router_routes:
        if hasattr(route, "effective_route_contexts"):
            yield from route.effective_route_contexts()
        else:
            yield route


PATH_VALUES = {"terrain_id": "cone_hill", "robot_id": "paper-30g"}
QUERIES = {"/cot": "?slope=0.1&mu=0.5&ks=100", "/cot/curve": "?mu=0.5&ks=100"}


def _get_paths(app) -> list[str]:
    """One URL for every GET route (its path parameters filled in) and every file of every static mount."""
    paths = []
    for route in _routes(app.router.routes):
        if isinstance(route, Mount):
            directory = route.app.directory  # a StaticFiles
            paths += [f"{route.path}/{p.name}" for p in sorted(directory.iterdir()) if p.is_file()]
        elif "GET" in (route.methods or ()):
            path = route.path.format(**PATH_VALUES)
            paths.append(path + QUERIES.get(route.path, ""))
    return paths


def test_every_get_route_answers_head_with_the_gets_status_and_headers(app, client):
    paths = _get_paths(app)
    for must in (
        "/",
        "/health",
        "/docs",
        "/redoc",
        "/openapi.json",
        "/static/app.js",
        "/static/docs/redoc.standalone.js",
    ):
        assert must in paths, must  # the walk found the page, the probes, the docs and the static files
    assert len(paths) >= 25
    for path in paths:
        get, head = client.get(path), client.head(path)
        assert get.status_code == 200, (path, get.text[:200])
        assert head.status_code == get.status_code, path
        assert head.content == b"", path
        g, h = dict(get.headers), dict(head.headers)
        if path == "/redoc":  # a fresh style nonce per answer (api/security.py)
            g.pop("content-security-policy"), h.pop("content-security-policy")
        if path == "/health":  # its counters (cache hits) may move between the two requests
            g.pop("content-length"), h.pop("content-length")
        assert h == g, path


def test_head_of_an_error_is_the_gets_error_without_its_body(client):
    for path, status in (("/terrains/nope", 404), ("/nowhere", 404), ("/cot?slope=9", 422)):
        get, head = client.get(path), client.head(path)
        assert (get.status_code, head.status_code) == (status, status), path
        assert head.content == b"" and head.headers["content-type"] == "application/json"
        if path != "/nowhere":  # its message names the method
            assert head.headers["content-length"] == get.headers["content-length"], path
    assert client.get("/nowhere").json()["error"]["message"] == "no such endpoint: GET /nowhere"
    assert client.head("/nowhere").headers["content-length"] == str(len(b"no such endpoint: HEAD /nowhere") + 43)


def test_head_where_there_is_no_get_is_405_naming_head(client):
    r = client.head("/route")
    assert r.status_code == 405 and r.content == b""
    assert r.headers["allow"] == "POST"
    r = client.request("PUT", "/terrains/cone_hill")
    assert r.json()["error"]["message"] == "PUT is not allowed on /terrains/cone_hill"
    assert r.headers["allow"] == "GET, HEAD, DELETE"  # HEAD wherever GET


# --------------------------------------------------------------------------------------------------------------
# 415


def test_every_endpoint_with_a_body_refuses_another_content_type(app, client):
    posts = [r.path for r in _routes(app.router.routes) if getattr(r, "body_field", None) is not None]
    assert sorted(posts) == ["/mission", "/range", "/robots", "/route", "/terrains"]
    for path in posts:
        r = client.post(path, content=b'{"terrain": "cone_hill"}', headers={"content-type": "text/plain"})
        assert r.status_code == 415, (path, r.text)
        err = r.json()["error"]
        assert err["code"] == "unsupported_media_type"
        expected = "multipart/form-data" if path == "/terrains" else "application/json"
        assert err["message"].startswith(f"'Content-Type' must be {expected}")
        assert err["message"].endswith(f"for POST {path}: 'text/plain'")


def test_a_json_body_sent_as_text_is_415_and_as_json_is_read(client):
    body = b'{"terrain": "cone_hill", "start": {"row": 10, "col": 10}, "goal": {"row": 20, "col": 20}}'
    r = client.post("/route", content=body, headers={"content-type": "text/plain; charset=utf-8"})
    assert r.status_code == 415
    assert r.json() == {
        "error": {
            "code": "unsupported_media_type",
            "message": "'Content-Type' must be application/json for POST /route: 'text/plain'",
        }
    }
    for ctype in ("application/json", "application/json; charset=utf-8", "application/vnd.hexcot+json"):
        assert client.post("/route", content=body, headers={"content-type": ctype}).status_code == 200, ctype
    r = client.post("/route", content=body)  # no Content-Type: FastAPI would not read it as JSON
    assert r.status_code == 415 and r.json()["error"]["message"].endswith("POST /route: none given")
    r = client.post(
        "/range", content=b"terrain=cone_hill", headers={"content-type": "application/x-www-form-urlencoded"}
    )
    assert r.status_code == 415


def test_an_upload_sent_as_json_is_415(client):
    r = client.post("/terrains", json={"file": "cone.npy", "cell_size": 1})
    assert r.status_code == 415
    assert r.json()["error"]["message"] == (
        "'Content-Type' must be multipart/form-data (the file as a part of the form) for POST /terrains: "
        "'application/json'"
    )
    r = client.post("/terrains", content=b"abc")
    assert r.status_code == 415 and r.json()["error"]["message"].endswith(": none given")


def test_415_is_documented_on_the_endpoints_with_a_body(client):
    schema = client.get("/openapi.json").json()
    for path in ("/route", "/range", "/robots", "/terrains"):
        assert "415" in schema["paths"][path]["post"]["responses"], path


# --------------------------------------------------------------------------------------------------------------
# Blank names


def _npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.zeros((4, 4)))
    return buf.getvalue()


@pytest.mark.parametrize("name", ["", "   ", " \u3000 "])
def test_a_blank_terrain_name_is_refused(client, name):
    r = client.post("/terrains", files={"file": ("flat.npy", _npy())}, data={"cell_size": "1", "name": name})
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "invalid_input" and err["field"] == "name"
    assert err["message"].startswith("'name' must not be blank (empty or only whitespace); leave it out")
    assert err["message"].endswith(repr(name))


def test_a_blank_crs_is_refused(client):
    r = client.post("/terrains", files={"file": ("flat.npy", _npy())}, data={"cell_size": "1", "crs": "  "})
    assert r.status_code == 422 and r.json()["error"]["field"] == "crs"


def test_a_terrain_name_is_stripped(client):
    r = client.post("/terrains", files={"file": ("flat.npy", _npy())}, data={"cell_size": "1", "name": "  my hill  "})
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "my hill" and r.json()["id"].startswith("my-hill-")
    r = client.post("/terrains", files={"file": ("flat.npy", _npy())}, data={"cell_size": "1"})
    assert r.status_code == 201 and r.json()["name"] == "flat"  # left out: the file name's stem


def test_the_schema_says_an_upload_name_is_not_blank(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    form = next(v for k, v in schemas.items() if k.startswith("Body_upload_terrain"))
    for key in ("name", "crs"):
        assert form["properties"][key]["allOf"] == [{"pattern": "\\S"}], key


@pytest.mark.parametrize("name", ["", "   ", " scout"])
def test_a_blank_robot_name_is_refused(client, name):
    r = client.post("/robots", json={"name": name, "params": {}})
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["field"] == "name" and err["message"].startswith("'name' must be 1-64 characters")


# --------------------------------------------------------------------------------------------------------------
# The page's ?terrain=


def test_the_page_on_an_unknown_terrain_says_so(client):
    r = client.get("/?terrain=does-not-exist")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("text/html")
    assert "No terrain &lsquo;does-not-exist&rsquo;" in r.text and 'href="/"' in r.text
    assert "<script" not in r.text and "style=" not in r.text  # nothing the CSP would block
    assert r.headers["content-security-policy"] == security.CSP
    r = client.get("/?terrain=%3Cb%3E")  # escaped, not markup
    assert r.status_code == 404 and "&lt;b&gt;" in r.text and "<b>" not in r.text
    for url in ("/?terrain=cone_hill", "/", "/?terrain="):
        r = client.get(url)
        assert r.status_code == 200 and r.text == (STATIC_DIR / "index.html").read_text(encoding="utf-8")


def test_with_a_token_file_the_page_does_not_tell_which_terrains_exist(tmp_path):
    token, line = new_token("read")
    tokens = tmp_path / "tokens"
    tokens.write_text(line + "\n")
    c = _client(create_app(Settings(data_dir=tmp_path / "data", token_file=tokens)))
    assert c.get("/?terrain=does-not-exist").status_code == 200  # an anonymous navigation: unchecked
    assert c.get("/?terrain=does-not-exist", headers={"authorization": f"Bearer {token}"}).status_code == 404
