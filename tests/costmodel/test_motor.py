"""The motor quantities (issue 25): each leg's positive motor work and the torque-squared integrals of a motor per
leg and of one shared by the tripod (= the robot), in the ledger, the steady state and the table."""

import math

import numpy as np
import pytest

from hexcot.costmodel import MOTOR_GROUPINGS, CotTable
from hexcot.costmodel import _kernels as K
from hexcot.costmodel.compliant import Plane, pack_params, simulate, simulate_batch, simulate_trace
from hexcot.costmodel.energy import LEDGER_COLUMNS
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.rigid import simulate_rigid

# Planes where the legs of a tripod push and brake at once (cross-slopes just downhill of a traverse), one where
# they all push (straight up) and one where they all brake (straight down).
POINTS = [
    (0.25, 2.0, 0.5, 100.0),
    (0.1, 2.5, 0.5, 100.0),
    (0.36, 1.9, 0.5, 100.0),
    (0.2, 0.0, 0.6, 500.0),
    (0.3, math.pi, 0.8, 1e4),
]


@pytest.fixture(scope="module")
def table():
    return CotTable.load()


def _by_trapezoid(trace, step, n_sub, t_step, rate):
    """The step's three motor integrals from the recorded torques of all six legs (0 in swing), by numpy's
    trapezoid from the unloaded touchdown (torque 0 at time step * t_step) to liftoff."""
    rows = trace.data[step * n_sub : (step + 1) * n_sub]
    t = np.concatenate([[step * t_step], rows[:, K.T_TIME]])
    tq = np.vstack([np.zeros((1, 6)), rows[:, K.T_TORQUE0 : K.T_TORQUE0 + 6]])
    pos = np.maximum(tq * rate, 0.0).sum(axis=1)
    sq = (tq**2).sum(axis=1)
    shared = tq.sum(axis=1) ** 2
    net = np.maximum(tq.sum(axis=1) * rate, 0.0)
    return [np.trapezoid(y, t) for y in (pos, sq, shared, net)]


@pytest.mark.parametrize("point", POINTS[:3] + POINTS[4:])
def test_ledger_columns_are_the_trapezoid_integrals_of_the_recorded_torques(point):
    inc, course, mu, ks = point
    robot = RobotParams()
    result, trace = simulate_trace(robot, Surface(mu, ks), incline=inc, course=course, cycles=3)
    n_sub = 200
    rate = 2.0 * robot.freq * robot.alpha_step
    rows = trace.data
    assert rows.shape[0] == 6 * n_sub
    # The trace's power is the sum of the recorded torques times the leg rate; swing legs record 0.
    np.testing.assert_allclose(
        rows[:, K.T_TORQUE0 : K.T_TORQUE0 + 6].sum(axis=1) * rate, rows[:, K.T_POWER], rtol=1e-12, atol=1e-15
    )
    mixed = 0
    for step in range(6):
        pos, sq, shared, net = _by_trapezoid(trace, step, n_sub, robot.step_time, rate)
        led = result.ledger[step]
        assert led[K.L_INPUT_POS_LEG] == pytest.approx(pos, rel=1e-10, abs=1e-18)
        assert led[K.L_TAU2_LEG] == pytest.approx(sq, rel=1e-10, abs=1e-24)
        assert led[K.L_TAU2_SHARED] == pytest.approx(shared, rel=1e-10, abs=1e-24)
        assert led[K.L_INPUT_POS] == pytest.approx(net, rel=1e-10, abs=1e-18)  # the method reproduces w_pos too
        assert sq > 0 and shared > 0
        mixed += pos > net * (1 + 1e-6)
    if point[1] in (2.0, 2.5):  # legs push and brake at once: a motor per leg pays more than a shared one
        assert mixed >= 3


def test_ledger_names_and_columns_agree():
    assert len(LEDGER_COLUMNS) == K.N_LEDGER
    assert LEDGER_COLUMNS[K.L_INPUT_POS_LEG] == "input_pos_leg_j"
    assert LEDGER_COLUMNS[K.L_TAU2_LEG] == "tau2_leg"
    assert LEDGER_COLUMNS[K.L_TAU2_SHARED] == "tau2_shared"


