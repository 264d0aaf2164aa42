"""The table's accuracy against direct simulation (issue 26), without re-simulating for every table or reading.

``hexcot table check`` simulates its points each time (40 points ~25 s on the 2 cores); comparing grids and
readings needs the same points many times. This script simulates a seeded sample once and saves it (the "truth":
the points, the simulator's arrays there and each point's bisected critical incline), then evaluates any table in
any reading against saved truths exactly as ``hexcot table check`` does (the same TableCheck and summary):

    python benchmarks/check_truth.py make --points 200 --seed 1 --out truth200s1.npz   # simulate once
    python benchmarks/check_truth.py eval truth40s0.npz truth200s1.npz truth300s7.npz \\
        [--table T.npz] [--interpolation power,normalised] [--worst 8]

A truth depends on the simulator (the model version) and on the ranges of the table's axes (where the points are
drawn), not on its grid: the critical inclines are bisected on the grid of the table it was made with
(``--table``), to that table's resolution. The figures in docs/model.md ("Accuracy against direct simulation")
were measured so, on the samples 40 points seed 0, 200 seed 1 and 300 seed 7.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def make(table_path: str | None, n: int, seed: int, out: str) -> None:
    from hexcot.costmodel.check import sample_points, simulate_points
    from hexcot.costmodel.table import CotTable

    table = CotTable.load(table_path)
    points = sample_points(table, n, seed)
    t0 = time.perf_counter()
    sim, crit = simulate_points(table, points)
    np.savez(out, points=points, crit=crit, **sim)
    print(f"{out}: {n} points, seed {seed}, simulated in {time.perf_counter() - t0:.1f} s")


def evaluate(table, truth_path: str):
    """The :class:`~hexcot.costmodel.check.TableCheck` of ``table`` (in its own reading) on a saved truth."""
    from hexcot.costmodel.check import compare

    d = np.load(truth_path, allow_pickle=False)
    return compare(table, d["points"], d, d["crit"])


def _pct(d: dict) -> str:
    return " / ".join("-" if v is None else f"{100 * v:.2f}" for v in d.values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("make", help="simulate a seeded sample and save it")
    mk.add_argument("--points", type=int, default=40)
    mk.add_argument("--seed", type=int, default=0)
    mk.add_argument("--out", required=True)
    mk.add_argument("--table", default=None, help="the table whose axes and grid the sample uses (default: shipped)")
    ev = sub.add_parser("eval", help="evaluate a table against saved samples")
    ev.add_argument("truths", nargs="+")
    ev.add_argument("--table", default=None, help="table file (default: the shipped one)")
    ev.add_argument("--interpolation", default="power", help="comma-separated readings")
    ev.add_argument("--worst", type=int, default=0, help="list the N worst COT points beyond the band")
    args = ap.parse_args()
    if args.cmd == "make":
        make(args.table, args.points, args.seed, args.out)
        return
    from hexcot.costmodel.table import CotTable

    table = CotTable.load(args.table)
    print("sample | reading | COT p50 / p95 / max % | speed p50 / p95 / max % | critical p50 / p95 / max mrad | wrong")
    for reading in args.interpolation.split(","):
        for truth in args.truths:
            c = evaluate(table.with_interpolation(reading), truth)
            s = c.summary()
            far = s["far"]
            crit = " / ".join(f"{1000 * v:.2f}" for v in s["critical_incline_error_rad"].values())
            wrong = far["feasible_read_as_impassable"] + far["impassable_read_as_feasible"]
            print(
                f"{truth} | {reading} | {_pct(far['cot_error'])} | {_pct(far['speed_error'])} | {crit} | {wrong} "
                f"({s['near']['points']} near)"
            )
            if args.worst:
                e = c.cot_signed_error
                order = np.argsort(-np.nan_to_num(np.abs(np.where(c.near, np.nan, e))))[: args.worst]
                for q in order:
                    inc, crs, mu, ks = c.points[q]
                    print(
                        f"    {100 * e[q]:+7.2f} % at ({inc:.3f}, {crs:.3f}, {mu:.3f}, {ks:.0f} N/m), "
                        f"{c.critical_sim[q] - inc:.4f} rad below its limit: table {c.cot_table[q]:.4f}, "
                        f"simulator {c.cot_sim[q]:.4f}"
                    )


if __name__ == "__main__":
    main()
