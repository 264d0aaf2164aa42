"""Faults, limits and security basics: a missing, corrupt or foreign COT table stops ``hexcot serve`` with a
one-line message that says how to rebuild it; interrupted uploads leave nothing; after ``kill -9`` and a
restart every acknowledged (201) upload is there and intact; concurrent uploads, queries and listings are safe;
the storage cap, the time budget and the body limit answer with their documented errors; CORS is off unless
configured; no pickle; error bodies carry no traceback or path. See docs/hardening.md.
"""

from __future__ import annotations

import asyncio
import hashlib
import io
import json
import re
import socket
import subprocess
import threading
import time
import warnings
from pathlib import Path

import httpx
import numpy as np
import pytest
from live_server import HOST, LiveServer, clean_env, free_port, serve_command

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.errors import SettingsError
from hexcot.api.settings import FORM_OVERHEAD_BYTES, Settings
from hexcot.api.store import BUNDLED
from hexcot.costmodel.table import default_table_path

REPO = Path(__file__).resolve().parents[2]


def _client(app) -> TestClient:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, raise_server_exceptions=False)


def npy_bytes(heights) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(heights, dtype=float))
    return buf.getvalue()


def terrain_files(data_dir: Path) -> set[str]:
    d = data_dir / "terrains"
    return {p.name for p in d.iterdir()} if d.is_dir() else set()


def assert_clean(r) -> None:
    for leak in ("Traceback", "/tmp", "/work/", "site-packages", 'File "'):
        assert leak not in r.text, (leak, r.text)


# --------------------------------------------------------------------------------------------------------------
# A real `hexcot serve`


Server = LiveServer


# --------------------------------------------------------------------------------------------------------------
# The COT table


def _foreign_version_table(path: Path) -> None:
    with np.load(default_table_path(), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["metadata"]))
    meta["model_version"] = "ssl-0"
    arrays["metadata"] = np.array(json.dumps(meta, sort_keys=True))
    np.savez(path, **arrays)


