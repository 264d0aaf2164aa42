"""The COT table over (incline, course, mu, k_s): the shipped file is exactly the simulator's output, the
interpolation rules (refined at each column's critical incline, mirror courses, the 1-D fall line), and file
validation."""

import functools
import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from hexcot.costmodel.compliant import simulate
from hexcot.costmodel.errors import ParameterError, TableError
from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.table import (
    CRITICAL_BISECTIONS,
    CRITICAL_RESOLUTION,
    MODEL_VERSION,
    REASON_CODES,
    CotTable,
    TableGrid,
    build_table,
    default_table_path,
    rise_per_metre,
    soft_positive,
)

STEP = CRITICAL_RESOLUTION  # the bisection's resolution [rad]


@pytest.fixture(scope="module")
def table():
    return CotTable.load()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    grid = TableGrid(
        inclines=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5), courses=(0.0, math.pi / 2, math.pi), mus=(0.4, 0.6), kss=(50.0, 500.0)
    )
    t = build_table(grid=grid)
    path = t.save(tmp_path_factory.mktemp("table") / "small.npz")
    return path, t


def test_shipped_table_matches_current_robot_model_version_and_grid(table):
    assert table.metadata["model_version"] == MODEL_VERSION
    assert table.robot == RobotParams()
    assert table.path == default_table_path()
    g = TableGrid()
    np.testing.assert_array_equal(table.inclines, g.inclines)
    np.testing.assert_array_equal(table.courses, g.courses)
    assert table.inclines[0] == 0 and table.inclines[-1] == 0.6 and np.max(np.diff(table.inclines)) <= 0.04 + 1e-12
    steep = table.inclines >= 0.3  # where most surfaces' critical inclines lie: 0.02 rad apart
    assert np.max(np.diff(table.inclines[steep])) <= 0.02 + 1e-12
    assert table.courses[0] == 0 and table.courses[-1] == math.pi and table.courses.size >= 9
    # pi/16 apart just downhill of the traverse, where the COT without regeneration bends to zero
    across = (table.courses >= math.pi / 2) & (table.courses <= 13 * math.pi / 16 + 1e-12)
    assert np.max(np.diff(table.courses[across])) <= math.pi / 16 + 1e-12
    assert table.slopes[0] == -0.6 and table.slopes[-1] == 0.6  # the fall line, both ways
    assert table.mus.size >= 8 and table.kss.size >= 8 and table.kss[0] == 20 and table.kss[-1] == 1e5


def test_shipped_entries_are_exactly_what_the_simulator_gives(table):
    rng = np.random.default_rng(2026)
    feasible = np.argwhere(table.arrays["feasible"])
    infeasible = np.argwhere(~table.arrays["feasible"])
    picks = [tuple(feasible[i]) for i in rng.choice(len(feasible), 5, replace=False)]
    picks += [tuple(infeasible[i]) for i in rng.choice(len(infeasible), 2, replace=False)]
    for idx in picks:
        i, j, k, m = idx
        inc, c, mu, ks = table.inclines[i], table.courses[j], table.mus[k], table.kss[m]
        r = simulate(RobotParams(), Surface(mu=mu, k_s=ks), incline=inc, course=c)
        assert table.arrays["feasible"][idx] == r.feasible
        assert table.arrays["reason"][idx] == REASON_CODES[r.reason]
        pairs = {
            "cot_no_regen": r.cot_no_regen,
            "cot_regen": r.cot,
            "coc": r.coc,
            "speed_mps": r.speed_mps if r.feasible else 0.0,
            "crab_rad": r.crab if r.feasible else math.nan,
            "cot_no_regen_leg": r.cot_no_regen_leg,
            "tau2_leg": r.tau2_leg_per_m,
            "tau2_shared": r.tau2_shared_per_m,
        }
        if r.feasible:
            pairs.update({f"frac_{n}": v for n, v in r.fractions.items()})
        for key, value in pairs.items():
            stored = table.arrays[key][idx]
            if math.isnan(value):  # fractions of a negative (braking) input are undefined
                assert math.isnan(stored), (key, idx)
            elif math.isinf(value):
                assert stored == value, (key, idx)
            else:
                assert stored == pytest.approx(value, rel=1e-9, abs=1e-15), (key, idx)
    # The motor quantities at a column's critical incline are the simulator's there, as the others are.
    j, k, m = 0, list(table.mus).index(0.5), list(table.kss).index(100.0)
    r = simulate(RobotParams(), Surface(mu=0.5, k_s=100.0), incline=table.critical[j, k, m], course=0.0)
    assert r.feasible
    for key, value in (
        ("cot_no_regen_leg", r.cot_no_regen_leg),
        ("tau2_leg", r.tau2_leg_per_m),
        ("tau2_shared", r.tau2_shared_per_m),
        ("cot_no_regen", r.cot_no_regen),
    ):
        assert table.critical_values[key][j, k, m] == pytest.approx(value, rel=1e-9), key


