"""Compiled grid search: Dijkstra / A* on the implicit directed grid graph, edge costs computed on the fly.

Private: :class:`planner.graph.GridGraph` validates input and calls :func:`grid_search` through
:func:`planner._compiled.search` (these JIT dispatchers, or the same functions compiled ahead of time). The
kernels take their arrays in groups, named tuples defined once in :mod:`planner._compiled` (``Grid``,
``Neighbours``, ``Curves``, ``SearchArgs``), from which the ahead-of-time signatures are derived too.
The graph is never built: nodes are cells (id = row * W + col); the moves and the cells each crosses come from
:mod:`planner.neighbours`; an edge's weight is

    run_k * sum_j share_kj * curve[class(cell_kj)](grade) - potential * rise

with grade = rise / run_k, rise = z(to) - z(from), curves per horizontal metre sampled on a uniform grade grid
(:mod:`planner.costs`); for costs that depend on the cross-slope, the curves are 2-D and the cross grade of the
move is computed on the fly from the per-cell gradient, sum_j cross_weights_kj . grad z(cell_kj) (the
share-weighted mean gradient under the move, projected on its right-hand normal; :mod:`planner.neighbours`).

The ``potential`` term (Johnson reweighting by the gravitational potential, m g for energy objectives, 0 for
time) keeps every weight >= 0 even when downhill steps recover energy, so Dijkstra is exact; callers add
``potential * (z_v - z_start)`` back. A move is absent when any cell it touches is impassable
(class < 0) or its grade is outside the curves or where they are inf.

The kernels release the GIL (nogil): searches in a service's thread pool run in parallel and leave the event
loop free. ``reverse=True`` searches the reversed graph: dist[v] is then the cost of the best path from v TO the source.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._compiled import STATUS_BUDGET, STATUS_DONE, STATUS_LIMIT, STATUS_TARGET


@njit(cache=True, inline="always")
def _curve1(curves, c, i, t, j):
    """Linear interpolation along the grade axis of curves[c, :, j] between samples i and i + 1: on a sample
    (t = 0 or 1) that sample alone, else inf next to an inf sample."""
    a = curves[c, i, j]
    if t == 0.0:
        return a
    b = curves[c, i + 1, j]
    if t == 1.0:
        return b
    if a == np.inf or b == np.inf:
        return np.inf
    return a + t * (b - a)


@njit(cache=True, inline="always")
def _curve(curves, c, x, y):
    """Bilinear interpolation of curves[c] (grade x cross-slope) at fractional indices (x, y): inf outside or
    next to an inf sample. With one cross-slope sample (a cost that ignores it) y is not used."""
    n = curves.shape[1]
    m = curves.shape[2]
    if not (x >= 0.0 and x <= n - 1):
        return np.inf
    i = int(x)
    if i >= n - 1:
        i = n - 2
    t = x - i
    if m == 1:
        return _curve1(curves, c, i, t, 0)
    if not (y <= m - 1):
        return np.inf
    j = int(y)
    if j >= m - 1:
        j = m - 2
    u = y - j
    a = _curve1(curves, c, i, t, j)
    if u == 0.0:
        return a
    b = _curve1(curves, c, i, t, j + 1)
    if u == 1.0:
        return b
    if a == np.inf or b == np.inf:
        return np.inf
    return a + u * (b - a)


@njit(cache=True, inline="always")
def move_cross(grad, W, u, k, cells, cw, ncell):
    """The cross-slope grade under move k from node u: grad (H*W, 2) the per-cell gradient (dz/dx, dz/dy; 0 on
    impassable cells), cw the neighbour table's cross_weights. Every crossed cell must lie on the grid."""
    ru = u // W
    cu = u - ru * W
    ax = 0.0  # the x and y parts are summed apart, then added: the search's order of operations (bit for bit)
    ay = 0.0
    for j in range(ncell[k]):
        i = (ru + cells[k, j, 0]) * W + cu + cells[k, j, 1]
        ax += cw[k, j, 0] * grad[i, 0]
        ay += cw[k, j, 1] * grad[i, 1]
    return ax + ay