@pytest.mark.parametrize("point", POINTS)
def test_steady_state_quantities_are_the_measured_cycle_over_its_distance(point):
    inc, course, mu, ks = point
    r = simulate(surface=Surface(mu, ks), incline=inc, course=course)
    assert r.feasible
    n = 2 * r.cycles
    last = r.ledger[n - 2 : n].sum(axis=0)
    d = r.distance_m
    m_g_d = r.robot.mass * 9.81 * d
    assert r.cot_no_regen_leg == pytest.approx(last[K.L_INPUT_POS_LEG] / m_g_d, rel=1e-14)
    assert r.tau2_leg_per_m == pytest.approx(last[K.L_TAU2_LEG] / d, rel=1e-14)
    assert r.tau2_shared_per_m == pytest.approx(last[K.L_TAU2_SHARED] / d, rel=1e-14)
    # Sum of the positive parts >= the positive part of the sum; (a + b + c)^2 <= 3 (a^2 + b^2 + c^2).
    assert r.cot_no_regen_leg >= r.cot_no_regen >= 0
    assert 0 < r.tau2_shared_per_m <= 3 * r.tau2_leg_per_m * (1 + 1e-12)
    d = r.to_dict()
    assert d["cot_no_regen_leg"] == r.cot_no_regen_leg and d["tau2_leg_n2m2s_per_m"] == r.tau2_leg_per_m
    assert d["tau2_shared_n2m2s_per_m"] == r.tau2_shared_per_m


def test_a_motor_per_leg_pays_its_braking_legs_on_a_downhill_traverse():
    r = simulate(surface=Surface(0.5, 100.0), incline=0.25, course=2.0)
    assert r.cot_no_regen_leg > 2 * r.cot_no_regen > 0  # measured 0.0210 against 0.0085
    up = simulate(surface=Surface(0.5, 100.0), incline=0.2, course=0.0)
    assert up.cot_no_regen_leg == up.cot_no_regen  # all legs push straight up: the same sums, the same bits


def test_infeasible_and_rigid_runs():
    steep = simulate(surface=Surface(0.5, 100.0), incline=0.55, course=0.0)
    assert not steep.feasible
    assert steep.cot_no_regen_leg == steep.tau2_leg_per_m == steep.tau2_shared_per_m == math.inf
    rigid = simulate_rigid()
    assert rigid.feasible
    assert math.isnan(rigid.cot_no_regen_leg) and math.isnan(rigid.tau2_leg_per_m)  # not integrated by the ODE
    assert rigid.to_dict()["tau2_shared_n2m2s_per_m"] is None


def test_switching_the_accounting_off_changes_nothing_else():
    # The benchmark's same-run baseline (P_MOTOR = 0): every other ledger column the same bits, the motor ones NaN.
    rows = [pack_params(RobotParams(), Surface(mu, ks), Plane(inc, c)) for inc, c, mu, ks in POINTS]
    off = [
        pack_params(RobotParams(), Surface(mu, ks), Plane(inc, c), motor_quantities=False) for inc, c, mu, ks in POINTS
    ]
    on = simulate_batch(np.array(rows))
    no = simulate_batch(np.array(off))
    motor = [K.L_INPUT_POS_LEG, K.L_TAU2_LEG, K.L_TAU2_SHARED]
    other = [c for c in range(K.N_LEDGER) if c not in motor]
    np.testing.assert_array_equal(on.steps, no.steps)
    np.testing.assert_array_equal(on.ledgers[:, :, other], no.ledgers[:, :, other])
    for r, n in enumerate(on.steps):
        assert np.all(np.isnan(no.ledgers[r, :n][:, motor]))
        assert np.all(np.isfinite(on.ledgers[r, :n][:, motor]))


def test_shipped_tables_hold_the_inequalities(table):
    for t in (table, CotTable.load(table.path.parent / "cot_table_heavy-60g.npz")):
        a = t.arrays
        ok = a["feasible"]
        assert np.all(np.isfinite(a["tau2_leg"][ok])) and np.all(np.isinf(a["tau2_leg"][~ok]))
        assert np.all(a["cot_no_regen_leg"][ok] >= a["cot_no_regen"][ok])
        assert np.all(a["tau2_shared"][ok] >= 0)
        assert np.all(a["tau2_shared"][ok] <= 3 * a["tau2_leg"][ok] * (1 + 1e-12))
        assert np.mean(a["cot_no_regen_leg"][ok] > a["cot_no_regen"][ok] * 1.01) > 0.05  # the groupings differ


def _random_queries(t, n, seed):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(-0.05, 0.65, n),
        rng.uniform(-np.pi, 2 * np.pi, n),
        rng.uniform(t.mus[0], t.mus[-1], n),
        np.exp(rng.uniform(t._logk[0], t._logk[-1], n)),
    )


@pytest.mark.parametrize("interpolation", ["linear", "normalised"])
def test_motor_cot_of_a_shared_motor_is_the_cot_bit_for_bit(table, interpolation):
    t = table.with_interpolation(interpolation)
    q = _random_queries(t, 3000, 11)
    cot = t.cot(*q)
    assert 0.2 < np.isfinite(cot).mean() < 0.9
    for shared_by in ("tripod", "robot"):
        assert np.array_equal(t.motor_cot(*q, shared_by=shared_by), cot)
        assert np.array_equal(t.torque_sq(*q, shared_by=shared_by), t.torque_sq(*q, shared_by="robot"))
    leg = t.motor_cot(*q, shared_by="leg")
    assert np.array_equal(np.isfinite(leg), np.isfinite(cot))  # the same impassable planes
    assert np.all(leg[np.isfinite(cot)] >= cot[np.isfinite(cot)] * (1 - 1e-9) - 1e-12)
    tau_leg, tau_shared = (t.torque_sq(*q, shared_by=s) for s in ("leg", "tripod"))
    assert np.array_equal(np.isfinite(tau_leg), np.isfinite(cot)) and np.array_equal(
        np.isfinite(tau_shared), np.isfinite(cot)
    )
    assert t.motor_cot(0.1, 0.3, 0.5, 100.0, shared_by="robot") == t.cot(0.1, 0.3, 0.5, 100.0)  # scalars, the 1-D call
    assert isinstance(t.torque_sq(0.1, 0.5, 100.0, shared_by="leg"), float)


