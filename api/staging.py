"""An upload's files while it is in flight, each upload under its own lock, and the sweep of a crashed one's.

An upload in flight (:class:`Staging`) names every file it writes in the store's folder ``.upload-<token>.<part>``
(the client's file, the .npz being written, that writer's own temporary ``..upload-<token>.…``), with a random
32-hex-digit token, and holds an exclusive ``flock`` on ``.upload-<token>.lock`` from before its first file until
after its last is removed. The kernel drops a lock when its process dies, however it dies (kill -9, the OOM
killer), so a lock nobody holds marks a crashed upload. :func:`sweep` removes the files of every upload whose lock
file is missing or not held, and never those of one whose lock is held, by this process or another worker of the
same data dir: it takes the lock itself (non-blocking) before removing anything. A writer checks, once it holds
its lock, that the lock file is still the one it created (a sweep could have taken it in the instant between its
creation and the ``flock``), and starts over with a new token otherwise.

This relies on ``flock`` working across the processes of a data dir, as the store's commit lock already does
(local file systems do; NFS emulates it with POSIX locks). Without ``fcntl`` (not POSIX) there are no locks and a
crashed upload's files are left for :data:`STALE_WITHOUT_LOCKS_S`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import secrets
import time
from pathlib import Path

from hexcot.costmodel.util import HAVE_FLOCK, lock_fd

log = logging.getLogger("hexcot.api")

PREFIX = ".upload-"
"""Every in-flight file of an upload starts with this (after a writer's own leading dot)."""
TOKEN = re.compile(r"^\.{1,2}upload-([0-9a-f]{32})\.")
"""An in-flight file's name: its upload's token."""
STALE_WITHOUT_LOCKS_S = 3600.0
"""Without ``fcntl`` (no locks): an upload's files this much older than now are taken as a crash's [s]."""


class Staging:
    """One upload in flight in ``folder``: its lock (held from construction to :meth:`close`) and its files.

    Use as a context manager; :meth:`path` names the upload's files, and :meth:`close` removes them all (the lock
    file last), whatever the upload left.
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._fd: int | None = None
        while True:
            self.token = secrets.token_hex(16)
            self.lock_path = self.folder / f"{PREFIX}{self.token}.lock"
            try:
                fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                continue
            if not HAVE_FLOCK:  # pragma: no cover
                self._fd = fd
                return
            lock_fd(fd)  # ours alone: nobody else opened it yet, or a sweep holds it briefly
            if _same_file(fd, self.lock_path):
                self._fd = fd
                return
            os.close(fd)  # a sweep took it as stale in the instant before our flock: start over

    def path(self, part: str) -> Path:
        """The upload's file named ``part`` (e.g. ``"tif"`` for the client's .tif, ``"out.npz"``)."""
        return self.folder / f"{PREFIX}{self.token}.{part}"

    def files(self) -> list[Path]:
        """The upload's files now (the lock file among them)."""
        return [self.folder / name for name in _names(self.folder).get(self.token, ())]

    def close(self) -> None:
        """Remove the upload's files, then the lock file, then release the lock."""
        if self._fd is None:
            return
        try:
            _remove(self.folder, _names(self.folder).get(self.token, []), self.lock_path)
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> Staging:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)


def _names(folder: Path) -> dict[str, list[str]]:
    """The in-flight files in ``folder`` by their upload's token."""
    out: dict[str, list[str]] = {}
    with os.scandir(folder) as entries:
        for entry in entries:
            m = TOKEN.match(entry.name)
            if m is not None:
                out.setdefault(m.group(1), []).append(entry.name)
    return out


def _remove(folder: Path, names: list[str], lock_path: Path) -> int:
    """Remove ``names`` (the lock file last); the bytes they took."""
    freed = 0
    for name in sorted(names, key=lambda n: n == lock_path.name):
        path = folder / name
        with contextlib.suppress(FileNotFoundError):
            freed += path.stat().st_size
            path.unlink()
    with contextlib.suppress(FileNotFoundError):
        lock_path.unlink()
    return freed


def sweep(folder: Path) -> tuple[int, int]:
    """Remove the files of every crashed upload in ``folder`` (its lock file missing or not held); (uploads
    removed, bytes freed). Uploads in flight, here or in another process, are left alone."""
    removed = freed = 0
    for token, names in _names(Path(folder)).items():
        lock_path = Path(folder) / f"{PREFIX}{token}.lock"
        try:
            fd = os.open(lock_path, os.O_RDWR)
        except FileNotFoundError:
            fd = None  # the lock file goes last: its files outlived their upload
        except OSError:
            continue
        try:
            if fd is not None:
                if not HAVE_FLOCK:  # pragma: no cover
                    if time.time() - os.fstat(fd).st_mtime < STALE_WITHOUT_LOCKS_S:
                        continue
                else:
                    if not lock_fd(fd, blocking=False):
                        continue  # held: the upload is alive
                    if not _same_file(fd, lock_path):
                        continue  # removed and perhaps made again meanwhile: leave it to the next sweep
            freed += _remove(Path(folder), names, lock_path)
            removed += 1
        finally:
            if fd is not None:
                os.close(fd)
    if removed:
        log.warning("removed the files of %d crashed upload(s) in %s: %d bytes", removed, folder, freed)
    return removed, freed
