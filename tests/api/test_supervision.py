"""The service survives a worker's death: gunicorn's supervisor replaces it while the other keeps serving
(api/server.py), with a backoff and a give-up rule for crash loops."""

import os
import signal
import threading
import time
from pathlib import Path

import httpx
import pytest
from live_server import LiveServer

from hexcot.api import server


def children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(entry.name))
    return sorted(out)


class FakeServer:
    def __init__(self):
        self.lines = []
        self.log = self

    def error(self, msg, *args):
        self.lines.append(("error", msg % args))

    def warning(self, msg, *args):
        self.lines.append(("warning", msg % args))


class FakeWorker:
    pid = 1234


def test_a_crash_loop_backs_off_then_gives_up_and_says_so():
    from gunicorn.errors import HaltServer

    now = [0.0]
    slept = []
    deaths = server._Deaths(clock=lambda: now[0], sleep=slept.append)
    srv = FakeServer()
    deaths.pre_fork(srv, FakeWorker())  # the first workers start at once
    assert slept == []
    for _ in range(server.GIVE_UP_DEATHS - 1):
        deaths.child_exit(srv, FakeWorker())
        deaths.pre_fork(srv, FakeWorker())
        now[0] += 1.0
    backoff = server.RESTART_BACKOFF_S
    assert slept == [backoff[min(i, len(backoff) - 1)] for i in range(1, server.GIVE_UP_DEATHS - 1)]
    assert slept[0] == 0.5 and max(slept) == 8.0  # the second death in a row waits, the first did not
    deaths.child_exit(srv, FakeWorker())
    with pytest.raises(HaltServer) as exc:
        deaths.pre_fork(srv, FakeWorker())
    assert exc.value.exit_status == 1 and f"{server.GIVE_UP_DEATHS} workers died" in exc.value.reason
    assert ("error", f"hexcot: giving up: {server.GIVE_UP_DEATHS} workers died within 60 s; stopping the service") in (
        srv.lines
    )
    # deaths age out of the window: a worker that dies once an hour is always replaced at once
    now[0] += 3600
    slept.clear()
    deaths.child_exit(srv, FakeWorker())
    deaths.pre_fork(srv, FakeWorker())
    assert slept == []
    # workers stopped by a shutdown are not deaths
    srv.hexcot_stopping = True
    n = len(deaths.times)
    deaths.child_exit(srv, FakeWorker())
    assert len(deaths.times) == n


def test_kill_9_of_a_worker_loses_only_its_requests_in_flight_and_it_is_replaced(tmp_path):
    srv = LiveServer(tmp_path / "data", "--workers", "2")
    try:
        master = srv.proc.pid
        deadline = time.monotonic() + 30
        while len(children(master)) < 2:  # both workers up
            assert time.monotonic() < deadline
            time.sleep(0.1)
        before = children(master)
        stop = threading.Event()
        results = {"ok": 0, "failed": 0}
        lock = threading.Lock()
        body = {"terrain": "switchback_hill", "start": {"x": 0.25, "y": 3.0}, "goal": {"x": 1.0, "y": 3.0}}

        def client():
            while not stop.is_set():
                try:  # a fresh connection each time: the kernel spreads them over both workers' sockets
                    r = httpx.post(f"{srv.base}/route", json={**body, "profile": False}, timeout=30)
                    good = r.status_code == 200
                except httpx.TransportError:
                    good = False
                with lock:
                    results["ok" if good else "failed"] += 1

        def wait_for_ok(n: int, what: str) -> int:
            """Wait (deadline 60 s) until ``n`` requests have succeeded; the count then. No fixed count in a fixed
            time: a loaded machine serves fewer requests a second, never none."""
            deadline = time.monotonic() + 60
            while True:
                with lock:
                    ok = results["ok"]
                if ok >= n:
                    return ok
                assert time.monotonic() < deadline, f"{what}: {results} after 60 s"
                time.sleep(0.05)

        threads = [threading.Thread(target=client) for _ in range(4)]
        for t in threads:
            t.start()
        ok_before = wait_for_ok(8, "the service before the kill")
        assert results["failed"] == 0, results
        os.kill(before[0], signal.SIGKILL)  # as the OOM killer would
        deadline = time.monotonic() + 30
        while True:  # the supervisor forks a replacement
            now = children(master)
            if len(now) == 2 and before[0] not in now:
                break
            assert time.monotonic() < deadline, f"no replacement worker: {now}"
            time.sleep(0.05)
        # the service goes on serving: 20 more requests answered after the kill (the deadline is the check)
        wait_for_ok(ok_before + 20, "the service after the kill")
        stop.set()
        for t in threads:
            t.join(timeout=60)
        # The other worker kept serving throughout; only the requests in flight on the killed one failed: at most
        # one per client thread (each has one request outstanding at a time).
        assert results["failed"] <= len(threads), results
        assert httpx.get(f"{srv.base}/health", timeout=10).status_code == 200
        assert srv.proc.poll() is None  # the service did not exit
        log = srv.output()
        assert "was sent SIGKILL" in log and f"hexcot: worker (pid {before[0]}) died; replacing it" in log
    finally:
        srv.stop()
