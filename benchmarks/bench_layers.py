"""Benchmark `prepare` with per-cell surface layers against one full search (issue 14), on a 1024^2 terrain.

The terrain is benchmarks/bench_planner.py's rolling ground (0.02 m cells, cell-to-cell grades of sd 0.15, a few
holes), 16-connected. Cases:
  * one surface (the default, no layers): the baseline;
  * a class map with a legend: 6 classes in blobs (a smooth random field cut into six bands);
  * a continuous mu layer rounded to 0.01 (0.3 .. 1.0: 71 distinct values), k_s 100 N/m everywhere;
  * an unrounded continuous layer: mu 0.3 .. 1.0 and k_s 50 .. 2000 N/m (log-uniform), both smooth random fields,
    about a million distinct (mu, k_s) pairs.
Each run is a fresh subprocess (for a clean peak RSS, as bench_planner.py measures it: ru_maxrss, less the
resident size of an interpreter that has imported numpy, scipy, numba and the planner). In it the kernels are
compiled on a 16^2 terrain with the same kind of layer first (outside the timing), then `prepare` is timed, then
one full one-to-all search from the corner (`GridGraph.search(0, target=-1)`), the reference. Runs are repeated
(``--repeat``) and the min and median reported: the machine is shared.

    python benchmarks/bench_layers.py [--size 1024] [--repeat 3] [--cases one,classes,mu01,continuous] [--reading R]

Targets (issue 14): prepare <= 0.5 x one full search, and <= 300 MB peak above the imports, for each layered case.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

WORKER = r"""
import json, resource, sys, time
import numpy as np
from hexcot.planner import Terrain, prepare
case, n, reading = sys.argv[1], int(sys.argv[2]), sys.argv[3]
if reading:  # the table read another way (--reading): every query of this process gets that reading
    import hexcot.planner.graph as graph_module
    table = graph_module.default_table().with_interpolation(reading)
    graph_module.default_table = lambda: table

def field(n, seed, power):
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** power
    return np.real(np.fft.ifft2(spec))

def heights(n, seed=0):
    h = field(n, seed, 0.9)
    h *= 0.15 * 0.02 / np.std(np.diff(h, axis=1))
    rng = np.random.default_rng(seed + 100)
    holes = rng.random((n, n)) < 0.002
    holes[0, 0] = holes[-1, -1] = False
    h[holes] = np.nan
    return h

def unit(f):
    # a smooth field mapped to [0, 1] by its rank (uniform marginals)
    r = np.argsort(np.argsort(f.ravel()))
    return (r / max(r.size - 1, 1)).reshape(f.shape)

LEGEND = {0: {"mu": 0.3, "k_s": 50.0}, 1: {"mu": 0.45, "k_s": 100.0}, 2: {"mu": 0.55, "k_s": 300.0},
          3: {"mu": 0.7, "k_s": 1000.0}, 4: {"mu": 0.85, "k_s": 5000.0}, 5: {"mu": 1.0, "k_s": 1e4}}

def terrain(case, n):
    h = heights(n)
    if case == "one":
        return Terrain(h, 0.02)
    if case == "classes":
        u = unit(field(n, 1, 1.2))
        return Terrain(h, 0.02, classes=np.minimum((u * 6).astype(np.int64), 5), legend=LEGEND)
    if case == "mu01":
        mu = np.round(0.3 + 0.7 * unit(field(n, 2, 1.2)), 2)
        return Terrain(h, 0.02, mu=mu, k_s=np.full((n, n), 100.0))
    if case == "continuous":
        mu = 0.3 + 0.7 * unit(field(n, 2, 1.2))
        k_s = np.exp(np.log(50.0) + np.log(40.0) * unit(field(n, 3, 1.2)))
        return Terrain(h, 0.02, mu=mu, k_s=k_s)
    raise SystemExit(f"unknown case {case!r}")

small = terrain(case, 16)
g0 = prepare(small); g0.search(0); del g0  # compile outside the timing
t = terrain(case, n)
del small
t0 = time.perf_counter()
g = prepare(t)
t1 = time.perf_counter()
res = g.search(0)  # one full one-to-all search: the reference
t2 = time.perf_counter()
finite = np.isfinite(res.cost)
print(json.dumps({"prepare_s": t1 - t0, "search_s": t2 - t1, "classes": len(g.surfaces),
                  "reached": float(finite.mean()), "max_cost": float(res.cost[finite].max()),
                  "sum_cost": float(res.cost[finite].sum()),
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

CASES = {
    "one": "one surface (no layers; the baseline)",
    "classes": "a class map with a legend (6 classes in blobs)",
    "mu01": "a continuous mu layer rounded to 0.01 (71 values)",
    "continuous": "an unrounded continuous layer (mu and k_s)",
}


def run(case: str, n: int, reading: str = "") -> dict | str:
    proc = subprocess.run([sys.executable, "-c", WORKER, case, str(n), reading], capture_output=True, text=True)
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines()
        return lines[-1] if lines else f"exit {proc.returncode}"
    return json.loads(proc.stdout)


def baseline_rss() -> float:
    code = (
        "import resource; import numpy, scipy, numba; from hexcot.planner import prepare; "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3, help="runs per case, each in a fresh process")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--reading", default="", help="the table's reading (power, linear, normalised; default: its own)")
    args = ap.parse_args()
    base_mb = baseline_rss()
    n = args.size
    print(f"{n}^2 rolling ground, 16-connected; interpreter + numpy/scipy/numba/planner imported: {base_mb:.0f} MB")
    missed = False
    for case in args.cases.split(","):
        if case not in CASES:
            sys.exit(f"--cases: unknown case {case!r}; choose from {', '.join(CASES)}")
        runs = [run(case, n, args.reading) for _ in range(max(args.repeat, 1))]
        errors = [r for r in runs if isinstance(r, str)]
        if errors:
            print(f"{CASES[case]}: prepare failed: {errors[0]}")
            if case != "one":
                print("  target prepare <= 0.5 x search and <= 300 MB above the imports: not met (it fails)")
                missed = True
            continue
        good = [r for r in runs if isinstance(r, dict)]
        prep = sorted(r["prepare_s"] for r in good)
        search = sorted(r["search_s"] for r in good)
        ratios = sorted(r["prepare_s"] / r["search_s"] for r in good)
        peak = max(r["peak_mb"] for r in good) - base_mb
        print(
            f"{CASES[case]}: {good[0]['classes']} classes; prepare min {prep[0]:.3f} s, median "
            f"{statistics.median(prep):.3f} s; full search min {search[0]:.3f} s, median "
            f"{statistics.median(search):.3f} s;"
            f" {good[0]['reached']:.1%} reached, largest cost {good[0]['max_cost']:.6g}, sum {good[0]['sum_cost']:.10g}"
        )
        ok_t = statistics.median(ratios) <= 0.5
        ok_m = peak <= 300
        verdict = "met" if (ok_t and ok_m) else "not met"
        label = "baseline (no target)" if case == "one" else "target prepare <= 0.5 x search and <= 300 MB"
        print(
            f"  {label}: ratio prepare / search median {statistics.median(ratios):.2f} "
            f"({ratios[0]:.2f}-{ratios[-1]:.2f}), peak {peak:.0f} MB above the imports"
            + ("" if case == "one" else f": {verdict}")
        )
        missed |= case != "one" and not (ok_t and ok_m)
    sys.exit(1 if missed else 0)


if __name__ == "__main__":
    main()
