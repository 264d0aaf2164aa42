"""Routes and ranges: closed-form cases, the cone's switchbacks, networkx cross-checks, and the error reasons."""

import math

import networkx as nx
import numpy as np
import pytest

from hexcot.costmodel.params import G, RobotParams, Surface
from hexcot.planner import (
    Battery,
    Cell,
    NoRouteError,
    OutOfTerrainError,
    SearchLimitError,
    Terrain,
    _compiled,
    _search,
    load_terrain,
    plan_route,
    prepare,
    reachable,
)
from hexcot.planner.costs import CostCurves
from hexcot.planner.graph import default_table
from hexcot.planner.neighbours import max_length_error, neighbour_table, offsets

ROBOT = RobotParams()
TABLE = default_table()
COT0 = TABLE.cot(0.0, 0.5, 100.0)
FLAT_J_PER_M = COT0 * ROBOT.mass * G
SAMPLES = __import__("pathlib").Path(__file__).resolve().parents[2] / "data" / "terrains"


def flat(n=21, m=None, cell=0.1):
    return Terrain(np.zeros((n, m or n)), cell)


def test_neighbourhoods_and_their_length_error():
    assert [len(offsets(k)) for k in (4, 8, 16, 32)] == [4, 8, 16, 32]
    assert max_length_error(16) < 1.03  # the issue: 16-connected under 3 %
    t = neighbour_table(16, 0.1, 0.2)
    k = [tuple(o) for o in t.offsets].index((1, 2))
    assert t.run[k] == pytest.approx(math.hypot(0.2, 0.2))
    assert t.share.sum(axis=1) == pytest.approx(np.ones(16))


def test_flat_3x3_diagonal_step_costs_sqrt2_cell_cot_m_g():
    r = plan_route(flat(3, cell=0.1), Cell(0, 0), Cell(1, 1), connectivity=8)
    assert len(r.cells) == 2
    assert r.energy_j == pytest.approx(math.sqrt(2) * 0.1 * FLAT_J_PER_M, rel=1e-6)


def test_flat_terrain_energy_is_cot0_m_g_times_length_within_the_neighbourhood_error():
    t = flat(41, cell=0.05)
    for goal in (Cell(0, 40), Cell(13, 37), Cell(40, 23), Cell(25, 25)):
        r = plan_route(t, Cell(40, 0), goal)
        straight = math.hypot((goal.row - 40) * 0.05, goal.col * 0.05)
        assert r.energy_j == pytest.approx(FLAT_J_PER_M * r.distance_m, rel=1e-6)
        assert straight <= r.distance_m + 1e-12 <= straight * max_length_error(16) + 1e-12
        assert r.climb_m == 0 and r.mean_cot == pytest.approx(COT0, rel=1e-6)
    axis = plan_route(t, Cell(20, 0), Cell(20, 40))
    assert axis.distance_m == pytest.approx(2.0) and axis.energy_j == pytest.approx(2.0 * FLAT_J_PER_M, rel=1e-6)


def plane(slope, n=30, cell=0.05):
    y = (n - 1 - np.arange(n)) * cell  # rises to the north (row 0)
    return Terrain(np.tan(slope) * np.repeat(y[:, None], n, axis=1), cell)


def test_inclined_plane_gives_the_tables_value_and_direction_matters():
    # Below the optimal climbing slope (0.167 here) straight up the fall line is the cheapest way up.
    slope, cell = 0.1, 0.05
    t = plane(slope)
    up = plan_route(t, Cell(29, 10), Cell(0, 10))
    length = 29 * cell / math.cos(slope)
    assert up.distance_m == pytest.approx(length)
    # The curves sample the table every 5e-4 in grade (2-D with the cross-slope): 3e-5 of interpolation here.
    assert up.energy_j == pytest.approx(TABLE.cot(slope, 0.5, 100.0) * ROBOT.mass * G * length, rel=1e-4)
    assert up.mean_climb_slope_rad == pytest.approx(slope)
    down = plan_route(t, Cell(0, 10), Cell(29, 10))
    assert down.energy_j < up.energy_j
    assert up.duration_s == pytest.approx(length / TABLE.speed(slope, 0.5, 100.0), rel=1e-4)


