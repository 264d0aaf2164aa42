"""Per-cell surface layers (issue 14): the fast sampling of many surface classes is the per-surface sampling bit
for bit, the distinct (mu, k_s) pairs are numpy's row-unique, a continuous layer plans as the same terrain given
as a class map, and the class cap says what it refuses."""

import numpy as np
import pytest

from hexcot.costmodel.params import Surface
from hexcot.planner import Cell, PlannerError, Terrain, prepare
from hexcot.planner._sampling import reweighted_min
from hexcot.planner.costs import MAX_CLASSES, TableEdgeCost, _distinct_pairs, sample_curves, surface_classes
from hexcot.planner.graph import _NumpyChecks, default_table


class _PerSurface(TableEdgeCost):
    """The table's cost, sampled the direct way: a subclass is called per surface on its walkable planes."""


def _bits(a):
    return np.ascontiguousarray(a).view(np.int64)


@pytest.mark.parametrize(
    "surfaces",
    [
        [Surface(0.5, 100.0), Surface(0.8, 1e4)],  # two (one surface keeps the per-surface path)
        [Surface(0.3, 50.0), Surface(0.55, 300.0), Surface(1.0, 1e4), Surface(1.2, 1e5), Surface(0.1, 20.0)],
        [Surface(round(m, 2), 100.0) for m in np.linspace(0.3, 1.0, 36)],  # a rounded mu layer's classes
        [Surface(float(m), float(k)) for m, k in np.random.default_rng(1).uniform([0.1, 20.0], [1.2, 2e4], (8, 2))],
    ],
)
def test_the_fast_sampling_is_the_per_surface_sampling_bit_for_bit(surfaces):
    table = default_table()
    fast = sample_curves(TableEdgeCost(table, table.robot), surfaces, TableEdgeCost(table, table.robot).max_grade)
    slow = sample_curves(_PerSurface(table, table.robot), surfaces, _PerSurface(table, table.robot).max_grade)
    assert fast.energy.shape == slow.energy.shape == (len(surfaces), 2737, 69)
    assert (fast.grade0, fast.step, fast.cross_step, fast.surfaces) == (
        slow.grade0,
        slow.step,
        slow.cross_step,
        slow.surfaces,
    )
    assert np.array_equal(_bits(fast.energy), _bits(slow.energy))
    assert np.array_equal(_bits(fast.time), _bits(slow.time))
    # walkable and impassable planes both present, inf in the same places in energy and time
    finite = np.isfinite(fast.energy)
    assert 0.1 < finite.mean() < 0.8 and np.array_equal(finite, np.isfinite(fast.time))
    assert not fast.energy.flags.writeable and not fast.time.flags.writeable


def test_a_regenerating_table_cost_is_refused_alike_by_both_samplings():
    # Sampling needs costs >= 0: with regeneration the table's cost is negative on steep descents; the graph
    # shifts it by m g rise first (planner.graph._sample_signed). Unshifted, both ways refuse it the same way.
    table = default_table()
    for cost in (TableEdgeCost(table, table.robot, regen=True), _PerSurface(table, table.robot, regen=True)):
        with pytest.raises(PlannerError, match="returned a negative cost"):
            sample_curves(cost, [Surface(0.5, 100.0)], cost.max_grade)


@pytest.mark.parametrize("n_mu, n_ks", [(7, 3), (5000, 4000)])  # few codes (a table of keys) and many (a sort)
def test_distinct_pairs_are_numpys_unique_rows(n_mu, n_ks):
    rng = np.random.default_rng(2)
    mu = rng.choice(rng.uniform(0.1, 1.2, n_mu), 20000)
    ks = rng.choice(rng.uniform(20.0, 1e4, n_ks), 20000)
    umu, uks, inv = _distinct_pairs(mu, ks)
    rows, want_inv = np.unique(np.stack([mu, ks], axis=-1), axis=0, return_inverse=True)
    assert np.array_equal(umu, rows[:, 0]) and np.array_equal(uks, rows[:, 1])
    assert np.array_equal(inv, want_inv.ravel())
    assert np.array_equal(umu[inv], mu) and np.array_equal(uks[inv], ks)


def _rolling(n=40, seed=0):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:n, 0:n] * 0.05
    h = 0.25 * np.sin(x * 1.3) * np.cos(y * 0.9) + 0.01 * rng.normal(size=(n, n))
    h[5, 7] = np.nan
    return h


