"""The COT lookup table: steady-state COT, COC, speed, crab and the motor quantities (each leg's positive work,
torque-squared integrals: :meth:`CotTable.motor_cot`, :meth:`CotTable.torque_sq`) over (incline, course, mu, k_s),
built from the compliant model.

Slopes are surfaces: a grid point is the robot on a plane of inclination ``incline`` walking a ``course`` from
the uphill fall line (0 up, pi/2 across, pi down; -c is the mirror of c and is read as c), on a surface (mu, k_s).
Every entry is exactly what :func:`hexcot.costmodel.simulate` returns for that point (the build calls the same
kernel and the same summary), including why an infeasible point is infeasible (``reason``: stalls, slides, tips).
The file is one ``.npz`` written with ``allow_pickle=False``: the axes, one array per quantity (shape incline x
course x mu x k_s), per (course, mu, k_s) the critical incline and the values there, the bisection's feasible points
below it (the column's last-interval nodes), and a JSON metadata string
(robot, model version, grid, numerical options, build date and duration, SHA-256 checksum of the arrays).

The critical incline of a course and surface is the first infeasible incline above level ground, bisected on the
simulator (every gentler incline on that course is feasible by construction; an isolated gait above it does not
count). Queries interpolate multilinearly in incline, course, mu and log k_s, a quantity per metre walked (COT,
torque squared) as its rate per second over the speed (:attr:`CotTable.interpolation`). Each of a query's corner
columns (course, mu, k_s) is read up to its own critical incline, its last interval running through the bisection's
feasible points to the bisected limit with the values simulated there, so nothing feasible is lost to a coarse cell;
a query steeper than the critical incline interpolated at its (course, mu, k_s) is impassable (``inf``, speed 0),
and so is one whose every corner is past its limit: never an extrapolated number. Corners past their limit drop out
and the others' weights are renormalised. A query outside the mu or k_s range raises ParameterError giving the
range. The 1-D calls ``cot(slope, mu, k_s)`` read the fall line: course 0 for slope >= 0, pi (downhill) below.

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
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from . import _interp
from .electrical import MOTOR_GROUPINGS as _MOTOR_GROUPINGS
from .errors import ParameterError, TableError
from .params import REASONS, RobotParams, Surface
from .util import atomic_write, data_file, finite_or_none, jsonable, readonly

if TYPE_CHECKING:
    from .compliant import SimOptions

Value = float | np.ndarray
"""What a table query returns: a float for scalar arguments, else an array of their broadcast shape."""

MODEL_VERSION = "ssl-7"
"""Version of the locomotion model and table format the numbers come from. Bump it with any change to the
physics or the numerics of costmodel.compliant / costmodel._kernels / costmodel.energy, or to the file's layout:
a table from another version is refused on load, and tests/costmodel/test_table.py re-simulates shipped entries
to catch a forgotten bump."""

REBUILD_HINT = "rebuild it with: hexcot table build --out {path}"

ARRAY_KEYS = (
    "speed_mps",
    "cot_regen",
    "cot_no_regen",
    "coc",
    "crab_rad",
    "cot_no_regen_leg",
    "tau2_leg",
    "tau2_shared",
    "frac_sliding",
    "frac_gravity",
    "frac_elastic",
    "frac_kinetic",
    "sliding_lateral_frac",
    "balance_error",
    "cycles",
    "feasible",
    "reason",
)
CRITICAL_KEYS = (
    "speed_mps",
    "cot_regen",
    "cot_no_regen",
    "coc",
    "crab_rad",
    "cot_no_regen_leg",
    "tau2_leg",
    "tau2_shared",
)
"""The quantities also stored at each column's critical incline (``critical_<key>``), read by the queries."""
MOTOR_GROUPINGS = _MOTOR_GROUPINGS
"""Which legs share a motor (:meth:`CotTable.motor_cot`, :meth:`CotTable.torque_sq`): one motor per leg, one per
tripod, or one for the whole robot. "tripod" and "robot" read the same arrays: the swing legs are massless and carry
no torque, so a motor driving both tripods sees only the stance tripod's summed torque (docs/model.md, "Motor
quantities in the table")."""
_MOTOR_COT_KEYS = {"leg": "cot_no_regen_leg", "tripod": "cot_no_regen", "robot": "cot_no_regen"}
_TORQUE_SQ_KEYS = {"leg": "tau2_leg", "tripod": "tau2_shared", "robot": "tau2_shared"}
_RECTIFIED = {"cot_no_regen": "cot_width", "cot_no_regen_leg": "cot_width_leg"}
"""The COTs without regeneration the normalised reading builds from the COT with it and a rectifier width."""
REASON_CODES: dict[str | None, int] = {None: 0, **{name: i + 1 for i, name in enumerate(REASONS)}}
"""``arrays["reason"]``: 0 feasible, 1 stalls, 2 slides, 3 tips (:data:`hexcot.costmodel.params.REASONS`)."""
AXIS_KEYS = ("incline", "course", "mu", "k_s")
NODE_KEYS = ("incline", *CRITICAL_KEYS)
"""The last-interval nodes of each column (:attr:`CotTable.nodes`), stored as ``nodes_<key>``."""
REQUIRED_KEYS = (
    AXIS_KEYS
    + ARRAY_KEYS
    + ("critical_incline", "metadata")
    + tuple(f"critical_{k}" for k in CRITICAL_KEYS)
    + tuple(f"nodes_{k}" for k in NODE_KEYS)
)

