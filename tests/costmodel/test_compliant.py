"""Compliant-leg SSL model: stick/slip projection, energy balance and its convergence, stiff limit vs the rigid
ODE, the paper's qualitative claims, infeasible slopes, and batch runs."""

import math

import numpy as np
import pytest
from fuzzing import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from hexcot.costmodel import _kernels as K
from hexcot.costmodel.compliant import SimOptions, pack_params, simulate, simulate_batch, simulate_trace
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import PAPER_MODE, RobotParams, Surface
from hexcot.costmodel.rigid import simulate_rigid, simulate_rigid_trace

PAPER = RobotParams(**PAPER_MODE)  # the paper's planar model (no load transfer): its claims are tested here
STIFF = 1000.0
STIFF_OPTIONS = SimOptions(n_sub=6000)


STIFF_ROBOT, STIFF_SURFACE = PAPER.stiffened(STIFF), Surface(0.5, 100.0 * STIFF)


def stiff_limit(slope):
    return simulate(STIFF_ROBOT, STIFF_SURFACE, slope, options=STIFF_OPTIONS)


@settings(max_examples=examples(200))
@given(
    fl=st.floats(-10, 10),
    fr=st.floats(-10, 10),
    ka=st.floats(0.1, 1e5),
    kb=st.floats(0.1, 1e5),
    fmax=st.floats(1e-3, 5),
)
def test_return_map_lands_on_the_friction_circle_with_slip_along_the_force(fl, fr, ka, kb, fmax):
    a, b = K._return_map(fl, fr, ka, kb, fmax)
    norm = math.hypot(fl, fr)
    if norm <= fmax:
        assert (a, b) == (fl, fr)  # sticking: the trial force stands
        return
    assert math.hypot(a, b) == pytest.approx(fmax, rel=1e-12)
    # Associated Coulomb slip: the anchor moves by K^-1 (f - f_trial), which must be antiparallel to f.
    sx, sy = (a - fl) / ka, (b - fr) / kb
    slip = math.hypot(sx, sy)
    if slip > 1e-12 * (norm / min(ka, kb)):
        cos = (sx * a + sy * b) / (slip * fmax)
        assert cos == pytest.approx(-1.0, abs=1e-9)


def test_energy_balance_from_rest_meets_the_paper_and_its_aim():
    r = simulate(PAPER, slope=0.2)
    assert r.converged and r.feasible
    assert r.balance_error_max < 5e-4  # the paper's aim of 0.05 %; its own simulation: 0.4 %
    assert r.balance_error < 5e-5


def test_energy_balance_converges_as_the_step_shrinks():
    errs = [simulate(PAPER, slope=0.2, options=SimOptions(n_sub=n)).balance_error for n in (50, 100, 200)]
    assert errs[0] > errs[1] > errs[2]
    # Velocity Verlet and the trapezoidal torque integral are second order: halving dt divides the error ~4x.
    assert errs[0] / errs[1] > 3 and errs[1] / errs[2] > 3


def test_without_slip_all_input_goes_to_springs_and_motion():
    # With a friction coefficient too high to slip, the sliding work is exactly zero and the balance still holds.
    r = simulate(PAPER, surface=Surface(mu=50.0, k_s=100.0), slope=0.0)
    assert r.feasible
    assert np.all(r.ledger[:, K.L_SLIDING] == 0.0)
    assert r.balance_error_max < 5e-4
    assert r.elastic_j > 0


def test_stiff_limit_agrees_with_rigid_ode_speed_and_cot():
    for slope in (0.0, 0.3):
        c = stiff_limit(slope)
        r = simulate_rigid(slope=slope)
        assert c.speed_mps == pytest.approx(r.speed_mps, rel=1e-3)
        # 2e-3, not tighter: on the level the body (0.409 m/s) nearly matches the tip speed (0.419 m/s), so the
        # feet almost stop at mid-stance and finite springs stick there briefly; at slope 0.3 they agree to 1e-5.
        assert c.cot == pytest.approx(r.cot, rel=2e-3)
        assert c.elastic_j / c.input_j < 1e-3  # stiff springs store next to nothing