def test_interpolation_is_exact_at_grid_points(table):
    a, c, m, k = np.meshgrid(table.inclines, table.courses, table.mus, table.kss, indexing="ij")
    got = table.cot(a, c, m, k)
    # A grid point is passable when it is not above its column's critical incline (the first failure above
    # level ground on that course); below it every grid point is feasible by construction.
    passable = a <= table.critical[None]
    assert np.all(table.arrays["feasible"][passable])
    want = np.where(passable, table.arrays["cot_no_regen"], np.inf)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)  # acc / wsum of one corner: 1 ulp
    np.testing.assert_allclose(table.speed(a, c, m, k), np.where(passable, table.arrays["speed_mps"], 0), rtol=1e-12)


def test_interpolation_is_linear_in_incline_course_and_log_ks(table):
    lin = table.with_interpolation("linear")
    j, k, m = 2, list(table.mus).index(0.5), list(table.kss).index(100.0)
    arr = table.arrays["cot_no_regen"]
    i = int(np.searchsorted(table.inclines, 0.1))
    mid = 0.5 * (table.inclines[i] + table.inclines[i + 1])
    assert lin.cot(mid, table.courses[j], 0.5, 100.0) == pytest.approx(0.5 * (arr[i, j, k, m] + arr[i + 1, j, k, m]))
    cmid = 0.5 * (table.courses[j] + table.courses[j + 1])
    assert lin.cot(table.inclines[i], cmid, 0.5, 100.0) == pytest.approx(
        0.5 * (arr[i, j, k, m] + arr[i, j + 1, k, m]), rel=1e-12
    )
    kmid = math.sqrt(table.kss[m] * table.kss[m + 1])  # the midpoint in log k_s
    assert lin.cot(table.inclines[i], table.courses[j], 0.5, kmid) == pytest.approx(
        0.5 * (arr[i, j, k, m] + arr[i, j, k, m + 1]), rel=1e-12
    )


def test_power_interpolation_rules(table):
    # The default reading: a per-metre quantity is its rate (times the speed) interpolated, over the interpolated
    # speed; the COT with regeneration its rest (the stored COT less the gravity term) read so, plus the exact
    # gravity term of the query's plane; the speed itself linearly.
    assert table.interpolation == "power"
    j, k, m = 2, list(table.mus).index(0.5), list(table.kss).index(100.0)
    v = table.arrays["speed_mps"]
    reg = table.arrays["cot_regen"]
    tau = table.arrays["tau2_leg"]
    i = int(np.searchsorted(table.inclines, 0.1))
    a0, a1 = table.inclines[i], table.inclines[i + 1]
    mid = 0.5 * (a0 + a1)
    c = table.courses[j]
    v0, v1 = v[i, j, k, m], v[i + 1, j, k, m]
    assert table.speed(mid, c, 0.5, 100.0) == pytest.approx(0.5 * (v0 + v1), rel=1e-12)
    r0, r1 = reg[i, j, k, m] - rise_per_metre(a0, c), reg[i + 1, j, k, m] - rise_per_metre(a1, c)
    want = (r0 * v0 + r1 * v1) / (v0 + v1) + rise_per_metre(mid, c)
    assert table.cot(mid, c, 0.5, 100.0, regen=True) == pytest.approx(want, rel=1e-12)
    want = (tau[i, j, k, m] * v0 + tau[i + 1, j, k, m] * v1) / (v0 + v1)
    assert table.torque_sq(mid, c, 0.5, 100.0, shared_by="leg") == pytest.approx(want, rel=1e-12)
    # Across mu the corners weigh in by their speeds: a slow corner counts less than its distance weight.
    lo, hi = v[i, j, k - 1, m], v[i, j, k, m]
    t0, t1 = tau[i, j, k - 1, m], tau[i, j, k, m]
    want = (0.5 * t0 * lo + 0.5 * t1 * hi) / (0.5 * lo + 0.5 * hi)
    assert table.torque_sq(a0, c, 0.45, 100.0, shared_by="leg") == pytest.approx(want, rel=1e-12)
    # At the grid points the stored values, to rounding; where regeneration is discarded the rectified rest.
    nr = table.arrays["cot_no_regen"]
    assert table.cot(a0, c, 0.5, 100.0) == pytest.approx(nr[i, j, k, m], rel=1e-12)
    assert table.cot(a0, c, 0.5, 100.0, regen=True) == pytest.approx(reg[i, j, k, m], rel=1e-12, abs=1e-15)
    # Past a column's limit the query is impassable, as in every reading.
    crit = table.critical[j, k, m]
    assert table.cot(crit + 0.01, c, 0.5, 100.0) == math.inf and table.speed(crit + 0.01, c, 0.5, 100.0) == 0.0


