"""Rigid-leg model (Sec. III-IV): closed-form thrust, torque and critical slope; quasi-static speed; balance."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.costmodel.rigid import simulate_rigid, thrust_rigid, tip_speed, torque_rigid

ROBOT = RobotParams()
W = ROBOT.leg_rate
L0 = ROBOT.leg_length


def test_thrust_from_rest_is_mu_n_cos_alpha():
    # At v = 0 the foot slides straight back at w L0 in the leg's tangential direction: eq. (12) -> mu N cos a.
    alpha = np.linspace(-math.pi / 6, math.pi / 6, 7)
    f = thrust_rigid(0.0, W, alpha, leg_length=L0, mu=0.5, normal_force=2.0)
    np.testing.assert_allclose(f, 0.5 * 2.0 * np.cos(alpha), rtol=1e-12)


def test_torque_from_rest_is_mu_fn_l0_and_sign_change_above_tip_speed():
    t = torque_rigid(0.0, W, 0.3, leg_length=L0, mu=0.5, normal_force=1.0)
    assert t == pytest.approx(0.5 * 1.0 * L0, rel=1e-12)
    # The torque changes sign where v cos(alpha) = w L0: the body outruns the legs (braking).
    v_switch = W * L0 / math.cos(0.3)
    assert torque_rigid(0.99 * v_switch, W, 0.3, leg_length=L0, mu=0.5, normal_force=1.0) > 0
    assert torque_rigid(1.01 * v_switch, W, 0.3, leg_length=L0, mu=0.5, normal_force=1.0) < 0


def test_tip_speed_is_the_norm_of_eq_10():
    v, a = 0.3, 0.2
    expected = math.hypot(v - W * L0 * math.cos(a), W * L0 * math.sin(a))
    assert tip_speed(v, W, a, L0) == pytest.approx(expected, rel=1e-9)


def test_energy_balance_is_exact_to_integration_tolerance():
    r = simulate_rigid(ROBOT, Surface(), 0.2)
    assert r.converged and r.feasible
    assert r.balance_error < 1e-9 and r.balance_error_max < 1e-9
    assert r.elastic_j == 0.0


def test_steady_speed_matches_quasi_static_balance_at_high_frequency():
    # Independent cross-check: at high frequency the speed ripple within a step is small, so the steady speed
    # solves  integral over the sweep of thrust(v, alpha) d(alpha) = m g sin(lambda) * alpha_step.
    robot = RobotParams(freq=40.0)
    slope, mu = 0.2, 0.5
    n = robot.mass * G * math.cos(slope)
    w = robot.leg_rate

    def mean_net(v):
        f = quad(
            lambda a: thrust_rigid(v, w, a, leg_length=L0, mu=mu, normal_force=n),
            robot.alpha_0,
            robot.alpha_0 + robot.alpha_step,
        )[0]
        return f / robot.alpha_step - robot.mass * G * math.sin(slope)

    v_qs = brentq(mean_net, 1e-6, w * L0)
    r = simulate_rigid(robot, Surface(mu=mu), slope)
    # Tolerance: the ripple (~mu g t_step) is not zero at 40 Hz; it biases the mean by well under 1 %.
    assert r.speed_mps == pytest.approx(v_qs, rel=5e-3)


def test_critical_slope_closed_form():
    # As v -> 0 the mean thrust is mu m g cos(l) <cos a> with <cos a> = sin(a_s/2)/(a_s/2): the robot advances
    # iff tan(lambda) < mu sin(a_s/2)/(a_s/2)  (0.4454 rad for the paper's robot on mu = 0.5).
    mu = 0.5
    half = ROBOT.alpha_step / 2
    lam_c = math.atan(mu * math.sin(half) / half)
    assert lam_c == pytest.approx(0.4454, abs=1e-4)
    assert simulate_rigid(ROBOT, Surface(mu=mu), lam_c - 0.01).feasible
    below = simulate_rigid(ROBOT, Surface(mu=mu), lam_c + 0.01)
    assert not below.feasible and math.isinf(below.cot) and below.status == "stalled"


def test_cot_is_frequency_independent():
    # Paper Sec. V.C: COT practically independent of the actuation frequency.
    cots = [simulate_rigid(RobotParams(freq=f), Surface(), 0.2).cot for f in (5.0, 10.0, 20.0)]
    assert max(cots) / min(cots) - 1 < 0.01


def test_cot_of_climbing_has_interior_optimum_near_paper_value():
    slopes = np.arange(0.1, 0.44, 0.02)
    coc = np.array([simulate_rigid(ROBOT, Surface(), s).coc for s in slopes])
    best = slopes[np.argmin(coc)]
    assert 0.24 <= best <= 0.34  # the paper: 0.3
    assert coc[0] > coc.min() and coc[-1] > coc.min()


def test_downhill_braking_makes_regeneration_matter():
    r = simulate_rigid(ROBOT, Surface(), -0.2)
    assert r.feasible
    assert r.cot < 0 < r.cot_no_regen  # braking motors could give energy back; a battery that cannot pays 0
    up = simulate_rigid(ROBOT, Surface(), 0.2)
    assert up.cot_no_regen == pytest.approx(up.cot, rel=1e-12)  # no negative motor power climbing


def test_runaway_downhill_is_infeasible():
    # Beyond tan(lambda) = mu the feet cannot hold the robot: it accelerates without bound.
    r = simulate_rigid(ROBOT, Surface(mu=0.5), -0.6)
    assert not r.feasible and r.status == "runaway" and math.isinf(r.cot)
