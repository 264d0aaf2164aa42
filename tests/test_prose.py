"""Prose that states a constant or a sample terrain's grid says what the code and the files say: EXACT_MAX, the
library's and the service's most waypoints, and each sample terrain's rows x cols, cell size, heights and UTM
zone as it loads (planner.samples.describe), wherever README.md, docs/, data/README.md, benchmarks/ or the
package's own text state them. The CHANGELOG is history and is not read."""

import re
from pathlib import Path

import pytest

from hexcot.api.schemas import SERVICE_MAX_WAYPOINTS
from hexcot.planner import SAMPLES, load_terrain
from hexcot.planner.mission import EXACT_MAX, MAX_WAYPOINTS
from hexcot.planner.samples import describe

ROOT = Path(__file__).resolve().parents[1]
PROSE = [
    ROOT / "README.md",
    ROOT / "data" / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "benchmarks").glob("*.py")),
    *sorted((ROOT / "api").rglob("*.py")),
    *sorted((ROOT / "planner").rglob("*.py")),
    *sorted((ROOT / "api" / "static").glob("*.js")),
    *sorted((ROOT / "api" / "static").glob("*.html")),
]


def text(path: Path) -> str:
    """The file with its line breaks and indentation as single spaces (a sentence may wrap)."""
    return re.sub(r"\s+", " ", path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def terrains():
    return {name: load_terrain(name) for name in SAMPLES}


def statements(pattern: str):
    """(file, match) for every match of ``pattern`` in the prose."""
    for path in PROSE:
        for m in re.finditer(pattern, text(path)):
            yield path.relative_to(ROOT), m


def test_exact_max_is_stated_as_it_is():
    found = [*statements(r"exact up to (\d+) waypoints"), *statements(r"`EXACT_MAX` = (\d+)")]
    assert len(found) >= 3  # README, docs/api.md, docs/planner.md
    wrong = [(str(p), m.group(0)) for p, m in found if int(m.group(1)) != EXACT_MAX]
    assert not wrong, f"EXACT_MAX is {EXACT_MAX}"


def test_the_library_and_the_service_limits_on_waypoints_are_stated_as_they_are():
    lib = list(statements(r"`MAX_WAYPOINTS` = (\d+)"))
    assert lib and all(int(m.group(1)) == MAX_WAYPOINTS for _, m in lib)
    doc = text(ROOT / "docs" / "api.md")
    service = re.findall(r"(?<!exact )(?:up to|at most) (\d+) waypoints", doc)
    assert len(service) >= 2 and {int(n) for n in service} == {SERVICE_MAX_WAYPOINTS}


GRID = re.compile(r"(\d+) x (\d+) cells|(\d+)\^2 cells")
CELL = re.compile(r"cells of (\d+(?:\.\d+)?) m\b")
ZONE = re.compile(r"zone (\d+)([NS])\b")


def _windows(name: str, body: str):
    """The text after each mention of a sample terrain, up to the next mention of another one (or 160 chars)."""
    others = [n for n in SAMPLES if n != name]
    spoken = {"jacksboro": r"jacksboro", "switchback_hill": r"switchback[_ ]hill", "cone_hill": r"cone[_ ]hill"}
    for m in re.finditer(spoken.get(name, name), body, re.I):
        window = body[m.end() : m.end() + 160]
        cut = [window.lower().find(o.replace("_", " ")) for o in others] + [window.lower().find(o) for o in others]
        cut = [c for c in cut if c >= 0]
        yield window[: min(cut)] if cut else window


def test_sample_terrains_are_described_as_they_load(terrains):
    checked = []
    for name, t in terrains.items():
        rows, cols = t.heights.shape
        zone = (t.info().get("reprojection") or {}).get("utm_zone")
        for path in PROSE:
            for window in _windows(name, text(path)):
                for g in GRID.finditer(window):
                    said = (int(g.group(1)), int(g.group(2))) if g.group(1) else (int(g.group(3)),) * 2
                    assert said == (rows, cols), f"{path.name}: {name} {g.group(0)!r}, it loads as {describe(t)}"
                    checked.append((path.name, name, g.group(0)))
                for c in CELL.finditer(window):
                    digits = len(c.group(1).partition(".")[2])
                    assert float(c.group(1)) == round(float(t.dx), digits), f"{path.name}: {name} {c.group(0)!r}"
                for z in ZONE.finditer(window):
                    assert zone == z.group(1) + z.group(2), f"{path.name}: {name} {z.group(0)!r}, {describe(t)}"
    # the statements this guards: the start-up notes and the benchmark of the CLI, the README's speed table
    assert {("startup.md", "jacksboro"), ("bench_cli.py", "jacksboro"), ("README.md", "jacksboro")} <= {
        (p, n) for p, n, _ in checked
    }


def _rounded(value: float, like: str) -> float:
    return round(value, len(like.partition(".")[2]))


def test_the_data_readme_table_is_the_files(terrains):
    rows = re.findall(
        r"^\| `terrains/(\w+)\.\w+` \| ([^|]+) \| ([^|]+) \| ([^|]+) \|",
        (ROOT / "data" / "README.md").read_text(),
        re.M,
    )
    assert {r[0] for r in rows} == set(SAMPLES)
    for name, grid, cell, heights in rows:
        t = terrains[name]
        loaded = [part.split(" after loading")[0] for part in (grid, cell, heights)]
        if "after loading" in grid:  # the DEM: the file's figures, then the loaded terrain's
            loaded = [part.split("; ")[-1].replace(" after loading", "") for part in (grid, cell, heights)]
        r, c = (int(v) for v in re.match(r"(\d+) x (\d+)", loaded[0]).groups())
        assert (r, c) == t.heights.shape, name
        size = re.match(r"(\d+(?:\.\d+)?) m", loaded[1]).group(1)
        assert float(size) == _rounded(float(t.dx), size), name
        lo, hi = re.match(r"(\d+(?:\.\d+)?) \.\. (\d+(?:\.\d+)?) m", loaded[2]).groups()
        assert (float(lo), float(hi)) == (_rounded(t.height_range[0], lo), _rounded(t.height_range[1], hi)), name
