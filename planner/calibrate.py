"""Calibrate a robot's electrical model on its own logs: idle power and drivetrain from logged runs.

A log is a time series of the robot's position on a terrain and of its battery's power (or voltage and current,
or the cumulative energy drawn). Cut into stretches (:data:`STRETCH_S` seconds, never across a gap), each stretch
gives one equation of the energy chain (:mod:`hexcot.costmodel.electrical`) along the LOGGED track, the track's
own steps from one logged position to the next (not a re-planned route):

    measured battery energy  =  W_pos / eta  +  c_cu Q  +  P_idle t

with W_pos [J] the model's positive leg work of the steps (the COT table on the plane under each step: along
grade from the terrain's heights at the two positions, cross grade from its gradient there), Q [N^2 m^2 s] the
torque-squared integral of the steps (a DC-motor model only), t [s] the stretch's logged duration. It is linear in
the unknowns (1/eta, c_cu, P_idle), so a bounded least-squares fit (:func:`scipy.optimize.lsq_linear`: 1/eta >= 1,
c_cu >= 0, P_idle >= 0), weighted by 1/sqrt(t) (white noise on the power makes a stretch's energy error grow as
sqrt(t)), gives the parameters, their standard deviations (residual variance x (A^T W A)^-1), R^2 and the
residual of every stretch. A held-out check fits on all logs but one and predicts that one (or, with a single
log, fits on one half of its stretches and predicts the other).

Bad logs are refused (:class:`~hexcot.planner.errors.CalibrationError`) or warned about (the result's
``warnings``), by name, never fitted silently: unsorted or repeated times, positions off the terrain or on
impassable cells, gaps (a time step over :data:`GAP_FACTOR` times the median: the stretches end there), negative
power (refused beyond :data:`MAX_NEGATIVE_SHARE` of the energy), a unit that cannot be right (a mean power per
kilogram of robot over :data:`MAX_POWER_PER_KG`, or a battery energy under :data:`MIN_BATTERY_OVER_LEGS` of the
model's leg work: mW as W, or the other way), too few stretches or too similar ones to tell the parameters apart
(the design matrix's condition number over :data:`MAX_CONDITION`).

:func:`synthetic_log` walks a track on a terrain at the model's speeds and logs what a known robot draws, with
seeded noise; :func:`write_csv` and :func:`write_bag` write it in the formats :func:`read_log` reads (tests,
docs/calibration.md and benchmarks/bench_calibrate.py use them; a user can check a logging pipeline with them).

Examples
--------
>>> import numpy as np
>>> from hexcot.planner.calibrate import log_from_arrays
>>> log = log_from_arrays("run.csv", np.arange(4.0), np.zeros(4), np.zeros(4), power_w=np.full(4, 0.5))
>>> float(log.energy_j[-1])  # the trapezoid integral of the power [J]
1.5
"""

from __future__ import annotations

import csv
import datetime as _dt
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hexcot.costmodel.electrical import MAX_IDLE_POWER_W, ElectricalModel, Motor
from hexcot.costmodel.errors import HexcotError
from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.table import CotTable

from .costs import TableEdgeCost, surface_classes
from .errors import CalibrationError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .terrain import Terrain

STRETCH_S = 20.0
"""The default stretch length [s]: long enough that a stretch's energy is well above the power's noise and its
track covers a few cells (a 30 g robot walks ~0.4 m/s), short enough that a 10-minute log gives ~30 equations."""
GAP_FACTOR = 10.0
"""A time step over this many times the log's median step is a gap: warned about, and no stretch spans it."""
MAX_NEGATIVE_SHARE = 0.01
"""The largest share of a log's energy that may come from negative power samples (charging, regeneration,
noise) before the log is refused; below it they are warned about and integrated as they are."""
MAX_POWER_PER_KG = 2000.0
"""The highest plausible mean battery power per kilogram of robot [W/kg] (small legged robots draw ~10-500 W/kg);
above it the power is taken to be in the wrong unit (mW given as W)."""
MIN_BATTERY_OVER_LEGS = 0.5
"""A log whose battery energy is below this share of the model's leg work along its track is refused: the battery
cannot pay less than the legs' work (efficiency <= 1), so the power is in the wrong unit (W given as mW) or the
robot file is not this robot's (the half leaves room for the model's own error)."""
MAX_SPEED_RATIO = 2.0
"""A log whose track moves over this many times faster than the model's gait speed on its planes is warned about:
its positions jitter (each jitter step priced as walking) or are in the wrong unit."""
MAX_JITTER = 1.3
"""A log whose track is over this many times longer at its own rate than sampled every :data:`JITTER_STEP_S` is
warned about: its positions jitter (a walked track's corners make it ~1.0-1.05)."""
JITTER_STEP_S = 1.0
MAX_CONDITION = 1e3
"""The largest condition number of the fit's (column-normalised, weighted) design matrix: above it two unknowns
cannot be told apart (e.g. leg work proportional to time in every stretch: same speed, same ground)."""
WARN_CONDITION = 1e2
"""Above this condition number the fit is warned about (its standard deviations are large)."""
MIN_EXTRA_STRETCHES = 3
"""A fit needs at least this many stretches more than it has unknowns (the residual variance's degrees of
freedom)."""
CSV_TIME = "time_s"
CSV_POSITION = (("x_m", "y_m"), ("lon", "lat"))
CSV_POWER = ("power_w", "voltage_v", "current_a", "energy_j")
BAG_BATTERY = "sensor_msgs/msg/BatteryState"
BAG_POSES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped")
BAG_SUFFIXES = (".mcap", ".db3")


# ---- logs ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Log:
    """A logged run: sample times, positions and the battery energy drawn so far.

    Attributes
    ----------
    source : the log's file (or a label), named by every message about it.
    time_s : sample times, strictly increasing [s].
    x, y : positions: map coordinates in the terrain's CRS [m], or longitude and latitude [deg] when ``lonlat``.
    energy_j : battery energy drawn since the first sample [J] (0 at the first).
    power_w : the battery power at each sample [W], when the log gave power (or voltage and current); else None.
    lonlat : whether ``x``, ``y`` are WGS 84 longitude / latitude.
    warnings : what reading the log found (named, not fatal).
    """

    source: str
    time_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    energy_j: np.ndarray
    power_w: np.ndarray | None = None
    lonlat: bool = False
    warnings: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        """The log's length [s]."""
        return float(self.time_s[-1] - self.time_s[0])