# Inclines 0.04 rad apart up to 0.28, 0.02 from 0.30 to 0.60, where the critical inclines of most surfaces lie
# (their last interval read through the bisection's nodes; gentle planes are smooth): 24 values.
DEFAULT_INCLINES = tuple(float(np.round(0.04 * n, 12)) for n in range(8)) + tuple(
    float(np.round(0.3 + 0.02 * n, 12)) for n in range(16)
)
# Courses pi/8 apart, and pi/16 from pi/2 to 13 pi/16, where the COT without regeneration bends to zero just
# downhill of a level traverse: 12 values.
DEFAULT_COURSES = tuple(float(np.round(n * math.pi / 16, 15)) for n in (0, 2, 4, 6, 8, 9, 10, 11, 12, 13, 14)) + (
    math.pi,
)
DEFAULT_MUS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2)
# k_s in a 1-2-5 series (log-spaced to within a factor 1.25), so that the paper's 100 N/m is a grid point, with 30
# N/m added where the COT is most convex in log k_s (soft ground) and 1e4 dropped (the stiff limit: 5e3 and 1e5 read
# it to within 0.1 %). 20 N/m is a very soft surface (deep grass, loose sand); 1e5 N/m stands for rock and concrete.
DEFAULT_KS = (20.0, 30.0, 50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e5)
CRITICAL_RESOLUTION = 0.02 / 2**5
"""A column's critical incline is bisected until its bracket is this narrow [rad] (6.25e-4: five bisections of a
0.02 rad grid interval, six of a 0.04 one)."""
CRITICAL_BISECTIONS = 7
"""At most this many bisections per column (a bracket up to 0.08 rad wide), and so the number of last-interval
nodes a column stores (:attr:`CotTable.nodes`)."""
INTERPOLATIONS = ("power", "linear", "normalised")
"""How a query reads the table (:attr:`CotTable.interpolation`; docs/model.md, "How the table is read")."""
_PER_METRE = ("cot_regen", "cot_no_regen", "cot_no_regen_leg", "tau2_leg", "tau2_shared")
"""The quantities per metre walked, which the "power" reading interpolates per second (times the speed)."""


def default_table_path() -> Path:
    """The shipped table: $HEXCOT_TABLE if set, else ``cot_table.npz`` of the ``hexcot.data`` package."""
    env = os.environ.get("HEXCOT_TABLE")
    if env:
        return Path(env)
    return data_file("cot_table.npz")


def fold_course(course: ArrayLike) -> np.ndarray:
    """A course as the table reads it: its mirror image folded onto [0, pi] (|c| after wrapping to [-pi, pi])."""
    c = np.asarray(course, dtype=float)
    a = np.abs(c)
    wrap = a > math.pi  # most queries are on [-pi, pi] already: wrap only when some are not
    if np.any(wrap):
        a = np.where(wrap, np.abs(np.mod(c + math.pi, 2.0 * math.pi) - math.pi), a)
    return a


@dataclass(frozen=True)
class TableGrid:
    """The axes of a table: inclines [rad] from 0, courses [rad] from 0 to pi, mu [-], k_s [N/m], each increasing.

    ``slopes`` (1-D fall-line slopes, e.g. ``(-0.2, 0, 0.2)``) may be given instead of ``inclines`` and
    ``courses``: the inclines are their absolute values and the courses 0 and pi (up and down the fall line).
    """

    inclines: tuple[float, ...] = DEFAULT_INCLINES
    courses: tuple[float, ...] = DEFAULT_COURSES
    mus: tuple[float, ...] = DEFAULT_MUS
    kss: tuple[float, ...] = DEFAULT_KS
    slopes: tuple[float, ...] | None = None

    def __post_init__(self):
        if self.slopes is not None:
            s = np.asarray(self.slopes, dtype=float)
            if s.ndim != 1 or s.size < 1 or not np.all(np.isfinite(s)) or np.any(np.abs(s) >= math.pi / 2):
                raise ParameterError(f"'slopes' must be finite slopes within (-pi/2, pi/2): {list(self.slopes)!r}")
            object.__setattr__(self, "inclines", tuple(sorted({0.0, *np.abs(s).tolist()})))
            object.__setattr__(self, "courses", (0.0, math.pi))
            object.__setattr__(self, "slopes", None)
        for name, axis, lo in (
            ("inclines", self.inclines, None),
            ("courses", self.courses, None),
            ("mus", self.mus, 0.0),
            ("kss", self.kss, 0.0),
        ):
            a = np.asarray(axis, dtype=float)
            if a.ndim != 1 or a.size < 2:
                raise ParameterError(f"'{name}' must have at least 2 values: {list(axis)!r}")
            if not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
                raise ParameterError(f"'{name}' must be finite and strictly increasing: {list(axis)!r}")
            if lo is not None and a[0] <= lo:
                raise ParameterError(f"'{name}' must be > 0: {list(axis)!r}")
            object.__setattr__(self, name, tuple(float(v) for v in a))
        if self.inclines[0] != 0.0 or self.inclines[-1] >= math.pi / 2:
            raise ParameterError(
                f"'inclines' must start at 0 (level ground) and stay below pi/2: {list(self.inclines)!r}"
            )
        if self.courses[0] != 0.0 or self.courses[-1] != math.pi:
            raise ParameterError(
                f"'courses' must run from 0 (straight up) to pi (straight down): {list(self.courses)!r}"
            )

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """The number of inclines, courses, mu and k_s values."""
        return len(self.inclines), len(self.courses), len(self.mus), len(self.kss)

    @property
    def size(self) -> int:
        """The number of grid points."""
        return int(np.prod(self.shape))

    def points(self) -> np.ndarray:
        """All grid points as rows (incline, course, mu, k_s), incline-major (C order of the arrays)."""
        grids = np.meshgrid(self.inclines, self.courses, self.mus, self.kss, indexing="ij")
        return np.column_stack([g.ravel() for g in grids])


# ----------------------------------------------------------------------------------------------------------------
# Building


def run_chunk(robot_dict: dict, rows: np.ndarray, options_dict: dict) -> dict:
    """Simulate grid points ``rows`` (incline, course, mu, k_s) and summarise each; a pure function of its
    arguments.

    Module-level and fed only plain data, so any executor can ship it to another process or machine
    (ProcessPoolExecutor, Dask's or Ray's executors: see docs/scaling.md).
    """
    from .compliant import Plane, SimOptions, pack_params, simulate_batch, summarise_run  # the simulator: numba

    robot = RobotParams.from_dict(robot_dict)
    options = SimOptions(**options_dict)
    planes = [Plane(inc, c) for inc, c, _, _ in rows]
    surfaces = [Surface(mu=m, k_s=k) for _, _, m, k in rows]
    params = np.array([pack_params(robot, s, p, options.heading_hold) for s, p in zip(surfaces, planes, strict=True)])
    batch = simulate_batch(params, options=options, parallel=False)
    out = {key: np.empty(len(rows)) for key in ARRAY_KEYS}
    for r in range(len(rows)):
        res = summarise_run(
            robot, surfaces[r], planes[r], params[r], batch.ledgers[r], batch.steps[r], batch.status[r], options
        )
        fr = res.fractions
        out["speed_mps"][r] = res.speed_mps if res.feasible else 0.0
        out["cot_regen"][r] = res.cot
        out["cot_no_regen"][r] = res.cot_no_regen
        out["coc"][r] = res.coc
        out["crab_rad"][r] = res.crab if res.feasible else math.nan
        out["cot_no_regen_leg"][r] = res.cot_no_regen_leg
        out["tau2_leg"][r] = res.tau2_leg_per_m
        out["tau2_shared"][r] = res.tau2_shared_per_m
        out["frac_sliding"][r] = fr["sliding"]
        out["frac_gravity"][r] = fr["gravity"]
        out["frac_elastic"][r] = fr["elastic"]
        out["frac_kinetic"][r] = fr["kinetic"]
        out["sliding_lateral_frac"][r] = res.sliding_lateral_j / res.sliding_j if res.sliding_j > 0 else math.nan
        out["balance_error"][r] = res.balance_error
        out["cycles"][r] = res.cycles
        out["feasible"][r] = res.feasible
        out["reason"][r] = REASON_CODES[res.reason]
    return out


