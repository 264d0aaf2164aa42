"""The model commands of the CLI (hexcot table build, cot, reproduce) through hexcot.api.cli.main: what they
write and print; the physics behind them is tested in tests/costmodel/."""

import json
import math
import zipfile

import pytest

from hexcot.api.cli import main
from hexcot.costmodel import CotTable, simulate


def test_cli_table_build_and_cot(tmp_path, capsys):
    out = tmp_path / "cli.npz"
    assert (
        main(
            [
                "table",
                "build",
                "--out",
                str(out),
                "--slopes",
                "0,0.1,0.2",
                "--mu",
                "0.5,0.7",
                "--ks",
                "log:100:1000:2",
                "--quiet",
            ]
        )
        == 0
    )
    t = CotTable.load(out)
    # --slopes builds the fall line: inclines |slope|, courses 0 (up) and pi (down).
    assert t.inclines.tolist() == [0.0, 0.1, 0.2] and t.courses.tolist() == [0.0, math.pi]
    assert t.kss.tolist() == [100.0, 1000.0]
    assert main(["cot", "--slope", "0.1", "--mu", "0.5", "--ks", "100", "--table", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["cot"] == pytest.approx(simulate(slope=0.1).cot_no_regen, rel=1e-12) and got["feasible"]
    png = tmp_path / "curve.png"
    assert main(["cot", "--curve", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["cot", "--slope", "0.1", "--mu", "3"]) == 2
    assert "'mu' must be within" in capsys.readouterr().err
    with zipfile.ZipFile(out) as zf:  # no pickled object arrays inside
        assert all(name.endswith(".npy") for name in zf.namelist())


def test_cli_table_build_draws_its_progress_bar_only_on_a_terminal(tmp_path, capsys):
    out = tmp_path / "t.npz"
    argv = ["table", "build", "--out", str(out), "--slopes", "0,0.1", "--mu", "0.5,0.7", "--ks", "100,1000"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # stderr is not a terminal here: no bar
    assert captured.out.startswith(f"wrote {out}: 16 grid points")  # 2 inclines x 2 courses (up, down) x 2 x 2


def test_cli_reproduce_passes_its_flags_and_says_what_it_wrote(tmp_path, capsys, monkeypatch):
    import hexcot.costmodel.reproduce as reproduce_module

    calls = []

    def fake(out_dir, quick=False):  # the real run is tests/costmodel/test_reproduce.py's (and the wheel smoke's)
        calls.append((str(out_dir), quick))
        return tmp_path / "reproduction.md"

    monkeypatch.setattr(reproduce_module, "reproduce", fake)
    assert main(["reproduce", "--out", str(tmp_path), "--quick"]) == 0
    assert calls == [(str(tmp_path), True)]
    assert capsys.readouterr().out == f"wrote {tmp_path / 'reproduction.md'}\n"


def test_progress_bar_on_a_terminal_counts_up_to_the_total():
    import io

    from hexcot.api.cli.progress import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    bar = ProgressBar(quiet=False, stream=stream)
    for done in (32, 64, 80):
        bar(done, 80)
    bar.close()
    text = stream.getvalue()
    assert text.count("\r[") == 3 and "100.0% 80/80 grid points" in text and text.endswith("\n")
    quiet = Tty()
    ProgressBar(quiet=True, stream=quiet)(80, 80)
    assert quiet.getvalue() == ""


def test_cli_table_check_prints_the_error_percentiles(tmp_path, capsys):
    out = tmp_path / "small.npz"
    argv = ["table", "build", "--out", str(out), "--inclines", "0,0.1,0.2,0.3,0.4,0.5", "--courses", "0,1.5708,3.1416"]
    assert main([*argv, "--mu", "0.4,0.6", "--ks", "50,500", "--quiet"]) == 0
    assert main(["table", "check", "--table", str(out), "--points", "4", "--seed", "1", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["points"] == 4 and got["seed"] == 1 and got["far"]["points"] + got["near"]["points"] == 4
    assert set(got["far"]["cot_error"]) == {"p50", "p95", "max"}
    argv = ["table", "check", "--table", str(out), "--points", "4", "--interpolation", "normalised"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("4 points (seed 0, normalised) against direct simulation") and "COT error" in text
    assert main(["table", "check", "--table", str(out), "--points", "0"]) == 2
    assert "--points must be >= 1" in capsys.readouterr().err
