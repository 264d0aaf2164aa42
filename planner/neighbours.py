"""The one neighbour table of the grid graph: moves of the 4-, 8-, 16- and 32-neighbourhoods, the cells each
move crosses, and the share of its length inside each cell.

A move runs in a straight line between two cell centres. Besides its two end cells it crosses the cells whose
interior the segment passes through; where it passes exactly through a grid corner (a diagonal step), the two
cells meeting there are counted as touched (share 0): a move never slips between two impassable cells, and a
long (knight) move never jumps over one (docs/planner.md). The shares are exact (rational arithmetic) and do
not depend on the cell size: scaling x and y independently maps the segment and the grid lines onto themselves.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import numpy as np

from .errors import PlannerError

CONNECTIVITIES = (4, 8, 16, 32)
DEFAULT_CONNECTIVITY = 16

_RINGS = {
    4: [(0, 1), (1, 0)],
    8: [(1, 1)],
    16: [(1, 2), (2, 1)],
    32: [(1, 3), (3, 1), (2, 3), (3, 2)],
}


def _symmetric(base):
    out = []
    for dr, dc in base:
        for sr in (1, -1):
            for sc in (1, -1):
                m = (sr * dr, sc * dc)
                if m not in out:
                    out.append(m)
    return out


def offsets(connectivity: int) -> np.ndarray:
    """Moves (d_row, d_col) of the neighbourhood, shape (connectivity, 2)."""
    check_connectivity(connectivity)
    moves = []
    for k in CONNECTIVITIES:
        if k > connectivity:
            break
        moves += _symmetric(_RINGS[k])
    return np.array(moves, dtype=np.int64)


def check_connectivity(connectivity) -> int:
    """``connectivity`` as an int if it is one of :data:`CONNECTIVITIES`, else PlannerError."""
    if isinstance(connectivity, bool) or connectivity not in CONNECTIVITIES:
        raise PlannerError(f"'connectivity' must be one of {list(CONNECTIVITIES)}: {connectivity!r}")
    return int(connectivity)


def _segment_cells(dr: int, dc: int) -> list[tuple[int, int, Fraction]]:
    """Cells (row, col) touched by the segment from cell (0, 0) to (dr, dc), with the share of its length."""
    crossings = {Fraction(0), Fraction(1)}
    for d in (dr, dc):
        if d:
            for k in range(min(0, d), max(0, d)):
                crossings.add(Fraction(2 * k + 1, 2 * d))  # where the coordinate crosses k + 1/2
    ts = sorted(t for t in crossings if 0 <= t <= 1)
    cells: dict[tuple[int, int], Fraction] = {}

    def at(t):
        return dr * t, dc * t

    def cell_of(r, c):
        return int(np.floor(r + Fraction(1, 2))), int(np.floor(c + Fraction(1, 2)))

    for a, b in zip(ts[:-1], ts[1:], strict=True):
        cell = cell_of(*at((a + b) / 2))
        cells[cell] = cells.get(cell, Fraction(0)) + (b - a)
    # Corner passes: both coordinates cross a half-integer at the same t.
    for t in ts[1:-1]:
        r, c = at(t)
        if (r - Fraction(1, 2)).denominator == 1 and (c - Fraction(1, 2)).denominator == 1:
            for cr in (r - Fraction(1, 2), r + Fraction(1, 2)):
                for cc in (c - Fraction(1, 2), c + Fraction(1, 2)):
                    cells.setdefault((int(cr), int(cc)), Fraction(0))
    return [(r, c, f) for (r, c), f in sorted(cells.items())]


@dataclass(frozen=True)
class NeighbourTable:
    """Everything the search needs about the moves of one neighbourhood on one cell size.

    Attributes
    ----------
    offsets : (K, 2) int moves (d_row, d_col).
    run : (K,) horizontal length of each move [m], hypot(d_row dy, d_col dx).
    cells : (K, M, 2) int cells touched by each move, relative to its start (padded with 0).
    share : (K, M) share of the move's length in each touched cell (sums to 1; 0 for corner touches).
    n_cells : (K,) number of touched cells of each move.
    cross_weights : (K, M, 2) share_kj times the unit right-hand normal of move k on the map (x east, y north):
        the cross-slope grade under move k from cell u is sum_j cross_weights[k, j] . grad z(u + cells[k, j]).
    """

    connectivity: int
    dx: float
    dy: float
    offsets: np.ndarray
    run: np.ndarray
    cells: np.ndarray
    share: np.ndarray
    n_cells: np.ndarray
    cross_weights: np.ndarray


@lru_cache(maxsize=64)
def neighbour_table(connectivity: int, dx: float, dy: float) -> NeighbourTable:
    """The neighbour table for a connectivity and a cell size [m] (cached)."""
    offs = offsets(connectivity)
    segs = [_segment_cells(int(dr), int(dc)) for dr, dc in offs]
    m = max(len(s) for s in segs)
    cells = np.zeros((len(offs), m, 2), dtype=np.int64)
    share = np.zeros((len(offs), m))
    n = np.zeros(len(offs), dtype=np.int64)
    for k, seg in enumerate(segs):
        n[k] = len(seg)
        for j, (r, c, f) in enumerate(seg):
            cells[k, j] = (r, c)
            share[k, j] = float(f)
    run = np.hypot(offs[:, 0] * dy, offs[:, 1] * dx)
    # The move's direction on the map is (d_col dx, -d_row dy) / run; its right-hand normal (-d_row dy, -d_col dx)
    # / run: the cross grade is > 0 where the ground rises to the right of the move.
    normal = np.stack([-offs[:, 0] * dy, -offs[:, 1] * dx], axis=1) / run[:, None]
    cross_weights = share[:, :, None] * normal[:, None, :]
    for a in (offs, run, cells, share, n, cross_weights):
        a.setflags(write=False)
    return NeighbourTable(int(connectivity), float(dx), float(dy), offs, run, cells, share, n, cross_weights)


def max_length_error(connectivity: int) -> float:
    """Worst-case ratio of the shortest grid path to the straight line on square cells: 1 / cos(D/2), D the
    widest angle between adjacent move directions (4: 1.414, 8: 1.082, 16: 1.028, 32: 1.012)."""
    offs = offsets(connectivity)
    ang = np.sort(np.arctan2(offs[:, 0], offs[:, 1]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return float(1.0 / np.cos(gaps.max() / 2))
