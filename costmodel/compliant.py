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


def pack_params(robot: RobotParams, surface: Surface, slope: float, heading_hold: bool = True) -> np.ndarray:
    """One row of the kernel's parameter array (columns costmodel._kernels.P_*)."""
    row = np.empty(K.N_PARAMS)
    row[K.P_HOLD] = 1.0 if heading_hold else 0.0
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
    row[K.P_SLOPE] = slope
    return row


@dataclass(frozen=True)
class Trace:
    """Per-time-step history of a compliant run (for figures): columns costmodel._kernels.T_*.

    ``data[:, T_TORQUE0 + i]`` is the motor torque of leg i+1 [N m] (0 in swing); anchors are NaN in swing.
    """

    data: np.ndarray

    def column(self, index: int) -> np.ndarray:
        return self.data[:, index]

    @property
    def time(self) -> np.ndarray:
        return self.data[:, K.T_TIME]

    def torque(self, leg: int) -> np.ndarray:
        """Motor torque of leg ``leg`` (1..6) in the alpha sense. [N m]"""
        return self.data[:, K.T_TORQUE0 + leg - 1]

    def anchor(self, leg: int) -> np.ndarray:
        """World (x, y) of leg ``leg``'s foot, NaN while it swings. [m] (shape n x 2)"""
        return self.data[:, [K.T_ANCHOR_X0 + leg - 1, K.T_ANCHOR_Y0 + leg - 1]]


def simulate(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float = 0.2,
    *,
    options: SimOptions = DEFAULT_OPTIONS,
) -> SteadyState:
    """Run the compliant-leg model (the SSL model of Sec. II) from rest to steady state.

    Parameters
    ----------
    robot : The robot; default the paper's (``RobotParams()``).
    surface : The ground; default ``Surface(mu=0.5, k_s=100)``.
    slope : Inclination lambda, positive uphill. [rad]
    options : Numerical settings.

    Returns
    -------
    SteadyState: speed, COT, COC and the energy ledger; COT is inf when the robot cannot advance.
    :func:`simulate_trace` also returns the time series.
    """
    return _simulate(robot, surface, slope, options, 0)[0]


def simulate_trace(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float = 0.2,
    *,
    cycles: int,
    options: SimOptions = DEFAULT_OPTIONS,
) -> tuple[SteadyState, Trace]:
    """:func:`simulate`, plus a :class:`Trace` of the first ``cycles`` gait cycles (>= 1; the run then lasts at
    least that many cycles, even if it reaches steady state sooner)."""
    cycles = int(check_number("cycles", cycles, error=ParameterError, integer=True, ge=1))
    result, trace = _simulate(robot, surface, slope, options, cycles)
    assert trace is not None
    return result, trace


def _simulate(robot, surface, slope, options: SimOptions, trace_cycles: int) -> tuple[SteadyState, Trace | None]:
    robot = RobotParams() if robot is None else robot
    surface = Surface() if surface is None else surface
    slope = check_slope(slope)
    if trace_cycles > options.min_cycles:
        options = replace(options, min_cycles=int(trace_cycles))
    p = pack_params(robot, surface, slope, options.heading_hold)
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
    result = summarise("compliant", robot, surface, slope, ledger, n, status)
    return result, (Trace(trace[:rows].copy()) if trace_cycles > 0 else None)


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
