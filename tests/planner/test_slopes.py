"""planner.slopes: Horn's gradient (GDAL's stencil) with nodata- and edge-aware differences, inclinations, and
the share of ground too steep to stand on."""

import math

import numpy as np
import pytest

from hexcot.planner import Terrain, load_terrain, sample_path
from hexcot.planner.slopes import horn_gradient, inclination, slope_summary


def plane(a, b, shape=(10, 12), cell=(2.0, 1.5)):
    """z = a x + b y (x east, y north; row 0 is the north edge)."""
    rows, cols = shape
    z = np.fromfunction(lambda r, c: a * c * cell[0] + b * (rows - 1 - r) * cell[1], shape)
    return z, cell


def test_a_plane_has_its_gradient_on_every_passable_cell_even_at_edges_and_holes():
    z, cell = plane(0.3, -0.1)
    z[4:6, 4:7] = np.nan  # a hole
    z[0, 0] = np.nan  # a missing corner
    gx, gy = horn_gradient(Terrain(z, cell))
    ok = np.isfinite(z)
    np.testing.assert_allclose(gx[ok], 0.3, atol=1e-12)
    np.testing.assert_allclose(gy[ok], -0.1, atol=1e-12)
    assert np.all(np.isnan(gx[~ok]))
    np.testing.assert_allclose(inclination(Terrain(z, cell))[ok], math.atan(math.hypot(0.3, 0.1)), atol=1e-12)


def test_interior_cells_follow_horns_formula_exactly():
    z = np.random.default_rng(0).normal(size=(20, 25))
    gx, gy = horn_gradient(Terrain(z, (1.0, 2.0)))
    a, b, c = z[:-2, :-2], z[:-2, 1:-1], z[:-2, 2:]
    d, f = z[1:-1, :-2], z[1:-1, 2:]
    g, h, i = z[2:, :-2], z[2:, 1:-1], z[2:, 2:]
    np.testing.assert_allclose(gx[1:-1, 1:-1], ((c + 2 * f + i) - (a + 2 * d + g)) / (8 * 1.0), atol=1e-12)
    np.testing.assert_allclose(gy[1:-1, 1:-1], ((a + 2 * b + c) - (g + 2 * h + i)) / (8 * 2.0), atol=1e-12)


def test_an_isolated_cell_is_level_and_a_lone_row_has_its_slope():
    z = np.full((5, 5), np.nan)
    z[2, 2] = 1.0
    gx, gy = horn_gradient(Terrain(z, 1.0))
    assert gx[2, 2] == 0.0 and gy[2, 2] == 0.0
    z[2, :] = [0.0, 0.5, 1.0, 1.5, 2.0]
    gx, gy = horn_gradient(Terrain(z, 1.0))
    np.testing.assert_allclose(gx[2], 0.5)
    np.testing.assert_allclose(gy[2], 0.0)


def test_the_cones_flanks_are_too_steep_to_stand_on_for_mu_half():
    cone = load_terrain(sample_path("cone_hill"))
    s = slope_summary(cone, 0.5)
    assert s.max_rad == pytest.approx(0.588, abs=0.005)  # the flanks, as the sample was made (docs/planner.md)
    assert s.max_rad > math.atan(0.5) and s.too_steep_to_stand_fraction > 0.4
    assert slope_summary(cone, 0.7).too_steep_to_stand_fraction == 0.0  # atan(0.7) = 0.61 rad > the flanks
    # Per-cell friction: only the low-friction half counts.
    mu = np.where(np.arange(cone.shape[1])[None, :] < cone.shape[1] // 2, 0.5, 1.0) * np.ones(cone.shape)
    half = slope_summary(cone, mu).too_steep_to_stand_fraction
    assert 0 < half < s.too_steep_to_stand_fraction
