"""The compliant-leg sliding-spring-leg model (Sec. II, eqs. 4-8, 23-28): public, validated entry points.

The physics and the time loop live in :mod:`costmodel._kernels` (compiled with numba); this module checks input,
packs parameters, and turns ledgers into :class:`~costmodel.energy.SteadyState` results.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from . import _kernels as K
from .energy import SteadyState, summarise
from .errors import ParameterError
from .params import RobotParams, Surface
from .util import check_number


@dataclass(frozen=True)
class SimOptions:
    """Numerical settings of a run from rest to steady state.

    Parameters
    ----------
    n_sub : Time steps per step (per tripod stance). The default keeps the energy-balance error of a steady
        cycle below 1e-4 for the paper's robot (see tests/costmodel/test_compliant.py, which checks that it
        converges as n_sub grows).
    tol : Steady state when the cycle-mean speed changes by at most this (relative) between cycles.
    min_cycles : Cycles run before steady state is tested.
    max_cycles : Cap on the cycles run; a run that hits it is reported ``converged=False``.
    runaway_factor : A cycle-mean speed above this many nominal speeds means the robot cannot hold its line
        (downhill beyond the friction limit): infeasible.
    heading_hold : Hold the heading at zero with an ideal steering torque that does no work (the default: a
        planned route assumes the robot is steered along it). False lets the yaw integrate the legs' moment,
        eq. (8), as in the paper; that heading is unstable on slopes (docs/model.md, item 13).
    """

    n_sub: int = 200
    tol: float = 1e-4
    min_cycles: int = 3
    max_cycles: int = 200
    runaway_factor: float = 5.0
    heading_hold: bool = True

    def __post_init__(self):
        for name in ("n_sub", "min_cycles", "max_cycles"):
            check_number(name, getattr(self, name), error=ParameterError, integer=True, ge=1)
        if not isinstance(self.heading_hold, bool):
            raise ParameterError(f"'heading_hold' must be a bool: {self.heading_hold!r}")
        for name in ("tol", "runaway_factor"):
            check_number(name, getattr(self, name), error=ParameterError, gt=0)

    def to_dict(self) -> dict:
        """The options as a dict."""
        return asdict(self)


DEFAULT_OPTIONS = SimOptions()


def check_slope(slope) -> float:
    """The slope as a float, or ParameterError naming 'slope' when it is not a finite angle in (-pi/2, pi/2)."""
    if isinstance(slope, bool) or not isinstance(slope, (int, float, np.floating, np.integer)):
        raise ParameterError(f"'slope' must be a number [rad]: {slope!r}")
    slope = float(slope)
    if not (math.isfinite(slope) and abs(slope) < math.pi / 2):
        raise ParameterError(f"'slope' must be finite and within (-pi/2, pi/2) rad: {slope!r}")
    return slope


def wrap_course(course: float) -> float:
    """A course [rad] of any finite value as the same direction in [-pi, pi] (angles wrap: 2 pi + c is c; a
    value within rounding of pi, such as the typed 3.1416, stays within rounding of pi, on one side or the other).

    >>> wrap_course(2 * math.pi + 0.5), wrap_course(-0.5)
    (0.5, -0.5)
    """
    return math.remainder(float(course), 2.0 * math.pi)


@dataclass(frozen=True)
class Plane:
    """The ground the robot walks on: a plane of inclination ``incline`` [rad] (>= 0, its steepest slope) walked
    on a course ``course`` [rad] measured on the map from the uphill fall line: 0 straight up, pi/2 level across
    (the uphill side on the robot's right), pi straight down; -c is the mirror image of c.

    The along-path slope is atan(tan(incline) cos(course)) and the cross-slope atan(tan(incline) sin(course)).
    In the plane itself the course makes the angle :attr:`course_in_plane` with the fall line (the two agree on
    the fall line and straight across).
    """

    incline: float = 0.0
    course: float = 0.0

    def __post_init__(self):
        inc = check_number("incline", self.incline, error=ParameterError, ge=0, lt=math.pi / 2, unit="rad")
        c = wrap_course(check_number("course", self.course, error=ParameterError, unit="rad"))
        object.__setattr__(self, "incline", inc)
        object.__setattr__(self, "course", c)

    @classmethod
    def from_slope(cls, slope: float) -> Plane:
        """The fall line of a 1-D slope: lambda >= 0 uphill (course 0), < 0 downhill (course pi)."""
        slope = check_slope(slope)
        return cls(abs(slope), 0.0 if slope >= 0 else math.pi)

    @property
    def on_fall_line(self) -> bool:
        """Straight up or down (or level ground): no cross-slope."""
        return self.incline == 0.0 or self.course in (0.0, math.pi, -math.pi)

    @property
    def course_in_plane(self) -> float:
        """The course's angle to the fall line measured in the inclined plane. [rad]"""
        if self.on_fall_line:
            return self.course
        return math.atan2(math.sin(self.course) * math.cos(self.incline), math.cos(self.course))

    @property
    def along_slope(self) -> float:
        """The along-path slope lambda = atan(tan(incline) cos(course)), positive uphill. [rad]"""
        if self.on_fall_line:
            return self.incline if abs(self.course) < 1.0 else -self.incline
        if abs(abs(self.course) - math.pi / 2) < 1e-12:  # level across: cos(pi/2) is 6e-17, not 0
            return 0.0
        return math.atan(math.tan(self.incline) * math.cos(self.course))

    @property
    def cross_slope(self) -> float:
        """The roll, atan(tan(incline) sin(course)) (> 0: uphill on the robot's right). [rad]"""
        if self.on_fall_line:
            return 0.0
        return math.atan(math.tan(self.incline) * math.sin(self.course))

    def gravity_components(self) -> tuple[float, float, float]:
        """(sin(incline) cos(c'), sin(incline) sin(c'), cos(incline)) with c' the course in the plane: gravity's
        in-plane share along the course and across it, and its normal share. Exactly (sin lambda, 0, cos lambda)
        on the fall line (the 1-D model's numbers)."""
        if self.on_fall_line:
            lam = self.along_slope
            return math.sin(lam), 0.0, math.cos(lam)
        c = self.course_in_plane
        return math.sin(self.incline) * math.cos(c), math.sin(self.incline) * math.sin(c), math.cos(self.incline)


def plane_of(slope=None, incline=None, course=None) -> Plane:
    """The :class:`Plane` of a call that gives either a 1-D ``slope`` or an ``incline`` (and ``course``)."""
    if slope is not None and (incline is not None or course is not None):
        raise ParameterError("give 'slope' (the 1-D model: course 0 up, pi down) or 'incline' and 'course', not both")
    if incline is None:
        if course is not None:
            raise ParameterError(f"'course' needs 'incline' [rad]: course = {course!r}")
        return Plane.from_slope(0.2 if slope is None else slope)
    return Plane(incline, 0.0 if course is None else course)


def pack_params(
    robot: RobotParams,
    surface: Surface,
    slope: float | Plane,
    heading_hold: bool = True,
    *,
    motor_quantities: bool = True,
) -> np.ndarray:
    """One row of the kernel's parameter array (columns hexcot.costmodel._kernels.P_*); ``slope`` a 1-D slope
    [rad] or a :class:`Plane`. ``motor_quantities=False`` skips the ledger's motor columns (NaN; the baseline of
    benchmarks/bench_table.py: every other number is the same bits)."""
    plane = slope if isinstance(slope, Plane) else Plane.from_slope(slope)
    sin_along, sin_lat, cos_inc = plane.gravity_components()
    row = np.empty(K.N_PARAMS)
    row[K.P_HOLD] = 1.0 if heading_hold else 0.0
    row[K.P_MOTOR] = 1.0 if motor_quantities else 0.0
    row[K.P_MASS] = robot.mass
    row[K.P_INERTIA] = robot.inertia
    row[K.P_KL] = robot.k_l
    row[K.P_KR] = robot.k_r
    row[K.P_L0] = robot.leg_length
    row[K.P_A0] = robot.alpha_0
    row[K.P_ASTEP] = robot.alpha_step
    row[K.P_WIDTH] = robot.width
    row[K.P_FREQ] = robot.freq
    row[K.P_HIPSP] = robot.hip_spacing
    row[K.P_MU] = surface.mu
    row[K.P_KS] = surface.k_s
    row[K.P_SIN_ALONG] = sin_along
    row[K.P_SIN_LAT] = sin_lat
    row[K.P_COS_INC] = cos_inc
    row[K.P_COMH] = robot.com_height
    row[K.P_HEADING] = 0.0
    return row


@dataclass(frozen=True)
class Trace:
    """Per-time-step history of a compliant run (for figures): columns costmodel._kernels.T_*.

    ``data[:, T_TORQUE0 + i]`` is the motor torque of leg i+1 [N m] (0 in swing); anchors are NaN in swing.
    """

    data: np.ndarray

    def column(self, index: int) -> np.ndarray:
        """One column of the recorded state, over time."""
        return self.data[:, index]

    @property
    def time(self) -> np.ndarray:
        """The recorded times. [s]"""
        return self.data[:, K.T_TIME]

    def torque(self, leg: int) -> np.ndarray:
        """Motor torque of leg ``leg`` (1..6) in the alpha sense. [N m]"""
        return self.data[:, K.T_TORQUE0 + leg - 1]

    def anchor(self, leg: int) -> np.ndarray:
        """World (x, y) of leg ``leg``'s foot, NaN while it swings. [m] (shape n x 2)"""
        return self.data[:, [K.T_ANCHOR_X0 + leg - 1, K.T_ANCHOR_Y0 + leg - 1]]


SLIDE_TEST_SECONDS = 3.0
"""How long a standing tripod is simulated to find whether the feet can hold the robot (:func:`infeasible_reason`)."""
SLIDE_BAND = 0.1
"""Within this relative distance of tan(incline) = mu the standing tripod is simulated; outside it the Coulomb
bound gives the same answer without simulating (:func:`infeasible_reason`)."""


def simulate(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float | None = None,
    *,
    incline: float | None = None,
    course: float | None = None,
    options: SimOptions = DEFAULT_OPTIONS,
) -> SteadyState:
    """Run the compliant-leg model (the SSL model of Sec. II) from rest to steady state.

    Parameters
    ----------
    robot : The robot; default the paper's (``RobotParams()``).
    surface : The ground; default ``Surface(mu=0.5, k_s=100)``.
    slope : Inclination lambda of the 1-D model, positive uphill (course 0 up, pi down); default 0.2. [rad]
    incline, course : Instead of ``slope``: the plane's inclination (>= 0) and the course on it, 0 straight up,
        pi/2 level across, pi straight down (:class:`Plane`). [rad]
    options : Numerical settings.

    Returns
    -------
    SteadyState: speed along the course, COT, COC, the crab angle and the energy ledger; COT is inf when the
    robot cannot walk there, and ``reason`` says why ("stalls", "slides" or "tips"). :func:`simulate_trace` also
    returns the time series.
    """
    return _simulate(robot, surface, plane_of(slope, incline, course), options, 0)[0]


def simulate_trace(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float | None = None,
    *,
    incline: float | None = None,
    course: float | None = None,
    cycles: int,
    options: SimOptions = DEFAULT_OPTIONS,
) -> tuple[SteadyState, Trace]:
    """:func:`simulate`, plus a :class:`Trace` of the first ``cycles`` gait cycles (>= 1; the run then lasts at
    least that many cycles, even if it reaches steady state sooner)."""
    cycles = int(check_number("cycles", cycles, error=ParameterError, integer=True, ge=1))
    result, trace = _simulate(robot, surface, plane_of(slope, incline, course), options, cycles)
    assert trace is not None
    return result, trace


def infeasible_reason(params: np.ndarray, status: int, options: SimOptions = DEFAULT_OPTIONS) -> str:
    """Why a run that did not reach a steady state on its course failed, in the order the physics gives way:
    "slides" (a standing tripod cannot hold the robot on the plane: simulated, see
    :func:`hexcot.costmodel._kernels.slides`), then "tips" (at the heading of its steady state a foot's load
    would be negative, or, where the run found no steady state, standing on its course), else "stalls" (it cannot
    advance on the course)."""
    # The standing test decides near the friction limit. Farther than SLIDE_BAND from it, the feet's Coulomb
    # capacity mu m g cos(incline) against the weight's pull m g sin(incline) decides alike (the simulated test
    # agrees there: tests/costmodel/test_plane.py), and the table build saves most of its standing tests.
    tan_incline = math.hypot(params[K.P_SIN_ALONG], params[K.P_SIN_LAT]) / params[K.P_COS_INC]
    mu = params[K.P_MU]
    tips = status == K.ST_TIPS or K.min_foot_load(params, K.LEGS, K.TRIPODS, 0.0) < 0.0
    if tan_incline > (1.0 + SLIDE_BAND) * mu:
        return "slides"
    near = tan_incline >= (1.0 - SLIDE_BAND) * mu
    if near and K.slides(params, K.LEGS, K.TRIPODS, options.n_sub, SLIDE_TEST_SECONDS):
        return "slides"
    return "tips" if tips else "stalls"


def simulate_fixed_heading(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    *,
    incline: float,
    course: float,
    heading: float,
    options: SimOptions = DEFAULT_OPTIONS,
) -> tuple[SteadyState, float]:
    """The steady state at a heading held fixed at ``heading`` [rad] (the crab, from the course) without correcting
    the course, and its settled drift angle [rad] (the angle of a cycle's displacement to the course; > 0 to the
    left). The reference the crab solver is tested against: the steady heading is the root of the drift angle.
    ``SteadyState.feasible`` says whether a steady gait exists at that heading (drift or not)."""
    robot = RobotParams() if robot is None else robot
    surface = Surface() if surface is None else surface
    plane = Plane(incline, course)
    heading = check_number("heading", heading, error=ParameterError, unit="rad")
    p = pack_params(robot, surface, plane, True)
    p[K.P_HOLD] = 2.0
    p[K.P_HEADING] = heading
    ledger = np.zeros((2 * options.max_cycles, K.N_LEDGER))
    n, status, _ = K.run_one(
        p, K.LEGS, K.TRIPODS, options.n_sub, options.min_cycles, options.max_cycles, options.tol,
        options.runaway_factor * robot.nominal_speed, ledger, np.zeros((0, K.N_TRACE)),
    )  # fmt: skip
    result = summarise_run(robot, surface, plane, p, ledger, n, status, options)
    last = ledger[max(n - 2, 0) : n].sum(axis=0)
    drift = math.atan2(last[K.L_DRIFT], last[K.L_DISTANCE]) if last[K.L_DISTANCE] > 0 else math.nan
    return result, drift


def _simulate(robot, surface, plane: Plane, options: SimOptions, trace_cycles: int) -> tuple[SteadyState, Trace | None]:
    robot = RobotParams() if robot is None else robot
    surface = Surface() if surface is None else surface
    if trace_cycles > options.min_cycles:
        options = replace(options, min_cycles=int(trace_cycles))
    p = pack_params(robot, surface, plane, options.heading_hold)
    ledger = np.zeros((2 * options.max_cycles, K.N_LEDGER))
    trace = np.zeros((2 * options.n_sub * max(int(trace_cycles), 0), K.N_TRACE))
    n, status, rows = K.run_one(
        p,
        K.LEGS,
        K.TRIPODS,
        options.n_sub,
        options.min_cycles,
        options.max_cycles,
        options.tol,
        options.runaway_factor * robot.nominal_speed,
        ledger,
        trace,
    )
    result = summarise_run(robot, surface, plane, p, ledger, n, status, options)
    return result, (Trace(trace[:rows].copy()) if trace_cycles > 0 else None)


def summarise_run(
    robot: RobotParams,
    surface: Surface,
    plane: Plane,
    params: np.ndarray,
    ledger: np.ndarray,
    n_steps: int,
    status: int,
    options: SimOptions = DEFAULT_OPTIONS,
) -> SteadyState:
    """The SteadyState of one compliant run (its kernel ``params`` row, ledger and status), with the reason
    when it is infeasible."""
    result = summarise(
        "compliant", robot, surface, plane.along_slope, ledger, n_steps, status,
        incline=plane.incline, course=plane.course,
    )  # fmt: skip
    if not result.feasible:
        result = replace(result, reason=infeasible_reason(params, status, options))
    return result


@dataclass(frozen=True)
class BatchResult:
    """Raw results of :func:`simulate_batch`: per-set ledgers (sets x steps x N_LEDGER), steps run and status."""

    ledgers: np.ndarray
    steps: np.ndarray
    status: np.ndarray


def simulate_batch(params: np.ndarray, *, options: SimOptions = DEFAULT_OPTIONS, parallel: bool = True) -> BatchResult:
    """Run many parameter sets (rows of :func:`pack_params`) in one compiled call.

    ``parallel=True`` spreads the rows over numba's threads (static split); ``parallel=False`` runs them on the
    calling thread without holding the GIL, for callers that schedule chunks on their own thread pool.
    The runaway speed is ``options.runaway_factor`` times the smallest nominal speed among the rows.
    """
    params = np.ascontiguousarray(params, dtype=float)
    if params.ndim != 2 or params.shape[1] != K.N_PARAMS:
        raise ParameterError(f"'params' must have shape (n, {K.N_PARAMS}): {params.shape}")
    if not np.all(np.isfinite(params)):
        raise ParameterError("'params' must be finite")
    n = params.shape[0]
    ledgers = np.zeros((n, 2 * options.max_cycles, K.N_LEDGER))
    steps = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    nominal = 2.0 * params[:, K.P_FREQ] * params[:, K.P_ASTEP] * params[:, K.P_L0]
    # One runaway bound for the batch (the kernel takes a scalar): the smallest row's, conservative.
    runaway = options.runaway_factor * float(nominal.min()) if n else 1.0
    kernel = K.run_batch if parallel else K.run_batch_serial
    kernel(
        params,
        K.LEGS,
        K.TRIPODS,
        options.n_sub,
        options.min_cycles,
        options.max_cycles,
        options.tol,
        runaway,
        ledgers,
        steps,
        status,
    )
    return BatchResult(ledgers, steps, status)
