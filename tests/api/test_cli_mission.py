"""hexcot mission through the real entry point: the library's numbers, its files, and one-line errors."""

import json
from pathlib import Path

import pytest

import hexcot.planner as planner
from hexcot.api.cli import main
from hexcot.planner.mission import plan_mission

HILL = str(Path(__file__).resolve().parents[2] / "data" / "terrains" / "switchback_hill.npz")
WAYPOINTS = "60,60;100,100;20,90;10,10"  # ROW,COL (--px); the first is the summit


def run(capsys, argv, code=0):
    assert main(argv) == code
    return capsys.readouterr()


def test_mission_json_equals_the_library_and_writes_its_files(capsys, tmp_path):
    argv = ["mission", HILL, "--px", "--start", "60,5", "--waypoints", WAYPOINTS, "--return"]
    out = json.loads(run(capsys, [*argv, "--json", "--geojson", str(tmp_path / "m.geojson"),
                                  "--plot", str(tmp_path / "m.png")]).out)  # fmt: skip
    terrain = planner.load_terrain(HILL)
    cells = [planner.Cell(*map(int, p.split(","))) for p in WAYPOINTS.split(";")]
    want = plan_mission(planner.prepare(terrain), planner.Cell(60, 5), cells, return_to_start=True)
    assert out["order"] == list(want.order) and out["energy_j"] == pytest.approx(want.energy_j, rel=1e-12)
    assert out["order_method"] == "held-karp" and len(out["legs"]) == 5 and out["dropped"] == []
    gj = json.loads((tmp_path / "m.geojson").read_text())
    kinds = [f["properties"].get("kind") for f in gj["features"]]
    assert kinds.count("waypoint") == 4 and kinds.count("start") == 1
    visits = sorted(f["properties"]["visit"] for f in gj["features"] if f["properties"].get("kind") == "waypoint")
    assert visits == [1, 2, 3, 4]
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_small_battery_drops_the_summit_and_says_so(capsys):
    text = run(capsys, ["mission", HILL, "--px", "--start", "60,5", "--waypoints", WAYPOINTS, "--return",
                        "--battery-wh", "0.0002"]).out  # fmt: skip
    assert "visited      3 of 4 waypoints" in text
    assert "dropped      waypoint 0 (60, 60)" in text and "battery left" in text


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--waypoints", "60,60;60,60"], "waypoint 1 (60, 60) is on the same cell as waypoint 0"),
        (["--waypoints", "60,60;900,3"], "--waypoints point 1 (900,3)"),
        (["--waypoints", "60,60", "--priorities", "1,2"], "--priorities must give one number per waypoint"),
        (["--waypoints", "60,60", "--return", "--end", "10,10"], "give --end or --return, not both"),
    ],
)
def test_bad_missions_get_one_line_naming_the_point(capsys, extra, message):
    err = run(capsys, ["mission", HILL, "--px", "--start", "60,5", *extra], code=2).err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("limit, aot", [(1 << 22, True), (1000, False)])
def test_small_missions_ask_for_the_ahead_of_time_kernels_and_run_their_searches_in_turn(
    capsys, monkeypatch, limit, aot
):
    # the switchback hill: 121 x 121 cells times 6 (4 waypoints, the start, an end): 87,846, under the first limit
    import hexcot.api.cli.mission as cli_mission
    import hexcot.planner.mission as lib_mission

    asked, workers = [], []
    monkeypatch.setattr(cli_mission, "MISSION_AOT_CELLS", limit)
    monkeypatch.setattr(cli_mission, "load_kernels", lambda ahead_of_time: asked.append(ahead_of_time) or aot)
    real = lib_mission.plan_mission

    def spy(*args, **kwargs):
        workers.append(kwargs.get("workers"))
        return real(*args, **kwargs)

    monkeypatch.setattr(lib_mission, "plan_mission", spy)
    run(capsys, ["mission", HILL, "--px", "--start", "60,5", "--waypoints", WAYPOINTS, "--return", "--json"])
    assert asked == [aot] and workers == [1 if aot else None]
