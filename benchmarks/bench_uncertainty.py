"""Benchmark Monte Carlo ranges (issue 27): N samples of the out-and-back range against one nominal range, in the
same process, on a 512^2 rolling terrain (benchmarks/bench_layers.py's ground: 0.02 m cells, cell-to-cell grades
of sd 0.15, a few holes), one surface (grass), 16-connected, from the centre, a battery that reaches about a
third of the way to the edge.

Cases: ``surface`` samples mu (sd 0.05) and k_s (relative sd 0.2) and the capacity (relative sd 0.05): each
sample needs its own cost curves and two exact searches; ``capacity`` samples the capacity alone: one pair of
searches to the largest budget serves every sample. The kernels are compiled first on a small terrain (outside
the timing); the nominal range is ``reachable(..., round_trip=True)`` (prepare and two searches). Memory: peak RSS
(ru_maxrss) after the nominal range and after the samples, against the size of one graph's search weights and
padded arrays: the samples keep count maps, not N graphs.

    python benchmarks/bench_uncertainty.py [--size 512] [--samples 64] [--workers 2] [--cases surface,capacity]

Target (issue 27): 64 samples of the out-and-back range in <= 8 x one nominal range.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import numpy as np


def field(n: int, seed: int, power: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / np.maximum(k, 1.0 / n**2) ** power
    return np.real(np.fft.ifft2(spec))


def heights(n: int, seed: int = 0) -> np.ndarray:
    h = field(n, seed, 0.9)
    h *= 0.15 * 0.02 / np.std(np.diff(h, axis=1))
    rng = np.random.default_rng(seed + 100)
    holes = rng.random((n, n)) < 0.002
    h[holes] = np.nan
    c = n // 2
    h[c - 2 : c + 3, c - 2 : c + 3] = np.nan_to_num(h[c - 2 : c + 3, c - 2 : c + 3], nan=0.0)
    return h


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--cases", default="surface,capacity")
    args = ap.parse_args()

    from hexcot.costmodel.params import surface_preset
    from hexcot.planner import Battery, Cell, Query, Terrain, prepare, reachable
    from hexcot.planner.uncertainty import Distribution, Uncertainty, uncertain_range

    surface = surface_preset("grass")
    query = Query.of(surface=surface)
    n = args.size
    terrain = Terrain(heights(n), 0.02)
    start = Cell(n // 2, n // 2)
    small = Terrain(np.zeros((16, 16)), 0.02)
    flat = prepare(small, query).flat_cost_per_metre(0, "energy")
    battery = Battery(flat * (n * 0.02 / 3) * 2 / 3600)  # about a third of the way to the edge, out and back
    reachable(small, Cell(8, 8), battery, query=query, round_trip=True)  # compile
    before = rss_mb()
    t0 = time.perf_counter()
    nominal = reachable(terrain, start, battery, query=query, round_trip=True)
    t_nominal = time.perf_counter() - t0
    after_nominal = rss_mb()
    graph = prepare(terrain, query)
    graph_mb = (graph.weights.nbytes + graph.padded.nbytes + graph.grad.nbytes + graph.clear.nbytes) / 2**20
    report = {
        "size": n,
        "samples": args.samples,
        "nominal_s": round(t_nominal, 3),
        "nominal_reachable_cells": int(nominal.reachable.sum()),
        "peak_rss_mb_after_nominal": round(after_nominal, 1),
        "rss_mb_before": round(before, 1),
        "one_graph_arrays_mb": round(graph_mb, 1),
    }
    # The floor of a sample whose surface varies: its two exact searches (out to the budget, back), timed here on
    # the nominal graph; N of them over the worker threads cannot take less, whatever is shared.
    src = start.row * n + start.col
    budget = battery.budget_j
    g = graph.for_objective(graph.budget_objective)
    t0 = time.perf_counter()
    g.search(src, max_cost=budget)
    g.search(src, max_cost=budget, reverse=True)
    t_pair = time.perf_counter() - t0
    workers = args.workers or os.cpu_count() or 1
    floor = args.samples * t_pair / workers
    report["two_searches_s"] = round(t_pair, 3)
    report["floor_ratio_surface"] = round(floor / t_nominal, 1)
    del graph, g
    cases = {
        "surface": Uncertainty(
            samples=args.samples,
            seed=1,
            mu=Distribution.normal("mu", surface.mu, 0.05),
            k_s=Distribution.normal("k_s", surface.k_s, 0.2 * surface.k_s),
            capacity_rel_sd=0.05,
            workers=args.workers,
        ),
        "capacity": Uncertainty(samples=args.samples, seed=1, capacity_rel_sd=0.05, workers=args.workers),
    }
    for name in args.cases.split(","):
        t0 = time.perf_counter()
        mc = uncertain_range(terrain, start, battery, cases[name], query=query, round_trip=True)
        dt = time.perf_counter() - t0
        p = mc.probability_return
        report[name] = {
            "seconds": round(dt, 2),
            "ratio_to_nominal": round(dt / t_nominal, 1),
            "per_sample_s": round(dt / args.samples, 3),
            "peak_rss_mb": round(rss_mb(), 1),
            "cells_p_ge_0.5": int((p >= 0.5).sum()),
            "cells_p_ge_0.95": int((p >= 0.95).sum()),
        }
        print(f"{name}: {args.samples} samples {dt:.2f} s = {dt / t_nominal:.1f} x one nominal range "
              f"({t_nominal:.2f} s); peak RSS {rss_mb():.0f} MB", flush=True)  # fmt: skip
    print(json.dumps(report, indent=2))
    for name in args.cases.split(","):
        r = report[name]["ratio_to_nominal"]
        met = "met" if r <= 8 else "not met"
        print(f"target {args.samples} samples <= 8 x one nominal range ({name}): {r} ({met})")
    print(f"floor for the surface case: {args.samples} x the two searches ({t_pair:.3f} s) / {workers} workers = "
          f"{floor:.2f} s = {floor / t_nominal:.1f} x one nominal range")  # fmt: skip


if __name__ == "__main__":
    main()