def test_normalised_interpolation_rules(table):
    table = table.with_interpolation("normalised")
    # On a node's own column the incline is its own (the fraction of the column's limit is
    # the query's), so the speed is linear between grid inclines; the COT with regeneration is the interpolated
    # rest (the stored COT less its gravity term), read as its rate over the speed as in the "power" reading, plus
    # the exact gravity term of the query's plane.
    j, k, m = 2, list(table.mus).index(0.5), list(table.kss).index(100.0)
    speed = table.arrays["speed_mps"]
    reg = table.arrays["cot_regen"]
    i = int(np.searchsorted(table.inclines, 0.1))
    a0, a1 = table.inclines[i], table.inclines[i + 1]
    mid = 0.5 * (a0 + a1)
    c = table.courses[j]
    assert table.speed(mid, c, 0.5, 100.0) == pytest.approx(
        0.5 * (speed[i, j, k, m] + speed[i + 1, j, k, m]), rel=1e-12
    )
    v0, v1 = speed[i, j, k, m], speed[i + 1, j, k, m]
    r0, r1 = reg[i, j, k, m] - rise_per_metre(a0, c), reg[i + 1, j, k, m] - rise_per_metre(a1, c)
    rest = (r0 * v0 + r1 * v1) / (v0 + v1)
    assert table.cot(mid, c, 0.5, 100.0, regen=True) == pytest.approx(rest + rise_per_metre(mid, c), rel=1e-12)
    # Across mu: each corner column is read at the query's fraction of its own critical incline.
    mu = 0.45
    crit = table.critical_incline(c, mu, 100.0)
    lo, hi = table.critical[j, k - 1, m], table.critical[j, k, m]
    assert crit == pytest.approx(0.5 * (lo + hi), rel=1e-12)
    frac = 0.9
    want = 0.5 * (table.speed(frac * lo, c, 0.4, 100.0) + table.speed(frac * hi, c, 0.5, 100.0))
    assert table.speed(frac * crit, c, mu, 100.0) == pytest.approx(want, rel=1e-12)
    # The rectifier: the COT without regeneration is soft_positive(COT with it, width), the width interpolated.
    assert soft_positive(0.3, 0.0) == 0.3 and soft_positive(-0.3, 0.0) == 0.0
    assert soft_positive(-0.1, 0.02) == pytest.approx(0.02**2 / 4 / 0.1, rel=0.02)
    assert soft_positive(np.inf, 0.0) == np.inf


def test_the_plain_and_the_compiled_kernels_give_the_same_bits(table, monkeypatch):
    # A few queries run the kernels as plain Python (no numba import: a fast `hexcot cot`), many run them compiled;
    # both must give identical numbers, inf and fill values included, for interp4 and interp3.
    from hexcot.costmodel import _interp

    rng = np.random.default_rng(3)
    n = 3000
    q = (
        rng.uniform(-0.05, 0.75, n),
        rng.uniform(-np.pi, 2 * np.pi, n),  # folded onto the axis by the table
        rng.uniform(table.mus[0], table.mus[-1], n),
        np.exp(rng.uniform(table._logk[0], table._logk[-1], n)),
    )
    got = {}
    for small in (0, 10**9):  # everything compiled, then everything plain
        monkeypatch.setattr(_interp, "SMALL", small)
        got[small] = [table.cot(*q), table.speed(*q), table.cot(*q, regen=True), table.critical_incline(*q[1:])]
    for a, b in zip(got[0], got[10**9], strict=True):
        assert np.array_equal(a, b, equal_nan=True)
    cot = got[0][0]
    assert 0.2 < np.isfinite(cot).mean() < 0.9  # the queries cover passable and impassable planes
    assert _interp.kernels(False).interp4 is _interp.interp4  # the plain kernels are the module's functions
    assert type(_interp.kernels(True).interp4).__name__ == "CPUDispatcher"


