"""Benchmark missions (issue 15): 10 waypoints plus the start on a 1024^2 terrain, order best, back to the start.

Reports the total wall time of ``plan_mission`` on a prepared graph and the share in its searches (one per point,
ended once every other point is settled), against a baseline in the same run: planning every pair of points one
by one with the A* route search (n (n + 1) = 110 routes), which is what a caller without missions would do.
Then the gap of the heuristic order (planner.mission.heuristic_order, used beyond EXACT_MAX waypoints) to the
exact Held-Karp order, on random directed matrices and on the benchmark terrain's matrix, at sizes where both run.
The searches run in parallel threads (one per CPU), so their summed time can exceed the wall time.

The terrain is benchmarks/bench_planner.py's rolling ground (0.02 m cells, cell-to-cell grades of sd 0.15, a
few holes); the waypoints are seeded random passable cells at least 1/8 of the side apart.

    python benchmarks/bench_mission.py [--size 1024] [--waypoints 10] [--seed 0]

Target (issue 15): <= 3 s on this machine for 10 waypoints + start at 1024^2 with order best and return.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from hexcot.planner import Cell, Terrain, prepare
from hexcot.planner.mission import held_karp, heuristic_order, plan_mission, tour_cost


def terrain(n: int, seed: int = 0) -> Terrain:
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** 0.9
    h = np.real(np.fft.ifft2(spec))
    h *= 0.15 * 0.02 / np.std(np.diff(h, axis=1))
    holes = rng.random((n, n)) < 0.002
    holes[0, 0] = holes[-1, -1] = False
    h[holes] = np.nan
    return Terrain(h, 0.02)


def spread_points(t: Terrain, k: int, seed: int) -> list[Cell]:
    rng = np.random.default_rng(seed + 1)
    n = t.shape[0]
    out: list[Cell] = []
    while len(out) < k:
        r, c = (int(v) for v in rng.integers(n // 16, n - n // 16, 2))
        if t.passable[r, c] and all(abs(r - p.row) + abs(c - p.col) > n // 8 for p in out):
            out.append(Cell(r, c))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--waypoints", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t = terrain(args.size, args.seed)
    t0 = time.perf_counter()
    graph = prepare(t)
    prep = time.perf_counter() - t0
    pts = spread_points(t, args.waypoints + 1, args.seed)
    small = plan_mission(graph, pts[0], pts[1:4], return_to_start=True)  # compile and warm every kernel
    del small

    # the searches alone, timed as plan_mission runs them
    searches = 0.0
    original = graph.search

    def timed(*a, **kw):
        nonlocal searches
        s = time.perf_counter()
        try:
            return original(*a, **kw)
        finally:
            searches += time.perf_counter() - s

    object.__setattr__(graph, "search", timed)
    t0 = time.perf_counter()
    m = plan_mission(graph, pts[0], pts[1:], return_to_start=True)
    total = time.perf_counter() - t0
    object.__delattr__(graph, "search")
    print(
        f"{args.size}^2 terrain, {args.waypoints} waypoints + start, order best ({m.order_method}), return; "
        f"prepare {prep:.2f} s (not counted)"
    )
    print(
        f"  mission: {total:.2f} s wall; searches {searches:.2f} s summed over the threads running them "
        f"({searches / total:.2f} s of search per s of wall); "
        f"{m.settled} cells settled; energy {m.energy_j:.4g} J over {m.distance_m:.4g} m"
    )

    # baseline: every ordered pair planned one by one (A* each), as without missions
    t0 = time.perf_counter()
    pair_cost = np.zeros((len(pts), len(pts)))
    for (i, a), (j, b) in itertools.permutations(enumerate(pts), 2):
        pair_cost[i, j] = graph.route(a, b).energy_j
    pairs = time.perf_counter() - t0
    n_pairs = len(pts) * (len(pts) - 1)
    print(f"  baseline: {n_pairs} routes one by one {pairs:.2f} s; ratio mission / baseline {total / pairs:.2f}x")
    err = np.max(np.abs(pair_cost - m.energy_matrix) / np.maximum(m.energy_matrix, 1e-300))
    print(f"  the mission's matrix against the pairwise routes: max relative difference {err:.1e}")
    print(f"  target <= 3 s: {'met' if total <= 3.0 else 'NOT met'}")

    # the heuristic's gap to the exact order
    rng = np.random.default_rng(args.seed)
    print("heuristic order (local search) against exact (Held-Karp), total cost ratio - 1:")
    for n in (6, 8, 10, 12):
        gaps = []
        for _ in range(10):
            c = rng.uniform(1.0, 10.0, (n + 1, n + 1))
            np.fill_diagonal(c, 0.0)
            exact = held_karp(c, n, "start")[0][(1 << n) - 1]
            gaps.append(tour_cost(c, heuristic_order(c, n, "start"), n, "start") / exact - 1)
        print(f"  random directed matrices, {n:2d} waypoints: mean {np.mean(gaps):.1%}, worst {np.max(gaps):.1%}")
    n = args.waypoints
    exact = held_karp(m.cost_matrix, n, "start")[0][(1 << n) - 1]
    heur = tour_cost(m.cost_matrix, heuristic_order(m.cost_matrix, n, "start"), n, "start")
    print(f"  this terrain's matrix, {n} waypoints: {heur / exact - 1:.2%}")


if __name__ == "__main__":
    main()
