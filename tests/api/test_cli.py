"""The hexcot CLI through its real entry point: sim output, JSON keys, and one-line errors for bad flags."""

import json
import subprocess
import sys

import pytest

from hexcot.api.cli import main

SIM_KEYS = {"speed_mps", "cot", "cot_no_regen", "coc", "input_j", "sliding_j", "gravity_j", "kinetic_j",
            "elastic_j", "balance_error", "cycles", "feasible"}


def test_sim_json_has_the_documented_fields(capsys):
    assert main(["sim", "--slope", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert SIM_KEYS <= set(out)
    assert out["feasible"] is True and 0.3 < out["speed_mps"] < 0.4
    total = out["sliding_j"] + out["gravity_j"] + out["kinetic_j"] + out["elastic_j"]
    assert total == pytest.approx(out["input_j"], rel=1e-4)


def test_sim_rigid_and_infeasible(capsys):
    assert main(["sim", "--rigid", "--slope", "0.6", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is False and out["cot"] is None  # inf has no JSON form
    assert main(["sim", "--slope", "0.6"]) == 0
    assert "infeasible" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["sim", "--mu", "0"], "--mu"),
        (["sim", "--mu", "-1"], "--mu"),
        (["sim", "--slope", "nan"], "--slope"),
        (["sim", "--mass", "-0.03"], "--mass"),
        (["sim", "--ks", "abc"], "--ks"),
        (["sim", "--slope", "2"], "slope"),
    ],
)
def test_bad_values_exit_nonzero_naming_the_flag(argv, flag):
    proc = subprocess.run([sys.executable, "-m", "hexcot.api.cli", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert flag in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("hexcot sim: error:")