def test_the_last_interval_of_a_column_ends_at_its_bisected_critical_incline(table):
    # Nothing feasible is lost to a coarse cell: between a column's last feasible grid incline and its critical
    # incline the query interpolates towards the value simulated at the limit, and is impassable just above it.
    k, m = list(table.mus).index(0.5), list(table.kss).index(100.0)
    for j, course in enumerate(table.courses):
        crit = table.critical[j, k, m]
        if not 0 < crit < table.inclines[-1]:
            continue
        at = table.cot(crit, course, 0.5, 100.0)
        assert at == pytest.approx(table.critical_values["cot_no_regen"][j, k, m], rel=1e-12)
        last = table.inclines[table.inclines <= crit][-1]
        between = table.cot(0.5 * (last + crit), course, 0.5, 100.0)
        lo, hi = sorted((table.cot(last, course, 0.5, 100.0), at))
        assert lo <= between <= hi
        assert table.cot(crit + 1e-9, course, 0.5, 100.0) == math.inf


def test_the_last_interval_runs_through_the_bisections_feasible_points(table):
    # The bisection's feasible midpoints are stored per column (free: they were simulated to find the limit), in
    # increasing incline between the grid incline below the limit and the limit (the last node); the queries run
    # through them: at a node the value simulated there, between two nodes the reading's interpolation of those
    # two alone (power: rates over speeds).
    nodes = table.nodes["incline"]
    assert nodes.shape == (CRITICAL_BISECTIONS, *table.critical.shape)
    np.testing.assert_array_equal(nodes[-1], table.critical)
    assert np.all(np.diff(nodes, axis=0) >= 0)
    for key in table.critical_values:
        np.testing.assert_array_equal(table.nodes[key][-1], table.critical_values[key])
    bracketed = (table.critical > 0) & (table.critical < table.inclines[-1])
    below = table.inclines[np.searchsorted(table.inclines, table.critical, side="right") - 1]
    assert np.all(nodes[:, bracketed] >= below[bracketed] - 1e-15)
    inner = (nodes[:-1] > below) & (nodes[:-1] < nodes[-1])  # the nodes strictly inside a last interval
    assert inner.sum() > table.critical.size  # on average more than one per column
    k, m = list(table.mus).index(0.5), list(table.kss).index(100.0)
    j = int(np.flatnonzero(inner[:, :, k, m].any(axis=0))[0])  # the first course with a node inside
    e = int(np.flatnonzero(inner[:, j, k, m])[0])
    x, c = nodes[e, j, k, m], table.courses[j]
    assert table.cot(x, c, 0.5, 100.0) == pytest.approx(table.nodes["cot_no_regen"][e, j, k, m], rel=1e-12)
    assert table.speed(x, c, 0.5, 100.0) == pytest.approx(table.nodes["speed_mps"][e, j, k, m], rel=1e-12)
    lin = table.with_interpolation("linear")
    x0 = max(below[j, k, m], *nodes[:e, j, k, m])
    mid = 0.5 * (x0 + x)
    want = 0.5 * (float(lin.cot(x0, c, 0.5, 100.0)) + table.nodes["cot_no_regen"][e, j, k, m])
    assert lin.cot(mid, c, 0.5, 100.0) == pytest.approx(want, rel=1e-12)
    # The nodes are the simulator's own values there.
    r = simulate(RobotParams(), Surface(mu=0.5, k_s=100.0), incline=x, course=c)
    assert r.feasible and table.nodes["cot_no_regen"][e, j, k, m] == pytest.approx(r.cot_no_regen, rel=1e-9)
    assert table.nodes["speed_mps"][e, j, k, m] == pytest.approx(r.speed_mps, rel=1e-9)


