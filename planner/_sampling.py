"""Compiled helpers for sampling the table's cost curves (:mod:`planner.costs`) and checking them
(:mod:`planner.graph`). Private.

Each kernel does, element by element, the IEEE operations of the numpy code it replaces, in the same order, so
the curves and the checks come out bit for bit the same (tests/planner/test_costs.py), without numpy's
temporaries: with a surface layer of many classes every temporary of the curves' shape is ~100 MB.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True, nogil=True)
def table_curves(cot, speed, d, rise, steep, lim, mass, g):  # pragma: no cover - compiled
    """Turn the table's COT and speed at every (surface s, plane p) into the energy [J] and time [s] of a 1 m run,
    in place: ``cot`` becomes the energy, ``speed`` the time, as :class:`planner.costs.TableEdgeCost` computes
    them (energy = max(COT m g d, m g rise), inf where the COT is not finite; time = d / speed, inf where
    speed <= 0) and :func:`planner.costs.sample_curves` keeps them (inf for both where either is; inf where
    ``steep[p] > lim[s]``, the planes it does not evaluate). Returns the number of NaN and of negative costs,
    which that function refuses."""
    S, P = cot.shape
    n_nan = 0
    n_neg = 0
    mg = mass * g
    for s in prange(S):
        top = lim[s]
        for p in range(P):
            if not (steep[p] <= top):
                cot[s, p] = np.inf
                speed[s, p] = np.inf
                continue
            c = cot[s, p]
            v = speed[s, p]
            if np.isfinite(c):
                e = c * mass * g * d[p]
                floor = mg * rise[p]
                if floor > e:
                    e = floor
            else:
                e = np.inf
            t = d[p] / v if v > 0 else np.inf
            if e != e or t != t:
                n_nan += 1
            elif e < 0 or t < 0:
                n_neg += 1
            if not (np.isfinite(e) and np.isfinite(t)):
                e = np.inf
                t = np.inf
            cot[s, p] = e
            speed[s, p] = t
    return n_nan, n_neg


@njit(cache=True, nogil=True)
def reweighted_min(weights, grades, potential):  # pragma: no cover - compiled
    """(worst, c, i, j, nonnegative) of search weights (C, n, m) per horizontal metre at along-path ``grades``:
    worst = the least finite ``weights - potential * grade`` (0.0 when none is finite) at its first (c, i, j) in
    C order (as numpy's argmin), and whether every finite weight is >= 0: what planner.graph's check reads."""
    C, n, m = weights.shape
    worst = np.inf
    wc = 0
    wi = 0
    wj = 0
    nonnegative = True
    for c in range(C):
        for i in range(n):
            pg = potential * grades[i]
            for j in range(m):
                w = weights[c, i, j]
                if np.isfinite(w) and w < 0:
                    nonnegative = False
                r = w - pg
                if np.isfinite(r) and r < worst:
                    worst = r
                    wc = c
                    wi = i
                    wj = j
    if worst == np.inf:
        worst = 0.0
    return worst, wc, wi, wj, nonnegative
