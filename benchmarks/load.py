"""Load test of the HTTP service: wrk against a real ``hexcot serve`` on loopback, bounded in time.

For each worker count the script starts ``hexcot serve --host 127.0.0.1 --port <free port> --workers N
--data-dir <tmp dir>`` as a subprocess, waits for ``GET /health``, uploads a seeded synthetic 256 x 256 terrain
(``POST /terrains``, a .npy of gentle rough ground at 0.02 m cells, slopes of about +-0.1 rad, 0.1 % nodata
cells), picks a seeded set of start/goal pairs that all have a route (each checked once with ``POST /route``,
which also builds the graph), then runs each scenario: a short unmeasured warm-up (every worker gets its graph
cached, its numba kernels loaded and its thread pool started; with several workers a first warm-up opens a new
connection per request so that all of them get traffic), then the measured run; then it stops the server.

Scenarios (16 concurrent clients = 16 keep-alive connections, closed loop, by default):
  route   ``POST /route`` only, start/goal drawn at random from 64 seeded pairs, all on the cached graph;
  mixed   70 % ``POST /route``, 20 % ``POST /range`` (a 5e-6 Wh battery, one way), 10 % ``GET /cot``.
While a run goes, the resident memory of the server (the sum of RSS over the uvicorn master, its workers and any
other descendant, read from /proc every 0.5 s) and its CPU time are sampled. Reported per run: requests, req/s,
p50/p95/p99/max latency (wrk's own histogram, microsecond resolution), errors (socket errors, timeouts and
HTTP status >= 400, counted by wrk; plus tracebacks in the server log), RSS at the start, peak and end of the
run, the server's and the load generator's CPU use (200 % = both cores), and whether the target is met. The
per-process CPU split and how the connections are spread over the processes are printed as each run ends and
kept in --json, with the status counts and the graph cache's counters.

Target (the issue), on a 2-core machine: route >= 100 req/s with p99 <= 200 ms, zero errors, memory flat
(RSS end - start <= max(16 MiB, 5 % of start)). For mixed: zero errors, flat memory and p99 <= 200 ms. The exit
status is 0 when every run meets its target, 1 otherwise.

With ``--workers 2`` each worker has its own SO_REUSEPORT socket (gunicorn's ``reuse_port``), so the kernel spreads
the 16 keep-alive connections over them (the printed "connections by process" shows it). ``--new-connections``
sends ``Connection: close`` so that every request opens a new connection, at the price of a TCP handshake each.

The load generator is wrk (C, epoll; 1-2 % of a core at these rates, the "gen CPU" column, so it is not the
bottleneck; a Python generator would take a large share of the 2 cores it shares with the server). Install it
from Debian (it is not a Python dependency of hexcot):

    apt-get install -y wrk

Modes (``--mode``): ``standard`` (the scenarios above); ``soak``, the mixed scenario on 2 workers for 10 minutes
(``--duration``), RSS at start, peak and end; ``chaos``, routes on 2 workers in back-to-back 1 s wrk runs for
30 s, one worker killed with SIGKILL a third of the way in (as the OOM killer would), reporting the errors, the
throughput before the kill and the time from the kill back to 90 % of it (docs/reliability.md).

Run (from the repository root, in the project's virtualenv):

    python benchmarks/load.py [--duration 30] [--workers 1,2] [--clients 16] [--scenarios route,mixed]
                              [--warmup 3] [--no-profile] [--new-connections] [--json results.json]
                              [--mode standard|soak|chaos]

Every loop is bounded in count and time: the server must answer /health within --start-timeout, wrk runs for
--duration seconds (and is killed after duration + 60 s), the query set is checked with at most 4x as many
candidates as wanted, and the server is stopped (SIGINT, then SIGKILL of its own process group after 20 s)
whatever happens. Traffic goes to 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
import uuid
from pathlib import Path

import numpy as np

HOST = "127.0.0.1"  # loopback only, by design
SCENARIOS = ("route", "mixed")
TARGET_RPS = 100.0
TARGET_P99_MS = 200.0
FLAT_ABS_MB = 16.0
FLAT_REL = 0.05
RANGE_BATTERY_WH = 5e-6  # 18 mJ: about 5,000 reachable cells (8 % of the terrain) from a random start
PAGE = os.sysconf("SC_PAGE_SIZE")
TICK = os.sysconf("SC_CLK_TCK")


# ---- the terrain and the queries ------------------------------------------------------------------------------


def make_terrain(n: int = 256, seed: int = 0, grade: float = 0.3, holes: float = 0.001) -> np.ndarray:
    """Seeded rough ground (1/f^1.8 spectrum) at robot scale: typical grade ``grade`` between 0.02 m cells
    (about +-0.1 rad slopes), with a fraction ``holes`` of nodata (NaN) cells. Heights [m], float64."""
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** 0.9
    h = np.real(np.fft.ifft2(spec))
    h *= grade * 0.02 / np.std(np.diff(h, axis=1))
    h[rng.random((n, n)) < holes] = np.nan
    return h


def http(
    method: str, url: str, body: bytes | None = None, headers: dict | None = None, timeout: float = 30.0
) -> tuple[int, dict]:
    """(status, JSON body) of one request; HTTP errors are returned, not raised."""
    req = urllib.request.Request(url, data=body, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as resp:
            return resp.status, json.loads(resp.read())
    except urllib.error.HTTPError as exc:
        try:
            return exc.code, json.loads(exc.read())
        except ValueError:
            return exc.code, {}


def post_json(base: str, path: str, obj: dict) -> tuple[int, dict]:
    return http("POST", base + path, json.dumps(obj).encode(), {"Content-Type": "application/json"})


def upload_npy(base: str, heights: np.ndarray, cell_size: float, name: str) -> str:
    """POST /terrains with a .npy file (multipart/form-data built by hand); returns the terrain id."""
    import io

    buf = io.BytesIO()
    np.save(buf, heights)
    boundary = uuid.uuid4().hex
    parts = []
    for field, value in (("cell_size", repr(cell_size)), ("name", name)):
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{field}"\r\n\r\n{value}\r\n'.encode())
    parts.append(
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{name}.npy"\r\n'
        f"Content-Type: application/octet-stream\r\n\r\n".encode()
        + buf.getvalue()
        + b"\r\n"
    )
    parts.append(f"--{boundary}--\r\n".encode())
    status, out = http(
        "POST",
        base + "/terrains",
        b"".join(parts),
        {"Content-Type": f"multipart/form-data; boundary={boundary}"},
        timeout=120,
    )
    if status != 201:
        raise RuntimeError(f"upload failed: {status} {out}")
    return out["id"]


def pick_queries(
    base: str, terrain_id: str, heights: np.ndarray, seed: int, n_pairs: int, n_starts: int, profile: bool
) -> dict:
    """Seeded route pairs, range starts and COT queries, each checked once against the server (so every
    request of the load is one that succeeds). Bounded: at most 4x the wanted number of candidates."""
    rng = np.random.default_rng(seed + 1)
    n_rows, n_cols = heights.shape

    def cell():
        for _ in range(10000):
            r, c = (int(v) for v in rng.integers(0, (n_rows, n_cols)))
            if np.isfinite(heights[r, c]):
                return {"row": r, "col": c}
        raise RuntimeError("no passable cell found in 10000 draws")

    routes, ranges, info = [], [], {"route_rejected": 0, "range_rejected": 0, "vertices": [], "settled": []}
    for _ in range(4 * n_pairs):
        if len(routes) == n_pairs:
            break
        body = {"terrain": terrain_id, "start": cell(), "goal": cell()}
        if not profile:
            body["profile"] = False
        status, out = post_json(base, "/route", body)
        if status == 200:
            routes.append(body)
            info["vertices"].append(out["vertices"])
            info["settled"].append(out["settled_cells"])
        else:
            info["route_rejected"] += 1
    for _ in range(4 * n_starts):
        if len(ranges) == n_starts:
            break
        body = {"terrain": terrain_id, "start": cell(), "battery": {"capacity_wh": RANGE_BATTERY_WH}}
        status, out = post_json(base, "/range", body)
        if status == 200:
            ranges.append(body)
        else:
            info["range_rejected"] += 1
    cots = []
    for _ in range(32):
        slope = float(np.round(rng.uniform(-0.35, 0.35), 4))
        mu = float(np.round(rng.uniform(0.3, 1.0), 3))
        ks = float(rng.choice([50.0, 100.0, 1000.0, 10000.0]))
        path = f"/cot?slope={slope}&mu={mu}&ks={ks}"
        status, _ = http("GET", base + path)
        if status == 200:
            cots.append(path)
    if len(routes) < n_pairs or len(ranges) < n_starts or not cots:
        raise RuntimeError(
            f"too few valid queries: {len(routes)} routes, {len(ranges)} ranges, {len(cots)} COT queries ({info})"
        )
    return {"routes": routes, "ranges": ranges, "cots": cots, "info": info}


# ---- the server and its memory ---------------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _proc_stat(pid: int) -> tuple[int, int, int] | None:
    """(ppid, rss bytes, utime + stime ticks) of a process from /proc, None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except OSError:
        return None
    fields = data[data.rindex(b")") + 2 :].split()  # after "pid (comm) "; fields[0] is the state
    return int(fields[1]), int(fields[21]) * PAGE, int(fields[11]) + int(fields[12])


