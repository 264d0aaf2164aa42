"""hexcot calibrate through the real entry point: the fitted parameters with their sds (the issue's JSON names),
the calibrated robot file usable at once by hexcot plan, FILE@TERRAIN, the plot, and one-line errors (exit 2)."""

import json

import numpy as np
import pytest

from hexcot.api.cli import main
from hexcot.costmodel.catalog import parse_robot_json
from hexcot.costmodel.electrical import ElectricalModel
from hexcot.planner import Terrain, save_terrain
from hexcot.planner import calibrate as cal
from hexcot.planner.graph import default_table

TRUE = ElectricalModel(idle_power_w=0.05, efficiency=0.4)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A terrain file, two CSV logs of the paper's robot with TRUE's electrical side, and a robot file whose
    electrical guesses are wrong (to be calibrated)."""
    d = tmp_path_factory.mktemp("calib")
    table = default_table()
    yy, xx = np.mgrid[0:41, 0:41] * 0.25
    terrain = Terrain(np.exp(-((xx - 5) ** 2 + (yy - 5) ** 2) / 8.0), 0.25, name="bump")
    save_terrain(terrain, d / "bump.npz")
    rng = np.random.default_rng(3)
    logs = []
    for i in range(2):
        log = cal.synthetic_log(
            terrain, rng.uniform(1, 9, size=(5, 2)), table=table, electrical=TRUE, duration_s=300, noise_w=0.01,
            seed=i,
        )  # fmt: skip
        logs.append(str(cal.write_csv(log, d / f"run{i}.csv")))
    robot = d / "robot.json"
    robot.write_text(json.dumps({"params": table.robot.to_dict(), "electrical": {"idle_power_w": 1, "efficiency": 1}}))
    return {"dir": d, "terrain": str(d / "bump.npz"), "logs": logs, "robot": str(robot)}


def test_json_gives_each_parameter_with_its_sd_and_writes_a_robot_file(files, capsys):
    out = files["dir"] / "new.json"
    argv = ["calibrate", "--robot-file", files["robot"], "--terrain", files["terrain"], "--out", str(out), "--json"]
    for log in files["logs"]:
        argv += ["--log", log]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)
    for name, truth in (("idle_power_w", 0.05), ("efficiency", 0.4)):
        assert abs(got[name] - truth) <= 3 * got[f"{name}_sd"], (name, got[name], got[f"{name}_sd"])
    assert got["r2"] > 0.99 and got["n_stretches"] == 30 and got["warnings"] == []
    assert got["written"] == {"robot_file": str(out)}
    params, model, name, _ = parse_robot_json(json.loads(out.read_text()))
    assert name == "robot"
    assert model.idle_power_w == got["idle_power_w"] and model.efficiency == got["efficiency"]


def test_human_summary_and_the_file_used_at_once_by_plan(files, capsys):
    out = files["dir"] / "new2.json"
    plot = files["dir"] / "fit.png"
    log0, log1 = files["logs"]
    argv = ["calibrate", "--robot-file", files["robot"], "--log", f"{log0}@{files['terrain']}"]
    argv += ["--log", f"{log1}@{files['terrain']}", "--out", str(out), "--plot", str(plot)]
    assert main(argv) == 0  # no --terrain: each log names its own
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0] == "hexcot calibrate: robot robot, scalar drivetrain; 2 log(s), 30 stretches of 20 s"
    assert lines[1].startswith("  idle_power_w         0.0") and " +/- " in lines[1] and lines[1].endswith(" W")
    assert lines[2].startswith("  efficiency           0.")
    assert lines[3].startswith("  r2                   0.99")
    assert lines[4].startswith("  held out             run0.csv: R^2 0.9")
    assert lines[-2:] == [f"wrote {out}", f"wrote {plot}"]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the calibrated file drives the battery objective straight away
    argv = ["plan", files["terrain"], "--start", "1,1", "--goal", "9,9", "--robot-file", str(out)]
    assert main([*argv, "--objective", "battery", "--json"]) == 0
    route = json.loads(capsys.readouterr().out)
    model = parse_robot_json(json.loads(out.read_text()))[1]
    split = route["energy_split"]
    assert split["electronics_j"] == pytest.approx(model.idle_power_w * route["duration_s"], rel=1e-9)
    assert split["legs_j"] + split["motor_losses_j"] == pytest.approx(route["energy_j"] / model.efficiency, rel=1e-6)


def test_bad_log_exits_2_naming_the_file_and_row(files, capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,x_m,y_m,power_w\n0,1,1,1\n2,1,1,1\n1,1,1,1\n")
    argv = ["calibrate", "--robot-file", files["robot"], "--terrain", files["terrain"], "--log", str(bad)]
    assert main([*argv, "--out", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hexcot calibrate: error: ") and "bad.csv: 'time_s' must increase strictly" in err
    assert "(unsorted times): row 3" in err
    assert not (tmp_path / "x.json").exists()


def test_a_log_without_a_terrain_or_a_file_is_refused(files, capsys, tmp_path):
    argv = ["calibrate", "--robot-file", files["robot"], "--log", files["logs"][0], "--out", str(tmp_path / "x")]
    assert main(argv) == 2
    assert "give --terrain, or the log's own terrain as --log" in capsys.readouterr().err
    argv = ["calibrate", "--robot-file", files["robot"], "--terrain", files["terrain"], "--log", "nope.csv"]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert "--log nope.csv: no such file or folder" in capsys.readouterr().err


def test_the_calibrated_robot_file_carries_its_uncertainty_drawn_by_samples(files, capsys):
    out = files["dir"] / "new3.json"
    argv = ["calibrate", "--robot-file", files["robot"], "--terrain", files["terrain"], "--out", str(out), "--json"]
    for log in files["logs"]:
        argv += ["--log", log]
    assert main(argv) == 0
    fit = json.loads(capsys.readouterr().out)
    block = json.loads(out.read_text())["uncertainty"]
    assert block["idle_power_w_sd"] == fit["idle_power_w_sd"] and block["efficiency_sd"] == fit["efficiency_sd"]
    assert block["correlation"] == fit["correlation"]
    plan = ["plan", files["terrain"], "--start", "1,1", "--goal", "9,9", "--robot-file", str(out), "--objective",
            "battery", "--battery-wh", "0.01", "--samples", "6", "--json"]  # fmt: skip
    assert main(plan) == 0
    got = json.loads(capsys.readouterr().out)["uncertainty"]
    assert got["idle_power_w"]["sd"] == fit["idle_power_w_sd"] and got["efficiency"]["mean"] == fit["efficiency"]
    assert got["model_correlation"]["matrix"][0][1] == fit["correlation"]["matrix"][0][1]
    assert main([*plan[:-1], "--idle-power-sd", "0.01", "--json"]) == 0  # the flags' spreads instead
    assert json.loads(capsys.readouterr().out)["uncertainty"].get("model_correlation") is None
