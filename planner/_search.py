"""Compiled grid search: Dijkstra / A* on the implicit directed grid graph, edge costs computed on the fly.

Private: :mod:`planner.search` validates input and calls :func:`grid_search`. The graph is never built:
nodes are cells (id = row * W + col); the moves and the cells each crosses come from
:mod:`planner.neighbours`; an edge's weight is

    run_k * sum_j share_kj * curve[class(cell_kj)](grade) - potential * rise

with grade = rise / run_k, rise = z(to) - z(from), curves per horizontal metre sampled on a uniform grade grid
(:mod:`planner.costs`). The ``potential`` term (Johnson reweighting by the gravitational potential, m g for
energy objectives, 0 for time) keeps every weight >= 0 even when downhill steps recover energy, so Dijkstra is
exact; callers add ``potential * (z_v - z_start)`` back. A move is absent when any cell it touches is impassable
(class < 0) or its grade is outside the curves or where they are inf.

The kernels release the GIL (nogil): searches in a service's thread pool run in parallel and leave the event
loop free. ``reverse=True`` searches the reversed graph: dist[v] is then the cost of the best path from v TO the source.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STATUS_DONE, STATUS_TARGET, STATUS_BUDGET, STATUS_LIMIT = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _curve(curves, c, x, n):
    """Linear interpolation of curves[c] at fractional index x (inf outside or next to an inf sample)."""
    if not (x >= 0.0 and x <= n - 1):
        return np.inf
    i = int(x)
    if i >= n - 1:
        return curves[c, n - 1]
    t = x - i
    a = curves[c, i]
    if t == 0.0:
        return a
    b = curves[c, i + 1]
    if a == np.inf or b == np.inf:
        return np.inf
    return a + t * (b - a)


@njit(cache=True)
def edge_weight(z, cls, W, u, v, k, run, cells, share, ncell, curves, grade0, step, potential, reverse):
    """Weight of the move k from node u to node v = u + offset k (the reversed edge v -> u when reverse)."""
    ru = u // W
    cu = u - ru * W
    n = curves.shape[1]
    rise = z[v] - z[u]
    if reverse:
        rise = -rise
    g = rise / run[k]
    x = (g - grade0) / step
    acc = 0.0
    for j in range(ncell[k]):
        c = cls[ru + cells[k, j, 0], cu + cells[k, j, 1]]
        if c < 0:
            return np.inf
        f = share[k, j]
        if f > 0.0:
            w = _curve(curves, c, x, n)
            if w == np.inf:
                return np.inf
            acc += f * w
    w = run[k] * acc - potential * rise
    if potential != 0.0 and w < 0.0:
        return 0.0  # reweighted costs are >= 0 up to rounding (planner.graph.prepare checks the curves)
    return w


@njit(cache=True, nogil=True)
def grid_search(
    z,
    cls,
    clear,
    source,
    target,
    stop_at_target,
    max_cost,
    max_settled,
    offsets,
    run,
    cells,
    share,
    ncell,
    curves,
    grade0,
    step,
    potential,
    reverse,
    h_rate,
    dx,
    dy,
    true_max,
):
    """Dijkstra (h_rate = 0) or A* (h_rate > 0, straight-line distance to ``target`` times h_rate) from source.

    Returns (dist, pred, settled, status): dist (H*W) reweighted cost, inf where not reached; pred (H*W, int8)
    the move index into each node (-1 for none); the number of nodes settled; and a STATUS_* code. Stops when
    the queue is empty, when ``target`` is settled and ``stop_at_target``, when the smallest key exceeds
    ``max_cost`` (keys are dist + heuristic), or after ``max_settled`` nodes.

    ``true_max``: when every true (not reweighted) edge cost is >= 0, true costs only grow along a path, so a
    cell whose true cost, dist + potential * (z - z_source) (sign flipped in reverse), exceeds ``true_max`` can
    be dropped without losing any cell within it (pass inf when edges may recover energy).
    ``clear`` (H x W bool) marks cells whose every move stays inside the grid and touches only passable cells
    (planner.graph computes it once per graph); their moves skip the bounds and passability checks.
    The edge weight is :func:`edge_weight`, written out inline here with the heap for speed; tests check the two
    against each other through networkx.
    """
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
    n = curves.shape[1]
    uniform = curves.shape[0] == 1
    # Per move: flat offsets of the touched cells, 1 / (run * step), and the integer move.
    coff = np.empty((K, M), dtype=np.int64)
    for k in range(K):
        for j in range(M):
            coff[k, j] = cells[k, j, 0] * W + cells[k, j, 1]
    inv = np.empty(K)
    for k in range(K):
        inv[k] = 1.0 / (run[k] * step)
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
        if settled >= max_settled:
            status = STATUS_LIMIT
            break
        ru = u // W
        cu = u - ru * W
        du = dist[u]
        zu = zf[u]
        free = clearf[u]
        for k in range(K):
            rv = ru + offsets[k, 0]
            cv = cu + offsets[k, 1]
            if not free:
                if rv < 0 or rv >= H or cv < 0 or cv >= W:
                    continue
                ok = True
                for j in range(ncell[k]):
                    if clsf[u + coff[k, j]] < 0:
                        ok = False
                        break
                if not ok:
                    continue
            v = rv * W + cv
            if done[v]:
                continue
            rise = sgn * (zf[v] - zu)
            x = rise * inv[k] - x0
            if not (x >= 0.0 and x <= n - 1):
                continue
            i = int(x)
            if i >= n - 1:
                i = n - 2
            t = x - i
            if uniform:
                a = curves[0, i]
                b = curves[0, i + 1]
                if t == 0.0:
                    wpm = a
                elif a == np.inf or b == np.inf:
                    continue
                else:
                    wpm = a + t * (b - a)
                if wpm == np.inf:
                    continue
            else:
                wpm = 0.0
                for j in range(ncell[k]):
                    f = share[k, j]
                    if f > 0.0:
                        c = clsf[u + coff[k, j]]
                        a = curves[c, i]
                        b = curves[c, i + 1]
                        if t == 0.0:
                            wc = a
                        elif a == np.inf or b == np.inf:
                            wc = np.inf
                        else:
                            wc = a + t * (b - a)
                        wpm += f * wc
                if wpm == np.inf:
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
                    hk += h_rate * math.hypot((rv - tr) * dy, (cv - tc) * dx)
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
def reachable_components(cls, source, offsets, cells, ncell):
    """Cells connected to ``source`` through moves whose touched cells are all passable (slope ignored)."""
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
def all_edges(z, cls, offsets, run, cells, share, ncell, curves, grade0, step):
    """Every finite edge (u, v, weight) of the graph with potential 0: for cross-checks (networkx, scipy)."""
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
            w = edge_weight(zf, cls, W, u, v, k, run, cells, share, ncell, curves, grade0, step, 0.0, False)
            if w < np.inf:
                us[m] = u
                vs[m] = v
                ws[m] = w
                m += 1
    return us[:m], vs[:m], ws[:m]
