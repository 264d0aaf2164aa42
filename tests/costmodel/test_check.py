"""hexcot.costmodel.check: the table against direct simulation at seeded random points of its grid, on a small
grid of its own (the shipped table's figures are in docs/model.md, measured by ``hexcot table check``)."""

import math

import numpy as np
import pytest

from hexcot.costmodel.check import COT_FLOOR, check_table, sample_points, simulate_points
from hexcot.costmodel.table import CotTable, TableGrid, build_table


@pytest.fixture(scope="module")
def small():
    grid = TableGrid(
        inclines=tuple(np.round(np.arange(0.0, 0.5001, 0.05), 12)),
        courses=tuple(np.linspace(0.0, math.pi, 5)),
        mus=(0.4, 0.6),
        kss=(50.0, 500.0),
    )
    return build_table(grid=grid)


@pytest.fixture(scope="module")
def checked(small):
    return check_table(small.with_interpolation("normalised"), 16, seed=3)


@pytest.fixture(scope="module")
def checked_linear(small):
    return check_table(small.with_interpolation("linear"), 16, seed=3)


@pytest.fixture(scope="module")
def checked_power(small):
    return check_table(small, 16, seed=3)  # the default reading


def test_points_are_seeded_and_within_the_grid(small):
    p = sample_points(small, 200, 1)
    np.testing.assert_array_equal(p, sample_points(small, 200, 1))
    assert not np.array_equal(p, sample_points(small, 200, 2))
    for q, axis in enumerate((small.inclines, small.courses, small.mus, small.kss)):
        assert np.all((p[:, q] >= axis[0]) & (p[:, q] <= axis[-1]))
    # uniform in log k_s: about half the points below the geometric mean of the ends
    assert 0.4 < np.mean(p[:, 3] < math.sqrt(50.0 * 500.0)) < 0.6


def test_on_grid_columns_the_bisected_critical_incline_is_the_tables(small):
    # Points on the table's own columns: the check's bisection follows the build's rule, so it lands on the same
    # critical incline, and at grid points the table is the simulator exactly.
    cols = [(1, 0, 0), (0, 1, 1), (2, 0, 1)]
    pts = np.array([(0.2, small.courses[j], small.mus[k], small.kss[m]) for j, k, m in cols])
    sim, crit = simulate_points(small, pts)
    np.testing.assert_array_equal(crit, [small.critical[c] for c in cols])
    i = int(np.flatnonzero(small.inclines == 0.2)[0])
    np.testing.assert_array_equal(sim["cot_no_regen"], [small.arrays["cot_no_regen"][(i, *c)] for c in cols])


def test_small_grid_agrees_with_the_simulator_within_its_own_thresholds(checked):
    s = checked.summary()
    assert s["points"] == 16 and s["far"]["points"] + s["near"]["points"] == 16
    far = s["far"]
    assert far["both_feasible"] >= 10
    # Thresholds of this coarse grid (0.05 rad inclines, pi/4 courses, 2 mu, 2 k_s), with margin over the measured
    # values (model ssl-7, the normalised reading: COT p50 3.6 %, max 32 %; speed max 3.4 %; critical incline
    # 0.020 rad. Model ssl-6, without the last-interval nodes: 6.6 %, 32 %, 12.2 %, 0.020 rad. Model ssl-5,
    # per-metre normalised: 6.7 %, 87 % on a near-zero downhill COT, 8.6 %, 0.018 rad).
    assert far["cot_error"]["p50"] < 0.1 and far["cot_error"]["max"] < 0.4
    assert far["speed_error"]["max"] < 0.15
    assert s["critical_incline_error_rad"]["max"] < 0.025
    assert far["feasible_read_as_impassable"] + far["impassable_read_as_feasible"] == 0


def test_the_normalised_reading_beats_the_linear_one_on_the_same_points(checked, checked_linear):
    # The same points and simulations; every corner column meeting its limit at the query's own critical incline
    # cuts the worst speed error from 80 % to 12 %, and the COT's (power over speed, with the gravity term and the
    # rectifier) from 266 % to 32 % (model ssl-6); feasibility is decided alike.
    np.testing.assert_array_equal(checked.cot_sim, checked_linear.cot_sim)
    np.testing.assert_array_equal(checked.feasible_table, checked_linear.feasible_table)
    lin, norm = checked_linear.summary()["far"], checked.summary()["far"]
    assert lin["speed_error"]["max"] > 0.5 and norm["speed_error"]["max"] < 0.15
    assert lin["cot_error"]["max"] > 2.0 and norm["cot_error"]["max"] < 0.4


