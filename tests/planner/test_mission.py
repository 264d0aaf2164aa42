"""Missions (planner.mission): the exact order against brute force, the legs against independent routes, the
battery's choice of waypoints against brute force, and the errors that name the waypoint."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hexcot.planner import (
    Battery,
    Cell,
    MissionError,
    NoRouteError,
    Terrain,
    load_terrain,
    plan_mission,
    prepare,
    sample_path,
)
from hexcot.planner.mission import EXACT_MAX, best_subset, held_karp, heuristic_order, tour_cost


def brute_order(cost, n, close, among=None):
    among = list(range(n)) if among is None else among
    return min((tour_cost(cost, list(p), n, close), list(p)) for p in itertools.permutations(among))


def random_matrix(rng, n, end=False):
    m = n + 2 if end else n + 1
    cost = rng.uniform(1.0, 10.0, (m, m))
    np.fill_diagonal(cost, 0.0)
    return cost


@pytest.mark.parametrize("close", ["start", "end", "open"])
@pytest.mark.parametrize("n", range(1, 8))
def test_held_karp_equals_brute_force_on_random_directed_matrices(n, close):
    rng = np.random.default_rng(10 * n + len(close))
    for _ in range(3):
        cost = random_matrix(rng, n, end=close == "end")
        best, last, parent = held_karp(cost, n, close)
        want, _ = brute_order(cost, n, close)
        assert best[(1 << n) - 1] == pytest.approx(want, rel=1e-12)
        # every subset too: the least cost of visiting exactly that subset
        for mask in range(1 << n):
            sub = [i for i in range(n) if mask >> i & 1]
            if sub:
                assert best[mask] == pytest.approx(brute_order(cost, n, close, sub)[0], rel=1e-12)


@pytest.mark.parametrize("n", [4, 6, 8])
def test_the_heuristic_order_is_a_tour_never_below_the_optimum_and_close_to_it(n):
    rng = np.random.default_rng(n)
    gaps = []
    for _ in range(4):
        cost = random_matrix(rng, n)
        seq = heuristic_order(cost, n, "start")
        assert sorted(seq) == list(range(n))
        exact = held_karp(cost, n, "start")[0][(1 << n) - 1]
        got = tour_cost(cost, seq, n, "start")
        assert got >= exact * (1 - 1e-12)
        gaps.append(got / exact - 1)
    assert np.mean(gaps) < 0.15  # measured: a few percent on these sizes (benchmarks/bench_mission.py)


@pytest.mark.parametrize("n", [3, 5, 6])
def test_the_battery_keeps_the_largest_feasible_set_of_waypoints(n):
    rng = np.random.default_rng(100 + n)
    for trial in range(4):
        energy = random_matrix(rng, n)
        full = brute_order(energy, n, "start")[0]
        budget = full * rng.uniform(0.3, 0.9)
        prio = np.ones(n) if trial % 2 == 0 else rng.integers(1, 4, n).astype(float)
        mask = best_subset(energy, n, "start", budget, prio)
        kept = [i for i in range(n) if mask >> i & 1]
        assert brute_order(energy, n, "start", kept)[0] <= budget if kept else True
        # no subset of higher priority fits
        best_prio = max(
            (sum(prio[list(s)]) for k in range(n + 1) for s in itertools.combinations(range(n), k)
             if not s or brute_order(energy, n, "start", list(s))[0] <= budget),
        )  # fmt: skip
        assert sum(prio[kept]) == best_prio


@pytest.fixture(scope="module")
def hill():
    terrain = load_terrain(sample_path("switchback_hill"))
    return terrain, prepare(terrain)


def points(terrain, k, seed):
    rng = np.random.default_rng(seed)
    out: list[Cell] = []
    while len(out) < k:
        r, c = (int(v) for v in rng.integers(0, terrain.shape[0], 2))
        if terrain.passable[r, c] and Cell(r, c) not in out:
            out.append(Cell(r, c))
    return out


@pytest.mark.parametrize("seed", range(3))
def test_on_a_real_terrain_the_best_order_is_brute_forces_and_the_legs_are_independent_routes(hill, seed):
    terrain, graph = hill
    pts = points(terrain, 7, seed)
    m = plan_mission(graph, pts[0], pts[1:], return_to_start=True)
    assert m.order_method == "held-karp" and sorted(m.order) == list(range(6))
    want, _ = brute_order(m.cost_matrix, 6, "start")
    assert m.cost == pytest.approx(want, rel=1e-12)
    # the cost matrix is the planner's: each entry an independently planned route's energy
    stops = [pts[0], *(pts[1 + i] for i in m.order), pts[0]]
    legs = [graph.route(a, b) for a, b in itertools.pairwise(stops)]
    assert m.energy_j == pytest.approx(sum(leg.energy_j for leg in legs), rel=1e-9)
    for mine, theirs in zip(m.legs, legs, strict=True):
        assert mine.energy_j == pytest.approx(theirs.energy_j, rel=1e-9)
        assert tuple(mine.cells[0]) == tuple(theirs.cells[0]) and tuple(mine.cells[-1]) == tuple(theirs.cells[-1])
    # directed: on the hill some pair costs differently the two ways
    c = m.cost_matrix
    assert np.max(np.abs(c - c.T)) > 0.05 * np.max(c)
    # a given order costs at least the best
    given = plan_mission(graph, pts[0], pts[1:], return_to_start=True, order="given")
    assert given.order == tuple(range(6)) and given.cost >= m.cost * (1 - 1e-12)


def test_with_a_battery_the_kept_waypoints_fit_and_no_larger_set_does(hill):
    terrain, graph = hill
    pts = points(terrain, 6, 7)
    full = plan_mission(graph, pts[0], pts[1:], return_to_start=True)
    battery = Battery(capacity_wh=full.energy_j * 0.55 / 3600)
    m = plan_mission(graph, pts[0], pts[1:], return_to_start=True, battery=battery)
    assert m.dropped and m.energy_j <= battery.budget_j
    assert sorted(list(m.order) + [d.index for d in m.dropped]) == list(range(5))
    e = m.energy_matrix
    feasible = [
        k for k in range(6) for s in itertools.combinations(range(5), k)
        if not s or brute_order(e, 5, "start", list(s))[0] <= battery.budget_j
    ]  # fmt: skip
    assert len(m.order) == max(feasible)
    left = m.battery_left_j()
    assert left[-1] == pytest.approx(battery.budget_j - m.energy_j, rel=1e-12) and min(left) >= 0
    # each leg's battery is what is left at its start, so its point of no return is about returning from there
    for leg, before in zip(m.legs, [battery.budget_j, *left[:-1]], strict=True):
        assert leg.battery is not None and leg.battery.battery.budget_j == pytest.approx(before, rel=1e-12)
    d = m.to_dict()
    assert d["visited"] == len(m.order) and d["dropped"][0]["reason"].startswith("the battery")


def test_on_flat_ground_the_best_tour_and_its_reverse_cost_the_same():
    terrain = Terrain(np.zeros((40, 40)), 0.05)
    graph = prepare(terrain)
    pts = [Cell(2, 2), Cell(30, 5), Cell(35, 35), Cell(5, 30), Cell(20, 20)]
    m = plan_mission(graph, pts[0], pts[1:], return_to_start=True)
    n = len(pts) - 1
    forward = tour_cost(m.cost_matrix, list(m.order), n, "start")
    backward = tour_cost(m.cost_matrix, list(m.order)[::-1], n, "start")
    assert forward == pytest.approx(backward, rel=1e-9)
    assert np.allclose(m.cost_matrix, m.cost_matrix.T, rtol=1e-9)


def test_an_open_mission_and_one_with_an_end_point(hill):
    terrain, graph = hill
    pts = points(terrain, 6, 3)
    open_ = plan_mission(graph, pts[0], pts[1:5])
    assert len(open_.legs) == 4 and tuple(open_.legs[-1].cells[-1]) == tuple(pts[1 + open_.order[-1]])
    assert open_.cost == pytest.approx(brute_order(open_.cost_matrix, 4, "open")[0], rel=1e-12)
    ended = plan_mission(graph, pts[0], pts[1:5], end=pts[5])
    assert len(ended.legs) == 5 and tuple(ended.legs[-1].cells[-1]) == tuple(pts[5])
    assert ended.cost == pytest.approx(brute_order(ended.cost_matrix, 4, "end")[0], rel=1e-12)


def test_bad_waypoints_are_named(hill):
    terrain, graph = hill
    a, b, c = points(terrain, 3, 11)
    with pytest.raises(MissionError, match="waypoint 1 .* same cell as waypoint 0"):
        plan_mission(graph, a, [b, b])
    with pytest.raises(MissionError, match="waypoint 0 .* start's cell"):
        plan_mission(graph, a, [a, b])
    with pytest.raises(MissionError, match="waypoint 1"):
        plan_mission(graph, a, [b, Cell(500, 3)])
    with pytest.raises(MissionError, match="'waypoints' must hold"):
        plan_mission(graph, a, [])
    with pytest.raises(MissionError, match="'order'"):
        plan_mission(graph, a, [b], order="fastest")
    with pytest.raises(MissionError, match="'priorities'"):
        plan_mission(graph, a, [b, c], priorities=[1.0, -2.0])
    # an island: passable cells walled off by impassable ones
    h = np.zeros((20, 20))
    h[8:13, 8:13] = np.nan
    h[10, 10] = 0.0
    island = prepare(Terrain(h, 0.05))
    with pytest.raises(MissionError, match=r"waypoint 1 \(10, 10\) cannot be reached"):
        plan_mission(island, Cell(0, 0), [Cell(19, 19), Cell(10, 10)])
    # an impassable waypoint or end is refused with the reason (it was a ValueError: no reason 'waypoint 0_impassable')
    with pytest.raises(MissionError, match=r"waypoint 1 \(9, 9\) is on an impassable cell") as exc:
        plan_mission(island, Cell(0, 0), [Cell(19, 19), Cell(9, 9)])
    assert exc.value.index == 1 and exc.value.reason == "waypoint_impassable"
    with pytest.raises(NoRouteError, match="the end is on an impassable cell") as exc:
        plan_mission(island, Cell(0, 0), [Cell(19, 19)], end=Cell(9, 9))
    assert exc.value.reason == "goal_impassable"


def test_beyond_the_exact_size_the_heuristic_plans_every_waypoint(hill):
    terrain, graph = hill
    pts = points(terrain, EXACT_MAX + 3, 5)
    m = plan_mission(graph, pts[0], pts[1:], return_to_start=True)
    assert m.order_method == "local-search" and sorted(m.order) == list(range(EXACT_MAX + 2))
    assert len(m.legs) == EXACT_MAX + 3
