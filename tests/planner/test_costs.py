"""planner.costs: the sampled cost curves the search interpolates reproduce the COT table as the module
docstring says: to ~1e-9 away from the table's kinks, and within the kink's corner next to them."""

import numpy as np
import pytest

from hexcot.costmodel.params import G, Surface
from hexcot.planner import Terrain, prepare
from hexcot.planner.graph import default_table


@pytest.mark.parametrize("surface", [Surface(0.5, 100.0), Surface(0.8, 1e4), Surface(0.3, 50.0)])
def test_sampled_curves_reproduce_the_table(surface):
    table = default_table()
    graph = prepare(Terrain(np.zeros((4, 4)), 1.0), surface=surface)
    curves = graph.curves
    m = graph.robot.mass
    grades = np.random.default_rng(0).uniform(-0.6, 0.6, 20000)  # rise / run, off the sample grid (step 1e-4)
    lam = np.arctan(grades)
    exact = np.asarray(table.cot(lam, surface.mu, surface.k_s)) * m * G * np.hypot(1.0, grades)  # J per metre run
    got = curves.lookup(curves.energy, np.zeros(grades.size, dtype=int), grades)
    both = np.isfinite(exact) & np.isfinite(got)
    assert both.sum() > 0.3 * grades.size  # mu 0.3 is impassable beyond ~0.2 rad either way
    # The table's COT is piecewise linear in lambda with kinks at its nodes (every 0.02 rad) and ends at the
    # critical slope; atan and hypot are smooth over one sample step.
    kinks = np.tan(np.append(table.slopes, table.critical_slope(surface.mu, surface.k_s)))
    near = np.min(np.abs(grades[:, None] - kinks[None, :]), axis=1) < 1.01 * curves.step
    with np.errstate(invalid="ignore"):  # inf - inf where both are impassable
        err = np.abs(got - exact)
    far = both & ~near
    # Away from a kink: linear interpolation of a smooth function over 1e-4, measured 1.25e-9 relative. Downhill
    # the COT without regeneration reaches 0 (no positive motor work): there the check is absolute.
    assert np.all(err[far] <= 1e-8 * exact[far] + 1e-12)
    # Next to a kink the chord cuts its corner: at most one step times the largest change of slope of the curve.
    e = curves.energy[0]
    ok = np.isfinite(e[:-1]) & np.isfinite(e[1:])
    steepest = np.max(np.abs(e[1:][ok] - e[:-1][ok])) / curves.step  # J/m per unit grade
    assert np.all(err[both & near] <= 2 * curves.step * steepest)
    # Impassable agrees, except within one sample step of the critical slope.
    differ = np.isfinite(exact) != np.isfinite(got)
    assert np.all(near[differ])
