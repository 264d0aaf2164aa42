"""Monte Carlo ranges and routes under uncertain inputs (planner.uncertainty): seeded, on small terrains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexcot.costmodel.params import Surface
from hexcot.planner import Battery, Cell, Query, Terrain, reachable
from hexcot.planner.costs import TableEdgeCost
from hexcot.planner.errors import UncertaintyError
from hexcot.planner.uncertainty import (
    MAX_SAMPLES,
    Distribution,
    Uncertainty,
    draw,
    split_legend,
    uncertain_mission,
    uncertain_range,
    uncertain_route,
)

SURFACE = Surface(mu=0.5, k_s=1e5)
DX = 0.05
BUDGET_J = 0.043  # about 1.5 m on level ground at mu 0.5 (0.0285 J/m)


@pytest.fixture(scope="module")
def strip() -> Terrain:
    return Terrain(np.zeros((9, 61)), DX)


@pytest.fixture(scope="module")
def query() -> Query:
    return Query.of(surface=SURFACE)


def _battery(budget_j: float) -> Battery:
    return Battery(budget_j / 3600.0)


def test_flat_mu_matches_closed_form(strip, query):
    """P(reach the cell at distance r) = P(e(mu) r <= budget), e(mu) the table's level-ground energy per metre,
    within 3 standard errors, for cells along the grid's row (where the graph's paths are exact)."""
    mu = Distribution.normal("mu", 0.5, 0.1, 0.3, 0.7)
    n = 100
    rng = uncertain_range(strip, Cell(4, 0), _battery(BUDGET_J), Uncertainty(samples=n, seed=7, mu=mu), query=query)
    # the closed form by quadrature over the cut normal
    grid = np.linspace(0.3, 0.7, 4001)
    pdf = np.exp(-0.5 * ((grid - 0.5) / 0.1) ** 2)
    pdf /= np.trapezoid(pdf, grid)
    cost = TableEdgeCost(query.table, query.robot)
    per_m, _ = cost(np.ones_like(grid), np.zeros_like(grid), grid, np.full_like(grid, SURFACE.k_s))
    checked = []
    for col in (26, 30, 34, 38, 42):
        r = col * DX
        p_exact = float(np.trapezoid(pdf * (per_m * r <= BUDGET_J), grid))
        p = float(rng.probability_reach[4, col])
        se = math.sqrt(max(p_exact * (1 - p_exact), 1e-12) / n)
        assert abs(p - p_exact) <= 3 * se + 1e-9, (col, p, p_exact, se)
        checked.append(p)
    assert checked[0] > 0.8 and checked[-1] < 0.2  # the cells span the transition: the test can fail
    assert all(a >= b for a, b in zip(checked, checked[1:], strict=False))  # farther is never likelier


def test_zero_spread_is_the_nominal_range(strip, query):
    unc = Uncertainty(samples=4, seed=1, mu=Distribution.normal("mu", 0.5, 0.0), capacity_rel_sd=0.0)
    battery = _battery(BUDGET_J)
    got = uncertain_range(strip, Cell(4, 30), battery, unc, query=query, round_trip=True)
    nominal = reachable(strip, Cell(4, 30), battery, query=query, round_trip=True)
    assert np.array_equal(got.nominal.energy_to_reach, nominal.energy_to_reach)
    assert np.array_equal(got.probability_return, nominal.reachable.astype(float))
    one_way = nominal.energy_to_reach <= battery.budget_j
    assert np.array_equal(got.probability_reach, one_way.astype(float))
    assert set(np.unique(got.probability_reach)) <= {0.0, 1.0}


def test_same_seed_same_maps_and_another_seed_differs(strip, query):
    mu = Distribution.uniform("mu", 0.35, 0.65)
    args = (strip, Cell(4, 0), _battery(BUDGET_J))
    a = uncertain_range(*args, Uncertainty(samples=12, seed=5, mu=mu, capacity_rel_sd=0.1), query=query)
    b = uncertain_range(*args, Uncertainty(samples=12, seed=5, mu=mu, capacity_rel_sd=0.1, workers=1), query=query)
    c = uncertain_range(*args, Uncertainty(samples=12, seed=6, mu=mu, capacity_rel_sd=0.1), query=query)
    assert np.array_equal(a.probability_reach, b.probability_reach)  # threads or not
    assert not np.array_equal(a.probability_reach, c.probability_reach)


def test_probabilities_monotone_in_the_budget(strip, query):
    unc = Uncertainty(samples=12, seed=2, mu=Distribution.normal("mu", 0.5, 0.1, 0.3, 0.7), capacity_rel_sd=0.05)
    maps = [
        uncertain_range(strip, Cell(4, 30), _battery(b), unc, query=query, round_trip=True).probability_return
        for b in (0.03, 0.05, 0.08)
    ]
    assert np.all(maps[1] >= maps[0]) and np.all(maps[2] >= maps[1])
    assert maps[2].sum() > maps[0].sum()


def test_contours_and_standard_error(strip, query):
    unc = Uncertainty(samples=16, seed=3, mu=Distribution.normal("mu", 0.5, 0.1, 0.3, 0.7))
    rng = uncertain_range(strip, Cell(4, 30), _battery(BUDGET_J), unc, query=query)
    out = rng.to_dict(strip)
    levels = out["probability_contours"]
    assert list(levels) == ["0.5", "0.9", "0.95"]
    areas = [levels[k]["area_m2"] for k in levels]
    assert areas[0] >= areas[1] >= areas[2] > 0
    assert levels["0.5"]["cells"] == int((rng.probability_reach >= 0.5).sum())
    se = rng.standard_error()
    p = rng.probability_reach
    assert np.allclose(se, np.sqrt(p * (1 - p) / 16))
    assert out["standard_error"]["probability_max"] == pytest.approx(float(se.max()))


def test_route_quantiles_and_success(strip, query):
    battery = _battery(BUDGET_J)
    zero = Uncertainty(samples=5, seed=1, mu=Distribution.normal("mu", 0.5, 0.0))
    got = uncertain_route(strip, Cell(4, 0), Cell(4, 40), zero, query=query, battery=battery)
    q = got.quantiles
    e = got.nominal.battery_j
    assert q.mean == q.p5 == q.p50 == q.p95 == e  # zero spread: exactly the nominal energy
    assert got.success_probability == (1.0 if e <= battery.budget_j else 0.0)
    spread = Uncertainty(samples=24, seed=4, mu=Distribution.normal("mu", 0.5, 0.1, 0.3, 0.7))
    got = uncertain_route(strip, Cell(4, 0), Cell(4, 16), spread, query=query, battery=battery, round_trip=True)
    q = got.quantiles
    assert q.p5 <= q.p50 <= q.p95 and q.p5 < q.p95
    there_back = got.energies
    assert got.success_probability == pytest.approx(float(np.mean(there_back <= battery.budget_j)))
    out = got.to_dict(profile=False)
    assert set(out["energy_quantiles_j"]) >= {"p5", "p50", "p95", "mean"}
    assert 0 < out["success_probability"] < 1  # 2 x 0.8 m at 0.02-0.035 J/m on 0.043 J: some fail


def test_draws_are_common_random_numbers(query):
    narrow = draw(Uncertainty(samples=50, seed=9, mu=Distribution.normal("mu", 0.5, 0.05)), query)
    wide = draw(Uncertainty(samples=50, seed=9, mu=Distribution.normal("mu", 0.5, 0.1)), query)
    a = np.array([s.mu for s in narrow.surfaces]) - 0.5
    b = np.array([s.mu for s in wide.surfaces]) - 0.5
    assert np.all(np.sign(a) == np.sign(b)) and np.all(np.abs(b) >= np.abs(a))
    mus = np.array([s.mu for s in wide.surfaces])
    assert mus.min() >= float(query.table.mus[0])  # cut to the table's grid


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Distribution.normal("mu", 0.5, -0.1), r"'mu.sd' must be >= 0: -0.1"),
        (lambda: Distribution.of("mu", {"mean": 0.05, "sd": 0.01}), None),  # refused by the table below
        (lambda: Uncertainty(samples=MAX_SAMPLES + 1), rf"'samples' must be between 1 and {MAX_SAMPLES}"),
        (lambda: Uncertainty(samples=4, capacity_rel_sd=-0.1), r"'capacity_rel_sd' must be in"),
        (lambda: Uncertainty.of(samples=4, surface=SURFACE, mu_sd=-0.1), r"'mu_sd' must be >= 0: -0.1"),
        (lambda: Distribution.of("mu", {"uniform": [0.6, 0.4]}), r"'mu.uniform' must be \[lo, hi\]"),
        (lambda: Distribution.of("mu", {"mean": 0.5}), r"'mu' must be"),
    ],
)
def test_refusals(make, match):
    if match is None:
        make()  # builds; the grid check is the search's
        return
    with pytest.raises(UncertaintyError, match=match):
        make()


def test_mu_below_the_table_is_refused(strip, query):
    for spec, field in (({"mean": 0.05, "sd": 0.01}, "mu.mean"), ({"uniform": [0.05, 0.5]}, "mu"),
                        ({"mean": 0.5, "sd": 0.1, "min": 0.05}, "mu.min")):  # fmt: skip
        unc = Uncertainty(samples=2, mu=Distribution.of("mu", spec))
        with pytest.raises(UncertaintyError, match=rf"'{field}' must lie within the COT table's mu axis \[0.1, "):
            uncertain_range(strip, Cell(4, 0), _battery(BUDGET_J), unc, query=query)


def test_mu_needs_one_surface(strip):
    unc = Uncertainty(samples=2, mu=Distribution.normal("mu", 0.5, 0.1))
    with pytest.raises(UncertaintyError, match="one surface on every cell"):
        uncertain_range(strip, Cell(4, 0), _battery(BUDGET_J), unc, query=Query.of())


def test_capacity_alone_thresholds_the_nominal_costs(strip, query):
    """Only the battery uncertain: each sample's map is the nominal cost within the sample's budget."""
    unc = Uncertainty(samples=40, seed=11, capacity_rel_sd=0.2)
    battery = _battery(BUDGET_J)
    got = uncertain_range(strip, Cell(4, 30), battery, unc, query=query, round_trip=True)
    factors = draw(unc, query).capacity
    assert factors.min() >= 1 - 3 * 0.2 and factors.max() <= 1 + 3 * 0.2 and factors.std() > 0.1
    both = got.nominal.energy_to_reach + got.nominal.energy_to_return
    want = np.mean([both <= battery.budget_j * f for f in factors], axis=0)
    assert np.array_equal(got.probability_return, want)
    assert 0 < got.probability_return[4, 30 + 15] < 1  # 0.75 m out and back: about the nominal budget's edge


def test_more_spread_never_shrinks_the_uncertainty_band(strip, query):
    """With common random numbers a wider mu spread moves every sample outwards along its quantile: the cells
    some but not all samples reach (the band around the 0.5 contour) only grow."""
    battery = _battery(BUDGET_J)
    bands = []
    for sd in (0.03, 0.06, 0.12):
        unc = Uncertainty(samples=16, seed=8, mu=Distribution.normal("mu", 0.5, sd, 0.2, 0.8))
        p = uncertain_range(strip, Cell(4, 30), battery, unc, query=query).probability_reach
        bands.append((p > 0) & (p < 1))
    assert np.all(bands[1] >= bands[0]) and np.all(bands[2] >= bands[1])
    assert bands[2].sum() > bands[0].sum() > 0


def test_a_missions_planned_tour_under_zero_spread_costs_its_nominal_battery_energy(strip, query):
    unc = Uncertainty.of(samples=4, seed=2, surface=SURFACE, mu_sd=0.0)
    wps = [Cell(4, 20), Cell(4, 40)]
    m = uncertain_mission(strip, Cell(4, 5), wps, unc, query=query, battery=_battery(1.0), return_to_start=True)
    assert np.allclose(m.energies, m.nominal.battery_j, rtol=1e-12, atol=0)
    assert m.success_probability == 1.0
    assert m.to_dict()["energy_quantiles_j"]["p50"] == pytest.approx(m.nominal.battery_j, rel=1e-12)


def test_a_missions_success_is_the_share_of_sampled_batteries_that_cover_the_planned_tour(strip, query):
    wps = [Cell(4, 20), Cell(4, 40)]
    unc = Uncertainty.of(samples=64, seed=5, surface=SURFACE, capacity_rel_sd=0.2)
    nominal = uncertain_mission(strip, Cell(4, 5), wps, Uncertainty.of(samples=1, seed=0, surface=SURFACE),
                                query=query, return_to_start=True).nominal  # fmt: skip
    budget = nominal.battery_j  # the nominal battery covers the tour exactly: about half the samples do
    m = uncertain_mission(strip, Cell(4, 5), wps, unc, query=query, battery=_battery(budget), return_to_start=True)
    caps = draw(unc, query).capacity
    assert m.success_probability == float(np.mean(m.nominal.battery_j <= _battery(budget).budget_j * caps))
    assert 0.2 < m.success_probability < 0.8
    # mu uncertain, a low-friction sample walks the same tour at another cost; none is cheaper than gravity allows
    low = uncertain_mission(
        strip, Cell(4, 5), wps, Uncertainty.of(samples=8, seed=1, surface=SURFACE, mu_sd=0.1), query=query,
        battery=_battery(budget), return_to_start=True,
    )  # fmt: skip
    assert low.energies.min() > 0 and not np.all(low.energies == low.energies[0])


@pytest.fixture(scope="module")
def ridge() -> Terrain:
    # A ridge 5 cm high with 0.37 rad flanks across the whole map but a flat gap along its bottom rows: on mu 0.45
    # the least-energy route climbs it, 0.35 rad on its path, where a robot on mu below ~0.41 cannot walk.
    x = np.arange(40) * DX
    h = np.tile(np.clip(0.05 - np.abs(x - 1.0) * math.tan(0.37), 0.0, None), (60, 1))
    h[-4:, :] = 0.0
    return Terrain(h, DX)


def test_the_robust_route_arrives_more_often_than_the_nominal_one(ridge):
    query = Query.of(surface=Surface(0.45, 100.0))
    unc = Uncertainty(samples=16, seed=3, mu=Distribution.normal("mu", 0.45, 0.05, 0.3, 0.6))
    battery = Battery(0.0002)  # 0.72 J: every path here fits it where it can be walked
    got = uncertain_route(ridge, (0.25, 2.6), (1.75, 2.6), unc, query=query, battery=battery, robust=True)
    rb = got.robust
    assert rb is not None and rb.candidates >= 2
    # Followed whatever the ground turns out to be, the nominal route fails on the samples of low mu (2 of 16 with
    # this seed); each sample's own route succeeds (another path each), and the robust path on all of them.
    assert got.success_probability == 1.0
    assert rb.nominal_success_probability == pytest.approx(14 / 16)
    assert rb.success_probability == 1.0 > rb.nominal_success_probability
    assert rb.source.startswith("sample ") and not np.array_equal(rb.route.cells, got.nominal.cells)
    # Each candidate is priced exactly: the robust path's energy on every sample is that sample's graph's price of
    # its cells, and the nominal path's inf exactly where the sample cannot walk it.
    assert np.all(np.isfinite(rb.energies)) and int(np.sum(np.isinf(rb.nominal_energies))) == 2
    assert rb.route.energy_j >= got.nominal.energy_j  # the nominal route is the cheapest on the nominal inputs
    out = got.to_dict(profile=False)
    assert out["uncertainty"]["robust"] is True and out["robust"]["source"] == rb.source
    assert out["robust"]["success_probability"] == 1.0 and out["robust"]["standard_error"]["success_probability"] == 0
    assert out["energy_j"] == rb.route.energy_j and got.route is rb.route  # the report is the route to follow
    assert out["robust"]["nominal_energy_j"] == got.nominal.energy_j


def test_without_spread_the_robust_route_is_the_nominal_one(ridge):
    query = Query.of(surface=Surface(0.45, 100.0))
    zero = Uncertainty(samples=4, seed=1, mu=Distribution.normal("mu", 0.45, 0.0))
    got = uncertain_route(ridge, (0.25, 2.6), (1.75, 2.6), zero, query=query, battery=Battery(0.0002), robust=True)
    assert got.robust.source == "nominal" and got.robust.candidates == 1
    np.testing.assert_allclose(got.robust.energies, got.nominal.battery_j, rtol=1e-12)  # a sum in another order
    assert got.robust.route is got.nominal
    assert uncertain_route(ridge, (0.25, 2.6), (1.75, 2.6), zero, query=query).robust is None  # not asked for


def test_the_point_of_no_return_at_a_confidence_is_the_closed_form_on_flat_ground(strip, query):
    # Flat ground, straight along a row: having walked d, the way back is d again, so vertex i is safe on a sample
    # iff 2 COT(mu_s) m g d_i <= its budget; the probability at each vertex is the share of samples where it holds.
    from hexcot.planner.graph import default_table

    battery = _battery(BUDGET_J)
    unc = Uncertainty(samples=24, seed=5, mu=Distribution.normal("mu", 0.5, 0.1, 0.3, 0.7))
    got = uncertain_route(strip, Cell(4, 0), Cell(4, 40), unc, query=query, battery=battery, confidence=0.9)
    nr = got.no_return
    d = got.nominal.cum_distance_m
    draws = draw(unc, query)
    table = default_table()
    per_m = np.array([table.cot(0.0, s.mu, s.k_s) for s in draws.surfaces]) * query.robot.mass * 9.81
    want = np.mean(2.0 * per_m[:, None] * d[None, :] <= battery.budget_j * draws.capacity[:, None] + 1e-15, axis=0)
    np.testing.assert_array_equal(nr.probability, want)
    assert nr.probability[0] == 1.0 and nr.probability[-1] == 0.0 and 0.0 < nr.probability[15] < 1.0
    assert nr.index == int(np.flatnonzero(want >= 0.9)[-1])
    # more cautious than the nominal inputs' point of no return (vertex 13, 0.65 m, against 15, 0.75 m, here)
    assert nr.index < got.nominal.battery.point_of_no_return
    # A higher confidence never moves it further out; the JSON names the vertex.
    assert (
        got.no_return.index
        >= uncertain_route(
            strip, Cell(4, 0), Cell(4, 40), unc, query=query, battery=battery, confidence=0.99
        ).no_return.index
    )
    out = got.to_dict(profile=False)["no_return"]
    assert out["confidence"] == 0.9 and out["point_of_no_return"]["index"] == nr.index
    assert out["point_of_no_return"]["distance_m"] == pytest.approx(d[nr.index])


def test_without_spread_the_confident_point_of_no_return_is_the_nominal_one(strip, query):
    battery = _battery(BUDGET_J)
    zero = Uncertainty(samples=3, seed=1, mu=Distribution.normal("mu", 0.5, 0.0))
    got = uncertain_route(strip, Cell(4, 0), Cell(4, 40), zero, query=query, battery=battery, confidence=0.95)
    assert set(np.unique(got.no_return.probability)) <= {0.0, 1.0}
    assert got.no_return.index == got.nominal.battery.point_of_no_return is not None
    with pytest.raises(UncertaintyError, match=r"'confidence' must be in \(0, 1\]: 1.5"):
        uncertain_route(strip, Cell(4, 0), Cell(4, 40), zero, query=query, battery=battery, confidence=1.5)
    with pytest.raises(UncertaintyError, match="'confidence' needs a battery"):
        uncertain_route(strip, Cell(4, 0), Cell(4, 40), zero, query=query, confidence=0.9)


def test_a_mission_at_a_confidence_drops_the_waypoint_that_raises_its_success_most(strip, query):
    wps = [Cell(4, 20), Cell(4, 40)]
    one = Uncertainty.of(samples=1, seed=0, surface=SURFACE)
    budget = uncertain_mission(strip, Cell(4, 5), wps, one, query=query, return_to_start=True).nominal.battery_j
    unc = Uncertainty.of(samples=64, seed=5, surface=SURFACE, capacity_rel_sd=0.2)
    plain = uncertain_mission(strip, Cell(4, 5), wps, unc, query=query, battery=_battery(budget), return_to_start=True)
    assert not plain.nominal.dropped and plain.success_probability < 0.9  # the nominal battery just covers it
    sure = uncertain_mission(
        strip, Cell(4, 5), wps, unc, query=query, battery=_battery(budget), return_to_start=True, confidence=0.9
    )
    # On the row, the far waypoint is the one to leave: the near one lies on the way to it (leaving it saves nothing)
    assert [d.index for d in sure.nominal.dropped] == [1] and sure.nominal.order == (0,)
    assert "at confidence 0.9 the battery covers the tour with it on " in sure.nominal.dropped[0].reason
    assert sure.success_probability >= 0.9 and sure.to_dict()["uncertainty"]["confidence"] == 0.9
    caps = draw(unc, query).capacity
    assert sure.success_probability == float(np.mean(sure.nominal.battery_j <= _battery(budget).budget_j * caps))
    with pytest.raises(UncertaintyError, match="'confidence' needs a battery"):
        uncertain_mission(strip, Cell(4, 5), wps, unc, query=query, return_to_start=True, confidence=0.9)


def test_plan_mission_leaves_out_what_it_is_told_with_the_reason_given(strip, query):
    from hexcot.planner import plan_mission
    from hexcot.planner.mission import MissionError

    m = plan_mission(strip, Cell(4, 5), [Cell(4, 20), Cell(4, 40), Cell(2, 30)], query=query,
                     return_to_start=True, left_out={1: "told so"})  # fmt: skip
    assert [(d.index, d.reason) for d in m.dropped] == [(1, "told so")] and sorted(m.order) == [0, 2]
    with pytest.raises(MissionError, match="'left_out' must name waypoints 0 to 2"):
        plan_mission(strip, Cell(4, 5), [Cell(4, 20), Cell(4, 40), Cell(2, 30)], query=query, left_out={3: "x"})


def _legend_strip(codes: np.ndarray) -> Terrain:
    legend = {0: {"mu": 0.5, "k_s": 1e5, "name": "grass"}, 1: {"mu": 0.7, "k_s": 1e5, "name": "dry"}}
    return Terrain(np.zeros(codes.shape), DX, classes=codes, legend=legend)


def test_a_legend_class_spread_matches_the_closed_form_on_flat_ground():
    # Every cell of class 0 (mu 0.5 +- 0.1): a cell at distance d is reached on a sample iff COT(mu_s) m g d <= B.
    from hexcot.planner.graph import default_table

    terrain = _legend_strip(np.zeros((9, 61), dtype=np.int64))
    query = Query.of()
    unc = Uncertainty(samples=24, seed=7, classes={0: {"mu": {"mean": 0.5, "sd": 0.1, "min": 0.3, "max": 0.7}}})
    battery = _battery(BUDGET_J)
    got = uncertain_range(terrain, Cell(4, 0), battery, unc, query=query)
    from hexcot.planner.graph import prepare_query

    surfaces = prepare_query(terrain, query).surfaces
    draws = draw(unc, query, terrain, surfaces)
    mus = np.array([s[0].mu for s in draws.surfaces])
    assert mus.std() > 0.05 and np.all((mus >= 0.3) & (mus <= 0.7))
    per_m = np.array([default_table().cot(0.0, m, 1e5) for m in mus]) * query.robot.mass * 9.81
    d = np.arange(61) * DX
    want = np.mean(per_m[:, None] * d[None, :] <= battery.budget_j + 1e-15, axis=0)
    np.testing.assert_array_equal(got.probability_reach[4], want)
    assert 0.0 < want[30] < 1.0


def test_legend_classes_vary_together_or_independently_and_zero_spread_is_nominal():
    codes = np.zeros((9, 61), dtype=np.int64)
    codes[:, 30:] = 1
    terrain = _legend_strip(codes)
    query = Query.of()
    from hexcot.planner.graph import prepare_query

    surfaces = prepare_query(terrain, query).surfaces
    spec = {0: {"mu": {"mean": 0.5, "sd": 0.1}}, 1: {"mu": {"mean": 0.7, "sd": 0.1}}}
    together = draw(Uncertainty(samples=16, seed=2, classes=spec, together=True), query, terrain, surfaces)
    apart = draw(Uncertainty(samples=16, seed=2, classes=spec), query, terrain, surfaces)
    j0, j1 = (next(j for j, s in enumerate(surfaces) if s.mu == m) for m in (0.5, 0.7))
    t0, t1 = (np.array([s[j].mu for s in together.surfaces]) for j in (j0, j1))
    a0, a1 = (np.array([s[j].mu for s in apart.surfaces]) for j in (j0, j1))
    # one draw per sample: the same quantile of each class's normal (each cut to the table's mu axis), so the two
    # move together, rank for rank
    np.testing.assert_array_equal(np.argsort(t0), np.argsort(t1))
    np.testing.assert_allclose(t1 - t0, 0.2, atol=2e-3)
    assert np.corrcoef(a0, a1)[0, 1] < 0.9 and np.array_equal(a0, t0)  # the first class's draws are the same
    zero = Uncertainty(samples=3, seed=1, classes={1: {"mu": {"mean": 0.7, "sd": 0.0}}})
    got = uncertain_range(terrain, Cell(4, 0), _battery(BUDGET_J), zero, query=query)
    np.testing.assert_array_equal(got.probability_reach, got.nominal.reachable.astype(float))
    with pytest.raises(UncertaintyError, match=r"'classes\[5\]': the terrain's legend has no class 5"):
        bad = Uncertainty(samples=2, classes={5: {"mu": [0.5, 0.6]}})
        uncertain_range(terrain, Cell(4, 0), _battery(BUDGET_J), bad, query=query)
    with pytest.raises(UncertaintyError, match="'classes' spreads the terrain's legend"):
        uncertain_range(terrain, Cell(4, 0), _battery(BUDGET_J), zero, query=Query.of(surface=SURFACE))
    with pytest.raises(UncertaintyError, match="give 'mu' and 'k_s' \\(one surface\\) or 'classes'"):
        Uncertainty(samples=2, mu=Distribution.normal("mu", 0.5, 0.1), classes={0: {"mu": {"mean": 0.5, "sd": 0.1}}})


def test_split_legend_gives_the_means_as_nominal_and_the_distributions_apart():
    legend = {
        "0": {"mu": {"mean": 0.5, "sd": 0.1, "min": 0.3}, "k_s": 1e5, "name": "grass"},
        "1": {"mu": 0.7, "k_s": {"uniform": [5e4, 1.5e5]}},
        "2": {"mu": [0.4, 0.5, 0.9], "k_s": 2e3},
        "3": {"mu": 0.6, "k_s": 1e4},
    }
    nominal, spreads = split_legend(legend)
    assert nominal["0"] == {"mu": 0.5, "k_s": 1e5, "name": "grass"} and nominal["3"] == legend["3"]
    assert nominal["1"]["k_s"] == 1e5 and nominal["2"]["mu"] == pytest.approx(0.6)  # a uniform's midpoint, a mean
    assert sorted(spreads) == ["0", "1", "2"] and set(spreads["1"]) == {"k_s"}
    assert spreads["0"]["mu"] == Distribution.normal("mu", 0.5, 0.1, 0.3)
    assert spreads["2"]["mu"].values == (0.4, 0.5, 0.9)
    unc = Uncertainty.of(samples=4, classes=spreads, classes_vary="together")
    assert unc.together and [c[0] for c in unc.classes] == [0, 1, 2]
    assert split_legend({"0": {"mu": 0.5, "k_s": 1e5}}) == ({"0": {"mu": 0.5, "k_s": 1e5}}, {})
    with pytest.raises(UncertaintyError, match=r"'legend\[0\].mu.sd' must be >= 0: -0.1"):
        split_legend({"0": {"mu": {"mean": 0.5, "sd": -0.1}, "k_s": 1e5}})
    with pytest.raises(UncertaintyError, match="'classes_vary' must be one of"):
        Uncertainty.of(samples=4, classes=spreads, classes_vary="sometimes")
    with pytest.raises(UncertaintyError, match="'classes_vary' 'together' needs class spreads"):
        Uncertainty.of(samples=4, classes_vary="together")


def test_a_surface_layer_shifted_as_a_whole_matches_the_closed_form_on_flat_ground():
    # A flat strip whose mu layer is 0.5 on the west half and 0.7 on the east, k_s 1e5: one shift z per sample
    # of every cell's mu (sd 0.08): the cell at distance d east is reached iff the sample's west and east COTs
    # carry the robot there: per_m(0.5 + z) * d_west + per_m(0.7 + z) * d_east <= B.
    from hexcot.planner.graph import default_table, prepare_query

    mu = np.where(np.arange(61)[None, :] < 30, 0.5, 0.7).repeat(9, axis=0)
    terrain = Terrain(np.zeros((9, 61)), DX, mu=mu, k_s=np.full((9, 61), 1e5))
    query = Query.of()
    unc = Uncertainty.of(samples=24, seed=11, mu_sd=0.08)
    assert unc.layer_mu_sd == 0.08 and unc.mu is None and unc.to_dict()["layers"] == {"mu_sd": 0.08, "ks_rel_sd": 0.0}
    battery = _battery(2 * BUDGET_J)
    got = uncertain_range(terrain, Cell(4, 0), battery, unc, query=query)
    surfaces = prepare_query(terrain, query).surfaces
    draws = draw(unc, query, terrain, surfaces)
    west = np.array([next(x.mu for x, s in zip(d, surfaces, strict=True) if s.mu == 0.5) for d in draws.surfaces])
    east = np.array([next(x.mu for x, s in zip(d, surfaces, strict=True) if s.mu == 0.7) for d in draws.surfaces])
    np.testing.assert_allclose(east - west, 0.2, atol=1e-12)  # one shift for the whole layer
    assert 0.04 < np.std(west) < 0.12 and np.all(np.abs(west - 0.5) <= 3 * 0.08 + 1e-12)
    table, weight = default_table(), query.robot.mass * 9.81
    cot = lambda m: np.array([table.cot(0.0, float(x), 1e5) for x in m]) * weight
    # Moving east along row 4: each step's cost is half of each cell's per-metre cost (the cell edge at col 29.5)
    col = np.arange(61)
    d_west = np.minimum(col, 29.5) * DX
    d_east = np.maximum(col - 29.5, 0.0) * DX
    need = cot(west)[:, None] * d_west[None, :] + cot(east)[:, None] * d_east[None, :]
    want = np.mean(need <= battery.budget_j * (1 + 1e-12), axis=0)
    np.testing.assert_array_equal(got.probability_reach[4], want)
    assert ((want > 0) & (want < 1)).sum() >= 8  # the east half's far end is uncertain
    with pytest.raises(UncertaintyError, match="'ks_rel_sd' on the terrain's own surfaces must be at most"):
        Uncertainty.of(samples=2, ks_rel_sd=0.5)
    with pytest.raises(UncertaintyError, match="shift the terrain's own surfaces: give no single 'surface'"):
        draw(Uncertainty(samples=2, layer_mu_sd=0.1), Query.of(surface=SURFACE), terrain, surfaces)


def test_from_calibration_draws_the_fitted_parameters_jointly_with_their_correlation():
    from hexcot.costmodel.electrical import ElectricalModel, Motor

    report = {  # the fields of `hexcot calibrate --json` that matter here (a DC motor fit)
        "idle_power_w": 0.1, "idle_power_w_sd": 0.01,
        "resistance_ohm": 4.0, "resistance_ohm_sd": 0.4,
        "gearbox_efficiency": 0.7, "gearbox_efficiency_sd": 0.05,
        "correlation": {"parameters": ["idle_power_w", "resistance_ohm", "gearbox_efficiency"],
                        "matrix": [[1.0, 0.0, 0.2], [0.0, 1.0, 0.9], [0.2, 0.9, 1.0]]},
    }  # fmt: skip
    unc = Uncertainty.from_calibration(report, samples=4000, seed=3)
    assert unc.idle_power_w == Distribution.normal("idle_power_w", 0.1, 0.01, 0.0, None)
    assert unc.efficiency.mean == 0.7 and unc.resistance_ohm.sd == 0.4
    # MODEL_INPUTS order (idle, efficiency, resistance): the report's (idle, resistance, gearbox) rearranged
    assert unc.model_correlation == ((1.0, 0.2, 0.0), (0.2, 1.0, 0.9), (0.0, 0.9, 1.0))
    model = ElectricalModel(idle_power_w=0.1, motor=Motor(4.0, 1e-3, 40.0, 0.7))
    d = draw(unc, Query.of(electrical=model))
    idle = np.array([m.idle_power_w for m in d.electrical])
    eta = np.array([m.motor.gearbox_efficiency for m in d.electrical])
    res = np.array([m.motor.resistance_ohm for m in d.electrical])
    r = np.corrcoef(np.stack([idle, eta, res]))
    np.testing.assert_allclose(r, np.array(unc.model_correlation), atol=0.04)  # 4000 samples: se ~0.016
    assert abs(idle.mean() - 0.1) < 3 * 0.01 / np.sqrt(4000) and abs(res.std() - 0.4) < 0.02
    # without a correlation the draws are the independent ones, bit for bit
    plain = Uncertainty.from_calibration({k: v for k, v in report.items() if k != "correlation"}, samples=50, seed=3)
    indep = Uncertainty(samples=50, seed=3, idle_power_w=unc.idle_power_w, efficiency=unc.efficiency,
                        resistance_ohm=unc.resistance_ohm)  # fmt: skip
    assert draw(plain, Query.of(electrical=model)).electrical == draw(indep, Query.of(electrical=model)).electrical
    with pytest.raises(UncertaintyError, match="'resistance_ohm' is a DC motor's"):
        draw(unc, Query.of(electrical=ElectricalModel(idle_power_w=0.1, efficiency=0.5)))
    with pytest.raises(UncertaintyError, match="no fitted parameter with its sd"):
        Uncertainty.from_calibration({"r2": 0.99}, samples=2)
    with pytest.raises(UncertaintyError, match="'model_correlation' must be symmetric"):
        Uncertainty(samples=2, model_correlation=((1, 0.5, 0), (0, 1, 0), (0, 0, 1)))
    with pytest.raises(UncertaintyError, match="positive semi-definite"):
        Uncertainty(samples=2, model_correlation=((1, 0.9, -0.9), (0.9, 1, 0.9), (-0.9, 0.9, 1)))
