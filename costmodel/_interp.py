"""Compiled interpolation for the COT table: linear in (incline, course, mu, log k_s), impassable-aware. Private.

See :mod:`hexcot.costmodel.table` for the rule: each corner column (course, mu, k_s) is read up to its own
critical incline, its last interval ending at the bisected limit; corners past their limit drop out.
"""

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


@njit(cache=True)
def _column(inc_axis, values, crit, crit_values, j, k, m, a):
    """The value of column (j, k, m) at incline ``a``: linear between grid inclines, the last interval ending at
    the column's critical incline with the value simulated there; NaN past the critical incline (the column does
    not reach ``a``). An infinite value (e.g. a COC where no height is gained) comes back as it is."""
    c = crit[j, k, m]
    if not (a <= c):
        return math.nan
    i, t = _locate(inc_axis, a)
    if i < 0:
        return math.nan
    x0 = inc_axis[i]
    v0 = values[i, j, k, m]
    if inc_axis[i + 1] <= c:
        x1 = inc_axis[i + 1]
        v1 = values[i + 1, j, k, m]
    else:
        x1 = c
        v1 = crit_values[j, k, m]
    if x1 <= x0 or a == x0:
        return v0
    if a == x1:
        return v1
    return v0 + (a - x0) / (x1 - x0) * (v1 - v0)


@njit(cache=True, parallel=True)
def interp4(inc_axis, course_axis, mu_axis, logk_axis, values, crit, crit_values, incs, courses, mus, logks, fill,
            out):  # fmt: skip
    """Interpolate ``values`` (incline x course x mu x k_s) at each query, written to ``out``.

    ``fill`` where the incline lies outside the axis or above the critical incline interpolated at the query's
    (course, mu, log k_s), where no corner column with a nonzero weight reaches the query's incline, or where
    one that does holds an infinite value there (never interpolated into a number); otherwise the weighted mean
    of the corner columns that reach it. Courses must be folded onto the axis and mu, log k_s lie within theirs
    (the caller checks and raises).
    """
    for q in prange(incs.shape[0]):
        a = incs[q]
        j, tj = _locate(course_axis, courses[q])
        k, tk = _locate(mu_axis, mus[q])
        m, tm = _locate(logk_axis, logks[q])
        if j < 0 or k < 0 or m < 0 or not (a >= inc_axis[0]):
            out[q] = fill
            continue
        crit_q = 0.0
        acc = 0.0
        wsum = 0.0
        infinite = False
        for dj in range(2):
            wj = tj if dj == 1 else 1.0 - tj
            for dk in range(2):
                wk = tk if dk == 1 else 1.0 - tk
                for dm in range(2):
                    wm = tm if dm == 1 else 1.0 - tm
                    w = wj * wk * wm
                    if w == 0.0:
                        continue
                    crit_q += w * crit[j + dj, k + dk, m + dm]
                    v = _column(inc_axis, values, crit, crit_values, j + dj, k + dk, m + dm, a)
                    if math.isinf(v):
                        infinite = True
                    elif not math.isnan(v):
                        acc += w * v
                        wsum += w
        out[q] = acc / wsum if (wsum > 0.0 and a <= crit_q and not infinite) else fill


@njit(cache=True)
def interp3(x_axis, y_axis, z_axis, values, xs, ys, zs, out):
    """Trilinear interpolation of ``values`` (x x y x z) at each query; queries must lie within the axes."""
    for q in range(xs.shape[0]):
        i, ti = _locate(x_axis, xs[q])
        j, tj = _locate(y_axis, ys[q])
        k, tk = _locate(z_axis, zs[q])
        acc = 0.0
        for di in range(2):
            wi = ti if di == 1 else 1.0 - ti
            for dj in range(2):
                wj = tj if dj == 1 else 1.0 - tj
                for dk in range(2):
                    wk = tk if dk == 1 else 1.0 - tk
                    w = wi * wj * wk
                    if w != 0.0:
                        acc += w * values[i + di, j + dj, k + dk]
        out[q] = acc
    return out
