"""Compiled interpolation for the COT table: trilinear in (slope, mu, log k_s), impassable-aware. Private."""

from __future__ import annotations

import math

from numba import njit, prange


@njit(cache=True)
def _locate(axis, v):
    """Index i and weight t with axis[i] <= v <= axis[i+1], v = (1-t) axis[i] + t axis[i+1]; i = -1 outside."""
    n = axis.shape[0]
    if not (v >= axis[0] and v <= axis[n - 1]):
        return -1, 0.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if axis[mid] <= v:
            lo = mid
        else:
            hi = mid
    t = (v - axis[lo]) / (axis[hi] - axis[lo])
    return lo, t


@njit(cache=True, parallel=True)
def interp3(slope_axis, mu_axis, logk_axis, values, feasible, slopes, mus, logks, fill, out):
    """Trilinear interpolation of ``values`` (slope x mu x k_s) at each query point, written to ``out``.

    A query is given ``fill`` when its slope lies outside the axis, or when any grid corner that carries a
    nonzero weight is infeasible or non-finite: impassable is never interpolated into a number. Queries must
    already lie within the mu and log k_s axes (the caller checks and raises).
    """
    for q in prange(slopes.shape[0]):
        i, ti = _locate(slope_axis, slopes[q])
        j, tj = _locate(mu_axis, mus[q])
        k, tk = _locate(logk_axis, logks[q])
        if i < 0 or j < 0 or k < 0:
            out[q] = fill
            continue
        acc = 0.0
        ok = True
        for di in range(2):
            wi = ti if di == 1 else 1.0 - ti
            if wi == 0.0:
                continue
            for dj in range(2):
                wj = tj if dj == 1 else 1.0 - tj
                if wj == 0.0:
                    continue
                for dk in range(2):
                    wk = tk if dk == 1 else 1.0 - tk
                    if wk == 0.0:
                        continue
                    v = values[i + di, j + dj, k + dk]
                    if not feasible[i + di, j + dj, k + dk] or not math.isfinite(v):
                        ok = False
                    else:
                        acc += wi * wj * wk * v
        out[q] = acc if ok else fill


@njit(cache=True)
def interp2(mu_axis, logk_axis, values, mus, logks, out):
    """Bilinear interpolation of ``values`` (mu x k_s) at each query; queries must lie within the axes."""
    for q in range(mus.shape[0]):
        j, tj = _locate(mu_axis, mus[q])
        k, tk = _locate(logk_axis, logks[q])
        a = values[j, k] * (1.0 - tk) + values[j, k + 1] * tk
        b = values[j + 1, k] * (1.0 - tk) + values[j + 1, k + 1] * tk
        out[q] = a * (1.0 - tj) + b * tj
    return out