def test_a_continuous_layer_plans_as_the_same_terrain_given_as_a_class_map():
    # mu rounded to 0.01 (a continuous layer: 71 classes from its distinct pairs) against a class map whose legend
    # holds the same values: the same curves, so the same costs everywhere and the same route, to the bit.
    n = 40
    rng = np.random.default_rng(4)
    mu = np.round(rng.uniform(0.3, 1.0, (n, n)), 2)
    ks = np.where(rng.random((n, n)) < 0.5, 100.0, 730.0)
    h = _rolling(n)
    layer = Terrain(h, 0.05, mu=mu, k_s=ks)
    pairs = sorted({(float(a), float(b)) for a, b in zip(mu.ravel(), ks.ravel(), strict=True)})
    code = {p: i * 3 + 1 for i, p in enumerate(pairs)}  # class codes that are not the class indices
    classes = np.array([code[(float(a), float(b))] for a, b in zip(mu.ravel(), ks.ravel(), strict=True)]).reshape(n, n)
    legend = {c: {"mu": p[0], "k_s": p[1]} for p, c in code.items()}
    by_class = Terrain(h, 0.05, classes=classes, legend=legend)
    g_layer, g_class = prepare(layer), prepare(by_class)
    assert 100 < len(g_layer.surfaces) == len(g_class.surfaces) == len(pairs)
    assert np.array_equal(g_layer.classes, g_class.classes)  # both in (mu, k_s) order
    a, b = g_layer.search(0), g_class.search(0)
    reached = np.isfinite(a.cost)
    assert reached.mean() > 0.9 and np.array_equal(reached, np.isfinite(b.cost))
    assert np.array_equal(a.cost[reached], b.cost[reached])
    ra, rb = g_layer.route(Cell(0, 0), Cell(n - 1, n - 1)), g_class.route(Cell(0, 0), Cell(n - 1, n - 1))
    assert ra.energy_j == rb.energy_j > 0 and ra.duration_s == rb.duration_s
    # and the route is the one a uniform mu would not give: the layer matters
    uniform = prepare(Terrain(h, 0.05), surface=Surface(0.5, 100.0)).route(Cell(0, 0), Cell(n - 1, n - 1))
    assert abs(uniform.energy_j / ra.energy_j - 1) > 0.01


def test_the_class_cap_names_the_count_and_the_way_out():
    n = 65  # 4225 cells, each its own mu: 129 pairs more than the cap allows
    mu = 0.3 + 0.6 * np.arange(n * n).reshape(n, n) / (n * n)
    t = Terrain(np.zeros((n, n)), 0.05, mu=mu, k_s=np.full((n, n), 100.0))
    with pytest.raises(PlannerError, match=f"terrain has {n * n} distinct \\(mu, k_s\\) pairs; at most {MAX_CLASSES}"):
        surface_classes(t, None, Surface())
    with pytest.raises(PlannerError, match="use a class map with a legend"):
        prepare(t)
    mu[:, :] = np.round(mu, 1)  # rounded: 7 classes, planned
    cls, surfaces = surface_classes(Terrain(np.zeros((n, n)), 0.05, mu=mu, k_s=np.full((n, n), 100.0)), None, Surface())
    assert [s.mu for s in surfaces] == [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9] and cls.max() == 6


def test_the_compiled_check_of_the_weights_is_numpys():
    rng = np.random.default_rng(5)
    w = rng.uniform(-0.01, 2.0, (3, 50, 4))
    w[rng.random(w.shape) < 0.3] = np.inf
    grades = np.linspace(-0.5, 0.5, 50)
    worst, c, i, j, nonneg = reweighted_min(w, grades, 0.29)
    r = w - 0.29 * grades[None, :, None]
    finite = np.isfinite(r)
    assert worst == r[finite].min() and (c, i, j) == np.unravel_index(np.argmin(np.where(finite, r, np.inf)), r.shape)
    assert nonneg is False and reweighted_min(np.abs(w), grades, 0.29)[4] is True
    assert reweighted_min(np.full((1, 3, 1), np.inf), grades[:3], 0.29)[0] == 0.0
    assert _NumpyChecks.reweighted_min(w, grades, 0.29) == reweighted_min(w, grades, 0.29)  # the one-surface path
