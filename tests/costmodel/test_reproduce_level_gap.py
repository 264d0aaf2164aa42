"""costmodel.reproduce.level_gap: claim 7's level-ground gap against the values the paper does not give
(docs/reproduction.md section 7). A few variants on a coarse grid; the full study runs in ``hexcot reproduce``."""

import math

import pytest

from hexcot.costmodel.params import PAPER_MODE, RobotParams, Surface
from hexcot.costmodel.reproduce.level_gap import PAPER_LIKE_GAP, VARIANTS, RigidRuns, axial_stiffness, variant_row

STEP, TOL = 0.05, 2e-3  # the quick reproduction's crossover grid and bisection tolerance


def _variant(parameter: str, value: str):
    return next(v for v in VARIANTS if v.parameter == parameter and v.value == value)


@pytest.fixture(scope="module")
def rows():
    rigid = RigidRuns(RobotParams(**PAPER_MODE), Surface())
    names = {
        "default": ("the reproduction's robot", "defaults"),
        "hips": ("hip spacing [m]", "0.02"),
        "track": ("hip track w [m]", "0.08"),
        "stiff": ("k_l / k_s [N/m]", "300 / 1000"),
    }
    return {k: variant_row(_variant(*v), rigid, STEP, TOL) for k, v in names.items()}


def test_default_gap_is_half_the_rigid_cot_and_not_paper_like(rows):
    d = rows["default"]
    assert d["rel"]["0"] == pytest.approx(-0.511, abs=0.01)  # docs/reproduction.md claim 7: -51.1 %
    assert d["rel"]["0.2"] == pytest.approx(-0.120, abs=0.01)
    assert d["rel"]["0.375"] > 0.5 and 0.2 < d["crossover"] < 0.3
    assert d["k_axial_n_per_m"] == pytest.approx(50.0)
    assert not d["paper_like"]


def test_hip_positions_do_not_move_the_gap_with_the_heading_held(rows):
    d = rows["default"]
    for key in ("hips", "track"):
        for s in ("0", "0.2", "0.375"):
            assert rows[key]["rel"][s] == pytest.approx(d["rel"][s], abs=1e-9), (key, s)


def test_stiffer_axial_series_spring_closes_the_level_gap_to_slightly_lower(rows):
    # k_l 300 on k_s 1000 (k_a 231 N/m, 4.6 x the paper's): the paper's "slightly lower, then substantially
    # higher", at the cost of an elastic share far below the paper's 15 % (claim 5).
    s, d = rows["stiff"], rows["default"]
    assert s["k_axial_n_per_m"] == pytest.approx(axial_stiffness(300.0, 1000.0))
    assert s["rel"]["0"] == pytest.approx(-0.122, abs=0.015)
    assert PAPER_LIKE_GAP[0] <= s["rel"]["0"] <= PAPER_LIKE_GAP[1]
    assert s["rel"]["0.375"] > 0.5 and math.isfinite(s["crossover"]) and s["crossover"] < d["crossover"]
    assert s["paper_like"]
    assert s["stick_0"] < d["stick_0"]  # the feet stick less: closer to the rigid foot's sliding
    assert s["elastic_fraction_0"] < 0.07 < 0.1 < d["elastic_fraction_0"]
