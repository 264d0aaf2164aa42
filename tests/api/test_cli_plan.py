"""hexcot plan / range / terrain info / serve through the real entry point: the same numbers as the planner
functions, battery reports, output files, and one-line errors with the documented exit statuses."""

import json
import math
import shutil
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import hexcot.planner as planner
from hexcot.api.cli import main
from hexcot.costmodel.params import SURFACES, Surface, surface_preset
from hexcot.costmodel.util import jsonable  # what the CLI prints for a planner dict: strict JSON, NaN as null
from hexcot.planner.slopes import slope_summary

DATA = Path(__file__).resolve().parents[2] / "data" / "terrains"
CONE = str(DATA / "switchback_hill.npz")
TERRAINS = sorted(DATA.glob("*.npz")) + sorted(DATA.glob("*.tif"))
START, GOAL = "0.25,3.0", "3.0,3.0"  # map coordinates [m]: cell (60, 5), and the summit cell (60, 60)
TINY_WH, BIG_WH = 1e-4, 1.0  # the climb to the summit takes about 0.7 J = 2e-4 Wh


@pytest.fixture(scope="module")
def cone():
    return planner.load_terrain(CONE)


def run_json(capsys, argv):
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    return json.loads(captured.out)  # stdout is exactly one JSON object


def hexcot(*argv, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hexcot.api.cli", *argv], capture_output=True, text=True, timeout=60, cwd=cwd
    )


# ---- plan -------------------------------------------------------------------------------------------------------


def test_plan_in_map_coordinates_and_in_grid_indices_is_the_same_route(capsys):
    by_xy = run_json(capsys, ["plan", CONE, "--start", START, "--goal", GOAL])
    by_px = run_json(capsys, ["plan", CONE, "--start", "60,5", "--goal", "60,60", "--px"])
    assert by_xy["profile"]["row"][0] == 60 and by_xy["profile"]["col"][0] == 5
    assert (by_xy["profile"]["row"][-1], by_xy["profile"]["col"][-1]) == (60, 60)
    assert by_px["profile"] == by_xy["profile"]
    assert by_px["energy_j"] == by_xy["energy_j"]


@pytest.mark.parametrize(
    "flags, kwargs",
    [
        ([], {}),
        (
            ["--surface", "concrete", "--objective", "time", "--connectivity", "8"],
            {"surface": surface_preset("concrete"), "objective": "time", "connectivity": 8},
        ),
        (["--mu", "0.7", "--ks", "500", "--regen"], {"surface": Surface(0.7, 500.0), "regen": True}),
    ],
)
def test_plan_json_equals_plan_route(capsys, cone, flags, kwargs):
    out = run_json(capsys, ["plan", CONE, "--start", START, "--goal", GOAL, *flags])
    expected = jsonable(planner.plan_route(cone, (0.25, 3.0), (3.0, 3.0), **kwargs).to_dict())
    for key, value in expected.items():
        assert out[key] == value, key
    assert out["terrain"] == cone.info()
    assert out["objective"] == kwargs.get("objective", "energy")


def test_plan_text_summary_has_the_totals(capsys, cone):
    assert main(["plan", CONE, "--start", START, "--goal", GOAL]) == 0
    text = capsys.readouterr().out
    t = planner.plan_route(cone, (0.25, 3.0), (3.0, 3.0)).totals()
    for label in ("energy", "distance", "time", "mean COT", "climb", "max slope"):
        assert f"\n  {label} " in text, label
    assert f"{t['energy_j']:.4g} J" in text and f"{t['energy_wh']:.4g} Wh" in text
    assert f"{t['distance_m']:.4g} m" in text and f"{t['mean_cot']:.4g}" in text
    assert f"{t['max_slope_rad']:.4f} rad" in text
    assert "\n  battery " not in text  # no battery, no battery lines