def _critical_inclines(robot, grid, arrays, options, executor) -> tuple[np.ndarray, dict, dict]:
    """Per course and surface, the steepest incline at which the robot still walks that course, bisected on the
    simulator, the values simulated there and the feasible bisection points below it (:func:`bisect_critical` on
    the grid's columns)."""
    cols = grid.shape[1:]
    columns = np.array([(grid.courses[j], grid.mus[k], grid.kss[m]) for j, k, m in np.ndindex(*cols)])
    n_i = len(grid.inclines)
    flat = {key: arrays[key].reshape(n_i, -1) for key in ("feasible", *CRITICAL_KEYS)}
    crit, values, nodes = bisect_critical(robot, np.asarray(grid.inclines), columns, flat, options, executor)
    return (
        crit.reshape(cols),
        {key: v.reshape(cols) for key, v in values.items()},
        {key: v.reshape((v.shape[0], *cols)) for key, v in nodes.items()},
    )


def bisect_critical(robot, inclines, columns, arrays, options, executor) -> tuple[np.ndarray, dict, dict]:
    """The critical incline of each column (course, mu, k_s) (rows of ``columns``), bisected on the simulator, the
    values simulated there, and the column's last-interval nodes.

    ``arrays`` holds the simulated ``feasible`` and :data:`CRITICAL_KEYS` at every incline of ``inclines`` (shape
    inclines x columns). Brackets come from them: the first infeasible incline above level ground and the feasible
    one below it, bisected until the bracket is no wider than :data:`CRITICAL_RESOLUTION` (at most
    :data:`CRITICAL_BISECTIONS` times). A column feasible up to the top incline gets that
    incline (the true limit lies beyond); one infeasible already on level ground gets -1 (impassable at any
    incline). The table's build and :func:`hexcot.costmodel.check.check_table` share this rule.

    The last-interval nodes (``nodes``: ``"incline"`` and each of :data:`CRITICAL_KEYS`, shape
    :data:`CRITICAL_BISECTIONS` x columns) are the bisection's feasible midpoints, free by-products of it, in
    increasing incline: the last is the critical incline and its values, the others lie between the grid incline
    below it and it (where fewer midpoints were feasible, the first entries repeat that grid incline and its
    values). The queries read a column's last interval through them (:func:`hexcot.costmodel._interp._column`).
    """
    feasible = arrays["feasible"]
    n_i = inclines.size
    n_c = columns.shape[0]
    lo = np.full(n_c, np.nan)
    hi = np.full(n_c, np.nan)
    crit = np.full(n_c, np.nan)
    values = {key: np.full(n_c, np.nan) for key in CRITICAL_KEYS}
    for c in range(n_c):
        col = feasible[:, c]
        i = 0
        while i < n_i and col[i]:
            i += 1
        if i == n_i or i == 0:
            crit[c] = inclines[-1] if i == n_i else -1.0
            for key in CRITICAL_KEYS:
                values[key][c] = arrays[key][n_i - 1, c] if i == n_i else math.nan
        else:
            lo[c], hi[c] = inclines[i - 1], inclines[i]
            for key in CRITICAL_KEYS:
                values[key][c] = arrays[key][i - 1, c]
    todo = [int(t) for t in np.flatnonzero(np.isnan(crit))]
    found: list[list[tuple[float, dict]]] = [[] for _ in range(n_c)]  # the feasible midpoints of each column
    lo0 = lo.copy()
    values0 = {key: v.copy() for key, v in values.items()}
    for _ in range(CRITICAL_BISECTIONS):
        todo = [t for t in todo if hi[t] - lo[t] > CRITICAL_RESOLUTION * (1.0 + 1e-9)]
        if not todo:
            break
        mids = np.array([0.5 * (lo[t] + hi[t]) for t in todo])
        rows = np.array([(mids[q], *columns[t]) for q, t in enumerate(todo)])
        res = _run_rows(robot, rows, options, executor, progress=None)
        for q, t in enumerate(todo):
            if res["feasible"][q]:
                lo[t] = mids[q]
                for key in CRITICAL_KEYS:
                    values[key][t] = res[key][q]
                found[t].append((float(mids[q]), {key: float(res[key][q]) for key in CRITICAL_KEYS}))
            else:
                hi[t] = mids[q]
    nodes = {key: np.empty((CRITICAL_BISECTIONS, n_c)) for key in ("incline", *CRITICAL_KEYS)}
    for c in range(n_c):
        if np.isnan(crit[c]):
            crit[c] = lo[c]
        # the bisection's lo only rises, so the feasible midpoints come in order; pad in front with the grid
        # incline below them (a bracketed column) or the critical incline itself (one that was not bisected)
        pad = CRITICAL_BISECTIONS - len(found[c])
        base = (lo0[c], values0) if np.isfinite(lo0[c]) else (crit[c], values)
        nodes["incline"][:, c] = [base[0]] * pad + [x for x, _ in found[c]]
        for key in CRITICAL_KEYS:
            nodes[key][:, c] = [base[1][key][c]] * pad + [v[key] for _, v in found[c]]
    return crit, values, nodes


