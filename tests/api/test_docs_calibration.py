"""docs/calibration.md's worked example is what hexcot gives today: its script run, then each hexcot command of its
console blocks, whose output must be the one shown, line for line."""

import re
import shlex
from pathlib import Path

from hexcot.api.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "calibration.md"
BLOCK = re.compile(r"```(python|console)\n(.*?)```", re.S)


def test_the_worked_example_is_what_hexcot_prints(tmp_path, monkeypatch, capsys):
    blocks = BLOCK.findall(DOC.read_text(encoding="utf-8"))
    script = next(body for kind, body in blocks if kind == "python" and "synthetic_log" in body)
    runs = [body for kind, body in blocks if kind == "console" and body.startswith("$ hexcot ") and "\n" in body]
    runs = [r for r in runs if not r.startswith("$ hexcot calibrate --robot-file F.json")]  # the synopsis
    assert len(runs) == 3  # calibrate, calibrate --fix-gearbox-efficiency, plan
    monkeypatch.chdir(tmp_path)
    exec(compile(script, str(DOC), "exec"), {})
    for run in runs:
        command, *shown = run.rstrip("\n").split("\n")
        assert main(shlex.split(command[2:])[1:]) == 0, command
        assert capsys.readouterr().out.rstrip("\n").split("\n") == shown, command
