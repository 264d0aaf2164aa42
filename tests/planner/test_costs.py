"""planner.costs: the 2-D cost curves the search interpolates (along-path grade x cross-slope grade) reproduce
the COT table on the plane under an edge, as the module docstring says: closely on the fall line and in the
normal operating region, and within the table's own steep rise next to the critical incline."""

import math

import numpy as np
import pytest

from hexcot.costmodel.params import G, Surface
from hexcot.costmodel.table import TableGrid, build_table
from hexcot.planner import Terrain, prepare
from hexcot.planner.costs import TableEdgeCost
from hexcot.planner.graph import _sample, default_table


def exact_and_sampled(surface, along, cross):
    table = default_table()
    graph = prepare(Terrain(np.zeros((4, 4)), 1.0), surface=surface)
    curves, m = graph.curves, graph.robot.mass
    incline, course = np.arctan(np.hypot(along, cross)), np.arctan2(np.abs(cross), along)
    exact = np.asarray(table.cot(incline, course, surface.mu, surface.k_s)) * m * G * np.hypot(1.0, along)
    got = curves.lookup(curves.energy, np.zeros(along.size, dtype=int), along, cross)
    flat = table.cot(0.0, surface.mu, surface.k_s) * m * G  # J per metre on level ground
    return exact, got, flat, incline, course


@pytest.mark.parametrize("surface", [Surface(0.5, 100.0), Surface(0.8, 1e4), Surface(0.3, 50.0)])
def test_on_the_fall_line_the_curves_are_the_table(surface):
    along = np.random.default_rng(0).uniform(-0.6, 0.6, 20000)
    exact, got, flat, incline, course = exact_and_sampled(surface, along, np.zeros_like(along))
    both = np.isfinite(exact) & np.isfinite(got)
    assert both.sum() > 0.3 * along.size  # mu 0.3 is impassable beyond ~0.2 rad either way
    table = default_table()
    limits = [table.critical_incline(c, surface.mu, surface.k_s) for c in (0.0, math.pi)]  # up and down
    kinks = np.tan(np.append(table.inclines, limits))
    near = np.min(np.abs(np.abs(along)[:, None] - kinks[None, :]), axis=1) < 1.01 * 5e-4
    err = np.abs(np.where(both, got, 0.0) - np.where(both, exact, 0.0))
    # Away from a kink of the table (its nodes every 0.02 rad, the critical slope) the curves' chords over the
    # 5e-4 grade step follow the table's reading, which is rational between its nodes (power over speed, rectified
    # downhill): within 1e-3 of max(exact, level ground) more than 0.01 rad below the limits (measured 1e-5 to
    # 2.3e-4 over these surfaces), and within 1 % where the COT soars in the last 0.01 rad (measured 0.1-0.4 %).
    far = both & ~near
    lim = np.tan(np.array(limits) - 0.01)
    calm = far & np.where(along >= 0, along < lim[0], -along < lim[1])
    assert np.all(err[calm] <= 1e-3 * np.maximum(exact[calm], flat))
    assert np.all(err[far] <= 1e-2 * np.maximum(exact[far], flat))
    assert np.all(near[np.isfinite(exact) != np.isfinite(got)])  # impassable agrees, but at the very limit


@pytest.mark.parametrize("surface", [Surface(0.5, 100.0), Surface(0.8, 1e4), Surface(0.3, 50.0)])
def test_across_the_slope_the_curves_follow_the_table_where_the_robot_walks_normally(surface):
    rng = np.random.default_rng(1)
    along, cross = rng.uniform(-0.6, 0.6, 40000), rng.uniform(0.0, 0.6, 40000)
    exact, got, flat, incline, course = exact_and_sampled(surface, along, cross)
    # Where walking costs less than three times level ground, the bilinear curves (steps 5e-4 x 0.01) are
    # within 0.5 % of the level cost at the median and 12 % at the 99th percentile (measured 3e-5 .. 1e-4 and
    # 0.2 .. 9 % over these surfaces). Next to the critical incline the table's COT soars (to 30x level ground
    # within 0.01 rad) and the curves blur that rise; those edges are ones a route avoids anyway.
    normal = np.isfinite(exact) & np.isfinite(got) & (exact < 3 * flat)
    rel = np.abs(got[normal] - exact[normal]) / flat
    assert np.median(rel) < 5e-3 and np.percentile(rel, 99) < 0.12
    # Impassable agrees except within a sample step of a feasibility boundary.
    differ = np.isfinite(exact) != np.isfinite(got)
    assert differ.mean() < 0.01
    # A traverse costs more than the same grade on the fall line.
    for a in (0.0, 0.1):
        on_line = exact_and_sampled(surface, np.array([a]), np.array([0.0]))[1][0]
        across = exact_and_sampled(surface, np.array([a]), np.array([0.15]))[1][0]
        assert across > on_line or not math.isfinite(across)