def test_a_plane_is_climbed_straight_until_near_the_critical_slope_then_in_zigzags():
    # Walking across a slope costs lateral sliding and a crab (the table's course axis), so on a 0.3 rad plane
    # straight up is cheapest, although 0.3 is above the fall line's optimal climbing slope (0.17); close to
    # the critical slope (0.41) the route zigzags, standing on cross-slopes it pays for.
    straight = plan_route(plane(0.3), Cell(29, 15), Cell(0, 15))
    assert straight.distance_m == pytest.approx(29 * 0.05 / math.cos(0.3)) and straight.max_cross_slope_rad == 0.0
    t = plane(0.38)
    up = plan_route(t, Cell(29, 15), Cell(0, 15))
    length = 29 * 0.05 / math.cos(0.38)
    assert up.distance_m > 1.5 * length and up.mean_climb_slope_rad < 0.25 and up.max_cross_slope_rad > 0.2
    assert up.energy_j < TABLE.cot(0.38, 0.0, 0.5, 100.0) * ROBOT.mass * G * length
    # Every segment stands on ground the table calls walkable on its course.
    assert np.all(np.isfinite(TABLE.cot(up.seg_incline_rad, up.seg_course_rad, 0.5, 100.0)))
    assert up.max_incline_rad == pytest.approx(0.38, abs=1e-6)


def test_the_cones_flanks_cannot_be_stood_on_and_the_switchback_hill_is_climbed_in_switchbacks():
    cone = load_terrain(SAMPLES / "cone_hill.npz")
    start, summit = Cell(60, 5), Cell(60, 60)
    assert math.atan(1.5 / 2.25) > math.atan(0.5)  # flanks of 0.588 rad on mu 0.5
    with pytest.raises(NoRouteError, match="too steep to stand on") as err:
        plan_route(cone, start, summit)
    assert err.value.reason == "too_steep_to_stand"
    around = plan_route(cone, start, Cell(60, 115))  # around its foot, on level ground
    assert around.max_incline_rad < math.atan(0.5)
    hill = load_terrain(SAMPLES / "switchback_hill.npz")
    e = plan_route(hill, start, summit)
    flank = math.atan(0.9 / 2.25)  # 0.381 rad: below the critical slope (0.411), close to it
    assert flank < TABLE.critical_slope(0.5, 100.0)
    assert e.distance_m > 1.3 * math.hypot(2.25 / math.cos(flank), 0.5)  # it winds
    assert e.mean_climb_slope_rad < flank - 0.1 and e.max_cross_slope_rad > 0.2
    assert np.all(np.isfinite(TABLE.cot(e.seg_incline_rad, e.seg_course_rad, 0.5, 100.0)))
    t = plan_route(hill, start, summit, objective="time")
    assert t.duration_s <= e.duration_s and e.energy_j <= t.energy_j
    assert e.climb_m == pytest.approx(0.9)


def _nx_graph(graph):
    nb = graph.nbr
    us, vs, ws = _compiled.search().all_edges(
        graph._grid(),
        _compiled.Neighbours.of(nb),
        _compiled.Curves.of(graph.curves, weights=graph.curves.weights(graph.objective, graph.time_cost_w),
                            padded=np.zeros((0, 1, 1))),
    )  # fmt: skip
    g = nx.DiGraph()
    g.add_weighted_edges_from(zip(us.tolist(), vs.tolist(), ws.tolist(), strict=True))
    return g


def random_terrain(rng, n=14, holes=True):
    h = np.cumsum(np.cumsum(rng.normal(0, 0.012, (n, n)), axis=0), axis=1) * 0.5
    if holes:
        mask = rng.random((n, n)) < 0.08
        mask[0, 0] = mask[-1, -1] = False
        h[mask] = np.nan
    return Terrain(h, 0.05)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("connectivity", [8, 16, 32])
