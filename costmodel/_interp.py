"""Interpolation for the COT table: linear in (incline, course, mu, log k_s), impassable-aware. Private.

See :mod:`hexcot.costmodel.table` for the rule: each corner column (course, mu, k_s) is read up to its own
critical incline, its last interval ending at the bisected limit; corners past their limit drop out. The
``*_normalised`` kernels (an opt-in reading, :attr:`hexcot.costmodel.table.CotTable.interpolation`) read each
corner column at the query's fraction of its interpolated critical incline instead (docs/model.md,
"Interpolation along the normalised incline").

The kernels are written once, as plain Python over scalars, and run two ways: as they are (:func:`kernels`
``(False)``), which needs no numba and suits a handful of queries (``hexcot cot``: importing numba and loading
its cache take ~0.4 s, the queries microseconds), or compiled with numba (``kernels(True)``, made on first use
and cached on disk like every kernel of hexcot) for the many queries of a cost sampling. Both do the same IEEE
operations in the same order, so they give the same bits (tests/costmodel/test_table.py checks it).
"""

from __future__ import annotations

import math
import types
from functools import lru_cache

import numpy as np

prange = range  # numba's prange where compiled (kernels(True) rebinds it)


def _locate(axis, v):
    """Index i and weight t with axis[i] <= v <= axis[i+1], v = (1-t) axis[i] + t axis[i+1]; i = -1 outside."""
    n = axis.shape[0]
    if not (v >= axis[0] and v <= axis[n - 1]):
        return -1, 0.0
    # The largest lo <= n - 2 with axis[lo] <= v: guessed as if the axis were evenly spaced (it is, or nearly, in
    # incline, course and log k_s), then walked to; the same lo, and so the same bits, as a bisection.
    lo = int((v - axis[0]) / (axis[n - 1] - axis[0]) * (n - 1)) if n > 2 else 0
    lo = min(max(lo, 0), n - 2)
    while lo > 0 and axis[lo] > v:
        lo -= 1
    while lo < n - 2 and axis[lo + 1] <= v:
        lo += 1
    hi = lo + 1
    t = (v - axis[lo]) / (axis[hi] - axis[lo])
    return lo, t


def _column(inc_axis, values, nodes, node_values, j, k, m, a):
    """The value of column (j, k, m) at incline ``a``: linear between grid inclines, the last interval (from the
    grid incline below the column's critical incline to it) piecewise linear through the column's last-interval
    nodes (``nodes[:, j, k, m]`` in increasing incline, the last one the critical incline, ``node_values`` the
    values simulated there: :func:`hexcot.costmodel.table.bisect_critical`; nodes at or below the grid incline
    are skipped); NaN past the critical incline (the column does not reach ``a``). An infinite value (e.g. a COC
    where no height is gained) comes back as it is."""
    last = nodes.shape[0] - 1
    c = nodes[last, j, k, m]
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
        v1 = node_values[last, j, k, m]
        for e in range(last + 1):
            xe = nodes[e, j, k, m]
            if xe > a:  # the first node above a ends its interval
                x1 = xe
                v1 = node_values[e, j, k, m]
                break
            if xe > x0:  # a node at or below a, above the grid incline, starts it
                x0 = xe
                v0 = node_values[e, j, k, m]
    if x1 <= x0 or a == x0:
        return v0
    if a == x1:
        return v1
    return v0 + (a - x0) / (x1 - x0) * (v1 - v0)