def process_tree(root: int) -> dict[int, tuple[int, int]]:
    """{pid: (rss bytes, cpu ticks)} of ``root`` and all its descendants."""
    stats = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            st = _proc_stat(int(name))
            if st is not None:
                stats[int(name)] = st
    children: dict[int, list[int]] = {}
    for pid, (ppid, _, _) in stats.items():
        children.setdefault(ppid, []).append(pid)
    out, todo = {}, [root]
    while todo:
        pid = todo.pop()
        if pid in stats and pid not in out:
            out[pid] = stats[pid][1:]
            todo.extend(children.get(pid, ()))
    return out


class MemorySampler:
    """Samples the server tree's summed RSS every ``interval`` s in a thread, between start() and stop()."""

    def __init__(self, root: int, interval: float = 0.5):
        self.root, self.interval = root, interval
        self.samples: list[tuple[float, float, int]] = []  # (t, rss MB, processes)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _sample(self) -> None:
        tree = process_tree(self.root)
        self.samples.append((time.monotonic(), sum(r for r, _ in tree.values()) / 2**20, len(tree)))

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self._sample()

    def start(self) -> MemorySampler:
        self.pss_start = tree_pss_mb(self.root)
        self._sample()
        self._thread.start()
        return self

    def stop(self) -> dict:
        self._stop.set()
        self._thread.join(timeout=5)
        self._sample()
        pss_end = tree_pss_mb(self.root)
        rss = [s[1] for s in self.samples]
        t = np.array([s[0] for s in self.samples]) - self.samples[0][0]
        slope = float(np.polyfit(t, rss, 1)[0] * 60) if len(rss) > 2 and t[-1] > 0 else 0.0
        mid = rss[int(np.searchsorted(t, t[-1] / 2))]
        return {
            "rss_start_mb": rss[0],
            "rss_mid_mb": mid,
            "rss_peak_mb": max(rss),
            "rss_end_mb": rss[-1],
            "rss_growth_first_half_mb": mid - rss[0],
            "rss_growth_second_half_mb": rss[-1] - mid,
            "rss_slope_mb_per_min": slope,
            "pss_start_mb": self.pss_start,
            "pss_end_mb": pss_end,
            "samples": len(rss),
            "processes": self.samples[-1][2],
        }