BIG = 1e200
"""The search's stand-in for an inf sample (:func:`_padded`): interpolating next to one gives at least BIG times
a fraction >= ~1e-13, far above NO_EDGE, so no branch is needed per sample."""
NO_EDGE = 1e100


@njit(cache=True)
def _padded(curves):
    """curves (C, n, m) with inf replaced by BIG and one more row (and column, when m > 1) of BIG, for
    :func:`_curve_big`."""
    C, n, m = curves.shape
    m1 = m + 1 if m > 1 else 1
    out = np.full((C, n + 1, m1), BIG)
    for c in range(C):
        for i in range(n):
            for j in range(m):
                v = curves[c, i, j]
                out[c, i, j] = BIG if v == np.inf else v
    return out


@njit(cache=True, inline="always")
def _curve_big(padded, c, x, y):
    """:func:`_curve` on :func:`_padded` curves, without a branch on the samples: the same arithmetic, so the
    same value where that is finite, and >= NO_EDGE where it is inf. Requires 0 <= x <= n - 1, 0 <= y <= m - 1
    (n, m of the unpadded curves): the padding makes every fraction < 1 and keeps every index in bounds."""
    i = int(x)
    t = x - i
    if padded.shape[2] == 1:
        a0 = padded[c, i, 0]
        return a0 + t * (padded[c, i + 1, 0] - a0)
    j = int(y)
    u = y - j
    a0 = padded[c, i, j]
    b0 = padded[c, i, j + 1]
    a = a0 + t * (padded[c, i + 1, j] - a0)
    b = b0 + t * (padded[c, i + 1, j + 1] - b0)
    return a + u * (b - a)


@njit(cache=True)
def edge_weight(
    z, cls, W, u, v, k, run, cells, share, ncell, curves, grade0, step, grad, cw, cstep, potential, reverse
):
    """Weight of the move k from node u to node v = u + offset k (the reversed edge v -> u when reverse)."""
    ru = u // W
    cu = u - ru * W
    rise = z[v] - z[u]
    if reverse:
        rise = -rise
    g = rise / run[k]
    x = (g - grade0) / step
    y = abs(move_cross(grad, W, u, k, cells, cw, ncell)) / cstep if curves.shape[2] > 1 else 0.0
    acc = 0.0
    for j in range(ncell[k]):
        c = cls[ru + cells[k, j, 0], cu + cells[k, j, 1]]
        if c < 0:
            return np.inf
        f = share[k, j]
        if f > 0.0:
            w = _curve(curves, c, x, y)
            if w == np.inf:
                return np.inf
            acc += f * w
    w = run[k] * acc - potential * rise
    if potential != 0.0 and w < 0.0:
        return 0.0  # reweighted costs are >= 0 up to rounding (planner.graph.prepare checks the curves)
    return w


@njit(cache=True, nogil=True)
def path_weights(grid, nodes, moves, nbr, energy_curves, time_curves):
    """Per segment of a path (``nodes[i] -> nodes[i + 1]`` by move ``moves[i]``): its :func:`edge_weight` on the
    energy and the time curves (two :class:`~._compiled.Curves` of one grade grid), potential 0 (true costs),
    forward; one compiled call for a whole route."""
    z2, cls, grad = grid
    W = z2.shape[1]
    z = z2.ravel()
    _, run, cells, share, ncell, cw, _, _ = nbr
    energy, grade0, step, cstep, _ = energy_curves
    time = time_curves[0]
    n = moves.shape[0]
    e = np.empty(n)
    t = np.empty(n)
    for i in range(n):
        u, v, k = nodes[i], nodes[i + 1], moves[i]
        e[i] = edge_weight(
            z, cls, W, u, v, k, run, cells, share, ncell, energy, grade0, step, grad, cw, cstep, 0.0, False
        )
        t[i] = edge_weight(
            z, cls, W, u, v, k, run, cells, share, ncell, time, grade0, step, grad, cw, cstep, 0.0, False
        )
    return e, t


