"""One way to ask (planner/query.py): names that resolve wherever a value is taken, one query value for every
front door, short reprs. The first test is the new user's script of issue 24, as a new user would write it."""

import numpy as np
import pytest

from hexcot.costmodel.params import ROBOTS, SURFACES, Surface
from hexcot.planner import (
    Battery,
    Cell,
    GridGraph,
    PlannerError,
    Query,
    TerrainError,
    load_terrain,
    plan_mission,
    plan_route,
    prepare,
    reachable,
)
from hexcot.planner.graph import default_table


def test_the_newcomer_script_runs_with_names_presets_and_short_reprs():
    terrain = load_terrain("switchback_hill")  # a sample terrain by name
    route = plan_route(terrain, (0.25, 3.0), (3.0, 3.0))
    back = reachable(terrain, (0.25, 3.0), Battery(0.00004), round_trip=True)
    mission = plan_mission(terrain, (0.25, 3.0), [(3.0, 3.0), (5.0, 1.0)], return_to_start=True)  # a Terrain
    heavy = plan_route(terrain, (0.25, 3.0), (3.0, 3.0), robot="heavy-60g", surface="grass")  # names
    # the README's figures for the paper's robot (README.md, "Plan a route" and the out-and-back range)
    assert route.energy_j == pytest.approx(0.8732, abs=5e-5) and len(route.cells) == 56
    assert int(back.reachable.sum()) == 3850
    assert mission.order_method == "held-karp" and len(mission.legs) == 3
    # the heavy robot: its own shipped table (twice the mass), on grass (mu 0.5, k_s 100 N/m)
    assert heavy.mass_kg == ROBOTS["heavy-60g"].mass == 0.06
    assert heavy.energy_j > 2 * route.energy_j * 0.9
    for value, head in ((route, "<Route energy"), (back, "<Range out and back"), (mission, "<Mission energy")):
        text = repr(value)
        assert text.startswith(head) and len(text) < 200 and "array" not in text, text


def test_a_query_is_one_hashable_value_that_every_front_door_takes():
    terrain = load_terrain("switchback_hill")
    q = Query.of(robot="heavy-60g", surface="concrete", objective="time", connectivity=8)
    assert q == Query.of(robot="heavy-60g", surface=SURFACES["concrete"].surface, objective="time", connectivity=8)
    assert hash(q) == hash(Query.of(robot="heavy-60g", surface="concrete", objective="time", connectivity=8))
    assert q != q.with_(connectivity=16) and q.with_(connectivity=16).connectivity == 16
    assert q.with_(connectivity=16).robot_name == "heavy-60g"
    assert len({q, q.with_(objective="time")}) == 1  # usable as a cache key
    # the query and its keywords give the same answers, bit for bit
    by_query = plan_route(terrain, (0.25, 3.0), (3.0, 3.0), query=q)
    by_keywords = plan_route(
        terrain, (0.25, 3.0), (3.0, 3.0), robot="heavy-60g", surface="concrete", objective="time", connectivity=8
    )
    assert np.array_equal(by_query.cum_duration_s, by_keywords.cum_duration_s)
    graph = prepare(terrain, q)
    assert graph.query == q and graph.robot == ROBOTS["heavy-60g"]
    assert np.array_equal(graph.route((0.25, 3.0), (3.0, 3.0)).cells, by_query.cells)
    # a table is its robot: passing the table alone is enough
    t = default_table()
    assert Query.of(robot=t).robot == t.robot and Query.of(table=t).robot_name == "paper-30g"
    # a range takes the query's objective unless told otherwise
    iso = reachable(terrain, (0.25, 3.0), query=q, max_duration_s=5.0)
    assert iso.objective == "time"
    energy = reachable(terrain, (0.25, 3.0), Battery(0.00004), query=q, objective="energy")
    assert energy.objective == "energy"


def test_plan_mission_takes_a_terrain_a_name_or_a_graph():
    terrain = load_terrain("switchback_hill")
    points = [(3.0, 3.0), (5.0, 1.0)]
    on_graph = plan_mission(prepare(terrain), (0.25, 3.0), points, return_to_start=True)
    on_terrain = plan_mission(terrain, (0.25, 3.0), points, return_to_start=True)
    on_name = plan_mission("switchback_hill", (0.25, 3.0), points, return_to_start=True)
    assert on_graph.energy_j == on_terrain.energy_j == on_name.energy_j
    with pytest.raises(PlannerError, match=r"prepared GridGraph carries its settings.*\['robot'\]"):
        plan_mission(prepare(terrain), (0.25, 3.0), points, robot="heavy-60g")
    with pytest.raises(PlannerError, match="'terrain' must be a Terrain"):
        plan_mission(np.zeros((3, 3)), Cell(0, 0), [Cell(2, 2)])


def test_bad_settings_name_the_setting_the_rule_and_the_value():
    with pytest.raises(PlannerError, match=r"'surface': unknown surface 'gras'; valid: \['concrete'"):
        Query.of(surface="gras")
    with pytest.raises(PlannerError, match=r"'robot':.*heavy-6g"):
        Query.of(robot="heavy-6g")
    with pytest.raises(PlannerError, match="'robot' must be RobotParams, a COT table or a robot's name"):
        Query.of(robot=0.03)
    with pytest.raises(PlannerError, match="'regen' must be true or false: 1"):
        Query.of(regen=1)
    with pytest.raises(PlannerError, match="not both: \\['objective'\\]"):
        plan_route(load_terrain("cone_hill"), Cell(0, 0), Cell(1, 1), query=Query.of(), objective="time")
    with pytest.raises(PlannerError, match="unknown query setting"):
        Query.of().with_(colour="red")
    assert Query.of(surface=None).surface is None and isinstance(Query.of(surface="ice").surface, Surface)


def test_terrain_names_and_paths_resolve_the_same_everywhere(tmp_path, monkeypatch):
    assert load_terrain("cone_hill").shape == (121, 121)
    with pytest.raises(TerrainError, match=r"nope: no such file, nor a sample terrain \(valid names: cone_hill"):
        load_terrain("nope")
    # a file of that name wins over the sample
    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "mine.npy", np.zeros((4, 5)))
    (tmp_path / "mine.npy").rename(tmp_path / "cone_hill")
    with pytest.raises(TerrainError, match="unsupported terrain suffix ''"):
        load_terrain("cone_hill")  # the file, not the sample (it has no suffix, so no loader takes it)
    assert isinstance(prepare("switchback_hill"), GridGraph)


def test_one_table_read_two_ways_makes_two_queries():
    # Graphs are cached by query: the same data read another way prices differently, so it is another query.
    table = default_table()
    assert Query.of(robot=table) == Query.of(robot=table)
    assert Query.of(robot=table) != Query.of(robot=table.with_interpolation("linear"))
