"""The battery's side in the planner: what the battery pays per edge (legs / eta + copper + idle power x time),
the "battery" objective, and every budget spent in it when the robot has an electrical model."""

import math

import numpy as np
import pytest

from hexcot.costmodel import CotTable, ElectricalModel, Motor
from hexcot.costmodel.params import G
from hexcot.planner import Battery, BudgetError, Cell, Terrain, load_terrain, plan_mission, prepare

MU, KS = 0.5, 100.0  # the planner's default surface
START, GOAL = (0.25, 3.0), (5.5, 3.0)  # across the switchback hill


@pytest.fixture(scope="module")
def table():
    return CotTable.load()


@pytest.fixture(scope="module")
def hill():
    return load_terrain("switchback_hill")


@pytest.fixture(scope="module")
def flat():
    return Terrain(np.zeros((5, 61)), cell_size=0.5)


def test_on_flat_ground_the_battery_pays_cot_m_g_d_over_eta_plus_idle_power_times_d_over_v(flat, table):
    eta, p_idle = 0.4, 0.15
    g = prepare(flat, connectivity=8, objective="battery", electrical=ElectricalModel(p_idle, efficiency=eta))
    route = g.route(Cell(2, 0), Cell(2, 60), battery=Battery(0.01))
    d = 30.0
    cot, v, m = table.cot(0.0, 0.0, MU, KS), table.speed(0.0, 0.0, MU, KS), table.robot.mass
    assert route.distance_m == pytest.approx(d, rel=1e-12)
    assert route.battery_j == pytest.approx(cot * m * G * d / eta + p_idle * d / v, rel=1e-9)
    assert route.energy_j == pytest.approx(cot * m * G * d, rel=1e-9)  # the legs' work is the paper's
    split = route.energy_split
    assert split.legs_j == route.energy_j
    assert split.electronics_j == pytest.approx(p_idle * d / v, rel=1e-9)
    assert split.motor_losses_j == pytest.approx(cot * m * G * d * (1 / eta - 1), rel=1e-9)
    assert split.legs_j + split.motor_losses_j + split.electronics_j == pytest.approx(route.battery_j, rel=1e-12)
    assert route.battery.used_j == route.battery_j  # the budget is spent in the battery's energy
    budget = Battery(0.001).budget_j
    rng = g.reach(Cell(2, 0), Battery(0.001))
    assert rng.flat_range_m == pytest.approx(budget / (cot * m * G / eta + p_idle / v), rel=1e-9)
    assert rng.objective == "battery"


def test_without_an_electrical_model_the_battery_pays_the_legs_work_and_results_say_so(flat):
    g = prepare(flat, connectivity=8)
    route = g.route(Cell(2, 0), Cell(2, 60), battery=Battery(0.01))
    assert route.electrical is None and route.battery_j == route.energy_j
    assert route.energy_split.to_dict() == {"legs_j": route.energy_j, "motor_losses_j": 0.0, "electronics_j": 0.0}
    assert "no electrical model" in route.to_dict(profile=False)["note"]
    # the battery objective without a model is the energy objective, bit for bit
    g_b = prepare(flat, connectivity=8, objective="battery")
    r_b = g_b.route(Cell(2, 0), Cell(2, 60))
    assert np.array_equal(r_b.cum_energy_j, route.cum_energy_j) and np.array_equal(r_b.cells, route.cells)


def test_a_lossless_motor_with_gearbox_efficiency_eta_is_the_scalar_efficiency_eta_exactly(hill):
    eta, p_idle = 0.6, 0.05
    scalar = ElectricalModel(p_idle, efficiency=eta)
    motor = ElectricalModel(p_idle, motor=Motor(0.0, 1e-3, gear_ratio=30.0, gearbox_efficiency=eta))
    a = prepare(hill, objective="battery", electrical=scalar)
    b = prepare(hill, objective="battery", electrical=motor)
    assert np.array_equal(a.curves.battery, b.curves.battery)
    ra, rb = a.route(START, GOAL), b.route(START, GOAL)
    assert np.array_equal(ra.cells, rb.cells) and ra.battery_j == rb.battery_j
    ga, gb = a.reach(START, Battery(0.0005), round_trip=True), b.reach(START, Battery(0.0005), round_trip=True)
    assert np.array_equal(ga.energy_to_reach, gb.energy_to_reach) and np.array_equal(ga.reachable, gb.reachable)


def test_with_a_large_idle_power_the_battery_route_is_quicker_and_spends_more_leg_work(hill):
    model = ElectricalModel(idle_power_w=1.0)
    legs = prepare(hill, objective="energy", electrical=model).route(START, GOAL)
    paid = prepare(hill, objective="battery", electrical=model).route(START, GOAL)
    assert paid.duration_s < legs.duration_s
    assert paid.energy_j > legs.energy_j
    assert paid.battery_j < legs.battery_j  # what the battery objective minimises
    assert legs.battery_j == pytest.approx(legs.energy_j + 1.0 * legs.duration_s, rel=1e-9)


def test_the_out_and_back_area_shrinks_as_idle_power_grows(hill):
    areas = []
    for p in (0.0, 0.01, 0.03, 0.1, 0.3):
        g = prepare(hill, electrical=ElectricalModel(idle_power_w=p))
        areas.append(g.reach(START, Battery(0.0003), round_trip=True).area_m2)
    assert all(a > b for a, b in zip(areas, areas[1:], strict=False)), areas


