"""The ``serve`` command: the HTTP service (FastAPI on uvicorn) with the same computations as the CLI."""

from __future__ import annotations

import argparse
import sys

from .args import RAW, Parser, int_in, para
from .errors import EXIT_OK, EXIT_OTHER


def cmd_serve(args: argparse.Namespace) -> int:
    """``hexcot serve``: run the service until Ctrl-C; 1 with the reason when it cannot start."""
    try:
        from hexcot.api.server import serve
    except ImportError as exc:
        print(f"hexcot serve: error: the HTTP service is not available: {exc}", file=sys.stderr)
        return EXIT_OTHER
    keys = ("host", "port", "workers", "data_dir", "token_file")
    options = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    if args.allow_anonymous_writes:
        options["allow_anonymous_writes"] = True
    try:
        serve(**options)
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or EXIT_OK
        print(f"hexcot serve: error: {exc.code}", file=sys.stderr)
        return EXIT_OTHER
    return EXIT_OK


def add_serve_command(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register serve."""
    p = sub.add_parser(
        "serve",
        help="run the HTTP service (FastAPI on uvicorn)",
        formatter_class=RAW,
        description=para(
            "Serve the planner over HTTP: the same plan and range computations as the CLI, with "
            "JSON bodies. Stop it with Ctrl-C.",
            "Exit status: 0 after a clean stop, 2 bad flags, 1 when the service cannot start (the message says why).",
        ),
    )
    p.add_argument("--host", help="interface to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int_in("--port", 1, 65535), help="TCP port (default 8000)")
    p.add_argument("--workers", type=int_in("--workers", 1, 1024), help="worker processes (default 1)")
    p.add_argument(
        "--data-dir",
        metavar="DIR",
        help="where the service keeps uploaded terrains (DIR/terrains; default ~/.local/share/hexcot)",
    )
    p.add_argument(
        "--token-file",
        metavar="FILE",
        help="bearer tokens and their roles, one 'ROLE sha256:HEX' line each ('hexcot token new ROLE' prints one); "
        "with it every request but /health, the page and the docs needs a token (default $HEXCOT_TOKEN_FILE)",
    )
    p.add_argument(
        "--allow-anonymous-writes",
        action="store_true",
        help="without a token file, let anyone upload, add robots and delete even when --host is not loopback "
        "(default: writes are off there, 403)",
    )
    p.set_defaults(func=cmd_serve)
