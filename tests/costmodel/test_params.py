"""RobotParams / Surface: the paper's defaults, derived kinematics, and validation messages."""

import math
import re
from pathlib import Path

import pytest

from hexcot.costmodel.compliant import simulate
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import ROBOT_LIMITS, ROBOTS, RobotParams, Surface, normal_loads, robot_preset


def test_defaults_are_the_papers():
    r = RobotParams()
    assert (r.mass, r.k_l, r.k_r, r.leg_length, r.width, r.freq) == (0.03, 100.0, 0.008, 0.02, 0.04, 10.0)
    assert r.alpha_0 == pytest.approx(-math.pi / 6) and r.alpha_step == pytest.approx(math.pi / 3)
    s = Surface()
    assert (s.mu, s.k_s) == (0.5, 100.0)


def test_derived_kinematics():
    r = RobotParams()
    assert r.leg_rate == pytest.approx(2 * 10 * math.pi / 3)
    assert r.step_time == pytest.approx(0.05)
    assert r.step_length == pytest.approx(2 * 0.02 * math.sin(math.pi / 6))  # eq. (2): 0.02 m
    # Two steps of L_step per cycle at 10 Hz is 0.4 m/s; the legs' tip speed is 0.419 m/s (not eq. 3's 0.84).
    assert r.nominal_speed == pytest.approx(0.4189, abs=1e-4)
    assert r.inertia == pytest.approx(0.03 * (0.10**2 + 0.04**2) / 12)


def test_replace_rederives_inertia_and_stiffened_scales_springs():
    r = RobotParams().replace(mass=0.06)
    assert r.inertia == pytest.approx(0.06 * (0.10**2 + 0.04**2) / 12)
    s = RobotParams().stiffened(1000)
    assert (s.k_l, s.k_r) == (1e5, 8.0)


@pytest.mark.parametrize(
    "field, value, rule",
    [
        ("mass", -0.03, ">= 0.001"),
        ("mass", math.nan, ">= 0.001"),
        ("k_l", 0.0, ">= 0.01"),
        ("alpha_step", 0.0, "> 0"),
        ("freq", math.inf, "finite"),
        ("leg_length", True, "number"),
        ("width", "4cm", "number"),
    ],
)
def test_bad_robot_parameters_name_the_field(field, value, rule):
    with pytest.raises(ParameterError, match=rf"'{field}' must .*{rule}"):
        RobotParams(**{field: value})


def test_leg_must_stay_on_its_side():
    with pytest.raises(ParameterError, match="alpha_0"):
        RobotParams(alpha_0=-1.0, alpha_step=3.0)


@pytest.mark.parametrize("field, value", [("mu", 0.0), ("mu", -1.0), ("k_s", math.nan)])
def test_bad_surface(field, value):
    with pytest.raises(ParameterError, match=f"'{field}'"):
        Surface(**{field: value})


def test_presets_and_unknown_name():
    assert robot_preset("paper-30g") == RobotParams()
    with pytest.raises(ParameterError, match="paper-30g"):
        robot_preset("nope")
    assert set(ROBOTS) == {"paper-30g", "heavy-60g", "paper-30g-dc"}
    assert robot_preset("heavy-60g").mass == 2 * RobotParams().mass


@pytest.mark.parametrize(
    "field, value, rule",
    [
        ("mass", 50.0, "<= 5"),  # kilograms typed for grams
        ("leg_length", 2.0, "<= 0.5"),
        ("freq", 1e3, "<= 100"),
        ("k_l", 1e9, "<= 1e"),
        ("hip_spacing", 0.06, "body_length / 2"),  # the front and back hips would lie off the 0.10 m body
    ],
)
def test_absurd_robot_sizes_are_refused_naming_the_field(field, value, rule):
    with pytest.raises(ParameterError, match=rf"'{field}' must .*{re.escape(rule)}"):
        RobotParams(**{field: value})


def test_normal_loads_share_quarter_half_quarter():
    r = RobotParams()
    outer, centre, outer2 = normal_loads(r, 0.3)
    total = r.mass * 9.81 * math.cos(0.3)
    assert (outer, centre, outer2) == pytest.approx((total / 4, total / 2, total / 4))


def test_from_dict_round_trip_and_unknown_key():
    r = RobotParams(freq=12.0)
    assert RobotParams.from_dict(r.to_dict()) == r
    with pytest.raises(ParameterError, match="unknown robot parameter"):
        RobotParams.from_dict({"mass": 0.03, "legs": 8})


def test_surface_presets_are_within_the_table_and_unknown_names_list_the_valid_ones():
    from hexcot.costmodel.params import SURFACES, surface_preset
    from hexcot.costmodel.table import CotTable

    table = CotTable.load()
    for preset in SURFACES.values():
        s = preset.surface
        assert table.mus[0] <= s.mu <= table.mus[-1] and table.kss[0] <= s.k_s <= table.kss[-1]
        assert preset.source
    assert surface_preset("paper") == Surface()
    with pytest.raises(ParameterError, match="concrete"):
        surface_preset("lava")


@pytest.mark.parametrize("field", sorted(ROBOT_LIMITS))
def test_every_limited_field_has_a_lower_bound_at_which_the_robot_still_simulates(field):
    # a value that reaches a division is bounded where it is parsed: 5e-324 kg was a ZeroDivisionError in the
    # simulator (tests/api/test_fuzz.py found it); at the lower bound itself the simulator runs
    low, high, unit = ROBOT_LIMITS[field]
    assert 0 < low < getattr(RobotParams(), field) <= high
    for tiny in (5e-324, 1e-300, low * (1 - 1e-9)):
        with pytest.raises(ParameterError) as exc:
            RobotParams().replace(**{field: tiny})
        assert str(exc.value) == f"'{field}' must be finite and >= {low:g} and <= {high:g} [{unit}]: {tiny!r}"
    changes = {field: low, **({"hip_spacing": low / 2} if field == "body_length" else {})}
    r = simulate(RobotParams().replace(**changes))  # no ZeroDivisionError: a verdict, feasible or not
    assert r.feasible in (True, False) and (math.isfinite(r.cot) or not r.feasible)


def test_the_limits_are_those_docs_model_md_states():
    text = " ".join((Path(__file__).resolve().parents[2] / "docs" / "model.md").read_text().split())
    for field, (low, high, unit) in ROBOT_LIMITS.items():
        assert f"{field} {low:g}..{high:g} {unit}" in text, field