@njit(cache=True, inline="always")
def _in_grid(ru, cu, k, offsets, H, W, clsf, u, coff, ncell):
    """Whether move k from cell u (row ru, col cu) ends inside the grid and touches only passable cells."""
    rv = ru + offsets[k, 0]
    cv = cu + offsets[k, 1]
    if rv < 0 or rv >= H or cv < 0 or cv >= W:
        return False
    for j in range(ncell[k]):
        if clsf[u + coff[k, j]] < 0:
            return False
    return True


@njit(cache=True, inline="always")
def _move_weight(
    zf, clsf, u, v, k, zu, sgn, inv, x0, n_grade, aniso, M, xoff, xw, grad, inv_cstep, n_cross, uniform, padded,
    ncell, share, coff, run, potential,
):  # fmt: skip
    """The search weight of move k from u to v (in the grid, on passable cells), inf for none: the arithmetic of
    :func:`grid_search` and :func:`edge_table` (the two give the same bits; tests check it)."""
    rise = sgn * (zf[v] - zu)
    x = rise * inv[k] - x0
    if not (x >= 0.0 and x <= n_grade - 1):
        return np.inf
    if aniso:
        # Two independent sums (x and y parts) halve the chain of dependent additions.
        ax = 0.0
        ay = 0.0
        for j in range(M):
            ix = u + xoff[k, j]
            ax += xw[k, j, 0] * grad[ix, 0]
            ay += xw[k, j, 1] * grad[ix, 1]
        y = abs(ax + ay) * inv_cstep
        if not (y <= n_cross - 1):
            return np.inf
    else:
        y = 0.0
    if uniform:
        wpm = _curve_big(padded, 0, x, y)
    else:
        wpm = 0.0
        for j in range(ncell[k]):
            f = share[k, j]
            if f > 0.0:
                wpm += f * _curve_big(padded, clsf[u + coff[k, j]], x, y)
    if wpm >= NO_EDGE:
        return np.inf
    w = run[k] * wpm - potential * rise
    if potential != 0.0 and w < 0.0:
        w = 0.0
    return w


@njit(cache=True)
def _move_tables(W, offsets, run, cells, share, ncell, cw, step):
    """Per move: flat offsets of the touched cells, 1 / (run * step), the flat offset of its end cell, and the
    crossed cells that carry a share of its length (corner touches carry none) with their cross weights."""
    K = offsets.shape[0]
    M = cells.shape[1]
    coff = np.empty((K, M), dtype=np.int64)
    for k in range(K):
        for j in range(M):
            coff[k, j] = cells[k, j, 0] * W + cells[k, j, 1]
    inv = np.empty(K)
    voff = np.empty(K, dtype=np.int64)
    for k in range(K):
        inv[k] = 1.0 / (run[k] * step)
        voff[k] = offsets[k, 0] * W + offsets[k, 1]
    nxc = np.zeros(K, dtype=np.int64)
    xoff = np.zeros((K, M), dtype=np.int64)
    xw = np.zeros((K, M, 2))
    for k in range(K):
        for j in range(ncell[k]):
            if share[k, j] > 0.0:
                q = nxc[k]
                xoff[k, q] = coff[k, j]
                xw[k, q, 0] = cw[k, j, 0]
                xw[k, q, 1] = cw[k, j, 1]
                nxc[k] = q + 1
    return coff, inv, voff, xoff, xw


