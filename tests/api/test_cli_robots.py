"""hexcot robot list/show/add/build and --robot/--robot-file/--table on plan, range and cot: your own robot from
the command line, its table built once on first use, the same numbers as the planner with build_table's table."""

import json
import math

import pytest

import hexcot.planner as planner
from hexcot.api.cli import main
from hexcot.costmodel.catalog import grid_dict, table_key
from hexcot.costmodel.params import ROBOTS, RobotParams
from hexcot.costmodel.table import CotTable, TableGrid, build_table
from hexcot.costmodel.util import jsonable

GRID = TableGrid(
    inclines=(0.0, 0.1, 0.2, 0.3, 0.4), courses=(0.0, math.pi / 2, math.pi), mus=(0.3, 0.5, 0.8), kss=(50.0, 100.0, 1e3)
)
MINE = RobotParams(mass=0.045, freq=12.0)
HILL = "switchback_hill"
START, GOAL = "0.25,3.0", "3.0,3.0"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The tables' cache folder (the robots go to tmp_path / "data")."""
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("HEXCOT_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("HEXCOT_ROBOT_GRID", json.dumps(grid_dict(GRID)))
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def mine_table():
    return build_table(MINE, GRID)


def robot_file(tmp_path, params=MINE, name="mine.json", wrap=False):
    path = tmp_path / name
    data = {"params": params.to_dict(), "description": "mine"} if wrap else params.to_dict()
    path.write_text(json.dumps(data))
    return str(path)


def run(capsys, argv, code=0):
    assert main(argv) == code
    return capsys.readouterr()


def test_list_and_show_the_presets(cache, capsys):
    out = run(capsys, ["robot", "list"]).out
    assert "paper-30g" in out and "heavy-60g" in out and out.count("table ready") == 2
    data = json.loads(run(capsys, ["robot", "list", "--json"]).out)
    assert [r["name"] for r in data["data"]] == ["paper-30g", "heavy-60g"] and data["cache_dir"] == str(cache)
    assert data["data_dir"] == str(cache.parent / "data")
    heavy = json.loads(run(capsys, ["robot", "show", "heavy-60g", "--json"]).out)
    assert heavy["params"] == ROBOTS["heavy-60g"].to_dict() and heavy["table"]["bundled"]
    assert heavy["key_parameters"]["nominal_speed_mps"] == pytest.approx(ROBOTS["heavy-60g"].nominal_speed)
    err = run(capsys, ["robot", "show", "nope"], code=2).err
    assert "unknown robot 'nope'" in err and "heavy-60g" in err


def test_a_robot_file_route_builds_once_and_equals_the_planner_with_build_tables_table(
    cache, tmp_path, capsys, mine_table
):
    f = robot_file(tmp_path)
    argv = ["plan", HILL, "--start", START, "--goal", GOAL, "--robot-file", f, "--json"]
    first = run(capsys, argv)
    key = table_key(MINE, GRID)
    assert "building the COT table of robot 'mine' (first use)" in first.err
    assert f"stored it in {cache / 'tables' / key}.npz" in first.err
    second = run(capsys, argv)
    assert second.err == ""  # no second build
    got = json.loads(second.out)
    assert got == json.loads(first.out)
    hill = planner.load_terrain(planner.sample_path(HILL))
    want = planner.plan_route(hill, (0.25, 3.0), (3.0, 3.0), table=mine_table, robot=MINE)
    assert got["robot"] == "mine" and got["robot_params"] == MINE.to_dict()
    for key_ in ("energy_j", "duration_s", "distance_m", "max_incline_rad"):
        assert got[key_] == jsonable(want.to_dict())[key_]
    # the range: the same
    argv = ["range", HILL, "--start", START, "--battery-wh", "2e-4", "--robot-file", f, "--json"]
    rng = json.loads(run(capsys, argv).out)
    want_r = planner.reachable(hill, (0.25, 3.0), planner.Battery(2e-4), table=mine_table, robot=MINE)
    assert rng["area_m2"] == want_r.to_dict()["area_m2"] and rng["reachable_cells"] == int(want_r.reachable.sum())
    # and a heavier robot goes less far on the same battery than the 45 g one
    heavy = json.loads(run(capsys, argv[:-3] + ["--robot", "heavy-60g", "--json"]).out)
    assert heavy["area_m2"] < rng["area_m2"]


def test_add_then_build_then_plan_by_name(cache, tmp_path, capsys):
    f = robot_file(tmp_path, wrap=True)
    out = run(capsys, ["robot", "add", "mine-45g", f]).out
    assert "robot mine-45g: stored in the catalogue; table missing" in out and "hexcot robot build mine-45g" in out
    built = run(capsys, ["robot", "build", "mine-45g", "--quiet"]).out
    assert "table ready" in built and table_key(MINE, GRID) in built
    again = run(capsys, ["robot", "build", "mine-45g"]).out
    assert "--force rebuilds it" in again  # nothing rebuilt
    shown = json.loads(run(capsys, ["robot", "show", "mine-45g", "--json"]).out)
    assert shown["table"]["state"] == "ready" and shown["description"] == "mine" and not shown["preset"]
    res = run(capsys, ["plan", HILL, "--start", START, "--goal", GOAL, "--robot", "mine-45g", "--json"])
    assert res.err == "" and json.loads(res.out)["robot_params"] == MINE.to_dict()
    assert "robot mine-45g;" in run(capsys, ["plan", HILL, "--start", START, "--goal", GOAL, "--robot", "mine-45g"]).out
    assert "nothing to build" in run(capsys, ["robot", "build", "paper-30g"]).out


def test_a_given_table_is_used_and_checked_against_the_robot(cache, tmp_path, capsys, mine_table):
    path = mine_table.save(tmp_path / "mine.npz")
    point = ["cot", "--slope", "0.2", "--json"]
    got = json.loads(run(capsys, [*point, "--table", str(path)]).out)
    assert got["cot"] == mine_table.cot(0.2, 0.5, 100.0)
    heavy = json.loads(run(capsys, [*point, "--robot", "heavy-60g"]).out)
    table = CotTable.load(planner.graph.default_table().path.parent / "cot_table_heavy-60g.npz")
    assert heavy["cot"] == table.cot(0.2, 0.5, 100.0) != got["cot"]
    err = run(capsys, [*point, "--table", str(path), "--robot", "heavy-60g"], code=2).err
    assert "was built for another robot than 'heavy-60g'" in err


@pytest.mark.parametrize(
    "data, message",
    [
        ({"mass": -0.03}, "'mass' must be finite and >= 0.001 and <= 5 [kg]: -0.03"),
        ({"mass": 50}, "'mass' must be finite and >= 0.001 and <= 5 [kg]: 50"),
        ({"mass": 1e-300}, "'mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300"),  # was a ZeroDivisionError
        ({"hip_spacing": 5e-324}, "'hip_spacing' must be finite and >= 0.001 and <= 0.5 [m]: 5e-324"),
        ({"alpha_0": -1.0, "alpha_step": 3.0}, "'alpha_0' and 'alpha_0 + alpha_step' must lie in (-pi/2, pi/2)"),
        ({"legs": 6}, "unknown robot parameter(s) ['legs']"),
        ({"mass": 4.0, "k_l": 1.0, "k_r": 1e-5}, "cannot walk on level ground"),
    ],
)
def test_bad_robots_are_refused_naming_the_field_and_nothing_is_stored(cache, tmp_path, capsys, data, message):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(data))
    err = run(capsys, ["robot", "add", "bad", str(f)], code=2).err
    assert message in err
    assert not (cache.parent / "data" / "robots" / "bad.json").exists() and not (cache / "robots").exists()
    f.write_text("{not json")
    plan = ["plan", HILL, "--start", START, "--goal", GOAL, "--robot-file", str(f)]
    assert "not valid JSON" in run(capsys, plan, 2).err


