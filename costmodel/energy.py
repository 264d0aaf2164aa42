"""Energy ledgers and steady-state results shared by the rigid and compliant models (eqs. 1, 15-22, 23-28).

Both models record one row per step (one tripod stance) in a ledger whose columns are listed in
:data:`LEDGER_COLUMNS`; :func:`summarise` turns a ledger into a :class:`SteadyState`.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._kernels import (
    L_DISTANCE,
    L_ELASTIC,
    L_GRAVITY,
    L_INPUT,
    L_INPUT_POS,
    L_INPUT_POS_LEG,
    L_KINETIC,
    L_SLIDING,
    L_SLIDING_LAT,
    L_TAU2_LEG,
    L_TAU2_SHARED,
    L_YAW_END,
    ST_CAP,
    ST_CONVERGED,
    ST_COURSE,
    ST_RUNAWAY,
    ST_STALLED,
    ST_TIPS,
)
from .params import REASONS as REASONS  # re-exported: SteadyState.reason is one of them
from .params import G, RobotParams, Surface
from .util import finite_or_none

LEDGER_COLUMNS = (
    "input_j",
    "input_no_regen_j",
    "sliding_j",
    "gravity_j",
    "kinetic_j",
    "elastic_j",
    "distance_m",
    "speed_end_mps",
    "yaw_end_rad",
    "drift_m",
    "sliding_lateral_j",
    "input_pos_leg_j",
    "tau2_leg",
    "tau2_shared",
)
"""Names of the ledger columns, in order (costmodel._kernels.L_*). The last three are the motor quantities, per
step: ``input_pos_leg_j`` the sum over the stance legs of each leg's positive motor work (a motor per leg, no
regeneration) [J]; ``tau2_leg`` the sum over the stance legs of the integral of the leg's torque squared, and
``tau2_shared`` the integral of the stance legs' summed torque squared (a motor shared by the tripod, or by the
whole robot: the same, as the massless swing legs carry no torque) [N^2 m^2 s]. NaN in the rigid model's ledger."""

MIN_SPEED_FRACTION = 0.02
"""A steady gait of the compliant model slower along its course than this share of the nominal speed (8.4 mm/s
for the paper's robot) is a creep, infeasible ("stalls"; docs/model.md, item 11). Model ssl-5 needed only a
positive speed; in its shipped tables the slowest feasible points walk at 4.9 % (grid) and 2.9 % (critical
inclines) of the nominal speed. The rigid ODE keeps a positive speed (its critical slope is the closed form's)."""

STATUS_NAMES = {
    ST_CONVERGED: "converged",
    ST_CAP: "cycle cap reached",
    ST_STALLED: "stalled",
    ST_RUNAWAY: "runaway",
    ST_TIPS: "tips",
    ST_COURSE: "cannot hold the course",
}
# REASONS (why a run is infeasible) lives in params, which table.py reads without the simulator's numba kernels.


def balance_error(ledger_rows: np.ndarray) -> np.ndarray:
    """Relative energy-balance error |W_in - (sliding + gravity + kinetic + elastic)| / |W_in| per row. [-]"""
    rows = np.atleast_2d(ledger_rows)
    out = rows[:, L_SLIDING] + rows[:, L_GRAVITY] + rows[:, L_KINETIC] + rows[:, L_ELASTIC]
    w_in = rows[:, L_INPUT]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(w_in - out) / np.abs(w_in)


def cost_of_transport(work: float, mass: float, distance: float) -> float:
    """COT = W / (m g d), eq. (1); inf when the robot does not advance (d <= 0). [-]"""
    if not distance > 0:
        return math.inf
    return work / (mass * G * distance)


def cost_of_climbing(work: float, mass: float, distance: float, slope: float) -> float:
    """COC = W / (m g d sin(lambda)), eq. (22); inf when no height is gained (d <= 0 or slope <= 0). [-]"""
    if not distance > 0 or not slope > 0:
        return math.inf
    return work / (mass * G * distance * math.sin(slope))


