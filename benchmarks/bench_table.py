"""Benchmark the COT table: build time of the default grid (incline x course x mu x k_s), and lookup time for
1e6 points on planes.

Baselines measured in the same run:
  * build: the simulator run one grid point at a time in a plain loop (hexcot.costmodel.simulate, one thread),
    timed on a seeded random sample of grid points and extrapolated to the whole grid (the sample is random so
    near-critical points, which need more cycles, are represented in proportion);
  * lookup: scipy.interpolate.RegularGridInterpolator on the same arrays (linear, in incline, course, mu,
    log k_s), compared where every corner of the query's cell is feasible (where the table's refined boundary
    and RGI's plain cells coincide).

    python benchmarks/bench_table.py [--sample 400] [--lookups 1000000] [--check 200] [--check-only]
                                     [--motor-only] [--repeats 3]

``--check N`` also measures the shipped table against direct simulation at N seeded random points (issue 26,
``hexcot table check``), both readings (linear, normalised); ``--check-only`` does only that.

The motor quantities (issue 25: each leg's positive work and the torque-squared integrals, stored since ssl-5)
against a same-run baseline: a small grid (16 inclines x 5 courses x 4 mu x 4 k_s = 1,280 points and the
bisection) built with them and without them (the kernel's P_MOTOR switch, ``pack_params(motor_quantities=False)``:
the same simulation, the three integrals skipped), alternately ``--repeats`` times each, the best of each
compared; the two tables' other arrays must be the same bits. Part of every run; ``--motor-only`` does only that.
Target (issue 25): with them <= 1.2x without.

Targets (issue 11): the full default grid in <= 120 s using both cores; 1e6 lookups in <= 0.4 s (issue 3 had
0.2 s for the 3-D table).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sample", type=int, default=400)
    ap.add_argument("--lookups", type=int, default=1_000_000)
    ap.add_argument("--check", type=int, default=0, help="points of the accuracy check (0: none)")
    ap.add_argument("--check-only", action="store_true", help="only the accuracy check")
    ap.add_argument("--seed", type=int, default=1, help="seed of the check's points")
    ap.add_argument("--motor-only", action="store_true", help="only the motor quantities' build overhead")
    ap.add_argument("--repeats", type=int, default=3, help="builds of the motor comparison, each way")
    args = ap.parse_args()
    if args.motor_only:
        motor_overhead(args.repeats)
        return
    if args.check or args.check_only:
        check(args.check or 200, args.seed)
        if args.check_only:
            return

    import numba
    from scipy.interpolate import RegularGridInterpolator

    from hexcot.costmodel.compliant import simulate
    from hexcot.costmodel.params import RobotParams, Surface
    from hexcot.costmodel.table import TableGrid, build_table

    grid = TableGrid()
    simulate()  # compile / load the numba cache outside the timings
    build_table(grid=TableGrid(slopes=(0.0, 0.1), mus=(0.5, 0.6), kss=(100.0, 200.0)))  # compile the build's path

    import hexcot.costmodel.table as table_module

    bisect = table_module._critical_inclines
    spent = {}

    def timed_bisection(*a, **k):  # the bisection's share, to compare the grid sweep with the loop alone
        t = time.perf_counter()
        try:
            return bisect(*a, **k)
        finally:
            spent["bisection"] = time.perf_counter() - t

    table_module._critical_inclines = timed_bisection
    t0 = time.perf_counter()
    table = build_table(grid=grid)
    build = time.perf_counter() - t0
    table_module._critical_inclines = bisect
    sweep = build - spent["bisection"]
    print(
        f"build, default grid {grid.shape} = {grid.size} points + critical-incline bisection, "
        f"{numba.get_num_threads()} threads: {build:.2f} s (the grid {sweep:.2f} s = {sweep / grid.size * 1e3:.2f} ms "
        f"per point, the bisection {spent['bisection']:.2f} s)"
    )

    rng = np.random.default_rng(0)
    pts = grid.points()[rng.choice(grid.size, args.sample, replace=False)]
    numba.set_num_threads(1)
    t0 = time.perf_counter()
    for inc, c, m, k in pts:
        simulate(RobotParams(), Surface(mu=m, k_s=k), incline=inc, course=c)
    loop = time.perf_counter() - t0
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    per = loop / args.sample
    print(
        f"baseline, plain loop of simulate() one point at a time (1 thread): {args.sample} sampled points in "
        f"{loop:.2f} s = {per * 1e3:.2f} ms per point, extrapolated to {grid.size} points: {per * grid.size:.1f} s"
    )
    print(
        f"ratio loop / the build's grid sweep: {per * grid.size / sweep:.2f}x  (target: build <= 120 s: "
        f"{'met' if build <= 120 else 'NOT met'})"
    )

    motor_overhead(args.repeats)

    n = args.lookups
    a = rng.uniform(0.0, 0.6, n)
    c = rng.uniform(0.0, np.pi, n)
    m = rng.uniform(0.1, 1.2, n)
    k = np.exp(rng.uniform(np.log(20), np.log(1e5), n))
    table.cot(a[:10], c[:10], m[:10], k[:10])  # compile
    t0 = time.perf_counter()
    ours = table.cot(a, c, m, k)
    look = time.perf_counter() - t0
    passable = table.inclines[:, None, None, None] <= table.critical[None]
    values = np.where(passable, table.arrays["cot_no_regen"], np.inf)
    axes = (table.inclines, table.courses, table.mus, np.log(table.kss))
    rgi = RegularGridInterpolator(axes, values, method="linear")
    t0 = time.perf_counter()
    theirs = rgi(np.column_stack([a, c, m, np.log(k)]))
    base = time.perf_counter() - t0
    both = np.isfinite(ours) & np.isfinite(theirs) & (theirs != 0)
    err = np.max(np.abs(ours[both] - theirs[both]) / np.abs(theirs[both]))
    gained = np.isfinite(ours) & ~np.isfinite(theirs)
    print(
        f"lookup of {n:,} points: {look:.3f} s; baseline RegularGridInterpolator: {base:.3f} s; "
        f"ratio {base / look:.1f}x; max relative difference where both finite {err:.1e}; feasible by the "
        f"refined boundary but lost in a coarse cell: {gained.mean():.1%} of the queries; "
        f"target <= 0.4 s: {'met' if look <= 0.4 else 'NOT met'}"
    )


def motor_overhead(repeats: int) -> None:
    """Build a small grid with and without the motor quantities (alternately, ``repeats`` times each) and print
    the best times and their ratio; the arrays both builds store must agree bit for bit."""
    import functools
    import math

    import numba

    import hexcot.costmodel.compliant as compliant
    from hexcot.costmodel.table import ARRAY_KEYS, CRITICAL_KEYS, TableGrid, build_table

    grid = TableGrid(
        inclines=tuple(np.round(np.linspace(0.0, 0.6, 16), 12)),
        courses=tuple(np.linspace(0.0, math.pi, 5)),
        mus=(0.3, 0.5, 0.8, 1.2),
        kss=(50.0, 200.0, 1e3, 1e4),
    )
    pack = compliant.pack_params
    without = functools.partial(pack, motor_quantities=False)

    def build(motor: bool):
        compliant.pack_params = pack if motor else without  # table.run_chunk imports it at each call
        try:
            t0 = time.perf_counter()
            table = build_table(grid=grid)
            return time.perf_counter() - t0, table
        finally:
            compliant.pack_params = pack

    build(True)  # compile / load the numba cache outside the timings
    times: dict[bool, list[float]] = {True: [], False: []}
    tables = {}
    for _ in range(max(repeats, 1)):
        for motor in (False, True):
            spent, tables[motor] = build(motor)
            times[motor].append(spent)
    motor_keys = {"cot_no_regen_leg", "tau2_leg", "tau2_shared"}
    same = all(
        np.array_equal(tables[True].arrays[k], tables[False].arrays[k], equal_nan=True)
        for k in ARRAY_KEYS
        if k not in motor_keys
    ) and all(
        np.array_equal(tables[True].critical_values[k], tables[False].critical_values[k], equal_nan=True)
        for k in CRITICAL_KEYS
        if k not in motor_keys
    )
    same = same and np.array_equal(tables[True].critical, tables[False].critical)
    on, off = min(times[True]), min(times[False])
    print(
        f"motor quantities, grid {grid.shape} = {grid.size} points + bisection, {numba.get_num_threads()} threads, "
        f"best of {len(times[True])}: with {on:.2f} s, without {off:.2f} s (all: with "
        f"{', '.join(f'{t:.2f}' for t in times[True])}; without {', '.join(f'{t:.2f}' for t in times[False])}); "
        f"ratio {on / off:.3f}x (target <= 1.2x: {'met' if on <= 1.2 * off else 'NOT met'}); other arrays "
        f"{'identical' if same else 'DIFFER'}"
    )


def check(n: int, seed: int) -> None:
    """The shipped table against direct simulation at ``n`` seeded points, both readings (the same simulations)."""
    import dataclasses

    from hexcot.costmodel.check import check_table
    from hexcot.costmodel.table import CotTable

    t0 = time.perf_counter()
    base = check_table(CotTable.load(), n, seed)
    spent = time.perf_counter() - t0
    inc, crs, mu, ks = base.points.T
    for name in ("linear", "normalised"):
        table = CotTable.load().with_interpolation(name)
        cot = np.asarray(table.cot(inc, crs, mu, ks))
        run = dataclasses.replace(
            base, cot_table=cot, speed_table=np.asarray(table.speed(inc, crs, mu, ks)), feasible_table=np.isfinite(cot)
        )
        s = run.summary()

        def pct(d):
            return "-" if d["p50"] is None else " / ".join(f"{100 * d[k]:.2f}" for k in ("p50", "p95", "max")) + " %"

        far = s["far"]
        wrong = far["feasible_read_as_impassable"] + far["impassable_read_as_feasible"]
        print(
            f"check, {n} points (seed {seed}, {name}; simulated in {spent:.0f} s): beyond 0.005 rad of the critical "
            f"incline ({far['points']} points) COT {pct(far['cot_error'])}, speed {pct(far['speed_error'])}, "
            f"feasibility wrong {wrong}; near it {s['near']['points']} points, COT {pct(s['near']['cot_error'])}; "
            f"target p95 <= 2 %, max <= 5 %: "
            f"{'met' if far['cot_error']['p95'] <= 0.02 and far['cot_error']['max'] <= 0.05 else 'NOT met'}"
        )


if __name__ == "__main__":
    main()
