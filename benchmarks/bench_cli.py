"""Benchmark the CLI as a user runs it: each command a new process, wall time from spawn to exit.

Commands (the issue's, on the bundled Jacksboro DEM, 395 x 375 cells of 82.6 m, EPSG:32616 (UTM zone 16N)):
  * ``hexcot cot --slope 0.2``
  * ``hexcot plan data/terrains/jacksboro.tif --start 740000,4050000 --goal 755000,4060000``
  * ``hexcot range data/terrains/jacksboro.tif --start 745000,4055000 --battery-wh 0.05``
Baselines measured in the same run: ``python -c pass`` (the interpreter alone) and ``python -c "import numpy"``;
and, where GRASS GIS is installed (``grass`` on PATH), a whole r.walk process on the same DEM, raster I/O
included; without GRASS that line says it was skipped.

Each command runs ``--repeat`` times after ``--warmup`` runs (the first run of a fresh checkout compiles the
kernels ahead of time into the cache folder, ``~/.cache/hexcot/aot`` or ``$HEXCOT_CACHE_DIR``, which the CLI says
on stderr); min and median are printed, with the ratio of the median to ``python -c pass``. ``plan`` and
``range`` run twice: with the ahead-of-time kernels (the CLI's default) and with ``HEXCOT_AOT=0``, numba's JIT
loading its warm on-disk cache (the other way the issue asks to measure). ``--profile`` adds ``python -X
importtime`` of each command: the modules that take the most import time, cumulative, which is where a one-shot
command's start-up goes.

    python benchmarks/bench_cli.py [--repeat 7] [--warmup 2] [--profile]

Targets (issue 14): ``hexcot cot`` <= 0.3 s and ``hexcot plan`` on Jacksboro <= 0.5 s wall with warm caches.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEM = ROOT / "data" / "terrains" / "jacksboro.tif"
PY = sys.executable
HEXCOT = [PY, "-m", "hexcot.api.cli"]
EXE = Path(PY).parent / "hexcot"
if EXE.exists():  # the console script, as a user runs it
    HEXCOT = [str(EXE)]

COMMANDS = {
    "cot": [*HEXCOT, "cot", "--slope", "0.2"],
    "plan": [*HEXCOT, "plan", str(DEM), "--start", "740000,4050000", "--goal", "755000,4060000"],
    "range": [*HEXCOT, "range", str(DEM), "--start", "745000,4055000", "--battery-wh", "0.05"],
}
TARGETS = {"cot": 0.3, "plan": 0.5}
JIT = ("plan", "range")  # also timed with HEXCOT_AOT=0
BASELINES = {
    "python -c pass": [PY, "-c", "pass"],
    "python -c 'import numpy'": [PY, "-c", "import numpy"],
}


def wall(cmd: list[str], env: dict[str, str]) -> float:
    """Wall seconds of one run of ``cmd`` (output discarded); RuntimeError when it fails."""
    t = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=ROOT)
    dt = time.perf_counter() - t
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {proc.returncode}: {proc.stderr.decode()[-500:]}")
    return dt


def measure(cmd: list[str], env: dict[str, str], repeat: int, warmup: int) -> list[float]:
    for _ in range(warmup):
        wall(cmd, env)
    return [wall(cmd, env) for _ in range(repeat)]


def import_profile(cmd: list[str], env: dict[str, str], top: int = 12) -> list[tuple[float, str]]:
    """The ``top`` modules by cumulative import time [s] in one run of ``cmd`` (python -X importtime)."""
    if cmd[0] != PY:  # the console script: run its module under the interpreter instead
        cmd = [PY, "-m", "hexcot.api.cli", *cmd[1:]]
    proc = subprocess.run(
        [PY, "-X", "importtime", *cmd[1:]], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=ROOT
    )
    rows = []
    for line in proc.stderr.decode().splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
        if m:
            rows.append((int(m.group(2)) / 1e6, len(m.group(3)), m.group(4)))
    # top-level-ish entries (nesting depth <= 3 spaces) give where the time goes without double counting too much
    rows = [(t, name) for t, depth, name in rows if depth <= 3]
    return sorted(rows, reverse=True)[:top]


def grass_rwalk(repeat: int) -> list[float] | None:
    """Wall seconds of a whole GRASS r.walk run on the DEM (a temporary location), or None without GRASS."""
    grass = shutil.which("grass")
    if grass is None:
        return None
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        loc = Path(tmp) / "loc"
        subprocess.run([grass, "-c", str(DEM), "-e", str(loc)], check=True, capture_output=True)
        script = (
            f"r.in.gdal input={DEM} output=dem --quiet --overwrite && g.region raster=dem && "
            "r.walk elevation=dem friction=dem output=cost start_coordinates=740000,4050000 --quiet --overwrite"
        )
        for _ in range(repeat):
            t = time.perf_counter()
            subprocess.run(
                [grass, str(loc / "PERMANENT"), "--exec", "sh", "-c", script], check=True, capture_output=True
            )
            times.append(time.perf_counter() - t)
    return times


def line(name: str, times: list[float], base: float | None) -> str:
    med = statistics.median(times)
    ratio = f"  {med / base:5.1f}x python" if base else ""
    return f"  {name:28s} min {min(times):6.3f} s  median {med:6.3f} s{ratio}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--profile", action="store_true", help="add python -X importtime of each command")
    ap.add_argument("--commands", default=",".join(COMMANDS), help="comma-separated subset of " + ",".join(COMMANDS))
    args = ap.parse_args()
    env = dict(os.environ)
    load = os.getloadavg()[0]
    print(f"fresh processes, {args.repeat} runs each after {args.warmup} warm-up; load average {load:.2f}")
    print("baselines:")
    base = None
    for name, cmd in BASELINES.items():
        times = measure(cmd, env, args.repeat, 1)
        base = base or statistics.median(times)
        print(line(name, times, base))
    grass = grass_rwalk(max(1, args.repeat // 2))
    if grass is None:
        print("  GRASS r.walk                 skipped: GRASS GIS is not installed (no `grass` on PATH)")
    else:
        print(line("GRASS r.walk (whole run)", grass, base))
    print("hexcot:")
    met = {}
    for name in args.commands.split(","):
        times = measure(COMMANDS[name], env, args.repeat, args.warmup)
        print(line(f"hexcot {name}", times, base))
        if name in TARGETS:
            met[name] = statistics.median(times) <= TARGETS[name]
    for name in args.commands.split(","):
        if name in JIT:
            times = measure(COMMANDS[name], {**env, "HEXCOT_AOT": "0"}, args.repeat, args.warmup)
            print(line(f"hexcot {name}, JIT cache", times, base))
    for name, ok in met.items():
        print(f"  target hexcot {name} <= {TARGETS[name]} s (median): {'met' if ok else 'NOT met'}")
    if args.profile:
        for name in args.commands.split(","):
            print(f"import time of hexcot {name} (cumulative, top modules):")
            for t, mod in import_profile(COMMANDS[name], env):
                print(f"  {t:6.3f} s  {mod}")
    sys.exit(0 if all(met.values()) else 1)


if __name__ == "__main__":
    main()
