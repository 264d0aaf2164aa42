"""A real ``hexcot serve`` on a free loopback port, for the tests that need the process (e2e, faults, web, README).

One place for starting it, waiting for /health, and stopping it gracefully or with SIGKILL.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

HOST = "127.0.0.1"
START_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def serve_command(port: int, data_dir: Path, *extra: str) -> list[str]:
    exe = shutil.which("hexcot", path=str(Path(sys.executable).parent))
    head = [exe] if exe else [sys.executable, "-m", "hexcot.api.cli"]
    return head + ["serve", "--host", HOST, "--port", str(port), "--data-dir", str(data_dir), *extra]


def clean_env(**extra) -> dict:
    """The environment without the developer's HEXCOT_* settings, plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("HEXCOT_")}
    env.update(extra)
    return env


class LiveServer:
    """``hexcot serve`` on a free loopback port; ``args`` are extra CLI flags (e.g. "--workers", "2"), ``env``
    extra environment variables. Its output goes to ``log`` (a file: a pipe nobody reads could block it)."""

    def __init__(self, data_dir: Path, *args: str, log: Path | None = None, **env):
        self.data_dir = Path(data_dir)
        self.port = free_port()
        self.base = f"http://{HOST}:{self.port}"
        self.log = log or self.data_dir.parent / f"serve-{self.port}.log"
        self._out = open(self.log, "wb")
        self.proc = subprocess.Popen(
            serve_command(self.port, self.data_dir, *args),
            stdout=self._out,
            stderr=subprocess.STDOUT,
            env=clean_env(**env),
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if self.proc.poll() is not None:
                self._out.close()
                pytest.fail(f"hexcot serve exited with {self.proc.returncode}: {self.output()}")
            try:
                if httpx.get(f"{self.base}/health", timeout=1.0).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                self.kill()
                pytest.fail(f"hexcot serve did not answer /health within {START_TIMEOUT_S} s: {self.output()}")
            time.sleep(0.1)

    def output(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def kill(self) -> None:
        """SIGKILL, as a crash would."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)
        self._out.close()

    def stop(self) -> None:
        """SIGINT, uvicorn's graceful stop; SIGKILL if it does not stop within 15 s."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._out.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