@pytest.mark.parametrize("interpolation", ["linear", "normalised"])
def test_motor_queries_are_the_stored_values_at_grid_points_and_at_the_critical_incline(table, interpolation):
    t = table.with_interpolation(interpolation)
    a, c, m, k = np.meshgrid(t.inclines, t.courses[::2], t.mus[::3], t.kss[::3], indexing="ij")
    sel = (slice(None), slice(None, None, 2), slice(None, None, 3), slice(None, None, 3))
    passable = a <= t.critical[None][sel]
    for shared_by, key, tq_key in (("leg", "cot_no_regen_leg", "tau2_leg"), ("robot", "cot_no_regen", "tau2_shared")):
        want = np.where(passable, t.arrays[key][sel], np.inf)
        np.testing.assert_allclose(t.motor_cot(a, c, m, k, shared_by=shared_by), want, rtol=1e-12, atol=1e-15)
        want = np.where(passable, t.arrays[tq_key][sel], np.inf)
        np.testing.assert_allclose(t.torque_sq(a, c, m, k, shared_by=shared_by), want, rtol=1e-12, atol=1e-24)
    kk, mm = list(t.mus).index(0.5), list(t.kss).index(100.0)
    for j, course in enumerate(t.courses):
        crit = t.critical[j, kk, mm]
        if not 0 < crit < t.inclines[-1]:
            continue
        for shared_by, key in (("leg", "tau2_leg"), ("tripod", "tau2_shared")):
            at = t.torque_sq(crit, course, 0.5, 100.0, shared_by=shared_by)
            assert at == pytest.approx(t.critical_values[key][j, kk, mm], rel=1e-12)
            assert t.torque_sq(crit + 1e-9, course, 0.5, 100.0, shared_by=shared_by) == math.inf
        at = t.motor_cot(crit, course, 0.5, 100.0, shared_by="leg")
        assert at == pytest.approx(t.critical_values["cot_no_regen_leg"][j, kk, mm], rel=1e-12)
        assert t.motor_cot(crit + 1e-9, course, 0.5, 100.0, shared_by="leg") == math.inf


@pytest.mark.parametrize("interpolation", ["linear", "normalised"])
def test_planes_gives_the_motor_queries_bits(table, interpolation):
    t = table.with_interpolation(interpolation)
    rng = np.random.default_rng(5)
    inc = rng.uniform(0.0, 0.62, 600)
    crs = rng.uniform(-math.pi, math.pi, 600)
    mus = rng.uniform(0.1, 1.2, 4)
    kss = np.exp(rng.uniform(math.log(20.0), math.log(1e5), 4))
    methods = {
        "cot_no_regen_leg": lambda *a: t.motor_cot(*a, shared_by="leg"),
        "tau2_leg": lambda *a: t.torque_sq(*a, shared_by="leg"),
        "tau2_shared": lambda *a: t.torque_sq(*a, shared_by="robot"),
    }
    for quantity, one in methods.items():
        got = t.planes(quantity, inc, crs, mus, kss)
        for s in range(mus.size):
            np.testing.assert_array_equal(got[s], one(inc, crs, mus[s], kss[s]))
        assert 0.05 < np.isinf(got).mean() < 0.9
    assert np.array_equal(
        t.planes("cot", inc, crs, mus, kss)[0], t.motor_cot(inc, crs, mus[0], kss[0], shared_by="tripod")
    )


def test_a_bad_grouping_is_refused_by_name(table):
    assert MOTOR_GROUPINGS == ("leg", "tripod", "robot")
    for bad in ("wheel", "Leg", None, 3):
        with pytest.raises(ParameterError, match=r"'shared_by' must be one of \['leg', 'tripod', 'robot'\]: "):
            table.motor_cot(0.1, 0.5, 100.0, shared_by=bad)
        with pytest.raises(ParameterError, match=rf"'shared_by' must be one of .*: {bad!r}"):
            table.torque_sq(0.1, 0.0, 0.5, 100.0, shared_by=bad)
    with pytest.raises(TypeError):
        table.motor_cot(0.1, 0.5, 100.0)  # shared_by is required: no silent default grouping
