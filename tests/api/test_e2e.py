"""End to end: ``hexcot serve`` as a real process on a loopback port, driven with httpx, then stopped."""

from __future__ import annotations

import io
import signal
import socket
import subprocess
import time

import httpx
import numpy as np
import pytest
from live_server import HOST, LiveServer, clean_env, free_port, serve_command

from hexcot.api.store import BUNDLED_DIR
from hexcot.planner import Battery, Cell, load_terrain, plan_route, reachable

REL = 1e-12


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data_dir = tmp_path_factory.mktemp("e2e-data")
    with LiveServer(data_dir) as srv:
        yield srv.base, data_dir, srv


def test_route_and_range_over_http(server):
    base, _, _ = server
    with httpx.Client(base_url=base, timeout=30) as http:
        r = http.post(
            "/route",
            json={
                "terrain": "switchback_hill",
                "start": {"row": 60, "col": 5},
                "goal": {"row": 60, "col": 60},
                "battery": {"capacity_wh": 0.0005},
            },
        )
        assert r.status_code == 200, r.text
        route = r.json()
        cone = load_terrain(BUNDLED_DIR / "switchback_hill.npz")
        want = plan_route(cone, Cell(60, 5), Cell(60, 60), battery=Battery(0.0005))
        assert route["energy_j"] == pytest.approx(want.energy_j, rel=REL)
        assert route["distance_m"] == pytest.approx(want.distance_m, rel=REL)
        assert route["battery"]["used_fraction"] == pytest.approx(want.battery.used_fraction, rel=REL)
        assert route["geojson"]["geometry"]["type"] == "LineString"

        r = http.post(
            "/range",
            json={
                "terrain": "switchback_hill",
                "start": {"x": 0.25, "y": 3.0},
                "battery": {"capacity_wh": 5e-5},
                "round_trip": True,
            },
        )
        assert r.status_code == 200, r.text
        rng = r.json()
        want = reachable(cone, (0.25, 3.0), Battery(5e-5), round_trip=True)
        assert rng["area_m2"] == pytest.approx(want.area_m2, rel=REL)
        assert rng["farthest"]["distance_m"] == pytest.approx(want.farthest["distance_m"], rel=REL)

        health = http.get("/health").json()
        assert health["graph_cache"]["misses"] == 1 and health["graph_cache"]["hits"] == 1


def test_upload_and_errors_over_http(server):
    base, data_dir, _ = server
    buf = io.BytesIO()
    np.save(buf, np.zeros((8, 9)))
    with httpx.Client(base_url=base, timeout=30) as http:
        r = http.post("/terrains", files={"file": ("flat.npy", buf.getvalue())}, data={"cell_size": "0.05"})
        assert r.status_code == 201, r.text
        tid = r.json()["id"]
        assert (data_dir / "terrains" / f"{tid}.npz").is_file()
        r = http.post("/route", json={"terrain": tid, "start": {"row": 0, "col": 0}, "goal": {"row": 7, "col": 8}})
        assert r.status_code == 200 and r.json()["energy_j"] > 0
        r = http.post(
            "/route", json={"terrain": "switchback_hill", "start": {"x": True, "y": 0}, "goal": {"x": 1, "y": 1}}
        )
        assert r.status_code == 422 and r.json()["error"]["field"] == "start.x"
        assert http.get("/terrains/nope").json()["error"]["code"] == "not_found"


def test_a_huge_declared_body_is_refused_before_it_is_sent(server):
    base, _, _ = server
    port = int(base.rsplit(":", 1)[1])
    with socket.create_connection((HOST, port), timeout=10) as s:
        s.sendall(
            b"POST /terrains HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
            b"Content-Length: 10000000000\r\n\r\n"
        )  # 10 GB promised, nothing sent
        reply = b""
        while b"\r\n\r\n" not in reply or not reply.rstrip().endswith(b"}"):
            chunk = s.recv(65536)
            if not chunk:
                break
            reply += chunk
    head, _, body = reply.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 413") and b'"too_large"' in body


def test_the_server_stops_cleanly(server):
    _, _, srv = server
    srv.stop()
    assert srv.proc.returncode in (0, -signal.SIGINT)
    assert "Traceback" not in srv.output()


def test_serve_refuses_to_start_without_a_table(tmp_path):
    env = clean_env(HEXCOT_TABLE=str(tmp_path / "missing.npz"))
    proc = subprocess.run(serve_command(free_port(), tmp_path), capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 1
    assert "COT table not found" in proc.stderr and "hexcot table build" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_two_workers_share_uploads_and_die_with_the_parent(tmp_path):
    """--workers 2 runs a process per worker, each with its own SO_REUSEPORT socket (api/server.py)."""
    srv = LiveServer(tmp_path / "data", "--workers", "2")
    base, port = srv.base, srv.port
    try:
        buf = io.BytesIO()
        np.save(buf, np.zeros((20, 20)))
        up = httpx.post(
            f"{base}/terrains",
            files={"file": ("flat.npy", buf.getvalue())},
            data={"cell_size": "0.05", "name": "flat"},
            timeout=30,
        )
        assert up.status_code == 201, up.text
        tid = up.json()["id"]
        for _ in range(12):  # fresh connections: the kernel spreads them over both workers' sockets
            with httpx.Client(base_url=base, timeout=30) as http:
                assert tid in [t["id"] for t in http.get("/terrains").json()["data"]]
                r = http.post(
                    "/route",
                    json={
                        "terrain": tid,
                        "start": {"row": 0, "col": 0},
                        "goal": {"row": 19, "col": 19},
                        "profile": False,
                    },
                )
                assert r.status_code == 200, r.text
    finally:
        srv.kill()  # kill -9 of the supervisor: its workers must not keep the port
    deadline = time.monotonic() + 10
    while True:
        with socket.socket() as s:
            if s.connect_ex((HOST, port)) != 0:
                break
        assert time.monotonic() < deadline, "a worker outlived its parent and still holds the port"
        time.sleep(0.2)