def interp4(inc_axis, course_axis, mu_axis, logk_axis, values, nodes, node_values, incs, courses, mus, logks, fill,
            out):  # fmt: skip
    """Interpolate ``values`` (incline x course x mu x k_s) at each query, written to ``out``, every corner column
        read at the query's own incline (the "linear" and the default "power" readings, which call it on rates and
    speeds; :func:`interp4_normalised` the other).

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
                    crit_q += w * nodes[nodes.shape[0] - 1, j + dj, k + dk, m + dm]
                    v = _column(inc_axis, values, nodes, node_values, j + dj, k + dk, m + dm, a)
                    if math.isinf(v):
                        infinite = True
                    elif not math.isnan(v):
                        acc += w * v
                        wsum += w
        out[q] = acc / wsum if (wsum > 0.0 and a <= crit_q and not infinite) else fill


def interp4_planes(inc_axis, course_axis, mu_axis, logk_axis, values, nodes, node_values, incs, courses, key, mus,
                   logks, bound, fill, out):  # fmt: skip
    """:func:`interp4` at every (surface, plane) pair, written to ``out[s, p]``: surface s is (``mus[s]``,
    ``logks[s]``), plane p (``incs[p]``, ``courses[p]``); ``fill``, not computed, where ``key[p] > bound[s]``
    (planes known to be impassable for that surface).

    The interpolation is separable: a corner column's value depends on the plane and on the column's (mu, k_s)
    node, not on the surface, so each plane reads the columns of the nodes the surfaces touch once, and each
    surface combines them with its own weights in :func:`interp4`'s order of operations: the same bits as
    :func:`interp4` on each pair (tests/costmodel/test_table.py checks it), for a fraction of the column reads
    when many surfaces share a few nodes (a continuous surface layer).
    """
    S = mus.shape[0]
    P = incs.shape[0]
    nk = mu_axis.shape[0]
    nm = logk_axis.shape[0]
    ks = np.empty(S, dtype=np.int64)
    tks = np.empty(S)
    ms = np.empty(S, dtype=np.int64)
    tms = np.empty(S)
    node = np.full(nk * nm, -1, dtype=np.int64)  # (mu node, k_s node) -> slot of its columns, -1 if unused
    node_k = np.empty(nk * nm, dtype=np.int64)
    node_m = np.empty(nk * nm, dtype=np.int64)
    U = 0
    for s in range(S):
        k, tk = _locate(mu_axis, mus[s])
        m, tm = _locate(logk_axis, logks[s])
        ks[s] = k
        tks[s] = tk
        ms[s] = m
        tms[s] = tm
        if k < 0 or m < 0:
            continue
        for dk in range(2):
            wk = tk if dk == 1 else 1.0 - tk
            for dm in range(2):
                wm = tm if dm == 1 else 1.0 - tm
                slot = (k + dk) * nm + m + dm
                if wk != 0.0 and wm != 0.0 and node[slot] < 0:  # else every weight on it is 0: never read
                    node[slot] = U
                    node_k[U] = k + dk
                    node_m[U] = m + dm
                    U += 1
    top = -math.inf
    for s in range(S):
        top = max(top, bound[s])
    B = 512  # planes per block: their columns are read once, then every surface combines them in turn
    for b in prange((P + B - 1) // B):
        lo = b * B
        hi = min(lo + B, P)
        js = np.empty(hi - lo, dtype=np.int64)
        tjs = np.empty(hi - lo)
        buf = np.empty((hi - lo, U + 1, 2))  # plane, node slot, course corner dj: the column's value
        for p in range(lo, hi):
            a = incs[p]
            j, tj = _locate(course_axis, courses[p])
            if not (key[p] <= top) or not (a >= inc_axis[0]):
                j = -1
            js[p - lo] = j
            tjs[p - lo] = tj
            if j < 0:
                continue
            for u in range(U):
                for dj in range(2):
                    wj = tj if dj == 1 else 1.0 - tj
                    if wj != 0.0:  # else never read
                        buf[p - lo, u, dj] = _column(
                            inc_axis, values, nodes, node_values, j + dj, node_k[u], node_m[u], a
                        )
        for s in range(S):
            k = ks[s]
            m = ms[s]
            tk = tks[s]
            tm = tms[s]
            for p in range(lo, hi):
                j = js[p - lo]
                if j < 0 or k < 0 or m < 0 or not (key[p] <= bound[s]):
                    out[s, p] = fill
                    continue
                a = incs[p]
                tj = tjs[p - lo]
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
                            crit_q += w * nodes[nodes.shape[0] - 1, j + dj, k + dk, m + dm]
                            v = buf[p - lo, node[(k + dk) * nm + m + dm], dj]
                            if math.isinf(v):
                                infinite = True
                            elif not math.isnan(v):
                                acc += w * v
                                wsum += w
                out[s, p] = acc / wsum if (wsum > 0.0 and a <= crit_q and not infinite) else fill


def _scaled(a, crit_q, c):
    """The incline at which a corner column of critical incline ``c`` is read for a query at incline ``a`` whose
    interpolated critical incline is ``crit_q``: the same fraction of its own limit, ``a c / crit_q`` (never above
    ``c``), so every corner's blow-up at its limit lands on the query's; ``a`` itself where either limit is not
    positive (the column is impassable, or the query is)."""
    if not (c > 0.0 and crit_q > 0.0):
        return a
    b = a * (c / crit_q)
    return c if b > c else b


def interp4_normalised(inc_axis, course_axis, mu_axis, logk_axis, values, nodes, node_values, incs, courses, mus,
                       logks, fill, out):  # fmt: skip
    """Interpolate ``values`` (incline x course x mu x k_s) at each query, written to ``out``.

    Multilinear in (course, mu, log k_s) over the corner columns, each corner read along its column at the
    normalised incline (:func:`_scaled`: the query's fraction of the critical incline interpolated at its course,
    mu, log k_s). ``fill`` where the incline lies outside the axis or above that interpolated critical incline,
    where no corner column with a nonzero weight reaches its scaled incline, or where one that does holds an
    infinite value there (never interpolated into a number); otherwise the weighted mean of the corner columns
    that reach it. Courses must be folded onto the axis and mu, log k_s lie within theirs (the caller checks and
    raises).
    """
    for q in prange(incs.shape[0]):
        a = incs[q]
        j, tj = _locate(course_axis, courses[q])
        k, tk = _locate(mu_axis, mus[q])
        m, tm = _locate(logk_axis, logks[q])
        if j < 0 or k < 0 or m < 0 or not (a >= inc_axis[0]):
            out[q] = fill
            continue
        out[q] = _corners(inc_axis, values, nodes, node_values, a, j, tj, k, tk, m, tm, fill)


def _corners(inc_axis, values, nodes, node_values, a, j, tj, k, tk, m, tm, fill):
    """One query of :func:`interp4_normalised` at incline ``a`` in the cell (j, k, m) with weights (tj, tk, tm)."""
    crit_q = 0.0
    for dj in range(2):
        wj = tj if dj == 1 else 1.0 - tj
        for dk in range(2):
            wk = tk if dk == 1 else 1.0 - tk
            for dm in range(2):
                wm = tm if dm == 1 else 1.0 - tm
                w = wj * wk * wm
                if w != 0.0:
                    crit_q += w * nodes[nodes.shape[0] - 1, j + dj, k + dk, m + dm]
    if not (a <= crit_q):
        return fill
    acc = 0.0
    wsum = 0.0
    for dj in range(2):
        wj = tj if dj == 1 else 1.0 - tj
        for dk in range(2):
            wk = tk if dk == 1 else 1.0 - tk
            for dm in range(2):
                wm = tm if dm == 1 else 1.0 - tm
                w = wj * wk * wm
                if w == 0.0:
                    continue
                c = nodes[nodes.shape[0] - 1, j + dj, k + dk, m + dm]
                v = _column(inc_axis, values, nodes, node_values, j + dj, k + dk, m + dm, _scaled(a, crit_q, c))
                if math.isinf(v):
                    return fill
                if not math.isnan(v):
                    acc += w * v
                    wsum += w
    return acc / wsum if wsum > 0.0 else fill


def interp4_planes_normalised(inc_axis, course_axis, mu_axis, logk_axis, values, nodes, node_values, incs, courses,
                              key, mus, logks, bound, fill, out):  # fmt: skip
    """:func:`interp4_normalised` at every (surface, plane) pair, written to ``out[s, p]``: surface s is
    (``mus[s]``, ``logks[s]``), plane p (``incs[p]``, ``courses[p]``); ``fill``, not computed, where
    ``key[p] > bound[s]`` (planes known to be impassable for that surface).

    Each plane's course and each surface's mu and k_s are located once, and every pair is then
    :func:`interp4_normalised`'s own computation (:func:`_corners`), so the bits are the same
    (tests/costmodel/test_table.py checks it). The corner columns cannot be shared between the surfaces of a
    plane, as :func:`interp4_planes` shares them: each is read at the plane's fraction of the pair's own
    interpolated critical incline.
    """
    S = mus.shape[0]
    P = incs.shape[0]
    ks = np.empty(S, dtype=np.int64)
    tks = np.empty(S)
    ms = np.empty(S, dtype=np.int64)
    tms = np.empty(S)
    for s in range(S):
        k, tk = _locate(mu_axis, mus[s])
        m, tm = _locate(logk_axis, logks[s])
        ks[s] = k
        tks[s] = tk
        ms[s] = m
        tms[s] = tm
    top = -math.inf
    for s in range(S):
        top = max(top, bound[s])
    B = 512  # planes per block, each block's planes located once, then every surface in turn
    for b in prange((P + B - 1) // B):
        lo = b * B
        hi = min(lo + B, P)
        js = np.empty(hi - lo, dtype=np.int64)
        tjs = np.empty(hi - lo)
        for p in range(lo, hi):
            a = incs[p]
            j, tj = _locate(course_axis, courses[p])
            if not (key[p] <= top) or not (a >= inc_axis[0]):
                j = -1
            js[p - lo] = j
            tjs[p - lo] = tj
        for s in range(S):
            k = ks[s]
            m = ms[s]
            tk = tks[s]
            tm = tms[s]
            for p in range(lo, hi):
                j = js[p - lo]
                if j < 0 or k < 0 or m < 0 or not (key[p] <= bound[s]):
                    out[s, p] = fill
                    continue
                out[s, p] = _corners(inc_axis, values, nodes, node_values, incs[p], j, tjs[p - lo], k, tk, m, tm, fill)


def per_metre(rate, speed, rise, width, add_rise, rectify):
    """A quantity per metre from its interpolated rate, in place (the "power" and "normalised" readings of
    :class:`hexcot.costmodel.table.CotTable`): ``rate[s, p] / speed[s, p]`` (inf where the speed is not positive
    or the rate is not finite), plus ``rise[p]`` if ``add_rise`` (the gravity term of a COT; a plane whose rise
    is not finite adds 0), then, if ``rectify``, the COT without regeneration from it and the width
    ``width[s, p] / speed[s, p]``: (r + sqrt(r^2 + w^2)) / 2, written without cancellation on either side (the
    same operations as :func:`hexcot.costmodel.table.soft_positive`). Element by element, no temporaries: a
    layered terrain's many surfaces sample their COT in the memory of its rate."""
    for s in prange(rate.shape[0]):
        for p in range(rate.shape[1]):
            v = speed[s, p]
            q = rate[s, p]
            if not (v > 0.0) or math.isinf(q) or math.isnan(q):
                rate[s, p] = math.inf
                continue
            r = q / v
            if add_rise:
                g = rise[p]
                if not (math.isinf(g) or math.isnan(g)):
                    r = r + g
            if rectify:
                w = width[s, p] / v
                if math.isinf(w) or math.isnan(w):
                    rate[s, p] = math.inf
                    continue
                h = math.sqrt(r * r + w * w)
                r = 0.5 * (r + h) if r >= 0.0 else 0.5 * (w * w) / (h - r)
            rate[s, p] = r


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


