"""Crashed uploads' files (api/staging.py, api/store.py): an upload killed with SIGKILL mid-write leaves its files,
which the next store start (and the next upload) removes and the storage cap does not count; an upload in flight,
in this process or another, is never touched by a sweep."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hexcot.api import staging
from hexcot.api.store import TerrainStore

MiB = 1 << 20

# An upload that stalls (its client went quiet) after 3 MiB, in another process that the test then kills.
STALLED_UPLOAD = textwrap.dedent(
    """
    import sys, time
    from hexcot.api.store import TerrainStore

    class Stalled:
        sent = 0
        def read(self, n):
            if self.sent < 3:
                self.sent += 1
                return b"\\0" * (1 << 20)
            print("staged", flush=True)
            time.sleep(600)
            return b""

    store = TerrainStore(sys.argv[1], max_cells=10**6)
    store.add(Stalled(), filename="big.npy", options={"cell_size": 1.0}, max_bytes=1 << 30)
    """
)


def _npy(side: int = 8) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.zeros((side, side)))
    return buf.getvalue()


def _hidden(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.name.startswith(".")}


def _real_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.iterdir() if not p.name.startswith("."))


def _kill_mid_upload(data_dir: Path) -> set[str]:
    """Run an upload in another process, SIGKILL it once 3 MiB are staged; the files it left."""
    proc = subprocess.Popen(
        [sys.executable, "-c", STALLED_UPLOAD, str(data_dir)], stdout=subprocess.PIPE, text=True, env=os.environ
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "staged"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return _hidden(data_dir / "terrains")


def test_a_killed_upload_is_swept_at_the_next_start_and_not_counted(tmp_path):
    store = TerrainStore(tmp_path, max_cells=10**6, max_storage_bytes=10 * MiB)
    kept = store.add(io.BytesIO(_npy()), filename="kept.npy", options={"cell_size": 1.0}, max_bytes=MiB)
    folder = tmp_path / "terrains"
    left = _kill_mid_upload(tmp_path)
    token = next(staging.TOKEN.match(n).group(1) for n in left)  # type: ignore[union-attr]
    assert left == {f".upload-{token}.lock", f".upload-{token}.npy"}  # the lock file and the staged 3 MiB
    assert (folder / f".upload-{token}.npy").stat().st_size == 3 * MiB
    assert store.usage_bytes() > 3 * MiB  # what the crash left is on the disk

    restarted = TerrainStore(tmp_path, max_cells=10**6, max_storage_bytes=10 * MiB)  # a worker (re)starts
    assert _hidden(folder) == set()
    assert restarted.usage_bytes() == _real_bytes(folder) < MiB  # the terrain's two files, nothing else
    assert [r.id for r in restarted.records() if r.kind == "uploaded"] == [kept.id]


def test_a_killed_upload_does_not_count_against_the_cap_of_the_next_upload(tmp_path):
    store = TerrainStore(tmp_path, max_cells=10**6, max_storage_bytes=4 * MiB)
    _kill_mid_upload(tmp_path)  # 3 MiB of the 4 MiB cap taken by a dead upload
    record = store.add(io.BytesIO(_npy(400)), filename="next.npy", options={"cell_size": 1.0}, max_bytes=4 * MiB)
    assert record.size_bytes == len(_npy(400)) > MiB  # room for it: the crash's files were swept first
    assert _hidden(tmp_path / "terrains") == set()


class _Gate:
    """A file object that gives one chunk, then waits for ``go`` before the end (an upload in flight)."""

    def __init__(self, data: bytes):
        self.data = data
        self.staged = threading.Event()
        self.go = threading.Event()
        self.sent = False

    def read(self, n: int) -> bytes:
        if not self.sent:
            self.sent = True
            return self.data
        self.staged.set()
        assert self.go.wait(30)
        return b""


def test_a_sweep_never_removes_an_upload_in_flight(tmp_path):
    store = TerrainStore(tmp_path, max_cells=10**6)
    folder = tmp_path / "terrains"
    gate = _Gate(_npy(64))
    result: dict = {}

    def upload() -> None:
        result["record"] = store.add(gate, filename="live.npy", options={"cell_size": 1.0}, max_bytes=MiB)

    t = threading.Thread(target=upload)
    t.start()
    try:
        assert gate.staged.wait(30)
        in_flight = _hidden(folder)
        assert len(in_flight) == 2  # its lock and its staged file
        old = time.time() - 7200
        for name in in_flight:  # as old as any crash's: only the lock tells them apart
            os.utime(folder / name, (old, old))
        TerrainStore(tmp_path, max_cells=10**6)  # another worker starts and sweeps
        assert staging.sweep(folder) == (0, 0)
        subprocess.run(  # and a sweep in another process
            [sys.executable, "-c", f"from hexcot.api import staging; assert staging.sweep({str(folder)!r}) == (0, 0)"],
            check=True,
            timeout=60,
        )
        assert _hidden(folder) == in_flight
    finally:
        gate.go.set()
        t.join(30)
    assert result["record"].size_bytes == len(_npy(64))  # the upload finished, whole
    assert _hidden(folder) == set()  # and took its files with it


def test_a_lock_taken_by_a_sweep_before_the_writer_locks_it_starts_over(tmp_path, monkeypatch):
    """The instant between creating the lock file and flock-ing it: a sweep that takes it there removes it, and
    the writer, seeing its lock file gone, makes a new one."""
    made = []
    real_lock = staging.lock_fd

    def lock_fd(fd, **kw):
        if not made:  # the first lock file: a sweep gets in first
            made.append(fd)
            staging.sweep(tmp_path)
        return real_lock(fd, **kw)

    monkeypatch.setattr(staging, "lock_fd", lock_fd)
    with staging.Staging(tmp_path) as stage:
        monkeypatch.setattr(staging, "lock_fd", real_lock)
        assert stage.lock_path.exists() and len(made) == 1
        stage.path("tif").write_bytes(b"x")
        assert staging.sweep(tmp_path) == (0, 0)
        assert {p.name for p in stage.files()} == {stage.lock_path.name, stage.path("tif").name}
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("age, kept", [(10.0, True), (3600.0, False)])
def test_a_terrain_file_without_its_sidecar_goes_at_start_up_once_old(tmp_path, age, kept):
    folder = tmp_path / "terrains"
    folder.mkdir()
    orphan = folder / "lost-0123abcd.npz"  # an upload killed between the .npz and its sidecar (older releases)
    orphan.write_bytes(b"x" * 1000)
    old = time.time() - age
    os.utime(orphan, (old, old))
    TerrainStore(tmp_path, max_cells=10**6)
    assert orphan.exists() is kept
