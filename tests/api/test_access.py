"""Access control and fair use through the app: the 401/403/204/404 matrix of every write endpoint and role, reads
with a token file, the read-only default for anonymous clients beyond loopback, and 429 with Retry-After."""

import io
import json
import logging

import numpy as np
import pytest
from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.auth import new_token
from hexcot.api.settings import Settings
from hexcot.costmodel.params import ROBOTS

ROUTE = {"terrain": "switchback_hill", "start": {"x": 0.25, "y": 3.0}, "goal": {"x": 1.0, "y": 3.0}, "profile": False}
TWIN = ROBOTS["heavy-60g"].to_dict()  # a robot whose table ships: adding it builds nothing


@pytest.fixture(scope="module")
def tokens():
    return {role: new_token(role) for role in ("read", "write", "admin")} | {"write2": new_token("write")}


@pytest.fixture
def client(tmp_path, tokens):
    path = tmp_path / "tokens"
    path.write_text("# test tokens\n" + "\n".join(line for _, line in tokens.values()) + "\n")
    with TestClient(create_app(Settings(data_dir=tmp_path / "data", token_file=path))) as c:
        yield c


def auth(tokens, who):
    return {} if who is None else {"Authorization": f"Bearer {tokens[who][0] if who in tokens else who}"}


def upload(client, headers, name="flat"):
    buf = io.BytesIO()
    np.save(buf, np.zeros((12, 12)))
    files = {"file": (f"{name}.npy", buf.getvalue())}
    return client.post("/terrains", files=files, data={"cell_size": "0.05", "name": name}, headers=headers)


def test_every_write_endpoint_and_role(client, tokens, caplog):
    caplog.set_level(logging.DEBUG)
    # POST /terrains
    for who, status in ((None, 401), ("not-a-token", 401), ("read", 403), ("write", 201), ("admin", 201)):
        r = upload(client, auth(tokens, who))
        assert r.status_code == status, (who, r.text)
        if status == 401:
            assert r.json()["error"]["code"] == "unauthorized" and r.headers["www-authenticate"].startswith("Bearer")
        if status == 403:
            assert r.json()["error"]["code"] == "forbidden" and "'write' role" in r.json()["error"]["message"]
    mine = upload(client, auth(tokens, "write"), "mine").json()
    assert mine["owner"] and mine["owner"] != "anonymous"
    tid = mine["id"]
    # DELETE /terrains/{id}: the owner or an admin; never a bundled one
    for who, status in ((None, 401), ("read", 403), ("write2", 403)):
        assert client.delete(f"/terrains/{tid}", headers=auth(tokens, who)).status_code == status, who
    assert client.delete(f"/terrains/{tid}", headers=auth(tokens, "write")).status_code == 204
    assert client.delete(f"/terrains/{tid}", headers=auth(tokens, "write")).status_code == 404
    assert client.get(f"/terrains/{tid}", headers=auth(tokens, "read")).status_code == 404
    other = upload(client, auth(tokens, "write2"), "theirs").json()["id"]
    assert client.delete(f"/terrains/{other}", headers=auth(tokens, "admin")).status_code == 204
    r = client.delete("/terrains/switchback_hill", headers=auth(tokens, "admin"))
    assert r.status_code == 403 and "bundled" in r.json()["error"]["message"]
    assert client.delete("/terrains/no-such-1234abcd", headers=auth(tokens, "admin")).status_code == 404
    # POST /robots and DELETE /robots/{id}
    body = {"name": "twin", "params": TWIN}
    for who, status in ((None, 401), ("read", 403), ("write", 200)):
        assert client.post("/robots", json=body, headers=auth(tokens, who)).status_code == status, who
    for who, status in ((None, 401), ("read", 403), ("write2", 403)):
        assert client.delete("/robots/twin", headers=auth(tokens, who)).status_code == status, who
    assert client.delete("/robots/twin", headers=auth(tokens, "write")).status_code == 204
    assert client.delete("/robots/twin", headers=auth(tokens, "write")).status_code == 404
    assert client.post("/robots", json=body, headers=auth(tokens, "write2")).status_code == 200
    assert client.delete("/robots/twin", headers=auth(tokens, "admin")).status_code == 204
    assert client.delete("/robots/heavy-60g", headers=auth(tokens, "admin")).status_code == 403
    # no token ever appears in a body or a log line
    text = caplog.text
    for token, _ in tokens.values():
        assert token not in text


def test_reads_need_a_token_with_a_token_file_but_health_the_page_and_docs_do_not(client, tokens):
    assert client.get("/terrains").status_code == 401
    assert client.post("/route", json=ROUTE).status_code == 401
    assert client.get("/terrains", headers=auth(tokens, "read")).status_code == 200
    r = client.post("/route", json=ROUTE, headers=auth(tokens, "read"))
    assert r.status_code == 200 and r.json()["energy_j"] > 0
    for path in ("/health", "/", "/static/app.js", "/openapi.json", "/docs"):
        assert client.get(path).status_code == 200, path


