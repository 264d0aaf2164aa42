"""The service's robots: the catalogue (:class:`hexcot.costmodel.catalog.RobotCatalog`, rooted at the data dir), the
state of each robot's COT table, one background thread that builds tables one at a time from a bounded queue, and
a least-recently-used cache of loaded tables bounded by bytes. See docs/api.md (Robots).

A robot's table is in one of these states (``GET /robots/{id}``, ``table.state``):

``queued``    waiting for the build thread (``queue_position``, 1 next; none: next, once another process's build of
              the data dir ends)
``building``  being built (``progress``: grid points ``done`` of ``total``)
``ready``     on disk and loadable; routes, ranges and COT queries may name the robot
``failed``    its last build failed (``reason``); kept on disk, so it survives a restart; POST it again to retry
``missing``   not built yet; ``POST /robots`` with its name and parameters builds it
``corrupt``   on disk but unreadable (``reason``); ``POST /robots`` again (or ``hexcot robot build NAME``) rebuilds it

Beside the catalogue's ``robots/<name>.json`` and ``tables/<key>.npz`` the registry keeps, under the data dir:

``tables/<key>.failed.json``  why the last build of that table failed (removed when it is asked for again)
``tables/.build.lock``        locked (``flock``) by the process building a table, so that several workers of one
                              data dir never build at the same time; one that finds the table built meanwhile
                              skips its build

At start-up, added robots whose table is missing and not marked failed (a build cut short by ``kill -9`` or a
shutdown) are queued again. A table is written atomically by the catalogue, so an interrupted build leaves none.
"""

from __future__ import annotations

import atexit
import contextlib
import datetime as _dt
import json
import logging
import math
import os
import re
import threading
import time
import weakref
from collections import OrderedDict, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

from hexcot.costmodel.catalog import (
    DEFAULT_ROBOT,
    NAME_RULE,
    Robot,
    RobotCatalog,
    bundled_tables,
    key_of_table,
)
from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.errors import CatalogError, HexcotError, TableError
from hexcot.costmodel.params import ROBOT_PRESETS, RobotParams
from hexcot.costmodel.table import MODEL_VERSION, CotTable, default_table_path
from hexcot.costmodel.util import atomic_write_text, data_file, file_lock

from .errors import ApiError

log = logging.getLogger("hexcot.api.robots")

STATES = ("queued", "building", "ready", "failed", "missing", "corrupt")
LOCK_FILE = ".build.lock"
LOCK_POLL_S = 0.2
STALE_TEMPORARY_S = 60.0
"""A temporary file in tables/ or robots/ older than this was left by a crash (a save takes well under a second)."""
_TEMPORARY = re.compile(r"^\..+\.[0-9a-f]{12}\.tmp(\.\w+)?$")  # costmodel.util.atomic_write's names
_PATHS = re.compile(r"(?:/[\w.@+~-]+){2,}/?")


@dataclass(frozen=True)
class TableStatus:
    """A robot's table: its state and, when they apply, the build's progress, the place in the queue, and why a
    build failed or a table cannot be read."""

    state: str
    done: int | None = None
    total: int | None = None
    position: int | None = None
    reason: str | None = None

    def to_dict(self) -> dict:
        """The status as JSON (``state``, and the build's progress or error where there is one)."""
        out: dict = {"state": self.state}
        if self.state == "building":
            out["progress"] = {"done": self.done or 0, "total": self.total or 0}
        if self.position is not None:
            out["queue_position"] = self.position
        if self.reason is not None:
            out["reason"] = self.reason
        return out


READY = TableStatus("ready")


@dataclass(frozen=True)
class RobotTable:
    """A robot resolved for a query: its id (None when the default table's robot has no name in the catalogue),
    its parameters, its loaded table and that table's identity (part of the graph cache's key)."""

    name: str | None
    params: RobotParams
    table: CotTable
    ident: str
    electrical: ElectricalModel | None = None  # the robot's battery side (not part of its table's identity)


@dataclass
class _Job:
    """A table to build (mutable; only under the registry's lock)."""

    key: str
    robot: Robot
    state: str = "queued"
    done: int = 0
    total: int = 0
    started: float = 0.0


@dataclass(frozen=True)
class _Cached:
    table: CotTable
    signature: tuple
    nbytes: int
    ident: str


class _Cancelled(Exception):
    """The registry is closing: a build stops after its current chunk of grid points."""


