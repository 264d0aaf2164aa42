"""Robots as data: a catalogue of named robots and their COT tables, built once per robot and then reused.

A robot is a name plus its :class:`~hexcot.costmodel.params.RobotParams`. Its table is identified by a content
key: a hash of the robot's parameters, the table grid and the model version (:func:`table_key`), so two names
for the same robot share one table, a changed parameter or a new model version gets a new one, and a table is
never rebuilt for a robot that has one. The presets (:data:`~hexcot.costmodel.params.ROBOT_PRESETS`) are always
in the catalogue; the paper's robot ships with its table (the package's ``cot_table.npz``), the others are built
on first use.

On disk, under the catalogue's root (the service's data dir; for the CLI, the robots under :func:`cli_data_dir`
and the tables under :func:`default_cache_dir`)::

    robots/<name>.json    {"name", "params", "description"} of each added robot
    tables/<key>.npz      the tables, written atomically (a temporary name, then a rename)

The shipped tables (the package's ``cot_table*.npz``, :func:`bundled_tables`) serve the robots they were built
for, whatever grid the catalogue builds new tables on (``$HEXCOT_ROBOT_GRID``, default the shipped grid).

A table that cannot be loaded (a crash cannot leave a half-written one, but a disk can corrupt one) is reported
with the command that rebuilds it; a robot that cannot walk on level ground on any surface of the grid is refused
before it is stored (:func:`check_walkable`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import zipfile
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .electrical import ElectricalModel
from .errors import CatalogError, HexcotError, ParameterError, RobotNotFound, TableError
from .params import ROBOT_PRESETS, RobotParams, Surface
from .table import MODEL_VERSION, CotTable, TableGrid, build_table, default_table_path
from .util import atomic_write_text, data_file

DEFAULT_ROBOT = "paper-30g"
"""The robot every front end plans for unless told otherwise."""
NAME_RULE = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")
NAME_TEXT = "1-64 characters, lower-case letters, digits, '-' and '_', starting with a letter or digit"
STATES = ("ready", "missing", "corrupt")
"""A robot's table: on disk and loadable, not built yet, or present but unreadable (rebuild it)."""


@dataclass(frozen=True)
class Robot:
    """A catalogue entry: ``name``, ``params``, whether it is a built-in ``preset``, and its description and
    source (where the numbers come from)."""

    name: str
    params: RobotParams
    preset: bool = False
    description: str = ""
    source: str = ""
    owner: str | None = None  # who added it (a front end's client id; None: anonymous or a preset)
    electrical: ElectricalModel | None = None  # the battery's side (not part of the table's key)

    def to_dict(self) -> dict:
        """The robot as JSON (name, preset, description, source, parameters, electrical model or null)."""
        return {
            "name": self.name,
            "preset": self.preset,
            "description": self.description,
            "source": self.source,
            "params": self.params.to_dict(),
            "electrical": None if self.electrical is None else self.electrical.to_dict(),
        }


ROBOT_FILE_KEYS = ("name", "params", "description", "electrical", "uncertainty")
"""The keys of a robot file's wrapped form. ``uncertainty`` (the fitted parameters' ``<name>_sd`` and
``correlation``, as ``hexcot calibrate`` writes them) is the planner's to read
(:meth:`hexcot.planner.uncertainty.Uncertainty.from_calibration`); here it is only checked to be an object."""
"""The keys of a robot file's wrapped form ``{"params": {...}, "electrical": {...}, ...}``."""


def parse_robot_json(data: Any) -> tuple[RobotParams, ElectricalModel | None, str | None, str]:
    """(params, electrical model, name, description) of a robot file's JSON: RobotParams fields (plus an optional
    ``electrical`` object), or ``{"params": {...}, "electrical"?, "name"?, "description"?}``. ParameterError
    naming what is wrong."""
    if not isinstance(data, dict):
        raise ParameterError("a robot file must hold a JSON object of RobotParams fields")
    data = dict(data)
    electrical = data.pop("electrical", None)
    if "params" in data and not isinstance(data.get("uncertainty", {}), dict):
        raise ParameterError(f"a robot file's 'uncertainty' must be an object: {data['uncertainty']!r}"[:200])
    if "params" in data:
        extra = sorted(set(data) - set(ROBOT_FILE_KEYS))
        if extra or not isinstance(data["params"], dict):
            raise ParameterError(f"give RobotParams fields, or an object with {list(ROBOT_FILE_KEYS)} (not {extra})")
        params = RobotParams.from_dict(data["params"])
        name, description = data.get("name"), str(data.get("description", ""))
    else:
        params, name, description = RobotParams.from_dict(data), None, ""
    model = None if electrical is None else ElectricalModel.from_dict(electrical)
    return params, model, name if isinstance(name, str) else None, description


