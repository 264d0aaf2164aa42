"""The hexcot CLI through its real entry point: sim output, JSON keys, one-line errors for bad flags, and the
mapping of exceptions to exit statuses (bad input 2, no route 3, I/O 1, a bug 1 "internal error")."""

import json
import os
import subprocess
import sys

import pytest

from hexcot.api.cli import CliError, main
from hexcot.costmodel.errors import HexcotError, ParameterError
from hexcot.planner import NoRouteError

SIM_KEYS = {
    "speed_mps",
    "cot",
    "cot_no_regen",
    "coc",
    "input_j",
    "sliding_j",
    "gravity_j",
    "kinetic_j",
    "elastic_j",
    "balance_error",
    "cycles",
    "feasible",
}


def test_sim_json_has_the_documented_fields(capsys):
    assert main(["sim", "--slope", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert SIM_KEYS <= set(out)
    assert out["feasible"] is True and 0.3 < out["speed_mps"] < 0.4
    total = out["sliding_j"] + out["gravity_j"] + out["kinetic_j"] + out["elastic_j"]
    assert total == pytest.approx(out["input_j"], rel=1e-4)


def test_a_downhill_sim_shares_out_the_energy_gravity_releases(capsys):
    from hexcot.costmodel import simulate

    r = simulate(slope=-0.2)
    assert r.input_j < 0 < -r.gravity_j  # the legs brake: the input work is no base for shares (they were nan%)
    assert main(["sim", "--slope", "-0.2"]) == 0
    text = capsys.readouterr().out
    assert "nan" not in text
    released = -r.gravity_j
    assert f"shares of the {released:.4e} J gravity releases a cycle" in text
    assert f"sliding_j {r.sliding_j:.4e} ({r.sliding_j / released:.1%})" in text
    assert f"gravity_j {r.gravity_j:.4e} (the source)" in text
    assert f"braking_j {-r.input_j:.4e} ({-r.input_j / released:.1%})" in text
    shares = [r.sliding_j, r.elastic_j, r.kinetic_j, -r.input_j]
    assert sum(shares) / released == pytest.approx(1.0, abs=1e-3)  # the energy balance, to its error
    assert main(["sim", "--slope", "0.2"]) == 0  # uphill: shares of the input work, as ever
    fr = simulate(slope=0.2).fractions
    assert f"({fr['sliding']:.1%})" in capsys.readouterr().out


def test_sim_rigid_and_infeasible(capsys):
    assert main(["sim", "--rigid", "--slope", "0.6", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is False and out["cot"] is None  # inf has no JSON form
    assert main(["sim", "--slope", "0.6"]) == 0
    assert "infeasible" in capsys.readouterr().out


def test_sim_on_a_plane_prints_the_course_fields_and_the_reason(capsys):
    from hexcot.costmodel import simulate

    assert main(["sim", "--incline", "0.3", "--course", "1.5707963267948966", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = simulate(incline=0.3, course=1.5707963267948966)
    assert out["incline_rad"] == 0.3 and out["crab_rad"] == r.crab < 0 and out["cot"] == r.cot
    assert out["sliding_along_j"] + out["sliding_lateral_j"] == pytest.approx(out["sliding_j"], rel=1e-12)
    assert main(["sim", "--incline", "0.47", "--course", "0.5"]) == 0
    assert "infeasible (slides)" in capsys.readouterr().out
    assert main(["sim", "--incline", "0.2"]) == 0  # course 0: the fall line, as --slope 0.2
    assert "slope 0.2 rad" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sim", "--course", "1"], "--course goes with --incline"),
        (["sim", "--slope", "0.1", "--incline", "0.1"], "not both"),
        (["sim", "--rigid", "--incline", "0.1"], "--rigid"),
        (["sim", "--incline", "-0.1"], "'incline' must be finite and >= 0"),
    ],
)
def test_sim_plane_flags_that_do_not_go_together(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["sim", "--mu", "0"], "--mu"),
        (["sim", "--mu", "-1"], "--mu"),
        (["sim", "--slope", "nan"], "--slope"),
        (["sim", "--mass", "-0.03"], "--mass"),
        (["sim", "--ks", "abc"], "--ks"),
        (["sim", "--slope", "2"], "slope"),
        (["sim", "--mass", "1e-300"], "'mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300"),  # was a crash
        (["sim", "--freq", "1e-300"], "'freq' must be finite and >= 0.1 and <= 100 [Hz]: 1e-300"),
    ],
)
def test_bad_values_exit_nonzero_naming_the_flag(argv, flag, capsys):
    # in process: the parsing and its messages are the CLI's own (an exception other than the exit would fail the
    # test); the same through the real entry point: test_a_bad_value_through_the_entry_point_is_one_line
    try:
        status = main(argv)  # a value the checks refuse
    except SystemExit as exit_:  # a value the parser refuses
        status = exit_.code
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("hexcot sim: error:")


def test_a_bad_value_through_the_entry_point_is_one_line():
    argv = ["sim", "--mass", "1e-300"]  # was a ZeroDivisionError
    proc = subprocess.run([sys.executable, "-m", "hexcot.api.cli", *argv], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = "hexcot sim: error: 'mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300"
    assert proc.stderr.strip().splitlines() == [line]


ERR, BUG = "hexcot sim: error: ", "hexcot sim: internal error, please report: "


@pytest.mark.parametrize(
    "error, status, line",
    [
        (ParameterError("'mass' must be finite and > 0: -1.0"), 2, ERR + "'mass' must be finite and > 0: -1.0"),
        (CliError("--robot-file r.json: not valid JSON"), 2, ERR + "--robot-file r.json: not valid JSON"),
        (NoRouteError("no route: walled in", "blocked"), 3, ERR + "no route: walled in (reason: blocked)"),
        (FileNotFoundError(2, "No such file or directory", "r.json"), 1, ERR + "No such file or directory: r.json"),
        (KeyboardInterrupt(), 130, ERR + "interrupted"),
        (ValueError("boom"), 1, BUG + "ValueError: boom"),  # a bare ValueError is a bug, not bad input
        (KeyError("mass"), 1, BUG + "KeyError: 'mass'"),
        (TypeError("unsupported operand\n  on two lines"), 1, BUG + "TypeError: unsupported operand on two lines"),
    ],
    ids=["parameter-error", "cli-error", "no-route", "os-error", "interrupt", "value-error", "key-error", "type-error"],
)
def test_exceptions_map_to_exit_statuses(capsys, monkeypatch, error, status, line):
    def fail(args):
        raise error

    monkeypatch.setattr("hexcot.api.cli.model.cmd_sim", fail)
    monkeypatch.delenv("HEXCOT_DEBUG", raising=False)
    assert main(["sim"]) == status
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == line + "\n"  # one line, no traceback


def test_cli_error_is_a_hexcot_error():
    assert issubclass(CliError, HexcotError) and issubclass(CliError, ValueError)


def test_hexcot_debug_lets_a_bug_through(capsys, monkeypatch):
    def fail(args):
        raise ValueError("boom")

    monkeypatch.setattr("hexcot.api.cli.model.cmd_sim", fail)
    monkeypatch.setenv("HEXCOT_DEBUG", "1")
    with pytest.raises(ValueError, match="boom"):
        main(["sim"])
    monkeypatch.setenv("HEXCOT_DEBUG", "0")  # only 1 turns it on
    assert main(["sim"]) == 1
    assert capsys.readouterr().err == BUG + "ValueError: boom\n"


def test_hexcot_debug_changes_nothing_for_bad_input(tmp_path):
    robot = tmp_path / "robot.json"
    robot.write_text('{"no_such_field": 1}')
    argv = [
        sys.executable,
        "-m",
        "hexcot.api.cli",
        "table",
        "build",
        "--robot-file",
        str(robot),
        "--quiet",
        "--out",
        str(tmp_path / "t.npz"),
    ]
    for env in ({}, {"HEXCOT_DEBUG": "1"}):
        proc = subprocess.run(argv, capture_output=True, text=True, env={**os.environ, **env})
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert proc.stderr.startswith("hexcot table build: error: unknown robot parameter(s)")
