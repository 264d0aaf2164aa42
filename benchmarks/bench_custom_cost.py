"""Benchmark exact custom edge costs (issue 29) against scikit-image's MCP_Geometric on the same isotropic cost.

The cost is a friction raster: a smooth random field cut into ``--classes`` bands (20 by default), cost per metre
= the cell's value (0.3 .. 1.0). In hexcot it is the custom edge cost ``f = run * mu`` on a mu layer holding the
raster (``objective="time"``, ``connectivity=8``): an edge between two cells is priced half on each (a diagonal
through the shared corner, the side cells touched at a point only), which is MCP_Geometric's length x the mean of
the two cells' costs. The two cost surfaces from the centre are compared (max relative difference, expected at
rounding level) and timed: hexcot's ``prepare`` (the per-edge pricing) and its one-to-all search, against
skimage's ``MCP_Geometric(costs, fully_connected=True).find_costs([start])`` (its construction included). Runs
are repeated (``--repeat``) and the min reported: the machine is shared, and each ratio is of two timings of the
same run.

    python benchmarks/bench_custom_cost.py [--sizes 341,1023,2046] [--repeat 3] [--classes 20]

scikit-image is this benchmark's own optional extra (``pip install hexcot[bench]``); without it the comparison is
skipped with a message and hexcot's own prepare / search ratio is still measured.

Targets (issue 29): prepare + search <= 0.8 x skimage at 1023^2 and 2046^2; prepare / search <= 1.0 at 1024^2.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def friction(n: int, classes: int, seed: int = 0) -> np.ndarray:
    """A smooth random field on n x n cut into ``classes`` equal-count bands, valued 0.3 .. 1.0."""
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** 1.2
    f = np.real(np.fft.ifft2(spec))
    edges = np.quantile(f, np.linspace(0, 1, classes + 1)[1:-1])
    band = np.searchsorted(edges, f)
    return np.round(0.3 + 0.7 * band / max(classes - 1, 1), 6)


def per_mu(run, rise, mu, k_s):
    """Cost per metre = the cell's value: run x mu, as time and as energy (the height plays no part)."""
    e = np.asarray(run, dtype=float) * np.asarray(mu, dtype=float)
    return e, e


def best(fn, repeat: int):
    """(min seconds, last result) of ``repeat`` calls of ``fn``."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="341,1023,2046")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--classes", type=int, default=20)
    args = ap.parse_args()

    from hexcot.planner import Terrain, prepare

    try:
        from skimage.graph import MCP_Geometric
    except ImportError:
        MCP_Geometric = None
        print("scikit-image is not installed (pip install hexcot[bench]): the MCP comparison is skipped")

    small = Terrain(np.zeros((16, 16)), 1.0, mu=friction(16, 4), k_s=np.full((16, 16), 100.0))
    prepare(small, edge_cost=per_mu, objective="time", connectivity=8).search(0, target=-1)  # compile
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        mu = friction(n, args.classes)
        terrain = Terrain(np.zeros((n, n)), 1.0, mu=mu, k_s=np.full((n, n), 100.0))
        c = n // 2
        t_prep, graph = best(lambda t=terrain: prepare(t, edge_cost=per_mu, objective="time", connectivity=8),
                             args.repeat)  # fmt: skip
        t_search, res = best(lambda g=graph, src=c * n + c: g.search(src, target=-1), args.repeat)
        row = {
            "size": n,
            "surfaces": len(graph.surfaces),
            "prepare_s": round(t_prep, 4),
            "search_s": round(t_search, 4),
            "prepare_over_search": round(t_prep / t_search, 2),
        }
        if MCP_Geometric is not None:

            def sk(m=mu, c=c):
                mcp = MCP_Geometric(m, fully_connected=True)
                return mcp.find_costs([(c, c)])[0]

            t_sk, sk_costs = best(sk, args.repeat)
            ours = res.cost
            ok = np.isfinite(ours) & np.isfinite(sk_costs) & (sk_costs > 0)
            row.update(
                skimage_s=round(t_sk, 4),
                hexcot_over_skimage=round((t_prep + t_search) / t_sk, 2),
                max_rel_diff=float(np.max(np.abs(ours[ok] - sk_costs[ok]) / sk_costs[ok])),
            )
        rows.append(row)
        print(json.dumps(row), flush=True)
    for row in rows:
        n = row["size"]
        if 1000 <= n <= 1100:
            r = row["prepare_over_search"]
            print(f"target prepare / search <= 1.0 at {n}^2 (20-class layer, 8-connected): {r} "
                  f"({'met' if r <= 1.0 else 'not met'})")  # fmt: skip
        if n >= 1000 and "hexcot_over_skimage" in row:
            r = row["hexcot_over_skimage"]
            print(f"target hexcot (prepare + search) <= 0.8 x skimage MCP at {n}^2: {r} "
                  f"({'met' if r <= 0.8 else 'not met'})")  # fmt: skip


if __name__ == "__main__":
    main()