def check_name(name) -> str:
    """``name`` if it is a valid robot name, else ParameterError naming the rule."""
    if not isinstance(name, str) or not NAME_RULE.fullmatch(name):
        raise ParameterError(f"'name' must be {NAME_TEXT}: {name!r}"[:200])
    return name


def grid_dict(grid: TableGrid) -> dict:
    """A grid's axes as the table metadata writes them."""
    return {
        "incline_rad": list(grid.inclines),
        "course_rad": list(grid.courses),
        "mu": list(grid.mus),
        "k_s_n_per_m": list(grid.kss),
    }


def grid_from_dict(data: dict) -> TableGrid:
    """The inverse of :func:`grid_dict` (missing axes take the default grid's)."""
    base = TableGrid()
    if not isinstance(data, dict):
        raise ParameterError(f"'grid' must be an object of axes: {data!r}"[:200])
    known = {"incline_rad", "course_rad", "mu", "k_s_n_per_m"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ParameterError(f"unknown grid axis/axes {unknown}; valid: {sorted(known)}")
    try:
        return TableGrid(
            inclines=tuple(data.get("incline_rad", base.inclines)),
            courses=tuple(data.get("course_rad", base.courses)),
            mus=tuple(data.get("mu", base.mus)),
            kss=tuple(data.get("k_s_n_per_m", base.kss)),
        )
    except TypeError:
        raise ParameterError(f"'grid' axes must be lists of numbers: {data!r}"[:200]) from None


def table_key(params: RobotParams, grid: TableGrid, model_version: str = MODEL_VERSION) -> str:
    """The content key of a robot's table: the first 16 hex digits of the SHA-256 of its parameters, the grid and
    the model version (canonical JSON). Equal keys mean the same numbers."""
    blob = json.dumps(
        {"robot": params.to_dict(), "grid": grid_dict(grid), "model_version": model_version},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def key_of_table(table: CotTable) -> str:
    """The content key of a loaded table, from its own metadata (robot, grid, model version)."""
    md = table.metadata
    grid = TableGrid(
        inclines=tuple(table.inclines), courses=tuple(table.courses), mus=tuple(table.mus), kss=tuple(table.kss)
    )
    return table_key(RobotParams.from_dict(md["robot"]), grid, md.get("model_version", ""))


def default_cache_dir() -> Path:
    """hexcot's cache folder, what can be rebuilt (the CLI's robot tables, the compiled kernels):
    ``$HEXCOT_CACHE_DIR``, else ``$XDG_CACHE_HOME/hexcot``, else ``~/.cache/hexcot``."""
    env = os.environ.get("HEXCOT_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "hexcot"


def default_data_dir(environ: Mapping[str, str] | None = None) -> Path:
    """hexcot's data folder, what cannot be rebuilt: ``$XDG_DATA_HOME/hexcot``, else ``~/.local/share/hexcot``
    (the service's default data dir; :func:`cli_data_dir` for the CLI's robots)."""
    environ = os.environ if environ is None else environ
    base = environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "hexcot"


def cli_data_dir() -> Path:
    """Where the CLI keeps the robots it adds (``robots/<name>.json``): ``$HEXCOT_DATA_DIR`` (the service's
    variable, so that both may share one folder), else :func:`default_data_dir`. Robots are data, not cache: a
    cache may be wiped."""
    env = os.environ.get("HEXCOT_DATA_DIR")
    return Path(env) if env else default_data_dir()


def move_old_robots(cache_root: Path, data_root: Path) -> tuple[int, list[str]]:
    """Move the robots an older hexcot kept in the cache folder (``cache_root/robots/*.json``) to the data folder
    (``data_root/robots``), once: (robots moved, names left behind because the data folder holds another robot of
    that name). A robot already there with the same entry is just removed from the cache. A service's data dir
    (one with ``terrains/``: its robots are the service's, and the CLI was once pointed at it with
    ``HEXCOT_CACHE_DIR`` to build their tables) is left alone."""
    old, new = Path(cache_root) / "robots", Path(data_root) / "robots"
    if not old.is_dir() or old.resolve() == new.resolve() or (Path(cache_root) / "terrains").is_dir():
        return 0, []
    moved, kept = 0, []
    for path in sorted(old.glob("*.json")):
        target = new / path.name
        if target.exists():
            if target.read_bytes() != path.read_bytes():
                kept.append(path.stem)
                continue
            path.unlink()
            continue
        new.mkdir(parents=True, exist_ok=True)
        atomic_write_text(target, path.read_text(encoding="utf-8"))
        path.unlink()
        moved += 1
    with contextlib.suppress(OSError):  # left when something else is in it
        old.rmdir()
    return moved, kept


def grid_from_env() -> TableGrid:
    """The grid new robots' tables are built on: ``$HEXCOT_ROBOT_GRID`` (a JSON object of axes, as
    :func:`grid_dict` writes them, e.g. ``{"incline_rad": [0, 0.1, 0.2, 0.3]}``; missing axes are the default
    grid's), else the default :class:`TableGrid` (the shipped table's)."""
    text = os.environ.get("HEXCOT_ROBOT_GRID")
    if not text:
        return TableGrid()
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ParameterError(f"HEXCOT_ROBOT_GRID must be a JSON object of table axes: {exc}") from None
    return grid_from_dict(data)


def bundled_tables() -> tuple[Path, ...]:
    """The tables that ship with hexcot: :func:`default_table_path` (``$HEXCOT_TABLE`` or the package's
    ``cot_table.npz``) and the package's other ``cot_table_<robot>.npz`` files."""
    first = default_table_path()
    folder = data_file("cot_table.npz").parent
    others = sorted(p for p in folder.glob("cot_table_*.npz") if p != first)
    return (first, *others)


def _metadata(path: Path) -> dict | None:
    """A table file's metadata without loading its arrays; None when the file is missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return json.loads(str(z["metadata"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
        return None


def _params_id(params: RobotParams) -> str:
    return json.dumps(params.to_dict(), sort_keys=True)


def check_walkable(params: RobotParams, grid: TableGrid) -> None:
    """Refuse (CatalogError, reason ``cannot_walk``) a robot that cannot walk on level ground on the grid's most
    grippy surfaces: the highest mu with each k_s of the grid (a few simulations, before any table is built).
    Its table would be all impassable."""
    from .compliant import simulate

    mu = max(grid.mus)
    for k_s in sorted(grid.kss, reverse=True):
        if math.isfinite(simulate(params, Surface(mu, k_s), incline=0.0, course=0.0).cot):
            return
    raise CatalogError(
        f"this robot cannot walk on level ground on any surface of the table's grid (simulated with mu {mu:g} "
        f"and k_s {min(grid.kss):g}..{max(grid.kss):g} N/m): its table would be all impassable",
        "cannot_walk",
    )


class RobotCatalog:
    """The robots known under ``root`` (plus the presets) and their tables, on the grid ``grid`` (default the
    standard :class:`TableGrid`). Safe to share between threads for reads; :meth:`add` and :meth:`build` write
    files atomically."""

    def __init__(
        self,
        root: str | os.PathLike[str],
        grid: TableGrid | None = None,
        *,
        bundled: tuple[Path, ...] | None = None,
        robots_root: str | os.PathLike[str] | None = None,
    ):
        self.root = Path(root)
        self.robots_root = self.root if robots_root is None else Path(robots_root)  # the CLI's: its data folder
        self.grid = grid_from_env() if grid is None else grid
        self._bundled_paths = bundled_tables() if bundled is None else tuple(Path(p) for p in bundled)
        self._bundled_index: dict[str, Path] | None = None

    # -- robots -------------------------------------------------------------------------------------------------
    @property
    def robots_dir(self) -> Path:
        """The folder of the catalogue's robot files."""
        return self.robots_root / "robots"

    @property
    def tables_dir(self) -> Path:
        """The folder of the catalogue's COT tables."""
        return self.root / "tables"

    def names(self) -> list[str]:
        """Every robot's name: the presets first, then the added robots in name order."""
        added = []
        if self.robots_dir.is_dir():
            added = sorted(p.stem for p in self.robots_dir.glob("*.json") if NAME_RULE.fullmatch(p.stem))
        return list(ROBOT_PRESETS) + [n for n in added if n not in ROBOT_PRESETS]

    def get(self, name: str) -> Robot:
        """The robot called ``name`` (RobotNotFound otherwise)."""
        if name in ROBOT_PRESETS:
            p = ROBOT_PRESETS[name]
            return Robot(p.name, p.params, True, p.description, p.source, electrical=p.electrical)
        if not isinstance(name, str) or not NAME_RULE.fullmatch(name):
            raise RobotNotFound(str(name)[:64], self.names())
        path = self.robots_dir / f"{name}.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            owner = data.get("owner")
            electrical = data.get("electrical")
            return Robot(
                name,
                RobotParams.from_dict(data["params"]),
                False,
                str(data.get("description", "")),
                owner=owner if isinstance(owner, str) else None,
                electrical=None if electrical is None else ElectricalModel.from_dict(electrical),
            )
        except FileNotFoundError:
            raise RobotNotFound(name, self.names()) from None
        except (ValueError, KeyError, TypeError) as exc:  # a damaged entry: say so, do not guess
            raise CatalogError(
                f"robot {name!r}: its entry {path} is unreadable ({type(exc).__name__}: {exc}); add it again",
                "corrupt",
            ) from None

    def add(
        self,
        name: str,
        params: RobotParams,
        *,
        description: str = "",
        check: bool = True,
        owner: str | None = None,
        electrical: ElectricalModel | None = None,
    ) -> Robot:
        """Store a robot under ``name``. The same name with the same parameters (and electrical model) returns the
        stored robot; with others (or a preset's name) it is refused (reason ``name_taken``). ``check``: refuse a
        robot that cannot walk (:func:`check_walkable`) before storing it."""
        check_name(name)
        if not isinstance(params, RobotParams):
            raise ParameterError(f"'params' must be RobotParams: {params!r}"[:200])
        if electrical is not None and not isinstance(electrical, ElectricalModel):
            raise ParameterError(f"'electrical' must be an ElectricalModel or None: {electrical!r}"[:200])
        description = str(description)[:500]
        if name in ROBOT_PRESETS or (self.robots_dir / f"{name}.json").is_file():
            have = self.get(name)
            if have.params == params and have.electrical == electrical:
                return have
            what = "a preset" if have.preset else "another robot"
            raise CatalogError(f"the name {name!r} is taken by {what} with other parameters", "name_taken")
        if check:
            check_walkable(params, self.grid)
        entry = {"name": name, "params": params.to_dict(), "description": description, "owner": owner}
        if electrical is not None:
            entry["electrical"] = electrical.to_dict()
        self.robots_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.robots_dir / f"{name}.json", json.dumps(entry, indent=2) + "\n")
        return Robot(name, params, False, description, owner=owner, electrical=electrical)

    def remove(self, name: str) -> Robot:
        """Delete an added robot's entry, and its table when no other robot uses it (a shipped table never);
        CatalogError reason ``preset`` for a preset, RobotNotFound for an unknown name."""
        if name in ROBOT_PRESETS:
            raise CatalogError(f"{name!r} is a preset and cannot be deleted", "preset")
        robot = self.get(name)
        try:
            (self.robots_dir / f"{name}.json").unlink()
        except FileNotFoundError:
            raise RobotNotFound(name, self.names()) from None
        path = self.table_path(robot)
        shared = any(self.table_path(self.get(n)) == path for n in self.names() if n != name)
        if not self.is_bundled(robot) and not shared:
            path.unlink(missing_ok=True)
        return robot

    # -- tables -------------------------------------------------------------------------------------------------
    def key(self, robot: Robot) -> str:
        """The table key of ``robot`` on this catalogue's grid (its table file's name)."""
        return table_key(robot.params, self.grid)

    def _bundled(self, robot: Robot) -> Path | None:
        """The shipped table built for this robot's parameters with this model version, if any (whatever its
        grid: a shipped table is always preferred to building one)."""
        if self._bundled_index is None:
            index: dict[str, Path] = {}
            for path in self._bundled_paths:
                md = _metadata(path)
                if md is not None and md.get("model_version") == MODEL_VERSION:
                    try:
                        index.setdefault(_params_id(RobotParams.from_dict(md["robot"])), path)
                    except (HexcotError, KeyError, TypeError):
                        continue
            self._bundled_index = index
        return self._bundled_index.get(_params_id(robot.params))

    def is_bundled(self, robot: Robot) -> bool:
        """The robot's table ships with hexcot (read-only; never rebuilt by the catalogue)."""
        return self._bundled(robot) is not None

    def table_path(self, robot: Robot) -> Path:
        """Where the robot's table is (or will be): a shipped table for this robot, else ``tables/<key>.npz``
        under the root, the key of its parameters on the catalogue's grid."""
        return self._bundled(robot) or self.tables_dir / f"{self.key(robot)}.npz"

    def rebuild_command(self, robot: Robot) -> str:
        """The command that builds ``robot``'s table."""
        return f"hexcot robot build {robot.name}"

    def state(self, robot: Robot) -> tuple[str, str | None]:
        """(state, message): ``ready``, ``missing`` (never built) or ``corrupt`` (with the loader's reason)."""
        path = self.table_path(robot)
        if not path.is_file():
            return "missing", None
        try:
            CotTable.load(path)
        except TableError as exc:
            return "corrupt", str(exc)
        return "ready", None

    def load_table(self, robot: Robot) -> CotTable:
        """The robot's table; TableError (naming the rebuild command) when it is missing or unreadable."""
        path = self.table_path(robot)
        if not path.is_file():
            raise TableError(f"robot {robot.name!r} has no COT table yet; build it with: {self.rebuild_command(robot)}")
        try:
            table = CotTable.load(path)
        except TableError as exc:
            raise TableError(f"robot {robot.name!r}: {exc}; or: {self.rebuild_command(robot)}") from None
        if table.robot != robot.params:  # a file renamed by hand, or a key collision
            raise TableError(
                f"robot {robot.name!r}: the table {path} is another robot's; rebuild: {self.rebuild_command(robot)}"
            )
        return table

    def build(
        self,
        robot: Robot,
        *,
        progress: Callable[[int, int], None] | None = None,
        executor: Executor | None = None,
        workers: int | None = None,
    ) -> CotTable:
        """Build the robot's table on the catalogue's grid and store it atomically (replacing a corrupt one).
        Refuses (CatalogError ``cannot_walk``) a table with no feasible point on level ground."""
        table = build_table(
            robot.params,
            self.grid,
            executor=executor,
            workers=workers,
            progress=progress,
            command=self.rebuild_command(robot),
        )
        level = table.arrays["feasible"][0]
        if not level.any():
            raise CatalogError(
                f"robot {robot.name!r} cannot walk on level ground on any surface of the grid: its table is all "
                "impassable and was not stored",
                "cannot_walk",
            )
        path = self.tables_dir / f"{self.key(robot)}.npz"  # never into the installed package
        table.save(path)
        return CotTable.load(path)

    def ensure_table(
        self,
        robot: Robot,
        *,
        progress: Callable[[int, int], None] | None = None,
        on_build: Callable[[Path], None] | None = None,
    ) -> tuple[CotTable, bool]:
        """The robot's table, built first when it is missing or corrupt (``on_build(path)`` is called before a
        build starts, for a front end to say so). Returns (table, built)."""
        state, _ = self.state(robot)
        if state == "ready":
            return self.load_table(robot), False
        if on_build is not None:
            on_build(self.table_path(robot))
        return self.build(robot, progress=progress), True
