"""``serve()``: run the HTTP service on uvicorn (what ``hexcot serve`` calls)."""

from __future__ import annotations

import os
import socket
from pathlib import Path

from hexcot.costmodel.errors import TableError
from hexcot.costmodel.table import CotTable

from .errors import SettingsError
from .settings import ENV, Settings


def serve(host: str = "127.0.0.1", port: int = 8000, workers: int = 1, data_dir=None) -> None:
    """Run the service until interrupted.

    Parameters
    ----------
    host : Interface to listen on (default loopback only; "0.0.0.0" for all).
    port : TCP port, 1-65535.
    workers : Worker processes (each loads the table and keeps its own graph cache; uploads are shared through
        the data dir).
    data_dir : Where uploaded terrains are kept (default $HEXCOT_DATA_DIR, else settings.default_data_dir()).
        Passed to the workers through the HEXCOT_DATA_DIR environment variable.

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

    import uvicorn

    if workers == 1 or not hasattr(socket, "SO_REUSEPORT"):
        uvicorn.run(
            "hexcot.api.app:create_app",
            factory=True,
            host=host,
            port=port,
            workers=workers,
            log_level="info",
            server_header=False,
        )
        return
    _serve_reuseport(host, port, workers)


def _listen(host: str, port: int) -> socket.socket:
    """A listening socket on (host, port) with SO_REUSEPORT, so that several processes can each hold one."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise SystemExit(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(2048)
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
    except (OSError, AttributeError):  # not Linux: the supervisor's signal handler is all there is
        pass


def _worker(host: str, port: int) -> None:
    import uvicorn

    _die_with_parent()
    sock = _listen(host, port)
    config = uvicorn.Config("hexcot.api.app:create_app", factory=True, log_level="info", server_header=False)
    uvicorn.Server(config).run(sockets=[sock])


def _serve_reuseport(host: str, port: int, workers: int) -> None:
    """Run ``workers`` processes, each with its own SO_REUSEPORT socket on the port.

    uvicorn's own multi-worker mode shares one listening socket; a client's keep-alive connections then tend
    to pile onto whichever worker accepts first (benchmarks/load.py saw all 16 on one of two workers). With a
    socket per process the kernel spreads new connections across them (as gunicorn's --reuse-port does).
    A worker that dies stops the service: the supervisor does not restart it.
    """
    import multiprocessing as mp
    import signal

    probe = _listen(host, port)  # fail fast, in the parent, when the port is taken
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_worker, args=(host, port), name=f"hexcot-worker-{i}") for i in range(workers)]
    for p in procs:
        p.start()
    probe.close()

    def stop(signum, frame):
        for p in procs:
            if p.is_alive():
                p.terminate()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        while all(p.is_alive() for p in procs):
            for p in procs:
                p.join(timeout=0.5)
    finally:
        stop(None, None)
        for p in procs:
            p.join(timeout=10)
    codes = [p.exitcode for p in procs]
    if any(c not in (0, -signal.SIGTERM, None) for c in codes):
        raise SystemExit(f"a worker stopped unexpectedly (exit codes {codes})")