def tree_pss_mb(root: int) -> float | None:
    """Proportional set size of the server tree [MiB] (shared pages split between the processes, unlike the RSS
    sum, which counts the libraries every worker maps once per worker); None where smaps_rollup is missing."""
    total, read = 0, 0
    for pid in process_tree(root):
        try:
            with open(f"/proc/{pid}/smaps_rollup") as f:
                for line in f:
                    if line.startswith("Pss:"):
                        total += int(line.split()[1])
                        read += 1
                        break
        except OSError:  # gone meanwhile, or no smaps_rollup on this kernel
            continue
    return total / 1024 if read else None


def server_cpu_ticks(root: int) -> dict[int, int]:
    """{pid: cpu ticks} over the server's process tree."""
    return {pid: c for pid, (_, c) in process_tree(root).items()}


def connections_by_pid(root: int, port: int) -> dict[int, int]:
    """{pid: established TCP connections to ``port`` it holds} over the server's process tree: how the load's
    keep-alive connections are spread over the workers."""
    inodes = set()
    try:
        with open("/proc/net/tcp") as f:
            next(f)
            for line in f:
                parts = line.split()
                if int(parts[1].rsplit(":", 1)[1], 16) == port and parts[3] == "01":  # 01 = ESTABLISHED
                    inodes.add(parts[9])
    except OSError:
        return {}
    out = {}
    for pid in process_tree(root):
        n = 0
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    link = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if link.startswith("socket:[") and link[8:-1] in inodes:
                    n += 1
        except OSError:
            continue
        if n:
            out[pid] = n
    return out


