"""``hexcot reproduce``: the paper's Figs. 3-9 and a table of its quantitative claims, recomputed.

:func:`reproduce` runs the rigid-leg ODE (:mod:`hexcot.costmodel.rigid`) and the compliant-leg model
(:mod:`hexcot.costmodel.compliant`) with the paper's parameters (Sec. II.D) [1]_, draws one PNG per figure of the
paper into ``OUT/figures/``, and writes ``OUT/reproduction.md`` (the claims table, every number computed in the same
run) and ``OUT/reproduction.json`` (the same, machine-readable). Nothing is tuned to the paper: all runs use the
package defaults (the compliant model with its heading held by an ideal steering torque,
``SimOptions(heading_hold=True)``; docs/model.md item 13); where hexcot differs from the paper the report says by
how much and why. The paper's free yaw (eq. 8, ``heading_hold=False``) appears only in the heading study that
explains that default: the growth of a free heading on slopes, and free vs held heading side by side (critical
slope, monotonicity of feasibility, COT, speed near the critical slope).

One section goes beyond the paper: slopes as surfaces (Figs. 10-12), hexcot's default robot (``RobotParams()``,
with its load transfer) walking on a plane at any course: COT, speed and crab against the course, and where it
stalls, slides or tips (docs/model.md items 15-19). The paper's figures and claims keep the paper's planar robot.
Section 7 studies claim 7's level-ground gap (compliant legs far cheaper than rigid ones where the paper says
"slightly"): one value at a time around the paper robot, the values the paper does not give and its stiffnesses.

The package is split at its seams:

* :mod:`~hexcot.costmodel.reproduce.studies`: the computations (sweep resolution, memoised runs, every study);
* :mod:`~hexcot.costmodel.reproduce.figures`: Figs. 3-12, drawn on bare matplotlib Figures (no pyplot);
* :mod:`~hexcot.costmodel.reproduce.level_gap`: claim 7's level-ground gap against the unstated values (section 7);
* :mod:`~hexcot.costmodel.reproduce.claims`: the paper's claims as data, and their evaluation;
* :mod:`~hexcot.costmodel.reproduce.report`: the Markdown report (prose in ``report.md.tmpl``) and the JSON.

References
----------
.. [1] Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International
   Conference on Robotics and Automation (ICRA), Karlsruhe, 2013, pp. 2548-2553.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..util import atomic_write_text, jsonable
from .claims import evaluate_claims
from .figures import FIGURES, draw_figures
from .report import json_payload, render_markdown
from .studies import Config, Progress, run_studies, slope_table

__all__ = ["FIGURES", "reproduce"]


def reproduce(out_dir: str | os.PathLike[str], quick: bool = False, *, progress: Progress | None = None) -> Path:
    """Recompute the paper's Figs. 3-9 and claims, and hexcot's slopes as surfaces (Figs. 10-12); write figures,
    reproduction.md and reproduction.json.

    Parameters
    ----------
    out_dir : Output directory (created); figures go to ``out_dir/figures/``.
    quick : Coarser sweeps (for tests, about 13 s); the full run takes about 25 s.
    progress : Called with one short line of text per stage (each study, each figure), e.g. ``progress=print``;
        None (the default) keeps the library quiet.

    Returns
    -------
    Path of ``out_dir/reproduction.md``.
    """
    t0 = time.perf_counter()
    cfg = Config.make(bool(quick))
    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)

    studies = run_studies(cfg, progress=progress)
    draw_figures(studies, figdir, progress=progress)
    claims = evaluate_claims(studies.values)
    n_runs = studies.n_runs  # the sweeps' runs; the report's COT/COC table may add a few beyond a critical slope
    runtime = time.perf_counter() - t0
    md = render_markdown(studies.values, claims, slope_table(studies), cfg, n_runs=n_runs, runtime_s=runtime)
    report = out / "reproduction.md"
    atomic_write_text(report, md)

    payload = json_payload(studies.values, claims, cfg, runtime)
    atomic_write_text(out / "reproduction.json", json.dumps(jsonable(payload), indent=1) + "\n")
    return report