@njit(cache=True, nogil=True)
def edge_table(grid, nbr, costs, potential, reverse):
    """Every move's search weight, (H*W*K,) with node u's move k at u*K + k, inf for no edge: what
    :func:`grid_search` computes per relaxation, computed once (a search reading it runs ~1.6x faster).
    ``grid``, ``nbr``, ``costs``: a :class:`~._compiled.Grid`, :class:`~._compiled.Neighbours` and
    :class:`~._compiled.Curves` (the search weights)."""
    z, cls, grad = grid
    offsets, run, cells, share, ncell, cw, _, _ = nbr
    curves, grade0, step, cstep, padded = costs
    H, W = z.shape
    N = H * W
    K = offsets.shape[0]
    M = cells.shape[1]
    zf = z.ravel()
    clsf = cls.ravel()
    if padded.shape[0] != curves.shape[0]:
        padded = _padded(curves)
    n_grade = curves.shape[1]
    n_cross = curves.shape[2]
    aniso = n_cross > 1
    uniform = curves.shape[0] == 1
    inv_cstep = 1.0 / cstep
    coff, inv, voff, xoff, xw = _move_tables(W, offsets, run, cells, share, ncell, cw, step)
    x0 = grade0 / step
    sgn = -1.0 if reverse else 1.0
    out = np.full(N * K, np.inf)
    for u in range(N):
        if clsf[u] < 0:
            continue
        ru = u // W
        cu = u - ru * W
        zu = zf[u]
        for k in range(K):
            if _in_grid(ru, cu, k, offsets, H, W, clsf, u, coff, ncell):
                out[u * K + k] = _move_weight(
                    zf, clsf, u, u + voff[k], k, zu, sgn, inv, x0, n_grade, aniso, M, xoff, xw, grad, inv_cstep,
                    n_cross, uniform, padded, ncell, share, coff, run, potential,
                )  # fmt: skip
    return out