def test_stiff_limit_torque_trace_matches_rigid_over_five_cycles():
    c, trace = simulate_trace(STIFF_ROBOT, STIFF_SURFACE, 0.2, options=STIFF_OPTIONS, cycles=5)
    r, rt = simulate_rigid_trace(slope=0.2, options=SimOptions(n_sub=STIFF_OPTIONS.n_sub), cycles=5)
    n_step = STIFF_OPTIONS.n_sub
    # Leg 1 is an outer leg of LT, in stance on even steps (0, 2, ...).
    rigid_leg1 = np.where((np.arange(rt["time"].size) // n_step) % 2 == 0, rt["torque_outer"], 0.0)
    comp_leg1 = trace.torque(1)
    np.testing.assert_allclose(trace.time, rt["time"], rtol=1e-12)
    # Tolerance: the springs load over ~1e-4 s after touchdown, so compare in the RMS sense.
    rms = np.sqrt(np.mean((comp_leg1 - rigid_leg1) ** 2)) / np.sqrt(np.mean(rigid_leg1**2))
    assert rms < 0.02
    # The first cycle's torque is larger than the steady cycles' (accelerating: more sliding, Fig. 3).
    first = comp_leg1[: n_step // 2].mean()
    later = comp_leg1[8 * n_step : 8 * n_step + n_step // 2].mean()
    assert first > later


def test_compliant_cot_below_rigid_on_small_slopes_above_on_large():
    # Paper Sec. V.B: compliant COT slightly lower than rigid for small slopes, substantially larger for large.
    assert simulate(PAPER, slope=0.1).cot < simulate_rigid(slope=0.1).cot
    assert simulate(PAPER, slope=0.35).cot > simulate_rigid(slope=0.35).cot


def test_elastic_losses_are_a_tenth_to_a_sixth_of_the_input():
    # Paper: elastic losses 10-15 % of the input; hexcot finds 14 % on the level and 10 % at slope 0.2.
    for slope, lo, hi in ((0.0, 0.10, 0.17), (0.2, 0.08, 0.15)):
        f = simulate(PAPER, slope=slope).fractions["elastic"]
        assert lo < f < hi


def test_cot_nearly_independent_of_frequency():
    cots = [simulate(RobotParams(freq=f, **PAPER_MODE), slope=0.2).cot for f in (5.0, 10.0, 20.0)]
    assert max(cots) / min(cots) - 1 < 0.06


def test_steady_speed_about_nominal_on_level_ground():
    r = simulate(PAPER, slope=0.0)
    assert r.speed_mps == pytest.approx(0.4, rel=0.03)  # the paper: roughly 0.4 m/s
    assert np.abs(r.ledger[:, K.L_YAW_END]).max() < 0.05  # alternating tripods keep it straight


def test_infeasible_slopes():
    up = simulate(PAPER, slope=0.5)
    assert not up.feasible and up.status == "stalled" and math.isinf(up.cot) and math.isinf(up.coc)
    down = simulate(PAPER, slope=-0.6)
    assert not down.feasible and down.status == "runaway"
    assert simulate(PAPER, slope=0.0).coc == math.inf  # no height gained


def test_regeneration_only_matters_when_braking():
    down = simulate(PAPER, slope=-0.2)
    assert down.cot < down.cot_no_regen
    up = simulate(PAPER, slope=0.2)
    assert up.cot_no_regen >= up.cot


def test_batch_equals_single_runs():
    cases = [(0.0, Surface(0.5, 100.0)), (0.2, Surface(0.8, 1e4)), (0.5, Surface(0.5, 100.0))]
    params = np.array([pack_params(PAPER, s, lam) for lam, s in cases])
    batch = simulate_batch(params)
    for i, (lam, s) in enumerate(cases):
        single = simulate(PAPER, surface=s, slope=lam)
        n = batch.steps[i]
        assert n == single.ledger.shape[0]
        np.testing.assert_array_equal(batch.ledgers[i, :n], single.ledger)


def test_bad_inputs():
    with pytest.raises(ParameterError, match="'slope'"):
        simulate(PAPER, slope=math.nan)
    with pytest.raises(ParameterError, match="'slope'"):
        simulate(PAPER, slope=2.0)
    with pytest.raises(ParameterError, match="'n_sub'"):
        SimOptions(n_sub=0)
    with pytest.raises(ParameterError, match="'params'"):
        simulate_batch(np.zeros((2, 3)))


def test_heading_hold_keeps_yaw_zero_and_free_yaw_drifts_uphill():
    held = simulate(PAPER, slope=0.3)
    assert np.all(held.ledger[:, K.L_YAW_END] == 0.0)
    free = simulate(PAPER, slope=0.3, options=SimOptions(heading_hold=False, min_cycles=40))
    yaw = np.abs(free.ledger[1::2, K.L_YAW_END])
    assert yaw[-1] > 5 * yaw[2]  # the free heading is unstable on a slope (docs/model.md, item 13)
    level = simulate(PAPER, slope=0.0, options=SimOptions(heading_hold=False, min_cycles=40))
    assert np.abs(level.ledger[1::2, K.L_YAW_END]).max() < 0.05  # and neutral on the level
    # Before the drift grows, the two agree closely.
    assert held.cot == pytest.approx(simulate(PAPER, slope=0.3, options=SimOptions(heading_hold=False)).cot, rel=0.02)


def test_heading_hold_makes_speed_fall_smoothly_to_the_critical_slope():
    speeds = [simulate(PAPER, slope=s).speed_mps for s in (0.396, 0.400, 0.404, 0.408)]
    assert all(v > 0 for v in speeds) and np.all(np.diff(speeds) < 0)


def test_trace_covers_the_cycles_asked_for():
    _, trace = simulate_trace(slope=0.0, cycles=8)
    assert trace.time[-1] == pytest.approx(8 * 0.1, rel=1e-9)