def test_a_tiny_battery_runs_out_and_a_big_one_does_not(capsys):
    base = ["plan", CONE, "--start", START, "--goal", GOAL]
    tiny = run_json(capsys, [*base, "--battery-wh", str(TINY_WH)])["battery"]
    assert tiny["runs_out"] is True and tiny["used_fraction"] > 1 and tiny["remaining_j"] < 0
    assert 0 < tiny["point_of_no_return"]["index"] < tiny["runs_out_at"]["index"]
    big = run_json(capsys, [*base, "--battery-wh", str(BIG_WH)])["battery"]
    assert big["runs_out"] is False and big["runs_out_at"] is None and 0 < big["used_fraction"] < 1
    assert big["remaining_j"] == pytest.approx(BIG_WH * 3600 - big["used_j"], rel=1e-12)

    assert main([*base, "--battery-wh", str(TINY_WH)]) == 0
    text = capsys.readouterr().out
    assert "RUNS OUT" in text and f"vertex {tiny['runs_out_at']['index']}," in text and "no return" in text
    assert main([*base, "--battery-wh", str(BIG_WH)]) == 0
    text = capsys.readouterr().out
    assert "RUNS OUT" not in text and "remaining" in text


def test_usable_fraction_and_efficiency_scale_the_budget(capsys):
    out = run_json(
        capsys,
        [
            "plan",
            CONE,
            "--start",
            START,
            "--goal",
            GOAL,
            "--battery-wh",
            "1",
            "--usable-fraction",
            "0.5",
            "--efficiency",
            "0.6",
        ],
    )
    assert out["battery"]["budget_j"] == pytest.approx(3600 * 0.5 * 0.6, rel=1e-12)
    assert "efficiency 0.6" in out["note"]


def test_geojson_and_plot_files_are_written(capsys, tmp_path):
    gj, png = tmp_path / "route.geojson", tmp_path / "route.png"
    out = run_json(
        capsys,
        [
            "plan",
            CONE,
            "--start",
            START,
            "--goal",
            GOAL,
            "--battery-wh",
            str(TINY_WH),
            "--geojson",
            str(gj),
            "--plot",
            str(png),
        ],
    )
    feature = json.loads(gj.read_text())
    assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
    coords = feature["geometry"]["coordinates"]
    assert len(coords) == out["vertices"]
    assert coords[0] == pytest.approx([0.25, 3.0]) and coords[-1] == pytest.approx([3.0, 3.0])  # 2-D positions
    assert "crs_note" in feature  # switchback_hill has no CRS: positions are map metres
    assert feature["properties"]["energy_j"] == pytest.approx(out["energy_j"], rel=1e-12)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] > 300 and im.size[1] > 300
    assert out["written"] == {"geojson": str(gj), "plot": str(png)}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["route.geojson", "route.png"]  # no temporary files left


# ---- range ------------------------------------------------------------------------------------------------------


def test_range_one_way_and_out_and_back(capsys, cone, tmp_path):
    base = ["range", CONE, "--start", START, "--battery-wh", str(TINY_WH)]
    one_way = run_json(capsys, base)
    gj = tmp_path / "range.geojson"
    back = run_json(capsys, [*base, "--return", "--geojson", str(gj)])
    battery = planner.Battery(TINY_WH)
    for out, round_trip in ((one_way, False), (back, True)):
        expected = jsonable(planner.reachable(cone, (0.25, 3.0), battery, round_trip=round_trip).to_dict())
        for key, value in expected.items():
            assert out[key] == value, key
    assert 0 < back["area_m2"] <= one_way["area_m2"]
    assert back["farthest"]["distance_m"] <= one_way["farthest"]["distance_m"]
    collection = json.loads(gj.read_text())
    assert collection["type"] == "FeatureCollection"
    area = collection["features"][0]["properties"]
    assert area["role"] == "reachable_area" and area["area_m2"] == pytest.approx(back["area_m2"])

    assert main([*base, "--return"]) == 0
    text = capsys.readouterr().out
    assert "out and back" in text and f"{back['farthest']['distance_m']:.4g} m" in text
    assert f"{back['area_m2']:.4g} m^2" in text