def _altered_table(path: Path) -> None:
    with np.load(default_table_path(), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["cot_no_regen"] = arrays["cot_no_regen"] * 1.01
    np.savez(path, **arrays)


TABLE_FAULTS = {
    "missing": (lambda p: None, "not found"),
    "corrupt": (lambda p: p.write_bytes(default_table_path().read_bytes()[:5000]), "unreadable or corrupt"),
    "not-a-table": (lambda p: p.write_bytes(b"hello"), "unreadable or corrupt"),
    "other-model-version": (_foreign_version_table, "model version 'ssl-0'"),
    "altered": (_altered_table, "checksum"),
}


@pytest.mark.parametrize("fault", list(TABLE_FAULTS))
def test_serve_refuses_to_start_on_a_bad_table_and_says_how_to_rebuild(tmp_path, fault):
    make, needle = TABLE_FAULTS[fault]
    table = tmp_path / "table.npz"
    make(table)
    port = free_port()
    proc = subprocess.run(
        serve_command(port, tmp_path / "data"),
        capture_output=True,
        text=True,
        timeout=60,
        env=clean_env(HEXCOT_TABLE=str(table)),
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr  # one line, no traceback, no uvicorn start-up
    line = lines[0]
    assert line.startswith("hexcot serve: error: cannot start: ") and needle in line, line
    assert f"hexcot table build --out {table}" in line  # how to rebuild it, with the path it must go to
    with pytest.raises(OSError):  # nothing listens
        socket.create_connection((HOST, port), timeout=0.5).close()


# --------------------------------------------------------------------------------------------------------------
# Interrupted uploads


def _multipart(content: bytes, filename: str = "a.npy", boundary: str = "hexcot-test") -> tuple[bytes, str]:
    b = boundary.encode()
    body = (
        b"--" + b + b'\r\nContent-Disposition: form-data; name="cell_size"\r\n\r\n0.1\r\n'
        b"--"
        + b
        + b'\r\nContent-Disposition: form-data; name="file"; filename="'
        + filename.encode()
        + b'"\r\nContent-Type: application/octet-stream\r\n\r\n'
        + content
        + b"\r\n--"
        + b
        + b"--\r\n"
    )
    return body, f"multipart/form-data; boundary={boundary}"


def _asgi_post(app, body: bytes, content_type: str, *, cut: int, disconnect: bool) -> list[dict]:
    """POST /terrains straight to the ASGI app: the first ``cut`` bytes of ``body`` in 64 KiB pieces, then
    either the client disconnects, or the body just ends there (a truncated multipart form)."""
    pieces = [body[i : min(i + 65536, cut)] for i in range(0, cut, 65536)]
    sent: list[dict] = []

    async def receive():
        if pieces:
            piece = pieces.pop(0)
            return {"type": "http.request", "body": piece, "more_body": bool(pieces) or disconnect}
        await asyncio.sleep(0.01)
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": "/terrains",
        "raw_path": b"/terrains",
        "query_string": b"",
        "root_path": "",
        "headers": [(b"content-type", content_type.encode()), (b"content-length", str(len(body)).encode())],
        "client": ("127.0.0.1", 1),
        "server": ("127.0.0.1", 80),
        "state": {},
    }
    asyncio.run(app(scope, receive, send))
    return sent


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.99])
@pytest.mark.parametrize("disconnect", [True, False], ids=["client-disconnects", "truncated-multipart"])
def test_an_interrupted_upload_leaves_no_partial_terrain(tmp_path, fraction, disconnect):
    app = create_app(Settings(data_dir=tmp_path))
    body, ctype = _multipart(npy_bytes(np.random.default_rng(0).random((300, 300))))  # 720 KB
    sent = _asgi_post(app, body, ctype, cut=int(len(body) * fraction), disconnect=disconnect)
    start = next(m for m in sent if m["type"] == "http.response.start")
    assert start["status"] == 422  # never a 5xx; the client may be gone, but the answer is documented
    assert terrain_files(tmp_path) == set()
    assert _client(app).get("/terrains").json()["count"] == len(BUNDLED)  # the bundled ones only


