"""Benchmark the planner: a route plus the full one-way range in one search, on 1024^2 (and 2048^2) terrains.

Each measurement runs in a fresh subprocess, which reports its wall time and its peak resident memory
(ru_maxrss, which also counts numba's allocations that tracemalloc cannot see). Baselines, on the same edges
(planner._search.all_edges gives every edge with the same weights):
  * scipy.sparse.csgraph.dijkstra from the start, graph build (edge list + CSR matrix) included;
  * networkx single_source_dijkstra_path_length, on 256^2 and extrapolated to 1024^2 by N log N, since the
    full size takes tens of minutes;
  * the same search on the table's 1-D costs (read on each edge's fall line, as before issue 11): what
    pricing the plane under each edge costs.
The terrain is seeded random rough ground at robot scale (0.02 m cells, +-0.2 rad typical slopes) with a few
impassable holes; the surface is the default; the costs are the table's on the plane under each edge (along and
across, issue 11); the budget covers the whole terrain ("full range"). Our run is repeated (``--repeat``, each
in a fresh process, nothing cached between them) and the median is reported with the range: the machines are
shared, and one run varies by 10-30 %.

    python benchmarks/bench_planner.py [--sizes 1024,2048] [--nx-size 256] [--repeat 5]
    python benchmarks/bench_planner.py --battery-only [--repeat 5]   # battery objective / energy objective

Targets (issues 4 and 11): <= 0.4 s and <= 300 MB above the imports at 1024^2, 16-connected; 2048^2 in <= 2 s.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

WORKER = r"""
import json, resource, sys, time
import numpy as np
from hexcot.planner import Cell, Terrain, prepare
from hexcot.planner.graph import default_table
mode, n = sys.argv[1], int(sys.argv[2])

def terrain(n, seed=0):
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** 0.9
    h = np.real(np.fft.ifft2(spec))
    # Cell-to-cell grades with a standard deviation of 0.15 (rolling ground): steep enough that the planes under
    # the edges matter, gentle enough that most of it can be walked (atan(0.5) = 0.46 rad is the standing limit).
    h *= 0.15 * 0.02 / np.std(np.diff(h, axis=1))
    holes = rng.random((n, n)) < 0.002
    holes[0, 0] = holes[-1, -1] = False
    h[holes] = np.nan
    return Terrain(h, 0.02)

class FallLine:
    # The table's cost read on the fall line of each edge only (no cross-slope): the 1-D costs of before
    # issue 11, the same-run baseline for what pricing the plane costs.

    sampled = True  # sampled on a grade grid as before (custom costs are otherwise priced per edge, exactly)

    def __init__(self, inner):
        self.inner = inner
        self.max_grade = inner.max_grade

    def __call__(self, run, rise, mu, k_s):
        return self.inner(run, rise, mu, k_s)

t = terrain(n)
table = default_table()
from hexcot.planner.costs import TableEdgeCost
opts = {"edge_cost": FallLine(TableEdgeCost(table, table.robot))} if mode == "ours1d" else {}
if mode == "battery":  # the battery objective of a DC-motor robot (issue 25): the same search on battery curves
    from hexcot.costmodel.params import ROBOT_PRESETS
    opts = {"objective": "battery", "electrical": ROBOT_PRESETS["paper-30g-dc"].electrical}
small = terrain(16)
g0 = prepare(small, **opts); g0.search(0, target=255, stop_at_target=False)  # compile outside the timing
out = {}
if mode in ("ours", "ours1d", "battery"):
    t0 = time.perf_counter()
    g = prepare(t, **opts)
    t1 = time.perf_counter()
    goal = n * n - 1
    res = g.search(0, target=goal, stop_at_target=False)  # route to goal and the full range in one search
    if not np.isfinite(res.cost.flat[goal]):  # the far corner walled off: route to the costliest reached cell
        goal = int(np.argmax(np.where(np.isfinite(res.cost), res.cost, -1).ravel()))
    cells = g.path(res, goal)
    t2 = time.perf_counter()
    out = {"prepare_s": t1 - t0, "search_s": t2 - t1, "total_s": t2 - t0, "settled": res.settled,
           "goal_cost": float(res.cost.flat[goal]), "route_vertices": len(cells),
           "costs": [float(np.nanmax(np.where(np.isfinite(res.cost), res.cost, np.nan)))],
           "reached_fraction": float(np.isfinite(res.cost).mean())}
elif mode == "scipy":
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    from hexcot.planner import _search
    from hexcot.planner._compiled import Neighbours
    g = prepare(t)
    nb = g.nbr
    t0 = time.perf_counter()
    us, vs, ws = _search.all_edges(g._grid(), Neighbours.of(nb), g._search_curves())
    ws = np.maximum(ws, 1e-300)  # csgraph drops explicit zeros
    m = csr_matrix((ws, (us, vs)), shape=(n * n, n * n))
    t1 = time.perf_counter()
    d = dijkstra(m, directed=True, indices=0)
    t2 = time.perf_counter()
    out = {"build_s": t1 - t0, "search_s": t2 - t1, "total_s": t2 - t0, "edges": int(len(ws)),
           "costs": [float(np.nanmax(np.where(np.isfinite(d), d, np.nan)))]}