@njit(cache=True, nogil=True)
def grid_search(grid, clear, nbr, costs, search, tab, stops):
    """Dijkstra (h_rate = 0) or A* (h_rate > 0, straight-line distance to ``target`` times h_rate) from source.

    The arguments come in groups (:mod:`._compiled`): ``grid`` a :class:`~._compiled.Grid` (z, cls, grad),
    ``nbr`` a :class:`~._compiled.Neighbours` (the moves, dx, dy), ``costs`` a :class:`~._compiled.Curves` (the
    search weights and their padded copy), ``search`` a :class:`~._compiled.SearchArgs` (source, target,
    stop_at_target, max_cost, max_settled, potential, reverse, h_rate, true_max).

    Returns (dist, pred, settled, status): dist (H*W) reweighted cost, inf where not reached; pred (H*W, int8)
    the move index into each node (-1 for none); the number of nodes settled; and a STATUS_* code. Stops when
    the queue is empty, when ``target`` is settled and ``stop_at_target``, when the smallest key exceeds
    ``max_cost`` (keys are dist + heuristic), or after ``max_settled`` nodes.

    ``true_max``: when every true (not reweighted) edge cost is >= 0, true costs only grow along a path, so a
    cell whose true cost, dist + potential * (z - z_source) (sign flipped in reverse), exceeds ``true_max`` can
    be dropped without losing any cell within it (pass inf when edges may recover energy).
    ``clear`` (H x W bool) marks cells whose every move stays inside the grid and touches only passable cells
    (planner.graph computes it once per graph); their moves skip the bounds and passability checks.
    ``padded``: :func:`_padded` of ``curves``, made once per graph (planner.graph); an array of another class
    count makes the search pad them itself.
    ``tab``: :func:`edge_table` of this graph for this direction (``reverse``), read instead of computing each
    weight; any array of another length (an empty one) makes the search compute them.
    ``stops``: node indices; when it is not empty the search ends (STATUS_TARGET) once every one of them is settled
    (the one-to-many searches of a mission's cost matrix), or earlier by the other rules.
    The edge weight is :func:`edge_weight`, written out inline here with the heap for speed; tests check the two
    against each other through networkx.
    """
    z, cls, grad = grid
    offsets, run, cells, share, ncell, cw, dx, dy = nbr
    curves, grade0, step, cstep, padded = costs
    source, target, stop_at_target, max_cost, max_settled, potential, reverse, h_rate, true_max = search
    H, W = z.shape
    N = H * W
    zf = z.ravel()
    clsf = cls.ravel()
    clearf = clear.ravel()
    dist = np.full(N, np.inf)
    pred = np.full(N, -1, dtype=np.int8)
    done = np.zeros(N, dtype=np.bool_)
    K = offsets.shape[0]
    M = cells.shape[1]
    n_grade = curves.shape[1]
    n_cross = curves.shape[2]
    aniso = n_cross > 1
    if padded.shape[0] != curves.shape[0]:  # not given (a 0-class placeholder): make it here
        padded = _padded(curves)
    inv_cstep = 1.0 / cstep
    uniform = curves.shape[0] == 1
    coff, inv, voff, xoff, xw = _move_tables(W, offsets, run, cells, share, ncell, cw, step)
    tabbed = tab.shape[0] == N * K
    n_stops = 0
    is_stop = np.zeros(N if stops.shape[0] > 0 else 0, dtype=np.bool_)
    for q in range(stops.shape[0]):
        if not is_stop[stops[q]]:
            is_stop[stops[q]] = True
            n_stops += 1
    x0 = grade0 / step
    sgn = -1.0 if reverse else 1.0
    zsrc = zf[source]
    prune = true_max < np.inf and potential != 0.0
    # Indexed 4-ary heap with decrease-key: every node is popped once (lazy deletion popped ~4x as many).
    keys = np.empty(N)
    nodes = np.empty(N, dtype=np.int32)
    pos = np.full(N, -1, dtype=np.int32)  # heap slot of a node, -1 when not in the heap
    size = 0
    tr = target // W if target >= 0 else 0
    tc = target - tr * W if target >= 0 else 0
    use_h = h_rate > 0.0 and target >= 0
    dist[source] = 0.0
    h0 = 0.0
    if use_h:
        h0 = h_rate * math.hypot((source // W - tr) * dy, (source % W - tc) * dx)
    keys[0] = h0
    nodes[0] = source
    pos[source] = 0
    size = 1
    settled = 0
    status = STATUS_DONE
    while size > 0:
        # pop the root
        key = keys[0]
        u = nodes[0]
        pos[u] = -1
        size -= 1
        if size > 0:
            lk = keys[size]
            ln = nodes[size]
            i = 0
            while True:
                first = 4 * i + 1  # 4-ary heap: half the depth of a binary one, children share a cache line
                if first >= size:
                    break
                m = first
                mk = keys[first]
                e = first + 4 if first + 4 <= size else size
                for q in range(first + 1, e):
                    if keys[q] < mk:
                        mk = keys[q]
                        m = q
                if mk >= lk:
                    break
                keys[i] = keys[m]
                nodes[i] = nodes[m]
                pos[nodes[i]] = i
                i = m
            keys[i] = lk
            nodes[i] = ln
            pos[ln] = i
        if key > max_cost:
            status = STATUS_BUDGET
            break
        done[u] = True
        settled += 1
        if u == target and stop_at_target:
            status = STATUS_TARGET
            break
        if n_stops > 0 and is_stop[u]:
            n_stops -= 1
            if n_stops == 0:
                status = STATUS_TARGET
                break
        if settled >= max_settled:
            status = STATUS_LIMIT
            break
        ru = u // W
        cu = u - ru * W
        du = dist[u]
        zu = zf[u]
        free = clearf[u]
        base = u * K
        for k in range(K):
            if tabbed:
                w = tab[base + k]  # inf: no edge (off the grid, impassable, or no sample)
                if w == np.inf:
                    continue
                v = u + voff[k]
                if done[v]:
                    continue
            else:
                if not free:
                    rv = ru + offsets[k, 0]
                    cv = cu + offsets[k, 1]
                    if rv < 0 or rv >= H or cv < 0 or cv >= W:
                        continue
                    ok = True
                    for j in range(ncell[k]):
                        if clsf[u + coff[k, j]] < 0:
                            ok = False
                            break
                    if not ok:
                        continue
                v = u + voff[k]
                if done[v]:
                    continue
                # The arithmetic of _move_weight, written out: as a call, even inlined, the search ran 2x slower.
                rise = sgn * (zf[v] - zu)
                x = rise * inv[k] - x0
                if not (x >= 0.0 and x <= n_grade - 1):
                    continue
                if aniso:
                    ax = 0.0
                    ay = 0.0
                    for j in range(M):
                        ix = u + xoff[k, j]
                        ax += xw[k, j, 0] * grad[ix, 0]
                        ay += xw[k, j, 1] * grad[ix, 1]
                    y = abs(ax + ay) * inv_cstep
                    if not (y <= n_cross - 1):
                        continue
                else:
                    y = 0.0
                if uniform:
                    wpm = _curve_big(padded, 0, x, y)
                else:
                    wpm = 0.0
                    for j in range(ncell[k]):
                        f = share[k, j]
                        if f > 0.0:
                            wpm += f * _curve_big(padded, clsf[u + coff[k, j]], x, y)
                if wpm >= NO_EDGE:
                    continue
                w = run[k] * wpm - potential * rise
                if potential != 0.0 and w < 0.0:
                    w = 0.0
            nd = du + w
            if prune and nd + sgn * potential * (zf[v] - zsrc) > true_max:
                continue
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = k
                hk = nd
                if use_h:
                    hk += h_rate * math.hypot((ru + offsets[k, 0] - tr) * dy, (cu + offsets[k, 1] - tc) * dx)
                # insert, or decrease the key in place; then sift up
                i = pos[v]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:
                    p = (i - 1) >> 2
                    if keys[p] <= hk:
                        break
                    keys[i] = keys[p]
                    nodes[i] = nodes[p]
                    pos[nodes[i]] = i
                    i = p
                keys[i] = hk
                nodes[i] = v
                pos[v] = i
    return dist, pred, settled, status


@njit(cache=True, nogil=True)
def reachable_components(cls, source, nbr):
    """Cells connected to ``source`` through moves (``nbr``, a :class:`~._compiled.Neighbours`) whose touched
    cells are all passable (slope ignored)."""
    offsets, _, cells, _, ncell, _, _, _ = nbr
    H, W = cls.shape
    N = H * W
    seen = np.zeros(N, dtype=np.bool_)
    stack = np.empty(N, dtype=np.int64)
    top = 0
    stack[0] = source
    top = 1
    seen[source] = True
    K = offsets.shape[0]
    while top > 0:
        top -= 1
        u = stack[top]
        ru = u // W
        cu = u - ru * W
        for k in range(K):
            rv = ru + offsets[k, 0]
            cv = cu + offsets[k, 1]
            if rv < 0 or rv >= H or cv < 0 or cv >= W:
                continue
            v = rv * W + cv
            if seen[v]:
                continue
            ok = True
            for j in range(ncell[k]):
                if cls[ru + cells[k, j, 0], cu + cells[k, j, 1]] < 0:
                    ok = False
                    break
            if ok:
                seen[v] = True
                stack[top] = v
                top += 1
    return seen


@njit(cache=True, nogil=True)
def all_edges(grid, nbr, costs):
    """Every finite edge (u, v, weight) of the graph with potential 0: for cross-checks (networkx, scipy)."""
    z, cls, grad = grid
    offsets, run, cells, share, ncell, cw, _, _ = nbr
    curves, grade0, step, cstep, _ = costs
    H, W = z.shape
    N = H * W
    K = offsets.shape[0]
    zf = z.ravel()
    us = np.empty(N * K, dtype=np.int64)
    vs = np.empty(N * K, dtype=np.int64)
    ws = np.empty(N * K)
    m = 0
    for u in range(N):
        ru = u // W
        cu = u - ru * W
        if cls[ru, cu] < 0:
            continue
        for k in range(K):
            rv = ru + offsets[k, 0]
            cv = cu + offsets[k, 1]
            if rv < 0 or rv >= H or cv < 0 or cv >= W:
                continue
            v = rv * W + cv
            w = edge_weight(
                zf, cls, W, u, v, k, run, cells, share, ncell, curves, grade0, step, grad, cw, cstep, 0.0, False
            )
            if w < np.inf:
                us[m] = u
                vs[m] = v
                ws[m] = w
                m += 1
    return us[:m], vs[:m], ws[:m]


@njit(cache=True)
def horn(z, ok, dx, dy, out, fill):
    """Horn's gradient of every passable cell into out (H*W, 2) rows (dz/dx, dz/dy), ``fill`` elsewhere: see
    :mod:`hexcot.planner.slopes`. Each derivative is the 1-2-1 weighted mean of three differences, central where
    both sides are passable, one-sided where one is, dropped where neither is (the others take its weight);
    level where all drop."""
    H, W = z.shape
    for r in range(H):
        for c in range(W):
            if not ok[r, c]:
                out[r * W + c, 0] = fill
                out[r * W + c, 1] = fill
                continue
            for axis in range(2):
                num = 0.0
                den = 0.0
                for o in range(-1, 2):
                    wgt = 2.0 if o == 0 else 1.0
                    if axis == 0:  # d/dx within the row r + o: left, middle, right
                        rr0 = rr1 = rr2 = r + o
                        c0, c1, c2 = c - 1, c, c + 1
                        h = dx
                    else:  # d/dy within the column c + o: south (r + 1), middle, north (r - 1)
                        rr0, rr1, rr2 = r + 1, r, r - 1
                        c0 = c1 = c2 = c + o
                        h = dy
                    lo_ok = 0 <= rr0 < H and 0 <= c0 < W and ok[rr0, c0]
                    mid_ok = 0 <= rr1 < H and 0 <= c1 < W and ok[rr1, c1]
                    hi_ok = 0 <= rr2 < H and 0 <= c2 < W and ok[rr2, c2]
                    if lo_ok and hi_ok:
                        d = (z[rr2, c2] - z[rr0, c0]) / (2.0 * h)
                    elif hi_ok and mid_ok:
                        d = (z[rr2, c2] - z[rr1, c1]) / h
                    elif lo_ok and mid_ok:
                        d = (z[rr1, c1] - z[rr0, c0]) / h
                    else:
                        continue
                    num += wgt * d
                    den += wgt
                out[r * W + c, axis] = num / den if den > 0.0 else 0.0
    return out


@njit(cache=True, nogil=True)
def tree_costs(grid, pred, mask, source, nbr, costs, reverse, tab):
    """The true cost of another quantity (``costs``, e.g. the energy of a time search) along a search's tree of
    best paths, (H*W,): for each ``mask`` cell the sum of that quantity over the moves of its path from ``source``
    (``pred``, the search's move into each cell; its path to the source when ``reverse``), inf off the mask.
    ``tab``: that quantity per edge (the layout of :func:`edge_table`, true costs) instead of the curves, when
    its length is H*W*K (a custom cost's exact costs)."""
    z, cls, grad = grid
    offsets, run, cells, share, ncell, cw, _, _ = nbr
    curves, grade0, step, cstep, _ = costs
    H, W = z.shape
    N = H * W
    K = offsets.shape[0]
    zf = z.ravel()
    out = np.full(N, np.nan)
    out[source] = 0.0
    tabbed = tab.shape[0] == N * K
    stack = np.empty(N, dtype=np.int64)
    for v0 in range(N):
        if not mask[v0] or out[v0] == out[v0]:  # off the mask, or known (not NaN)
            continue
        top = 0
        v = v0
        while out[v] != out[v]:  # climb to a known cell
            k = pred[v]
            if k < 0:
                break
            stack[top] = v
            top += 1
            v = v - (offsets[k, 0] * W + offsets[k, 1])
        base = out[v]
        if base != base:  # not on the tree (no move into it): nothing to add up
            base = np.inf
        while top > 0:
            top -= 1
            w = stack[top]
            k = pred[w]
            u = w - (offsets[k, 0] * W + offsets[k, 1])
            if tabbed:
                c = tab[u * K + k]
            else:
                c = edge_weight(
                    zf, cls, W, u, w, k, run, cells, share, ncell, curves, grade0, step, grad, cw, cstep, 0.0, reverse
                )
            base = base + c
            out[w] = base
    for v in range(N):
        if not mask[v] or out[v] != out[v]:
            out[v] = np.inf
    return out