def test_added_robots_live_in_the_data_folder_and_their_tables_in_the_cache(cache, tmp_path, capsys):
    run(capsys, ["robot", "add", "mine-45g", robot_file(tmp_path)])
    data = tmp_path / "data"
    assert json.loads((data / "robots" / "mine-45g.json").read_text())["params"] == MINE.to_dict()
    assert not (cache / "robots").exists()
    run(capsys, ["robot", "build", "mine-45g", "--quiet"])
    assert (cache / "tables" / f"{table_key(MINE, GRID)}.npz").is_file() and not (data / "tables").exists()


def test_remove_deletes_an_added_robot_and_its_unshared_table(cache, tmp_path, capsys):
    f = robot_file(tmp_path)
    run(capsys, ["robot", "add", "mine-45g", f])
    run(capsys, ["robot", "add", "twin", f])  # the same parameters: one table for both
    run(capsys, ["robot", "build", "mine-45g", "--quiet"])
    table = cache / "tables" / f"{table_key(MINE, GRID)}.npz"
    out = run(capsys, ["robot", "remove", "twin"]).out
    assert out == "robot twin: removed; its table stays, shared with mine-45g\n"
    assert table.is_file()
    assert run(capsys, ["robot", "remove", "mine-45g"]).out == f"robot mine-45g: removed, and its table {table}\n"
    assert not table.exists() and not (tmp_path / "data" / "robots" / "mine-45g.json").exists()
    assert "mine-45g" not in run(capsys, ["robot", "list"]).out
    err = run(capsys, ["robot", "remove", "mine-45g"], code=2).err
    assert (
        err
        == "hexcot robot remove: error: unknown robot 'mine-45g'; known: ['heavy-60g', 'paper-30g', 'paper-30g-dc']\n"
    )
    err = run(capsys, ["robot", "remove", "paper-30g"], code=2).err
    assert "robot 'paper-30g' is a preset and cannot be removed" in err
    assert "table        ready" in run(capsys, ["robot", "show", "paper-30g"]).out  # the shipped table untouched


