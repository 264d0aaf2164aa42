"""The electrical model: the chain from the legs' work to the battery, its checks and its JSON."""

import pytest

from hexcot.costmodel import ROBOT_PRESETS, ElectricalModel, Motor, ParameterError
from hexcot.costmodel.catalog import RobotCatalog, parse_robot_json


def test_the_chain_adds_drivetrain_losses_copper_and_electronics():
    motor = Motor(resistance_ohm=4.0, torque_constant_nm_per_a=2e-3, gear_ratio=20.0, gearbox_efficiency=0.8)
    m = ElectricalModel(idle_power_w=0.1, motor=motor, regen_efficiency=0.25)
    assert m.copper_factor == pytest.approx(4.0 / (20.0 * 0.8 * 2e-3) ** 2, rel=1e-15)
    # 2 J of positive leg work, 0.4 J braking, 1e-4 N^2 m^2 s of torque squared, 10 s on
    expect = 2.0 / 0.8 - 0.25 * 0.4 + m.copper_factor * 1e-4 + 0.1 * 10.0
    assert m.battery_j(2.0, 10.0, legs_neg_j=0.4, torque_sq=1e-4) == pytest.approx(expect, rel=1e-15)
    assert ElectricalModel().battery_j(2.0, 10.0) == 2.0  # no losses, no electronics: the legs' work
    assert ElectricalModel(efficiency=0.5).regen_fraction == 0.5  # braking returns through the same drivetrain


def test_json_round_trip_keeps_every_value_and_its_provenance():
    m = ROBOT_PRESETS["paper-30g-dc"].electrical
    assert m is not None and m.motor is not None
    again = ElectricalModel.from_dict(m.to_dict())
    assert again == m and again.provenance == m.provenance
    assert set(dict(m.provenance)) >= {"idle_power_w", "motor.resistance_ohm", "motor.torque_constant_nm_per_a"}
    scalar = ElectricalModel.from_dict({"idle_power_w": 0.2, "efficiency": 0.6})
    assert scalar.to_dict() == {"idle_power_w": 0.2, "efficiency": 0.6}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"idle_power_w": -0.1}, r"'idle_power_w' must be finite and >= 0 and <= 10000 \[W\]: -0.1"),
        ({"efficiency": 1.5}, r"'efficiency' must be finite and > 0 and <= 1: 1.5"),
        ({"efficiency": 0.5, "motor": {"resistance_ohm": 1, "torque_constant_nm_per_a": 1e-3}}, "not both"),
        ({"motor": {"resistance_ohm": 1}}, r"'motor.torque_constant_nm_per_a' is required"),
        ({"motor": {"resistance_ohm": 1, "torque_constant_nm_per_a": 1e-3, "shared_by": "wheel"}}, "shared_by"),
        ({"idle_power": 1}, r"unknown field\(s\) in 'electrical': \['idle_power'\]"),
        ({"provenance": {"mass": "scale"}}, r"names unknown field\(s\): \['mass'\]"),
    ],
)
def test_bad_values_are_refused_by_name(data, message):
    with pytest.raises(ParameterError, match=message):
        ElectricalModel.from_dict(data)


def test_a_robot_file_with_only_electrical_keeps_the_paper_s_mechanics_and_table(tmp_path):
    params, model, name, _ = parse_robot_json({"electrical": {"idle_power_w": 0.3}})
    assert params == ROBOT_PRESETS["paper-30g"].params and model == ElectricalModel(0.3) and name is None
    cat = RobotCatalog(tmp_path)
    robot = cat.add("field", params, electrical=model)
    assert cat.get("field").electrical == model
    assert cat.is_bundled(robot)  # the electrical part is not in the table's key: the shipped table
    with pytest.raises(Exception, match="taken"):
        cat.add("field", params, electrical=ElectricalModel(0.4))