def table_nbytes(table: CotTable) -> int:
    """The memory a loaded table's arrays take [bytes]."""
    arrays = [table.inclines, table.courses, table.mus, table.kss, table.critical]
    arrays += [*table.arrays.values(), *table.critical_values.values()]
    return int(sum(a.nbytes for a in arrays))


def table_ident(table: CotTable) -> str:
    """A loaded table's identity: its content key (robot, grid, model version) and checksum."""
    return f"{key_of_table(table)}-{str(table.metadata.get('checksum', ''))[:16]}"


def _signature(path: Path) -> tuple | None:
    """What tells a file apart from the one that was there before (a rebuild renames a new file over it)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def bundled_for(table_path: Path | None) -> tuple[Path, ...]:
    """The shipped tables, with ``table_path`` (the service's ``HEXCOT_TABLE``) standing for the default one."""
    first = Path(table_path) if table_path is not None else default_table_path()
    return (first, *(p for p in bundled_tables()[1:] if p != first))


def key_parameters(params: RobotParams) -> dict:
    """The numbers that tell robots apart at a glance, with their units."""
    return {
        "mass_kg": params.mass,
        "leg_length_m": params.leg_length,
        "freq_hz": params.freq,
        "nominal_speed_mps": params.nominal_speed,
    }


class RobotRegistry:
    """The robots of one service process and their tables (thread-safe).

    ``catalog``: the catalogue (its root is the data dir). ``default_table``: the table of a request without a
    robot (``HEXCOT_TABLE``, the paper's robot), always kept in memory. ``max_queue``: builds that may wait for
    the running one. ``cache_bytes``: the memory budget of the other loaded tables. ``executor``: any
    ``concurrent.futures.Executor`` to run the builds' simulations on (default: a thread pool in this process).
    ``resume``: queue again the builds a crash or a shutdown cut short.
    """

    def __init__(
        self,
        catalog: RobotCatalog,
        default_table: CotTable,
        *,
        max_queue: int = 4,
        cache_bytes: int = 256 * 1024 * 1024,
        executor=None,
        resume: bool = True,
    ):
        self.catalog = catalog
        self.max_queue = max_queue
        self.cache_bytes = cache_bytes
        self.executor = executor
        params = default_table.robot
        name = DEFAULT_ROBOT if ROBOT_PRESETS[DEFAULT_ROBOT].params == params else None
        self.default = RobotTable(name, params, default_table, table_ident(default_table))
        self._lock = threading.Lock()
        self._load_lock = threading.Lock()
        self._submit_lock = threading.Lock()
        self._queue: deque[_Job] = deque()
        self._jobs: dict[str, _Job] = {}  # key -> its queued or running build
        self._failed: dict[str, str] = {}  # key -> reason, of failures that could not be written to disk
        self._cache: OrderedDict[str, _Cached] = OrderedDict()
        self._checked: dict[str, tuple[tuple, str, str | None]] = {}  # path -> (signature, state, reason)
        self._thread: threading.Thread | None = None
        self._closing = False
        self.builds = 0
        self.hits = 0
        self.loads = 0
        self.evictions = 0
        self.last_build_s: float | None = None
        atexit.register(_close_at_exit, weakref.ref(self))
        if resume:
            self.resume()

    # -- robots -------------------------------------------------------------------------------------------------
    def robot(self, name: str) -> Robot:
        """The robot ``name``: 404 ``not_found`` when there is none, 409 when its stored entry is unreadable."""
        if not isinstance(name, str) or not NAME_RULE.fullmatch(name):
            raise self._not_found(str(name))
        try:
            return self.catalog.get(name)
        except CatalogError as exc:
            if exc.reason == "not_found":
                raise self._not_found(name) from None
            log.warning("robot %r: %s", name, exc)
            raise ApiError(
                409,
                "robot_not_ready",
                f"robot {name!r}: its stored entry is unreadable; add it again: POST /robots with its name and params",
                field="robot",
                reason="corrupt",
            ) from None

    @staticmethod
    def _not_found(name: str) -> ApiError:
        shown = name if len(name) <= 64 else name[:61] + "..."
        return ApiError(404, "not_found", f"no robot {shown!r}; GET /robots lists them", field="robot")

    def robots(self) -> list[Robot]:
        """Every robot whose entry can be read: the presets, then the added robots by name."""
        out = []
        for name in self.catalog.names():
            try:
                out.append(self.catalog.get(name))
            except CatalogError as exc:
                log.warning("robot %r is left out of the listing: %s", name, exc)
        return out

    def describe(self, robot: Robot) -> dict:
        """A robot as ``GET /robots/{id}`` answers it."""
        return {
            "id": robot.name,
            **robot.to_dict(),
            "default": robot.name == self.default.name,
            "key_parameters": key_parameters(robot.params),
            "table": self.status(robot).to_dict(),
        }

    # -- states ---------------------------------------------------------------------------------------------------
    def status(self, robot: Robot) -> TableStatus:
        """The state of the robot's table (see the module docstring)."""
        if robot.params == self.default.params:
            return READY
        key = self.catalog.key(robot)
        with self._lock:
            job = self._jobs.get(key)
            if job is not None:
                return self._job_status(job)
        state, reason = self._disk_state(robot)
        if state == "missing":
            failed = self._failure(key)
            if failed is not None:
                return TableStatus("failed", reason=failed)
        return TableStatus(state, reason=reason)

    def _job_status(self, job: _Job) -> TableStatus:  # under the lock
        if job.state == "building":
            return TableStatus("building", done=job.done, total=job.total)
        position = next((i for i, j in enumerate(self._queue, 1) if j is job), None)
        return TableStatus("queued", position=position)

    def _disk_state(self, robot: Robot) -> tuple[str, str | None]:
        """ready, missing or corrupt (with why), from the file; each version of a file is read once."""
        path = self.catalog.table_path(robot)
        sig = _signature(path)
        if sig is None:
            return "missing", None
        with self._lock:
            cached = self._cache.get(str(path))
            if cached is not None and cached.signature == sig:
                return "ready", None
            checked = self._checked.get(str(path))
            if checked is not None and checked[0] == sig:
                return checked[1], checked[2]
        try:
            self.catalog.load_table(robot)
        except TableError as exc:
            result: tuple[str, str | None] = ("corrupt", self.problem(exc))
        else:
            result = ("ready", None)
        with self._lock:
            self._checked[str(path)] = (sig, *result)
        return result

    def _failure(self, key: str) -> str | None:
        with self._lock:
            if key in self._failed:
                return self._failed[key]
        try:
            data = json.loads(self._failure_path(key).read_text(encoding="utf-8"))
            return str(data["reason"])
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError):
            return "the build failed (its record is unreadable)"

    def _failure_path(self, key: str) -> Path:
        return self.catalog.tables_dir / f"{key}.failed.json"

    def _mark_failed(self, job: _Job, reason: str) -> None:
        """Record why a build failed in tables/<key>.failed.json (every worker reads it; in memory only if it
        cannot be written)."""
        record = {
            "key": job.key,
            "robot": job.robot.name,
            "reason": reason,
            "failed_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "model_version": MODEL_VERSION,
        }
        try:
            self.catalog.tables_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self._failure_path(job.key), json.dumps(record, indent=2) + "\n")
        except OSError as exc:  # the failure is still reported by this process
            log.error("cannot record the failed build of %r: %s", job.robot.name, exc)
            with self._lock:
                self._failed[job.key] = reason

    def _clear_failure(self, key: str) -> None:
        with self._lock:
            self._failed.pop(key, None)
        with contextlib.suppress(FileNotFoundError):
            self._failure_path(key).unlink()

    def problem(self, exc: BaseException) -> str:
        """An error's message for a client: without the rebuild hint of the file's own message and without paths
        (the data dir's or the package's)."""
        text = str(exc).split("; rebuild it with:")[0].split("; or: hexcot")[0].split("; rebuild: hexcot")[0]
        for root in (self.catalog.root, data_file("cot_table.npz").parent):
            for form in {str(root), str(Path(root).resolve())}:
                text = text.replace(form + os.sep, "").replace(form, "the data dir")
        text = re.sub(r"^robot '[^']*': ", "", text)
        text = re.sub(r"(COT )?table \S+\.npz", "the table", text)
        # the loader's own words (numpy's, zipfile's) mean nothing to a client: the kind of fault is enough
        text = re.sub(r"unreadable or corrupt \((\w+): .*\)$", r"unreadable or corrupt (\1)", text)
        return _PATHS.sub("<file>", text)[:500]

    # -- queries -------------------------------------------------------------------------------------------------
    def table_for(self, name: str | None) -> RobotTable:
        """The robot's loaded table, for a query: the default table without a name; 404 for an unknown robot; 409
        ``robot_not_ready`` (``reason`` the state) unless its table is ready."""
        if name is None:
            return self.default
        robot = self.robot(name)
        if robot.params == self.default.params:
            return replace(self.default, name=robot.name, electrical=robot.electrical)
        key = self.catalog.key(robot)
        with self._lock:
            job = self._jobs.get(key)
            status = self._job_status(job) if job is not None else None
        if status is not None:
            raise self.not_ready(robot, status)
        path = self.catalog.table_path(robot)
        sig = _signature(path)
        if sig is None:
            failed = self._failure(key)
            raise self.not_ready(robot, TableStatus("failed", reason=failed) if failed else TableStatus("missing"))
        found = self._cached(str(path), sig)
        if found is None:
            with self._load_lock:  # one load of a table at a time; the others wait and find it cached
                found = self._cached(str(path), sig)
                if found is None:
                    found = self._load(robot, path, sig)
        return RobotTable(robot.name, robot.params, found.table, found.ident, robot.electrical)

    def _cached(self, path: str, sig: tuple) -> _Cached | None:
        with self._lock:
            entry = self._cache.get(path)
            if entry is None or entry.signature != sig:
                return None
            self._cache.move_to_end(path)
            self.hits += 1
            return entry

    def _load(self, robot: Robot, path: Path, sig: tuple) -> _Cached:
        try:
            table = self.catalog.load_table(robot)
        except TableError as exc:
            reason = self.problem(exc)
            with self._lock:
                self._checked[str(path)] = (sig, "corrupt", reason)
            raise self.not_ready(robot, TableStatus("corrupt", reason=reason)) from None
        entry = _Cached(table, sig, table_nbytes(table), table_ident(table))
        with self._lock:
            self.loads += 1
        self._remember(str(path), entry)
        return entry

    def _remember(self, path: str, entry: _Cached) -> None:
        """Keep a loaded table, the least recently used ones out while the cache is over its budget (a table
        larger than the whole budget is used, not kept)."""
        with self._lock:
            self._cache[path] = entry
            self._cache.move_to_end(path)
            while self._cache and sum(e.nbytes for e in self._cache.values()) > self.cache_bytes:
                self._cache.popitem(last=False)
                self.evictions += 1

    def not_ready(self, robot: Robot, status: TableStatus) -> ApiError:
        """409 ``robot_not_ready`` for a robot whose table cannot be used: the state and what to do."""
        name = robot.name
        rebuild = (
            f"POST /robots again with the same name and params (or run `{self.catalog.rebuild_command(robot)}` "
            "with HEXCOT_DATA_DIR and HEXCOT_CACHE_DIR set to the service's data dir)"
        )
        if status.state == "queued" and status.position is None:
            message = f"robot {name!r}: its COT table is next, once another worker's build of this data dir ends"
        elif status.state == "queued":
            message = f"robot {name!r}: its COT table is queued for building (place {status.position} in the queue)"
        elif status.state == "building":
            message = f"robot {name!r}: its COT table is being built ({status.done} of {status.total} grid points)"
        elif status.state == "failed":
            message = f"robot {name!r}: building its COT table failed: {status.reason}; to try again, {rebuild}"
        elif status.state == "corrupt":
            message = f"robot {name!r}: its COT table is corrupt: {status.reason}; rebuild it: {rebuild}"
        else:
            message = f"robot {name!r} has no COT table yet; build it: {rebuild}"
        if status.state in ("queued", "building"):
            message += f"; GET /robots/{name} shows when it is ready"
        return ApiError(409, "robot_not_ready", message, field="robot", reason=status.state)

    # -- adding and building ---------------------------------------------------------------------------------------
    def submit(
        self,
        name: str,
        params: RobotParams,
        description: str = "",
        owner: str | None = None,
        gate: Callable[[], None] | None = None,
        electrical: ElectricalModel | None = None,
    ) -> tuple[Robot, TableStatus]:
        """Store a robot and queue its table's build unless it is ready, queued or building (a missing, failed or
        corrupt table is built again). 409 ``name_taken``, 422 ``cannot_walk``, 429 ``queue_full`` (then nothing
        is stored)."""
        with self._submit_lock:
            have = self._stored(name)
            if have is not None and (have.params != params or have.electrical != electrical):
                what = "a preset" if have.preset else "another robot"
                raise ApiError(
                    409,
                    "name_taken",
                    f"the name {name!r} is taken by {what} with other parameters (GET /robots/{name}); choose another",
                    field="name",
                )
            status = self.status(have or Robot(name, params))
            if status.state not in ("ready", "queued", "building"):
                with self._lock:
                    full = len(self._queue) >= self.max_queue
                if full:
                    raise self._queue_full()
                if gate is not None:  # a build will be queued: the client's build rate limit (nothing stored if not)
                    gate()
            robot = have or self._add(name, params, description, owner, electrical)
            if status.state in ("ready", "queued", "building"):
                return robot, status
            return robot, self._enqueue(robot)

    def _stored(self, name: str) -> Robot | None:
        try:
            return self.catalog.get(name)
        except CatalogError as exc:
            if exc.reason == "not_found":
                return None
            log.warning("robot %r: replacing its unreadable entry: %s", name, exc)
            with contextlib.suppress(FileNotFoundError):
                (self.catalog.robots_dir / f"{name}.json").unlink()
            return None

    def _add(
        self,
        name: str,
        params: RobotParams,
        description: str,
        owner: str | None = None,
        electrical: ElectricalModel | None = None,
    ) -> Robot:
        try:
            return self.catalog.add(name, params, description=description, owner=owner, electrical=electrical)
        except CatalogError as exc:
            if exc.reason == "cannot_walk":
                raise ApiError(422, "invalid_input", f"'params': {exc}", field="params", reason="cannot_walk") from None
            if exc.reason == "name_taken":
                raise ApiError(409, "name_taken", str(exc), field="name") from None
            raise

    def delete(self, name: str, who_id: str | None, admin: bool) -> Robot:
        """Delete an added robot (its owner, or an admin): 404 unknown, 403 a preset or someone else's, 409 while
        its table is queued or building. Its table goes too unless another robot shares it."""
        robot = self.robot(name)
        if robot.preset:
            raise ApiError(403, "forbidden", f"{name!r} is a preset and cannot be deleted", field="robot")
        if not admin and robot.owner != who_id:
            raise ApiError(403, "forbidden", f"robot {name!r} was added by another client; an admin may delete it")
        status = self.status(robot)
        if status.state in ("queued", "building"):
            raise ApiError(409, "robot_not_ready", f"robot {name!r} is {status.state}; delete it when it is done",
                           reason=status.state)  # fmt: skip
        with self._submit_lock:  # (a cached table is keyed by its file's signature: a deleted file is not served)
            try:
                return self.catalog.remove(name)
            except CatalogError:
                raise ApiError(404, "not_found", f"no robot {name!r}", field="robot") from None

    def _queue_full(self) -> ApiError:
        wait = self._retry_after()
        return ApiError(
            429,
            "queue_full",
            f"the build queue is full: {self.max_queue} table(s) wait for the one being built (max_build_queue "
            f"{self.max_queue}); nothing was stored: try again in about {wait} s",
            headers={"Retry-After": str(wait)},
        )

    def _retry_after(self) -> int:
        """Seconds until the running build ends (and a place in the queue frees), as far as its progress says."""
        with self._lock:
            running = next((j for j in self._jobs.values() if j.state == "building"), None)
            if running is not None and running.done > 0:
                elapsed = time.monotonic() - running.started
                return max(1, math.ceil(elapsed * (running.total - running.done) / running.done))
            return max(1, math.ceil(self.last_build_s or 10.0))

    def _enqueue(self, robot: Robot) -> TableStatus:
        key = self.catalog.key(robot)
        self._clear_failure(key)
        with self._lock:
            job = self._jobs.get(key)
            if job is None:
                job = self._jobs[key] = _Job(key, robot, total=self.catalog.grid.size)
                self._queue.append(job)
                self._start_worker()
            return self._job_status(job)

    def _start_worker(self) -> None:  # under the lock
        if self._thread is None and self._queue and not self._closing:
            self._thread = threading.Thread(target=self._work, name="hexcot-table-builder", daemon=True)
            self._thread.start()

    def resume(self) -> int:
        """Queue the builds that were cut short: added robots whose table is missing and not marked failed.
        Returns how many."""
        self._remove_stale_temporaries()
        count = 0
        for name in self.catalog.names():
            if name in ROBOT_PRESETS:  # a preset's table is built when asked for, never on its own
                continue
            try:
                robot = self.catalog.get(name)
            except CatalogError:
                continue
            if robot.params == self.default.params or self.catalog.table_path(robot).is_file():
                continue
            if self._failure(self.catalog.key(robot)) is not None:
                continue
            log.info("robot %r: its table was never finished; building it again", name)
            self._enqueue(robot)
            count += 1
        return count

    def _work(self) -> None:
        while True:
            with self._lock:
                if self._closing or not self._queue:
                    self._thread = None
                    return
                job = self._queue.popleft()  # still "queued" (no place) while another process holds the lock
            self._run(job)

    def _run(self, job: _Job) -> None:
        robot = job.robot
        try:
            with self._exclusive():
                self._remove_stale_temporaries()
                path = self.catalog.table_path(robot)
                if self._disk_state(robot)[0] == "ready":  # built meanwhile (another worker, the CLI)
                    log.info("robot %r: its table was built meanwhile", robot.name)
                else:
                    with self._lock:
                        job.state, job.started = "building", time.monotonic()
                    t0 = job.started
                    table = self.catalog.build(
                        robot, progress=lambda done, total: self._progress(job, done, total), executor=self.executor
                    )
                    sig = _signature(path)
                    if sig is not None:
                        self._remember(str(path), _Cached(table, sig, table_nbytes(table), table_ident(table)))
                    with self._lock:
                        self.builds += 1
                        self.last_build_s = time.monotonic() - t0
                    log.info("robot %r: table built in %.1f s", robot.name, self.last_build_s)
        except _Cancelled:
            log.info("robot %r: build stopped by a shutdown; it is queued again", robot.name)
            with self._lock:  # first in the queue if the registry opens again; else resumed at the next start
                job.state, job.done = "queued", 0
                self._queue.appendleft(job)
            return
        except Exception as exc:
            reason = self._failure_reason(exc)
            log.error("robot %r: the table build failed: %s", robot.name, reason, exc_info=exc)
            self._mark_failed(job, reason)
        with self._lock:
            self._jobs.pop(job.key, None)

    def _failure_reason(self, exc: Exception) -> str:
        if isinstance(exc, HexcotError):
            return self.problem(exc)
        if isinstance(exc, OSError):
            return f"the table could not be written ({exc.strerror or type(exc).__name__})"
        if isinstance(exc, MemoryError):
            return "out of memory"
        return f"{type(exc).__name__} (the details are in the service's log)"

    def _progress(self, job: _Job, done: int, total: int) -> None:
        with self._lock:
            job.done, job.total = done, total
            if self._closing:
                raise _Cancelled()

    @contextlib.contextmanager
    def _exclusive(self) -> Iterator[None]:
        """Hold tables/.build.lock: one build at a time in the data dir, across processes."""
        self.catalog.tables_dir.mkdir(parents=True, exist_ok=True)

        def waiting() -> None:
            if self._closing:
                raise _Cancelled()

        with file_lock(self.catalog.tables_dir / LOCK_FILE, poll_s=LOCK_POLL_S, waiting=waiting):
            yield

    def _remove_stale_temporaries(self) -> None:
        now = time.time()
        for folder in (self.catalog.tables_dir, self.catalog.robots_dir):
            if not folder.is_dir():
                continue
            for p in folder.iterdir():
                if _TEMPORARY.match(p.name):
                    with contextlib.suppress(OSError):
                        if now - p.stat().st_mtime > STALE_TEMPORARY_S:
                            p.unlink()
                            log.info("removed %s, left by an interrupted write", p.name)

    # -- the registry ----------------------------------------------------------------------------------------------
    def stats(self) -> dict:
        """The table cache's and the build queue's counters, for ``GET /health``."""
        with self._lock:
            return {
                "budget_bytes": self.cache_bytes,
                "size": len(self._cache),
                "bytes": sum(e.nbytes for e in self._cache.values()),
                "hits": self.hits,
                "loads": self.loads,
                "evictions": self.evictions,
                "builds": self.builds,
                "queued": len(self._queue),
                "building": sum(1 for j in self._jobs.values() if j.state == "building"),
            }

    def open(self) -> None:
        """Build again after :meth:`close` (an ASGI lifespan may start and stop more than once)."""
        with self._lock:
            self._closing = False
            self._start_worker()

    def close(self, timeout: float = 10.0) -> None:
        """Stop the build thread: a running build stops after its current chunk of grid points and goes back to
        the head of the queue, which is kept for :meth:`open` (a new process resumes the builds from disk)."""
        with self._lock:
            self._closing = True
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)


def _close_at_exit(ref: weakref.ref) -> None:
    registry = ref()
    if registry is not None:
        registry.close(timeout=10.0)