def test_fall_line_calls_and_mirror_courses(table):
    for slope in (-0.3, -0.1, 0.0, 0.15, 0.3):
        course = 0.0 if slope >= 0 else math.pi
        assert table.cot(slope, 0.5, 100.0) == table.cot(abs(slope), course, 0.5, 100.0)
    for course in (0.4, 1.2, 2.5):
        assert table.cot(0.25, -course, 0.6, 300.0) == table.cot(0.25, course, 0.6, 300.0)
        assert table.crab(0.25, -course, 0.6, 300.0) == -table.crab(0.25, course, 0.6, 300.0)
    assert table.crab(0.25, math.pi / 2, 0.5, 100.0) < 0  # uphill on the right: turned right, into the slope
    # 2 pi + 0.3 folds onto 0.3 to within an ulp, which the exact gravity term of the default reading carries
    assert table.cot(0.2, 2 * math.pi + 0.3, 0.5, 100.0) == pytest.approx(table.cot(0.2, 0.3, 0.5, 100.0), rel=1e-14)
    # the normalised reading: 2 pi + 0.3 folds to 0.3 up to the wrap's rounding, which its gravity term's cos sees
    norm = table.with_interpolation("normalised")
    assert norm.cot(0.2, 2 * math.pi + 0.3, 0.5, 100.0) == pytest.approx(norm.cot(0.2, 0.3, 0.5, 100.0), rel=1e-14)
    assert norm.cot(math.nan, 0.5, 100.0) == math.inf


def test_a_traverse_costs_more_than_level_ground_and_less_than_the_climb(table):
    level = table.cot(0.0, 0.0, 0.5, 100.0)
    for inc in (0.1, 0.2, 0.3):
        across = table.cot(inc, math.pi / 2, 0.5, 100.0)
        assert level < across < table.cot(inc, 0.0, 0.5, 100.0)


def test_monotone_where_the_data_is(table):
    k, m = list(table.mus).index(0.5), list(table.kss).index(100.0)
    up = table.inclines <= table.critical[0, k, m]
    data = table.arrays["cot_no_regen"][up, 0, k, m]
    assert np.all(np.diff(data) > 0)  # COT rises with the incline straight up on this surface
    fine = np.linspace(0.0, table.critical[0, k, m], 500)
    assert np.all(np.diff(table.cot(fine, 0.0, 0.5, 100.0)) >= 0)


def test_out_of_range_surface_raises_with_the_range(table):
    with pytest.raises(ValueError, match=r"'mu' must be within the table's range \[0.1, 1.2\]: 1.5"):
        table.cot(0.1, 1.5, 100.0)
    with pytest.raises(ValueError, match=r"'k_s' must be within .*\[20, 100000\]"):
        table.speed(0.1, 0.0, 0.5, np.array([100.0, 5.0]))
    with pytest.raises(ValueError, match="'mu'"):
        table.cot(0.1, math.nan, 100.0)
    with pytest.raises(TypeError, match="incline, course, mu, k_s"):
        table.cot(0.1, 0.5)


def test_impassable_is_inf_never_extrapolated_and_says_why(table):
    assert table.cot(0.61, 0.0, 0.5, 100.0) == math.inf  # beyond the table
    assert table.cot(-0.7, 0.5, 100.0) == math.inf
    crit = table.critical_slope(0.5, 100.0)
    assert table.cot(crit + 1e-3, 0.5, 100.0) == math.inf
    assert table.speed(crit + 1e-3, 0.5, 100.0) == 0.0
    assert math.isnan(table.crab(crit + 1e-3, 0.0, 0.5, 100.0))
    assert not table.feasible(0.55, 0.5, 100.0) and table.feasible(0.1, 0.5, 100.0)
    assert table.coc(0.0, 0.5, 100.0) == math.inf and math.isfinite(table.coc(0.2, 0.5, 100.0))
    assert table.cot(math.nan, 0.5, 100.0) == math.inf
    # Steeper than atan(mu) the feet cannot hold the robot on any course: the simulator says "slides".
    for course in table.courses:
        assert table.reason(0.5, course, 0.5, 100.0) == "slides"
    assert table.reason(0.1, 0.0, 0.5, 100.0) is None


@pytest.mark.parametrize("course", [0.0, math.pi / 2])
def test_critical_incline_brackets_the_simulator(table, course):
    # The bisection's bracket, re-simulated: a gait at the critical incline, a failure one bisection step above.
    j = int(np.argmin(np.abs(table.courses - course)))
    crit = table.critical_incline(table.courses[j], 0.5, 100.0)
    assert 0.3 < crit < 0.47
    assert simulate(surface=Surface(0.5, 100.0), incline=crit, course=table.courses[j]).feasible
    assert not simulate(surface=Surface(0.5, 100.0), incline=crit + STEP, course=table.courses[j]).feasible
    # More friction walks steeper.
    assert table.critical_incline(course, 0.8, 1e4) > table.critical_incline(course, 0.5, 1e4)