class Server:
    """``hexcot serve`` in its own process group; ``with Server(...) as s`` starts it and always stops it."""

    def __init__(self, workers: int, data_dir: Path, log_path: Path, start_timeout: float):
        self.workers, self.data_dir, self.log_path, self.start_timeout = workers, data_dir, log_path, start_timeout
        self.port = free_port()
        self.base = f"http://{HOST}:{self.port}"
        self.proc: subprocess.Popen | None = None

    def command(self) -> list[str]:
        exe = Path(sys.executable).parent / "hexcot"
        head = [str(exe)] if exe.exists() else [sys.executable, "-m", "hexcot.api.cli"]
        return head + [
            "serve",
            "--host",
            HOST,
            "--port",
            str(self.port),
            "--workers",
            str(self.workers),
            "--data-dir",
            str(self.data_dir),
        ]

    def __enter__(self) -> Server:
        self._log = open(self.log_path, "wb")
        # Every wrk connection comes from 127.0.0.1, one client to the rate limiter: lift its query limit (the run
        # measures capacity; tests/api/test_access.py checks the limiter), unless the caller set one.
        env = {**os.environ, "HEXCOT_RATE_QUERIES": os.environ.get("HEXCOT_RATE_QUERIES", "100000/s burst 100000")}
        self.proc = subprocess.Popen(
            self.command(),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env=env,
        )
        deadline = time.monotonic() + self.start_timeout
        while True:
            if self.proc.poll() is not None:
                self.__exit__(None, None, None)
                raise RuntimeError(f"hexcot serve exited with {self.proc.returncode}:\n{self.log_tail()}")
            try:
                status, _ = http("GET", self.base + "/health", timeout=2)
                if status == 200:
                    break
            except (OSError, ValueError):
                pass
            if time.monotonic() > deadline:
                self.__exit__(None, None, None)
                raise RuntimeError(f"no /health answer within {self.start_timeout} s:\n{self.log_tail()}")
            time.sleep(0.2)
        if self.workers > 1:  # /health answers once one worker is up: give the others until the deadline
            while len(process_tree(self.proc.pid)) < self.workers + 1 and time.monotonic() < deadline:
                time.sleep(0.2)
            time.sleep(1.0)
        return self

    def __exit__(self, *exc) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)  # uvicorn: graceful shutdown, the supervisor stops its workers
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)  # our own process group (start_new_session)
                self.proc.wait(timeout=10)
        if self.proc is not None:
            try:  # leftovers of the group (a worker that outlived the master)
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self._log.close()

    def log_tail(self, n: int = 20) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def log_errors(self) -> int:
        text = self.log_path.read_text(errors="replace")
        return text.count("Traceback") + text.count("internal error on ")


# ---- wrk ----------------------------------------------------------------------------------------------------------

LUA = r"""
-- generated by benchmarks/load.py: weighted random choice of pre-formatted requests, per-thread seeded
local routes = {%(routes)s}
local ranges = {%(ranges)s}
local cots = {%(cots)s}
local p_route, p_range = %(p_route)r, %(p_range)r
local out_path = [==[%(out)s]==]
local nthreads = 0
local threads = {}

function setup(thread)
  nthreads = nthreads + 1
  thread:set("tid", nthreads)
  table.insert(threads, thread)
end

function init(args)
  math.randomseed(%(seed)d + 7919 * tid)
  local h = {["Content-Type"] = "application/json"}
  local hg = {}
  if %(close)s then  -- a new connection per request: the workers take turns accepting them
    h["Connection"] = "close"
    hg["Connection"] = "close"
  end
  R, G, C = {}, {}, {}
  for i, b in ipairs(routes) do R[i] = wrk.format("POST", "/route", h, b) end
  for i, b in ipairs(ranges) do G[i] = wrk.format("POST", "/range", h, b) end
  for i, p in ipairs(cots) do C[i] = wrk.format("GET", p, hg) end
  n_route, n_range, n_cot = 0, 0, 0
  statuses = {}
end

function request()
  local u = math.random()
  if u < p_route then
    n_route = n_route + 1
    return R[math.random(#R)]
  elseif u < p_route + p_range then
    n_range = n_range + 1
    return G[math.random(#G)]
  end
  n_cot = n_cot + 1
  return C[math.random(#C)]
end

function response(status, headers, body)
  local k = tostring(status)
  statuses[k] = (statuses[k] or 0) + 1
end

function done(summary, latency, requests)
  local e = summary.errors
  local nr, ng, nc = 0, 0, 0
  local st = {}
  for _, t in ipairs(threads) do
    nr = nr + t:get("n_route"); ng = ng + t:get("n_range"); nc = nc + t:get("n_cot")
    for k, v in pairs(t:get("statuses")) do st[k] = (st[k] or 0) + v end
  end
  local parts = {}
  for k, v in pairs(st) do table.insert(parts, string.format('"%%s": %%d', k, v)) end
  local f = io.open(out_path, "w")
  f:write(string.format('{"requests": %%d, "duration_us": %%d, "bytes": %%d, ', summary.requests,
    summary.duration, summary.bytes))
  f:write(string.format('"errors": {"connect": %%d, "read": %%d, "write": %%d, "status": %%d, "timeout": %%d}, ',
    e.connect, e.read, e.write, e.status, e.timeout))
  f:write(string.format('"latency_us": {"min": %%d, "mean": %%f, "max": %%d, "p50": %%d, "p90": %%d, "p95": %%d, ' ..
    '"p99": %%d, "p999": %%d}, ', latency.min, latency.mean, latency.max, latency:percentile(50),
    latency:percentile(90), latency:percentile(95), latency:percentile(99), latency:percentile(99.9)))
  f:write(string.format('"sent": {"route": %%d, "range": %%d, "cot": %%d}, "statuses": {%%s}}\n', nr, ng, nc,
    table.concat(parts, ", ")))
  f:close()
end
"""