def test_a_client_that_hangs_up_mid_upload_leaves_nothing_on_a_real_server(tmp_path):
    server = Server(tmp_path)
    try:
        body, ctype = _multipart(npy_bytes(np.random.default_rng(1).random((400, 400))))  # 1.3 MB
        head = (
            f"POST /terrains HTTP/1.1\r\nHost: {HOST}\r\nContent-Type: {ctype}\r\nContent-Length: {len(body)}\r\n\r\n"
        ).encode()
        for cut in (len(body) // 3, len(body) - 100):
            with socket.create_connection((HOST, server.port), timeout=10) as s:
                s.sendall(head + body[:cut])
            # the server notices the hang-up; give it a moment, then check that nothing was kept
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline and terrain_files(tmp_path):
                time.sleep(0.05)
            assert terrain_files(tmp_path) == set()
        r = httpx.post(
            f"{server.base}/terrains",
            files={"file": ("ok.npy", npy_bytes(np.zeros((5, 5))))},
            data={"cell_size": "0.1"},
            timeout=30,
        )
        assert r.status_code == 201, r.text  # and it still serves
    finally:
        server.stop()


# --------------------------------------------------------------------------------------------------------------
# kill -9 and restart; concurrency


def _sidecar_matches(data_dir: Path, tid: str) -> None:
    d = data_dir / "terrains"
    meta = json.loads((d / f"{tid}.json").read_text())
    assert meta["id"] == tid
    assert hashlib.sha256((d / f"{tid}.npz").read_bytes()).hexdigest() == meta["sha256"], tid
    with np.load(d / f"{tid}.npz", allow_pickle=False) as z:
        assert z["heights"].ndim == 2


def test_acknowledged_uploads_survive_kill_9_and_concurrency_is_safe(tmp_path):
    rng = np.random.default_rng(2)
    acknowledged: dict[str, str] = {}  # id -> sha256 the 201 reported
    server = Server(tmp_path)
    try:
        with httpx.Client(base_url=server.base, timeout=30) as http:
            for i in range(4):
                r = http.post(
                    "/terrains",
                    files={"file": (f"t{i}.npy", npy_bytes(rng.random((60, 60)) * 0.05))},
                    data={"cell_size": "0.05"},
                )
                assert r.status_code == 201, r.text
                acknowledged[r.json()["id"]] = r.json()["sha256"]

        # uploads in flight while the server is killed
        stop = threading.Event()

        def keep_uploading(seed: int) -> None:
            local = np.random.default_rng(seed)
            with httpx.Client(base_url=server.base, timeout=10) as http:
                while not stop.is_set():
                    try:
                        r = http.post(
                            "/terrains",
                            data={"cell_size": "0.05"},
                            files={"file": ("f.npy", npy_bytes(local.random((250, 250)) * 0.05))},
                        )
                    except httpx.TransportError:
                        return
                    if r.status_code == 201:
                        acknowledged[r.json()["id"]] = r.json()["sha256"]

        threads = [threading.Thread(target=keep_uploading, args=(s,)) for s in (10, 11)]
        for t in threads:
            t.start()
        deadline = time.monotonic() + 20
        while len(acknowledged) < 8 and time.monotonic() < deadline:
            time.sleep(0.02)
        server.kill()  # SIGKILL, mid-flight
        stop.set()
        for t in threads:
            t.join(timeout=15)
        assert len(acknowledged) >= 8
    finally:
        if server.proc.poll() is None:
            server.kill()

    # every acknowledged terrain is on disk, whole, before the restart touches anything
    for tid, sha in acknowledged.items():
        _sidecar_matches(tmp_path, tid)
        assert json.loads((tmp_path / "terrains" / f"{tid}.json").read_text())["sha256"] == sha

    server = Server(tmp_path)
    try:
        with httpx.Client(base_url=server.base, timeout=30) as http:
            listing = http.get("/terrains").json()
            uploaded = {t["id"] for t in listing["data"] if t["kind"] == "uploaded"}
            assert set(acknowledged) <= uploaded  # acknowledged: kept; in flight: kept or not, never half
            for tid in uploaded:
                _sidecar_matches(tmp_path, tid)
            for tid in list(acknowledged)[:3]:  # loads, checksum verified by the store, and plans
                r = http.post(
                    "/route",
                    json={
                        "terrain": tid,
                        "start": {"row": 0, "col": 0},
                        "goal": {"row": 59, "col": 59},
                        "profile": False,
                    },
                )
                assert r.status_code == 200, r.text
            _hammer(server.base, next(iter(acknowledged)), tmp_path)
    finally:
        server.stop()


def _hammer(base: str, tid: str, data_dir: Path) -> None:
    """Threads uploading, planning on one terrain and listing at once: no 5xx, no torn listing."""
    problems: list[str] = []
    created: list[str] = []
    lock = threading.Lock()
    left_by_the_kill = _temporaries(data_dir)  # hidden, never listed, removed once an hour old

    def note(what: str, r: httpx.Response, ok=(200, 201)) -> None:
        if r.status_code not in ok:
            with lock:
                problems.append(f"{what}: {r.status_code} {r.text[:200]}")

    def uploader(seed: int) -> None:
        local = np.random.default_rng(seed)
        with httpx.Client(base_url=base, timeout=30) as http:
            for _ in range(6):
                r = http.post(
                    "/terrains",
                    files={"file": ("c.npy", npy_bytes(local.random((40, 40)) * 0.02))},
                    data={"cell_size": "0.05"},
                )
                note("upload", r)
                if r.status_code == 201:
                    with lock:
                        created.append(r.json()["id"])

    def router(seed: int) -> None:
        local = np.random.default_rng(seed)
        with httpx.Client(base_url=base, timeout=30) as http:
            for _ in range(8):
                start, goal = local.integers(0, 60, 2).tolist(), local.integers(0, 60, 2).tolist()
                r = http.post(
                    "/route",
                    json={
                        "terrain": tid,
                        "start": {"row": start[0], "col": start[1]},
                        "goal": {"row": goal[0], "col": goal[1]},
                        "profile": False,
                    },
                )
                note("route", r)
                r = http.post(
                    "/range",
                    json={
                        "terrain": tid,
                        "start": {"row": start[0], "col": start[1]},
                        "battery": {"capacity_wh": 1e-5},
                    },
                )
                note("range", r)

    def lister() -> None:
        with httpx.Client(base_url=base, timeout=30) as http:
            seen = 0
            for _ in range(10):
                r = http.get("/terrains")
                note("list", r, ok=(200,))
                body = r.json()
                ids = [t["id"] for t in body["data"]]
                if len(ids) != len(set(ids)) or body["count"] != len(ids) or len(ids) < seen:
                    with lock:
                        problems.append(f"inconsistent listing: {len(ids)} ids after {seen}")
                seen = len(ids)
                for t in body["data"][-2:]:  # each listed terrain is fully there
                    note("get", http.get(f"/terrains/{t['id']}"), ok=(200,))

    threads = (
        [threading.Thread(target=uploader, args=(s,)) for s in (20, 21)]
        + [threading.Thread(target=router, args=(s,)) for s in (30, 31)]
        + [threading.Thread(target=lister)]
    )
    t0 = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=max(1.0, 90 - (time.monotonic() - t0)))
    assert not any(t.is_alive() for t in threads), "the hammering did not finish within 90 s"
    assert not problems, problems
    final = {t["id"] for t in httpx.get(f"{base}/terrains", timeout=30).json()["data"]}
    assert set(created) <= final and len(created) == 12
    for new in created:
        _sidecar_matches(data_dir, new)
    assert _temporaries(data_dir) <= left_by_the_kill  # the hammering left no temporary behind