def test_optimal_climb_slope_minimises_coc(table):
    opt = table.optimal_climb_slope(0.5, 100.0)
    assert 0.0 < opt < table.critical_slope(0.5, 100.0)
    best = table.coc(opt, 0.5, 100.0)
    for other in (opt - 0.06, opt + 0.06):
        assert table.coc(other, 0.5, 100.0) > best
    assert np.shape(table.optimal_climb_slope(np.array([0.5, 0.8]), 100.0)) == (2,)


def test_best_climbing_course_turns_off_the_fall_line_near_the_critical_slope(table):
    # Walking across a slope costs lateral sliding and a crab, so for this robot a course off the fall line pays
    # little on gentle planes and a lot only close to the critical slope (mu 0.5, 100 N/m: measured 1 % at the
    # optimal climbing slope, 6 % and a course of ~1 rad at 0.38 rad). COC from the interpolated COT and the
    # exact height gained per metre.
    crit = table.critical_slope(0.5, 100.0)
    inc = crit - 0.03
    course, coc = table.best_climb_course(inc, 0.5, 100.0)
    assert 0.3 < course < math.pi / 2 and coc < 0.97 * table.coc(inc, 0.0, 0.5, 100.0)
    for other in (course - 0.05, course + 0.05):
        assert table.coc(inc, other, 0.5, 100.0) >= coc
    gentle = table.optimal_climb_slope(0.5, 100.0)
    course, coc = table.best_climb_course(gentle, 0.5, 100.0)
    assert coc > 0.97 * table.coc(gentle, 0.0, 0.5, 100.0)
    assert math.isnan(table.best_climb_course(0.55, 0.5, 100.0)[0])  # steeper than atan(mu): no course climbs
    # The COC the query computes is the simulator's at the grid points.
    k, m = list(table.mus).index(0.5), list(table.kss).index(100.0)
    for i, j in ((5, 0), (10, 2), (15, 3)):
        stored = table.arrays["coc"][i, j, k, m]
        assert table.coc(table.inclines[i], table.courses[j], 0.5, 100.0) == pytest.approx(stored, rel=1e-12)


def test_downhill_costs_less_than_flat_and_regen_can_go_negative(table):
    assert table.cot(-0.1, 0.5, 100.0) < table.cot(0.0, 0.5, 100.0)
    assert table.cot(-0.3, 0.5, 100.0, regen=True) < 0 <= table.cot(-0.3, 0.5, 100.0)
    assert table.min_cot_per_metre(0.5, 100.0) <= table.cot(-0.1, 0.5, 100.0)


def test_small_build_round_trip_and_executor_gives_identical_arrays(small):
    path, built = small
    loaded = CotTable.load(path)
    assert loaded.metadata["checksum"] == built.metadata["checksum"]
    grid = TableGrid(
        inclines=tuple(built.inclines), courses=tuple(built.courses), mus=tuple(built.mus), kss=tuple(built.kss)
    )
    with ThreadPoolExecutor(max_workers=2) as ex:
        again = build_table(grid=grid, executor=ex)
    assert again.metadata["checksum"] == built.metadata["checksum"]
    r = simulate(surface=Surface(0.6, 500.0), incline=0.2, course=math.pi / 2)
    assert loaded.cot(0.2, math.pi / 2, 0.6, 500.0) == pytest.approx(r.cot_no_regen, rel=1e-12)
    assert loaded.crab(0.2, math.pi / 2, 0.6, 500.0) == pytest.approx(r.crab, rel=1e-12)
    # A fall-line grid from 1-D slopes: inclines |slope| and courses 0 and pi.
    g = TableGrid(slopes=(-0.2, 0.1, 0.3), mus=(0.4, 0.6), kss=(50.0, 500.0))
    assert g.inclines == (0.0, 0.1, 0.2, 0.3) and g.courses == (0.0, math.pi)


def _rewrite(src, dst, *, drop=None, change=None, metadata=None):
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    if drop:
        data.pop(drop)
    if change:
        key, value = change
        a = data[key].copy()
        a.flat[0] = value
        data[key] = a
    if metadata:
        md = json.loads(str(data["metadata"]))
        md.update(metadata)
        data["metadata"] = np.array(json.dumps(md))
    np.savez(dst, **data)


