"""The per-request time budget, enforced as a cell budget: ``time_budget_s`` times the rate at which a search
settles cells, measured once per process.

Why cells and not a clock: the search is a compiled loop (``hexcot.planner._search``) that cannot be interrupted
from outside, but it stops by itself after ``max_settled`` cells and frees its thread. Its cost is close to linear
in the cells it settles, so a cell budget derived from a measured rate bounds its time; the request then ends with
422 ``over_limit`` and the worker is free again.

Why the rate does not depend on start-up noise (:func:`robust_rate`): noise on a shared machine (other processes,
the sibling workers that start at the same moment and calibrate too) only ever slows a run down, and mostly by
taking the CPU away from it. So each of :data:`CALIBRATION_RUNS` searches of a 256^2 grid at connectivity 32 (the
slowest) is timed by the thread's own CPU clock, which does not advance while the thread waits for a core, and the
fastest run is the estimate; it is halved (:data:`SAFETY`) for larger grids and cache contention, so the budget
errs on the side of refusing early. (Before: the best of three runs timed by the wall clock, which over 10 starts
of two workers at once on this machine ranged over 4x; numbers in docs/hardening.md, "Limits".) What the rate
means, then: the budget bounds a request's search CPU time; on a machine busy with other work its wall time is
longer, by the share of a core the search gets.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from hexcot.planner import SearchLimitError, Terrain, prepare

from .errors import ApiError, from_planner

CALIBRATION_SIDE = 256
"""Rows (and columns) of the calibration grid."""
CALIBRATION_CONNECTIVITY = 32
CALIBRATION_RUNS = 7
"""Searches of the calibration grid timed (each ~15-40 ms here); the fastest counts."""
SAFETY = 0.5
"""The measured rate is multiplied by this: larger grids settle slower (cache misses, a deeper heap)."""

_rate: float | None = None
_lock = threading.Lock()


def robust_rate(
    run: Callable[[], int], *, runs: int = CALIBRATION_RUNS, clock: Callable[[], float] = time.thread_time
) -> float:
    """The cells per second of the fastest of ``runs`` calls of ``run`` (each returns the cells it settled) [1/s],
    timed by ``clock`` (default the thread's CPU time: waiting for a core does not count).

    Noise only slows a run, so the fastest is the closest to the machine's speed; the first run, which may load
    compiled code, is timed like the others and loses to them.

    >>> ticks = iter([0.0, 2.0, 2.0, 3.0, 3.0, 5.5])  # three runs of 100 cells: 2 s, 1 s, 2.5 s
    >>> robust_rate(lambda: 100, runs=3, clock=lambda: next(ticks))
    100.0
    """
    if runs < 1:
        raise ValueError(f"'runs' must be >= 1: {runs!r}")
    best = 0.0
    for _ in range(runs):
        t0 = clock()
        settled = max(run(), 1)
        best = max(best, settled / max(clock() - t0, 1e-6))
    return best


def measured_settle_rate(table=None) -> float:
    """Cells per second a search settles on this machine [1/s], conservatively (see the module docstring).

    Measured once per process and then remembered: preparing a 256 x 256 grid and searching it fully
    :data:`CALIBRATION_RUNS` times (:func:`robust_rate`), times :data:`SAFETY`; ~0.5 s here, most of it loading
    the compiled search (which the first query would pay anyway).
    """
    global _rate
    with _lock:
        if _rate is None:
            rng = np.random.default_rng(0)
            side = CALIBRATION_SIDE
            heights = np.cumsum(rng.normal(0.0, 2e-4, (side, side)), axis=0)  # gentle, everywhere passable
            graph = prepare(Terrain(heights, 0.05), connectivity=CALIBRATION_CONNECTIVITY, table=table)
            _rate = SAFETY * robust_rate(lambda: graph.search(0, stop_at_target=False).settled)
        return _rate


def cell_budget(max_settled: int, time_budget_s: float, settle_rate: float, searches: int) -> tuple[int, bool]:
    """Cells each of a request's ``searches`` may settle, and whether the time budget (rather than
    ``max_settled``) set that number."""
    by_time = max(int(time_budget_s * settle_rate / max(searches, 1)), 1)
    return (by_time, True) if by_time < max_settled else (max_settled, False)


class RequestBudget:
    """The cells each search of one request may settle: ``max_settled``, or less when the time budget
    (``time_budget_s`` at the measured settle rate, shared by the request's searches) is tighter."""

    def __init__(self, settings, settle_rate: float, searches: int):
        self.settings = settings
        self.rate = settle_rate
        self.cells, self.by_time = cell_budget(settings.max_settled, settings.time_budget_s, settle_rate, searches)
        self.searches = searches

    def error(self, exc: SearchLimitError) -> ApiError:
        """The ApiError for a search stopped by this budget: over the time budget, or over ``max_settled``."""
        if not self.by_time:
            return from_planner(exc)
        return ApiError(
            422,
            "over_limit",
            f"the query is over the per-request time budget 'time_budget_s' = "
            f"{self.settings.time_budget_s:g} s: at {self.rate:.3g} cells/s that is {self.cells} cells "
            f"for each of its {self.searches} search(es), and the search needed more; ask for a "
            "shorter route, a smaller battery or a smaller terrain",
        )
