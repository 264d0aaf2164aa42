"""The COT lookup table: steady-state COT, COC and speed over (slope, mu, k_s), built from the compliant model.

Every entry is exactly what :func:`costmodel.compliant.simulate` returns for that grid point (the build calls the
same kernel and the same summary). The file is one ``.npz`` written with ``allow_pickle=False``: the axes, one
array per quantity (shape slope x mu x k_s), the critical slope per surface (mu x k_s), and a JSON metadata
string with the robot, the model version, the grid, the numerical options, the build date and duration, and a
SHA-256 checksum of the arrays.

Queries interpolate linearly in slope, mu and log k_s. A query outside the mu or k_s range raises ValueError
giving the range; a slope outside the table, beyond the critical slope, or in a grid cell with an infeasible
corner is impassable (``inf``, speed 0): never an extrapolated number. Near the critical slope this is
conservative by at most one slope step (0.02 rad by default); see docs/model.md.

The critical slope of a surface is the first stall above level ground, bisected on the simulator; queries
treat everything above it as impassable (a slope counts as climbable only if every gentler one is), even where
``arrays["feasible"]``, the simulator's own flag per grid point, finds an isolated gait above it.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import time
import zipfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _interp
from .compliant import DEFAULT_OPTIONS, SimOptions, pack_params, simulate_batch
from .energy import summarise
from .errors import ParameterError, TableError
from .params import RobotParams, Surface
from .util import atomic_write, data_file, finite_or_none, jsonable

MODEL_VERSION = "ssl-3"
"""Version of the locomotion model the table's numbers come from. Bump it with any change to the physics or
the numerics of costmodel.compliant / costmodel._kernels / costmodel.energy: a table from another version is
refused on load, and tests/costmodel/test_table.py re-simulates shipped entries to catch a forgotten bump."""

REBUILD_HINT = "rebuild it with: hexcot table build --out {path}"

ARRAY_KEYS = (
    "speed_mps",
    "cot_regen",
    "cot_no_regen",
    "coc",
    "frac_sliding",
    "frac_gravity",
    "frac_elastic",
    "frac_kinetic",
    "balance_error",
    "cycles",
    "feasible",
)
AXIS_KEYS = ("slope", "mu", "k_s")
REQUIRED_KEYS = AXIS_KEYS + ARRAY_KEYS + ("critical_slope", "metadata")

DEFAULT_SLOPES = tuple(np.round(np.linspace(-0.6, 0.6, 61), 12))
DEFAULT_MUS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2)
# k_s in a 1-2-5 series (log-spaced to within a factor 1.25), so that the paper's 100 N/m is a grid point.
# 20 N/m is a very soft surface (deep grass, loose sand); 1e5 N/m stands for rock and concrete.
DEFAULT_KS = (20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e4, 1e5)
CRITICAL_BISECTIONS = 7  # 0.02 rad / 2^7 = 1.6e-4 rad


def default_table_path() -> Path:
    """The shipped table: $HEXCOT_TABLE if set, else ``cot_table.npz`` of the ``hexcot.data`` package."""
    env = os.environ.get("HEXCOT_TABLE")
    if env:
        return Path(env)
    return data_file("cot_table.npz")


@dataclass(frozen=True)
class TableGrid:
    """The axes of a table: slopes [rad] (uniform or not, increasing), mu [-], k_s [N/m], each increasing."""

    slopes: tuple[float, ...] = DEFAULT_SLOPES
    mus: tuple[float, ...] = DEFAULT_MUS
    kss: tuple[float, ...] = DEFAULT_KS

    def __post_init__(self):
        for name, axis, lo in (("slopes", self.slopes, -math.pi / 2), ("mus", self.mus, 0.0), ("kss", self.kss, 0.0)):
            a = np.asarray(axis, dtype=float)
            if a.ndim != 1 or a.size < 2:
                raise ParameterError(f"'{name}' must have at least 2 values: {list(axis)!r}")
            if not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
                raise ParameterError(f"'{name}' must be finite and strictly increasing: {list(axis)!r}")
            if a[0] <= lo or (name == "slopes" and a[-1] >= math.pi / 2):
                rule = "within (-pi/2, pi/2)" if name == "slopes" else "> 0"
                raise ParameterError(f"'{name}' must be {rule}: {list(axis)!r}")
            object.__setattr__(self, name, tuple(float(v) for v in a))

    @property
    def shape(self) -> tuple[int, int, int]:
        return len(self.slopes), len(self.mus), len(self.kss)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def points(self) -> np.ndarray:
        """All grid points as rows (slope, mu, k_s), slope-major (C order of the arrays)."""
        s, m, k = np.meshgrid(self.slopes, self.mus, self.kss, indexing="ij")
        return np.column_stack([s.ravel(), m.ravel(), k.ravel()])


# ----------------------------------------------------------------------------------------------------------------
# Building


def run_chunk(robot_dict: dict, rows: np.ndarray, options_dict: dict) -> dict:
    """Simulate grid points ``rows`` (slope, mu, k_s) and summarise each; a pure function of its arguments.

    Module-level and fed only plain data, so any executor can ship it to another process or machine
    (ProcessPoolExecutor, Dask's or Ray's executors: see docs/scaling.md).
    """
    robot = RobotParams.from_dict(robot_dict)
    options = SimOptions(**options_dict)
    params = np.array([pack_params(robot, Surface(mu=m, k_s=k), s, options.heading_hold) for s, m, k in rows])
    batch = simulate_batch(params, options=options, parallel=False)
    out = {key: np.empty(len(rows)) for key in ARRAY_KEYS}
    for r, (s, m, k) in enumerate(rows):
        res = summarise("compliant", robot, Surface(mu=m, k_s=k), s, batch.ledgers[r], batch.steps[r], batch.status[r])
        fr = res.fractions
        out["speed_mps"][r] = res.speed_mps if res.feasible else 0.0
        out["cot_regen"][r] = res.cot
        out["cot_no_regen"][r] = res.cot_no_regen
        out["coc"][r] = res.coc
        out["frac_sliding"][r] = fr["sliding"]
        out["frac_gravity"][r] = fr["gravity"]
        out["frac_elastic"][r] = fr["elastic"]
        out["frac_kinetic"][r] = fr["kinetic"]
        out["balance_error"][r] = res.balance_error
        out["cycles"][r] = res.cycles
        out["feasible"][r] = res.feasible
    return out


def _critical_slopes(robot, grid, feasible, options, executor) -> np.ndarray:
    """Per surface, the steepest uphill slope at which the robot still advances, by bisection on the simulator.

    Brackets come from the grid: the first infeasible slope at or above 0 and the feasible one below it. A
    surface feasible up to the table's top slope gets that slope (the true limit lies beyond the table).
    """
    slopes = np.asarray(grid.slopes)
    n_s, n_m, n_k = grid.shape
    lo = np.full((n_m, n_k), np.nan)
    hi = np.full((n_m, n_k), np.nan)
    crit = np.full((n_m, n_k), np.nan)
    start = int(np.searchsorted(slopes, 0.0))
    for j in range(n_m):
        for k in range(n_k):
            col = feasible[:, j, k]
            i = start
            while i < n_s and col[i]:
                i += 1
            if i == n_s:
                crit[j, k] = slopes[-1]  # climbs everything in the table
            elif i > 0 and col[i - 1]:
                lo[j, k], hi[j, k] = slopes[i - 1], slopes[i]
            else:
                crit[j, k] = slopes[max(i - 1, 0)]  # no feasible bracket: impassable there anyway
    todo = np.argwhere(np.isnan(crit))
    for _ in range(CRITICAL_BISECTIONS):
        if todo.size == 0:
            break
        mids = np.array([0.5 * (lo[j, k] + hi[j, k]) for j, k in todo])
        rows = np.array([(mids[q], grid.mus[j], grid.kss[k]) for q, (j, k) in enumerate(todo)])
        res = _run_rows(robot, rows, options, executor, progress=None)
        for q, (j, k) in enumerate(todo):
            if res["feasible"][q]:
                lo[j, k] = mids[q]
            else:
                hi[j, k] = mids[q]
    for j, k in todo:
        crit[j, k] = lo[j, k]
    return crit


def _run_rows(robot, rows, options, executor, progress, chunk=32) -> dict:
    """Simulate ``rows`` in chunks of ``chunk`` points on ``executor`` (default: a thread pool of numba's thread
    count; the kernel releases the GIL) and return the per-point arrays in the order of ``rows``.

    Chunks are scheduled dynamically and the rows shuffled (a fixed permutation) so that the slow points, near
    the critical slopes, spread over the workers; results do not depend on the schedule.
    """
    robot_dict = robot.to_dict()
    options_dict = options.to_dict()
    order = np.random.default_rng(0).permutation(len(rows))
    parts = [order[i : i + chunk] for i in range(0, len(rows), chunk)]
    own = executor is None
    if own:
        import numba

        executor = ThreadPoolExecutor(max_workers=numba.get_num_threads())
    try:
        futures = {executor.submit(run_chunk, robot_dict, rows[idx], options_dict): idx for idx in parts}
        out = {key: np.empty(len(rows)) for key in ARRAY_KEYS}
        for fut in as_completed(futures):
            idx = futures[fut]
            res = fut.result()
            for key in ARRAY_KEYS:
                out[key][idx] = res[key]
            if progress:
                progress(len(idx))
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return out


def build_table(
    robot: RobotParams | None = None,
    grid: TableGrid | None = None,
    *,
    options: SimOptions = DEFAULT_OPTIONS,
    workers: int | None = None,
    executor=None,
    progress: Callable[[int, int], None] | None = None,
    command: str | None = None,
) -> CotTable:
    """Sweep the grid with the compliant model and return the table (not yet saved).

    Parameters
    ----------
    robot : The robot; default the paper's.
    grid : The axes; default :class:`TableGrid` ().
    options : Numerical settings of each run (recorded in the metadata).
    workers : Threads running the compiled kernel (default: all cores). Ignored with ``executor``.
    executor : Any ``concurrent.futures.Executor``-like object (``submit`` returning futures that
        ``concurrent.futures.as_completed`` accepts); chunks of grid points are sent to it as calls of
        :func:`run_chunk` (plain arrays and dicts only). Default: a thread pool in this process.
    progress : Called as ``progress(done, total)`` after each chunk of grid points (a front end draws a bar with
        it; the library prints nothing).
    command : The command line to record in the metadata.
    """
    robot = RobotParams() if robot is None else robot
    grid = TableGrid() if grid is None else grid
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ParameterError(f"'workers' must be an integer >= 1: {workers!r}")
        import numba

        numba.set_num_threads(min(workers, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    rows = grid.points()
    total = int(rows.shape[0])
    done = 0

    def advance(n: int) -> None:
        nonlocal done
        done += n
        if progress is not None:
            progress(done, total)

    flat = _run_rows(robot, rows, options, executor, advance)
    arrays = {key: flat[key].reshape(grid.shape) for key in ARRAY_KEYS}
    arrays["feasible"] = arrays["feasible"].astype(bool)
    arrays["cycles"] = arrays["cycles"].astype(np.int64)
    crit = _critical_slopes(robot, grid, arrays["feasible"], options, executor)
    duration = time.perf_counter() - t0
    metadata = {
        "model": "compliant SSL (Zarrouk & Fearing), costmodel.compliant.simulate",
        "model_version": MODEL_VERSION,
        "robot": robot.to_dict(),
        "options": options.to_dict(),
        "grid": {"slope_rad": list(grid.slopes), "mu": list(grid.mus), "k_s_n_per_m": list(grid.kss)},
        "built_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "build_seconds": round(duration, 3),
        "points": grid.size,
        "command": command,
        "numpy": np.__version__,
    }
    return CotTable._from_parts(
        np.asarray(grid.slopes), np.asarray(grid.mus), np.asarray(grid.kss), arrays, crit, metadata, path=None
    )


# ----------------------------------------------------------------------------------------------------------------
# The table


def _checksum(axes: Sequence[np.ndarray], arrays: dict, crit: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in list(axes) + [arrays[k] for k in ARRAY_KEYS] + [crit]:
        b = np.ascontiguousarray(a)
        h.update(str(b.dtype.str).encode())
        h.update(str(b.shape).encode())
        h.update(b.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class CotTable:
    """A loaded (or freshly built) COT table. Build with :func:`build_table`, load with :meth:`load`."""

    slopes: np.ndarray
    mus: np.ndarray
    kss: np.ndarray
    arrays: dict
    critical: np.ndarray
    metadata: dict
    path: Path | None = None
    _logk: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def _from_parts(cls, slopes, mus, kss, arrays, crit, metadata, path):
        md = dict(metadata)
        md["checksum"] = _checksum((slopes, mus, kss), arrays, crit)
        for a in [slopes, mus, kss, crit, *arrays.values()]:
            a.setflags(write=False)
        return cls(slopes, mus, kss, arrays, crit, md, path, np.log(kss))

    # -- file I/O ------------------------------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write the table to ``path`` (.npz) atomically: a temporary file in the same folder, then a rename."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "slope": self.slopes,
            "mu": self.mus,
            "k_s": self.kss,
            "critical_slope": self.critical,
            "metadata": np.array(json.dumps(self.metadata, sort_keys=True)),
        }
        payload.update(self.arrays)

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **payload)
                fh.flush()
                os.fsync(fh.fileno())

        atomic_write(path, write)
        return path

    @classmethod
    def load(cls, path=None) -> CotTable:
        """Load and validate a table (default: the shipped one, :func:`default_table_path`).

        Raises TableError naming the file and the command to rebuild it when the file is missing, unreadable,
        lacks keys, fails its checksum, or comes from another model version.
        """
        path = Path(path) if path is not None else default_table_path()
        hint = REBUILD_HINT.format(path=path)
        if not path.is_file():
            raise TableError(f"COT table not found: {path}; {hint}")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in REQUIRED_KEYS if k not in z.files]
                if missing:
                    raise TableError(f"COT table {path} lacks {missing}; {hint}")
                data = {k: z[k] for k in REQUIRED_KEYS}
        except TableError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise TableError(
                f"COT table {path} is unreadable or corrupt ({type(exc).__name__}: {exc}); {hint}"
            ) from None
        try:
            metadata = json.loads(str(data["metadata"]))
        except (ValueError, TypeError):
            raise TableError(f"COT table {path} has unreadable metadata; {hint}") from None
        version = metadata.get("model_version")
        if version != MODEL_VERSION:
            raise TableError(
                f"COT table {path} was built with model version {version!r}, but this code is {MODEL_VERSION!r}; {hint}"
            )
        slopes, mus, kss = (np.asarray(data[k], dtype=float) for k in AXIS_KEYS)
        shape = (slopes.size, mus.size, kss.size)
        arrays = {}
        for key in ARRAY_KEYS:
            a = data[key]
            if a.shape != shape:
                raise TableError(f"COT table {path}: array {key!r} has shape {a.shape}, expected {shape}; {hint}")
            arrays[key] = a
        crit = np.asarray(data["critical_slope"], dtype=float)
        if crit.shape != shape[1:]:
            raise TableError(f"COT table {path}: 'critical_slope' has shape {crit.shape}, expected {shape[1:]}; {hint}")
        expected = metadata.get("checksum")
        table = cls._from_parts(slopes, mus, kss, arrays, crit, metadata, path)
        if table.metadata["checksum"] != expected:
            raise TableError(
                f"COT table {path} fails its checksum (stored {expected!r}); the file was altered or damaged; {hint}"
            )
        return table

    # -- queries -------------------------------------------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        return RobotParams.from_dict(self.metadata["robot"])

    def _surface_args(self, mu, k_s):
        mu = np.asarray(mu, dtype=float)
        k_s = np.asarray(k_s, dtype=float)
        for name, v, axis in (("mu", mu, self.mus), ("k_s", k_s, self.kss)):
            bad = ~((v >= axis[0]) & (v <= axis[-1]))  # NaN counts as out of range
            if np.any(bad):
                first = float(v[bad].flat[0] if v.ndim else v)
                raise ParameterError(
                    f"'{name}' must be within the table's range [{axis[0]:g}, {axis[-1]:g}]: {first!r}"
                )
        return mu, k_s

    def _query(self, key, slope, mu, k_s, fill):
        mu, k_s = self._surface_args(mu, k_s)
        slope = np.asarray(slope, dtype=float)
        s, m, k = np.broadcast_arrays(slope, mu, k_s)
        shape = s.shape
        s = np.ascontiguousarray(s, dtype=float).ravel()
        m = np.ascontiguousarray(m, dtype=float).ravel()
        lk = np.log(np.ascontiguousarray(k, dtype=float).ravel())
        out = np.empty(s.size)
        _interp.interp3(
            self.slopes, self.mus, self._logk, self.arrays[key], self.arrays["feasible"], s, m, lk, fill, out
        )
        crit = np.empty(s.size)
        _interp.interp2(self.mus, self._logk, self.critical, m, lk, crit)
        out[~(s <= crit)] = fill  # beyond the critical slope (NaN slope too)
        return out.reshape(shape) if shape else float(out[0])

    def cot(self, slope, mu, k_s, *, regen: bool = False):
        """Steady-state cost of transport [-] at slope [rad], mu [-], k_s [N/m]; inf where impassable.

        ``regen=False`` (default): negative motor work is discarded (a battery that cannot take energy back).
        ``regen=True``: braking work is credited, so COT may be negative downhill.
        """
        return self._query("cot_regen" if regen else "cot_no_regen", slope, mu, k_s, math.inf)

    def speed(self, slope, mu, k_s):
        """Steady-state forward speed [m/s]; 0 where impassable."""
        return self._query("speed_mps", slope, mu, k_s, 0.0)

    def coc(self, slope, mu, k_s):
        """Cost of climbing, eq. (22) [-]; inf where impassable or not climbing (slope <= 0)."""
        return self._query("coc", slope, mu, k_s, math.inf)

    def feasible(self, slope, mu, k_s):
        """True where the robot can hold a steady gait (the COT is finite)."""
        c = self.cot(slope, mu, k_s)
        return np.isfinite(c) if isinstance(c, np.ndarray) else math.isfinite(c)

    def critical_slope(self, mu, k_s):
        """Steepest climbable slope [rad] (bisected on the simulator per grid surface, bilinear between)."""
        mu, k_s = self._surface_args(mu, k_s)
        m, k = np.broadcast_arrays(mu, k_s)
        out = np.empty(m.size)
        _interp.interp2(
            self.mus,
            self._logk,
            self.critical,
            np.ascontiguousarray(m, dtype=float).ravel(),
            np.log(np.ascontiguousarray(k, dtype=float).ravel()),
            out,
        )
        return out.reshape(m.shape) if m.shape else float(out[0])

    def min_cot_per_metre(self, mu, k_s, *, regen: bool = False) -> float:
        """The smallest COT over all table slopes for one surface (downhill can beat flat). [-]"""
        return float(np.min(self.cot(self.slopes, mu, k_s, regen=regen)))

    def optimal_climb_slope(self, mu, k_s):
        """Slope [rad] that minimises the cost of climbing (argmin of COC over the table's slopes, refined by a
        parabola through the minimum and its neighbours); NaN when the robot cannot climb on this surface."""
        mu, k_s = self._surface_args(mu, k_s)
        m, k = np.broadcast_arrays(mu, k_s)
        res = np.empty(m.size)
        pos = self.slopes[self.slopes > 0]
        for q, (mq, kq) in enumerate(zip(m.ravel(), k.ravel(), strict=True)):
            c = np.asarray(self.coc(pos, mq, kq))
            if not np.any(np.isfinite(c)):
                res[q] = math.nan
                continue
            i = int(np.argmin(c))
            best = pos[i]
            if 0 < i < pos.size - 1 and np.all(np.isfinite(c[i - 1 : i + 2])):
                y0, y1, y2 = c[i - 1 : i + 2]
                denom = y0 - 2 * y1 + y2
                if denom > 0:
                    h = pos[i] - pos[i - 1]
                    best = pos[i] + 0.5 * h * (y0 - y2) / denom
            res[q] = best
        return res.reshape(m.shape) if m.shape else float(res[0])

    def curve(self, mu, k_s, slopes=None) -> dict:
        """COT (with and without regeneration), COC and speed against slope for one surface, with the critical
        and optimal climbing slopes. JSON-able lists (inf as None)."""
        s = np.asarray(self.slopes if slopes is None else slopes, dtype=float)

        def lst(a):
            return jsonable(np.atleast_1d(np.asarray(a, dtype=float)))

        opt = self.optimal_climb_slope(mu, k_s)
        return {
            "mu": float(mu),
            "k_s_n_per_m": float(k_s),
            "slope_rad": lst(s),
            "cot": lst(self.cot(s, mu, k_s)),
            "cot_regen": lst(self.cot(s, mu, k_s, regen=True)),
            "coc": lst(self.coc(s, mu, k_s)),
            "speed_mps": lst(self.speed(s, mu, k_s)),
            "critical_slope_rad": float(self.critical_slope(mu, k_s)),
            "optimal_climb_slope_rad": finite_or_none(opt),
        }

    def info(self) -> dict:
        md = self.metadata
        return {
            "path": str(self.path) if self.path else None,
            "model_version": md.get("model_version"),
            "robot": md.get("robot"),
            "grid": {
                "slope_rad": [float(self.slopes[0]), float(self.slopes[-1]), int(self.slopes.size)],
                "mu": [float(self.mus[0]), float(self.mus[-1]), int(self.mus.size)],
                "k_s_n_per_m": [float(self.kss[0]), float(self.kss[-1]), int(self.kss.size)],
            },
            "built_utc": md.get("built_utc"),
            "build_seconds": md.get("build_seconds"),
            "checksum": md.get("checksum"),
        }
