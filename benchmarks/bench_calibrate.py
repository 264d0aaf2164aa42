"""Benchmark calibration (issue 25): 10 logs of 10 minutes each at 10 Hz, fitted in under 5 s.

The logs are synthetic (:func:`hexcot.planner.calibrate.synthetic_log`): the paper's robot with 0.05 W of
electronics and a drivetrain efficiency of 0.4 walking seeded random polylines on the sample terrain
switchback_hill (121^2 cells of 0.05 m, 0.9 m high) with pauses, its power with 0.01 W of noise, written as CSV
(and, with ``--bag``, as ROS 2 bags). Generating and writing them is not timed. Timed, best of ``--repeat``:

* read: reading the 10 CSV files alone (:func:`read_log`): the same-run baseline, the part any fit pays;
* calibrate: reading them and the whole fit (:func:`calibrate`: the model along each logged track, the
  stretches, the bounded least squares, the held-out check: 10 refits);
* with ``--bag``: reading the same logs from ROS 2 bags (rosbags' deserialisation, per message).

    python benchmarks/bench_calibrate.py [--logs 10] [--minutes 10] [--rate-hz 10] [--repeat 3] [--bag]

Target (issue 25): calibrate <= 5 s on this machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.planner import CalibrationError, load_terrain
from hexcot.planner import calibrate as cal
from hexcot.planner.graph import default_table

TARGET_S = 5.0
TRUE = ElectricalModel(idle_power_w=0.05, efficiency=0.4)


def make_logs(terrain, table, n: int, duration_s: float, rate_hz: float, seed: int) -> list[cal.Log]:
    """``n`` seeded logs; a polyline the robot cannot walk (too steep) is drawn again."""
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = terrain.bounds
    out: list[cal.Log] = []
    while len(out) < n:
        wps = np.column_stack([rng.uniform(xmin + 0.3, xmax - 0.3, 6), rng.uniform(ymin + 0.3, ymax - 0.3, 6)])
        try:
            log = cal.synthetic_log(
                terrain, wps, table=table, electrical=TRUE, duration_s=duration_s, rate_hz=rate_hz, noise_w=0.01,
                seed=seed + len(out), name=f"log{len(out)}.csv",
            )  # fmt: skip
        except CalibrationError:
            continue
        out.append(log)
    return out


def best(f, repeat: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - t0)
    return min(times), result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", type=int, default=10)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate-hz", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bag", action="store_true", help="also time reading the logs from ROS 2 bags")
    args = ap.parse_args()
    terrain = load_terrain("switchback_hill")
    table = default_table()
    t0 = time.perf_counter()
    logs = make_logs(terrain, table, args.logs, 60.0 * args.minutes, args.rate_hz, args.seed)
    gen_s = time.perf_counter() - t0
    samples = sum(log.time_s.size for log in logs)
    with tempfile.TemporaryDirectory() as tmp:
        paths = [cal.write_csv(log, Path(tmp) / log.source) for log in logs]
        # warm-up: the table's compiled interpolation is loaded once per process
        cal.calibrate([(cal.read_log(paths[0]), terrain)], table=table)
        read_s, _ = best(lambda: [cal.read_log(p) for p in paths], args.repeat)

        def fit():
            return cal.calibrate([(cal.read_log(p), terrain) for p in paths], table=table)

        fit_s, c = best(fit, args.repeat)
        bag_s = None
        if args.bag:
            bags = [cal.write_bag(log, Path(tmp) / f"bag{i}") for i, log in enumerate(logs)]
            bag_s, _ = best(lambda: [cal.read_log(b) for b in bags], 1)
    assert isinstance(c, cal.Calibration)
    print(
        f"calibration benchmark: {args.logs} logs x {args.minutes:g} min at {args.rate_hz:g} Hz ({samples} samples, "
        f"{len(c.stretches)} stretches of {c.stretch_s:g} s) on switchback_hill; generated in {gen_s:.1f} s (untimed)"
    )
    print(f"  read CSV logs alone   {read_s:.3f} s   (baseline, best of {args.repeat})")
    print(
        f"  read + calibrate      {fit_s:.3f} s   ({fit_s / read_s:.2f}x the read alone; {fit_s / TARGET_S:.2f}x the "
        f"{TARGET_S:g} s target: {'met' if fit_s <= TARGET_S else 'MISSED'})"
    )
    if bag_s is not None:
        print(f"  read ROS 2 bags alone {bag_s:.3f} s   ({bag_s / read_s:.2f}x the CSV read)")
    p = {q.name: q for q in c.parameters}
    print(
        f"  fitted: idle_power_w {p['idle_power_w'].value:.5f} +/- {p['idle_power_w'].sd:.2g} (true 0.05), efficiency "
        f"{p['efficiency'].value:.4f} +/- {p['efficiency'].sd:.2g} (true 0.4), R^2 {c.r2:.4f}"
    )


if __name__ == "__main__":
    main()