def test_beyond_loopback_without_tokens_writes_are_off_and_say_how_to_enable_them(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, anonymous_writes=False))) as c:
        assert c.get("/terrains").status_code == 200 and c.post("/route", json=ROUTE).status_code == 200
        r = upload(c, {})
        assert r.status_code == 403
        message = r.json()["error"]["message"]
        assert "--token-file" in message and "--allow-anonymous-writes" in message
        assert c.post("/robots", json={"name": "twin", "params": TWIN}).status_code == 403
        assert not list((tmp_path / "terrains").glob("*.npz"))
    with TestClient(create_app(Settings(data_dir=tmp_path))) as c:  # the default (a loopback service)
        up = upload(c, {})
        assert up.status_code == 201 and up.json()["owner"] is None
        assert c.delete(f"/terrains/{up.json()['id']}").status_code == 204


def test_a_client_over_its_rate_limit_gets_429_with_retry_after(tmp_path):
    settings = Settings(data_dir=tmp_path, rate_queries="1/min burst 2", rate_uploads="1/h burst 1")
    with TestClient(create_app(settings)) as c:
        assert [c.post("/route", json=ROUTE).status_code for _ in range(2)] == [200, 200]
        r = c.post("/route", json=ROUTE)
        assert r.status_code == 429 and r.json()["error"]["code"] == "rate_limited"
        assert r.json()["error"]["reason"] == "queries" and 1 <= int(r.headers["retry-after"]) <= 60
        assert c.post("/range", json={**ROUTE, "battery": {"capacity_wh": 1e-5}}).status_code == 429
        assert c.get("/terrains").status_code == 200  # reads are not limited
        assert upload(c, {}).status_code == 201
        r = upload(c, {})
        assert r.status_code == 429 and r.json()["error"]["reason"] == "uploads"
        assert int(r.headers["retry-after"]) > 60
        assert json.loads(c.get("/health").text)["limits"]["rate_limits_per_client"]["queries"] == "1/min burst 2"


def test_a_bad_token_file_stops_the_start_naming_the_line(tmp_path):
    from hexcot.api.errors import SettingsError

    path = tmp_path / "tokens"
    path.write_text("write sha256:nothex\n")
    with pytest.raises(SettingsError, match="line 1: expected 'ROLE sha256:HEX'"):
        create_app(Settings(data_dir=tmp_path, token_file=path))


@pytest.mark.parametrize(
    "host, flag, writes",
    [("127.0.0.1", False, "1"), ("::1", False, "1"), ("0.0.0.0", False, "0"), ("0.0.0.0", True, "1")],
)
def test_hexcot_serve_takes_anonymous_writes_only_on_loopback_unless_told(
    tmp_path, monkeypatch, capsys, host, flag, writes
):
    from hexcot.api import server

    seen = {}
    for var in ("HEXCOT_TOKEN_FILE", "HEXCOT_ANONYMOUS_WRITES", "HEXCOT_DATA_DIR", "HEXCOT_MAX_QUERIES"):  # restored
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(server, "run_supervised", lambda *a: seen.update(env=dict(__import__("os").environ)))
    server.serve(host=host, port=8125, workers=2, data_dir=tmp_path / "d", allow_anonymous_writes=flag)
    assert seen["env"]["HEXCOT_ANONYMOUS_WRITES"] == writes
    # searches are CPU-bound: the CPUs shared among the workers, not each worker's own
    assert seen["env"]["HEXCOT_MAX_QUERIES"] == str(max(1, (__import__("os").cpu_count() or 1) // 2))
    err = capsys.readouterr().err
    assert ("writes are off (403)" in err) == (writes == "0")


def test_hexcot_serve_refuses_a_bad_token_file_before_starting_workers(tmp_path, monkeypatch):
    from hexcot.api import server

    for var in ("HEXCOT_TOKEN_FILE", "HEXCOT_ANONYMOUS_WRITES", "HEXCOT_DATA_DIR", "HEXCOT_MAX_QUERIES"):
        monkeypatch.delenv(var, raising=False)
    path = tmp_path / "tokens"
    path.write_text("admin sha256:xyz\n")
    monkeypatch.setattr(server, "run_supervised", lambda *a: pytest.fail("started"))
    with pytest.raises(SystemExit, match="cannot start: token file .*line 1"):
        server.serve(data_dir=tmp_path / "d", token_file=path)
    token, line = new_token("admin")
    path.write_text(line + "\n")
    seen = {}
    monkeypatch.setattr(server, "run_supervised", lambda *a: seen.update(env=dict(__import__("os").environ)))
    server.serve(data_dir=tmp_path / "d", token_file=path)
    assert seen["env"]["HEXCOT_TOKEN_FILE"] == str(path.resolve()) and seen["env"]["HEXCOT_ANONYMOUS_WRITES"] == "0"