def _temporaries(data_dir: Path) -> set[str]:
    return {n for n in terrain_files(data_dir) if n.startswith(".")}


# --------------------------------------------------------------------------------------------------------------
# Limits


def test_an_upload_over_the_storage_cap_is_507_and_leaves_nothing(tmp_path):
    app = create_app(Settings(data_dir=tmp_path, max_storage_bytes=40_000))
    client = _client(app)
    rng = np.random.default_rng(3)
    accepted = 0
    for i in range(20):
        before = terrain_files(tmp_path)
        r = client.post(
            "/terrains", files={"file": (f"s{i}.npy", npy_bytes(rng.random((40, 40))))}, data={"cell_size": "0.05"}
        )
        if r.status_code == 507:
            break
        assert r.status_code == 201, r.text
        accepted += 1
    else:
        pytest.fail("the storage cap was never reached")
    assert accepted >= 1
    err = r.json()["error"]
    assert err["code"] == "storage_full" and "max_storage_bytes" in err["message"] and err["field"] == "file"
    assert_clean(r)
    assert terrain_files(tmp_path) == before  # nothing of the refused upload
    assert app.state.store.usage_bytes() <= 40_000
    assert client.get("/terrains").json()["count"] == len(BUNDLED) + accepted
    openapi = client.get("/openapi.json").json()
    assert "507" in openapi["paths"]["/terrains"]["post"]["responses"]


