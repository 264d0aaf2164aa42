"""Run every benchmark (``make bench``) and print each target, met or not, at the end.

Each benchmark prints its own figures and baselines; this runner streams them and collects the lines that state a
target (they contain "target" and "met"). ``benchmarks/load.py`` needs wrk (``apt-get install -y wrk``) and is
skipped with a message without it. Runs take several minutes on 2 cores (the table build alone up to 2 minutes).

    python benchmarks/run_all.py [--only sim,table,planner,layers,custom,uncertainty,cli,mission,study,calibrate,load]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHMARKS = {
    "sim": ["bench_sim.py"],
    "table": ["bench_table.py"],
    "planner": ["bench_planner.py"],
    "layers": ["bench_layers.py"],
    "custom": ["bench_custom_cost.py"],
    "uncertainty": ["bench_uncertainty.py"],
    "cli": ["bench_cli.py"],
    "mission": ["bench_mission.py"],
    "study": ["bench_study.py"],
    "calibrate": ["bench_calibrate.py"],
    "load": ["load.py", "--duration", "30", "--workers", "2", "--scenarios", "route,mixed"],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default=",".join(BENCHMARKS), help="comma-separated subset of " + ",".join(BENCHMARKS))
    args = ap.parse_args()
    summary: list[str] = []
    for name in args.only.split(","):
        if name not in BENCHMARKS:
            sys.exit(f"--only: unknown benchmark {name!r}; choose from {', '.join(BENCHMARKS)}")
        if name == "load" and shutil.which("wrk") is None:
            summary.append("load: skipped (wrk is not installed: apt-get install -y wrk)")
            continue
        script, *rest = BENCHMARKS[name]
        print(f"=== {name}: {script} {' '.join(rest)}", flush=True)
        proc = subprocess.Popen(
            [sys.executable, str(HERE / script), *rest], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        assert proc.stdout is not None
        for line in proc.stdout:
            print(line, end="", flush=True)
            low = line.lower()
            if "target" in low and "met" in low:
                summary.append(f"{name}: {line.strip()}")
        if proc.wait() not in (0, 1):  # 1: a benchmark that ran but missed a target
            summary.append(f"{name}: FAILED to run (exit {proc.returncode})")
    print("\n=== targets")
    for line in summary:
        print(" ", line)


if __name__ == "__main__":
    main()
