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
        energy = np.full((H * W, K), np.inf)
        time = np.full((H * W, K), np.inf)
        for k in range(K):
            us, _ = self._moves(k)
            if us.size:
                energy[us, k], time[us, k] = self.of(us, np.full(us.size, k), reverse=reverse)
        energy = energy.ravel()
        time = time.ravel()
        for a in (energy, time):
            a.setflags(write=False)
        return energy, time

    def of(self, nodes: np.ndarray, moves: np.ndarray, *, reverse: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(energy, time) of the edges ``nodes[i]`` -> ``nodes[i] + offset[moves[i]]`` (the reversed edges when
        ``reverse``); every move must stay in the grid on passable cells (inf when its grades are out of the
        domain or the function says inf)."""
        from .graph import cross_grades_of

        nodes = np.asarray(nodes, dtype=np.int64)
        moves = np.asarray(moves, dtype=np.int64)
        W = self.heights.shape[1]
        nb = self.nbr
        z = self.heights.ravel()
        cls = self.classes.ravel()
        off = nb.offsets[moves, 0] * W + nb.offsets[moves, 1]
        rise = z[nodes + off] - z[nodes]
        if reverse:
            rise = -rise
        run = nb.run[moves].astype(float)
        grade = rise / run
        ok = np.abs(grade) <= self.max_grade
        cross = np.zeros(nodes.shape)
        if self.anisotropic:
            cross = cross_grades_of(self.grad, nb, W, nodes, moves)
            ok &= np.abs(cross) <= self.max_cross
        mus = np.array([s.mu for s in self.surfaces], dtype=float)
        kss = np.array([s.k_s for s in self.surfaces], dtype=float)
        M = nb.cells.shape[1]
        # the class and share of every crossed cell (share 0: a corner touch, or padding beyond n_cells)
        rel = nb.cells[moves]  # (n, M, 2)
        piece_cls = cls[nodes[:, None] + rel[:, :, 0] * W + rel[:, :, 1]]
        share = nb.share[moves] * (np.arange(M)[None, :] < nb.n_cells[moves][:, None])
        energy = np.zeros(nodes.shape)
        time = np.zeros(nodes.shape)
        for j in range(M):
            # piece j stands for every piece of its class: the first of them (later ones are counted in it)
            mine = piece_cls == piece_cls[:, j : j + 1]
            first = (share[:, j] > 0) & ~np.any(mine[:, :j] & (share[:, :j] > 0), axis=1) & ok
            if not first.any():
                continue
            s = np.where(mine & (share > 0), share, 0.0).sum(axis=1)
            whole = np.all(mine | (share == 0), axis=1)  # the edge lies on one surface: the whole edge, exactly
            s = np.where(whole, 1.0, s)[first]
            c = piece_cls[first, j]
            args = (s * run[first], s * rise[first], mus[c], kss[c])
            e, t = self.edge_cost(*args, cross=cross[first]) if self.anisotropic else self.edge_cost(*args)
            e = np.asarray(e, dtype=float)
            t = np.asarray(t, dtype=float)
            if e.shape != args[0].shape or t.shape != args[0].shape:
                raise PlannerError("'edge_cost' must return two arrays shaped like its inputs")
            if np.isnan(e).any() or np.isnan(t).any():
                raise PlannerError("'edge_cost' returned NaN; use np.inf for impassable steps")
            if (e < 0).any() or (t < 0).any():
                raise PlannerError(
                    "'edge_cost' returned a negative cost; exact search needs costs >= 0 "
                    "(a regenerating robot's energy must be clipped at 0 for routing)"
                )
            energy[first] += e
            time[first] += t
        bad = ~ok | ~np.isfinite(energy) | ~np.isfinite(time)
        energy[bad] = np.inf
        time[bad] = np.inf
        return energy, time