def test_bad_files_are_refused_with_the_file_and_the_fix(small, tmp_path):
    path, _ = small
    with pytest.raises(TableError, match=r"not found: .*nope.npz; rebuild it with: hexcot table build"):
        CotTable.load(tmp_path / "nope.npz")
    raw = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TableError, match=r"trunc.npz is unreadable or corrupt"):
        CotTable.load(tmp_path / "trunc.npz")
    (tmp_path / "junk.npz").write_text("not a table")
    with pytest.raises(TableError, match="junk.npz"):
        CotTable.load(tmp_path / "junk.npz")
    _rewrite(path, tmp_path / "nokey.npz", drop="coc")
    with pytest.raises(TableError, match=r"lacks \['coc'\]"):
        CotTable.load(tmp_path / "nokey.npz")
    _rewrite(path, tmp_path / "tampered.npz", change=("cot_no_regen", 0.123))
    with pytest.raises(TableError, match="fails its checksum"):
        CotTable.load(tmp_path / "tampered.npz")
    _rewrite(path, tmp_path / "tampered_crit.npz", change=("critical_cot_no_regen", 0.123))
    with pytest.raises(TableError, match="fails its checksum"):
        CotTable.load(tmp_path / "tampered_crit.npz")
    _rewrite(path, tmp_path / "old.npz", metadata={"model_version": "ssl-0"})
    with pytest.raises(
        TableError, match=rf"model version 'ssl-0', but this code is '{MODEL_VERSION}'.*hexcot table build"
    ):
        CotTable.load(tmp_path / "old.npz")
    # The previous layout (ssl-4: no motor quantities), e.g. a user's catalogue table, is refused with the fix.
    _rewrite(path, tmp_path / "ssl4.npz", drop="tau2_leg", metadata={"model_version": "ssl-4"})
    with pytest.raises(TableError, match=r"ssl4.npz was built with model version 'ssl-4'.*rebuild it with: hexcot"):
        CotTable.load(tmp_path / "ssl4.npz")
    _rewrite(path, tmp_path / "nomotor.npz", drop="tau2_shared")
    with pytest.raises(TableError, match=r"lacks \['tau2_shared'\]"):
        CotTable.load(tmp_path / "nomotor.npz")
    # The previous layout (ssl-6: no last-interval nodes) is refused with the fix, by its version or its keys.
    _rewrite(path, tmp_path / "ssl6.npz", drop="nodes_incline", metadata={"model_version": "ssl-6"})
    with pytest.raises(TableError, match=r"ssl6.npz was built with model version 'ssl-6'.*rebuild it with: hexcot"):
        CotTable.load(tmp_path / "ssl6.npz")
    _rewrite(path, tmp_path / "nonodes.npz", drop="nodes_incline")
    with pytest.raises(TableError, match=r"lacks \['nodes_incline'\]"):
        CotTable.load(tmp_path / "nonodes.npz")
    _rewrite(path, tmp_path / "tampered_nodes.npz", change=("nodes_cot_regen", 0.123))
    with pytest.raises(TableError, match="fails its checksum"):
        CotTable.load(tmp_path / "tampered_nodes.npz")