def test_robots_in_the_old_cache_place_move_to_the_data_folder_once(tmp_path, monkeypatch, capsys):
    # no HEXCOT_* folders: the XDG defaults, as a user who upgrades has them
    for var in ("HEXCOT_CACHE_DIR", "HEXCOT_DATA_DIR"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg-cache"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg-data"))
    monkeypatch.setenv("HEXCOT_ROBOT_GRID", json.dumps(grid_dict(GRID)))
    old = tmp_path / "xdg-cache" / "hexcot" / "robots"
    old.mkdir(parents=True)
    entry = {"name": "scout", "params": MINE.to_dict(), "description": "old", "owner": None}
    (old / "scout.json").write_text(json.dumps(entry))
    first = run(capsys, ["robot", "list"])
    new = tmp_path / "xdg-data" / "hexcot" / "robots"
    assert first.err == (
        f"hexcot: moved 1 robot(s) from the cache folder {old} to the data folder {new} (robots are data; the "
        "cache keeps only their tables)\n"
    )
    assert "scout" in first.out and json.loads((new / "scout.json").read_text()) == entry and not old.exists()
    second = run(capsys, ["robot", "list"])
    assert second.err == "" and second.out == first.out  # said once


def test_a_robot_of_another_entry_in_the_data_folder_is_left_in_the_cache(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("HEXCOT_DATA_DIR", str(tmp_path / "data"))
    for root, mass in (("cache", 0.045), ("data", 0.05)):
        (tmp_path / root / "robots").mkdir(parents=True)
        params = RobotParams(mass=mass).to_dict()
        (tmp_path / root / "robots" / "scout.json").write_text(json.dumps({"name": "scout", "params": params}))
    err = run(capsys, ["robot", "show", "scout"]).err
    assert "left robot(s) scout in" in err and (tmp_path / "cache" / "robots" / "scout.json").is_file()


def test_a_tiny_mass_is_refused_before_any_table_build(cache, tmp_path, capsys):
    # before ROBOT_LIMITS' lower bounds: "building the COT table ... 27,900 grid points", then a ZeroDivisionError
    f = tmp_path / "tiny.json"
    f.write_text(json.dumps({"mass": 1e-300}))
    err = run(capsys, ["cot", "--slope", "0.1", "--robot-file", str(f)], code=2).err
    assert err == "hexcot cot: error: 'mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300\n"
    assert not (cache / "tables").exists()


def test_a_services_data_dir_given_as_the_cache_keeps_its_robots(tmp_path, monkeypatch, capsys):
    service = tmp_path / "service"
    (service / "terrains").mkdir(parents=True)
    (service / "robots").mkdir()
    (service / "robots" / "scout.json").write_text(json.dumps({"name": "scout", "params": MINE.to_dict()}))
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(service))  # as 'hexcot robot build' for a service was once run
    monkeypatch.setenv("HEXCOT_DATA_DIR", str(tmp_path / "data"))
    assert run(capsys, ["robot", "list"]).err == ""
    assert (service / "robots" / "scout.json").is_file() and not (tmp_path / "data" / "robots").exists()