KERNELS = (
    "_locate",
    "_column",
    "_scaled",
    "_corners",
    "interp4",
    "interp4_planes",
    "interp4_normalised",
    "interp4_planes_normalised",
    "interp3",
    "per_metre",
)
PARALLEL = ("interp4", "interp4_planes", "interp4_normalised", "interp4_planes_normalised", "per_metre")
SMALL = 256
"""Query counts up to this run the plain-Python kernels (no numba import); more, the compiled ones."""


@lru_cache(maxsize=2)
def kernels(compiled: bool) -> types.SimpleNamespace:
    """The kernels (``interp4``, ``interp3``, ...): plain Python, or compiled with numba (imported here, on first
    use). Compiled copies are made from the same code objects in a namespace where each kernel's callees and
    ``prange`` are numba's, so the two versions cannot drift apart."""
    if not compiled:
        return types.SimpleNamespace(**{name: globals()[name] for name in KERNELS})
    import numba

    space = dict(globals())
    space["prange"] = numba.prange
    for name in KERNELS:  # callees first: a kernel is compiled against the dispatchers already in the namespace
        f = globals()[name]
        copy = types.FunctionType(f.__code__, space, name, f.__defaults__, f.__closure__)
        copy.__qualname__ = f.__qualname__
        copy.__module__ = f.__module__
        space[name] = numba.njit(cache=True, parallel=(name in PARALLEL))(copy)
    return types.SimpleNamespace(**{name: space[name] for name in KERNELS})


_COMPILED: types.SimpleNamespace | None = None
"""Compiled kernels to use instead of numba's JIT (an ahead-of-time module: :func:`use_compiled`), or None."""


def use_compiled(namespace: types.SimpleNamespace | None) -> None:
    """Serve the compiled kernels from ``namespace`` (the planner's ahead-of-time module, which holds the same
    functions compiled from :func:`kernels` ``(True)``), or from numba's JIT again with None."""
    global _COMPILED
    _COMPILED = namespace


def compiled() -> types.SimpleNamespace:
    """The compiled kernels: those of :func:`use_compiled`, else numba's JIT (:func:`kernels` ``(True)``)."""
    return _COMPILED if _COMPILED is not None else kernels(True)


def for_size(n: int) -> types.SimpleNamespace:
    """The kernels for ``n`` queries: plain Python up to :data:`SMALL`, else compiled."""
    return compiled() if n > SMALL else kernels(False)