def test_failed_save_leaves_the_old_file_and_no_temporary(small, tmp_path, monkeypatch):
    path, built = small
    target = tmp_path / "t.npz"
    built.save(target)
    before = target.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError, match="disk full"):
        built.save(target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npz"]


@pytest.mark.parametrize("quantity", ["cot", "cot_regen", "speed"])
def test_planes_gives_the_bits_of_one_query_per_pair(table, small, quantity):
    # The separable evaluation (each plane's columns read once per table node, combined per surface) must be the
    # table's own interpolation, bit for bit: on random planes and surfaces, on grid nodes (weights 0 and 1),
    # on impassable planes (inf / speed 0) and for courses off the axis (folded).
    rng = np.random.default_rng(7)
    for t in (table, small[1]):
        n = 4000
        incline = np.concatenate([rng.uniform(-0.02, t.inclines[-1] + 0.05, n), t.inclines])
        course = np.concatenate([rng.uniform(-np.pi, 2 * np.pi, n), rng.choice(t.courses, t.inclines.size)])
        mus = np.concatenate([rng.uniform(t.mus[0], t.mus[-1], 12), t.mus, [t.mus[0], t.mus[-1]]])
        kss = np.concatenate([np.exp(rng.uniform(t._logk[0], t._logk[-1], 12)), t.kss[: t.mus.size], t.kss[[-1, 0]]])
        got = t.planes(quantity, incline, course, mus, kss)
        one = t.speed if quantity == "speed" else functools.partial(t.cot, regen=quantity == "cot_regen")
        want = np.array(
            [
                one(incline, course, np.full(incline.size, m), np.full(incline.size, k))
                for m, k in zip(mus, kss, strict=True)
            ]
        )
        assert got.shape == (mus.size, incline.size)
        assert np.array_equal(got.view(np.int64), want.view(np.int64))
        fill = 0.0 if quantity == "speed" else math.inf
        assert 0.05 < (got == fill).mean() < 0.9  # passable and impassable planes both covered


def test_planes_skips_the_pairs_beyond_their_bound(table):
    incline = np.array([0.1, 0.2, 0.3])
    course = np.zeros(3)
    key = np.array([1.0, 2.0, 3.0])
    got = table.planes("cot", incline, course, [0.5, 0.8], [100.0, 100.0], key=key, bound=np.array([1.5, 2.0]))
    full = table.planes("cot", incline, course, [0.5, 0.8], [100.0, 100.0])
    assert np.isfinite(full).all()
    assert np.array_equal(got, np.where(key[None, :] <= np.array([1.5, 2.0])[:, None], full, np.inf))
    assert got[0, 0] == table.cot(0.1, 0.0, 0.5, 100.0) and math.isinf(got[0, 1]) and math.isinf(got[1, 2])
    assert table.planes("speed", incline, course, [0.5], [100.0], key=key, bound=[0.0])[0].tolist() == [0.0] * 3
    with pytest.raises(ParameterError, match="'mu' must be within"):
        table.planes("cot", incline, course, [2.0], [100.0])
    with pytest.raises(ParameterError, match="'quantity' must be one of"):
        table.planes("coc", incline, course, [0.5], [100.0])
    with pytest.raises(ParameterError, match="'key' must have one value per plane"):
        table.planes("cot", incline, course, [0.5], [100.0], key=key[:2], bound=[1.0])


def test_every_interpolation_keeps_grid_points_and_planes_bits(table):
    power, lin, table = table, table.with_interpolation("linear"), table.with_interpolation("normalised")
    assert table.interpolation == "normalised" and lin.interpolation == "linear" and power.interpolation == "power"
    assert lin.with_interpolation("normalised").cot(0.31, 0.17, 0.454, 247.0) == table.cot(0.31, 0.17, 0.454, 247.0)
    with pytest.raises(ParameterError, match="'interpolation' must be one of"):
        table.with_interpolation("cubic")
    i, j, k, m = 12, 3, 4, 2
    inc, c, mu, ks = table.inclines[i], table.courses[j], table.mus[k], table.kss[m]
    assert lin.cot(inc, c, mu, ks) == table.arrays["cot_no_regen"][i, j, k, m]
    assert table.cot(inc, c, mu, ks) == pytest.approx(table.arrays["cot_no_regen"][i, j, k, m], rel=1e-12)
    assert power.cot(inc, c, mu, ks) == pytest.approx(table.arrays["cot_no_regen"][i, j, k, m], rel=1e-12)
    rng = np.random.default_rng(7)
    inc = rng.uniform(0.0, 0.6, 400)
    crs = rng.uniform(-math.pi, math.pi, 400)
    mus = rng.uniform(0.1, 1.2, 5)
    kss = np.exp(rng.uniform(math.log(20.0), math.log(1e5), 5))
    for t in (table, lin, power):
        for quantity in ("cot", "cot_regen", "speed"):
            got = t.planes(quantity, inc, crs, mus, kss)
            for s in range(mus.size):
                args = (inc, crs, mus[s], kss[s])
                want = t.speed(*args) if quantity == "speed" else t.cot(*args, regen=quantity == "cot_regen")
                np.testing.assert_array_equal(got[s], want)  # bit for bit
        # plain Python (a few queries) and compiled (many) give the same bits
        few = np.array([t.cot(a, c, mus[0], kss[0]) for a, c in zip(inc[:50], crs[:50], strict=True)])
        np.testing.assert_array_equal(few, t.cot(np.tile(inc[:50], 6), np.tile(crs[:50], 6), mus[0], kss[0])[:50])
        # impassable exactly above the interpolated critical incline
        crit = t.critical_incline(1.0, 0.45, 300.0)
        assert math.isfinite(t.cot(crit - 1e-9, 1.0, 0.45, 300.0))
        assert t.cot(crit + 1e-9, 1.0, 0.45, 300.0) == math.inf
