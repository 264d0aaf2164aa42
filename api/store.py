"""The service's terrains and caches: bundled samples, uploaded terrains under ``data_dir/terrains``, and a
bounded, thread-safe LRU cache (used for loaded terrains and for prepared search graphs).

Uploaded terrain ``<id>`` is two files in ``data_dir/terrains``: ``<id>.npz`` (written by
:func:`planner.save_terrain`) and ``<id>.json``, a sidecar with the name, the client's file name, the upload
time, the SHA-256 of the .npz, the uploader (``owner``: a short id, or None) and the terrain's summary. Both are
written atomically (a temporary name in the same folder, then ``os.replace``), the .npz first: a terrain exists
once its sidecar does, and stops existing once its sidecar is gone (a delete removes the sidecar first). The store
keeps no index of its own, it reads the folder, so it survives a restart and several worker processes see each
other's uploads and deletes. Ids match :data:`ID_PATTERN`; anything else is "not found" without touching the
filesystem.

Every change of the folder that the storage cap or another worker must see as one step (an upload's check and
commit, a delete, a quarantine) holds this store's thread lock and an exclusive ``flock`` on
``data_dir/.terrains.lock`` (:data:`COMMIT_LOCK`), so it is one step across the worker processes of a data dir
too. The lock file is kept beside the folder, not in it: the folder's files stay exactly terrains, sidecars and
temporaries (all counted by :meth:`TerrainStore.usage_bytes`), and the sweep of stale temporaries can never remove
a lock another process holds.

A stored .npz that is missing or fails its SHA-256 when loaded is moved, with its sidecar, to
``data_dir/quarantine`` (:data:`QUARANTINE_DIR`) and answered with :class:`TerrainCorrupt`.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import logging
import os
import re
import secrets
import shutil
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from hexcot.costmodel.util import atomic_write_text, file_lock
from hexcot.planner import (
    FORMATS,
    SAMPLES,
    Format,
    Terrain,
    TerrainError,
    load_terrain,
    samples_dir,
    save_terrain,
)

from . import staging
from .errors import StoreError, TerrainCorrupt, TerrainNotFound, TerrainProtected, UploadError

__all__ = [
    "LruCache",
    "StoreError",
    "TerrainCorrupt",
    "TerrainNotFound",
    "TerrainProtected",
    "TerrainRecord",
    "TerrainStore",
    "UploadError",
]

log = logging.getLogger("hexcot.api")

ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")
"""Terrain ids: 1-64 characters, lower-case letters, digits, '_' and '-', starting with a letter or digit."""

BUNDLED_DIR = samples_dir()
BUNDLED = SAMPLES
"""The bundled sample terrains (read-only): id -> file in :data:`BUNDLED_DIR` (hexcot.planner's samples)."""

FORM_OPTIONS = ("cell_size", "z_scale", "z_offset", "nodata", "crs", "band", "resampling", "classes", "legend")
"""The loader options an upload may give as form fields, besides ``name``: one number or string each, except
``classes`` (a file part: the class raster) and ``legend`` (a file part: its JSON legend); ``crs`` may also come
as a ``prj`` file part. A ``transform`` cannot be uploaded. Which of them each format takes comes from the
planner's registry."""
_FIELDS_IN_MESSAGES = ("classes", "legend", "band", "resampling", "crs")
"""A loader's message naming one of these options (quoted) that the upload gave is about that form field, else
about ``file``."""
_FIELDS_ASKED_FOR = {"band": "choose it with 'band'", "crs": "give its CRS"}
"""...and these when the loader asks for them in these words although the upload did not give them (a multi-band
GeoTIFF needs ``band``, an .asc in degrees its ``crs``)."""


def _form_required(fmt: Format) -> tuple[str, ...]:
    """The form options an upload in ``fmt`` cannot do without: one for each of the format's required groups that
    the form offers a single option of (.npy needs 'cell_size' or 'transform'; the form offers only 'cell_size')."""
    out = []
    for group in fmt.required:
        offered = [key for key in group if key in FORM_OPTIONS]
        if len(offered) == 1:
            out.append(offered[0])
    return tuple(out)


UPLOAD_SUFFIXES = tuple(sorted(FORMATS))
"""The suffixes an upload may have: every format of :data:`hexcot.planner.io.FORMATS`."""
UPLOAD_OPTIONS = {
    suffix: tuple(key for key in FORM_OPTIONS if key in fmt.options) for suffix, fmt in sorted(FORMATS.items())
}
"""The loader options (form fields) each upload format takes, besides ``name``."""
UPLOAD_REQUIRED = {suffix: required for suffix, fmt in sorted(FORMATS.items()) if (required := _form_required(fmt))}
"""The form fields an upload in a format must give (.png: 'cell_size' and 'z_scale'; .npy: 'cell_size')."""

STALE_TEMP_SECONDS = 3600.0
"""Hidden files that are not an upload's (:mod:`hexcot.api.staging`: those go as soon as their upload's lock is
free) are removed this much after their last change, when a store opens its folder and at each upload [s]."""
ORPHAN_GRACE_SECONDS = 60.0
"""A terrain's .npz without its sidecar (an upload or delete killed between the two files) is removed, under the
commit lock, once this old [s]."""

COMMIT_LOCK = ".terrains.lock"
"""The lock file (in ``data_dir``, beside ``terrains/``; empty) whose ``flock`` makes an upload's check and commit,
a delete and a quarantine one step across processes."""
QUARANTINE_DIR = "quarantine"
"""Where (in ``data_dir``) the files of a stored terrain that fails its checksum are moved."""
OWNER_MAX_CHARS = 128
"""The longest ``owner`` an upload may record (a short id, e.g. a token hash's prefix)."""

_SIDECAR_VERSION = 1
_STORED_MAX_CELLS = 2**62  # our own files were checked against max_cells on upload
_CHUNK = 1 << 20


# --------------------------------------------------------------------------------------------------------------
# The cache


class LruCache:
    """A bounded, thread-safe least-recently-used cache whose values are built on a miss.

    :meth:`get_or_build` builds a missing value once even when several threads ask for it at the same time (the
    others wait for it and count as hits); building happens outside the cache's lock, so other keys stay served.
    """

    def __init__(self, capacity: int):
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise StoreError(f"'capacity' must be an integer >= 1: {capacity!r}")
        self.capacity = capacity
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self._building: dict[Hashable, threading.Lock] = {}
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0
        self.evictions = 0

    def _lookup(self, key):
        if key in self._data:
            self._data.move_to_end(key)
            self.hits += 1
            return True, self._data[key]
        return False, None

    def get_or_build(self, key: Hashable, build: Callable[[], Any]) -> tuple[Any, bool]:
        """The value for ``key`` and whether it was cached (``build()`` makes it on a miss)."""
        with self._lock:
            found, value = self._lookup(key)
            if found:
                return value, True
            key_lock = self._building.setdefault(key, threading.Lock())
        with key_lock:
            with self._lock:
                found, value = self._lookup(key)
                if found:
                    return value, True
                self.misses += 1
            try:
                value = build()
                with self._lock:
                    self._data[key] = value
                    self._data.move_to_end(key)
                    while len(self._data) > self.capacity:
                        self._data.popitem(last=False)
                        self.evictions += 1
            finally:
                with self._lock:
                    self._building.pop(key, None)
        return value, False

    def evict(self, match: Callable[[Any], bool]) -> int:
        """Drop every cached value whose key ``match`` accepts (e.g. :func:`keys_of` a deleted terrain); how many
        were dropped."""
        with self._lock:
            keys = [key for key in self._data if match(key)]
            for key in keys:
                del self._data[key]
        return len(keys)

    def __len__(self) -> int:
        return len(self._data)

    def stats(self) -> dict:
        """The cache's counters (capacity, size, hits, misses, evictions), for ``GET /health``."""
        with self._lock:
            return {
                "capacity": self.capacity,
                "size": len(self._data),
                "hits": self.hits,
                "misses": self.misses,
                "evictions": self.evictions,
            }


# --------------------------------------------------------------------------------------------------------------
# Records


@dataclass(frozen=True)
class TerrainRecord:
    """What the service says about a terrain: its id, kind, summary and (uploaded) provenance.

    ``version`` distinguishes the contents behind an id (``"bundled"``, or the SHA-256 of the uploaded .npz);
    caches key on it. ``owner`` is who uploaded it (the short id given to :meth:`TerrainStore.add`; None for the
    bundled terrains, anonymous uploads and sidecars written before owners were recorded).
    """

    id: str
    kind: str  # "bundled" | "uploaded"
    info: dict
    version: str
    source_filename: str | None = None
    uploaded_utc: str | None = None
    sha256: str | None = None
    size_bytes: int | None = field(default=None)
    owner: str | None = None

    def to_dict(self) -> dict:
        """The record as JSON."""
        return {
            "id": self.id,
            "kind": self.kind,
            **self.info,
            "source_filename": self.source_filename,
            "uploaded_utc": self.uploaded_utc,
            "sha256": self.sha256,
            "size_bytes": self.size_bytes,
            "owner": self.owner,
        }


def terrain_summary(terrain: Terrain) -> dict:
    """:meth:`Terrain.info` plus the surface classes of a terrain with a class map (else None)."""
    info = terrain.info()
    classes = None
    if terrain.legend:
        classes = [
            {"class_id": int(k), "mu": float(v["mu"]), "k_s_n_per_m": float(v["k_s"]), "name": v.get("name")}
            for k, v in terrain.legend.items()
        ]
    info["surface_classes"] = classes
    return info


def keys_of(terrain_id: str) -> Callable[[Any], bool]:
    """For :meth:`LruCache.evict`: whether a cache key is one of this terrain's (a tuple starting with its id, as
    the loaded terrains' and the prepared graphs' keys are)."""
    return lambda key: isinstance(key, tuple) and bool(key) and key[0] == terrain_id


class _Damaged(Exception):
    """A stored .npz that is missing or fails its checksum: ``problem`` for the client, ``detail`` for the log."""

    def __init__(self, problem: str, detail: str):
        super().__init__(problem)
        self.problem = problem
        self.detail = detail


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _fsync(path: Path, *, directory: bool = False) -> None:
    """Flush a file (or a folder's entries) to the disk, so an acknowledged upload survives a power cut too."""
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # a file system that cannot sync a folder
        pass
    finally:
        os.close(fd)


def _write_json_atomic(path: Path, obj: dict) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def clean_filename(filename: str | None) -> str:
    """The client's file name without any directory part or control characters, at most 255 characters."""
    name = (filename or "").replace("\\", "/").rsplit("/", 1)[-1]
    name = "".join(ch for ch in name if ch.isprintable())
    return name[-255:]


def _slug(text: str) -> str:
    s = re.sub(r"[^a-z0-9_-]+", "-", text.lower()).strip("-_")
    return re.sub(r"-{2,}", "-", s)[:48].strip("-_")


# --------------------------------------------------------------------------------------------------------------
# The store


class TerrainStore:
    """Bundled terrains (loaded on first use and kept) and uploaded ones (kept in an LRU of ``keep_loaded``).

    Parameters
    ----------
    data_dir : The service's data folder; uploads go to ``data_dir/terrains`` (created if missing).
    max_cells : Largest grid an upload may declare (rows x cols).
    keep_loaded : How many uploaded terrains stay loaded in memory.
    bundled_dir : Where the bundled files are (default :data:`BUNDLED_DIR`).
    max_storage_bytes : The most the folder's files may take [bytes]; an upload that would pass it is refused
        with ``storage_full`` (None: no cap). The last check and the commit (the sidecar) are one step under this
        store's thread lock and the data dir's ``flock`` (:data:`COMMIT_LOCK`), so the cap holds exactly across
        the threads of a process and across the worker processes (each its own store) of one data dir. Files in
        flight (staged uploads, .npz written but not committed, other uploads' temporaries) count as used.
    """

    def __init__(
        self,
        data_dir,
        *,
        max_cells: int,
        keep_loaded: int = 8,
        bundled_dir: Path = BUNDLED_DIR,
        max_storage_bytes: int | None = None,
    ):
        self.dir = Path(data_dir) / "terrains"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.lock_path = Path(data_dir) / COMMIT_LOCK
        self.quarantine_dir = Path(data_dir) / QUARANTINE_DIR
        self.max_cells = max_cells
        self.max_storage_bytes = max_storage_bytes
        self._commit = threading.Lock()
        self.bundled_dir = Path(bundled_dir)
        self._bundled = LruCache(len(BUNDLED))
        self._uploaded = LruCache(keep_loaded)
        self._remove_stale_temporaries(orphans=True)  # at start-up: a crashed upload's files go now

    @contextlib.contextmanager
    def _exclusive(self) -> Iterator[None]:
        """Hold this store's thread lock and an exclusive ``flock`` on :data:`COMMIT_LOCK` (created if missing):
        one change of the folder at a time, across the threads and the processes of the data dir."""
        with self._commit, file_lock(self.lock_path):
            yield

    # -- lookup ------------------------------------------------------------------------------------------------
    @staticmethod
    def valid_id(terrain_id) -> bool:
        """Whether ``terrain_id`` is a well-formed terrain id."""
        return isinstance(terrain_id, str) and ID_PATTERN.fullmatch(terrain_id) is not None

    def _bundled_path(self, terrain_id: str) -> Path | None:
        name = BUNDLED.get(terrain_id)
        if name is None:
            return None
        path = self.bundled_dir / name
        return path if path.is_file() else None

    def _load_bundled(self, terrain_id: str) -> tuple[Terrain, TerrainRecord]:
        path = self._bundled_path(terrain_id)
        assert path is not None  # the caller checked it

        def build():
            terrain = load_terrain(path)
            return terrain, TerrainRecord(terrain_id, "bundled", terrain_summary(terrain), "bundled")

        value, _ = self._bundled.get_or_build(terrain_id, build)
        return value

    def _sidecar(self, terrain_id: str) -> dict | None:
        path = self.dir / f"{terrain_id}.json"
        try:
            with open(path, encoding="utf-8") as fh:
                data = json.load(fh)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            log.warning("terrain sidecar %s is unreadable: %s", path, exc)
            return None
        if not isinstance(data, dict) or data.get("id") != terrain_id:
            log.warning("terrain sidecar %s does not describe terrain %r", path, terrain_id)
            return None
        return data

    @staticmethod
    def _record(data: dict) -> TerrainRecord:
        owner = data.get("owner")  # absent from sidecars written before owners were recorded
        return TerrainRecord(
            data["id"],
            "uploaded",
            data["info"],
            data["sha256"],
            data.get("source_filename"),
            data.get("uploaded_utc"),
            data["sha256"],
            data.get("size_bytes"),
            owner if isinstance(owner, str) else None,
        )

    def record(self, terrain_id: str) -> TerrainRecord:
        """The record of a terrain; TerrainNotFound for an unknown or invalid id."""
        if not self.valid_id(terrain_id):
            raise TerrainNotFound(str(terrain_id))
        if self._bundled_path(terrain_id) is not None:
            return self._load_bundled(terrain_id)[1]
        data = self._sidecar(terrain_id)
        if data is None:
            raise TerrainNotFound(terrain_id)
        return self._record(data)

    def terrain(self, terrain_id: str) -> tuple[Terrain, TerrainRecord]:
        """The loaded terrain and its record; TerrainNotFound for an unknown or invalid id.

        An uploaded terrain's .npz is checked against the SHA-256 in its sidecar when it is loaded. One that is
        missing or fails it is quarantined (:meth:`_quarantine`) and raises TerrainCorrupt naming the id.
        """
        if not self.valid_id(terrain_id):
            raise TerrainNotFound(str(terrain_id))
        if self._bundled_path(terrain_id) is not None:
            return self._load_bundled(terrain_id)
        data = self._sidecar(terrain_id)
        if data is None:
            self._uploaded.evict(keys_of(terrain_id))  # deleted, perhaps by another worker
            raise TerrainNotFound(terrain_id)
        record = self._record(data)
        path = self.dir / f"{terrain_id}.npz"

        def build():
            try:
                digest = _sha256(path)
                if digest != record.sha256:
                    raise _Damaged("fails its checksum", f"SHA-256 {digest}, the sidecar says {record.sha256}")
                return load_terrain(path, max_cells=_STORED_MAX_CELLS)
            except FileNotFoundError:
                raise _Damaged("is missing", "no such file") from None

        try:
            terrain, _ = self._uploaded.get_or_build((terrain_id, record.version), build)
        except _Damaged as exc:
            raise self._quarantine(record, exc) from None
        return terrain, record

    def _quarantine(self, record: TerrainRecord, damage: _Damaged) -> StoreError:
        """Move both files of a stored terrain whose .npz is missing or fails its checksum to
        :data:`QUARANTINE_DIR`, the sidecar first, and return the error to raise: TerrainCorrupt, or
        TerrainNotFound when the terrain was deleted (or quarantined by another worker) meanwhile. The log names
        the paths; the error names the id only."""
        tid = record.id
        with self._exclusive():
            data = self._sidecar(tid)
            if data is None or data.get("sha256") != record.sha256:
                return TerrainNotFound(tid)  # its files are gone or are another terrain's: nothing of ours to move
            self.quarantine_dir.mkdir(parents=True, exist_ok=True)
            stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%S.%fZ")
            moved = []
            for src in (self.dir / f"{tid}.json", self.dir / f"{tid}.npz"):  # the sidecar first: it stops existing
                dst = self.quarantine_dir / src.name
                n = 0
                while dst.exists():
                    n += 1
                    dst = self.quarantine_dir / (f"{src.name}.{stamp}" + (f".{n}" if n > 1 else ""))
                try:
                    shutil.move(src, dst)
                    moved.append(str(dst))
                except FileNotFoundError:  # the .npz that "is missing"
                    pass
                except OSError:
                    log.exception("cannot move %s to %s; removing it", src, dst)
                    with contextlib.suppress(OSError):
                        src.unlink()
            _fsync(self.dir, directory=True)
            _fsync(self.quarantine_dir, directory=True)
        self._uploaded.evict(keys_of(tid))
        log.error(
            "stored terrain %r: %s %s (%s); quarantined: moved to %s",
            tid,
            self.dir / f"{tid}.npz",
            damage.problem,
            damage.detail,
            ", ".join(moved) or "(nothing left to move)",
        )
        return TerrainCorrupt(tid, damage.problem)

    def records(self) -> list[TerrainRecord]:
        """Every terrain: the bundled ones (in :data:`BUNDLED` order), then the uploaded ones, oldest first."""
        out = [self._load_bundled(tid)[1] for tid in BUNDLED if self._bundled_path(tid) is not None]
        uploaded = []
        for path in self.dir.glob("*.json"):
            tid = path.stem
            if not self.valid_id(tid) or tid in BUNDLED or not (self.dir / f"{tid}.npz").is_file():
                continue
            data = self._sidecar(tid)
            if data is not None:
                uploaded.append(self._record(data))
        uploaded.sort(key=lambda r: (r.uploaded_utc or "", r.id))
        return out + uploaded

    def counts(self) -> dict:
        """How many terrains there are of each kind (without loading any)."""
        bundled = sum(self._bundled_path(t) is not None for t in BUNDLED)
        uploaded = sum(
            1
            for p in self.dir.glob("*.json")
            if self.valid_id(p.stem) and p.stem not in BUNDLED and (self.dir / f"{p.stem}.npz").is_file()
        )
        return {"bundled": bundled, "uploaded": uploaded}

    def delete(self, terrain_id: str) -> TerrainRecord:
        """Delete an uploaded terrain and return its record (so the caller can drop what it cached for it).

        TerrainNotFound for an unknown or invalid id (also for the second of two deletes of one id), and
        TerrainProtected for a bundled one. Under the commit lock (:meth:`_exclusive`, so as one step for every
        thread and worker process): the sidecar is removed first, so the terrain stops existing at once for every
        worker, then the .npz, and the folder is flushed; the freed bytes count for the storage cap at once. The
        terrain is dropped from this store's loaded terrains (other workers drop theirs when next asked for it).
        """
        if not self.valid_id(terrain_id):
            raise TerrainNotFound(str(terrain_id))
        if terrain_id in BUNDLED:
            raise TerrainProtected(terrain_id)
        with self._exclusive():
            data = self._sidecar(terrain_id)
            if data is None:
                raise TerrainNotFound(terrain_id)
            record = self._record(data)
            try:
                (self.dir / f"{terrain_id}.json").unlink()
            except FileNotFoundError:
                raise TerrainNotFound(terrain_id) from None
            with contextlib.suppress(FileNotFoundError):
                (self.dir / f"{terrain_id}.npz").unlink()
            _fsync(self.dir, directory=True)
        self._uploaded.evict(keys_of(terrain_id))
        log.info("deleted terrain %r (owner %s)", terrain_id, record.owner)
        return record

    def usage_bytes(self, *, exclude: tuple[Path, ...] = ()) -> int:
        """Bytes the folder's files take (terrains, sidecars and temporaries), except ``exclude``."""
        total = 0
        skip = {p.name for p in exclude}
        for entry in os.scandir(self.dir):
            if entry.name in skip:
                continue
            try:
                if entry.is_file(follow_symlinks=False):
                    total += entry.stat(follow_symlinks=False).st_size
            except OSError:  # removed while we counted
                pass
        return total

    def _full(self, needed: int, used: int) -> UploadError:
        return UploadError(
            "storage_full",
            f"the terrain store is full: this upload needs about {needed} bytes, "
            f"{used} of max_storage_bytes = {self.max_storage_bytes} are in use; delete stored "
            "terrains (both files of an id) or raise HEXCOT_MAX_STORAGE_BYTES",
            "file",
        )

    # -- uploads -----------------------------------------------------------------------------------------------
    def _new_id(self, name: str) -> str:
        base = _slug(name) or "terrain"
        while True:
            tid = f"{base}-{secrets.token_hex(4)}"
            taken = (self.dir / f"{tid}.json").exists() or (self.dir / f"{tid}.npz").exists()
            if tid not in BUNDLED and not taken:
                return tid

    def add(
        self,
        fileobj: BinaryIO,
        *,
        filename: str,
        options: dict,
        name: str | None = None,
        max_bytes: int,
        check: Callable[[Terrain], None] | None = None,
        owner: str | None = None,
        attachments: dict[str, tuple[BinaryIO, str]] | None = None,
    ) -> TerrainRecord:
        """Store an uploaded terrain file and return its record.

        ``fileobj`` is copied to a temporary file in the store's folder (refused with ``too_large`` past
        ``max_bytes``), parsed by :func:`planner.load_terrain` with ``options`` (the format from the suffix of
        ``filename``), checked by ``check`` (which raises UploadError), saved as .npz and described by its
        sidecar, which records ``owner`` (who uploaded it: a short id such as a token hash's prefix, at most
        :data:`OWNER_MAX_CHARS` printable characters; None for anonymous). ``attachments`` are the loader options
        that come as files of their own (``classes``: option -> (file object, client file name)): each is
        staged beside the terrain file under the same limits and passed to the loader as its path. Raises
        UploadError; whatever happens, no temporary file is left behind, and a refused upload leaves nothing at all.
        """
        if owner is not None and not (
            isinstance(owner, str) and 0 < len(owner) <= OWNER_MAX_CHARS and owner.isprintable()
        ):
            raise StoreError(f"'owner' must be None or 1-{OWNER_MAX_CHARS} printable characters: {owner!r:.100}")
        filename = clean_filename(filename)
        suffix = Path(filename).suffix.lower()
        if suffix not in UPLOAD_SUFFIXES:
            shown = suffix or "(none)"
            raise UploadError(
                "bad_terrain",
                f"unsupported terrain file type {shown!r} of {filename!r}; supported: {', '.join(UPLOAD_SUFFIXES)}",
                "file",
            )
        self._remove_stale_temporaries()  # a crashed upload's files never count against the cap
        cap = self.max_storage_bytes
        used = self.usage_bytes() if cap is not None else 0
        if cap is not None and used >= cap:
            raise self._full(1, used)
        with staging.Staging(self.dir) as stage:  # its lock held until its files are gone
            tmp = stage.path(suffix.lstrip("."))
            staged: list[tuple[Path, str]] = []  # (staged file, client file name) of each attachment
            size = self._stage(fileobj, tmp, max_bytes, used, "file")
            if size == 0:
                raise UploadError("bad_terrain", f"{filename}: the file is empty", "file")
            options = dict(options)
            attached_bytes = 0  # count for the storage cap, not in the terrain's size_bytes
            for key, (attached, attached_name) in (attachments or {}).items():
                part_suffix = Path(clean_filename(attached_name)).suffix.lower()
                part = stage.path(f"{key}{part_suffix}")  # staged under the upload's lock, like the file
                staged.append((part, clean_filename(attached_name) or key))
                attached_bytes += self._stage(attached, part, max_bytes, used + size + attached_bytes, key)
                options[key] = part
            label = name if name is not None else Path(filename).stem
            try:
                terrain = load_terrain(tmp, max_cells=self.max_cells, name=label, **options)
            except TerrainError as exc:
                message = str(exc)
                for part, part_filename in staged:  # before the folder is scrubbed to "<data>"
                    message = message.replace(str(part), part_filename)
                message = self._scrub(message, tmp, filename)
                # a message about an option the upload gave (or must give) is about its form field
                # ("dem.tif: 'classes' cls.tif: ...", "... choose it with 'band' ...")
                named = [k for k in _FIELDS_IN_MESSAGES if k in options or _FIELDS_ASKED_FOR.get(k, "\0") in message]
                at = {key: message.find(f"'{key}'") for key in named if f"'{key}'" in message}
                field = min(at, key=at.__getitem__) if at else "file"
                raise UploadError("bad_terrain", message, field) from None
            except (MemoryError, RecursionError):
                raise UploadError(
                    "bad_terrain", f"{filename}: the file could not be read within the server's memory", "file"
                ) from None
            except Exception:  # a reader's unexpected failure on a hostile file: the file's fault, not ours
                log.exception("reading an uploaded %s file failed", suffix)
                raise UploadError(
                    "bad_terrain", f"{filename}: could not be read as a {suffix} terrain", "file"
                ) from None
            if check is not None:
                check(terrain)
            staged_files = (tmp, *(p for p, _ in staged))
            return self._save(terrain, filename, size, staged=staged_files, owner=owner, stage=stage)

    def _stage(self, fileobj: BinaryIO, path: Path, max_bytes: int, used: int, field: str) -> int:
        """Copy ``fileobj`` into the staged file ``path``, refused past ``max_bytes`` or the storage cap (``used``
        bytes in use already); its size [bytes]."""
        cap = self.max_storage_bytes
        size = 0
        with open(path, "wb") as out:
            while chunk := fileobj.read(_CHUNK):
                size += len(chunk)
                if size > max_bytes:
                    what = "the file" if field == "file" else f"the '{field}' file"
                    raise UploadError("too_large", f"{what} is larger than max_upload_bytes = {max_bytes} bytes", field)
                if cap is not None and used + size > cap:  # not even room to stage the upload
                    raise self._full(size, used)
                out.write(chunk)
        return size

    def _save(
        self,
        terrain: Terrain,
        filename: str,
        size: int,
        staged: tuple[Path, ...] = (),
        owner: str | None = None,
        stage: staging.Staging | None = None,
    ) -> TerrainRecord:
        tid = self._new_id(terrain.name or Path(filename).stem)
        npz = self.dir / f"{tid}.npz"
        sidecar = self.dir / f"{tid}.json"
        out = stage.path("out.npz") if stage is not None else npz  # written under the upload's name and lock
        try:
            save_terrain(terrain, out)
            _fsync(out)  # the .npz is on disk before the sidecar that makes it a terrain
            data = {
                "format": _SIDECAR_VERSION,
                "id": tid,
                "name": terrain.name,
                "source_filename": filename,
                "size_bytes": size,
                "uploaded_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds"),
                "sha256": _sha256(out),
                "owner": owner,
                "info": terrain_summary(terrain),
            }
            with self._exclusive():  # the cap is checked and the terrain committed as one step, across processes
                if self.max_storage_bytes is not None:
                    # the staged upload is removed next; the sidecar is counted at its size
                    used = self.usage_bytes(exclude=staged)
                    sidecar_bytes = len(json.dumps(data, indent=2, sort_keys=True)) + 1
                    if used + sidecar_bytes > self.max_storage_bytes:
                        new = out.stat().st_size + sidecar_bytes
                        out.unlink()  # before the next commit counts it
                        raise self._full(new, used + sidecar_bytes - new)
                if out != npz:
                    os.replace(out, npz)  # the .npz takes its name and gets its sidecar under the commit lock
                _write_json_atomic(sidecar, data)
            _fsync(self.dir, directory=True)
        except BaseException:
            for path in (sidecar, npz):
                try:
                    path.unlink()
                except FileNotFoundError:
                    pass
            raise
        return self._record(data)

    def _scrub(self, message: str, tmp: Path, filename: str) -> str:
        """A loader's message with the temporary file's path (and the store's folder) replaced by the client's
        file name: no server path reaches a client."""
        for text in (str(tmp), tmp.name):
            message = message.replace(text, filename)
        return message.replace(str(self.dir), "<data>")

    def _remove_stale_temporaries(self, *, orphans: bool = False) -> None:
        """Remove crashed uploads' files (:func:`staging.sweep`: those whose lock no live process holds), other
        hidden files older than :data:`STALE_TEMP_SECONDS` and, with ``orphans``, under the commit lock, the .npz
        files without a sidecar older than :data:`ORPHAN_GRACE_SECONDS`."""
        staging.sweep(self.dir)
        now = time.time()
        for path in self.dir.glob(".*"):
            try:
                if staging.TOKEN.match(path.name) is None and path.is_file():
                    if now - path.stat().st_mtime > STALE_TEMP_SECONDS:
                        path.unlink()
            except OSError:
                pass
        if not orphans:
            return
        with self._exclusive():  # a commit renames the .npz and writes its sidecar under this lock
            for path in self.dir.glob("*.npz"):
                try:
                    if not path.with_suffix(".json").exists() and now - path.stat().st_mtime > ORPHAN_GRACE_SECONDS:
                        log.warning("removing %s: a stored terrain's file without its sidecar", path)
                        path.unlink()
                except OSError:
                    pass


def surface_ranges_ok(terrain: Terrain, mu_range, ks_range) -> str | None:
    """None when the terrain's surface layers (if any) lie within the table's ranges, else what is wrong."""
    layers = terrain.surface_arrays()
    if layers is None:
        return None
    for key, arr, (lo, hi), unit in (("mu", layers[0], mu_range, ""), ("k_s", layers[1], ks_range, " N/m")):
        vals = arr[np.isfinite(arr)]
        if vals.size and (vals.min() < lo or vals.max() > hi):
            bad = vals[(vals < lo) | (vals > hi)][0]
            return (
                f"the terrain's '{key}' layer must lie within the COT table's range [{lo:g}, {hi:g}]{unit}: "
                f"{float(bad)!r}"
            )
    return None