def _column(source: str, name: str, values: Any, n: int | None, what: str) -> np.ndarray:
    """``values`` as a finite 1-D float array (of length ``n``); CalibrationError naming the first bad one."""
    a = np.asarray(values, dtype=float).ravel()
    if n is not None and a.size != n:
        raise CalibrationError(f"{source}: '{name}' must have one value per sample ({n}): {a.size}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        raise CalibrationError(f"{source}: '{name}' must be a finite number: {what} {i + 1}: {a[i]!r}")
    return a


def log_from_arrays(
    source: str,
    time_s: Any,
    x: Any,
    y: Any,
    *,
    power_w: Any = None,
    voltage_v: Any = None,
    current_a: Any = None,
    energy_j: Any = None,
    lonlat: bool = False,
    what: str = "row",
) -> Log:
    """A checked :class:`Log` from arrays: times, positions, and one of ``power_w``, ``voltage_v`` with
    ``current_a``, or ``energy_j`` (cumulative). ``what`` names a sample in messages ("row" of a CSV, "message"
    of a bag).

    The current's sign: positive when discharging, or negative when discharging as ROS's BatteryState has it
    (REP convention); the log's median current decides which (power = |median sign| x voltage x current, so a
    sample of the other sign, charging or regenerating, stays negative and is counted as negative power). A
    cumulative energy that falls overall is read as the energy remaining (and warned about).

    Raises CalibrationError on fewer than 3 samples, non-finite values, unsorted or repeated times (naming the
    sample), no power column, negative power over :data:`MAX_NEGATIVE_SHARE` of the energy.
    """
    t = _column(source, CSV_TIME, time_s, None, what)
    n = t.size
    if n < 3:
        raise CalibrationError(f"{source}: a log needs at least 3 samples: {n}")
    px = _column(source, "lon" if lonlat else "x_m", x, n, what)
    py = _column(source, "lat" if lonlat else "y_m", y, n, what)
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        kind = "repeated" if dt[i] == 0 else "unsorted"
        raise CalibrationError(
            f"{source}: '{CSV_TIME}' must increase strictly ({kind} times): {what} {i + 2} has {t[i + 1]:.10g} s "
            f"after {t[i]:.10g} s ({what} {i + 1})"
        )
    warnings: list[str] = []
    power = None
    if power_w is not None:
        power = _column(source, "power_w", power_w, n, what)
    elif voltage_v is not None or current_a is not None:
        if voltage_v is None or current_a is None:
            raise CalibrationError(f"{source}: give 'voltage_v' with 'current_a' (both), or 'power_w' or 'energy_j'")
        v = _column(source, "voltage_v", voltage_v, n, what)
        i_a = _column(source, "current_a", current_a, n, what)
        if np.any(v < 0):
            k = int(np.flatnonzero(v < 0)[0])
            raise CalibrationError(f"{source}: 'voltage_v' must be >= 0: {what} {k + 1}: {v[k]!r}")
        sign = -1.0 if np.median(i_a) < 0 else 1.0  # ROS: negative when discharging
        power = sign * v * i_a
    if power is not None:
        steps = 0.5 * (power[1:] + power[:-1]) * dt
        energy = np.concatenate([[0.0], np.cumsum(steps)])
    elif energy_j is not None:
        e = _column(source, "energy_j", energy_j, n, what)
        if e[-1] < e[0]:
            warnings.append(
                f"{source}: 'energy_j' falls over the log ({e[0]:.6g} -> {e[-1]:.6g} J): read as the energy "
                "remaining, so the energy drawn is its decrease"
            )
            e = -e
        energy = e - e[0]
        steps = np.diff(energy)
    else:
        raise CalibrationError(
            f"{source}: no battery column: give 'power_w', 'voltage_v' with 'current_a', or 'energy_j' (cumulative)"
        )
    if power is not None:  # the samples themselves, each weighted by its share of the trapezoid
        weight = np.concatenate([[0.5 * dt[0]], 0.5 * (dt[1:] + dt[:-1]), [0.5 * dt[-1]]])
        neg = power < 0
        parts, first = power * weight, 0
    else:
        neg = steps < 0
        parts, first = steps, 1
    if neg.any():
        drawn = float(parts[~neg].sum())
        back = float(-parts[neg].sum())
        k = int(np.flatnonzero(neg)[0])
        value = power[k] if power is not None else steps[k] / dt[k]
        text = (
            f"{source}: negative power in {int(neg.sum())} of {neg.size} {'samples' if power is not None else 'steps'} "
            f"({back:.4g} J against {drawn:.4g} J drawn), first at {what} {k + 1 + first} (time_s {t[k + first]:g}): "
            f"{value:.4g} W"
        )
        if drawn <= 0 or back > MAX_NEGATIVE_SHARE * drawn:
            raise CalibrationError(
                f"{text}; 'power_w' must be >= 0 (the battery discharging) but for {MAX_NEGATIVE_SHARE:.0%} of the "
                "energy at most (a sign convention the other way round? negate the column)"
            )
        warnings.append(f"{text}: integrated as logged (charging, regeneration or noise)")
    return Log(source, t, px, py, energy, power, bool(lonlat), tuple(warnings))


def read_log(path: str | Path, **bag_options: Any) -> Log:
    """A log file: a ROS 2 bag (a folder, ``.mcap`` or ``.db3``: :func:`read_bag_log`) or a CSV
    (:func:`read_csv_log`)."""
    p = Path(path)
    if p.is_dir() or p.suffix.lower() in BAG_SUFFIXES:
        return read_bag_log(p, **bag_options)
    return read_csv_log(p)


def read_csv_log(path: str | Path) -> Log:
    """A CSV log with a header row: ``time_s``, ``x_m`` and ``y_m`` (or ``lon`` and ``lat``), and ``power_w`` (or
    ``voltage_v`` with ``current_a``, or ``energy_j`` cumulative); other columns are ignored.
    CalibrationError naming the file, the column and the row (data rows count from 1, the header not counted)."""
    p = Path(path)
    source = str(path)
    with open(p, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise CalibrationError(f"{source}: empty file (a CSV log needs a header row)") from None
        rows = list(reader)
    cols = {name: i for i, name in enumerate(header)}
    if CSV_TIME not in cols:
        raise CalibrationError(f"{source}: no '{CSV_TIME}' column in the header: {header}"[:300])
    pos = next((pair for pair in CSV_POSITION if all(c in cols for c in pair)), None)
    if pos is None:
        raise CalibrationError(
            f"{source}: give positions as 'x_m','y_m' or 'lon','lat' columns; header: {header}"[:300]
        )
    power_cols = [c for c in CSV_POWER if c in cols]
    wanted = [CSV_TIME, *pos, *power_cols]
    data = {}
    rows = [r for r in rows if any(cell.strip() for cell in r)]
    for name in wanted:
        j = cols[name]
        values = np.empty(len(rows))
        for i, r in enumerate(rows):
            try:
                values[i] = float(r[j])
            except (ValueError, IndexError):
                cell = r[j] if j < len(r) else ""
                raise CalibrationError(f"{source}: '{name}' must be a number: row {i + 1}: {cell!r}") from None
        data[name] = values
    return log_from_arrays(
        source,
        data[CSV_TIME],
        data[pos[0]],
        data[pos[1]],
        power_w=data.get("power_w"),
        voltage_v=data.get("voltage_v"),
        current_a=data.get("current_a"),
        energy_j=data.get("energy_j") if "power_w" not in data and "current_a" not in data else None,
        lonlat=pos[0] == "lon",
    )


_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F32X3 = struct.Struct("<fff")
_F64X2 = struct.Struct("<dd")


def _after_string(raw: bytes, pos: int) -> int:
    """The offset after a CDR string at ``pos`` (uint32 length with its NUL, the bytes)."""
    pos += (-(pos - 4)) % 4
    return pos + 4 + _U32.unpack_from(raw, pos)[0]


def _fast(raw: bytes, msgtype: str) -> tuple[float, float, float]:
    """(stamp [s], a, b) of a little-endian CDR message read at fixed offsets: BatteryState's voltage and current,
    a pose's x and y. ~20x faster than deserialising the whole message (its covariances, cell arrays)."""
    sec, nsec = _STAMP.unpack_from(raw, 4)
    pos = _after_string(raw, 12)  # the header's frame_id
    if msgtype == BAG_BATTERY:
        pos += (-(pos - 4)) % 4
        v, _, i = _F32X3.unpack_from(raw, pos)
        return sec + 1e-9 * nsec, v, i
    if msgtype == BAG_POSES[0]:
        pos = _after_string(raw, pos)  # Odometry's child_frame_id
    pos += (-(pos - 4)) % 8
    x, y = _F64X2.unpack_from(raw, pos)
    return sec + 1e-9 * nsec, x, y


def _slow(msg: Any, msgtype: str) -> tuple[float, float, float]:
    """:func:`_fast`'s values from a deserialised message."""
    st = msg.header.stamp
    if msgtype == BAG_BATTERY:
        return st.sec + 1e-9 * st.nanosec, float(msg.voltage), float(msg.current)
    pose = msg.pose.pose if msgtype == BAG_POSES[0] else msg.pose
    return st.sec + 1e-9 * st.nanosec, float(pose.position.x), float(pose.position.y)


def _fields(reader: Any, conn: Any) -> Any:
    """(receive time [ns], (stamp [s], a, b)) of each message of ``conn``: read at fixed offsets when the first
    message is little-endian CDR and the fixed-offset reading of it equals the deserialiser's, else deserialised
    one by one. A zero stamp is returned as 0 (the caller then takes the receive time)."""
    fast: bool | None = None
    for _, ns, raw in reader.messages(connections=[conn]):
        if fast is None:
            slow = _slow(reader.deserialize(raw, conn.msgtype), conn.msgtype)
            try:
                fast = bytes(raw[:2]) == b"\x00\x01" and _fast(raw, conn.msgtype) == slow
            except struct.error:
                fast = False
            yield ns, slow
            continue
        yield ns, _fast(raw, conn.msgtype) if fast else _slow(reader.deserialize(raw, conn.msgtype), conn.msgtype)


def read_bag_log(path: str | Path, *, battery_topic: str | None = None, pose_topic: str | None = None) -> Log:
    """A ROS 2 bag's log (rosbags, pure Python: ``pip install hexcot[logs]``): ``sensor_msgs/msg/BatteryState``
    (power = voltage x current, the current's sign as :func:`log_from_arrays` reads it: ROS's convention is
    negative when discharging) and ``nav_msgs/msg/Odometry`` or ``geometry_msgs/msg/PoseStamped`` (its
    position read as the terrain's map x, y [m]: a map-frame pose, e.g. a localiser's; an odometry frame that
    starts at 0, 0 must be moved onto the map first). Times: each message's header stamp (the bag's receive time
    when it is zero).

    The battery's samples are integrated on their own times (trapezoid), and that cumulative energy is
    interpolated linearly onto the pose times, which become the log's samples; poses outside the battery's time
    span are dropped (warned about). ``battery_topic`` / ``pose_topic`` pick one topic where the bag has several.
    """
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:  # pragma: no cover - an install without the [logs] extra
        raise CalibrationError(
            f"{path}: reading a ROS 2 bag needs rosbags (pip install 'hexcot[logs]' or pip install rosbags)"
        ) from None
    source = str(path)
    try:
        reader_cm = AnyReader([Path(path)])
        reader_cm.open()
    except Exception as exc:  # rosbags' own errors: not a bag, unreadable metadata
        raise CalibrationError(f"{source}: not a readable ROS 2 bag ({type(exc).__name__}: {exc})"[:400]) from None
    try:
        conns = list(reader_cm.connections)

        def pick(types: Sequence[str], topic: str | None, what: str) -> Any:
            found = [c for c in conns if c.msgtype in types and (topic is None or c.topic == topic)]
            if not found:
                have = sorted({f"{c.topic} ({c.msgtype})" for c in conns})
                raise CalibrationError(
                    f"{source}: no {what} topic ({' or '.join(types)}"
                    + (f" named {topic!r}" if topic else "")
                    + f"); the bag has: {have}"[:400]
                )
            if len(found) > 1:
                raise CalibrationError(
                    f"{source}: several {what} topics {sorted(c.topic for c in found)}: pick one "
                    f"({'battery_topic' if what == 'battery' else 'pose_topic'})"
                )
            return found[0]

        bconn = pick((BAG_BATTERY,), battery_topic, "battery")
        pconn = pick(BAG_POSES, pose_topic, "pose")
        bt, volt, curr = [], [], []
        for ns, (stamp, a, b) in _fields(reader_cm, bconn):
            bt.append(stamp or 1e-9 * ns)
            volt.append(a)
            curr.append(b)
        pt, px, py = [], [], []
        for ns, (stamp, a, b) in _fields(reader_cm, pconn):
            pt.append(stamp or 1e-9 * ns)
            px.append(a)
            py.append(b)
    finally:
        reader_cm.close()
    battery = log_from_arrays(
        f"{source} [{bconn.topic}]", bt, np.zeros(len(bt)), np.zeros(len(bt)), voltage_v=volt, current_a=curr,
        what="message",
    )  # fmt: skip
    pt_a = np.asarray(pt, dtype=float)
    inside = (pt_a >= battery.time_s[0]) & (pt_a <= battery.time_s[-1])
    warnings = list(battery.warnings)
    if not inside.all():
        warnings.append(
            f"{source}: {int((~inside).sum())} of {pt_a.size} poses on {pconn.topic} lie outside the battery's time "
            f"span ({battery.time_s[0]:.9g} .. {battery.time_s[-1]:.9g} s): dropped"
        )
    energy = np.interp(pt_a[inside], battery.time_s, battery.energy_j)
    log = log_from_arrays(
        f"{source} [{pconn.topic}]", pt_a[inside], np.asarray(px)[inside], np.asarray(py)[inside],
        energy_j=energy, what="message",
    )  # fmt: skip
    return replace(log, source=source, warnings=(*warnings, *log.warnings))


# ---- a log on its terrain: the model's leg work and torque along the logged track --------------------------------


@dataclass(frozen=True, eq=False)
class Steps:
    """The model along a log's track, one entry per step between consecutive samples.

    Attributes
    ----------
    legs_j : positive leg work of the step [J] (inf where the model cannot walk the step's plane).
    torque_sq : the torque-squared integral of the step [N^2 m^2 s], or None (no motor model).
    length_m : the step's length along the ground [m].
    duration_s : the step's logged duration [s].
    energy_j : the battery energy logged over the step [J].
    model_duration_s : the step's duration at the model's steady-state speed on its plane [s] (0 standing, inf
        where the model cannot walk it).
    """

    legs_j: np.ndarray
    torque_sq: np.ndarray | None
    length_m: np.ndarray
    duration_s: np.ndarray
    energy_j: np.ndarray
    model_duration_s: np.ndarray | None = None

    def speed_ratio(self) -> float:
        """How much faster the logged track moves than the model walks: the model's time for the moving steps
        over their logged time [-] (nan when the robot never moved). ~1 for a robot at its gait's speed; well
        over 1 means a track longer than the robot can walk in the time (position noise, or positions in the
        wrong unit)."""
        if self.model_duration_s is None:
            return math.nan
        moving = (self.length_m > 0) & np.isfinite(self.model_duration_s)
        logged = float(self.duration_s[moving].sum())
        return float(self.model_duration_s[moving].sum()) / logged if logged > 0 else math.nan


def _map_xy(log: Log, terrain: Terrain) -> tuple[np.ndarray, np.ndarray]:
    """The log's positions as terrain map coordinates [m] (projected from lon/lat when the log has them)."""
    if not log.lonlat:
        return log.x, log.y
    if terrain.crs is None:
        raise CalibrationError(
            f"{log.source}: positions are 'lon','lat' but the terrain {terrain.name or ''} has no CRS (local map "
            "metres): log 'x_m','y_m' instead"
        )
    from rasterio.warp import transform

    from .crs import WGS84

    bad = np.flatnonzero((np.abs(log.y) > 90) | (log.x < -180) | (log.x > 360))
    if bad.size:
        i = int(bad[0])
        raise CalibrationError(f"{log.source}: 'lon','lat' must be degrees: row {i + 1}: ({log.x[i]!r}, {log.y[i]!r})")
    lon = np.where(log.x >= 180, log.x - 360, log.x)
    x, y = transform(WGS84, terrain.crs, lon.tolist(), log.y.tolist())
    return np.asarray(x, dtype=float), np.asarray(y, dtype=float)


def _fractional(terrain: Terrain, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of map points in cell-centre units (cell (r, c)'s centre at (r, c))."""
    nrows = terrain.shape[0]
    if terrain.transform is None:
        return (nrows - 1) - y / terrain.dy, x / terrain.dx
    a, _, c0, _, e, f = terrain.transform
    return (y - f) / e - 0.5, (x - c0) / a - 0.5


def _heights(terrain: Terrain, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Bilinear heights at fractional cell-centre indices; the nearest cell's height where a corner is
    impassable."""
    H, W = terrain.shape
    r = np.clip(row, 0, H - 1)
    c = np.clip(col, 0, W - 1)
    r0 = np.minimum(np.floor(r).astype(np.int64), max(H - 2, 0))
    c0 = np.minimum(np.floor(c).astype(np.int64), max(W - 2, 0))
    fr, fc = r - r0, c - c0
    z = terrain.heights
    r1, c1 = np.minimum(r0 + 1, H - 1), np.minimum(c0 + 1, W - 1)
    zz = (1 - fr) * ((1 - fc) * z[r0, c0] + fc * z[r0, c1]) + fr * ((1 - fc) * z[r1, c0] + fc * z[r1, c1])
    near = z[np.rint(r).astype(np.int64), np.rint(c).astype(np.int64)]
    return np.where(np.isfinite(zz), zz, near)


def _check_on_terrain(log: Log, terrain: Terrain, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cells (row, col) of the positions; CalibrationError naming the first off the terrain or impassable."""
    xmin, ymin, xmax, ymax = terrain.bounds
    off = np.flatnonzero((x < xmin) | (x > xmax) | (y < ymin) | (y > ymax))
    label = f" {terrain.name}" if terrain.name else ""
    if off.size:
        i = int(off[0])
        raise CalibrationError(
            f"{log.source}: positions must lie on the terrain{label} (bounds xmin, ymin, xmax, ymax = {xmin:.6g}, "
            f"{ymin:.6g}, {xmax:.6g}, {ymax:.6g} m): {off.size} of {x.size} are off it, first at row {i + 1} "
            f"(time_s {log.time_s[i]:g}): ({x[i]:.6g}, {y[i]:.6g}) m"
        )
    fr, fc = _fractional(terrain, x, y)
    H, W = terrain.shape
    rows = np.clip(np.rint(fr).astype(np.int64), 0, H - 1)
    cols = np.clip(np.rint(fc).astype(np.int64), 0, W - 1)
    blocked = np.flatnonzero(~terrain.passable[rows, cols])
    if blocked.size:
        i = int(blocked[0])
        raise CalibrationError(
            f"{log.source}: positions must lie on passable cells of the terrain{label}: {blocked.size} of {x.size} "
            f"do not, first at row {i + 1} (time_s {log.time_s[i]:g}): ({x[i]:.6g}, {y[i]:.6g}) m, cell "
            f"({rows[i]}, {cols[i]}) is nodata"
        )
    return rows, cols


def track_steps(
    log: Log,
    terrain: Terrain,
    table: CotTable,
    *,
    robot: RobotParams | None = None,
    shared_by: str | None = None,
    surface: Surface | None = None,
) -> Steps:
    """The model along the log's own track (module docstring): each step from one logged position to the next,
    on the plane under it (along grade from the bilinear heights at its ends, cross grade from the Horn gradient of
    the cell under its middle, the surface of that cell, or ``surface``). ``shared_by`` given (a motor model's
    grouping): the positive work of that grouping (:meth:`CotTable.motor_cot`) and the torque-squared integral
    (:meth:`CotTable.torque_sq`) per metre times the step's length; else the table's COT without regeneration
    (:class:`~hexcot.planner.costs.TableEdgeCost`). A step of zero length (the robot standing) costs no leg work.
    CalibrationError for positions off the terrain or on impassable cells."""
    from .graph import DEFAULT_SURFACE, cell_gradients

    robot = table.robot if robot is None else robot
    x, y = _map_xy(log, terrain)
    _check_on_terrain(log, terrain, x, y)
    fr, fc = _fractional(terrain, x, y)
    z = _heights(terrain, fr, fc)
    dx, dy, rise = np.diff(x), np.diff(y), np.diff(z)
    run = np.hypot(dx, dy)
    H, W = terrain.shape
    mr = np.clip(np.rint(0.5 * (fr[1:] + fr[:-1])).astype(np.int64), 0, H - 1)
    mc = np.clip(np.rint(0.5 * (fc[1:] + fc[:-1])).astype(np.int64), 0, W - 1)
    grad = cell_gradients(terrain).reshape(H, W, 2)[mr, mc]
    moving = run > 0
    safe = np.where(moving, run, 1.0)
    cross = np.abs(grad[:, 0] * dy - grad[:, 1] * dx) / safe  # the gradient on the step's normal
    cls, surfaces = surface_classes(terrain, surface, DEFAULT_SURFACE)
    k = cls[mr, mc]
    k = np.where(k < 0, 0, k)  # positions are on passable cells; a middle cell in a hole takes class 0
    mu = np.array([s.mu for s in surfaces])[k]
    ks = np.array([s.k_s for s in surfaces])[k]
    legs = np.zeros(run.size)
    torque = None if shared_by is None else np.zeros(run.size)
    d = np.hypot(run, rise)
    m = np.flatnonzero(moving)
    model_t = np.zeros(run.size)
    if m.size:
        edge = TableEdgeCost(table, robot)
        e, model_t[m] = edge(run[m], rise[m], mu[m], ks[m], cross=cross[m])
        if shared_by == "leg":
            incline, course = edge.plane(run[m], rise[m], cross[m])
            cot = np.asarray(table.motor_cot(incline, course, mu[m], ks[m], shared_by=shared_by))
            e = np.where(np.isfinite(cot), np.maximum(cot * robot.mass * G * d[m], robot.mass * G * rise[m]), np.inf)
        legs[m] = e
        if torque is not None:
            assert shared_by is not None  # the torque integrals are read for a motor's grouping only
            incline, course = edge.plane(run[m], rise[m], cross[m])
            try:
                tq = np.asarray(table.torque_sq(incline, course, mu[m], ks[m], shared_by=shared_by))
            except (HexcotError, KeyError) as exc:  # a table without the torque-squared arrays
                raise CalibrationError(
                    f"a motor model's copper losses need the COT table's torque-squared integrals: {exc} (rebuild "
                    "the table, or calibrate a scalar 'efficiency')"
                ) from None
            torque[m] = tq * d[m]
    return Steps(legs, torque, d, np.diff(log.time_s), np.diff(log.energy_j), model_t)


def track_jitter(log: Log, terrain: Terrain) -> float:
    """The track's length at the log's own rate over its length sampled every :data:`JITTER_STEP_S` seconds [-]:
    ~1 for a walked track, well over 1 for positions that jitter (nan when the robot never moved)."""
    x, y = _map_xy(log, terrain)
    full = float(np.hypot(np.diff(x), np.diff(y)).sum())
    idx = np.unique(np.searchsorted(log.time_s, np.arange(log.time_s[0], log.time_s[-1], JITTER_STEP_S)))
    idx = np.concatenate([idx, [log.time_s.size - 1]]) if idx[-1] != log.time_s.size - 1 else idx
    coarse = float(np.hypot(np.diff(x[idx]), np.diff(y[idx])).sum())
    return full / coarse if coarse > 0 else math.nan


# ---- stretches -----------------------------------------------------------------------------------------------------


def stretch_bounds(time_s: np.ndarray, stretch_s: float = STRETCH_S) -> tuple[list[tuple[int, int]], list[str]]:
    """The stretches of a log as (first, last) sample indices, and what was found: a gap (a step over
    :data:`GAP_FACTOR` times the median step) ends a stretch and starts the next one; within a gap-free piece,
    stretches of ``stretch_s`` from its start, a last one shorter than half of that merged into the one before
    (or dropped when it is the piece's only one)."""
    dt = np.diff(time_s)
    med = float(np.median(dt))
    gaps = np.flatnonzero(dt > GAP_FACTOR * med)
    notes = []
    if gaps.size:
        worst = int(gaps[np.argmax(dt[gaps])])
        notes.append(
            f"{gaps.size} gap(s) in the log (a time step over {GAP_FACTOR:g}x the median {med:.4g} s), the longest "
            f"{dt[worst]:.4g} s after time_s {time_s[worst]:g}: no stretch spans a gap"
        )
    starts = np.concatenate([[0], gaps + 1])
    ends = np.concatenate([gaps, [time_s.size - 1]])
    out: list[tuple[int, int]] = []
    dropped = 0
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        if b <= a:
            dropped += 1
            continue
        t = time_s[a : b + 1]
        cuts = np.arange(t[0], t[-1], stretch_s)
        idx = np.unique(a + np.searchsorted(t, cuts))
        idx = np.concatenate([idx, [b]]) if idx[-1] != b else idx
        pieces = list(zip(idx[:-1].tolist(), idx[1:].tolist(), strict=True))
        if time_s[pieces[-1][1]] - time_s[pieces[-1][0]] < 0.5 * stretch_s:
            if len(pieces) == 1:
                dropped += 1
                continue
            last = pieces.pop()
            pieces[-1] = (pieces[-1][0], last[1])
        out.extend(pieces)
    if dropped:
        notes.append(f"{dropped} piece(s) between gaps shorter than half a stretch ({0.5 * stretch_s:g} s): not used")
    return out, notes


@dataclass(frozen=True)
class Stretch:
    """One equation of the fit: a stretch of a log and what the model and the battery say about it.

    Attributes
    ----------
    log : the log's source.
    start_s, end_s : the stretch's first and last sample times [s].
    legs_j : the model's positive leg work along the logged track [J].
    torque_sq : its torque-squared integral [N^2 m^2 s] (0 without a motor model).
    distance_m : the track's length along the ground [m].
    measured_j : the battery energy logged [J].
    predicted_j : the fitted model's battery energy [J] (nan before the fit).
    """

    log: str
    start_s: float
    end_s: float
    legs_j: float
    torque_sq: float
    distance_m: float
    measured_j: float
    predicted_j: float = math.nan

    @property
    def duration_s(self) -> float:
        """The stretch's logged duration [s]."""
        return self.end_s - self.start_s

    @property
    def residual_j(self) -> float:
        """Measured less predicted energy [J]."""
        return self.measured_j - self.predicted_j

    def to_dict(self) -> dict:
        """The stretch as JSON (units in the names)."""
        return {
            "log": self.log,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "legs_j": self.legs_j,
            "torque_sq": self.torque_sq,
            "measured_j": self.measured_j,
            "predicted_j": self.predicted_j,
            "residual_j": self.residual_j,
        }


def log_stretches(log: Log, steps: Steps, stretch_s: float = STRETCH_S) -> tuple[list[Stretch], list[str]]:
    """The stretches of a log with the model's values along them (:func:`stretch_bounds`), and the warnings; a
    stretch with a step the model cannot walk (too steep for the robot) is left out and counted."""
    bounds, notes = stretch_bounds(log.time_s, stretch_s)
    notes = [f"{log.source}: {n}" for n in notes]
    legs_c = np.concatenate([[0.0], np.cumsum(np.where(np.isfinite(steps.legs_j), steps.legs_j, 0.0))])
    bad_c = np.concatenate([[0], np.cumsum(~np.isfinite(steps.legs_j))])
    tq = steps.torque_sq if steps.torque_sq is not None else np.zeros_like(steps.legs_j)
    tq_c = np.concatenate([[0.0], np.cumsum(np.where(np.isfinite(tq), tq, 0.0))])
    d_c = np.concatenate([[0.0], np.cumsum(steps.length_m)])
    out = []
    skipped = 0
    for a, b in bounds:
        if bad_c[b] - bad_c[a]:
            skipped += 1
            continue
        out.append(
            Stretch(
                log.source,
                float(log.time_s[a]),
                float(log.time_s[b]),
                float(legs_c[b] - legs_c[a]),
                float(tq_c[b] - tq_c[a]),
                float(d_c[b] - d_c[a]),
                float(log.energy_j[b] - log.energy_j[a]),
            )
        )
    if skipped:
        notes.append(
            f"{log.source}: {skipped} stretch(es) cross ground the model cannot walk (too steep for the robot on "
            "its surface): left out"
        )
    return out, notes


def check_units(log: Log, steps: Steps, robot: RobotParams) -> None:
    """CalibrationError when the log's power cannot be in watts for this robot (module docstring)."""
    mean_w = float(log.energy_j[-1]) / log.duration_s
    per_kg = mean_w / robot.mass
    if per_kg > MAX_POWER_PER_KG:
        raise CalibrationError(
            f"{log.source}: the mean battery power {mean_w:.4g} W is {per_kg:.4g} W per kg of robot ({robot.mass:g} "
            f"kg), over the plausible {MAX_POWER_PER_KG:g} W/kg: is the power in mW (or the current in mA), not W?"
        )
    legs = float(np.sum(steps.legs_j[np.isfinite(steps.legs_j)]))
    drawn = float(log.energy_j[-1])
    if legs > 0 and drawn < MIN_BATTERY_OVER_LEGS * legs:
        raise CalibrationError(
            f"{log.source}: the battery energy {drawn:.4g} J is under {MIN_BATTERY_OVER_LEGS:g}x the model's leg work "
            f"along the track ({legs:.4g} J), which a drivetrain (efficiency <= 1) cannot do: is the power in kW "
            "(or W where mW were logged), or the robot file another robot's?"
        )


# ---- the fit -------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Parameter:
    """A parameter of the calibrated model: its value, its standard deviation, and whether it was fitted (else
    fixed at the robot file's value).

    Attributes
    ----------
    name : the robot file's name of the field (``idle_power_w``, ``efficiency``, ``resistance_ohm``,
        ``gearbox_efficiency``).
    value : the value, in the field's unit.
    sd : its standard deviation (0 when fixed).
    fitted : False when fixed at the robot file's value.
    at_bound : the fit stopped at a bound (efficiency 1, idle power or resistance 0): the sd is then the
        unconstrained one.
    """

    name: str
    value: float
    sd: float
    fitted: bool = True
    at_bound: bool = False


@dataclass(frozen=True)
class HeldOut:
    """One fold of the held-out check: fitted without ``held``, predicting it.

    Attributes
    ----------
    held : what was held out (a log's source, or "first/second half of stretches").
    n_stretches : the held-out stretches.
    r2 : R^2 of their predicted energies (nan with fewer than 2).
    relative_error : (predicted - measured) / measured of their total energy [-].
    error : why the fold could not be fitted, or None.
    """

    held: str
    n_stretches: int
    r2: float = math.nan
    relative_error: float = math.nan
    error: str | None = None

    def to_dict(self) -> dict:
        """The fold as JSON."""
        return {
            "held": self.held,
            "n_stretches": self.n_stretches,
            "r2": _num(self.r2),
            "relative_error": _num(self.relative_error),
            "error": self.error,
        }


def _num(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


@dataclass(frozen=True)
class _Design:
    """The linear problem: unknown names, columns of each stretch, what is moved to the measured side, bounds."""

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    fixed_inv_eta: float | None = None  # the motor with eta_g fixed: W / eta_g moved to the measured side

    def matrix(self, stretches: Sequence[Stretch]) -> tuple[np.ndarray, np.ndarray]:
        cols = {
            "inv_eta": [s.legs_j for s in stretches],
            "copper": [s.torque_sq for s in stretches],
            "idle": [s.duration_s for s in stretches],
        }
        A = np.column_stack([cols[n] for n in self.names]).astype(float)
        b = np.array([s.measured_j for s in stretches], dtype=float)
        if self.fixed_inv_eta is not None:
            b = b - self.fixed_inv_eta * np.array([s.legs_j for s in stretches])
        return A, b

    def predict(self, stretches: Sequence[Stretch], x: np.ndarray) -> np.ndarray:
        A, b = self.matrix(stretches)
        base = np.array([s.measured_j for s in stretches]) - b  # the fixed part
        return A @ x + base


_BOUNDS = {"inv_eta": (1.0, np.inf), "copper": (0.0, np.inf), "idle": (0.0, MAX_IDLE_POWER_W)}


def _design(names: Sequence[str], fixed_inv_eta: float | None = None) -> _Design:
    return _Design(
        tuple(names),
        tuple(_BOUNDS[n][0] for n in names),
        tuple(_BOUNDS[n][1] for n in names),
        fixed_inv_eta,
    )


def _condition(A: np.ndarray, w: np.ndarray) -> float:
    """The condition number of the weighted design matrix with unit-norm columns (inf when rank deficient)."""
    Aw = A * w[:, None]
    norms = np.linalg.norm(Aw, axis=0)
    if np.any(norms == 0):
        return math.inf
    s = np.linalg.svd(Aw / norms, compute_uv=False)
    return math.inf if s[-1] <= 0 else float(s[0] / s[-1])


def _solve(design: _Design, stretches: Sequence[Stretch]) -> tuple[np.ndarray, np.ndarray, float]:
    """(x, covariance, condition number) of the bounded weighted least squares on ``stretches``."""
    from scipy.optimize import lsq_linear

    A, b = design.matrix(stretches)
    n, p = A.shape
    if n < p + MIN_EXTRA_STRETCHES:
        raise CalibrationError(
            f"too few stretches to identify {p} parameter(s): {n}, need at least {p + MIN_EXTRA_STRETCHES} (longer "
            "or more logs, or a shorter stretch)"
        )
    w = 1.0 / np.sqrt(np.array([max(s.duration_s, 1e-9) for s in stretches]))
    cond = _condition(A, w)
    if not cond <= MAX_CONDITION:
        raise CalibrationError(
            f"too similar stretches to tell {', '.join(_LABEL[k] for k in design.names)} apart: the design "
            f"matrix's condition number is {cond:.4g} (> {MAX_CONDITION:g}); log runs that vary the ratio of leg "
            "work to time (pauses, slopes, other speeds)"
        )
    Aw, bw = A * w[:, None], b * w
    scale = np.linalg.norm(Aw, axis=0)
    lb = np.array(design.lower) * scale
    ub = np.array(design.upper) * scale
    res = lsq_linear(Aw / scale, bw, bounds=(lb, ub), method="bvls", tol=1e-12)
    x = res.x / scale
    r = bw - Aw @ x
    s2 = float(r @ r) / (n - p)
    cov = s2 * np.linalg.inv(Aw.T @ Aw)
    return x, cov, cond


_LABEL = {"inv_eta": "1/efficiency", "copper": "the copper-loss factor", "idle": "idle power"}


def _r2(measured: np.ndarray, predicted: np.ndarray) -> float:
    if measured.size < 2:
        return math.nan
    tss = float(np.sum((measured - measured.mean()) ** 2))
    return math.nan if tss == 0 else 1.0 - float(np.sum((measured - predicted) ** 2)) / tss


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` found: the calibrated electrical model, each parameter with its standard deviation,
    the fit's R^2, every stretch with its residual, the held-out check and the warnings.

    Attributes
    ----------
    electrical : the calibrated :class:`~hexcot.costmodel.ElectricalModel` (provenance says how it was fitted).
    parameters : the model's parameters (:class:`Parameter`), fitted or fixed.
    r2 : R^2 of the stretches' energies [-].
    stretches : the equations of the fit, with their predicted energies and residuals.
    held_out : the held-out check's folds.
    warnings : what was found in the logs and the fit (named, not fatal).
    condition_number : of the weighted design matrix with unit-norm columns.
    logs : the logs' sources.
    stretch_s : the stretch length asked for [s].
    """

    electrical: ElectricalModel
    parameters: tuple[Parameter, ...]
    r2: float
    stretches: tuple[Stretch, ...]
    held_out: tuple[HeldOut, ...]
    warnings: tuple[str, ...]
    condition_number: float
    logs: tuple[str, ...]
    stretch_s: float = STRETCH_S
    correlation: tuple[tuple[float, ...], ...] = ()
    """The parameters' correlation matrix (in the order of ``parameters``; identity rows for fixed ones), from the
    fit's covariance by the delta method: what :meth:`hexcot.planner.uncertainty.Uncertainty.from_calibration`
    samples jointly."""

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name``; KeyError naming the ones there are."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"no parameter {name!r}: {[p.name for p in self.parameters]}")

    @property
    def held_out_r2(self) -> float:
        """The mean of the held-out folds' R^2 (nan when no fold could be fitted)."""
        got = [f for f in self.held_out if f.error is None]
        return _num_nan(np.mean([f.r2 for f in got])) if got else math.nan

    def to_dict(self) -> dict:
        """The result as JSON: each parameter and ``<name>_sd`` (None when fixed), ``fixed`` (the parameters taken
        from the robot file), ``r2``, ``residuals_j``, ``stretches``, ``held_out``, ``warnings``, ``electrical``."""
        out: dict[str, Any] = {}
        for p in self.parameters:
            out[p.name] = p.value
            out[f"{p.name}_sd"] = p.sd if p.fitted else None
        out.update(
            {
                "fixed": [p.name for p in self.parameters if not p.fitted],
                "at_bound": [p.name for p in self.parameters if p.at_bound],
                "r2": _num(self.r2),
                "n_stretches": len(self.stretches),
                "stretch_s": self.stretch_s,
                "condition_number": self.condition_number,
                "residuals_j": [s.residual_j for s in self.stretches],
                "held_out": [f.to_dict() for f in self.held_out],
                "warnings": list(self.warnings),
                "logs": list(self.logs),
                "electrical": self.electrical.to_dict(),
                "correlation": {
                    "parameters": [p.name for p in self.parameters],
                    "matrix": [list(row) for row in self.correlation] or None,
                },
                "stretches": [s.to_dict() for s in self.stretches],
            }
        )
        return out

    def robot_file(self, params: RobotParams, *, name: str | None = None, description: str = "") -> dict:
        """The calibrated robot file, in the wrapped form :func:`~hexcot.costmodel.catalog.parse_robot_json`
        reads: ``{"name"?, "description", "params", "electrical"}``."""
        out: dict[str, Any] = {}
        if name:
            out["name"] = name
        out["description"] = description
        out["params"] = params.to_dict()
        out["electrical"] = self.electrical.to_dict()
        out["uncertainty"] = self.uncertainty()
        return out

    def uncertainty(self) -> dict:
        """The fitted parameters' uncertainty as a robot file carries it: ``<name>_sd`` of each fitted parameter
        and their ``correlation`` (what ``--samples`` with that robot file draws,
        :meth:`hexcot.planner.uncertainty.Uncertainty.from_calibration`)."""
        out: dict[str, Any] = {f"{p.name}_sd": p.sd for p in self.parameters if p.fitted}
        fitted = [i for i, p in enumerate(self.parameters) if p.fitted]
        if self.correlation:
            out["correlation"] = {
                "parameters": [self.parameters[i].name for i in fitted],
                "matrix": [[self.correlation[i][j] for j in fitted] for i in fitted],
            }
        return out


def _num_nan(v: Any) -> float:
    return float(v) if np.isfinite(v) else math.nan


def calibrate(
    logs: Sequence[tuple[Log, Terrain]],
    *,
    table: CotTable,
    robot: RobotParams | None = None,
    electrical: ElectricalModel | None = None,
    stretch_s: float = STRETCH_S,
    surface: Surface | None = None,
    fix_gearbox_efficiency: bool | None = None,
    date: str | None = None,
) -> Calibration:
    """Fit the electrical model to logged runs (module docstring).

    Parameters
    ----------
    logs : (log, its terrain) pairs (:func:`read_log`; a terrain per log).
    table : the robot's COT table.
    robot : the robot's parameters (default: the table's).
    electrical : the robot file's model, or None. With a DC motor (``motor``) the fit is of the motor's winding
        resistance (through the copper-loss factor R / (N eta_g k_t)^2, k_t and N from the file), its gearbox
        efficiency and the idle power; else of a scalar ``efficiency`` and the idle power. Its regeneration
        setting is kept; the logs are priced without regeneration.
    stretch_s : the stretch length [s] (:func:`stretch_bounds`).
    surface : one surface for every cell (default: the terrains' own layers, else the planner's default).
    fix_gearbox_efficiency : a motor model only: keep the file's ``gearbox_efficiency`` (True), fit it (False),
        or (None) fit it unless the leg work and the copper term are too alike across the stretches to tell apart
        (condition number over :data:`MAX_CONDITION`), then fix it and say so in the warnings.
    date : the date the provenance gives (default: today, UTC, ISO).

    Returns
    -------
    Calibration

    Raises
    ------
    CalibrationError naming the log and what is wrong with it, or why the parameters cannot be identified.
    """
    if not logs:
        raise CalibrationError("'logs' must hold at least one (log, terrain) pair")
    if not (isinstance(stretch_s, (int, float)) and math.isfinite(stretch_s) and stretch_s > 0):
        raise CalibrationError(f"'stretch_s' must be a number > 0 [s]: {stretch_s!r}")
    robot = table.robot if robot is None else robot
    motor = electrical.motor if electrical is not None else None
    if motor is not None and not hasattr(table, "torque_sq"):
        raise CalibrationError(
            "a motor model's copper losses need the COT table's torque-squared integrals, which this hexcot's table "
            "does not have: calibrate a scalar 'efficiency' instead (an electrical model without 'motor')"
        )
    shared_by = None if motor is None else motor.shared_by
    warnings: list[str] = []
    stretches: list[Stretch] = []
    for log, terrain in logs:
        warnings.extend(log.warnings)
        steps = track_steps(log, terrain, table, robot=robot, shared_by=shared_by, surface=surface)
        if steps.torque_sq is not None and not np.all(np.isfinite(steps.torque_sq[np.isfinite(steps.legs_j)])):
            raise CalibrationError(
                "the COT table has no torque-squared integrals on these planes (a table built before they were "
                "stored): rebuild it, or calibrate a scalar 'efficiency'"
            )
        check_units(log, steps, robot)
        ratio = steps.speed_ratio()
        if ratio > MAX_SPEED_RATIO:
            warnings.append(
                f"{log.source}: the logged track moves {ratio:.3g}x faster than the robot walks (the model's time for "
                f"its moving steps over their logged time, over {MAX_SPEED_RATIO:g}): position noise (smooth the "
                "track) or positions in the wrong unit; the leg work along it is overestimated"
            )
        jitter = track_jitter(log, terrain)
        if jitter > MAX_JITTER:
            warnings.append(
                f"{log.source}: the logged track is {jitter:.3g}x longer at its own rate than sampled every "
                f"{JITTER_STEP_S:g} s (over {MAX_JITTER:g}): position noise, each jitter priced as walking; the leg "
                "work along it is overestimated (smooth the track first)"
            )
        got, notes = log_stretches(log, steps, stretch_s)
        warnings.extend(notes)
        stretches.extend(got)
    names = ("inv_eta", "copper", "idle") if motor is not None else ("inv_eta", "idle")
    design = _design(names)
    fixed_eta = None
    if motor is not None and fix_gearbox_efficiency:
        fixed_eta = motor.gearbox_efficiency
    elif motor is not None and fix_gearbox_efficiency is None and len(stretches) >= len(names):
        A, _ = design.matrix(stretches)
        cond = _condition(A, 1.0 / np.sqrt(np.maximum([s.duration_s for s in stretches], 1e-9)))
        if not cond <= MAX_CONDITION:
            fixed_eta = motor.gearbox_efficiency
            warnings.append(
                f"gearbox_efficiency fixed at the robot file's {fixed_eta:g}: the stretches cannot tell 1/efficiency, "
                f"the copper term and idle power apart (condition number {cond:.4g} > {MAX_CONDITION:g}), so only "
                "the resistance and the idle power are fitted"
            )
    if fixed_eta is not None:
        design = _design(("copper", "idle"), 1.0 / fixed_eta)
    x, cov, cond = _solve(design, stretches)
    if cond > WARN_CONDITION:
        warnings.append(
            f"the stretches barely tell the parameters apart (condition number {cond:.4g} > {WARN_CONDITION:g}): "
            "their standard deviations are large"
        )
    predicted = design.predict(stretches, x)
    fitted = tuple(replace(s, predicted_j=float(p)) for s, p in zip(stretches, predicted, strict=True))
    measured = np.array([s.measured_j for s in stretches])
    r2 = _r2(measured, predicted)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    value = dict(zip(design.names, x.tolist(), strict=True))
    sds = dict(zip(design.names, sd.tolist(), strict=True))
    at = {
        n: bool(abs(v - lo) <= 1e-9 * max(1.0, abs(lo))) for n, v, lo in zip(design.names, x, design.lower, strict=True)
    }
    params: list[Parameter] = [Parameter("idle_power_w", value["idle"], sds["idle"], at_bound=at["idle"])]
    if motor is None:
        inv = value["inv_eta"]
        params.append(Parameter("efficiency", 1.0 / inv, sds["inv_eta"] / inv**2, at_bound=at["inv_eta"]))
    else:
        nk = (motor.gear_ratio * motor.torque_constant_nm_per_a) ** 2
        i = design.names.index("copper")
        if fixed_eta is None:
            inv = value["inv_eta"]
            j = design.names.index("inv_eta")
            c = value["copper"]
            # R = c (N k_t)^2 / inv^2: the delta method with the covariance of (inv, c)
            grad = np.zeros(len(design.names))
            grad[i] = nk / inv**2
            grad[j] = -2.0 * c * nk / inv**3
            r_sd = float(np.sqrt(max(grad @ cov @ grad, 0.0)))
            eta = Parameter("gearbox_efficiency", 1.0 / inv, sds["inv_eta"] / inv**2, at_bound=at["inv_eta"])
        else:
            inv = 1.0 / fixed_eta
            r_sd = sds["copper"] * nk / inv**2
            eta = Parameter("gearbox_efficiency", fixed_eta, 0.0, fitted=False)
        params.append(Parameter("resistance_ohm", value["copper"] * nk / inv**2, r_sd, at_bound=at["copper"]))
        params.append(eta)
    for p in params:
        if p.at_bound:
            warnings.append(
                f"'{p.name}' stopped at its bound ({p.value:g}): "
                + (
                    "the logs' energy is below the model's leg work over efficiency 1 (the COT table overestimates "
                    "this robot's work, or the power under-reads)"
                    if p.name.endswith("efficiency")
                    else "the logs show none; its sd is the unconstrained fit's"
                )
            )
    if value["idle"] > 0 and value["idle"] / robot.mass > MAX_POWER_PER_KG:
        raise CalibrationError(
            f"the fitted idle power {value['idle']:.4g} W is {value['idle'] / robot.mass:.4g} W per kg of robot, over "
            f"the plausible {MAX_POWER_PER_KG:g} W/kg: is the power in mW, not W?"
        )
    sources = tuple(dict.fromkeys(log.source for log, _ in logs))
    model = _model(electrical, params, sources, date, r2, len(stretches))
    held = _held_out(design, fitted, sources)
    corr = _correlation(design.names, value, cov, params, motor)
    return Calibration(model, tuple(params), r2, fitted, held, tuple(warnings), cond, sources, float(stretch_s), corr)


def _correlation(names, value, cov, params, motor) -> tuple[tuple[float, ...], ...]:
    """The correlation matrix of the reported ``params`` (their order), by the delta method from the fit's
    covariance of ``names``: idle power as fitted; efficiency (or a motor's gearbox efficiency) 1 / inv_eta; a
    motor's resistance c (N k_t)^2 / inv_eta^2. A fixed parameter is uncorrelated (its row and column of the
    identity)."""
    k = len(names)
    inv = value.get("inv_eta")
    nk = 0.0 if motor is None else (motor.gear_ratio * motor.torque_constant_nm_per_a) ** 2
    rows = []
    for p in params:
        g = np.zeros(k)
        if p.fitted:
            if p.name == "idle_power_w":
                g[names.index("idle")] = 1.0
            elif p.name in ("efficiency", "gearbox_efficiency") and inv is not None:
                g[names.index("inv_eta")] = -1.0 / inv**2
            elif p.name == "resistance_ohm":
                eta = next(q.value for q in params if q.name == "gearbox_efficiency")  # fitted (1 / inv) or fixed
                g[names.index("copper")] = nk * eta**2
                if inv is not None:
                    g[names.index("inv_eta")] = -2.0 * value["copper"] * nk / inv**3
        rows.append(g)
    J = np.array(rows)
    c = J @ cov @ J.T
    sd = np.sqrt(np.maximum(np.diag(c), 0.0))
    out = np.eye(len(params))
    ok = sd > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        r = c / np.outer(sd, sd)
    out[np.ix_(ok, ok)] = np.clip(r[np.ix_(ok, ok)], -1.0, 1.0)
    np.fill_diagonal(out, 1.0)
    return tuple(tuple(float(v) for v in row) for row in out)


def _model(
    prior: ElectricalModel | None, params: Sequence[Parameter], sources: Sequence[str], date: str | None, r2: float,
    n: int,
) -> ElectricalModel:  # fmt: skip
    """The calibrated model: the prior's other values and provenance, the fitted ones with theirs."""
    day = date or _dt.datetime.now(_dt.UTC).date().isoformat()
    files = ", ".join(Path(s).name for s in sources)
    if len(files) > 200:
        files = f"{len(sources)} logs ({files[:150]}...)"
    how = f"calibrated by hexcot calibrate on {files} ({day})"
    by = {p.name: p for p in params}
    prov = dict(prior.provenance) if prior is not None else {}

    def note(p: Parameter, unit: str) -> str:
        return f"{how}: sd {p.sd:.3g}{unit}, R^2 {r2:.4f} over {n} stretches"

    prov["idle_power_w"] = note(by["idle_power_w"], " W")
    motor = prior.motor if prior is not None else None
    regen = prior.regen_efficiency if prior is not None else None
    if motor is None:
        prov["efficiency"] = note(by["efficiency"], "")
        return ElectricalModel(
            idle_power_w=by["idle_power_w"].value,
            efficiency=min(by["efficiency"].value, 1.0),
            regen_efficiency=regen,
            provenance=tuple(prov.items()),
        )
    prov["motor.resistance_ohm"] = note(by["resistance_ohm"], " ohm")
    eta = by["gearbox_efficiency"]
    if eta.fitted:
        prov["motor.gearbox_efficiency"] = note(eta, "")
    new_motor = Motor(
        resistance_ohm=by["resistance_ohm"].value,
        torque_constant_nm_per_a=motor.torque_constant_nm_per_a,
        gear_ratio=motor.gear_ratio,
        gearbox_efficiency=min(eta.value, 1.0),
        shared_by=motor.shared_by,
    )
    return ElectricalModel(
        idle_power_w=by["idle_power_w"].value, motor=new_motor, regen_efficiency=regen, provenance=tuple(prov.items())
    )


def _held_out(design: _Design, stretches: Sequence[Stretch], sources: Sequence[str]) -> tuple[HeldOut, ...]:
    """Leave one log out (or, with one log, each half of its stretches), fit on the rest, predict it."""
    if len(sources) > 1:
        folds = [(s, [k for k, st in enumerate(stretches) if st.log == s]) for s in sources]
    else:
        half = len(stretches) // 2
        folds = [
            ("first half of the stretches", list(range(half))),
            ("second half of the stretches", list(range(half, len(stretches)))),
        ]
    out = []
    for label, held in folds:
        keep = set(held)
        train = [s for k, s in enumerate(stretches) if k not in keep]
        test = [stretches[k] for k in held]
        if not test:
            out.append(HeldOut(label, 0, error="no stretches"))
            continue
        try:
            x, _, _ = _solve(design, train)
        except CalibrationError as exc:
            out.append(HeldOut(label, len(test), error=str(exc)))
            continue
        pred = design.predict(test, x)
        meas = np.array([s.measured_j for s in test])
        rel = float((pred.sum() - meas.sum()) / meas.sum()) if meas.sum() != 0 else math.nan
        out.append(HeldOut(label, len(test), _r2(meas, pred), rel))
    return tuple(out)


# ---- writing the calibrated robot file ----------------------------------------------------------------------------


def write_robot_file(
    path: str | Path, calibration: Calibration, params: RobotParams, *, name: str | None = None, description: str = ""
) -> Path:
    """Write :meth:`Calibration.robot_file` to ``path`` atomically (JSON, indented); the path written."""
    import json

    from hexcot.costmodel.util import atomic_write_text

    data = calibration.robot_file(params, name=name, description=description)
    return atomic_write_text(path, json.dumps(data, indent=2) + "\n")


# ---- synthetic logs: a known robot walking a track ------------------------------------------------------------------


def synthetic_log(
    terrain: Terrain,
    waypoints: Sequence[tuple[float, float]],
    *,
    table: CotTable,
    electrical: ElectricalModel,
    robot: RobotParams | None = None,
    duration_s: float = 600.0,
    rate_hz: float = 10.0,
    pause_s: float = 5.0,
    noise_w: float = 0.0,
    seed: int = 0,
    name: str = "synthetic",
    surface: Surface | None = None,
) -> Log:
    """A log of a known robot: it walks the polyline ``waypoints`` (map x, y [m]) back and forth at the model's
    speed on each plane (fine steps of a quarter cell), pausing at each waypoint for a random time uniform in
    [0, 2 ``pause_s``] (the pauses are what tell idle power from leg work), for ``duration_s``, logged at
    ``rate_hz``. Its power is what ``electrical`` draws along the logged track (:func:`track_steps`, so the fit's
    model is the generator's: what the fit is checked for is the regression, its uncertainty and the readers),
    each sample the power of the step it starts, plus seeded Gaussian noise of sd ``noise_w`` [W].
    CalibrationError when the polyline crosses ground the robot cannot walk."""
    rng = np.random.default_rng(seed)
    robot = table.robot if robot is None else robot
    pts = np.asarray(waypoints, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 2:
        raise CalibrationError(f"'waypoints' must be two or more (x, y) points [m]: {waypoints!r}"[:300])
    if not (rate_hz > 0 and duration_s > 0):
        raise CalibrationError(f"'rate_hz' and 'duration_s' must be > 0: {rate_hz!r}, {duration_s!r}")
    h = 0.25 * min(terrain.dx, terrain.dy)
    # One pass out and back along the polyline, in fine steps; times from the model's speeds
    loop = np.concatenate([pts, pts[-2::-1]])
    xs, ys, stop = [loop[0, 0]], [loop[0, 1]], []
    for a, b in zip(loop[:-1], loop[1:], strict=True):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / h)))
        f = np.arange(1, n + 1) / n
        xs.extend((a[0] + f * (b[0] - a[0])).tolist())
        ys.extend((a[1] + f * (b[1] - a[1])).tolist())
        stop.append(len(xs) - 1)
    fx, fy = np.array(xs), np.array(ys)
    probe = Log(name, np.arange(fx.size, dtype=float), fx, fy, np.zeros(fx.size))
    _check_on_terrain(probe, terrain, fx, fy)
    fr, fc = _fractional(terrain, fx, fy)
    z = _heights(terrain, fr, fc)
    run, rise = np.hypot(np.diff(fx), np.diff(fy)), np.diff(z)
    from .graph import DEFAULT_SURFACE

    cls, surfaces = surface_classes(terrain, surface, DEFAULT_SURFACE)
    H, W = terrain.shape
    k = cls[np.clip(np.rint(fr[1:]).astype(int), 0, H - 1), np.clip(np.rint(fc[1:]).astype(int), 0, W - 1)]
    k = np.where(k < 0, 0, k)
    mu = np.array([s.mu for s in surfaces])[k]
    ks = np.array([s.k_s for s in surfaces])[k]
    ok = run > 0
    dur = np.zeros(run.size)
    _, dur[ok] = TableEdgeCost(table, robot)(run[ok], rise[ok], mu[ok], ks[ok])
    if not np.all(np.isfinite(dur)):
        raise CalibrationError(f"{name}: the waypoints' polyline crosses ground the robot cannot walk")
    # Knots: (time, position) with the pauses; repeated passes until duration_s
    t_k, x_k, y_k = [0.0], [fx[0]], [fy[0]]
    t = 0.0
    stops = set(stop)
    while t < duration_s:
        for i in range(run.size):
            t += dur[i]
            t_k.append(t)
            x_k.append(fx[i + 1])
            y_k.append(fy[i + 1])
            if i + 1 in stops:
                t += float(rng.uniform(0.0, 2.0 * pause_s))
                t_k.append(t)
                x_k.append(fx[i + 1])
                y_k.append(fy[i + 1])
            if t >= duration_s:
                break
    ts = np.arange(0.0, duration_s, 1.0 / rate_hz)
    tk = np.array(t_k)
    keep = np.concatenate([[True], np.diff(tk) > 0])  # a zero-length pause leaves a repeated knot
    x = np.interp(ts, tk[keep], np.array(x_k)[keep])
    y = np.interp(ts, tk[keep], np.array(y_k)[keep])
    clean = Log(name, ts, x, y, np.zeros(ts.size))
    steps = track_steps(
        clean, terrain, table, robot=robot, shared_by=None if electrical.motor is None else electrical.motor.shared_by,
        surface=surface,
    )  # fmt: skip
    e = electrical.battery_j(
        steps.legs_j, steps.duration_s, torque_sq=0.0 if steps.torque_sq is None else steps.torque_sq
    )
    p = e / steps.duration_s
    power = (
        np.concatenate([p, p[-1:]]) + rng.normal(0.0, noise_w, ts.size) if noise_w > 0 else np.concatenate([p, p[-1:]])
    )
    return log_from_arrays(name, ts, x, y, power_w=power)


def write_csv(
    log: Log, path: str | Path, *, battery: str = "power_w", voltage_v: float = 7.4, crs: str | None = None
) -> Path:
    """Write a log as CSV (atomically): ``time_s``, ``x_m``, ``y_m`` (``lon``, ``lat`` when ``crs`` names the map
    coordinates' CRS), and ``battery``: ``"power_w"``, ``"voltage_current"`` (``voltage_v`` and the current it
    takes, positive discharging) or ``"energy_j"`` (cumulative)."""
    from hexcot.costmodel.util import atomic_write_text

    cols: dict[str, Any] = {"time_s": log.time_s}
    if crs is None:
        cols["x_m"], cols["y_m"] = log.x, log.y
    else:
        from rasterio.warp import transform

        from .crs import WGS84

        lon, lat = transform(crs, WGS84, log.x.tolist(), log.y.tolist())
        cols["lon"], cols["lat"] = np.asarray(lon), np.asarray(lat)
    power: Any = log.power_w
    if battery in ("power_w", "voltage_current") and power is None:
        raise CalibrationError(f"{log.source}: the log has no power samples to write as {battery!r}")
    if battery == "power_w":
        cols["power_w"] = power
    elif battery == "voltage_current":
        cols["voltage_v"] = np.full(log.time_s.size, voltage_v)
        cols["current_a"] = power / voltage_v
    elif battery == "energy_j":
        cols["energy_j"] = log.energy_j
    else:
        raise CalibrationError(f"'battery' must be 'power_w', 'voltage_current' or 'energy_j': {battery!r}")
    names = list(cols)
    lines = [",".join(names)]
    data = np.column_stack([cols[n] for n in names])
    lines.extend(",".join(f"{v:.12g}" for v in row) for row in data)
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_bag(
    log: Log,
    path: str | Path,
    *,
    voltage_v: float = 7.4,
    pose: str = "odometry",
    battery_topic: str = "/battery_state",
    pose_topic: str | None = None,
    start_ns: int = 1_700_000_000 * 10**9,
    battery_every: int = 1,
    frame_id: str = "map",
) -> Path:
    """Write a log as a ROS 2 bag (rosbags; sqlite3 storage, version 8) at the folder ``path``:
    ``sensor_msgs/msg/BatteryState`` at ``voltage_v`` with the current negative when discharging (the ROS
    convention), and the positions as ``nav_msgs/msg/Odometry`` (``pose="odometry"``, topic ``/odom``) or
    ``geometry_msgs/msg/PoseStamped`` (``"pose"``, topic ``/pose``), stamped ``start_ns`` + the log's times; a
    BatteryState every ``battery_every`` samples (a battery monitor slower than the pose); headers in ``frame_id``."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    if log.power_w is None:
        raise CalibrationError(f"{log.source}: the log has no power samples to write as a BatteryState")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Pose, Point, Quat = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    kind = {"odometry": BAG_POSES[0], "pose": BAG_POSES[1]}.get(pose)
    if kind is None:
        raise CalibrationError(f"'pose' must be 'odometry' or 'pose': {pose!r}")
    topic = pose_topic or ("/odom" if pose == "odometry" else "/pose")
    Battery = T[BAG_BATTERY]
    with Writer(Path(path), version=8) as writer:
        bconn = writer.add_connection(battery_topic, BAG_BATTERY, typestore=ts)
        pconn = writer.add_connection(topic, kind, typestore=ts)
        for k in range(log.time_s.size):
            ns = start_ns + int(round(log.time_s[k] * 1e9))
            header = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id)
            msg = Battery(
                header=header, voltage=voltage_v, temperature=math.nan, current=-float(log.power_w[k]) / voltage_v,
                charge=math.nan, capacity=math.nan, design_capacity=math.nan, percentage=math.nan,
                power_supply_status=2, power_supply_health=0, power_supply_technology=0, present=True,
                cell_voltage=np.zeros(0, dtype=np.float32), cell_temperature=np.zeros(0, dtype=np.float32),
                location="", serial_number="",
            )  # fmt: skip
            if k % battery_every == 0:
                writer.write(bconn, ns, ts.serialize_cdr(msg, BAG_BATTERY))
            p = Pose(
                position=Point(x=float(log.x[k]), y=float(log.y[k]), z=0.0),
                orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
            )
            if pose == "odometry":
                PwC, TwC, Twist, Vec = (
                    T["geometry_msgs/msg/PoseWithCovariance"], T["geometry_msgs/msg/TwistWithCovariance"],
                    T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/Vector3"],
                )  # fmt: skip
                zero = Vec(x=0.0, y=0.0, z=0.0)
                out = T[kind](
                    header=header, child_frame_id="base_link", pose=PwC(pose=p, covariance=np.zeros(36)),
                    twist=TwC(twist=Twist(linear=zero, angular=zero), covariance=np.zeros(36)),
                )  # fmt: skip
            else:
                out = T[kind](header=header, pose=p)
            writer.write(pconn, ns, ts.serialize_cdr(out, kind))
    return Path(path)


# ---- a plot of predicted against measured energy -------------------------------------------------------------------


def plot_calibration(calibration: Calibration) -> Figure:
    """Predicted against measured energy of every stretch, one colour per log, with the line of equality (a
    :class:`matplotlib.figure.Figure` on the Agg canvas: no pyplot, the caller's backend left alone)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for source in calibration.logs:
        pts = [s for s in calibration.stretches if s.log == source]
        ax.plot([s.measured_j for s in pts], [s.predicted_j for s in pts], "o", ms=3, label=Path(source).name)
    lo = min(min(s.measured_j, s.predicted_j) for s in calibration.stretches)
    hi = max(max(s.measured_j, s.predicted_j) for s in calibration.stretches)
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
    ax.set_xlabel("measured battery energy of a stretch [J]")
    ax.set_ylabel("predicted [J]")
    ax.set_title(f"calibration: R^2 {calibration.r2:.4f}, {len(calibration.stretches)} stretches", fontsize=9)
    if len(calibration.logs) <= 10:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


__all__ = [
    "Calibration",
    "HeldOut",
    "Log",
    "Parameter",
    "Steps",
    "Stretch",
    "calibrate",
    "log_from_arrays",
    "log_stretches",
    "plot_calibration",
    "read_bag_log",
    "read_csv_log",
    "read_log",
    "stretch_bounds",
    "synthetic_log",
    "track_jitter",
    "track_steps",
    "write_bag",
    "write_csv",
    "write_robot_file",
    "check_units",
]