@dataclass(frozen=True)
class SteadyState:
    """Steady-state locomotion of one robot on one surface and plane, from a run that started at rest.

    Energies are for the last (steady) cycle, two steps, in J. ``ledger`` holds every step from rest
    (columns :data:`LEDGER_COLUMNS`). ``feasible`` is False when the robot cannot advance on its course (stalled:
    mean speed <= 0, e.g. beyond the critical slope; runaway downhill; no steady state within the cycle cap; or
    the course cannot be held), its feet cannot hold it on the plane, or it tips; ``reason`` then says which of
    :data:`REASONS`, and COT and COC are inf.

    ``slope`` is the along-path slope lambda, atan(tan(incline) cos(course)) [rad]; ``incline`` and ``course``
    the plane and the course on it (docs/model.md); ``crab`` the heading offset the robot holds to stay on its
    course (0 on the fall line) [rad]; ``speed_mps`` the speed along the course; ``sliding_lateral_j`` the part of
    ``sliding_j`` done across the course (``sliding_along_j`` the rest).

    The motor quantities, over the same steady cycle as the COT (docs/model.md, "Motor quantities in the table"):
    ``cot_no_regen_leg`` the positive motor work of one motor per leg over m g d [-] (``cot_no_regen`` is that of a
    motor shared by the tripod or the robot); ``tau2_leg_per_m`` the sum over legs of the integral of the leg's
    torque squared, and ``tau2_shared_per_m`` the integral of the summed stance torque squared, each divided by the
    distance d walked [N^2 m^2 s / m]. inf where the run is infeasible, NaN from the rigid model (not integrated).
    """

    model: str
    robot: RobotParams
    surface: Surface
    slope: float
    feasible: bool
    converged: bool
    status: str
    cycles: int
    speed_mps: float
    cot: float
    cot_no_regen: float
    coc: float
    input_j: float
    input_no_regen_j: float
    sliding_j: float
    gravity_j: float
    kinetic_j: float
    elastic_j: float
    distance_m: float
    balance_error: float
    balance_error_max: float
    ledger: np.ndarray
    incline: float = 0.0
    course: float = 0.0
    crab: float = 0.0
    sliding_lateral_j: float = 0.0
    reason: str | None = None
    cot_no_regen_leg: float = math.nan
    tau2_leg_per_m: float = math.nan
    tau2_shared_per_m: float = math.nan

    @property
    def sliding_along_j(self) -> float:
        """The part of the sliding work done along the course. [J]"""
        return self.sliding_j - self.sliding_lateral_j

    @property
    def fractions(self) -> dict[str, float]:
        """Share of the steady-cycle input taken by each output (sliding, gravity, elastic, kinetic). [-]"""
        w = self.input_j
        if not (w > 0 and math.isfinite(w)):
            return {k: math.nan for k in ("sliding", "gravity", "elastic", "kinetic")}
        return {
            "sliding": self.sliding_j / w,
            "gravity": self.gravity_j / w,
            "elastic": self.elastic_j / w,
            "kinetic": self.kinetic_j / w,
        }

    def to_dict(self) -> dict:
        """JSON-able summary (no ledger); non-finite numbers become None (JSON has no inf)."""
        num = finite_or_none

        return {
            "model": self.model,
            "slope_rad": self.slope,
            "incline_rad": self.incline,
            "course_rad": self.course,
            "mu": self.surface.mu,
            "k_s_n_per_m": self.surface.k_s,
            "freq_hz": self.robot.freq,
            "feasible": self.feasible,
            "reason": self.reason,
            "converged": self.converged,
            "status": self.status,
            "cycles": self.cycles,
            "speed_mps": num(self.speed_mps),
            "crab_rad": num(self.crab),
            "cot": num(self.cot),
            "cot_no_regen": num(self.cot_no_regen),
            "cot_no_regen_leg": num(self.cot_no_regen_leg),
            "tau2_leg_n2m2s_per_m": num(self.tau2_leg_per_m),
            "tau2_shared_n2m2s_per_m": num(self.tau2_shared_per_m),
            "coc": num(self.coc),
            "input_j": num(self.input_j),
            "input_no_regen_j": num(self.input_no_regen_j),
            "sliding_j": num(self.sliding_j),
            "sliding_along_j": num(self.sliding_along_j),
            "sliding_lateral_j": num(self.sliding_lateral_j),
            "gravity_j": num(self.gravity_j),
            "kinetic_j": num(self.kinetic_j),
            "elastic_j": num(self.elastic_j),
            "distance_m": num(self.distance_m),
            "balance_error": num(self.balance_error),
            "balance_error_max": num(self.balance_error_max),
            "fractions": {k: num(v) for k, v in self.fractions.items()},
        }