def test_the_power_reading_cuts_the_worst_cot_error_on_the_same_points(checked_power, checked_linear):
    # The default reading: each corner column's COT as power over speed (a slow, costly corner near its limit weighs
    # in by its speed), less the gravity term, rectified. Measured on these 16 points (models ssl-6 and ssl-7): worst
    # COT error 42 % against the linear reading's 266 % (the normalised one's: 32 %), p95 34 % against 130 %; the
    # speed is read linearly by both (the same numbers); feasibility is decided alike.
    np.testing.assert_array_equal(checked_power.cot_sim, checked_linear.cot_sim)
    np.testing.assert_array_equal(checked_power.feasible_table, checked_linear.feasible_table)
    np.testing.assert_array_equal(checked_power.speed_table, checked_linear.speed_table)
    lin, power = checked_linear.summary()["far"], checked_power.summary()["far"]
    assert power["cot_error"]["max"] < 0.5 < 2.0 < lin["cot_error"]["max"]
    assert power["cot_error"]["p95"] < 0.5 * lin["cot_error"]["p95"]
    assert power["cot_error"]["p50"] < 0.1


def test_the_last_interval_nodes_cut_the_normalised_readings_errors(small, checked):
    # The same table without its last-interval nodes (each column's last interval one chord to the critical
    # incline, as up to model ssl-6): on the same points the normalised reading, which reads corner columns close
    # to their limits, is worse (measured: speed max 12.2 % against 3.4 %, COT p50 6.6 % against 3.6 %).
    axes = (small.inclines, small.courses, small.mus, small.kss)
    bare = CotTable._from_parts(
        axes, dict(small.arrays), small.critical, dict(small.critical_values), small.metadata, None
    )
    assert np.all(bare.nodes["incline"] == small.critical[None])
    inner = small.nodes["incline"][:-1] > small.nodes["incline"][0]
    assert inner.sum() >= small.critical.size  # at least one node inside a last interval per column on average
    without = check_table(bare.with_interpolation("normalised"), 16, seed=3)
    np.testing.assert_array_equal(without.cot_sim, checked.cot_sim)  # the same points and simulations
    far, far_bare = checked.summary()["far"], without.summary()["far"]
    assert far["speed_error"]["max"] < 0.06 < 0.1 < far_bare["speed_error"]["max"]
    assert far["cot_error"]["p50"] < 0.05 < far_bare["cot_error"]["p50"]


def test_errors_follow_the_definitions(checked):
    both = checked.both
    e = checked.cot_error
    assert np.all(np.isnan(e[~both])) and np.all(np.isfinite(e[both]))
    q = np.flatnonzero(both)[0]
    want = abs(checked.cot_table[q] - checked.cot_sim[q]) / max(checked.cot_sim[q], COT_FLOOR)
    assert e[q] == pytest.approx(want, rel=1e-15)
    assert checked.summary()["far"]["cot_error"]["max"] == pytest.approx(np.nanmax(e[~checked.near]), rel=1e-15)


def test_a_table_off_by_ten_percent_is_measured_so(small, checked_linear):
    small = small.with_interpolation("linear")
    arrays = dict(small.arrays)
    arrays["cot_no_regen"] = small.arrays["cot_no_regen"] * 1.1
    values = dict(small.critical_values)
    values["cot_no_regen"] = small.critical_values["cot_no_regen"] * 1.1
    nodes = dict(small.nodes)
    nodes["cot_no_regen"] = small.nodes["cot_no_regen"] * 1.1
    axes = (small.inclines, small.courses, small.mus, small.kss)
    bad = CotTable._from_parts(axes, arrays, small.critical, values, small.metadata, None, nodes)
    bad = bad.with_interpolation("linear")
    worse = check_table(bad, 16, seed=3)
    np.testing.assert_array_equal(worse.cot_sim, checked_linear.cot_sim)  # the same points, the same simulations
    both = worse.both
    np.testing.assert_allclose(worse.cot_table[both], 1.1 * checked_linear.cot_table[both], rtol=1e-12)
    assert np.nanmedian(worse.cot_signed_error - checked_linear.cot_signed_error) > 0.05


def test_the_point_count_is_checked(small):
    from hexcot.costmodel.errors import ParameterError

    for bad in (0, -3, 2.5, True):
        with pytest.raises(ParameterError, match="'n' must be an integer >= 1"):
            check_table(small, bad)