def test_the_way_back_and_missions_spend_the_battery_s_energy(hill):
    model = ElectricalModel(idle_power_w=0.02, efficiency=0.5)
    g = prepare(hill, objective="battery", electrical=model)
    wps = [(2.0, 1.0), (4.0, 5.0)]
    m = plan_mission(g, START, wps, return_to_start=True, battery=Battery(0.01))
    assert m.battery_j == pytest.approx(sum(leg.battery_j for leg in m.legs), rel=1e-12)
    assert m.battery_left_j()[-1] == pytest.approx(Battery(0.01).budget_j - m.battery_j, rel=1e-12)
    split = m.energy_split
    assert split.legs_j == pytest.approx(m.energy_j, rel=1e-12)
    assert split.electronics_j == pytest.approx(0.02 * m.duration_s, rel=1e-9)
    d = m.to_dict()
    assert d["battery_j"] == m.battery_j and set(d["energy_split"]) == {"legs_j", "motor_losses_j", "electronics_j"}
    # a battery too small for the round trip in the battery's energy drops a waypoint the legs' work would keep
    legs_only = plan_mission(prepare(hill), START, wps, return_to_start=True, battery=Battery(m.energy_j / 3600 * 1.2))
    tight = plan_mission(g, START, wps, return_to_start=True, battery=Battery(m.energy_j / 3600 * 1.2))
    assert not legs_only.dropped and tight.dropped


def test_a_battery_efficiency_would_count_the_drivetrain_twice(flat):
    g = prepare(flat, electrical=ElectricalModel(0.1, efficiency=0.5))
    with pytest.raises(BudgetError, match="'efficiency' must be 1 when the robot has an electrical model"):
        g.route(Cell(2, 0), Cell(2, 10), battery=Battery(0.01, efficiency=0.5))
    with pytest.raises(BudgetError, match="'efficiency' must be 1"):
        g.reach(Cell(2, 0), Battery(0.01, efficiency=0.5))


def test_a_custom_cost_with_a_scalar_drivetrain_is_priced_exactly(flat):
    def cost(run, rise, mu, k_s):
        d = np.hypot(run, rise)
        return 0.01 * d, d / 0.2

    g = prepare(flat, connectivity=8, objective="battery", edge_cost=cost, electrical=ElectricalModel(0.1, 0.5))
    route = g.route(Cell(2, 0), Cell(2, 60))
    assert route.battery_j == pytest.approx(0.01 * 30 / 0.5 + 0.1 * 30 / 0.2, rel=1e-12)
    assert g.flat_cost_per_metre(0, "battery") == pytest.approx(0.01 / 0.5 + 0.1 / 0.2, rel=1e-12)
    with pytest.raises(Exception, match="motor model"):
        prepare(flat, edge_cost=cost, electrical=ElectricalModel(0.1, motor=Motor(1.0, 1e-3)))


def test_regeneration_returns_braking_work_through_the_drivetrain(hill):
    model = ElectricalModel(0.0, efficiency=0.5, regen_efficiency=0.3)
    down = ((5.5, 3.0), (0.25, 3.0))
    plain = prepare(hill, objective="battery", electrical=model).route(*down)
    regen = prepare(hill, objective="battery", electrical=model, regen=True).route(*down)
    assert regen.battery_j <= plain.battery_j
    assert math.isfinite(regen.battery_j) and regen.battery_j > 0


@pytest.mark.parametrize("shared_by", ["robot", "leg"])
def test_on_flat_ground_a_dc_motor_adds_its_copper_losses_from_the_table_s_torque_integral(flat, table, shared_by):
    motor = Motor(4.0, 1e-3, gear_ratio=40.0, gearbox_efficiency=0.7, shared_by=shared_by)
    model = ElectricalModel(0.1, motor=motor)
    route = prepare(flat, connectivity=8, objective="battery", electrical=model).route(Cell(2, 0), Cell(2, 60))
    d, m = 30.0, table.robot.mass
    work = table.motor_cot(0.0, 0.0, MU, KS, shared_by=shared_by) * m * G * d
    copper = model.copper_factor * table.torque_sq(0.0, 0.0, MU, KS, shared_by=shared_by) * d
    idle = 0.1 * d / table.speed(0.0, 0.0, MU, KS)
    assert route.battery_j == pytest.approx(work / 0.7 + copper + idle, rel=1e-9)
    split = route.energy_split
    assert split.motor_losses_j == pytest.approx(work / 0.7 - route.energy_j + copper, rel=1e-9)
    # one motor for the robot carries the tripod's summed torque: its winding losses are not negligible; a motor
    # per leg carries a third of it each, and the squares add to less than the square of the sum
    assert copper > (0.1 * route.energy_j if shared_by == "robot" else 0.0)


def test_range_outputs_name_the_battery_s_energy(hill):
    from hexcot.planner.geojson import range_features
    from hexcot.planner.georaster import range_bands

    model = ElectricalModel(0.05, efficiency=0.5)
    rng = prepare(hill, electrical=model).reach(START, Battery(0.0005), round_trip=True)
    names = [name for name, _, _ in range_bands(rng)]
    assert names[:2] == ["battery_to_reach_j", "battery_out_and_back_j"]
    assert rng.summary().electrical == model.to_dict()
    far = [f for f in range_features(rng, hill)["features"] if f["properties"].get("role") == "farthest"]
    assert far and far[0]["properties"]["battery_j"] == rng.farthest.battery_j
    plain = prepare(hill).reach(START, Battery(0.0005))
    assert [name for name, _, _ in range_bands(plain)][0] == "energy_to_reach_j"
    assert plain.summary().electrical is None
