"""Custom edge costs are priced on every edge exactly (planner.edges): the cost surface of GRASS r.walk's cost,
which jumps at grade -0.2125, equals a scipy Dijkstra on the exact per-edge costs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from hexcot.costmodel.params import G, RobotParams
from hexcot.planner import Cell, PlannerError, Terrain, plan_route, prepare

# GRASS r.walk (Aitken 1977 / Langmuir 1984, after Naismith's rule), its default walk_coeff and slope_factor:
# T = a dS + b dH(uphill) + c dH(moderate downhill, slope_factor < dH/dS <= 0) + d dH(steep downhill) [s]
A, B, C, D, SLOPE_FACTOR = 0.72, 6.0, 1.9998, -1.9998, -0.2125


def rwalk(run, rise, mu, k_s):
    """r.walk's movement time (lambda 0: no friction term), as both energy and time: a jump of (C - D) |dH| at
    grade -0.2125, which sampling on a grade grid smooths over one step."""
    run = np.asarray(run, dtype=float)
    rise = np.asarray(rise, dtype=float)
    grade = rise / run
    t = A * run + np.where(rise > 0, B * rise, np.where(grade > SLOPE_FACTOR, C * rise, D * rise))
    return t, t


@pytest.fixture(scope="module")
def hills():
    """40 x 40 cells of 1 m, rolling (grades up to ~1.2, many moves either side of -0.2125), no holes."""
    rng = np.random.default_rng(0)
    n = 40
    i = np.arange(n)
    z = 3 * np.sin(i[:, None] / 5.0) + 2 * np.cos(i[None, :] / 7.0) + rng.normal(0, 0.2, (n, n))
    return Terrain(z, 1.0)


@pytest.fixture(scope="module")
def ramp():
    """40 x 40 cells of 1 m falling east at grade -0.21245, just on the cheap side of r.walk's jump (between the
    grade samples -0.2125 and -0.2124), rolling north-south."""
    i = np.arange(40)
    return Terrain(np.add.outer(0.8 * np.sin(i / 4.0), -0.21245 * i), 1.0)


def scipy_costs(terrain, offsets, run, source, *, reverse=False):
    """Dijkstra (scipy.sparse.csgraph) on every move in the grid priced by rwalk on its own run and rise."""
    H, W = terrain.shape
    z = terrain.heights.ravel()
    us, vs, ws = [], [], []
    rows, cols = np.mgrid[0:H, 0:W]
    for k, (dr, dc) in enumerate(offsets):
        ok = (rows + dr >= 0) & (rows + dr < H) & (cols + dc >= 0) & (cols + dc < W)
        u = (rows * W + cols)[ok]
        v = u + dr * W + dc
        e, _ = rwalk(np.full(u.size, run[k]), z[v] - z[u], 0.5, 100.0)
        us.append(u)
        vs.append(v)
        ws.append(e)
    us, vs, ws = (np.concatenate(a) for a in (us, vs, ws))
    assert np.all(ws > 0)  # csgraph drops explicit zeros
    m = csr_matrix((ws, (us, vs)), shape=(H * W, H * W))
    return dijkstra(m.T.tocsr() if reverse else m, indices=source)


@pytest.mark.parametrize("objective", ["energy", "time"])
@pytest.mark.parametrize("connectivity", [8, 16])
@pytest.mark.parametrize("dem", ["hills", "ramp"])
def test_rwalk_cost_surface_equals_scipy_dijkstra_on_exact_edge_costs(request, dem, objective, connectivity):
    hills = request.getfixturevalue(dem)
    g = prepare(hills, edge_cost=rwalk, objective=objective, connectivity=connectivity)
    W = hills.shape[1]
    source = 20 * W + 3
    for reverse in (False, True):
        ours = g.search(source, reverse=reverse).cost.ravel()
        want = scipy_costs(hills, g.nbr.offsets, g.nbr.run, source, reverse=reverse)
        assert np.all(np.isfinite(ours)) and np.all(np.isfinite(want))
        np.testing.assert_allclose(ours, want, rtol=1e-9, atol=0)


def test_sampled_curves_would_miss_the_jump(ramp):
    """The old way (the cost sampled every 1e-4 of grade and interpolated) is what the exact tables replace: on
    the same graph it comes out percent-level too high on a share of the cells."""
    from hexcot.planner import graph as gr

    hills = ramp
    g = prepare(hills, edge_cost=rwalk, objective="time")
    sampled = gr._assemble(
        g.terrain, g.robot, g.nbr, g.classes, g.surfaces, g.curves, "time", None, g.clear, g.edge_cost, g.grad
    )
    source = 20 * hills.shape[1] + 3
    want = scipy_costs(hills, g.nbr.offsets, g.nbr.run, source)
    rel = (sampled.search(source).cost.ravel() - want) / np.where(want > 0, want, 1.0)
    assert rel.max() > 0.1 and (rel > 1e-9).mean() > 0.3, (rel.max(), (rel > 1e-9).mean())
    np.testing.assert_allclose(g.search(source).cost.ravel(), want, rtol=1e-9)


def test_route_totals_are_the_exact_edge_costs(hills):
    route = plan_route(hills, Cell(2, 3), Cell(37, 35), edge_cost=rwalk, objective="time")
    cells = route.cells
    z = hills.heights[cells[:, 0], cells[:, 1]]
    run = np.hypot(np.diff(cells[:, 0]), np.diff(cells[:, 1])) * 1.0
    e, _ = rwalk(run, np.diff(z), 0.5, 100.0)
    assert route.duration_s == pytest.approx(e.sum(), rel=1e-12)
    assert route.energy_j == pytest.approx(e.sum(), rel=1e-12)
    g = prepare(hills, edge_cost=rwalk, objective="time")
    res = g.search(2 * hills.shape[1] + 3)
    assert res.cost[37, 35] == pytest.approx(route.duration_s, rel=1e-12)


def test_an_edge_across_two_surfaces_is_priced_in_its_parts():
    """A knight move across a class boundary: each part is its share of the length on its own surface."""

    def per_mu(run, rise, mu, k_s):
        e = np.asarray(run, dtype=float) * np.asarray(mu, dtype=float) + 0 * np.asarray(rise, dtype=float)
        return e, e

    classes = np.zeros((3, 3), dtype=np.int64)
    classes[:, 1:] = 1  # col 0 on mu 0.2, cols 1.. on mu 0.8
    legend = {0: {"mu": 0.2, "k_s": 100.0, "name": "a"}, 1: {"mu": 0.8, "k_s": 100.0, "name": "b"}}
    t = Terrain(np.zeros((3, 3)), 1.0, classes=classes, legend=legend)
    g = prepare(t, edge_cost=per_mu, objective="time", connectivity=16)
    res = g.search(0)  # from (0, 0)
    # (0, 0) -> (1, 2): run sqrt(5); the segment from the centre of (0, 0) leaves col 0 after a quarter of it
    assert res.cost[1, 2] == pytest.approx(np.sqrt(5) * (0.25 * 0.2 + 0.75 * 0.8), rel=1e-12)
    assert res.cost[0, 1] == pytest.approx(0.5 * 0.2 + 0.5 * 0.8, rel=1e-12)


def test_a_cost_below_gravity_on_a_climb_is_refused_naming_the_climb():
    """The issue: a cost under m g dz uphill was refused 'on a descent'. The message now names the grade."""
    heavy = RobotParams(mass=3.0)  # m g = 29.4 N: r.walk's 6 s per metre of climb is below it

    t = Terrain(np.add.outer(np.zeros(8), np.arange(8) * 0.5), 1.0)  # a ramp rising east, grade 0.5
    with pytest.raises(PlannerError, match=r"on a climb \(grade \+.*robot mass 3 kg") as exc:
        prepare(t, edge_cost=rwalk, robot=heavy)
    assert "descent" not in str(exc.value)
    assert heavy.mass * G > B


def test_a_cost_may_ask_to_be_sampled_instead(ramp):
    """``sampled = True``: the old, fast way (curves on a grade grid), kept for functions too slow per edge."""

    class Sampled:
        sampled = True

        def __call__(self, run, rise, mu, k_s):
            return rwalk(run, rise, mu, k_s)

    g = prepare(ramp, edge_cost=Sampled(), objective="time")
    assert g.exact is None and not g.tables
    source = 20 * ramp.shape[1] + 3
    want = scipy_costs(ramp, g.nbr.offsets, g.nbr.run, source)
    assert (g.search(source).cost.ravel() > want * (1 + 1e-3)).any()  # the jump smoothed over a sample step


def _scalar_price(f, nb, z, cls, mus, kss, u, k, W, reverse):
    """One edge's exact price by the rule, one scalar at a time: the pieces of each class summed (share 1 when
    the edge lies on one class), each class's part priced on its own surface, the parts summed in piece order."""
    dr, dc = (int(v) for v in nb.offsets[k])
    v = u + dr * W + dc
    rise = (z[u] - z[v]) if reverse else (z[v] - z[u])
    run = float(nb.run[k])
    n = int(nb.n_cells[k])
    pieces = [(int(cls[u + int(r) * W + int(c)]), float(nb.share[k, j])) for j, (r, c) in enumerate(nb.cells[k][:n])]
    pieces = [(c, s) for c, s in pieces if s > 0]
    whole = len({c for c, _ in pieces}) == 1
    energy = time = 0.0
    seen = []
    for c, _ in pieces:
        if c in seen:
            continue
        seen.append(c)
        s = 1.0 if whole else sum(sh for cc, sh in pieces if cc == c)
        e, t = f(np.array([s * run]), np.array([s * rise]), np.array([mus[c]]), np.array([kss[c]]))
        energy += float(e[0])
        time += float(t[0])
    return energy, time


