"""``serve()``: run the HTTP service on uvicorn (what ``hexcot serve`` calls)."""

from __future__ import annotations

import os
from pathlib import Path

from costmodel.errors import TableError
from costmodel.table import CotTable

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
    except ValueError as exc:
        raise SystemExit(f"{exc}") from None
    try:
        CotTable.load(settings.table_path)
    except TableError as exc:
        raise SystemExit(f"cannot start: {exc}") from None
    try:
        (settings.data_dir / "terrains").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SystemExit(f"cannot use the data dir {settings.data_dir}: "
                         f"{exc.strerror or exc}") from None

    import uvicorn

    uvicorn.run("api.app:create_app", factory=True, host=host, port=port, workers=workers, log_level="info",
                server_header=False)