def _lua_list(items: list[str]) -> str:
    for s in items:
        if "]==]" in s:
            raise ValueError("a request body contains the Lua long-string terminator")
    return ", ".join(f"[==[{s}]==]" for s in items)


def write_lua(
    path: Path, out: Path, queries: dict, mix: tuple[float, float, float], seed: int, close: bool = False
) -> None:
    path.write_text(
        LUA
        % {
            "routes": _lua_list([json.dumps(b, separators=(",", ":")) for b in queries["routes"]]),
            "ranges": _lua_list([json.dumps(b, separators=(",", ":")) for b in queries["ranges"]]),
            "cots": _lua_list(queries["cots"]),
            "p_route": mix[0],
            "p_range": mix[1],
            "out": str(out),
            "seed": seed,
            "close": "true" if close else "false",
        }
    )


def run_wrk(wrk: str, base: str, script: Path, out: Path, duration: float, clients: int, threads: int) -> dict:
    """One bounded wrk run; returns its JSON summary plus the generator's CPU time."""
    out.unlink(missing_ok=True)
    cmd = [
        wrk,
        f"-t{threads}",
        f"-c{clients}",
        f"-d{max(1, round(duration))}s",
        "--timeout",
        "10s",
        "-s",
        str(script),
        base,
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=duration + 60)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0 or not out.exists():
        raise RuntimeError(f"wrk failed ({proc.returncode}): {proc.stderr.strip() or proc.stdout.strip()}")
    res = json.loads(out.read_text())
    res["gen_cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return res


# ---- one scenario -------------------------------------------------------------------------------------------------


def run_scenario(name: str, server: Server, wrk: str, queries: dict, tmp: Path, args) -> dict:
    mix = (1.0, 0.0, 0.0) if name == "route" else tuple(args.mix)
    script, out = tmp / f"{name}.lua", tmp / f"{name}.json"
    write_lua(script, out, queries, mix, args.seed, close=args.new_connections)
    if args.warmup > 0:
        if server.workers > 1 and not args.new_connections:
            # Keep-alive connections may all go to one worker: warm every worker first with a new connection
            # per request (its thread pool, allocator arenas and graph), then warm as measured.
            spread = tmp / f"{name}-spread.lua"
            write_lua(spread, out, queries, mix, args.seed, close=True)
            run_wrk(wrk, server.base, spread, out, args.warmup, args.clients, args.wrk_threads)
        run_wrk(wrk, server.base, script, out, args.warmup, args.clients, args.wrk_threads)
    sampler = MemorySampler(server.proc.pid).start()
    ticks0, t0 = server_cpu_ticks(server.proc.pid), time.monotonic()
    conns: dict[int, int] = {}

    def count_connections():  # once, a second into the run, when wrk has opened all its connections
        conns.update(connections_by_pid(server.proc.pid, server.port))

    timer = threading.Timer(min(1.0, args.duration / 2), count_connections)
    timer.start()
    res = run_wrk(wrk, server.base, script, out, args.duration, args.clients, args.wrk_threads)
    wall = time.monotonic() - t0
    timer.cancel()
    ticks1 = server_cpu_ticks(server.proc.pid)
    cpu_by_pid = {pid: (ticks1[pid] - ticks0.get(pid, 0)) / TICK for pid in ticks1}
    server_cpu = sum(cpu_by_pid.values())
    mem = sampler.stop()
    if server.proc.poll() is not None:
        raise RuntimeError(f"the server died during {name}:\n{server.log_tail()}")
    seconds = res["duration_us"] / 1e6
    lat = {k: v / 1000.0 for k, v in res["latency_us"].items()}
    errors = sum(res["errors"].values())
    sent = res["sent"]
    route_share = sent["route"] / max(1, sum(sent.values()))
    row = {
        "scenario": name,
        "workers": server.workers,
        "clients": args.clients,
        "requests": res["requests"],
        "seconds": seconds,
        "rps": res["requests"] / seconds,
        "route_rps": res["requests"] / seconds * route_share,
        "p50_ms": lat["p50"],
        "p90_ms": lat["p90"],
        "p95_ms": lat["p95"],
        "p99_ms": lat["p99"],
        "p999_ms": lat["p999"],
        "max_ms": lat["max"],
        "mean_ms": lat["mean"],
        "errors": errors,
        "error_detail": res["errors"],
        "statuses": res["statuses"],
        "sent": sent,
        "kb_per_response": res["bytes"] / max(1, res["requests"]) / 1024,
        "server_cpu_pct": 100 * server_cpu / wall,
        "gen_cpu_pct": 100 * res["gen_cpu_s"] / wall,
        # per process, busiest first (with --workers > 1 the master is the one near 0 %)
        "cpu_pct_by_process": sorted((round(100 * c / wall, 1) for c in cpu_by_pid.values()), reverse=True),
        "connections_by_process": sorted(conns.values(), reverse=True),
        **mem,
    }
    flat = mem["rss_end_mb"] - mem["rss_start_mb"] <= max(FLAT_ABS_MB, FLAT_REL * mem["rss_start_mb"])
    misses = []
    if name == "route" and row["rps"] < TARGET_RPS:
        misses.append(f"req/s < {TARGET_RPS:g}")
    if row["p99_ms"] > TARGET_P99_MS:
        misses.append(f"p99 > {TARGET_P99_MS:g} ms")
    if errors:
        misses.append("errors")
    if not flat:
        misses.append("memory grew")
    try:  # one worker's cache: a miss or an eviction past the first build would mean graphs were rebuilt
        row["graph_cache"] = http("GET", server.base + "/health", timeout=10)[1].get("graph_cache")
    except (OSError, ValueError):
        row["graph_cache"] = None
    row["memory_flat"] = flat
    row["target_met"] = not misses
    row["target_misses"] = misses
    return row


def run_chaos(server: Server, wrk: str, queries: dict, tmp: Path, args) -> dict:
    """Routes in back-to-back 1 s wrk slices for ``args.duration`` s; a third of the way in, SIGKILL one worker
    (as the OOM killer would). Reports the errors, the throughput before the kill (median of the slices before
    it), and the time from the kill to the first slice back at >= 90 % of it."""
    script, out = tmp / "chaos.lua", tmp / "chaos.json"
    write_lua(script, out, queries, (1.0, 0.0, 0.0), args.seed, close=args.new_connections)
    if args.warmup > 0:
        spread = tmp / "chaos-spread.lua"
        write_lua(spread, out, queries, (1.0, 0.0, 0.0), args.seed, close=True)
        run_wrk(wrk, server.base, spread, out, args.warmup, args.clients, args.wrk_threads)
    slices = max(6, int(args.duration))
    kill_at = slices // 3
    rows, killed, t_kill = [], None, None
    t0 = time.monotonic()
    for i in range(slices):
        if i == kill_at:
            workers = sorted(p for p in process_tree(server.proc.pid) if p != server.proc.pid)
            killed = workers[0]
            os.kill(killed, signal.SIGKILL)
            t_kill = time.monotonic()
        res = run_wrk(wrk, server.base, script, out, 1, args.clients, args.wrk_threads)
        seconds = res["duration_us"] / 1e6
        bad = sum(v for k, v in res["statuses"].items() if not k.startswith("2"))
        rows.append(
            {
                "t_s": time.monotonic() - t0,
                "rps": res["requests"] / seconds,
                "errors": sum(res["errors"].values()),
                "non_2xx": bad,
                "workers": len(process_tree(server.proc.pid)) - 1,
            }
        )
        if server.proc.poll() is not None:
            raise RuntimeError(f"the service exited after a worker was killed:\n{server.log_tail()}")
    base = float(np.median([r["rps"] for r in rows[:kill_at]]))
    back = next((r["t_s"] - (t_kill - t0) for r in rows[kill_at:] if r["rps"] >= 0.9 * base), None)
    errors = sum(r["errors"] for r in rows)
    return {
        "scenario": "chaos",
        "workers": server.workers,
        "killed_pid": killed,
        "baseline_rps": base,
        "slices": rows,
        "errors": errors,
        "errors_after_kill": sum(r["errors"] for r in rows[kill_at:]),
        "back_to_90pct_s": back,
        "workers_at_end": rows[-1]["workers"],
        "target_met": back is not None and rows[-1]["workers"] == server.workers,
    }


def print_table(rows: list[dict]) -> None:
    head = (
        f"{'scenario':8} {'wk':>2} {'requests':>8} {'req/s':>7} {'p50 ms':>7} {'p95 ms':>7} {'p99 ms':>7} "
        f"{'max ms':>7} {'errors':>6} {'RSS start/peak/end MB':>22} {'srv CPU':>7} {'gen CPU':>7}  target"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        rss = f"{r['rss_start_mb']:.0f}/{r['rss_peak_mb']:.0f}/{r['rss_end_mb']:.0f}"
        target = "met" if r["target_met"] else "NOT met: " + ", ".join(r["target_misses"])
        print(
            f"{r['scenario']:8} {r['workers']:>2} {r['requests']:>8} {r['rps']:>7.1f} {r['p50_ms']:>7.1f} "
            f"{r['p95_ms']:>7.1f} {r['p99_ms']:>7.1f} {r['max_ms']:>7.1f} {r['errors']:>6} {rss:>22} "
            f"{r['server_cpu_pct']:>6.0f}% {r['gen_cpu_pct']:>6.1f}%  {target}"
        )


# ---- main ---------------------------------------------------------------------------------------------------------


def _int_list(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"a comma-separated list of integers: {text!r}") from None
    if not values or any(v < 1 or v > 16 for v in values):
        raise argparse.ArgumentTypeError(f"worker counts must be in 1..16: {text!r}")
    return values


def _scenarios(text: str) -> list[str]:
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [n for n in names if n not in SCENARIOS]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"scenarios are {', '.join(SCENARIOS)}: {text!r}")
    return names


def _mix(text: str) -> list[float]:
    try:
        w = [float(v) for v in text.split(",")]
    except ValueError:
        w = []
    if len(w) != 3 or any(not math.isfinite(v) or v < 0 for v in w) or sum(w) <= 0:
        raise argparse.ArgumentTypeError(f"three weights ROUTE,RANGE,COT, e.g. 70,20,10: {text!r}")
    return [v / sum(w) for v in w]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Needs wrk (apt-get install -y wrk). Method and figures: docs/reliability.md.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--duration", type=float, default=30.0, help="measured seconds per run (default 30)")
    p.add_argument("--warmup", type=float, default=3.0, help="unmeasured seconds before each run (default 3)")
    p.add_argument("--workers", type=_int_list, default=[1, 2], help="worker counts, e.g. 1,2 (default)")
    p.add_argument("--clients", type=int, default=16, help="concurrent connections (default 16)")
    p.add_argument("--scenarios", type=_scenarios, default=list(SCENARIOS), help="route,mixed (default both)")
    p.add_argument("--mix", type=_mix, default=[0.7, 0.2, 0.1], help="mixed weights ROUTE,RANGE,COT (70,20,10)")
    p.add_argument("--size", type=int, default=256, help="terrain side in cells (default 256)")
    p.add_argument("--cell-size", type=float, default=0.02, help="terrain cell size [m] (default 0.02)")
    p.add_argument("--pairs", type=int, default=64, help="distinct route start/goal pairs (default 64)")
    p.add_argument("--seed", type=int, default=0, help="seed of the terrain and the queries (default 0)")
    p.add_argument(
        "--no-profile",
        dest="profile",
        action="store_false",
        help='send "profile": false with the routes (smaller responses; the API default is true)',
    )
    p.add_argument(
        "--new-connections",
        action="store_true",
        help="send 'Connection: close' so that every request opens a new connection (default: 16 "
        "keep-alive connections, which uvicorn's workers do not rebalance)",
    )
    p.add_argument("--wrk-threads", type=int, default=1, help="wrk threads (default 1: ample at these rates)")
    p.add_argument("--start-timeout", type=float, default=90.0, help="seconds to wait for /health (default 90)")
    p.add_argument("--json", type=Path, help="also write the results to this JSON file")
    p.add_argument(
        "--mode",
        choices=("standard", "soak", "chaos"),
        default="standard",
        help="standard (the scenarios); soak: the mixed scenario for --duration (default 600 s) on 2 workers, "
        "RSS at start, peak and end; chaos: routes on 2 workers in 1 s slices, one worker killed with SIGKILL a "
        "third of the way in, errors and the time back to full throughput",
    )
    args = p.parse_args(argv)
    if args.mode != "standard":
        explicit = argv if argv is not None else sys.argv[1:]
        if not any(a.startswith("--duration") for a in explicit):
            args.duration = 600.0 if args.mode == "soak" else 30.0
        if not any(a.startswith("--workers") for a in explicit):
            args.workers = [2]
        args.scenarios = ["mixed"] if args.mode == "soak" else ["chaos"]
    if not 1 <= args.clients <= 1024 or not 1 <= args.wrk_threads <= args.clients:
        p.error("--clients must be in 1..1024 and --wrk-threads in 1..clients")
    if not 1 <= args.duration <= 3600 or not 0 <= args.warmup <= 600:
        p.error("--duration must be in 1..3600 s and --warmup in 0..600 s")
    if not 16 <= args.size <= 4096 or not 1 <= args.pairs <= 10000:
        p.error("--size must be in 16..4096 and --pairs in 1..10000")
    wrk = shutil.which("wrk")
    if wrk is None:
        p.error("wrk is not installed: apt-get install -y wrk")

    heights = make_terrain(args.size, args.seed)
    rows, meta = (
        [],
        {
            "terrain": {
                "shape": list(heights.shape),
                "cell_size_m": args.cell_size,
                "seed": args.seed,
                "nodata_cells": int(np.isnan(heights).sum()),
            },
            "profile": args.profile,
            "new_connections": args.new_connections,
            "clients": args.clients,
            "duration_s": args.duration,
            "warmup_s": args.warmup,
            "mix": args.mix,
            "range_battery_wh": RANGE_BATTERY_WH,
            "cpus": os.cpu_count(),
            "load_avg_before": os.getloadavg(),
        },
    )
    print(
        f"terrain {args.size}x{args.size} at {args.cell_size} m, seed {args.seed}; {args.clients} clients, "
        f"{args.duration:g} s per run (+{args.warmup:g} s warm-up); wrk {wrk}; load average "
        f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs",
        flush=True,
    )
    with tempfile.TemporaryDirectory(prefix="hexcot-load-") as tmpdir:
        tmp = Path(tmpdir)
        for workers in args.workers:
            data_dir = tmp / f"data-{workers}"
            with Server(workers, data_dir, tmp / f"server-{workers}.log", args.start_timeout) as server:
                rss0 = sum(r for r, _ in process_tree(server.proc.pid).values()) / 2**20
                tid = upload_npy(server.base, heights, args.cell_size, f"load-{args.size}")
                queries = pick_queries(server.base, tid, heights, args.seed, args.pairs, 16, args.profile)
                info = queries["info"]
                print(
                    f"workers {workers}: server up on {server.base} (RSS {rss0:.0f} MB), terrain {tid}; "
                    f"{len(queries['routes'])} route pairs ({info['route_rejected']} candidates without a "
                    f"route dropped; median {np.median(info['vertices']):.0f} vertices, "
                    f"{np.median(info['settled']):.0f} cells settled)",
                    flush=True,
                )
                if args.mode == "chaos":
                    row = run_chaos(server, wrk, queries, tmp, args)
                    rows.append(row)
                    for r in row["slices"]:
                        print(
                            f"  t {r['t_s']:5.1f} s: {r['rps']:6.1f} req/s, {r['errors']} socket errors, "
                            f"{r['non_2xx']} non-2xx, {r['workers']} workers",
                            flush=True,
                        )
                    print(
                        f"chaos: killed worker {row['killed_pid']}; baseline {row['baseline_rps']:.1f} req/s; "
                        f"{row['errors']} errors ({row['errors_after_kill']} after the kill); back to 90 % of "
                        f"the baseline {row['back_to_90pct_s']} s after the kill; {row['workers_at_end']} "
                        f"workers at the end: target {'met' if row['target_met'] else 'NOT met'}"
                    )
                    continue
                for name in args.scenarios:
                    row = run_scenario(name, server, wrk, queries, tmp, args)
                    row["rss_idle_mb"] = rss0
                    rows.append(row)
                    print(
                        f"  {name}: {row['rps']:.1f} req/s, p99 {row['p99_ms']:.1f} ms, {row['errors']} errors, "
                        f"statuses {row['statuses']}; RSS {row['rss_start_mb']:.0f} -> {row['rss_mid_mb']:.0f} "
                        f"(half-way) -> {row['rss_end_mb']:.0f} MB; CPU % by process {row['cpu_pct_by_process']}, "
                        f"connections by process {row['connections_by_process']}",
                        flush=True,
                    )
                log_errors = server.log_errors()
            for r in rows:
                if r["workers"] == workers:
                    r["server_log_errors"] = log_errors
                    if log_errors:
                        r["target_met"] = False
                        r["target_misses"].append("server log errors")
    if args.mode == "chaos":
        if args.json:
            args.json.write_text(json.dumps({"meta": meta, "results": rows}, indent=2) + "\n")
        return 0 if all(r["target_met"] for r in rows) else 1
    print()
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps({"meta": meta, "results": rows}, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0 if all(r["target_met"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
