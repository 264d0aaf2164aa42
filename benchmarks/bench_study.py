"""Benchmark design studies (issue 16): 16 variants on a local Dask cluster of 2 worker processes against the
plain local thread pool, each from an empty table cache.

Reports the wall time of each, the scheduling overhead per variant (the cluster's wall time less the pool's, per
variant, on the same 2 cores: what Dask's scheduler, serialisation and the worker processes cost), the
throughput in core-seconds per variant, and the projected time of 10^4 variants on N workers: on this study's
grid, and on the shipped table's default grid (its build time measured once by benchmarks/bench_table.py,
scaled by the points).

    python benchmarks/bench_study.py [--variants 16] [--workers 2] [--default-grid-seconds 87]

No target: the figures go into docs/scaling.md.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time


def spec(n: int) -> dict:
    """A Latin hypercube over mass, leg length and frequency on a grid of ~400 points (seconds per table)."""
    return {
        "name": "bench",
        "robot": "paper-30g",
        "lhs": {"n": n, "seed": 16, "ranges": {"mass": [0.02, 0.06], "leg_length": [0.015, 0.03], "freq": [6, 12]}},
        "grid": {
            "incline_rad": [round(0.05 * i, 2) for i in range(10)],
            "course_rad": [0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi],
            "mu": [0.3, 0.6, 1.0],
            "k_s_n_per_m": [100.0, 1000.0, 1e5],
        },
        "surfaces": [{"name": "grass", "mu": 0.6, "k_s_n_per_m": 100.0}],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--builders", type=int, default=2)
    ap.add_argument("--default-grid-seconds", type=float, default=87.0, help="one default-grid table on 2 cores")
    args = ap.parse_args()

    from hexcot.costmodel.table import TableGrid, build_table
    from hexcot.planner.study import parse_spec, run_study, study_executor

    s = parse_spec(spec(args.variants))
    build_table(grid=TableGrid(slopes=(0.0, 0.1), mus=(0.5, 0.6), kss=(100.0, 200.0)))  # compile outside timings
    cores = os.cpu_count() or 1
    print(f"study: {args.variants} variants, table grid {s.grid.shape} = {s.grid.size} points each; {cores} cores")

    with tempfile.TemporaryDirectory() as cache:
        t = time.perf_counter()
        pool = run_study(s, cache, builders=args.builders)
        t_pool = time.perf_counter() - t
    assert pool.built == args.variants
    print(f"  local thread pool ({cores} threads):      {t_pool:7.2f} s wall, {t_pool / args.variants:.3f} s/variant")

    with tempfile.TemporaryDirectory() as cache:
        t = time.perf_counter()
        with study_executor(cluster="local", workers=args.workers) as (executor, where):
            t_start = time.perf_counter() - t
            t = time.perf_counter()
            dask = run_study(s, cache, executor=executor, builders=args.builders)
            t_dask = time.perf_counter() - t
    assert dask.built == args.variants
    print(f"  {where}: {t_dask:7.2f} s wall (+ {t_start:.2f} s to start it), {t_dask / args.variants:.3f} s/variant")
    chunks = math.ceil(s.grid.size / 32)
    overhead = (t_dask - t_pool) / args.variants
    print(
        f"  scheduling overhead: {overhead * 1e3:+.0f} ms per variant ({t_dask / t_pool:.2f}x the pool; "
        f">= {chunks} chunk tasks + 7 bisection rounds per table)"
    )
    core_s = t_dask * args.workers / args.variants
    # one default-grid table in core-seconds (bench_table.py's build time on 2 cores), plus the measured overhead
    default_core_s = args.default_grid_seconds * 2 + max(overhead, 0.0) * args.workers
    print(f"  throughput: {core_s:.2f} core-s per variant on this grid; {default_core_s:.0f} on the default grid")
    print(
        "  projected 10^4 variants (perfect scaling of the measured per-worker rate, overhead included; start-up ~1 s):"
    )
    for n in (2, 16, 64, 256, 1024):
        here = 1e4 * core_s / n
        full = 1e4 * default_core_s / n
        print(f"    N = {n:5d} workers: {here / 3600:8.2f} h on this grid, {full / 3600:8.1f} h on the default grid")


if __name__ == "__main__":
    main()
