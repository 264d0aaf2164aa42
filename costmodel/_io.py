"""Atomic file writes for every package: a temporary name in the target's folder, then a rename.

A crash or an exception never leaves a half-written file under the target name, and no temporary file is left
behind. The temporary file is created with O_EXCL and mode 0o666 filtered by the umask, so the result gets the
same permissions as any file the process creates (tempfile.mkstemp would give 0o600).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path


def atomic_write(path, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` on a fresh temporary name beside ``path``, then rename it over ``path``."""
    path = Path(path)
    directory = path.parent
    while True:
        tmp = directory / f".{path.name}.{secrets.token_hex(6)}.tmp{path.suffix}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        break
    try:
        write(str(tmp))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write(path, write)


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savefig(fig, path, **savefig_kw) -> Path:
    """Save a matplotlib figure atomically (PNG unless ``format`` says otherwise)."""
    savefig_kw.setdefault("format", "png")
    return atomic_write(path, lambda tmp: fig.savefig(tmp, **savefig_kw))