def _run_rows(robot, rows, options, executor, progress, chunk=32) -> dict:
    """Simulate ``rows`` in chunks of ``chunk`` points on ``executor`` (default: a thread pool of numba's thread
    count; the kernel releases the GIL) and return the per-point arrays in the order of ``rows``.

    Chunks are scheduled dynamically and the rows shuffled (a fixed permutation) so that the slow points, near
    the critical inclines, spread over the workers; results do not depend on the schedule.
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
    options: SimOptions | None = None,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    command: str | None = None,
) -> CotTable:
    """Sweep the grid with the compliant model and return the table (not yet saved).

    Parameters
    ----------
    robot : The robot; default the paper's.
    grid : The axes; default :class:`TableGrid` ().
    options : Numerical settings of each run (recorded in the metadata); default the simulator's
        ``DEFAULT_OPTIONS``.
    workers : Threads running the compiled kernel (default: all cores). Ignored with ``executor``.
    executor : Any ``concurrent.futures.Executor``-like object (``submit`` returning futures that
        ``concurrent.futures.as_completed`` accepts); chunks of grid points are sent to it as calls of
        :func:`run_chunk` (plain arrays and dicts only). Default: a thread pool in this process.
    progress : Called as ``progress(done, total)`` after each chunk of grid points (a front end draws a bar with
        it; the library prints nothing).
    command : The command line to record in the metadata.
    """
    from .compliant import DEFAULT_OPTIONS  # the simulator and its numba kernels, only when a table is built

    options = DEFAULT_OPTIONS if options is None else options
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
    arrays["reason"] = arrays["reason"].astype(np.int8)
    crit, crit_values, nodes = _critical_inclines(robot, grid, arrays, options, executor)
    duration = time.perf_counter() - t0
    metadata = {
        "model": "compliant SSL (Zarrouk & Fearing) on a plane, hexcot.costmodel.simulate",
        "model_version": MODEL_VERSION,
        "robot": robot.to_dict(),
        "options": options.to_dict(),
        "grid": {
            "incline_rad": list(grid.inclines),
            "course_rad": list(grid.courses),
            "mu": list(grid.mus),
            "k_s_n_per_m": list(grid.kss),
        },
        "reasons": {str(v): k for k, v in REASON_CODES.items()},
        "built_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "build_seconds": round(duration, 3),
        "points": grid.size,
        "command": command,
        "numpy": np.__version__,
    }
    axes = tuple(np.asarray(a) for a in (grid.inclines, grid.courses, grid.mus, grid.kss))
    return CotTable._from_parts(axes, arrays, crit, crit_values, metadata, path=None, nodes=nodes)


# ----------------------------------------------------------------------------------------------------------------
# The table


def _checksum(axes: Sequence[np.ndarray], arrays: dict, crit: np.ndarray, crit_values: dict, nodes: dict) -> str:
    h = hashlib.sha256()
    for a in [
        *axes,
        *(arrays[k] for k in ARRAY_KEYS),
        crit,
        *(crit_values[k] for k in CRITICAL_KEYS),
        *(nodes[k] for k in NODE_KEYS),
    ]:
        b = np.ascontiguousarray(a)
        h.update(str(b.dtype.str).encode())
        h.update(str(b.shape).encode())
        h.update(b.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class CotTable:
    """A loaded (or freshly built) COT table. Build with :func:`build_table`, load with :meth:`load`."""

    inclines: np.ndarray
    courses: np.ndarray
    mus: np.ndarray
    kss: np.ndarray
    arrays: dict
    critical: np.ndarray  # (course, mu, k_s): the critical incline, -1 where even level ground is impassable
    critical_values: dict  # CRITICAL_KEYS -> (course, mu, k_s): the values at the critical incline
    metadata: dict
    path: Path | None = None
    _logk: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    interpolation: str = "power"
    """How queries interpolate (:data:`INTERPOLATIONS`; docs/model.md, "How the table is read"), every reading
    multilinear in (incline, course, mu, log k_s) with the same corner-column rule. "power" (the default, model
    ssl-6): a quantity per metre walked is read as a rate per second over the speed, both interpolated (a COT
    as the power it takes, m g v COT, over the speed), so a corner column near its limit, slow and costly per
    metre, weighs in by the time it spends rather than by its distance; the COT is read as the stored COT less
    its exact gravity term, clipped at zero by a smooth rectifier where regeneration is discarded; speed and
    crab linearly. "linear": every stored quantity linearly (models up to ssl-5). "normalised": as "power", but
    every corner column read at the query's fraction of its interpolated critical incline, so that every corner's
    limit lands on the query's (the most accurate near the limits, where routes priced by "power" can still be
    optimistic, but several times slower to sample for many surfaces, and not in the planner's ahead-of-time
    module).
    ``hexcot table check --interpolation`` measures each; :meth:`with_interpolation` gives a copy with another."""
    _derived: dict = field(default_factory=dict, repr=False, compare=False)  # _derived_arrays, made on first use
    nodes: dict = field(default_factory=dict, repr=False)
    """The last-interval nodes of every column (:func:`bisect_critical`): ``"incline"`` and each of
    :data:`CRITICAL_KEYS`, shape (:data:`CRITICAL_BISECTIONS`, course, mu, k_s), the last entry the critical
    incline and its values (``critical``, ``critical_values``)."""

    def with_interpolation(self, interpolation: str) -> CotTable:
        """The same table, its queries interpolating the other way (:attr:`interpolation`); the data are shared."""
        if interpolation not in INTERPOLATIONS:
            raise ParameterError(f"'interpolation' must be one of {list(INTERPOLATIONS)}: {interpolation!r}")
        return replace(self, interpolation=interpolation)

    def _kernel(self, name: str, n: int | None):
        """The interpolation kernel ``name`` (interp4 or interp4_planes) of :attr:`interpolation`, for ``n``
        queries (None: compiled). The normalised kernels are not in the planner's ahead-of-time module: JIT."""
        if self.interpolation == "normalised":
            return getattr(_interp.kernels(n is None or n > _interp.SMALL), name + "_normalised")
        return getattr(_interp.compiled() if n is None else _interp.for_size(n), name)

    def _values(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(grid values, values at the last-interval nodes, :attr:`nodes`) of a stored quantity or a derived one
        (``cot_rest``, ``cot_width``, ``cot_width_leg`` and their rates ``rate:<name>``, the rates
        ``rate:tau2_*``: :func:`_derived_arrays`)."""
        if name in self.arrays:
            return self.arrays[name], self.nodes[name]
        if not self._derived:
            self._derived.update(_derived_arrays(self))
        return self._derived[name]

    def _combine(self, key: str, fill: float, run, inc: np.ndarray, crs: np.ndarray, speed=None) -> np.ndarray:
        """Quantity ``key`` (``fill`` where impassable) from the interpolations ``run(name, fill)`` at the planes
        (``inc``, ``crs``): as stored, or the COT from its interpolated rest and rectifier width
        (:func:`_derived_arrays`; impassable exactly where the stored COT's interpolation is, both inf there). The
        COT of a motor per leg without regeneration (``cot_no_regen_leg``) is read as the COT without it, with its
        own width. The "power" and "normalised" readings interpolate each of these per second (``rate:<name>``) and
        divide by the interpolated speed (impassable, inf, where that is not positive; ``speed``: that speed if the
        caller has it already)."""
        if self.interpolation == "linear" or key not in _PER_METRE:
            return run(key, fill)
        speed = run("speed_mps", 0.0) if speed is None else speed
        cot = key in ("cot_regen", *_RECTIFIED)
        out = run("rate:" + ("cot_rest" if cot else key), math.inf)  # a fresh array: the kernel writes into it
        width = run("rate:" + _RECTIFIED[key], math.inf) if key in _RECTIFIED else out
        with np.errstate(invalid="ignore"):
            rise = np.ascontiguousarray(rise_per_metre(inc, crs), dtype=float) if cot else inc
        n = inc.size
        kernel = (_interp.for_size(out.size) if out.ndim == 1 else _interp.compiled()).per_metre
        ro = readonly
        kernel(out.reshape(-1, n), ro(speed.reshape(-1, n)), ro(rise), ro(width.reshape(-1, n)), cot, key in _RECTIFIED)
        return out

    @classmethod
    def _from_parts(cls, axes, arrays, crit, crit_values, metadata, path, nodes=None) -> CotTable:
        """The table of these parts, its checksum computed. ``nodes``: the last-interval nodes (:attr:`nodes`);
        None: none but the critical incline (every entry the critical incline and its values)."""
        if nodes is None:
            shape = (CRITICAL_BISECTIONS, *crit.shape)
            nodes = {"incline": np.broadcast_to(crit, shape).copy()}
            nodes.update({k: np.broadcast_to(crit_values[k], shape).copy() for k in CRITICAL_KEYS})
        md = dict(metadata)
        md["checksum"] = _checksum(axes, arrays, crit, crit_values, nodes)
        for a in [*axes, crit, *arrays.values(), *crit_values.values(), *nodes.values()]:
            a.setflags(write=False)
        inclines, courses, mus, kss = axes
        return cls(inclines, courses, mus, kss, arrays, crit, crit_values, md, path, np.log(kss), nodes=nodes)

    # -- file I/O ------------------------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the table to ``path`` (.npz) atomically: a temporary file in the same folder, then a rename."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload: dict[str, Any] = {
            "incline": self.inclines,
            "course": self.courses,
            "mu": self.mus,
            "k_s": self.kss,
            "critical_incline": self.critical,
            "metadata": np.array(json.dumps(self.metadata, sort_keys=True)),
        }
        payload.update(self.arrays)
        payload.update({f"critical_{k}": v for k, v in self.critical_values.items()})
        payload.update({f"nodes_{k}": v for k, v in self.nodes.items()})

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **payload)
                fh.flush()
                os.fsync(fh.fileno())

        atomic_write(path, write)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None = None) -> CotTable:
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
                if "metadata" in z.files:
                    try:
                        version = json.loads(str(z["metadata"])).get("model_version")
                    except (ValueError, TypeError, AttributeError):
                        raise TableError(f"COT table {path} has unreadable metadata; {hint}") from None
                    if version != MODEL_VERSION:
                        raise TableError(
                            f"COT table {path} was built with model version {version!r}, but this code is "
                            f"{MODEL_VERSION!r}; {hint}"
                        )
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
        metadata = json.loads(str(data["metadata"]))
        axes = tuple(np.asarray(data[k], dtype=float) for k in AXIS_KEYS)
        shape = tuple(a.size for a in axes)
        arrays = {}
        for key in ARRAY_KEYS:
            a = data[key]
            if a.shape != shape:
                raise TableError(f"COT table {path}: array {key!r} has shape {a.shape}, expected {shape}; {hint}")
            arrays[key] = a
        crit = np.asarray(data["critical_incline"], dtype=float)
        crit_values = {k: np.asarray(data[f"critical_{k}"], dtype=float) for k in CRITICAL_KEYS}
        for name, a in [("critical_incline", crit), *((f"critical_{k}", v) for k, v in crit_values.items())]:
            if a.shape != shape[1:]:
                raise TableError(f"COT table {path}: {name!r} has shape {a.shape}, expected {shape[1:]}; {hint}")
        nodes = {k: np.asarray(data[f"nodes_{k}"], dtype=float) for k in NODE_KEYS}
        for k, a in nodes.items():
            if a.shape != (CRITICAL_BISECTIONS, *shape[1:]):
                raise TableError(
                    f"COT table {path}: 'nodes_{k}' has shape {a.shape}, expected "
                    f"{(CRITICAL_BISECTIONS, *shape[1:])}; {hint}"
                )
        expected = metadata.get("checksum")
        table = cls._from_parts(axes, arrays, crit, crit_values, metadata, path, nodes)
        if table.metadata["checksum"] != expected:
            raise TableError(
                f"COT table {path} fails its checksum (stored {expected!r}); the file was altered or damaged; {hint}"
            )
        return table

    # -- queries -------------------------------------------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        """The robot the table was built for (its metadata)."""
        return RobotParams.from_dict(self.metadata["robot"])

    @property
    def slopes(self) -> np.ndarray:
        """The fall-line slopes the table covers [rad]: -top incline .. +top incline (downhill, level, uphill)."""
        return np.concatenate([-self.inclines[:0:-1], self.inclines])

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

    @staticmethod
    def _plane_args(args) -> tuple:
        """(incline, course, mu, k_s) from a call's positional arguments: (incline, course, mu, k_s), or the
        1-D (slope, mu, k_s) read on the fall line (course 0 uphill, pi downhill)."""
        if len(args) == 4:
            return tuple(args)
        if len(args) == 3:
            slope, mu, k_s = args
            slope = np.asarray(slope, dtype=float)
            course = np.where(slope >= 0, 0.0, math.pi)
            return np.abs(slope), (course if course.ndim else float(course)), mu, k_s
        raise TypeError(f"give (incline, course, mu, k_s) or the fall line's (slope, mu, k_s): {len(args)} values")

    def _query(self, key, args, fill):
        incline, course, mu, k_s = self._plane_args(args)
        mu, k_s = self._surface_args(mu, k_s)
        a, c, m, k = np.broadcast_arrays(np.asarray(incline, dtype=float), fold_course(course), mu, k_s)
        shape = a.shape
        flat = [np.ascontiguousarray(v, dtype=float).ravel() for v in (a, c, m)]
        lk = np.log(np.ascontiguousarray(k, dtype=float).ravel())
        kernel = self._kernel("interp4", flat[0].size)
        ro = readonly

        def run(name, fill):
            values, crit_values = self._values(name)
            out = np.empty(flat[0].size)
            kernel(
                ro(self.inclines), ro(self.courses), ro(self.mus), ro(self._logk), ro(values),
                ro(self.nodes["incline"]), ro(crit_values), ro(flat[0]), ro(flat[1]), ro(flat[2]), ro(lk), fill, out,
            )  # fmt: skip
            return out

        out = self._combine(key, fill, run, flat[0], flat[1])
        return out.reshape(shape) if shape else float(out[0])

    PLANE_QUANTITIES = {
        "cot": ("cot_no_regen", math.inf),
        "cot_regen": ("cot_regen", math.inf),
        "speed": ("speed_mps", 0.0),
        "cot_no_regen_leg": ("cot_no_regen_leg", math.inf),
        "tau2_leg": ("tau2_leg", math.inf),
        "tau2_shared": ("tau2_shared", math.inf),
    }
    """:meth:`planes`' quantities: (the table's array, the value where impassable), as :meth:`cot`, :meth:`speed`,
    :meth:`motor_cot` ("cot_no_regen_leg" a motor per leg; "cot" a shared one) and :meth:`torque_sq` ("tau2_leg",
    "tau2_shared")."""

    def planes(
        self,
        quantity: str,
        incline: ArrayLike,
        course: ArrayLike,
        mu: ArrayLike,
        k_s: ArrayLike,
        *,
        key: ArrayLike | None = None,
        bound: ArrayLike | None = None,
        speed: np.ndarray | None = None,
    ) -> np.ndarray:
        """One quantity for many surfaces on many planes: ``out[s, p]`` for surface (``mu[s]``, ``k_s[s]``) on plane
        (``incline[p]``, ``course[p]``) [rad, rad, -, N/m], bit for bit what :meth:`cot` (``quantity`` "cot", or
        "cot_regen" with regeneration) or :meth:`speed` ("speed") returns for that pair, but with each plane's
        corner columns read once per table node rather than once per surface: fast for many surfaces on a few
        nodes (a surface layer's classes); likewise "cot_no_regen_leg" is :meth:`motor_cot` with ``shared_by="leg"``
        and "tau2_leg", "tau2_shared" are :meth:`torque_sq` by leg and shared. ``key`` (per plane) and ``bound``
        (per surface), optional: where
        ``key[p] > bound[s]`` the pair is not computed and gets the impassable value (inf, or speed 0), e.g. planes
        steeper than a surface can be walked on. ``speed``, optional: what ``planes("speed", ...)`` returned for
        the same arguments, which the default "power" reading of a quantity per metre then does not interpolate
        again (the same bits)."""
        if quantity not in self.PLANE_QUANTITIES:
            raise ParameterError(f"'quantity' must be one of {sorted(self.PLANE_QUANTITIES)}: {quantity!r}")
        name, fill = self.PLANE_QUANTITIES[quantity]
        mu, k_s = self._surface_args(np.atleast_1d(mu).ravel(), np.atleast_1d(k_s).ravel())
        mu, k_s = np.broadcast_arrays(mu, k_s)
        inc = np.ascontiguousarray(incline, dtype=float).ravel()
        crs = np.ascontiguousarray(fold_course(course), dtype=float).ravel()
        if inc.shape != crs.shape:
            raise ParameterError(f"'incline' and 'course' must have one shape: {inc.shape} and {crs.shape}")
        key = np.zeros(inc.size) if key is None else np.ascontiguousarray(key, dtype=float).ravel()
        bound = np.zeros(mu.size) if bound is None else np.ascontiguousarray(bound, dtype=float).ravel()
        if key.shape != inc.shape or bound.shape != mu.shape:
            raise ParameterError(
                f"'key' must have one value per plane and 'bound' one per surface: {key.shape}, {bound.shape}"
            )
        kernel = self._kernel("interp4_planes", None)
        mus = np.ascontiguousarray(mu, dtype=float)
        logks = np.log(np.ascontiguousarray(k_s, dtype=float))
        ro = readonly

        def run(name, fill):
            values, crit_values = self._values(name)
            out = np.empty((mu.size, inc.size))
            kernel(
                ro(self.inclines), ro(self.courses), ro(self.mus), ro(self._logk), ro(values),
                ro(self.nodes["incline"]), ro(crit_values), ro(inc), ro(crs), ro(key), ro(mus), ro(logks), ro(bound),
                fill, out,
            )  # fmt: skip
            return out

        if speed is not None and np.shape(speed) != (mu.size, inc.size):
            raise ParameterError(
                f"'speed' must be planes('speed', ...) of the same planes and surfaces: {np.shape(speed)}"
            )
        return self._combine(name, fill, run, inc, crs, speed)

    def cot(self, *args: ArrayLike, regen: bool = False) -> Value:
        """Steady-state cost of transport [-]; inf where impassable.

        ``cot(incline, course, mu, k_s)`` on a plane, or ``cot(slope, mu, k_s)`` on the fall line [rad, rad, -,
        N/m]. ``regen=False`` (default): negative motor work is discarded (a battery that cannot take energy
        back); ``regen=True``: braking work is credited, so COT may be negative downhill.
        """
        return self._query("cot_regen" if regen else "cot_no_regen", args, math.inf)

    def motor_cot(self, *args: ArrayLike, shared_by: str) -> Value:
        """The positive mechanical COT the motors pay when they cannot take energy back [-]; inf where impassable.
        Arguments as :meth:`cot`; ``shared_by`` one of :data:`MOTOR_GROUPINGS`.

        "leg" (a motor per leg): the sum over the stance legs of each leg's positive motor work, over m g d, so a
        leg that brakes while another pushes pays its own work and gets nothing back. "tripod" or "robot" (one
        motor for the legs of a tripod, or for all six): the positive part of their summed power, bit for bit
        ``cot(*args)``; the two are the same because the swing legs carry no torque. Always >= the shared value at
        the grid points. With regeneration every grouping returns the net work, ``cot(*args, regen=True)``.
        Interpolated as :meth:`cot`, in either :attr:`interpolation`.
        """
        return self._query(_MOTOR_COT_KEYS[_grouping(shared_by)], args, math.inf)

    def torque_sq(self, *args: ArrayLike, shared_by: str) -> Value:
        """The time integral of the motor torque squared per metre walked [N^2 m^2 s / m], at the legs (before any
        gearing, the alpha sense); inf where impassable. Arguments as :meth:`cot`; ``shared_by`` one of
        :data:`MOTOR_GROUPINGS`.

        "leg": the sum over the stance legs of the integral of each leg's torque squared (a motor per leg);
        "tripod" or "robot": the integral of the stance legs' summed torque squared (the same for both: the swing
        legs carry no torque). A DC motor's copper loss per metre follows for any motor constants without a
        rebuild: R / (k_t n)^2 times this for winding resistance R [ohm], torque constant k_t [N m / A] and an
        ideal gearbox of ratio n (leg torque = n x motor torque; current = motor torque / k_t), summed over the
        grouping's motors already. Interpolated as :meth:`speed` (the same corner rule and critical-incline
        handling, in either :attr:`interpolation`).
        """
        return self._query(_TORQUE_SQ_KEYS[_grouping(shared_by)], args, math.inf)

    def speed(self, *args: ArrayLike) -> Value:
        """Steady-state speed along the course [m/s]; 0 where impassable. Arguments as :meth:`cot`."""
        return self._query("speed_mps", args, 0.0)

    def coc(self, *args: ArrayLike) -> Value:
        """Cost of climbing, eq. (22), per metre of height gained [-]; inf where impassable or not climbing.
        Arguments as :meth:`cot`.

        Computed from the interpolated COT (with regeneration, as the simulator's COC) and the exact height gained
        per metre walked, sin(incline) cos(c') (c' the course in the plane): equal to the stored ``coc`` at the
        grid points, and smooth towards a level traverse, where it grows without bound.
        """
        incline, course, _, _ = self._plane_args(args)
        cot = np.asarray(self.cot(*args, regen=True), dtype=float)
        inc = np.asarray(incline, dtype=float)
        rise = rise_per_metre(inc, fold_course(course))
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where((rise > 1e-12) & np.isfinite(cot), cot / np.where(rise > 1e-12, rise, 1.0), math.inf)
        return out if out.ndim else float(out)

    def crab(self, *args: ArrayLike) -> Value:
        """The heading offset that holds the course [rad] (negative: turned right, into a slope rising on the
        right, as on courses in (0, pi); the mirror course -c crabs the other way); NaN where impassable.
        Arguments as :meth:`cot`."""
        crab = self._query("crab_rad", args, math.nan)
        course = self._plane_args(args)[1]
        wrapped = np.mod(np.asarray(course, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
        return crab * np.where(wrapped < 0, -1.0, 1.0) if np.ndim(crab) else crab * (-1.0 if wrapped < 0 else 1.0)

    def feasible(self, *args: ArrayLike) -> bool | np.ndarray:
        """True where the robot can hold a steady gait on the course (the COT is finite). Arguments as :meth:`cot`."""
        c = self.cot(*args)
        return np.isfinite(c) if isinstance(c, np.ndarray) else math.isfinite(c)

    def reason(self, incline: float, course: float, mu: float, k_s: float) -> str | None:
        """Why the grid point nearest to (incline, course, mu, k_s) is infeasible: "stalls", "slides", "tips", or
        None where it is feasible (the simulator's own verdict at that point)."""
        mu, k_s = self._surface_args(mu, k_s)
        c = float(fold_course(course))
        i = int(np.argmin(np.abs(self.inclines - float(incline))))
        j = int(np.argmin(np.abs(self.courses - c)))
        k = int(np.argmin(np.abs(self.mus - float(mu))))
        m = int(np.argmin(np.abs(self._logk - math.log(float(k_s)))))
        code = int(self.arrays["reason"][i, j, k, m])
        return None if code == 0 else REASONS[code - 1]

    def critical_incline(self, course: ArrayLike, mu: ArrayLike, k_s: ArrayLike) -> Value:
        """Steepest incline [rad] the robot can walk on ``course`` (bisected on the simulator per grid column,
        interpolated between); -1 where even level ground is impassable."""
        mu, k_s = self._surface_args(mu, k_s)
        c, m, k = np.broadcast_arrays(fold_course(course), mu, k_s)
        out = np.empty(c.size)
        _interp.for_size(out.size).interp3(
            self.courses, self.mus, self._logk, self.critical,
            np.ascontiguousarray(c, dtype=float).ravel(), np.ascontiguousarray(m, dtype=float).ravel(),
            np.log(np.ascontiguousarray(k, dtype=float).ravel()), out,
        )  # fmt: skip
        return out.reshape(c.shape) if c.shape else float(out[0])

    def critical_slope(self, mu: ArrayLike, k_s: ArrayLike) -> Value:
        """Steepest climbable slope straight up the fall line [rad] (:meth:`critical_incline` at course 0)."""
        return self.critical_incline(0.0, mu, k_s)

    def min_cot_per_metre(self, mu: float, k_s: float, *, regen: bool = False) -> float:
        """The smallest COT over the table's fall-line slopes for one surface (downhill can beat flat). [-]"""
        return float(np.min(self.cot(self.slopes, mu, k_s, regen=regen)))

    def optimal_climb_slope(self, mu: ArrayLike, k_s: ArrayLike) -> Value:
        """Slope [rad] that minimises the cost of climbing straight up (argmin of COC over the table's inclines at
        course 0, refined by a parabola through the minimum and its neighbours); NaN when the robot cannot
        climb on this surface."""
        mu, k_s = self._surface_args(mu, k_s)
        m, k = np.broadcast_arrays(mu, k_s)
        res = np.empty(m.size)
        pos = self.inclines[self.inclines > 0]
        for q, (mq, kq) in enumerate(zip(m.ravel(), k.ravel(), strict=True)):
            res[q] = _parabola_argmin(pos, np.asarray(self.coc(pos, 0.0, mq, kq)))
        return res.reshape(m.shape) if m.shape else float(res[0])

    def best_climb_course(self, incline: float, mu: float, k_s: float) -> tuple[float, float]:
        """The course on a plane of ``incline`` that gains height for the least energy, and its COC [rad, -]:
        the direction a switchback should take (0 when straight up is cheapest); (NaN, inf) when no course
        climbs. Found on 1-degree steps in [0, pi/2) and refined by a parabola."""
        courses = np.radians(np.arange(0.0, 90.0, 1.0))
        coc = np.asarray(self.coc(np.full(courses.size, float(incline)), courses, mu, k_s))
        best = _parabola_argmin(courses, coc)
        if not math.isfinite(best):
            return math.nan, math.inf
        return best, float(self.coc(float(incline), best, mu, k_s))

    def curve(self, mu: float, k_s: float, slopes: ArrayLike | None = None) -> dict:
        """COT (with and without regeneration), COC and speed against the fall-line slope for one surface, with
        the critical and optimal climbing slopes. JSON-able lists (inf as None)."""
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
        """A JSON-able summary: path, model version, robot, the grid's axes (first, last, count) and more."""
        md = self.metadata
        return {
            "path": str(self.path) if self.path else None,
            "model_version": md.get("model_version"),
            "robot": md.get("robot"),
            "grid": {
                "incline_rad": [float(self.inclines[0]), float(self.inclines[-1]), int(self.inclines.size)],
                "course_rad": [float(self.courses[0]), float(self.courses[-1]), int(self.courses.size)],
                "mu": [float(self.mus[0]), float(self.mus[-1]), int(self.mus.size)],
                "k_s_n_per_m": [float(self.kss[0]), float(self.kss[-1]), int(self.kss.size)],
            },
            "built_utc": md.get("built_utc"),
            "build_seconds": md.get("build_seconds"),
            "checksum": md.get("checksum"),
        }


def _grouping(shared_by: object) -> str:
    """``shared_by`` if it is one of :data:`MOTOR_GROUPINGS`, else ParameterError naming it."""
    if not isinstance(shared_by, str) or shared_by not in MOTOR_GROUPINGS:
        raise ParameterError(f"'shared_by' must be one of {list(MOTOR_GROUPINGS)}: {shared_by!r}")
    return shared_by


def rise_per_metre(incline, course) -> np.ndarray:
    """sin(incline) cos(c'), c' the course in the plane: the height gained per metre walked on ``course`` [-], and
    so the gravity term of the COT with regeneration (eq. 18 over m g d, exact in the steady state, which does not
    drift off its course)."""
    inc = np.asarray(incline, dtype=float)
    c = np.asarray(course, dtype=float)
    return np.sin(inc) * np.cos(np.arctan2(np.sin(c) * np.cos(inc), np.cos(c)))


def soft_positive(r, w) -> np.ndarray:
    """(r + sqrt(r^2 + w^2)) / 2: r where r >> w, w^2 / (4 |r|) where -r >> w, 0 for r <= 0 with w = 0; written in
    the form without cancellation on each side (only IEEE arithmetic and sqrt, so the bits do not depend on the
    array's shape). The COT without regeneration from the COT with it (``r``) and the width ``w`` of
    :func:`_derived_arrays`; inf where r is."""
    r = np.asarray(r, dtype=float)
    w = np.asarray(w, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(r * r + w * w)
        return np.where(r >= 0.0, 0.5 * (r + s), 0.5 * (w * w) / (s - r))


def _derived_arrays(table: CotTable) -> dict:
    """The quantities the normalised interpolation reads besides the stored ones, on the grid and at the critical
    inclines: ``cot_rest``, the COT with regeneration less its gravity term :func:`rise_per_metre` (smooth in the
    course, where the gravity term bends and changes sign across the slope), and ``cot_width``, the w with which
    :func:`soft_positive` of the COT with regeneration gives the stored COT without it, w = 2 sqrt(NR (NR - R))
    (0 where no motor work is negative), and ``cot_width_leg``, the same for the COT of a motor per leg
    (``cot_no_regen_leg``, >= NR). All reproduce the stored values at the grid points (to rounding). Entries the
    queries never read (past a column's critical incline) are inf. For the "power" reading each of them, and
    ``tau2_leg``, ``tau2_shared``, also as a rate, times the speed (``rate:<name>``; inf where not finite)."""
    nodes = table.nodes
    R = table.arrays["cot_regen"]
    Rc = nodes["cot_regen"]
    g = rise_per_metre(table.inclines[:, None], table.courses[None, :])[:, :, None, None]
    gc = rise_per_metre(np.maximum(nodes["incline"], 0.0), table.courses[None, :, None, None])
    ok = np.isfinite(R) & np.isfinite(table.arrays["cot_no_regen"])
    okc = np.isfinite(Rc) & np.isfinite(nodes["cot_no_regen"])

    def width(nr, r):
        return 2.0 * np.sqrt(np.maximum(nr * (nr - r), 0.0))

    out = {}
    with np.errstate(invalid="ignore"):
        parts = {"cot_rest": (R - g, Rc - gc, ok, okc)}
        for key, name in _RECTIFIED.items():
            nr, nrc = table.arrays[key], nodes[key]
            parts[name] = (width(nr, R), width(nrc, Rc), ok & np.isfinite(nr), okc & np.isfinite(nrc))
        for name, (grid, crit, fin, finc) in parts.items():
            grid = np.where(fin, grid, math.inf)
            crit = np.where(finc, crit, math.inf)
            out[name] = (grid, crit)
        v, vc = table.arrays["speed_mps"], nodes["speed_mps"]
        rated = dict(out)
        rated.update({key: (table.arrays[key], nodes[key]) for key in ("tau2_leg", "tau2_shared")})
        for name, (grid, crit) in rated.items():
            out["rate:" + name] = (
                np.where(np.isfinite(grid), grid * v, math.inf),
                np.where(np.isfinite(crit), crit * vc, math.inf),
            )
    for grid, crit in out.values():
        grid.setflags(write=False)
        crit.setflags(write=False)
    return out


def _parabola_argmin(x: np.ndarray, y: np.ndarray) -> float:
    """The x of the smallest finite y, refined by a parabola through it and its neighbours; NaN if none."""
    if not np.any(np.isfinite(y)):
        return math.nan
    i = int(np.argmin(np.where(np.isfinite(y), y, np.inf)))
    best = float(x[i])
    if 0 < i < x.size - 1 and np.all(np.isfinite(y[i - 1 : i + 2])):
        y0, y1, y2 = y[i - 1 : i + 2]
        a, b = x[i] - x[i - 1], x[i + 1] - x[i]  # the steps either side (the incline axis is not uniform)
        denom = b * (y0 - y1) + a * (y2 - y1)
        if denom > 0:
            best = float(x[i] + 0.5 * (b * b * (y0 - y1) - a * a * (y2 - y1)) / denom)
    return best
