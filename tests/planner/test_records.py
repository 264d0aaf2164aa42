"""The results' parts are typed records: frozen, serialised by one to_dict() with the JSON names scripts read,
and still readable as the dicts they replaced."""

import dataclasses

import pytest

from hexcot.planner import Battery, load_terrain, plan_route, reachable
from hexcot.planner.reach import Farthest
from hexcot.planner.records import json_keys
from hexcot.planner.route import RouteTotals

START, GOAL = (0.25, 3.0), (3.0, 3.0)


@pytest.fixture(scope="module")
def hill():
    return load_terrain("switchback_hill")


def test_the_farthest_point_is_a_frozen_record_that_reads_like_the_dict_it_was(hill):
    far = reachable(hill, START, Battery(0.00004), round_trip=True).farthest
    assert isinstance(far, Farthest)
    assert (far.row, far.col, far.x, far.y) == (0, 47, 2.35, 6.0)
    assert far["distance_m"] == far.distance_m == pytest.approx(3.661966684720111, rel=1e-12)
    assert list(far.to_dict()) == [
        "row", "col", "x", "y", "distance_m", "energy_j", "duration_s", "battery_j", "energy_split",
    ]  # fmt: skip
    assert dict(far) == far.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        far.x = 0.0  # type: ignore[misc]
    with pytest.raises(KeyError):
        far["z"]


def test_the_totals_are_one_list_each_a_route_property(hill):
    route = plan_route(hill, START, GOAL, battery=Battery(0.0003))
    t = route.totals()
    assert isinstance(t, RouteTotals) and list(t) == list(json_keys(RouteTotals))
    assert all(getattr(t, k) == getattr(route, k) for k in t)
    d = route.to_dict(profile=False)
    assert list(d)[: len(t.keys())] == list(t) and t.energy_j == d["energy_j"] == pytest.approx(0.8732337097792628)


def test_battery_json_keeps_its_names_and_order(hill):
    b = Battery(0.0003, usable_fraction=0.5)
    assert b.to_dict() == {
        "capacity_wh": 0.0003,
        "usable_fraction": 0.5,
        "efficiency": 1.0,
        "budget_j": b.budget_j,
        "budget_wh": b.budget_j / 3600.0,
    }
    route = plan_route(hill, START, GOAL, battery=b)
    assert list(route.battery.to_dict(route)) == [
        *b.to_dict(),
        "used_j",
        "used_wh",
        "used_fraction",
        "remaining_j",
        "remaining_wh",
        "runs_out",
        "runs_out_at",
        "point_of_no_return",
    ]
    at = route.battery.to_dict(route)["runs_out_at"]
    assert list(at) == ["index", "x", "y", "row", "col", "distance_m"] and at["index"] == route.battery.runs_out_at