elif mode == "networkx":
    import networkx as nx
    from hexcot.planner import _search
    from hexcot.planner._compiled import Neighbours
    g = prepare(t)
    nb = g.nbr
    t0 = time.perf_counter()
    us, vs, ws = _search.all_edges(g._grid(), Neighbours.of(nb), g._search_curves())
    G = nx.DiGraph()
    G.add_weighted_edges_from(zip(us.tolist(), vs.tolist(), ws.tolist()))
    t1 = time.perf_counter()
    d = nx.single_source_dijkstra_path_length(G, 0)
    t2 = time.perf_counter()
    out = {"build_s": t1 - t0, "search_s": t2 - t1, "total_s": t2 - t0, "costs": [max(d.values())]}
out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def run(mode: str, n: int) -> dict:
    proc = subprocess.run([sys.executable, "-c", WORKER, mode, str(n)], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)


def baseline_rss() -> float:
    code = (
        "import resource; import numpy, scipy, numba; from hexcot.planner import prepare; "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def battery_ratio(n: int, repeat: int) -> None:
    """The battery objective's route + full range against the energy objective's, runs alternating (same-run
    baseline); the median of each."""
    energy, battery = [], []
    for _ in range(repeat):
        energy.append(run("ours", n))
        battery.append(run("battery", n))
    e = sorted(energy, key=lambda r: r["total_s"])[repeat // 2]
    b = sorted(battery, key=lambda r: r["total_s"])[repeat // 2]
    ratio = b["total_s"] / e["total_s"]
    print(
        f"{n}^2, route + full range: energy objective median {e['total_s']:.3f} s (prepare {e['prepare_s']:.3f} s, "
        f"search {e['search_s']:.3f} s); battery objective (paper-30g-dc: DC motor, 0.1 W) {b['total_s']:.3f} s "
        f"(prepare {b['prepare_s']:.3f} s, search {b['search_s']:.3f} s; settled {b['settled']:,} against "
        f"{e['settled']:,}); ratio {ratio:.2f}x, target <= 1.1x: "
        f"{'met' if ratio <= 1.1 else 'NOT met'}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1024,2048")
    ap.add_argument("--nx-size", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=5, help="runs of ours per size (median reported)")
    ap.add_argument(
        "--battery-only",
        action="store_true",
        help="only the battery objective against the energy objective at 1024^2 (issue 25's <= 1.1x), alternating",
    )
    args = ap.parse_args()
    if args.battery_only:
        battery_ratio(1024, max(args.repeat, 1))
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    base_mb = baseline_rss()
    print(f"interpreter + numpy/scipy/numba/planner imported: {base_mb:.0f} MB resident")
    for n in sizes:
        runs = sorted((run("ours", n) for _ in range(max(args.repeat, 1))), key=lambda r: r["total_s"])
        ours = runs[len(runs) // 2]  # the median run (by total time)
        ours["peak_mb"] = max(r["peak_mb"] for r in runs)
        spread = f"{runs[0]['total_s']:.3f}-{runs[-1]['total_s']:.3f} s over {len(runs)} runs"
        print(
            f"{n}^2, 16-connected, route + full one-way range in one search: median {ours['total_s']:.3f} s "
            f"({spread}; prepare {ours['prepare_s']:.3f} s, search {ours['search_s']:.3f} s, {ours['settled']:,} cells "
            f"settled, {ours['reached_fraction']:.1%} of the terrain reachable), peak {ours['peak_mb']:.0f} MB "
            f"({ours['peak_mb'] - base_mb:.0f} MB above the imports)"
        )
        if n == 1024:
            sc = run("scipy", n)
            same = math.isclose(sc["costs"][0], ours["costs"][0], rel_tol=1e-9)
            print(
                f"  baseline scipy.sparse.csgraph.dijkstra, build included: {sc['total_s']:.3f} s (build "
                f"{sc['build_s']:.3f} s, search {sc['search_s']:.3f} s, {sc['edges']:,} edges), peak "
                f"{sc['peak_mb']:.0f} MB; same largest reached cost: {same}; "
                f"ratio scipy / ours {sc['total_s'] / ours['total_s']:.1f}x"
            )
            m = args.nx_size
            nxr = run("networkx", m)
            ours_m = run("ours", m)
            scale = (n * n * math.log(n * n)) / (m * m * math.log(m * m))
            est = nxr["total_s"] * scale
            print(
                f"  baseline networkx on {m}^2: {nxr['total_s']:.2f} s (ours there {ours_m['total_s']:.4f} s; same "
                f"largest cost: {math.isclose(nxr['costs'][0], ours_m['costs'][0], rel_tol=1e-9)}); extrapolated "
                f"to {n}^2 by N log N: {est:.0f} s; ratio networkx / ours {est / ours['total_s']:.0f}x"
            )
            ok = ours["total_s"] <= 0.4 and ours["peak_mb"] - base_mb <= 300
            print(f"  target <= 0.4 s and <= 300 MB at 1024^2: {'met' if ok else 'NOT met'}")
            flat = sorted((run("ours1d", n) for _ in range(max(args.repeat, 1))), key=lambda r: r["total_s"])
            one = flat[len(flat) // 2]
            ratio = ours["total_s"] / one["total_s"]
            print(
                f"  baseline: the same search on the 1-D (fall-line) costs, median {one['total_s']:.3f} s "
                f"(prepare {one['prepare_s']:.3f} s, search {one['search_s']:.3f} s): pricing the plane under "
                f"each edge costs {ratio:.2f}x"
            )
        if n == 2048:
            print(f"  target 2048^2 in <= 2 s: {'met' if ours['total_s'] <= 2 else 'NOT met'}")


if __name__ == "__main__":
    main()
