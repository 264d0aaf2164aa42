"""The hexcot parser itself: negative values without '=', unknown flags named (with a suggestion) before any
"required" error, --waypoints separators, --version, and the help's figures built from the code's constants."""

import re
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from hexcot.api.cli import build_parser, main
from hexcot.api.cli.mission import waypoints

ROOT = Path(__file__).resolve().parents[2]
HILL = str(ROOT / "data" / "terrains" / "switchback_hill.npz")


def parse(*argv):
    return build_parser().parse_args(list(argv))


def usage_error(capsys, argv) -> str:
    """The one stderr line of an argparse refusal (exit 2)."""
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


# ---- 1. negative numbers need no '=' ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, key, want",
    [
        (["plan", HILL, "--start", "-1.5,2", "--goal", "-3,-4"], "start", (-1.5, 2.0)),
        (["plan", HILL, "--start", "-1.5,2", "--goal", "-3,-4"], "goal", (-3.0, -4.0)),
        (["plan", "jacksboro", "--start-lonlat", "-84.30,36.55", "--goal", "1,2"], "start_lonlat", (-84.3, 36.55)),
        (["range", HILL, "--start", "-.5,1e-3", "--battery-wh", "1"], "start", (-0.5, 0.001)),
        (["mission", HILL, "--start", "1,1", "--waypoints", "-1,2;-3.5,4"], "waypoints", [(-1.0, 2.0), (-3.5, 4.0)]),
        (["mission", HILL, "--start", "1,1", "--waypoints", "1,1", "--end", "-2,-2"], "end", (-2.0, -2.0)),
        (["sim", "--slope", "-0.2"], "slope", -0.2),
        (["sim", "--slope", "-2e-1"], "slope", -0.2),
        (["table", "build", "--slopes", "-0.2:0.2:0.1"], "slopes", (-0.2, -0.1, 0.0, 0.1, 0.2)),
        (["table", "build", "--slopes", "-0.2,0.2"], "slopes", (-0.2, 0.2)),
    ],
)
def test_negative_values_are_values_without_the_equals_form(argv, key, want):
    assert getattr(parse(*argv), key) == want


def test_a_negative_value_still_gets_its_flags_rule(capsys):
    err = usage_error(capsys, ["plan", HILL, "--start", "-1,2,3", "--goal", "1,1"])
    assert "--start must be two numbers X,Y" in err and "'-1,2,3'" in err
    err = usage_error(capsys, ["sim", "--mu", "-1"])
    assert "--mu must be > 0: '-1'" in err