def test_range_plot(capsys, tmp_path):
    png = tmp_path / "range.png"
    assert main(["range", CONE, "--start", "60,5", "--px", "--battery-wh", str(TINY_WH), "--plot", str(png)]) == 0
    assert f"wrote {png}" in capsys.readouterr().out
    assert png.read_bytes()[:4] == b"\x89PNG"


# ---- terrain info -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", TERRAINS, ids=lambda p: p.name)
def test_terrain_info_on_each_bundled_terrain(capsys, path):
    terrain = planner.load_terrain(path)
    info = terrain.info()
    out = run_json(capsys, ["terrain", "info", str(path)])
    steep = {k: out.pop(k) for k in ("incline_median_rad", "incline_max_rad", "too_steep_to_stand_fraction")}
    box = out.pop("bounds_lonlat_deg")
    assert box == (None if terrain.crs is None else pytest.approx(list(terrain.lonlat_bounds()), rel=1e-15))
    assert out == {"path": str(path), **jsonable(info)}
    # The steepness summary is planner.slopes' on the terrain's own surfaces (the default where it has none).
    mu = terrain.surface_arrays()[0] if terrain.has_surface_layers else 0.5
    if not terrain.has_surface_layers or getattr(terrain, "classes", None) is None:
        assert steep == jsonable(slope_summary(terrain, mu).to_dict())
    assert 0 <= steep["too_steep_to_stand_fraction"] <= 1
    assert main(["terrain", "info", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{info['name']}: {path}")
    assert f"{info['shape'][0]} rows x {info['shape'][1]} cols" in text
    assert (info["crs"] or "none") in text


def test_terrain_info_of_an_npy_needs_the_cell_size(capsys, tmp_path):
    path = tmp_path / "flat.npy"
    np.save(path, np.zeros((4, 5)))
    assert main(["terrain", "info", str(path)]) == 2
    assert "--cell-size" in capsys.readouterr().err
    out = run_json(capsys, ["terrain", "info", str(path), "--cell-size", "0.5"])
    assert out["shape"] == [4, 5] and out["cell_size_m"] == [0.5, 0.5]


# ---- errors and exit statuses -----------------------------------------------------------------------------------


@pytest.fixture
def walled(tmp_path):
    """A 10 x 10 .npy (no cell size in the file) cut in two by a column of NaN."""
    h = np.zeros((10, 10))
    h[:, 5] = np.nan
    path = tmp_path / "wall.npy"
    np.save(path, h)
    return str(path)


def one_line_error(stderr: str, command: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"hexcot {command}: error:") and "Traceback" not in stderr
    return lines[0]


@pytest.mark.parametrize(
    "argv, status, needles",
    [
        (["plan", CONE, "--start", "0.25;3", "--goal", GOAL], 2, ["--start", "X,Y"]),
        (["plan", CONE, "--start", START, "--goal", "3,nan"], 2, ["--goal", "finite"]),
        (["plan", CONE, "--start", "9,3", "--goal", GOAL], 2, ["--start", "outside the terrain"]),
        (
            ["plan", CONE, "--start", START, "--goal", GOAL, "--surface", "mud"],
            2,
            ["--surface", "mud", *sorted(SURFACES)],
        ),
        (["plan", "no/such/terrain.npz", "--start", START, "--goal", GOAL], 2, ["no/such/terrain.npz", "no such file"]),
        (["range", CONE, "--start", START, "--battery-wh", "-1"], 2, ["--battery-wh", "> 0"]),
    ],
    ids=["unparseable", "nan", "outside", "unknown-surface", "missing-file", "negative-battery"],
)
def test_bad_input_exits_2_with_one_line_naming_the_flag(argv, status, needles):
    proc = hexcot(*argv)
    assert proc.returncode == status and proc.stdout == ""
    line = one_line_error(proc.stderr, argv[0])
    for needle in needles:
        assert needle in line


def test_no_route_exits_3_with_the_reason(walled):
    proc = hexcot("plan", walled, "--cell-size", "0.1", "--px", "--start", "5,0", "--goal", "5,9")
    assert proc.returncode == 3 and proc.stdout == ""
    line = one_line_error(proc.stderr, "plan")
    assert "no route" in line and "reason: blocked" in line


@pytest.mark.parametrize(
    "argv, status, needles",
    [
        (["plan", "--start", "5,5", "--goal", "5,9", "--px"], 3, ["--start", "reason: start_impassable"]),
        (["plan", "--start", "5,0", "--goal", "5,5", "--px"], 3, ["--goal", "reason: goal_impassable"]),
        (["range", "--start", "5,5", "--px", "--battery-wh", "1"], 3, ["--start", "reason: start_impassable"]),
        (["plan", "--start", "10,0", "--goal", "5,4", "--px"], 2, ["--start", "outside the terrain"]),
        (["plan", "--start", "1.5,0", "--goal", "5,4", "--px"], 2, ["--start", "integer"]),
        (["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--mu", "0.5"], 2, ["--mu", "--ks"]),
        (["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--mu", "5", "--ks", "100"], 2, ["--mu", "range"]),
        (
            ["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--surface", "ice", "--mu", "0.5", "--ks", "9"],
            2,
            ["--surface", "--mu"],
        ),
        (["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--efficiency", "0.5"], 2, ["--battery-wh"]),
        (["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--plot", "map.jpg"], 2, ["--plot", ".png"]),
        (
            ["plan", "--start", "0.1,0.1", "--goal", "0.2,0.2", "--geojson", "no/such/dir/r.json"],
            2,
            ["--geojson", "does not exist"],
        ),
    ],
)
def test_errors_in_process(capsys, walled, argv, status, needles):
    assert main([argv[0], walled, "--cell-size", "0.1", *argv[1:]]) == status
    captured = capsys.readouterr()
    assert captured.out == ""
    line = one_line_error(captured.err, argv[0])
    for needle in needles:
        assert needle in line


def test_a_cliff_too_steep_everywhere_is_no_route(capsys, tmp_path):
    h = np.zeros((8, 8))
    h[:, 4:] = 5.0  # a 5 m step between 0.1 m cells
    path = tmp_path / "cliff.npy"
    np.save(path, h)
    assert main(["plan", str(path), "--cell-size", "0.1", "--px", "--start", "3,0", "--goal", "3,7"]) == 3
    assert "reason: too_steep" in one_line_error(capsys.readouterr().err, "plan")


def test_flag_errors_from_argparse_are_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", CONE, "--start", START, "--goal", GOAL, "--connectivity", "5"])
    assert exc.value.code == 2
    assert "--connectivity" in one_line_error(capsys.readouterr().err, "plan")
    assert main(["range", CONE, "--start", START]) == 2  # a budget is required: --battery-wh or --duration-s
    line = one_line_error(capsys.readouterr().err, "range")
    assert "--battery-wh" in line and "--duration-s" in line


# ---- sample terrains by name ------------------------------------------------------------------------------------


def test_a_sample_terrain_by_name_works_from_any_folder(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # no data/ here: the name resolves to the shipped file
    by_name = run_json(capsys, ["plan", "switchback_hill", "--start", START, "--goal", GOAL])
    assert by_name == run_json(capsys, ["plan", CONE, "--start", START, "--goal", GOAL])
    base = ["--start", START, "--battery-wh", str(TINY_WH)]
    assert run_json(capsys, ["range", "switchback_hill", *base]) == run_json(capsys, ["range", CONE, *base])
    for name in planner.SAMPLES:
        info = run_json(capsys, ["terrain", "info", name])
        assert info["path"] == str(planner.sample_path(name)) and info["name"] == name


def test_a_sample_terrain_by_name_through_the_entry_point(tmp_path):
    proc = hexcot("terrain", "info", "jacksboro", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith(f"jacksboro: {planner.sample_path('jacksboro')}\n")
    assert "EPSG:32616" in proc.stdout


def test_an_existing_path_wins_over_a_sample_name(capsys, monkeypatch, tmp_path):
    shutil.copy(DATA / "rubble.npz", tmp_path / "switchback_hill")  # a file called switchback_hill, without a suffix
    monkeypatch.chdir(tmp_path)
    assert main(["terrain", "info", "switchback_hill"]) == 2  # the loader reads this file (and refuses its name) ...
    line = one_line_error(capsys.readouterr().err, "terrain info")
    assert (
        line.startswith("hexcot terrain info: error: switchback_hill:") and "sample" not in line
    )  # ... not the sample


def test_neither_a_file_nor_a_sample_name_lists_the_sample_names(tmp_path):
    proc = hexcot("plan", "cone_hil", "--start", START, "--goal", GOAL, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    line = one_line_error(proc.stderr, "plan")
    assert "cone_hil: no such file" in line
    for name in planner.SAMPLES:
        assert name in line


# ---- help and serve ---------------------------------------------------------------------------------------------


def test_help_documents_units_conventions_and_exit_statuses():
    top = hexcot("--help")
    assert top.returncode == 0
    for needle in ("plan", "range", "terrain", "serve", "x east, y north", "radians, positive uphill", "3 no route"):
        assert needle in " ".join(top.stdout.split()), needle
    proc = hexcot("serve", "--help")
    assert proc.returncode == 0 and proc.stderr == ""
    for flag in ("--host", "--port", "--workers", "--data-dir"):
        assert flag in proc.stdout


def test_plan_help_says_which_order_px_takes(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "ROW,COL" in text and "row first" in text and "mechanical energy" in text


@pytest.fixture
def fake_server(monkeypatch):
    """api.server stand-in (the real one starts uvicorn): records the call, or fails like serve() does."""
    calls = []
    module = types.ModuleType("hexcot.api.server")

    def serve(**kwargs):
        calls.append(kwargs)
        if module.fail:
            raise SystemExit(module.fail)

    module.serve, module.fail = serve, None
    monkeypatch.setitem(sys.modules, "hexcot.api.server", module)
    return module, calls


def test_serve_passes_the_flags_and_reports_a_failure_to_start(capsys, fake_server):
    module, calls = fake_server
    assert main(["serve", "--port", "9000", "--workers", "2", "--data-dir", "/srv/terrains"]) == 0
    assert calls == [{"port": 9000, "workers": 2, "data_dir": "/srv/terrains"}]  # unset flags: serve()'s defaults
    module.fail = "port 9000 is already in use"
    assert main(["serve", "--port", "9000"]) == 1
    assert one_line_error(capsys.readouterr().err, "serve") == "hexcot serve: error: port 9000 is already in use"
    with pytest.raises(SystemExit) as exc:
        main(["serve", "--port", "70000"])
    assert exc.value.code == 2 and "--port" in capsys.readouterr().err


def test_same_start_and_goal_is_a_one_vertex_route(capsys):
    out = run_json(capsys, ["plan", CONE, "--start", GOAL, "--goal", GOAL])
    assert out["vertices"] == 1 and out["energy_j"] == 0.0 and out["mean_cot"] is None  # NaN has no JSON form
    assert main(["plan", CONE, "--start", GOAL, "--goal", GOAL]) == 0
    text = capsys.readouterr().out
    assert "  time         0 s (the start is the goal: a route of no moves)\n" in text and "mean speed" not in text
    assert "  mean COT     n/a (no distance walked)\n" in text
    assert math.isnan(planner.plan_route(planner.load_terrain(CONE), (3.0, 3.0), (3.0, 3.0)).mean_cot)