class _Unbounded(TableEdgeCost):
    max_incline = None  # hides the bound: sampling evaluates every plane


@pytest.mark.parametrize("regen", [False, True])
def test_sampling_only_the_walkable_planes_gives_the_same_curves(regen):
    table = default_table()
    surfaces = [Surface(0.5, 100.0), Surface(0.3, 50.0), Surface(0.8, 1e4)]
    bounded = TableEdgeCost(table, table.robot, regen=regen)
    # between the steepest climb (0.41 rad on mu 0.5) and the standing limit atan(mu) = 0.46 (downhill, 0.458)
    assert table.critical_slope(0.5, 100.0) < bounded.max_incline(0.5, 100.0) <= math.atan(0.5)
    full = _sample(_Unbounded(table, table.robot, regen=regen), surfaces, bounded.max_grade, regen)
    fast = _sample(bounded, surfaces, bounded.max_grade, regen)  # regen: through the graph's shifted cost
    assert np.array_equal(fast.energy, full.energy) and np.array_equal(fast.time, full.time)
    # and the bound is one: nothing walkable lies beyond it, and the skipped share is large
    along, cross = np.meshgrid(fast.grade0 + fast.step * np.arange(fast.energy.shape[1]),
                               fast.cross_step * np.arange(fast.energy.shape[2]), indexing="ij")  # fmt: skip
    for c, s in enumerate(surfaces):
        walkable = np.isfinite(full.energy[c])
        assert np.arctan(np.hypot(along, cross))[walkable].max() <= bounded.max_incline(s.mu, s.k_s) + 1e-12
        assert walkable.mean() < (0.5 if s.mu <= 0.5 else 0.8)


def test_the_energy_floor_is_the_work_against_gravity_and_idle_on_the_shipped_table():
    table = default_table()
    cost = TableEdgeCost(table, table.robot)
    rng = np.random.default_rng(3)
    rise, cross = rng.uniform(-0.5, 0.5, 20000), rng.uniform(0, 0.5, 20000)
    m_g = table.robot.mass * G
    raw = np.asarray(table.cot(*cost.plane(1.0, rise, cross), 0.5, 100.0)) * m_g * np.hypot(1.0, rise)
    ok = np.isfinite(raw)
    assert np.all(raw[ok] >= m_g * rise[ok])  # the shipped table never needs the floor
    energy, _ = cost(1.0, rise, 0.5, 100.0, cross=cross)
    np.testing.assert_allclose(energy[ok], raw[ok], rtol=1e-14)  # the floor is idle: the same numbers
    # A coarse table's chords can cut below m g sin(incline) d between its points; the floor keeps the bound.
    coarse = build_table(table.robot, TableGrid(inclines=(0.0, 0.2, 0.4), courses=(0.0, math.pi / 2, math.pi),
                                                mus=(0.3, 0.5, 0.8), kss=(50.0, 100.0, 1e3)))  # fmt: skip
    cc = TableEdgeCost(coarse, coarse.robot)
    e, _ = cc(1.0, rise, 0.5, 100.0, cross=cross)
    fin = np.isfinite(e)
    assert np.all(e[fin] >= m_g * rise[fin])
    prepare(Terrain(np.zeros((4, 4)), 0.05), table=coarse)  # would refuse a cost below m g dz


def test_an_edge_costs_optional_attributes_are_read_in_one_place_with_their_defaults():
    from hexcot.planner.costs import DEFAULT_MAX_GRADE, EdgeCostTraits, traits_of

    def plain(run, rise, mu, k_s):
        return run + 0 * rise, run

    assert traits_of(plain) == EdgeCostTraits() and EdgeCostTraits().max_grade == DEFAULT_MAX_GRADE == math.tan(1.2)
    plain.sampled = True  # type: ignore[attr-defined]
    plain.max_grade = 0.5  # type: ignore[attr-defined]
    plain.max_incline = lambda mu, k_s: 0.1  # type: ignore[attr-defined]  # counts only for an anisotropic cost
    assert traits_of(plain) == EdgeCostTraits(sampled=True, max_grade=0.5)
    table_cost = TableEdgeCost(default_table(), default_table().robot)
    traits = traits_of(table_cost)
    assert traits.anisotropic and not traits.sampled and traits.max_grade == table_cost.max_grade
    assert traits.max_incline is not None and traits.max_incline(0.5, 100.0) == table_cost.max_incline(0.5, 100.0)