@pytest.mark.parametrize("reverse", [False, True])
def test_every_edge_on_a_class_layer_is_priced_by_the_rule_bit_for_bit(reverse):
    # 5 classes in noisy blobs (many edges cross two or three), 16-connected: the batched pricing (whole edges in
    # one call, split ones piece by piece) gives every edge the scalar rule's number exactly.
    def f(run, rise, mu, k_s):
        run, rise, mu, k_s = (np.asarray(a, dtype=float) for a in (run, rise, mu, k_s))
        e = run * mu + np.abs(rise) * np.sqrt(k_s) * 1e-2 + rise**2
        return e, e / (0.1 + mu)

    rng = np.random.default_rng(4)
    n = 14
    classes = (np.add.outer(np.arange(n), np.arange(n)) // 5 + (rng.random((n, n)) < 0.2)) % 5
    legend = {c: {"mu": 0.3 + 0.1 * c, "k_s": 100.0 * (c + 1), "name": f"c{c}"} for c in range(5)}
    t = Terrain(rng.normal(0, 0.05, (n, n)), 0.5, classes=classes.astype(np.int64), legend=legend)
    g = prepare(t, edge_cost=f, objective="time", connectivity=16)
    exact = g.exact
    energy, time = exact.costs(reverse)
    nb, K = exact.nbr, exact.nbr.offsets.shape[0]
    z, cls = t.heights.ravel(), exact.classes.ravel()
    mus = [s.mu for s in exact.surfaces]
    kss = [s.k_s for s in exact.surfaces]
    split = 0
    for k in range(K):
        us, _ = exact._moves(k)
        for u in us:
            want = _scalar_price(f, nb, z, cls, mus, kss, int(u), k, n, reverse)
            assert (energy[u * K + k], time[u * K + k]) == want, (u, k)
        rel = nb.cells[k][: int(nb.n_cells[k])]
        pc = cls[us[:, None] + rel[:, 0] * n + rel[:, 1]][:, nb.share[k][: int(nb.n_cells[k])] > 0]
        split += int(np.sum(np.any(pc != pc[:, :1], axis=1)))
    assert split > 300  # the split path is exercised, not only whole edges
