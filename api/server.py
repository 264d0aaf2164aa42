"""``serve()``: run the HTTP service (what ``hexcot serve`` calls): uvicorn workers under gunicorn's supervisor.

Why gunicorn: it replaces a worker that dies (kill -9, the OOM killer) while the others keep serving, and with
``reuse_port`` gives each worker its own listening socket, so that the kernel balances connections, keep-alive
ones included, across workers (one shared socket piled them onto one worker: benchmarks/load.py). hexcot adds
a backoff before each replacement and a give-up rule (:data:`GIVE_UP_DEATHS` deaths within
:data:`GIVE_UP_WINDOW_S`), both logged; the service exits on SIGTERM/SIGINT, when workers cannot start at all
(gunicorn's boot-error rule), or on giving up. docs/reliability.md has the measurements.
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path

from hexcot.costmodel.errors import TableError
from hexcot.costmodel.table import CotTable

from .errors import SettingsError
from .settings import ENV, Settings


def serve(
    host: str = "127.0.0.1",
    port: int = 8000,
    workers: int = 1,
    data_dir=None,
    token_file=None,
    allow_anonymous_writes: bool = False,
) -> None:
    """Run the service until interrupted.

    Parameters
    ----------
    host : Interface to listen on (default loopback only; "0.0.0.0" for all).
    port : TCP port, 1-65535.
    workers : Worker processes (each loads the table and keeps its own graph cache; uploads are shared through
        the data dir); a worker that dies is replaced.
    data_dir : Where uploaded terrains are kept (default $HEXCOT_DATA_DIR, else settings.default_data_dir()).
        Passed to the workers through the HEXCOT_DATA_DIR environment variable.
    token_file : Bearer tokens and their roles (``ROLE sha256:HEX`` lines, :mod:`hexcot.api.auth`); default
        $HEXCOT_TOKEN_FILE. With one, every request but /health, the page and the docs needs a token.
    allow_anonymous_writes : Without a token file, let anonymous clients write even when ``host`` is not a
        loopback address (by default they may only on loopback; elsewhere writes answer 403).

    Raises
    ------
    SystemExit
        With a one-line message (no traceback) when an argument or a HEXCOT_* variable is invalid, the data dir
        cannot be created, or the COT table is missing, corrupt or from another model version.
    """
    for name, value, lo, hi in (("port", port, 1, 65535), ("workers", workers, 1, 1024)):
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise SystemExit(f"'{name}' must be an integer in [{lo}, {hi}]: {value!r}")
    if not isinstance(host, str) or not host:
        raise SystemExit(f"'host' must be a host name or address: {host!r}")
    if data_dir is not None:
        os.environ[ENV["data_dir"]] = str(Path(data_dir).expanduser().resolve())
    if token_file is not None:
        os.environ[ENV["token_file"]] = str(Path(token_file).expanduser().resolve())
    if not os.environ.get(ENV["max_concurrent_queries"]):
        # Searches are CPU-bound: one per core over all the workers, not one per core in each (with 2 workers on 2
        # cores, 4 at once only added contention: p99 207-247 ms against 201-204 ms, docs/reliability.md).
        os.environ[ENV["max_concurrent_queries"]] = str(max(1, (os.cpu_count() or 1) // workers))
    if os.environ.get(ENV["token_file"]):
        from .auth import TokenFile

        try:
            TokenFile.load(os.environ[ENV["token_file"]])  # fail here, with the line, not in every worker
        except SettingsError as exc:
            raise SystemExit(f"cannot start: {exc}") from None
        os.environ[ENV["anonymous_writes"]] = "0"
    else:
        from .auth import is_loopback

        open_writes = allow_anonymous_writes or is_loopback(host)
        os.environ[ENV["anonymous_writes"]] = "1" if open_writes else "0"
        if not open_writes:
            print(
                f"hexcot serve: listening on {host} without a token file: reads are open, writes are off (403); "
                "give --token-file FILE or --allow-anonymous-writes to enable them",
                file=sys.stderr,
            )
    try:
        settings = Settings.from_env()
    except SettingsError as exc:
        raise SystemExit(f"{exc}") from None
    try:
        CotTable.load(settings.table_path)
    except TableError as exc:
        raise SystemExit(f"cannot start: {exc}") from None
    try:
        (settings.data_dir / "terrains").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SystemExit(f"cannot use the data dir {settings.data_dir}: {exc.strerror or exc}") from None

    run_supervised(host, port, workers)


# ---- supervision: gunicorn's arbiter with uvicorn workers ------------------------------------------------------------

RESTART_BACKOFF_S = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)
"""Delay before replacing a dead worker, by how many others died within ``GIVE_UP_WINDOW_S`` before it (the
first is replaced at once; the last value repeats): a crash loop slows down instead of spinning."""
GIVE_UP_DEATHS = 8
GIVE_UP_WINDOW_S = 60.0
"""The supervisor gives up (logged, exit status 1) when this many workers died within the window: something
is wrong with every worker, not one."""


class _Deaths:
    """Worker deaths seen by the supervisor (gunicorn's ``child_exit`` hook), and the backoff and give-up rule
    applied before each new worker is forked (``pre_fork``). Runs in the supervisor process only."""

    def __init__(self, clock=None, sleep=None):
        import time

        self.clock = clock or time.monotonic
        self.sleep = sleep or time.sleep
        self.times: list[float] = []
        self.booted = 0

    def recent(self) -> int:
        now = self.clock()
        self.times = [t for t in self.times if now - t <= GIVE_UP_WINDOW_S]
        return len(self.times)

    def child_exit(self, server, worker) -> None:
        if getattr(server, "hexcot_stopping", False):  # workers stopped on purpose are not deaths
            return
        self.times.append(self.clock())
        server.log.error(
            "hexcot: worker (pid %s) died; replacing it (%d deaths in the last %.0f s)",
            worker.pid,
            self.recent(),
            GIVE_UP_WINDOW_S,
        )

    def pre_fork(self, server, worker) -> None:
        from gunicorn.errors import HaltServer

        n = self.recent()
        if n >= GIVE_UP_DEATHS:
            server.log.error(
                "hexcot: giving up: %d workers died within %.0f s; stopping the service", n, GIVE_UP_WINDOW_S
            )
            raise HaltServer(f"{n} workers died within {GIVE_UP_WINDOW_S:.0f} s", 1)
        delay = RESTART_BACKOFF_S[min(max(n - 1, 0), len(RESTART_BACKOFF_S) - 1)]
        if delay:
            server.log.warning("hexcot: waiting %.1f s before starting a worker (backoff)", delay)
            self.sleep(delay)


def _post_fork(server, worker) -> None:
    """In each new worker: die with the supervisor, even when it is killed with SIGKILL."""
    _die_with_parent()


def listening_at(bind: list[str]) -> str:
    """The addresses of gunicorn's 'Listening at' line: 'http://127.0.0.1:8000 (a socket per worker)'."""
    return ", ".join(f"http://{b}" for b in bind) + " (a socket per worker)"


def logger_class() -> type:
    """gunicorn's logger, with the address in its start-up line 'Listening at: ... (PID)': with a socket per
    worker (reuse_port) the supervisor holds none, so gunicorn's own line read 'Listening at:  (PID)'."""
    from gunicorn.glogging import Logger

    class _Log(Logger):
        def info(self, msg, *args, **kwargs):
            if isinstance(msg, str) and msg.startswith("Listening at:") and args and not args[0]:
                args = (listening_at(list(self.cfg.bind)), *args[1:])
            super().info(msg, *args, **kwargs)

    return _Log


def gunicorn_options(host: str, port: int, workers: int) -> dict:
    """The gunicorn settings of ``hexcot serve``: uvicorn workers, a SO_REUSEPORT socket per worker (the kernel
    spreads new connections, keep-alive ones included, across them), and the death hooks above."""
    deaths = _Deaths()
    bind = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
    return {
        "bind": [bind],
        "workers": workers,
        "worker_class": "uvicorn_worker.UvicornWorker",
        "reuse_port": True,
        "timeout": 120,  # a worker whose event loop is stuck this long is replaced (searches run in threads)
        "graceful_timeout": 20,
        "keepalive": 5,
        "backlog": 2048,
        "proc_name": "hexcot",
        "loglevel": "info",
        "errorlog": "-",
        "logger_class": logger_class(),  # names the address in 'Listening at:'
        "accesslog": None,  # no access log: nothing of a request (its headers, a token) is logged
        "child_exit": deaths.child_exit,
        "pre_fork": deaths.pre_fork,
        "post_fork": _post_fork,
        "control_socket_disable": True,  # gunicorn 24+'s admin socket (in ~/.gunicorn): not needed, not wanted
        "preload_app": False,  # each worker builds its own app: no threads forked, no numba state shared
    }


def run_supervised(host: str, port: int, workers: int) -> None:
    """Run the service under gunicorn's supervisor until SIGTERM/SIGINT; see :func:`gunicorn_options`."""
    from gunicorn.app.base import BaseApplication
    from gunicorn.arbiter import Arbiter

    options = gunicorn_options(host, port, workers)

    class _Arbiter(Arbiter):
        def stop(self, graceful=True):
            self.hexcot_stopping = True  # read by _Deaths.child_exit
            super().stop(graceful)

        def handle_int(self):
            # Ctrl-C stops gracefully, as SIGTERM does: gunicorn's quick stop sends the workers SIGQUIT, which
            # the uvicorn worker does not act on, so they would only die at the graceful timeout's SIGKILL.
            raise StopIteration

    class _App(BaseApplication):
        def load_config(self):
            for key, value in options.items():
                self.cfg.set(key, value)

        def load(self):
            from .app import create_app

            return create_app()

        def run(self):
            _Arbiter(self).run()

    probe = _listen(host, port)  # fail fast, with our message, when the port is taken
    probe.close()
    _App().run()


def _listen(host: str, port: int) -> socket.socket:
    """A listening socket on (host, port) with SO_REUSEPORT (a probe that the port is free)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if hasattr(socket, "SO_REUSEPORT"):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise SystemExit(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(1)
    return sock


def _die_with_parent() -> None:
    """On Linux, have the kernel send this process SIGTERM when its parent dies (even by kill -9), so that no
    orphaned worker keeps the port."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the supervisor's own checks are all there is
        pass
