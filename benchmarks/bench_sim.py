"""Benchmark the compliant-leg simulator: microseconds per parameter set per time step.

Compares, in the same run and on the same parameter sets:
  * the compiled batch kernel (costmodel._kernels.run_batch) on 1 thread and on all cores;
  * the baseline: the very same kernel code interpreted by CPython, one set at a time (a plain per-set Python
    loop), run in a subprocess with NUMBA_DISABLE_JIT=1. It is too slow to run the full batch, so it runs a
    sample of sets for a few cycles and the per-step time is extrapolated (per-step cost does not depend on
    how long a run lasts).

    python benchmarks/bench_sim.py [--sets 512] [--baseline-sets 4]

Target (issue 2): <= 1 us per set per step on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

BASELINE_CODE = r"""
import json, sys, time
import numpy as np
from hexcot.costmodel import _kernels as K
params = np.array(json.loads(sys.argv[1]))
n_sub, cycles = int(sys.argv[2]), int(sys.argv[3])
steps = 0
t0 = time.perf_counter()
for p in params:  # one set at a time
    ledger = np.zeros((2 * cycles, K.N_LEDGER))
    n, _, _ = K.run_one(p, K.LEGS, K.TRIPODS, n_sub, cycles + 1, cycles, 1e-4, 10.0, ledger, np.zeros((0, K.N_TRACE)))
    steps += n * n_sub
print(json.dumps({"seconds": time.perf_counter() - t0, "steps": steps}))
"""


def random_sets(n: int, seed: int = 0) -> np.ndarray:
    from hexcot.costmodel.compliant import pack_params
    from hexcot.costmodel.params import RobotParams, Surface

    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        surface = Surface(mu=float(rng.uniform(0.2, 1.2)), k_s=float(10 ** rng.uniform(np.log10(20), 5)))
        rows.append(pack_params(RobotParams(), surface, float(rng.uniform(-0.3, 0.3))))
    return np.array(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sets", type=int, default=512)
    ap.add_argument("--baseline-sets", type=int, default=4)
    ap.add_argument("--baseline-cycles", type=int, default=2)
    args = ap.parse_args()

    import numba

    from hexcot.costmodel.compliant import DEFAULT_OPTIONS, simulate_batch

    params = random_sets(args.sets)
    simulate_batch(params[:2])  # compile (or load the cache) outside the timing
    n_sub = DEFAULT_OPTIONS.n_sub

    results = {}
    for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        numba.set_num_threads(threads)
        t0 = time.perf_counter()
        batch = simulate_batch(params)
        dt = time.perf_counter() - t0
        steps = int(batch.steps.sum()) * n_sub
        results[threads] = (dt, steps)
        print(
            f"compiled, {threads} thread(s): {args.sets} sets, {steps:,} set-steps in {dt:.3f} s "
            f"= {dt / steps * 1e6:.3f} us per set per step"
        )

    sample = params[: args.baseline_sets]
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", BASELINE_CODE, json.dumps(sample.tolist()), str(n_sub), str(args.baseline_cycles)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    base = json.loads(proc.stdout)
    base_us = base["seconds"] / base["steps"] * 1e6
    print(
        f"baseline, plain per-set Python loop (same code, NUMBA_DISABLE_JIT=1): {base['steps']:,} set-steps "
        f"on {len(sample)} sets x {args.baseline_cycles} cycles in {base['seconds']:.2f} s = {base_us:.2f} us "
        "per set per step (extrapolated to the batch)"
    )
    for threads, (dt, steps) in results.items():
        us = dt / steps * 1e6
        print(f"ratio baseline / compiled ({threads} thread(s)): {base_us / us:,.0f}x")
    best = min(dt / steps for dt, steps in results.values()) * 1e6
    print(f"target <= 1 us per set per step: {'met' if best <= 1.0 else 'NOT met'} ({best:.3f} us)")


if __name__ == "__main__":
    main()