def test_costs_equal_networkx_dijkstra_on_the_same_edges(seed, connectivity):
    rng = np.random.default_rng(seed)
    t = random_terrain(rng)
    graph = prepare(t, connectivity=connectivity)
    g = _nx_graph(graph)
    W = t.shape[1]
    passable = np.flatnonzero(t.passable.ravel())
    src = int(rng.choice(passable))
    lengths = nx.single_source_dijkstra_path_length(g, src)
    fwd = graph.search(src).cost.ravel()
    for v in range(t.shape[0] * W):
        if v in lengths:
            assert fwd[v] == pytest.approx(lengths[v], rel=1e-9, abs=1e-15)
        else:
            assert fwd[v] == math.inf
    back = graph.search(src, reverse=True).cost.ravel()
    back_nx = nx.single_source_dijkstra_path_length(g.reverse(copy=False), src)
    for v, d in back_nx.items():
        assert back[v] == pytest.approx(d, rel=1e-9, abs=1e-15)
    # A* to one goal agrees with Dijkstra, and A->B differs from B->A on this uneven ground.
    dst = int(rng.choice([v for v in lengths if v != src]))
    r = graph.route(Cell(src // W, src % W), Cell(dst // W, dst % W))
    assert r.energy_j == pytest.approx(lengths[dst], rel=1e-9)
    for a, b in zip(r.cells[:-1], r.cells[1:], strict=True):  # every move is an edge of the graph
        assert g.has_edge(int(a[0] * W + a[1]), int(b[0] * W + b[1]))


@pytest.mark.parametrize("seed", range(3))
def test_on_ground_near_the_standing_limit_the_search_keeps_exactly_the_feasible_edges(seed):
    # Grades near atan(mu): many moves are infeasible (too steep along or across), which exercises the search's
    # branch-free interpolation next to inf samples against edge_weight's checked one (through networkx).
    rng = np.random.default_rng(100 + seed)
    n = 16
    h = np.cumsum(rng.normal(0, 0.05 * 0.15, (n, n)), axis=1) + np.cumsum(rng.normal(0, 0.05 * 0.15, (n, n)), axis=0)
    t = Terrain(h, 0.05)
    graph = prepare(t)
    g = _nx_graph(graph)
    inside = [(r, c, dr, dc) for r in range(n) for c in range(n) for dr, dc in graph.nbr.offsets]
    moves = sum(1 for r, c, dr, dc in inside if 0 <= r + dr < n and 0 <= c + dc < n)
    assert 0.3 < g.number_of_edges() / moves < 0.7  # no holes: every missing edge is too steep
    src = int(rng.integers(n * n))
    lengths = nx.single_source_dijkstra_path_length(g, src)
    got = graph.search(src).cost.ravel()
    assert {v for v in range(n * n) if math.isfinite(got[v])} == set(lengths)
    for v, d in lengths.items():
        assert got[v] == pytest.approx(d, rel=1e-12, abs=1e-15)


def test_the_branch_free_curve_lookup_equals_the_checked_one_bit_for_bit():
    rng = np.random.default_rng(7)
    curves = rng.uniform(0.1, 5.0, (2, 30, 9))
    curves[rng.random(curves.shape) < 0.15] = np.inf
    padded = _compiled.search()._padded(curves)
    sampled = CostCurves(0.0, 1.0, curves, curves, (), 1.0)  # grade = x, cross = y: the numpy copy of the rule
    for _ in range(4000):
        c = int(rng.integers(2))
        x = float(rng.choice([rng.uniform(0, 29), float(rng.integers(30))]))
        y = float(rng.choice([rng.uniform(0, 8), float(rng.integers(9))]))
        want = _search._curve(curves, c, x, y)
        got = _search._curve_big(padded, c, x, y)
        if want == math.inf:
            assert got >= _search.NO_EDGE
        else:
            assert got == want
        assert sampled.lookup(curves, np.array([c]), np.array([x]), np.array([y]))[0] == want


@pytest.mark.parametrize("layers", [False, True])
@pytest.mark.parametrize("objective", ["energy", "time"])
def test_a_tabulated_graph_searches_to_the_same_bits(layers, objective):
    # GridGraph.tabulate stores every move's weight once; searches that read it must give exactly the costs,
    # predecessors and settled counts of those that compute each weight (forward, reverse, A* and Dijkstra).
    rng = np.random.default_rng(7)
    t = random_terrain(rng, n=24)
    t = Terrain(t.heights * 0.3, 0.05)  # gentler: most moves exist
    if layers:
        classes = (rng.random(t.shape) < 0.4).astype(np.int64)
        legend = {0: {"mu": 0.5, "k_s": 100.0, "name": "a"}, 1: {"mu": 0.9, "k_s": 1e4, "name": "b"}}
        t = Terrain(t.heights, 0.05, classes=classes, legend=legend)
    graph = prepare(t, objective=objective)
    fresh = prepare(t, objective=objective)
    assert graph.tabulate() and len(graph.tables) == 2 and not fresh.tables
    table = graph.tables[False].reshape(t.heights.size, -1)
    assert np.isinf(table[~t.passable.ravel()]).all()  # no move leaves an impassable cell
    assert np.isfinite(table).sum() > 8 * t.heights.size  # most moves exist
    passable = np.flatnonzero(t.passable.ravel())
    for source, target in rng.choice(passable, (6, 2)):
        for kw in ({"target": int(target)}, {"reverse": True}, {"target": int(target), "heuristic": False}, {}):
            a, b = graph.search(int(source), **kw), fresh.search(int(source), **kw)
            assert np.array_equal(a.cost, b.cost) and np.array_equal(a.pred, b.pred), kw
            assert a.settled == b.settled and a.status == b.status
    assert not graph.tabulate(max_bytes=8 * t.heights.size)  # too large for the allowance: not made


def test_a_to_b_and_b_to_a_agree_on_flat_ground_and_differ_on_slopes():
    rng = np.random.default_rng(3)
    t = random_terrain(rng, holes=False)
    ab = plan_route(t, Cell(0, 0), Cell(13, 13)).energy_j
    ba = plan_route(t, Cell(13, 13), Cell(0, 0)).energy_j
    assert abs(ab - ba) > 1e-3 * ab
    f = flat(14, cell=0.05)
    assert plan_route(f, Cell(0, 0), Cell(13, 9)).energy_j == pytest.approx(
        plan_route(f, Cell(13, 9), Cell(0, 0)).energy_j, rel=1e-12
    )


def test_time_and_mix_objectives():
    rng = np.random.default_rng(5)
    t = random_terrain(rng, holes=False)
    e = plan_route(t, Cell(0, 0), Cell(13, 13))
    tm = plan_route(t, Cell(0, 0), Cell(13, 13), objective="time")
    assert tm.duration_s <= e.duration_s + 1e-12 and e.energy_j <= tm.energy_j + 1e-15
    m0 = plan_route(t, Cell(0, 0), Cell(13, 13), objective="mix", time_cost_w=0.0)
    assert m0.energy_j == pytest.approx(e.energy_j, rel=1e-12)


def test_regeneration_matches_bellman_ford_with_negative_edges():
    # Downhill steps can recover energy: negative weights. The search reweights them by m g dz (Johnson).
    n, cell = 12, 0.05
    y = (n - 1 - np.arange(n)) * cell
    rng = np.random.default_rng(1)
    heights = np.tan(0.3) * np.repeat(y[:, None], n, axis=1) + rng.normal(0, 0.002, (n, n))
    t = Terrain(heights, cell)
    graph = prepare(t, regen=True)
    nb = graph.nbr
    us, vs, ws = _compiled.search().all_edges(graph._grid(), _compiled.Neighbours.of(nb), graph._true_curves("energy"))
    assert ws.min() < 0
    g = nx.DiGraph()
    g.add_weighted_edges_from(zip(us.tolist(), vs.tolist(), ws.tolist(), strict=True))
    src = 0
    bf = nx.single_source_bellman_ford_path_length(g, src)
    got = graph.search(src).cost.ravel()
    for v, d in bf.items():
        assert got[v] == pytest.approx(d, rel=1e-9, abs=1e-12)
    down = plan_route(t, Cell(0, 0), Cell(11, 11), regen=True)
    assert down.energy_j < plan_route(t, Cell(0, 0), Cell(11, 11)).energy_j


def test_no_move_jumps_over_or_slips_between_impassable_cells():
    # A diagonal wall of nodata: every neighbourhood's long moves would cross it between cell centres.
    n = 15
    h = np.zeros((n, n))
    for i in range(n):
        h[i, n - 1 - i] = np.nan
    t = Terrain(h, 0.1)
    for k in (4, 8, 16, 32):
        with pytest.raises(NoRouteError) as exc:
            plan_route(t, Cell(0, 0), Cell(n - 1, n - 1), connectivity=k)
        assert exc.value.reason == "blocked"
    # And with a gap, the route goes through the gap and touches no nodata cell.
    h[7, 7] = 0.0
    t = Terrain(h, 0.1)
    r = plan_route(t, Cell(0, 0), Cell(n - 1, n - 1), connectivity=32)
    nb = neighbour_table(32, 0.1, 0.1)
    index = {tuple(o): k for k, o in enumerate(nb.offsets)}
    for a, b in zip(r.cells[:-1], r.cells[1:], strict=True):
        k = index[tuple(b - a)]
        for j in range(nb.n_cells[k]):
            assert t.passable[a[0] + nb.cells[k, j, 0], a[1] + nb.cells[k, j, 1]]
    assert (7, 7) in {tuple(c) for c in r.cells}


def test_no_route_reasons_and_bad_points():
    h = np.zeros((10, 10))
    h[5, 5] = np.nan
    t = Terrain(h, 0.1)
    with pytest.raises(NoRouteError) as e1:
        plan_route(t, Cell(5, 5), Cell(0, 0))
    assert e1.value.reason == "start_impassable"
    with pytest.raises(NoRouteError) as e2:
        plan_route(t, Cell(0, 0), Cell(5, 5))
    assert e2.value.reason == "goal_impassable"
    pillar = np.zeros((10, 10))
    pillar[5, 5] = 1.0  # 1 m up in one 0.1 m cell: too steep from every side
    with pytest.raises(NoRouteError, match="too steep to stand on") as e3:
        plan_route(Terrain(pillar, 0.1), Cell(0, 0), Cell(5, 5))
    assert e3.value.reason == "too_steep_to_stand"  # the pillar's sides are far steeper than atan(mu)
    # A plane the feet hold (0.44 rad < atan(0.5) = 0.464) but no uphill course can be walked on (the critical
    # inclines of the uphill courses on mu 0.5 are 0.39 to 0.42 rad): too steep to climb, not to stand.
    with pytest.raises(NoRouteError, match="too steep for the robot to walk") as e4:
        plan_route(plane(0.44), Cell(29, 15), Cell(0, 15))
    assert e4.value.reason == "too_steep"
    with pytest.raises(OutOfTerrainError):
        plan_route(t, (5.0, 0.2), Cell(0, 0))


def test_reachable_mask_is_cost_within_budget_and_round_trip_is_smaller_on_slopes():
    rng = np.random.default_rng(7)
    t = random_terrain(rng, n=20)
    start = Cell(int(np.argwhere(t.passable)[0][0]), int(np.argwhere(t.passable)[0][1]))
    full = prepare(t).search(start.row * 20 + start.col).cost
    budget_j = float(np.nanmedian(np.where(np.isfinite(full), full, np.nan)))
    bat = Battery(budget_j / 3600.0)
    one = reachable(t, start, bat)
    np.testing.assert_array_equal(one.reachable, full <= budget_j)
    assert one.area_m2 == pytest.approx(one.reachable.sum() * 0.05**2)
    rt = reachable(t, start, bat, round_trip=True)
    back = prepare(t).search(start.row * 20 + start.col, reverse=True).cost
    np.testing.assert_array_equal(rt.reachable, full + back <= budget_j)
    assert rt.reachable.sum() < one.reachable.sum()
    assert np.all(rt.reachable <= one.reachable)
    far = one.farthest
    assert one.reachable[far["row"], far["col"]]
    # its energy and time are those of the least-energy route there (the time was null for an energy range)
    route = plan_route(t, start, Cell(far["row"], far["col"]))
    assert far["energy_j"] == pytest.approx(route.totals()["energy_j"], rel=1e-12)
    assert far["duration_s"] == pytest.approx(route.totals()["duration_s"], rel=1e-12) and far["duration_s"] > 0
    assert one.flat_range_m == pytest.approx(budget_j / FLAT_J_PER_M, rel=1e-6)


def test_battery_on_a_route_runs_out_and_point_of_no_return():
    t = flat(60, cell=0.05)
    total = 59 * 0.05 * FLAT_J_PER_M
    bat = Battery(0.6 * total / 3600.0)
    r = plan_route(t, Cell(0, 0), Cell(0, 59), battery=bat)
    use = r.battery
    assert use.runs_out and use.used_fraction == pytest.approx(1 / 0.6, rel=1e-6)
    i = use.runs_out_at
    assert r.cum_energy_j[i] > bat.budget_j >= r.cum_energy_j[i - 1]
    # On flat ground going back costs what coming did: the point of no return is at half the budget.
    p = use.point_of_no_return
    assert 2 * r.cum_energy_j[p] <= bat.budget_j * (1 + 1e-12) < 2 * r.cum_energy_j[p + 1]
    ok = plan_route(t, Cell(0, 0), Cell(0, 59), battery=Battery(2 * total / 3600.0))
    assert not ok.battery.runs_out and ok.battery.remaining_j == pytest.approx(total, rel=1e-6)


def test_custom_edge_cost_function_is_used():
    def distance_only(run, rise, mu, k_s):
        d = np.hypot(run, rise)
        return d, d / 0.1

    rng = np.random.default_rng(2)
    t = random_terrain(rng, holes=False)
    r = plan_route(t, Cell(0, 0), Cell(13, 13), edge_cost=distance_only)
    # The function is called on every edge (planner.edges): the totals are its own numbers.
    assert r.energy_j == pytest.approx(r.distance_m, rel=1e-12)
    assert r.duration_s == pytest.approx(r.distance_m / 0.1, rel=1e-12)


def test_surface_layers_are_costed_per_cell_and_steer_the_route():
    # Level ground, a band of high-friction ground across the middle except a gap at one side. On the level the
    # sliding losses dominate and scale with mu, so the grippy band costs more to cross (sand would cost less).
    n = 21
    classes = np.zeros((n, n), dtype=np.int64)
    classes[5:16, :] = 1  # 11 rows of grippy ground ...
    classes[5:16, 6:] = 0  # ... with a smooth gap three columns east of the straight line
    legend = {0: {"mu": 0.3, "k_s": 1e4, "name": "smooth (assumed)"}, 1: {"mu": 1.0, "k_s": 1e4, "name": "grippy"}}
    t = Terrain(np.zeros((n, n)), 0.05, classes=classes, legend=legend)
    firm, sand = (TABLE.cot(0.0, d["mu"], d["k_s"]) for d in legend.values())  # cheap, expensive
    assert sand > 1.5 * firm
    r = plan_route(t, Cell(0, 3), Cell(20, 3))
    on_sand = classes[r.cells[:, 0], r.cells[:, 1]] == 1
    straight = (11 * 0.05 * sand + 9 * 0.05 * firm) * ROBOT.mass * G
    assert r.energy_j < straight  # cheaper than ploughing straight through the band
    assert on_sand.sum() == 0  # it detours through the gap
    # A straight move inside one class costs that class's COT exactly; a uniform override ignores the layers.
    one = plan_route(t, Cell(0, 3), Cell(0, 10))
    assert one.energy_j == pytest.approx(7 * 0.05 * firm * ROBOT.mass * G, rel=1e-6)
    u = plan_route(t, Cell(0, 3), Cell(20, 3), surface=Surface(1.0, 1e4))
    assert u.energy_j == pytest.approx(20 * 0.05 * sand * ROBOT.mass * G, rel=1e-6)


def test_rubble_sample_plans_with_its_surface_classes():
    rubble = load_terrain(SAMPLES / "rubble.npz")
    r = plan_route(rubble, Cell(5, 5), Cell(120, 120))
    assert r.energy_j > 0 and np.all(rubble.passable[r.cells[:, 0], r.cells[:, 1]])
    graph = prepare(rubble)
    assert len(graph.surfaces) == 3


def test_search_limits_are_enforced_on_the_way_back_too():
    from hexcot.planner import SearchLimitError

    t = flat(40, cell=0.05)
    with pytest.raises(SearchLimitError, match="max_settled"):
        plan_route(t, Cell(0, 0), Cell(0, 39), max_settled=10)
    # The forward A* needs few cells on flat ground; the reversed search for the way back needs many more.
    r = plan_route(t, Cell(0, 0), Cell(0, 3), battery=Battery(1.0))
    with pytest.raises(SearchLimitError, match="way back"):
        plan_route(t, Cell(0, 0), Cell(0, 3), battery=Battery(1.0), max_settled=r.settled + 1)
    with pytest.raises(Exception, match="overflows"):
        Battery(1e308)


def test_round_trip_range_refuses_a_way_back_search_cut_by_the_limit():
    # At the foot of a plane the way out climbs (dear: few cells within the budget) and the way back descends
    # (cheap: many cells), so a limit between the two counts stops only the way-back search.
    z = np.tile(np.arange(30) * 0.05 * 0.15, (30, 1)).T  # rows climb at grade 0.15
    graph = prepare(Terrain(z, 0.05))
    battery = Battery(1e-5)  # 0.036 J: about a quarter of the plane uphill of the start, all of it downhill
    budget = battery.budget_j
    out = graph.search(0, max_cost=budget)
    back = graph.search(0, max_cost=budget, reverse=True)
    assert out.settled < back.settled
    full = graph.reach(Cell(0, 0), battery, round_trip=True)
    assert full.settled == out.settled + back.settled
    with pytest.raises(SearchLimitError, match="way back"):
        graph.reach(Cell(0, 0), battery, round_trip=True, max_settled=out.settled + 1)
    one_way = graph.reach(Cell(0, 0), battery, max_settled=out.settled + 1)  # the way out alone fits
    assert one_way.reachable.sum() > 0


def test_prepared_graph_methods_equal_the_one_call_wrappers():
    t = load_terrain(SAMPLES / "switchback_hill.npz")
    graph = prepare(t, objective="time")
    battery = Battery(0.0003)
    a = graph.route((0.25, 3.0), (3.0, 3.0), battery=battery)
    b = plan_route(t, (0.25, 3.0), (3.0, 3.0), objective="time", battery=battery)
    assert np.array_equal(a.cells, b.cells) and a.energy_j == b.energy_j
    assert a.battery.point_of_no_return == b.battery.point_of_no_return
    # The way back is costed in energy: the derived energy graph equals one prepared for it.
    energy = graph.for_objective("energy")
    assert energy.objective == "energy" and energy.curves is graph.curves
    fresh = prepare(t)
    assert np.array_equal(energy.weights, fresh.weights) and energy.h_rate == fresh.h_rate
    assert graph.for_objective("time") is graph
    r1 = energy.reach((0.25, 3.0), battery, round_trip=True)
    r2 = reachable(t, (0.25, 3.0), battery, round_trip=True)
    assert np.array_equal(r1.reachable, r2.reachable) and r1.area_m2 == r2.area_m2
    # a range searches the objective its budget asks for (for_objective of the graph): a battery, energy
    r3 = graph.reach((0.25, 3.0), battery, round_trip=True)
    assert graph.objective != "energy" and np.array_equal(r3.energy_to_reach, r1.energy_to_reach)
    with pytest.raises(TypeError):
        plan_route(t, (0.25, 3.0), (3.0, 3.0), graph=graph)  # no silently ignored cost arguments any more


def test_a_route_across_a_tilted_plane_costs_the_tables_traverse():
    # Level across a uniform 0.2 rad plane (rising north), the route runs along the contour on course pi/2 and
    # costs the table's COT(0.2 rad, pi/2) m g d: more than the same route on level ground.
    t = plane(0.2)
    across = plan_route(t, Cell(15, 0), Cell(15, 29))
    d = 29 * 0.05
    assert across.distance_m == pytest.approx(d) and across.climb_m == pytest.approx(0.0, abs=1e-12)
    want = TABLE.cot(0.2, math.pi / 2, 0.5, 100.0) * ROBOT.mass * G * d
    # the 2-D curves' sampling (5e-4 x 0.01 in grade) of a table whose courses are pi/16 apart around pi/2 (ssl-7)
    assert across.energy_j == pytest.approx(want, rel=2e-3)
    assert across.energy_j > 1.5 * FLAT_J_PER_M * d
    np.testing.assert_allclose(across.seg_incline_rad, 0.2, atol=1e-12)
    np.testing.assert_allclose(np.abs(across.seg_course_rad), math.pi / 2, atol=1e-12)
    np.testing.assert_allclose(np.abs(across.seg_cross_slope_rad), 0.2, atol=1e-12)
    # Heading east with the ground rising to the north (on the left): course -pi/2, and the crab turns left.
    assert np.all(across.seg_course_rad < 0) and np.all(across.seg_crab_rad > 0)


@pytest.mark.parametrize("connectivity", [4, 8, 16, 32])
def test_clear_cells_equal_scipys_minimum_filter(connectivity):
    # planner.graph._clear_cells (an integral image, no scipy import) against the scipy.ndimage filter it replaced.
    from scipy.ndimage import minimum_filter

    from hexcot.planner.graph import _clear_cells

    rng = np.random.default_rng(connectivity)
    nb = neighbour_table(connectivity, 0.1, 0.2)
    r = int(np.abs(nb.offsets).max())
    for shape in ((1, 1), (3, 7), (2 * r + 1, 2 * r + 2), (60, 45)):
        cls = np.where(rng.random(shape) < 0.04, -1, 0)
        want = minimum_filter((cls >= 0).astype(np.uint8), size=2 * r + 1, mode="constant", cval=0).astype(bool)
        got = _clear_cells(cls, nb)
        assert np.array_equal(got, want), shape
    assert got.sum() > 0 and not got.all()  # the last case has clear and unclear cells


def test_the_search_itself_raises_over_its_limit_with_the_callers_message():
    graph = prepare(flat(20, cell=0.05))
    full = graph.search(0)
    assert full.settled == 400 and full.status == 0  # STATUS_DONE: a whole search within the limit
    assert graph.search(0, max_settled=401).settled == 400  # one cell to spare: done, not refused
    with pytest.raises(
        SearchLimitError, match=r"^the search settled 10 cells: over the per-query limit 'max_settled' = 10$"
    ):
        graph.search(0, max_settled=10)
    with pytest.raises(SearchLimitError, match=r"^7 of 7$"):
        graph.search(0, reverse=True, max_settled=7, over_limit="{settled} of {max_settled}")