def test_concurrent_uploads_never_pass_the_storage_cap(tmp_path):
    cap = 60_000  # about four of these terrains
    app = create_app(Settings(data_dir=tmp_path, max_storage_bytes=cap))
    codes: list[int] = []
    created: list[str] = []
    lock = threading.Lock()

    def uploader(seed: int) -> None:
        client = _client(app)
        rng = np.random.default_rng(seed)
        for _ in range(3):
            r = client.post(
                "/terrains", files={"file": ("c.npy", npy_bytes(rng.random((40, 40))))}, data={"cell_size": "0.05"}
            )
            with lock:
                codes.append(r.status_code)
                if r.status_code == 201:
                    created.append(r.json()["id"])

    threads = [threading.Thread(target=uploader, args=(s,)) for s in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert set(codes) <= {201, 507} and 201 in codes and 507 in codes, codes
    assert app.state.store.usage_bytes() <= cap
    assert terrain_files(tmp_path) == {f"{tid}.{ext}" for tid in created for ext in ("npz", "json")}


def _over_budget_query(client, terrain: str = "switchback_hill") -> httpx.Response:
    return client.post(
        "/route",
        json={"terrain": terrain, "start": {"row": 0, "col": 0}, "goal": {"row": 120, "col": 120}, "profile": False},
    )


def test_a_query_over_the_time_budget_ends_with_over_limit_and_frees_the_worker(tmp_path):
    # a fixed settle rate makes the cell budget exact: 0.5 s at 2000 cells/s = 1000 cells
    app = create_app(Settings(data_dir=tmp_path, time_budget_s=0.5, settle_rate=2000.0, max_concurrent_queries=1))
    client = _client(app)
    assert client.get("/health").json()["limits"]["time_budget_s"] == 0.5
    r = _over_budget_query(client)
    err = r.json()["error"]
    assert r.status_code == 422 and err["code"] == "over_limit", r.text
    assert "time_budget_s" in err["message"] and "1000 cells" in err["message"]
    # the only query slot is free again (taken at once, not waited for), and a small query is answered
    assert app.state.queries.acquire(blocking=False)
    app.state.queries.release()
    r = client.post(
        "/route",
        json={
            "terrain": "switchback_hill",
            "start": {"row": 5, "col": 5},
            "goal": {"row": 8, "col": 9},
            "profile": False,
        },
    )
    assert r.status_code == 200 and r.json()["settled_cells"] <= 1000, r.text
    # a battery adds the way-back search: the budget is shared, 500 cells each
    r = client.post(
        "/route",
        json={
            "terrain": "switchback_hill",
            "start": {"row": 5, "col": 5},
            "goal": {"row": 60, "col": 60},
            "battery": {"capacity_wh": 1},
        },
    )
    assert r.status_code == 422 and "500 cells for each of its 2 search(es)" in r.json()["error"]["message"]


def test_the_measured_time_budget_bounds_the_search_time(tmp_path):
    """With the rate measured at start-up, an over-budget search stops within a few budgets of wall time."""
    rng = np.random.default_rng(4)
    heights = np.cumsum(rng.normal(0, 2e-4, (700, 700)), axis=0)
    big = Settings(data_dir=tmp_path, time_budget_s=60.0)
    client = _client(create_app(big))
    tid = client.post("/terrains", files={"file": ("big.npy", npy_bytes(heights))}, data={"cell_size": "0.05"}).json()[
        "id"
    ]
    # a one-way range on a large battery settles every cell: the search's worst case
    query = {"terrain": tid, "start": {"row": 350, "col": 350}, "battery": {"capacity_wh": 1.0}, "connectivity": 32}
    assert client.post("/range", json=query).status_code == 200  # prepares (and caches) the graph

    def timed(c):
        t0 = time.perf_counter()
        out = c.post("/range", json=query)
        return time.perf_counter() - t0, out

    # Each side the fastest of a few runs in turn: a loaded machine slows single runs by whole seconds, and
    # interleaving them exposes both to the same load.
    budget = 0.02
    tight = _client(create_app(Settings(data_dir=tmp_path, time_budget_s=budget)))
    tight.app.state.graphs = client.app.state.graphs  # same prepared graph: time the search alone
    tight.app.state.store = client.app.state.store
    runs_full, runs_tight = [], []
    for _ in range(3):
        runs_full.append(timed(client))
        runs_tight.append(timed(tight))
    full_s, full = min(runs_full, key=lambda x: x[0])
    tight_s, r = min(runs_tight, key=lambda x: x[0])
    assert r.status_code == 422 and r.json()["error"]["code"] == "over_limit", r.text
    assert full.status_code == 200 and full.json()["settled_cells"] > 400_000
    # the refusal costs the budget plus the request's own overhead, far less than the full search (which the
    # rate's safety factor of 0.5 keeps above the budget); loose bounds: two shared cores, other jobs running
    assert tight_s < max(0.5 * full_s, 10 * budget + 0.2), (tight_s, full_s)


def test_the_body_limit_applies_before_parsing(tmp_path):
    app = create_app(Settings(data_dir=tmp_path, max_upload_bytes=1000))
    limit = 1000 + FORM_OVERHEAD_BYTES
    for path, ctype in (("/route", "application/json"), ("/terrains", "multipart/form-data; boundary=x")):
        read = 0
        first = (
            b'--x\r\nContent-Disposition: form-data; name="file"; filename="a.npy"\r\n\r\n'
            if path == "/terrains"
            else b""
        )

        async def receive(first=first):  # bound per iteration (the closures run within it)
            nonlocal read
            piece = (first if read == 0 else b"") + b" " * 65536
            read += len(piece)
            return {"type": "http.request", "body": piece, "more_body": True}

        sent = []

        async def send(message, sent=sent):
            sent.append(message)

        def scope(length: int | None, path=path, ctype=ctype) -> dict:
            headers = [(b"content-type", ctype.encode())]
            if length is not None:
                headers.append((b"content-length", str(length).encode()))
            return {
                "type": "http",
                "asgi": {"version": "3.0"},
                "http_version": "1.1",
                "method": "POST",
                "scheme": "http",
                "path": path,
                "raw_path": path.encode(),
                "query_string": b"",
                "root_path": "",
                "headers": headers,
                "client": ("127.0.0.1", 1),
                "server": ("127.0.0.1", 80),
                "state": {},
            }

        asyncio.run(app(scope(10**10), receive, send))  # declared too large: refused unread
        assert read == 0 and sent[0]["status"] == 413
        assert json.loads(sent[1]["body"])["error"]["code"] == "too_large"
        sent.clear()
        read = 0
        asyncio.run(app(scope(None), receive, send))  # no length: cut off as soon as the count passes
        assert sent[0]["status"] == 413 and read <= limit + 2 * 65536
    assert terrain_files(tmp_path) == set()


def test_max_cells_is_configurable_and_refuses_before_reading(tmp_path):
    client = _client(create_app(Settings(data_dir=tmp_path, max_cells=100)))
    r = client.post("/terrains", files={"file": ("a.npy", npy_bytes(np.zeros((11, 10))))}, data={"cell_size": "1"})
    assert r.status_code == 422 and "max_cells = 100" in r.json()["error"]["message"]
    r = client.post("/terrains", files={"file": ("a.npy", npy_bytes(np.zeros((10, 10))))}, data={"cell_size": "1"})
    assert r.status_code == 201
    limits = client.get("/health").json()["limits"]
    assert limits["max_cells"] == 100 and limits["settle_rate_cells_per_s"] > 0


def test_limits_come_from_the_environment_and_bad_values_name_the_variable():
    s = Settings.from_env(
        {
            "HEXCOT_MAX_STORAGE_BYTES": "1_000_000",
            "HEXCOT_TIME_BUDGET_S": "2.5",
            "HEXCOT_SETTLE_RATE": "1e6",
            "HEXCOT_CORS_ORIGINS": "https://a.example, http://x:8080",
        }
    )
    assert (s.max_storage_bytes, s.time_budget_s, s.settle_rate) == (1_000_000, 2.5, 1e6)
    assert s.cors_origins == ("https://a.example", "http://x:8080")
    for var, value in (
        ("HEXCOT_TIME_BUDGET_S", "0"),
        ("HEXCOT_TIME_BUDGET_S", "nan"),
        ("HEXCOT_MAX_STORAGE_BYTES", "lots"),
        ("HEXCOT_CORS_ORIGINS", "https://a.example/path"),
        ("HEXCOT_SETTLE_RATE", "-1"),
    ):
        with pytest.raises(SettingsError, match=var):
            Settings.from_env({var: value})


# --------------------------------------------------------------------------------------------------------------
# Security basics


def test_cors_is_off_unless_configured(tmp_path):
    origin = {"Origin": "https://evil.example"}
    preflight = {**origin, "Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "content-type"}
    off = _client(create_app(Settings(data_dir=tmp_path)))
    for r in (off.get("/health", headers=origin), off.options("/route", headers=preflight)):
        assert not any(k.lower().startswith("access-control-") for k in r.headers), dict(r.headers)

    on = _client(create_app(Settings(data_dir=tmp_path, cors_origins=("https://app.example",))))
    r = on.get("/health", headers={"Origin": "https://app.example"})
    assert r.headers["access-control-allow-origin"] == "https://app.example"
    assert "access-control-allow-credentials" not in r.headers
    r = on.options("/route", headers={**preflight, "Origin": "https://app.example"})
    assert r.status_code == 200 and "POST" in r.headers["access-control-allow-methods"]
    r = on.get("/health", headers=origin)  # an origin not in the list gets nothing
    assert "access-control-allow-origin" not in r.headers
    r = on.post("/route", headers={"Origin": "https://app.example", "Content-Type": "application/json"}, content=b"x")
    assert r.status_code == 422 and r.headers["access-control-allow-origin"] == "https://app.example"


SOURCES = [p for d in ("api", "planner", "costmodel", "benchmarks") for p in (REPO / d).rglob("*.py")]


def test_no_pickle_anywhere():
    assert SOURCES
    for path in SOURCES + [p for p in (REPO / "tests").rglob("*.py") if p != Path(__file__).resolve()]:
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(REPO)
        assert not re.search(r"^\s*(import|from)\s+(c?pickle|dill|joblib|shelve|marshal)\b", text, re.M), rel
        assert "pickle.load" not in text and "yaml.load(" not in text, rel
        for call in re.finditer(r"\bnp\.load\(", text):
            depth, i = 0, call.end() - 1
            while True:  # the call's text up to its closing parenthesis
                depth += {"(": 1, ")": -1}.get(text[i], 0)
                if depth == 0:
                    break
                i += 1
            assert "allow_pickle=False" in text[call.start() : i], f"{rel}: {text[call.start() : i + 1]}"


def test_forced_errors_carry_no_trace_or_path(tmp_path, monkeypatch):
    client = _client(create_app(Settings(data_dir=tmp_path)))
    from hexcot.planner import GridGraph

    def boom(*a, **k):
        raise RuntimeError(f"secret detail at {tmp_path}/x.py line 3")

    monkeypatch.setattr(GridGraph, "route", boom)
    r = client.post(
        "/route", json={"terrain": "switchback_hill", "start": {"row": 1, "col": 1}, "goal": {"row": 5, "col": 5}}
    )
    assert r.status_code == 500 and r.json() == {"error": {"code": "internal", "message": "internal error"}}
    tid = client.post(
        "/terrains", files={"file": ("a.npy", npy_bytes(np.zeros((5, 5))))}, data={"cell_size": "1"}
    ).json()["id"]
    (tmp_path / "terrains" / f"{tid}.npz").write_bytes(b"damaged")  # fails its checksum when loaded
    for r in (
        client.post("/route", json={"terrain": tid, "start": {"row": 0, "col": 0}, "goal": {"row": 1, "col": 1}}),
        client.post("/terrains", files={"file": ("x.tif", b"II*\x00junk")}),
        client.post("/terrains", files={"file": ("x.npz", b"PK\x03\x04junk")}),
        client.post("/route", content=b"{bad json", headers={"content-type": "application/json"}),
        client.get("/terrains/" + "a" * 300),
        client.delete("/terrains"),
    ):
        assert r.status_code in (404, 405, 410, 422, 500), r.text  # 410: the damaged .npz is quarantined
        assert set(r.json()) == {"error"}
        assert_clean(r)
        assert str(tmp_path) not in r.text and "secret" not in r.text
