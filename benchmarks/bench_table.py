"""Benchmark the COT table: build time of the default grid, and lookup time for 1e6 points.

Baselines measured in the same run:
  * build: the simulator run one grid point at a time in a plain loop (costmodel.compliant.simulate, one
    thread), timed on a seeded random sample of grid points and extrapolated to the whole grid (the sample is
    random so near-critical points, which need more cycles, are represented in proportion);
  * lookup: scipy.interpolate.RegularGridInterpolator on the same arrays (linear, in slope, mu, log k_s).

    python benchmarks/bench_table.py [--sample 400] [--lookups 1000000]

Targets (issue 3): the full default grid in <= 30 s using both cores; 1e6 lookups in <= 0.2 s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sample", type=int, default=400)
    ap.add_argument("--lookups", type=int, default=1_000_000)
    args = ap.parse_args()

    import numba
    from scipy.interpolate import RegularGridInterpolator

    from hexcot.costmodel.compliant import simulate
    from hexcot.costmodel.params import RobotParams, Surface
    from hexcot.costmodel.table import TableGrid, build_table

    grid = TableGrid()
    simulate()  # compile / load the numba cache outside the timings
    build_table(grid=TableGrid(slopes=(0.0, 0.1), mus=(0.5, 0.6), kss=(100.0, 200.0)))

    t0 = time.perf_counter()
    table = build_table(grid=grid)
    build = time.perf_counter() - t0
    print(
        f"build, default grid {grid.shape} = {grid.size} points + critical-slope bisection, "
        f"{numba.get_num_threads()} threads: {build:.2f} s ({build / grid.size * 1e3:.2f} ms per point)"
    )

    rng = np.random.default_rng(0)
    pts = grid.points()[rng.choice(grid.size, args.sample, replace=False)]
    numba.set_num_threads(1)
    t0 = time.perf_counter()
    for s, m, k in pts:
        simulate(RobotParams(), Surface(mu=m, k_s=k), s)
    loop = time.perf_counter() - t0
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    per = loop / args.sample
    print(
        f"baseline, plain loop of simulate() one point at a time (1 thread): {args.sample} sampled points in "
        f"{loop:.2f} s = {per * 1e3:.2f} ms per point, extrapolated to {grid.size} points: {per * grid.size:.1f} s"
    )
    print(
        f"ratio loop / build: {per * grid.size / build:.2f}x  (target: build <= 30 s: "
        f"{'met' if build <= 30 else 'NOT met'})"
    )

    n = args.lookups
    s = rng.uniform(-0.6, 0.6, n)
    m = rng.uniform(0.1, 1.2, n)
    k = np.exp(rng.uniform(np.log(20), np.log(1e5), n))
    table.cot(s[:10], m[:10], k[:10])  # compile
    t0 = time.perf_counter()
    ours = table.cot(s, m, k)
    look = time.perf_counter() - t0
    values = np.where(table.arrays["feasible"], table.arrays["cot_no_regen"], np.inf)
    rgi = RegularGridInterpolator((table.slopes, table.mus, np.log(table.kss)), values, method="linear")
    t0 = time.perf_counter()
    theirs = rgi(np.column_stack([s, m, np.log(k)]))
    base = time.perf_counter() - t0
    both = np.isfinite(ours) & np.isfinite(theirs)
    both &= theirs != 0
    err = np.max(np.abs(ours[both] - theirs[both]) / np.abs(theirs[both]))
    print(
        f"lookup of {n:,} points: {look:.3f} s; baseline RegularGridInterpolator: {base:.3f} s; "
        f"ratio {base / look:.1f}x; max relative difference where both finite {err:.1e}; "
        f"target <= 0.2 s: {'met' if look <= 0.2 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
