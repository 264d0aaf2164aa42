"""Price a planned route's own path by direct simulation of every segment (issue 26; docs/model.md, "Routes priced
against simulation").

The route from (0.25, 3) to (3, 3) m on the switchback hill is planned for a robot and a surface with each table
reading; every segment's plane (incline, course) is then simulated with the table's robot and numerical options,
and the path's energy summed as the planner prices it, max(COT m g d, m g rise) per segment. Each reading runs in
its own process (a graph is cached per query), so this script starts one per reading.

    python benchmarks/route_vs_sim.py [--robot heavy-60g] [--mu 0.5] [--ks 100] [--readings power,linear,normalised]
"""

from __future__ import annotations

import argparse
import subprocess
import sys

WORKER = r"""
import math, sys
import numpy as np
from hexcot.costmodel.compliant import SimOptions, simulate
from hexcot.costmodel.params import G, Surface
from hexcot.planner import Query, plan_route
from hexcot.planner.query import _named_robot

name, mu, ks, reading = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
params, table, _ = _named_robot(name, need_table=True)
options = SimOptions(**table.metadata["options"])
surface = Surface(mu, ks)
query = Query.of(robot=table.with_interpolation(reading), surface=surface)
route = plan_route("switchback_hill", (0.25, 3.0), (3.0, 3.0), query=query)
p = route.to_dict(profile=True)["profile"]
d, rise = np.diff(p["distance_m"]), np.diff(p["z_m"])
sim = {}
energy = 0.0
for k in range(d.size):
    key = (p["segment_incline_rad"][k], p["segment_course_rad"][k])
    if key not in sim:
        s = simulate(params, surface, incline=key[0], course=key[1], options=options)
        sim[key] = s.cot_no_regen if s.feasible else math.inf
    energy += max(sim[key] * params.mass * G * d[k], params.mass * G * rise[k])
print(f"{name} on mu {mu:g}, k_s {ks:g} N/m, {reading:10s}: priced {route.energy_j:.4f} J, its path simulated "
      f"{energy:.4f} J ({(route.energy_j / energy - 1) * 100:+.1f} %), {d.size} segments")
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="heavy-60g")
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--ks", type=float, default=100.0)
    ap.add_argument("--readings", default="power,linear,normalised")
    args = ap.parse_args()
    for reading in args.readings.split(","):
        argv = [sys.executable, "-c", WORKER, args.robot, str(args.mu), str(args.ks), reading]
        if subprocess.run(argv, check=False).returncode != 0:
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