def test_a_western_longitude_reaches_the_terrain_check(capsys):
    # before: "argument --start-lonlat: expected one argument"; now the point is read and checked
    assert main(["plan", "jacksboro", "--start-lonlat", "-84.30,36.55", "--goal-lonlat", "-84.31,36.55"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("hexcot plan: jacksboro, least energy")


# ---- 2. lon/lat in lon/lat -------------------------------------------------------------------------------------


def test_a_lonlat_off_the_terrain_is_reported_in_degrees_with_the_terrains_box(capsys):
    assert main(["plan", "jacksboro", "--start-lonlat", "-84.5,36.55", "--goal-lonlat", "-84.3,36.55"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "hexcot plan: error: --start-lonlat -84.5,36.55: point (lon, lat) = (-84.5, 36.55) deg is outside the "
        "terrain 'jacksboro', which lies within lon -84.423286 .. -84.066866, lat 36.438817 .. 36.740689 deg (in "
        "map metres: (x, y) = (723764.9535, 4047862.593) m"
    )


def test_terrain_info_gives_the_lonlat_box_of_a_georeferenced_terrain(capsys):
    import json

    assert main(["terrain", "info", "jacksboro"]) == 0
    line = "  lon/lat         lon -84.423286 .. -84.066866, lat 36.438817 .. 36.740689 deg (WGS 84, the box around it)"
    assert line in capsys.readouterr().out.splitlines()
    assert main(["terrain", "info", "jacksboro", "--json"]) == 0
    box = json.loads(capsys.readouterr().out)["bounds_lonlat_deg"]
    assert box == pytest.approx([-84.423286, 36.438817, -84.066866, 36.740689], abs=1e-6)
    assert main(["terrain", "info", HILL]) == 0  # no CRS: no line
    assert "lon/lat" not in capsys.readouterr().out
    assert main(["terrain", "info", HILL, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bounds_lonlat_deg"] is None


# ---- 3. an unknown flag is named, with a suggestion, before any "required" error -----------------------------------


@pytest.mark.parametrize(
    "argv, want",
    [
        (["plan", HILL, "--strat", "1,2", "--goal", "3,3"], "unknown argument --strat; did you mean --start?"),
        (["plan", HILL, "--strat=1,2", "--goal", "3,3"], "unknown argument --strat; did you mean --start?"),
        (["plan", HILL, "--start", "1,2", "--gaol", "3,3"], "unknown argument --gaol; did you mean --goal?"),
        (["mission", HILL, "--start", "1,1", "--waypionts", "2,2"], "did you mean --waypoints?"),
        (["robot", "list", "--jsno"], "hexcot robot list: error: unknown argument --jsno; did you mean --json?"),
        (["--versoin"], "hexcot: error: unknown argument --versoin; did you mean --version?"),
        (["sim", "--zzzzzz", "1"], "hexcot sim: error: unknown argument --zzzzzz (see"),  # nothing close
    ],
)
def test_an_unknown_flag_is_named_first_with_the_closest_flag(capsys, argv, want):
    err = usage_error(capsys, argv)
    assert want in err
    assert "required" not in err


# ---- 4. --waypoints: ';' or spaces between points -----------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    ["3.0,3.0;5.0,1.0", "3.0,3.0 5.0,1.0", "3.0,3.0; 5.0,1.0", " 3.0, 3.0   5.0 ,1.0 ", "3.0,3.0;;5.0,1.0;"],
)
def test_waypoints_separated_by_semicolons_or_spaces(text):
    assert waypoints(text) == [(3.0, 3.0), (5.0, 1.0)]


def test_a_bad_waypoint_is_echoed_as_typed(capsys):
    err = usage_error(capsys, ["mission", HILL, "--start", "1,1", "--waypoints", "3.0,3.0 5.0"])
    assert "--waypoints point 1 must be two numbers X,Y" in err
    assert "'5.0' in '3.0,3.0 5.0'" in err and "3.05.0" not in err


def test_spaced_waypoints_plan_the_same_mission_as_semicolons(capsys):
    argv = ["mission", HILL, "--start", "0.25,3.0", "--return", "--json"]
    assert main([*argv, "--waypoints", "3.0,3.0;5.0,1.0"]) == 0
    a = capsys.readouterr().out
    assert main([*argv, "--waypoints", "3.0,3.0 5.0,1.0"]) == 0
    assert capsys.readouterr().out == a and '"order"' in a


# ---- 5. exit statuses as the help says -----------------------------------------------------------------------------


@pytest.fixture
def pocket(tmp_path):
    """A 9 x 9 .npy: flat, with cell (6, 6) walled in by a ring of NaN cells and cell (1, 7) NaN."""
    h = np.zeros((9, 9))
    h[5:8, 5:8] = np.nan
    h[6, 6] = 0.0
    h[1, 7] = np.nan
    path = tmp_path / "pocket.npy"
    np.save(path, h)
    return [str(path), "--cell-size", "0.1", "--px", "--start", "1,1"]


@pytest.mark.parametrize(
    "argv, status, needle",
    [
        (["plan", "--goal", "6,6"], 3, "reason: blocked"),
        (["mission", "--waypoints", "2,2;6,6"], 3, "waypoint 1 (6, 6) cannot be reached from the start"),
        (["mission", "--waypoints", "6,6"], 3, "reason: waypoint_unreachable"),
        (["mission", "--waypoints", "1,7"], 3, "reason: waypoint_impassable"),
        (["plan", "--goal", "1,7"], 3, "reason: goal_impassable"),
        (["mission", "--waypoints", "2,2", "--end", "1,7"], 3, "the end is on an impassable cell"),
        (["mission", "--waypoints", "2,2;2,2"], 2, "is on the same cell as waypoint 0"),
        (["mission", "--waypoints", "2,2;90,2"], 2, "outside the terrain"),
    ],
)
def test_exit_statuses_match_the_help(capsys, pocket, argv, status, needle):
    assert main([argv[0], *pocket, *argv[1:]]) == status
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    help_text = " ".join(build_parser().format_help().split())
    assert "Exit status: 0 ok, 2 bad input, 3 no route / not reachable (a goal, a waypoint" in help_text
    assert "1 other errors, 130 interrupted (Ctrl-C)." in help_text


# ---- 6. --version ----------------------------------------------------------------------------------------------


def test_version_prints_the_installed_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"hexcot {version('hexcot')}\n"


# ---- 12. the help's figures come from the code -------------------------------------------------------------------


def test_exact_up_to_names_exact_max_everywhere(capsys):
    from hexcot.api.routes.mission import MISSION_DESCRIPTION
    from hexcot.api.schemas import MissionRequest
    from hexcot.planner.mission import EXACT_MAX

    with pytest.raises(SystemExit):
        main(["mission", "--help"])
    texts = {
        "hexcot mission --help": " ".join(capsys.readouterr().out.split()),
        "POST /mission": MISSION_DESCRIPTION,
        "MissionRequest.order": MissionRequest.model_json_schema()["properties"]["order"]["description"],
    }
    for where, text in texts.items():
        assert f"exact up to {EXACT_MAX} waypoints" in text, where
    files = [ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("api/**/*.py"), *ROOT.glob("api/static/*")]
    for path in files:
        if path.is_file():
            for n in re.findall(r"exact up to (\d+) waypoints", path.read_text(encoding="utf-8")):
                assert int(n) == EXACT_MAX, path
