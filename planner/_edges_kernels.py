"""The compiled loops of :mod:`hexcot.planner.edges` (numba), in their own module so that planning without a custom
edge cost (the ahead-of-time search kernels) imports no numba: one scan per move that finds and sorts the edges,
the parts of the edges across class boundaries, and the scatter into the edge tables."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def move_edges(z, cls, dr, dc, touched, lit, run, max_grade, reverse, mus, kss, whole_u, whole_mu, whole_ks,
                whole_rise, split_u):  # fmt: skip
    """The edges of one move (d_row ``dr``, d_col ``dc``) in one pass over the grid, sorted for pricing.

    An edge from u exists when the move stays in the grid and every cell it touches (``touched``: their offsets
    from u, corner touches included) is passable, as the search's rule. Of those whose along-path grade
    ``rise / run`` lies within ``max_grade`` (rise sign-flipped when ``reverse``), the ones whose length lies on
    one class (the cells of ``lit``, the offsets of the pieces with a share of the length, all of one class) go
    to ``whole_u`` with their surface's ``mus`` and ``kss`` and their rise, the others to ``split_u``. Returns
    (number whole, number split); the grade test and the rise are numpy's arithmetic (IEEE, no fast-math)."""
    H, W = z.shape
    zf = z.ravel()
    cf = cls.ravel()
    nw = 0
    ns = 0
    for r in range(max(0, -dr), min(H, H - dr)):
        for c in range(max(0, -dc), min(W, W - dc)):
            u = r * W + c
            if cf[u] < 0:
                continue
            ok = True
            for j in range(touched.shape[0]):
                if cf[u + touched[j]] < 0:
                    ok = False
                    break
            if not ok:
                continue
            rise = zf[u + dr * W + dc] - zf[u]
            if reverse:
                rise = -rise
            if not abs(rise / run) <= max_grade:
                continue
            c0 = cf[u + lit[0]]
            one = True
            for j in range(1, lit.shape[0]):
                if cf[u + lit[j]] != c0:
                    one = False
                    break
            if one:
                whole_u[nw] = u
                whole_mu[nw] = mus[c0]
                whole_ks[nw] = kss[c0]
                whole_rise[nw] = rise
                nw += 1
            else:
                split_u[ns] = u
                ns += 1
    return nw, ns


@njit(cache=True, nogil=True)
def split_parts(z, cls, nodes, dr, dc, lit, lit_share, reverse, j, out_idx, out_s, out_rise, out_cls):
    """The parts that piece ``j`` of the lit pieces (``lit``: offsets from the start node, ``lit_share``: their
    shares) prices for the edges from ``nodes`` (one move, each across more than one class): where piece j is
    the first of its class, the edge's index, the class's share of the length (the shares of its pieces summed in
    piece order), the edge's rise (sign-flipped when ``reverse``) and the class. Returns the number of parts."""
    W = z.shape[1]
    zf = z.ravel()
    cf = cls.ravel()
    m = 0
    for i in range(nodes.shape[0]):
        u = nodes[i]
        c = cf[u + lit[j]]
        first = True
        for q in range(j):
            if cf[u + lit[q]] == c:
                first = False
                break
        if not first:
            continue
        share = 0.0
        for q in range(lit.shape[0]):
            if cf[u + lit[q]] == c:
                share += lit_share[q]
        rise = zf[u + dr * W + dc] - zf[u]
        out_idx[m] = i
        out_s[m] = share
        out_rise[m] = -rise if reverse else rise
        out_cls[m] = c
        m += 1
    return m


@njit(cache=True, nogil=True)
def scatter(energy, time, nodes, K, k, e, t):
    """``e`` and ``t`` of the edges of move k from ``nodes`` into the tables (slot u*K + k): inf for both where
    either is not finite, else each plus 0.0 (a -0.0 as a sum from 0 gives it)."""
    for i in range(nodes.shape[0]):
        a = nodes[i] * K + k
        if np.isfinite(e[i]) and np.isfinite(t[i]):
            energy[a] = e[i] + 0.0
            time[a] = t[i] + 0.0
        else:
            energy[a] = np.inf
            time[a] = np.inf
