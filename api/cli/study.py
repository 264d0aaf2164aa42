"""``hexcot study SPEC``: a design study over robot variants (planner.study), on the local pool or a Dask cluster."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from .args import RAW, Parser, para
from .errors import EXIT_OK
from .format import print_json
from .progress import ProgressBar


def _value(value: float | None, unit: str) -> str:
    if value is None or not math.isfinite(value):
        return "none"
    return f"{value:.4g} {unit}" if unit and unit != "1" else f"{value:.4g}"


SHOW_VARIANTS = 24
"""Up to this many variants, the summary lists each one's results (beyond, only the best per evaluation)."""


def _print_variants(ds, parameters) -> None:
    """One line per variant: its parameters, then each route's and range's numbers (units in the header)."""
    import numpy as np

    names = [str(n) for n in ds.data_vars if str(n).startswith(("route_", "range_"))]
    heads = [*parameters, *names]
    units = [ds[p].attrs.get("units", "") for p in parameters] + [ds[n].attrs.get("units", "") for n in names]
    widths = [max(len(h), 10) for h in heads]
    print("  " + "  ".join(f"{h:>{w}}" for h, w in zip(heads, widths, strict=True)))
    print("  " + "  ".join(f"{'[' + u + ']' if u else '':>{w}}" for u, w in zip(units, widths, strict=True)))
    dims = [d for d in ds[names[0]].dims] if names else [d for d in ds.dims if d != "surface"]
    shape = [ds.sizes[d] for d in dims]
    for idx in np.ndindex(*shape):
        at = dict(zip(dims, idx, strict=True))
        point = ds.isel(at)
        cells = [f"{float(point[p]):.4g}" for p in parameters]
        cells += [f"{float(point[n]):.4g}" if np.isfinite(float(point[n])) else "none" for n in names]
        print("  " + "  ".join(f"{c:>{w}}" for c, w in zip(cells, widths, strict=True)))


def cmd_study(args: argparse.Namespace) -> int:
    """``hexcot study SPEC``: run a parameter study and write its results."""
    from hexcot.costmodel.catalog import default_cache_dir
    from hexcot.planner.study import (
        best_variants,
        load_spec,
        missing_tables,
        plot_study,
        run_study,
        study_executor,
        to_dataset,
        write_dataset,
    )

    spec = load_spec(args.spec)  # refused here, before any work, naming the field
    out = Path(args.out) if args.out else Path(args.spec).with_suffix(".nc")
    if out.suffix.lower() not in (".nc", ".zarr"):
        from hexcot.planner.study import StudyError

        raise StudyError(f"--out must end in .nc (NetCDF) or .zarr: {str(out)!r}")
    cache = Path(args.cache_dir) if args.cache_dir else default_cache_dir()
    missing = missing_tables(spec, cache)
    n = len(spec.changes)
    t0 = time.perf_counter()
    with study_executor(scheduler=args.scheduler, cluster=args.cluster, missing=missing, workers=args.workers) as (
        executor,
        where,
    ):
        if not args.quiet:
            print(
                f"hexcot: study {spec.name}: {n} variants, {missing} table(s) to build on {where}; cache {cache}",
                file=sys.stderr,
            )
        bar = ProgressBar(quiet=args.quiet, label="variants")
        try:
            result = run_study(spec, cache, executor=executor, builders=args.builders, progress=bar)
        finally:
            bar.close()
    seconds = time.perf_counter() - t0
    ds = to_dataset(result)
    written = {"results": str(write_dataset(ds, out))}
    if args.plots:
        for p in plot_study(ds, args.plots):
            written[p.stem] = str(p)
    best = best_variants(ds)
    if not args.quiet:
        print(
            f"hexcot: {result.built} table(s) built, {n - result.built} from the cache, in {seconds:.1f} s",
            file=sys.stderr,
        )
    if args.json:
        print_json(
            {
                "study": spec.name,
                "variants": n,
                "parameters": list(spec.parameters),
                "mode": spec.mode,
                "best": best,
                "written": written,
            }
        )
        return EXIT_OK
    what = {"grid": "a grid", "list": "a list", "lhs": "a Latin hypercube"}[spec.mode]
    print(f"hexcot study {spec.name}: {n} variants of {spec.robot} ({what} over {', '.join(spec.parameters)})")
    if n <= SHOW_VARIANTS:
        _print_variants(ds, spec.parameters)
    width = max((len(k) for k in best), default=10)
    for label, b in best.items():
        params = ", ".join(f"{p}={v:.4g}" for p, v in (b["parameters"] or {}).items())
        print(f"  best {label:<{width}}  {_value(b['value'], b['units']):>12}  {params}")
    for path in written.values():
        print(f"wrote {path}")
    return EXIT_OK


def add_study_command(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register ``study``."""
    p = sub.add_parser(
        "study",
        help="a design study: robot variants, their tables, routes and ranges",
        formatter_class=RAW,
        description=para(
            "Run a design study from SPEC (.toml or .json): a grid, list or seeded Latin hypercube of robot "
            "variants (RobotParams fields), each variant's COT table built on the spec's table grid and "
            "kept in the cache folder by its content key (a rerun builds only what is missing), then the "
            "spec's routes (energy_j, duration_s), ranges (one-way and out-and-back area_m2) and table "
            "summaries (flat COT, critical and optimal climbing slopes). Writes an xarray Dataset "
            "(NetCDF .nc or Zarr .zarr) and, with --plots, PNG plots. A bad spec is refused before any "
            "work, naming the field. Small studies run on a local thread pool; large ones (8 tables or "
            "more to build) on a local Dask cluster; --scheduler uses a running one (pip install "
            "'hexcot[dask]' on the driver and the workers)."
        ),
    )
    p.add_argument("spec", metavar="SPEC", help="the study spec, .toml or .json")
    p.add_argument("--out", metavar="F.nc", help="results file, .nc (NetCDF 3) or .zarr; default SPEC with .nc")
    p.add_argument("--plots", metavar="DIR", help="write PNG plots here (range against each parameter, maps, best)")
    p.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="build the tables on this running Dask scheduler's workers"
    )
    p.add_argument(
        "--cluster",
        choices=("auto", "local", "pool"),
        default="auto",
        help="without --scheduler: 'local' a local Dask cluster of processes, 'pool' the local thread pool, "
        "'auto' (default) the cluster for 8 or more tables to build, else the pool",
    )
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of a local Dask cluster (default: cores)")
    p.add_argument(
        "--builders", type=int, default=2, metavar="N", help="tables built concurrently by the driver (default 2)"
    )
    p.add_argument("--cache-dir", metavar="DIR", help="table cache (default $HEXCOT_CACHE_DIR or ~/.cache/hexcot)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="nothing on stderr (no progress bar)")
    p.set_defaults(func=cmd_study)
