"""The README cannot rot: every command in its ```console blocks is run here and its shown output checked.

* `$ hexcot ...`: run through the installed entry point (cwd: a temporary folder with `data/` linked in);
  stdout must equal the lines shown under it, exactly.
* `$ curl ...`: run against a real `hexcot serve` on a free port; the JSON shown (possibly a subset of the
  response's keys) must match the real response, numbers to 1e-9 relative.
* ```python blocks: executed (same cwd).
* `$ make run` / `$ make test`: the set-up commands; CI runs `make test` itself, and `make run` is the service
  the e2e tests start. Any other command fails this test.
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from live_server import LiveServer

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SETUP = {"make run", "make test"}


def console_blocks(text: str) -> list[list[tuple[str, list[str]]]]:
    blocks = []
    for body in re.findall(r"```console\n(.*?)```", text, flags=re.S):
        cmds: list[tuple[str, list[str]]] = []
        for line in body.splitlines():
            if line.startswith("$ "):
                cmds.append((line[2:].strip(), []))
            elif cmds:
                cmds[-1][1].append(line.rstrip())
        blocks.append(cmds)
    return blocks


def commands():
    return [c for block in console_blocks(README.read_text()) for c in block]


def hexcot_argv() -> list[str]:
    exe = Path(sys.executable).with_name("hexcot")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "hexcot.api.cli"]


def test_readme_has_only_checked_commands():
    cmds = commands()
    assert any(c.startswith("hexcot plan") for c, _ in cmds)
    assert {c for c, _ in cmds if c.startswith("make")} <= SETUP
    for c, _ in cmds:
        assert c.startswith(("hexcot ", "curl ", "make ")), f"README command nobody checks: {c}"


OUTPUT_FLAGS = {"--plot": "", "--raster": "", "--geojson": "", "--out": "", "--plots": "/any.png"}
"""The flags by which a README command writes a file (--plots: a folder of them)."""


def test_readme_outputs_are_ignored_by_git():
    # a user who runs the README's examples in the clone gets no untracked files (the test runs them elsewhere)
    outputs = []
    for cmd, _ in commands():
        argv = shlex.split(cmd)
        outputs += [argv[i + 1] + OUTPUT_FLAGS[a] for i, a in enumerate(argv[:-1]) if a in OUTPUT_FLAGS]
    assert {"route.png", "mission.png", "hour.tif", "legs.nc", "legs-plots/any.png"} <= set(outputs)
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git clone")
    proc = subprocess.run(["git", "check-ignore", *outputs], cwd=ROOT, capture_output=True, text=True)
    assert sorted(proc.stdout.split()) == sorted(outputs), proc.stderr


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    (d / "data").symlink_to(ROOT / "data")
    return d


@pytest.mark.parametrize(
    "cmd, expected",
    [c for c in commands() if c[0].startswith("hexcot ")],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_readme_hexcot_command_output(cmd, expected, workdir):
    argv = hexcot_argv() + shlex.split(cmd)[1:]
    # robots added and tables built here stay here (not data/: the repository's, linked in)
    env = dict(os.environ, HEXCOT_CACHE_DIR=str(workdir / "cache"), HEXCOT_DATA_DIR=str(workdir / "user-data"))
    proc = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=120, env=env)
    # A command shown failing (no route: exit 3) shows its one-line error, which goes to stderr.
    assert proc.returncode in (0, 3), proc.stderr
    shown = proc.stdout if proc.returncode == 0 else proc.stderr
    got = [line.rstrip() for line in shown.rstrip("\n").splitlines()]
    want = list(expected)
    while want and want[-1] == "":
        want.pop()
    assert got == want


def test_readme_python_blocks_run(workdir):
    for code in re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S):
        cwd = os.getcwd()
        os.chdir(workdir)
        try:
            exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
        finally:
            os.chdir(cwd)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("readme-data")) as srv:
        yield srv.base


def _subset(want, got, path="$"):
    if isinstance(want, dict):
        assert isinstance(got, dict), path
        for k, v in want.items():
            assert k in got, f"{path}.{k} missing"
            _subset(v, got[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        for i, (a, b) in enumerate(zip(want, got, strict=True)):
            _subset(a, b, f"{path}[{i}]")
    elif isinstance(want, float) and isinstance(got, (int, float)):
        assert math.isclose(want, got, rel_tol=1e-9, abs_tol=1e-12), f"{path}: {want} != {got}"
    else:
        assert want == got, f"{path}: {want!r} != {got!r}"


@pytest.mark.skipif(shutil.which("curl") is None, reason="curl is not installed")
@pytest.mark.parametrize(
    "cmd, expected",
    [c for c in commands() if c[0].startswith("curl ")],
    ids=lambda v: v[:60] if isinstance(v, str) else "",
)
def test_readme_curl_command_output(cmd, expected, server, workdir):
    cmd = cmd.replace("http://127.0.0.1:8000", server)
    proc = subprocess.run(
        cmd,
        shell=True,
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}"),
    )
    assert proc.returncode == 0, proc.stderr
    _subset(json.loads("\n".join(expected)), json.loads(proc.stdout))