def summarise(
    model: str,
    robot: RobotParams,
    surface: Surface,
    slope: float,
    ledger: np.ndarray,
    n_steps: int,
    status: int,
    *,
    incline: float | None = None,
    course: float = 0.0,
    reason: str | None = None,
) -> SteadyState:
    """Build the SteadyState of a run from its ledger (the first ``n_steps`` rows) and exit status.

    ``slope`` is the along-path slope (for the COC); ``incline`` and ``course`` the plane (default: the fall line
    of ``slope``); ``reason`` why an infeasible run is infeasible (default "stalls", or "tips").
    """
    led = np.array(ledger[:n_steps], dtype=float)
    n_cycles = n_steps // 2
    last = led[2 * n_cycles - 2 : 2 * n_cycles].sum(axis=0)
    distance = last[L_DISTANCE]
    speed = distance * robot.freq  # two steps last 1/f_c
    # No steady state within the cycle cap (e.g. still accelerating downhill) is not a usable operating point, nor
    # is a creep (model ssl-6): near the limit of a course walked up or across, the crab turns the robot up the fall
    # line and its speed along the course falls to zero, its COT without bound.
    # The rigid ODE holds no course (the fall line only) and keeps the paper's limit, a positive speed.
    feasible = status == ST_CONVERGED and speed > 0
    if model == "compliant":
        feasible = feasible and speed >= MIN_SPEED_FRACTION * robot.nominal_speed
    if feasible:
        cot = cost_of_transport(last[L_INPUT], robot.mass, distance)
        cot_nr = cost_of_transport(last[L_INPUT_POS], robot.mass, distance)
        coc = cost_of_climbing(last[L_INPUT], robot.mass, distance, slope)
        cot_leg = cost_of_transport(last[L_INPUT_POS_LEG], robot.mass, distance)
        tau2_leg = float(last[L_TAU2_LEG]) / distance
        tau2_shared = float(last[L_TAU2_SHARED]) / distance
        reason = None
    else:
        cot = cot_nr = coc = cot_leg = tau2_leg = tau2_shared = math.inf
        reason = reason or ("tips" if status == ST_TIPS else "stalls")
    errs = balance_error(led)
    if incline is None:
        incline, course = abs(float(slope)), (0.0 if slope >= 0 else math.pi)
    crab = float(led[n_steps - 1, L_YAW_END]) if n_steps else 0.0
    return SteadyState(
        model=model,
        robot=robot,
        surface=surface,
        slope=float(slope),
        feasible=bool(feasible),
        converged=status == ST_CONVERGED,
        status=STATUS_NAMES[status],
        cycles=n_cycles,
        speed_mps=float(speed),
        cot=cot,
        cot_no_regen=cot_nr,
        coc=coc,
        input_j=float(last[L_INPUT]),
        input_no_regen_j=float(last[L_INPUT_POS]),
        sliding_j=float(last[L_SLIDING]),
        gravity_j=float(last[L_GRAVITY]),
        kinetic_j=float(last[L_KINETIC]),
        elastic_j=float(last[L_ELASTIC]),
        distance_m=float(distance),
        balance_error=float(balance_error(last)[0]) if n_steps else math.nan,
        # NaN when no step has a defined error (a run that never moved: nothing to balance), without numpy's warning
        balance_error_max=float(np.nanmax(errs)) if np.any(~np.isnan(errs)) else math.nan,
        ledger=led,
        incline=float(incline),
        course=float(course),
        crab=crab,
        sliding_lateral_j=float(last[L_SLIDING_LAT]),
        reason=reason,
        cot_no_regen_leg=float(cot_leg),
        tau2_leg_per_m=tau2_leg,
        tau2_shared_per_m=tau2_shared,
    )
