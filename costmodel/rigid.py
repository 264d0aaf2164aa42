"""The rigid-leg model (Sec. III-IV): thrust (12), the ODE (13), motor torque (16), integrated with scipy.

With rigid legs and ground every stance foot slides, and by the tripod's symmetry (loads 1/4, 1/2, 1/4, all three
legs at the same angle) the lateral forces and the yaw moment cancel: the body moves straight, one degree of
freedom. All three legs of the stance tripod share the angle alpha(t) = alpha_0 + leg_rate t within a step.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from . import _kernels as K
from .compliant import DEFAULT_OPTIONS, SimOptions, check_slope
from .energy import SteadyState, summarise
from .errors import ParameterError
from .params import G, RobotParams, Surface
from .util import check_number

# Regularisation of |v_tip| in (12) and (16): the Coulomb force is undefined when a foot is exactly at rest,
# which the rigid model only meets at isolated instants. Relative to the nominal tip speed.
_V_EPS = 1e-7


def tip_speed(v_body, leg_rate, leg_angle, leg_length) -> Any:  # floats or arrays, as given
    """Speed of a rigid foot over the ground, the norm of eq. (10). [m/s]

    Parameters
    ----------
    v_body : Forward speed of the body. [m/s]
    leg_rate : Angular speed of the leg about its hip. [rad/s]
    leg_angle : Leg angle alpha from the lateral direction, positive backward. [rad]
    leg_length : Leg length L0. [m]
    """
    wl = leg_rate * leg_length
    # (v - wl cos a)^2 + (wl sin a)^2: the expanded form of (10) cancels badly when the foot nearly stops.
    return np.sqrt((v_body - wl * np.cos(leg_angle)) ** 2 + (wl * np.sin(leg_angle)) ** 2 + (_V_EPS * wl) ** 2)


def thrust_rigid(
    v_body: float | np.ndarray,
    leg_rate: float | np.ndarray,
    leg_angle: float | np.ndarray,
    *,
    leg_length: float,
    mu: float,
    normal_force: float | np.ndarray,
) -> Any:
    """Forward friction thrust of a stance tripod with rigid legs, eq. (12). [N]

    ``normal_force`` is the tripod's total normal load [N] (m g cos(lambda) on a slope; the paper writes m g).
    """
    wl = leg_rate * leg_length
    return -mu * normal_force * (v_body - wl * np.cos(leg_angle)) / tip_speed(v_body, leg_rate, leg_angle, leg_length)


def torque_rigid(
    v_body: float | np.ndarray,
    leg_rate: float | np.ndarray,
    leg_angle: float | np.ndarray,
    *,
    leg_length: float,
    mu: float,
    normal_force: float | np.ndarray,
) -> Any:
    """Motor torque of one rigid leg carrying ``normal_force`` [N], eq. (16), in the alpha sense. [N m]

    Eq. (16) as printed lacks the moment arm; this is the moment of the friction force about the hip,
    T = -(L_leg x f)_z = mu F_n L0 (leg_rate L0 - v cos(alpha)) / |v_tip|, the same for left and right legs.
    """
    wl = leg_rate * leg_length
    v = tip_speed(v_body, leg_rate, leg_angle, leg_length)
    return mu * normal_force * leg_length * (wl - v_body * np.cos(leg_angle)) / v


def _step_rhs(robot: RobotParams, surface: Surface, slope: float):
    """Right-hand side of (13) plus the energy integrals over one step; state (v, x, W_in, W_pos, W_slide)."""
    m = robot.mass
    rate = robot.leg_rate
    L0 = robot.leg_length
    n_total = m * G * math.cos(slope)
    f_ext = -m * G * math.sin(slope)
    mu = surface.mu

    def rhs(t, s):
        v = s[0]
        alpha = robot.alpha_0 + rate * t
        thrust = thrust_rigid(v, rate, alpha, leg_length=L0, mu=mu, normal_force=n_total)
        power = torque_rigid(v, rate, alpha, leg_length=L0, mu=mu, normal_force=n_total) * rate
        slide = mu * n_total * tip_speed(v, rate, alpha, L0)
        return [(thrust + f_ext) / m, v, power, max(power, 0.0), slide]

    return rhs


def simulate_rigid(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float = 0.2,
    *,
    options: SimOptions = DEFAULT_OPTIONS,
    rtol: float = 1e-10,
) -> SteadyState:
    """Integrate the rigid-leg ODE (13) from rest to steady state, step by step (the thrust jumps at touchdown).

    Same result type and steady-state rule as :func:`hexcot.costmodel.compliant.simulate`; ``elastic_j`` is 0.
    ``options.n_sub`` is unused (scipy chooses its steps to ``rtol``); ``options.heading_hold`` is moot (the
    rigid body moves straight by symmetry). :func:`simulate_rigid_trace` also returns the time series.
    """
    return _simulate_rigid(robot, surface, slope, options, rtol, 0)[0]


def simulate_rigid_trace(
    robot: RobotParams | None = None,
    surface: Surface | None = None,
    slope: float = 0.2,
    *,
    cycles: int,
    options: SimOptions = DEFAULT_OPTIONS,
    rtol: float = 1e-10,
) -> tuple[SteadyState, dict[str, np.ndarray]]:
    """:func:`simulate_rigid`, plus a dict of arrays ``time``, ``speed``, ``torque_outer`` (legs 1, 2, 5, 6) and
    ``torque_centre`` (3, 4) over the first ``cycles`` gait cycles (>= 1; the run then lasts at least that many),
    sampled at ``options.n_sub`` points per step."""
    cycles = int(check_number("cycles", cycles, error=ParameterError, integer=True, ge=1))
    result, trace = _simulate_rigid(robot, surface, slope, options, rtol, cycles)
    assert trace is not None
    return result, trace


def _simulate_rigid(robot, surface, slope, options: SimOptions, rtol: float, trace_cycles: int):
    robot = RobotParams() if robot is None else robot
    surface = Surface() if surface is None else surface
    slope = check_slope(slope)
    if trace_cycles > options.min_cycles:
        options = replace(options, min_cycles=int(trace_cycles))
    rhs = _step_rhs(robot, surface, slope)
    t_step = robot.step_time
    m = robot.mass
    g_force = m * G * math.sin(slope)
    runaway = options.runaway_factor * robot.nominal_speed
    ledger = np.zeros((2 * options.max_cycles, K.N_LEDGER))
    v = 0.0
    status = K.ST_CAP
    prev = 0.0
    n_nonpos = 0
    n_steps = 0
    samples = []
    for step in range(2 * options.max_cycles):
        want_trace = step < 2 * trace_cycles
        t_eval = np.linspace(0.0, t_step, options.n_sub + 1)[1:] if want_trace else None
        y0 = [v, 0.0, 0.0, 0.0, 0.0]
        sol = solve_ivp(rhs, (0.0, t_step), y0, method="DOP853", rtol=rtol, atol=1e-14, t_eval=t_eval)
        if not sol.success:
            # A foot that stops at mid-stance (v = leg_rate L0 at alpha = 0, met at low frequencies) makes the
            # Coulomb force jump; the implicit Radau method steps through it.
            sol = solve_ivp(rhs, (0.0, t_step), y0, method="Radau", rtol=max(rtol, 1e-9), atol=1e-13, t_eval=t_eval)
        if not sol.success:  # pragma: no cover
            raise RuntimeError(f"rigid ODE failed at step {step}: {sol.message}")
        v1, dx, w_in, w_pos, w_slide = sol.y[:, -1]
        ledger[step] = 0.0
        ledger[step, K.L_INPUT] = w_in
        ledger[step, K.L_INPUT_POS] = w_pos
        ledger[step, K.L_SLIDING] = w_slide
        ledger[step, K.L_GRAVITY] = g_force * dx
        ledger[step, K.L_KINETIC] = 0.5 * m * (v1 * v1 - v * v)
        ledger[step, K.L_DISTANCE] = dx
        ledger[step, K.L_SPEED_END] = v1
        # The motor quantities are the compliant kernel's (per-leg torques); the rigid ODE does not integrate them.
        ledger[step, K.L_INPUT_POS_LEG] = ledger[step, K.L_TAU2_LEG] = ledger[step, K.L_TAU2_SHARED] = math.nan
        if want_trace:
            alpha = robot.alpha_0 + robot.leg_rate * sol.t
            n_total = m * G * math.cos(slope)
            tq = torque_rigid(
                sol.y[0], robot.leg_rate, alpha, leg_length=robot.leg_length, mu=surface.mu, normal_force=n_total
            )
            samples.append((step * t_step + sol.t, sol.y[0], 0.25 * tq, 0.5 * tq))
        v = v1
        n_steps = step + 1
        if step % 2 == 1:
            speed = (ledger[step, K.L_DISTANCE] + ledger[step - 1, K.L_DISTANCE]) * robot.freq
            cycles = n_steps // 2
            if speed > runaway:
                status = K.ST_RUNAWAY
                break
            if speed < -runaway:
                status = K.ST_STALLED
                break
            n_nonpos = n_nonpos + 1 if speed <= 0 else 0
            if n_nonpos >= 2:
                status = K.ST_STALLED
                break
            if cycles >= options.min_cycles and speed > 0 and abs(speed - prev) <= options.tol * abs(speed):
                status = K.ST_CONVERGED
                break
            prev = speed
    result = summarise("rigid", robot, surface, slope, ledger, n_steps, status)
    if trace_cycles <= 0:
        return result, None
    cat = [np.concatenate([s[i] for s in samples]) for i in range(4)]
    return result, {"time": cat[0], "speed": cat[1], "torque_outer": cat[2], "torque_centre": cat[3]}
