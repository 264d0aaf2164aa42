"""Exact per-edge costs of a custom edge cost function: the function called on every edge of a graph (numpy,
vectorised over all the edges of one move at a time), for the search's edge table.

The default :class:`~hexcot.planner.costs.TableEdgeCost` is sampled into curves (:mod:`hexcot.planner.costs`);
any other edge cost function is evaluated here on each edge's own grades instead, so a cost with a jump (GRASS
r.walk's at grade -0.2125) or a kink between two samples is priced exactly. An edge is split into its parts on
each surface: the cells it crosses, grouped by surface class, each part the class's share ``s`` of the edge's
length, priced ``f(s * run, s * rise, mu, k_s)`` (with ``cross=`` for an anisotropic cost); an edge on one
surface is ``f(run, rise, mu, k_s)`` itself, so a cost need not even be proportional to length there.
The edge exists when the move stays in the grid, touches only passable cells (as :mod:`hexcot.planner._search`)
and its along-path grade (and, anisotropic, cross grade) lies within the graph's grade domain
(``max_grade``); a cost of inf is no edge.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import PlannerError
from .neighbours import NeighbourTable


@dataclass(frozen=True)
class ExactCosts:
    """The per-edge (energy [J], time [s]) of a custom edge cost on one terrain, surfaces and neighbourhood,
    computed on first use per direction and kept: arrays (H*W*K,) with node u's move k at u*K + k (the layout of
    :func:`hexcot.planner._search.edge_table`), inf for no edge. ``reverse``: the cost of the reversed edge
    (from u + offset k to u), as the reversed search reads it."""

    edge_cost: Any  # the EdgeCost callable (with cross= when anisotropic)
    heights: np.ndarray
    classes: np.ndarray
    surfaces: tuple
    nbr: NeighbourTable
    grad: np.ndarray
    anisotropic: bool
    max_grade: float
    max_cross: float
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    def costs(self, reverse: bool) -> tuple[np.ndarray, np.ndarray]:
        """(energy, time) of every edge, forward or reversed."""
        if reverse not in self.cache:
            self.cache[reverse] = self._all(reverse)
        return self.cache[reverse]

    def rise(self, reverse: bool) -> np.ndarray:
        """The rise [m] of every edge (H*W*K,), as the search's reweighting uses it (0 where a move leaves the
        grid)."""
        H, W = self.heights.shape
        K = self.nbr.offsets.shape[0]
        out = np.zeros((H * W, K))
        z = self.heights.ravel()
        for k in range(K):
            us, vs = self._moves(k)
            out[us, k] = (z[us] - z[vs]) if reverse else (z[vs] - z[us])
        return out.ravel()

    def _moves(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The start nodes of move k that stay in the grid and touch only passable cells, and their end nodes."""
        H, W = self.heights.shape
        dr, dc = (int(v) for v in self.nbr.offsets[k])
        rows, cols = np.mgrid[0:H, 0:W]
        ok = (rows + dr >= 0) & (rows + dr < H) & (cols + dc >= 0) & (cols + dc < W) & (self.classes >= 0)
        for j in range(int(self.nbr.n_cells[k])):
            r, c = (int(v) for v in self.nbr.cells[k, j])
            shifted = np.full((H, W), -1, dtype=self.classes.dtype)
            shifted[max(-r, 0) : H - max(r, 0), max(-c, 0) : W - max(c, 0)] = self.classes[
                max(r, 0) : H + min(r, 0), max(c, 0) : W + min(c, 0)
            ]
            ok &= shifted >= 0
        us = np.flatnonzero(ok)
        return us, us + dr * W + dc

    def _all(self, reverse: bool) -> tuple[np.ndarray, np.ndarray]:
        H, W = self.heights.shape
        K = self.nbr.offsets.shape[0]
        energy = np.full(H * W * K, np.inf)  # inf: no edge, where no move is priced
        time = np.full(H * W * K, np.inf)
        z = np.ascontiguousarray(self.heights, dtype=float)
        cls = np.ascontiguousarray(self.classes, dtype=np.int64)
        for k in range(K):
            self._price_move(k, reverse, z, cls, energy, time)
        for a in (energy, time):
            a.setflags(write=False)
        return energy, time

    def _price_move(self, k: int, reverse: bool, z, cls, energy: np.ndarray, time: np.ndarray) -> None:
        """Every edge of move k priced into the tables ``energy`` and ``time`` (H*W*K, node u's at u*K + k):
        the grid scanned once in compiled code (:func:`hexcot.planner._edges_kernels.move_edges`), the edges on
        one surface priced in one call of the user's function, the others (across a class boundary) piece by
        piece (:meth:`_split_prices`)."""
        H, W = self.heights.shape
        nb = self.nbr
        K = nb.offsets.shape[0]
        n = int(nb.n_cells[k])
        rel = (nb.cells[k, :n, 0] * W + nb.cells[k, :n, 1]).astype(np.int64)
        lit = rel[nb.share[k, :n] > 0]
        dr, dc = (int(v) for v in nb.offsets[k])
        run = float(nb.run[k])
        N = H * W
        whole_u = np.empty(N, dtype=np.int64)
        whole_mu = np.empty(N)
        whole_ks = np.empty(N)
        whole_rise = np.empty(N)
        split_u = np.empty(N, dtype=np.int64)
        mus = np.array([s.mu for s in self.surfaces], dtype=float)
        kss = np.array([s.k_s for s in self.surfaces], dtype=float)
        from ._edges_kernels import move_edges, scatter  # numba: imported when a custom cost is priced

        nw, ns = move_edges(z, cls, dr, dc, rel, lit, run, float(self.max_grade), bool(reverse), mus, kss, whole_u,
                             whole_mu, whole_ks, whole_rise, split_u)  # fmt: skip
        us = whole_u[:nw]
        if self.anisotropic:  # the cross grade's domain too: the numpy path, as for one edge
            nodes = np.concatenate([us, split_u[:ns]])
            e, t = self._of_move(nodes, k, reverse)
            scatter(energy, time, nodes, K, k, e, t)
            return
        if nw:
            e, t = self._call(np.full(nw, run), whole_rise[:nw], whole_mu[:nw], whole_ks[:nw], None)
            scatter(energy, time, us, K, k, e, t)
        if ns:
            e, t = self._split_prices(z, cls, split_u[:ns], k, reverse, mus, kss)
            scatter(energy, time, split_u[:ns], K, k, e, t)

    def _split_prices(self, z, cls, nodes, k, reverse, mus, kss) -> tuple[np.ndarray, np.ndarray]:
        """(energy, time) of edges of move k across more than one class (isotropic): per lit piece j in order,
        the parts of the classes whose first piece it is (:func:`hexcot.planner._edges_kernels.split_parts`),
        one call each, summed from 0 in piece order: :meth:`_pieces`' rule and numbers."""
        nb = self.nbr
        W = self.heights.shape[1]
        n = int(nb.n_cells[k])
        rel = (nb.cells[k, :n, 0] * W + nb.cells[k, :n, 1]).astype(np.int64)
        lit_mask = nb.share[k, :n] > 0
        lit, lit_share = rel[lit_mask], np.ascontiguousarray(nb.share[k, :n][lit_mask], dtype=float)
        dr, dc = (int(v) for v in nb.offsets[k])
        run = float(nb.run[k])
        size = nodes.shape[0]
        energy = np.zeros(size)
        time = np.zeros(size)
        idx = np.empty(size, dtype=np.int64)
        share = np.empty(size)
        rise = np.empty(size)
        c = np.empty(size, dtype=np.int64)
        from ._edges_kernels import split_parts

        for j in range(lit.shape[0]):
            m = split_parts(z, cls, nodes, dr, dc, lit, lit_share, bool(reverse), j, idx, share, rise, c)
            if m == 0:
                continue
            at, s = idx[:m], share[:m]
            e, t = self._call(s * run, s * rise[:m], mus[c[:m]], kss[c[:m]], None)
            energy[at] += e
            time[at] += t
        return energy, time

    def of(self, nodes: np.ndarray, moves: np.ndarray, *, reverse: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(energy, time) of the edges ``nodes[i]`` -> ``nodes[i] + offset[moves[i]]`` (the reversed edges when
        ``reverse``); every move must stay in the grid on passable cells (inf when its grades are out of the
        domain or the function says inf)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        moves = np.asarray(moves, dtype=np.int64)
        energy = np.empty(nodes.shape)
        time = np.empty(nodes.shape)
        for k in np.unique(moves):
            at = moves == k
            energy[at], time[at] = self._of_move(nodes[at], int(k), reverse)
        return energy, time

    def _of_move(self, nodes: np.ndarray, k: int, reverse: bool) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`of` for edges of one move k: its geometry (offset, run, crossed cells and shares) is the move's,
        not gathered per edge."""
        from .graph import cross_grades_of

        W = self.heights.shape[1]
        nb = self.nbr
        z = self.heights.ravel()
        cls = self.classes.ravel()
        dr, dc = (int(v) for v in nb.offsets[k])
        rise = z[nodes + (dr * W + dc)] - z[nodes]
        if reverse:
            rise = -rise
        run = np.full(nodes.shape, float(nb.run[k]))
        ok = np.abs(rise / run) <= self.max_grade
        cross = np.zeros(nodes.shape)
        if self.anisotropic:
            cross = cross_grades_of(self.grad, nb, W, nodes, np.full(nodes.shape, k))
            ok &= np.abs(cross) <= self.max_cross
        mus = np.array([s.mu for s in self.surfaces], dtype=float)
        kss = np.array([s.k_s for s in self.surfaces], dtype=float)
        M = nb.cells.shape[1]
        # the move's crossed cells and shares (share 0: a corner touch, or padding beyond n_cells)
        share = nb.share[k] * (np.arange(M) < nb.n_cells[k])
        rel = nb.cells[k, :, 0] * W + nb.cells[k, :, 1]  # (M,) offsets from the start node
        lit = np.flatnonzero(share > 0)  # the pieces the edge's length lies in
        piece = cls[nodes[:, None] + rel[lit][None, :]]  # (n, pieces)
        energy = np.zeros(nodes.shape)
        time = np.zeros(nodes.shape)
        # An edge on one surface (every crossed piece of one class, as most are) is priced whole in one call: the
        # same numbers as the piecewise rule gives it (share 1, the first piece's class).
        whole = np.all(piece == piece[:, :1], axis=1)
        one = whole & ok
        if one.any():
            c = piece[one, 0]
            e, t = self._call(run[one], rise[one], mus[c], kss[c], cross[one])
            energy[one] = e + 0.0  # + 0.0: a -0.0 as the piecewise sum from 0 gives it
            time[one] = t + 0.0
        split = ~whole & ok
        if split.any():
            piece_cls = cls[nodes[split][:, None] + rel[None, :]]
            shares = np.broadcast_to(share, piece_cls.shape)
            e, t = self._pieces(run[split], rise[split], cross[split], piece_cls, shares, mus, kss)
            energy[split] = e
            time[split] = t
        bad = ~ok | ~np.isfinite(energy) | ~np.isfinite(time)
        energy[bad] = np.inf
        time[bad] = np.inf
        return energy, time

    def _pieces(self, run, rise, cross, piece_cls, share, mus, kss) -> tuple[np.ndarray, np.ndarray]:
        """(energy, time) of edges that cross more than one surface: each class's share of the run and rise on
        its own surface, one call per piece that is its class's first, summed in piece order."""
        M = piece_cls.shape[1]
        energy = np.zeros(run.shape)
        time = np.zeros(run.shape)
        for j in range(M):
            # piece j stands for every piece of its class: the first of them (later ones are counted in it)
            mine = piece_cls == piece_cls[:, j : j + 1]
            first = (share[:, j] > 0) & ~np.any(mine[:, :j] & (share[:, :j] > 0), axis=1)
            if not first.any():
                continue
            s = np.where(mine & (share > 0), share, 0.0).sum(axis=1)[first]
            c = piece_cls[first, j]
            e, t = self._call(s * run[first], s * rise[first], mus[c], kss[c], cross[first])
            energy[first] += e
            time[first] += t
        return energy, time

    def _call(self, run, rise, mu, k_s, cross) -> tuple[np.ndarray, np.ndarray]:
        """The user's function on one batch of edge parts, its answer checked (shape, NaN, sign)."""
        args = (run, rise, mu, k_s)
        e, t = self.edge_cost(*args, cross=cross) if self.anisotropic else self.edge_cost(*args)
        e = np.asarray(e, dtype=float)
        t = np.asarray(t, dtype=float)
        if e.shape != run.shape or t.shape != run.shape:
            raise PlannerError("'edge_cost' must return two arrays shaped like its inputs")
        if np.isnan(e).any() or np.isnan(t).any():
            raise PlannerError("'edge_cost' returned NaN; use np.inf for impassable steps")
        if (e < 0).any() or (t < 0).any():
            raise PlannerError(
                "'edge_cost' returned a negative cost; exact search needs costs >= 0 "
                "(a regenerating robot's energy must be clipped at 0 for routing)"
            )
        return e, t
