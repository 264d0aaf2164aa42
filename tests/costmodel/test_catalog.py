"""costmodel.catalog: robots as data, one table per robot built once, the presets' shipped tables, and refusals."""

import math
import os

import numpy as np
import pytest

from hexcot.costmodel import catalog as catalog_module
from hexcot.costmodel.catalog import RobotCatalog, grid_from_dict, table_key
from hexcot.costmodel.errors import CatalogError, ParameterError, RobotNotFound, TableError
from hexcot.costmodel.params import ROBOT_PRESETS, RobotParams
from hexcot.costmodel.table import MODEL_VERSION, CotTable, TableGrid, build_table

# A grid that builds in about a second; tables on it are what the tests compare.
SMALL = TableGrid(
    inclines=(0.0, 0.1, 0.2, 0.3), courses=(0.0, math.pi / 2, math.pi), mus=(0.3, 0.5, 0.8), kss=(50.0, 100.0, 1e3)
)
MINE = RobotParams(mass=0.045, freq=12.0)


@pytest.fixture
def cat(tmp_path):
    return RobotCatalog(tmp_path, SMALL)


def test_the_key_names_the_robot_the_grid_and_the_model_version():
    k = table_key(MINE, SMALL)
    assert k == table_key(RobotParams.from_dict(MINE.to_dict()), SMALL) and len(k) == 16
    assert k != table_key(MINE.replace(freq=12.5), SMALL)
    coarser = TableGrid(inclines=(0.0, 0.1, 0.2), courses=SMALL.courses, mus=SMALL.mus, kss=SMALL.kss)
    assert k != table_key(MINE, coarser)
    assert k != table_key(MINE, SMALL, MODEL_VERSION + "x")


def test_presets_are_always_there_and_use_the_shipped_tables(cat):
    assert cat.names()[:2] == ["paper-30g", "heavy-60g"]
    for name in ("paper-30g", "heavy-60g"):
        robot = cat.get(name)
        assert robot.preset and robot.params == ROBOT_PRESETS[name].params and robot.source
        assert cat.is_bundled(robot) and cat.state(robot) == ("ready", None)
        assert cat.load_table(robot).robot == robot.params  # the shipped table, whatever grid new ones get
    with pytest.raises(RobotNotFound, match="heavy-60g"):
        cat.get("nope")


def test_a_robot_is_built_once_and_then_reused(cat, monkeypatch):
    robot = cat.add("mine", MINE, description="a 45 g robot at 12 Hz")
    assert cat.state(robot) == ("missing", None) and not cat.is_bundled(robot)
    calls = []
    real = catalog_module.build_table
    monkeypatch.setattr(catalog_module, "build_table", lambda *a, **k: calls.append(1) or real(*a, **k))
    table, built = cat.ensure_table(robot)
    assert built and calls == [1]
    path = cat.table_path(robot)
    assert path == cat.tables_dir / f"{table_key(MINE, SMALL)}.npz" and table.path == path
    stat = path.stat()
    again, built = RobotCatalog(cat.root, SMALL).ensure_table(cat.get("mine"))  # a new process, in effect
    assert not built and calls == [1] and path.stat().st_mtime_ns == stat.st_mtime_ns
    assert path.stat().st_ino == stat.st_ino
    # the catalogue's table is exactly build_table's for that robot and grid
    direct = build_table(MINE, SMALL)
    for key in ("cot_no_regen", "speed_mps", "feasible"):
        np.testing.assert_array_equal(again.arrays[key], direct.arrays[key])
    # a second name for the same robot shares the table
    twin = cat.add("twin", MINE)
    assert cat.table_path(twin) == path and cat.state(twin)[0] == "ready"
    assert [n for n in cat.names() if n not in ROBOT_PRESETS] == ["mine", "twin"]
    assert cat.get("mine").description == "a 45 g robot at 12 Hz"


def test_names_are_checked_and_taken_names_refused(cat):
    for bad in ("", "../x", "Mine", "a b", "x" * 65, 3):
        with pytest.raises(ParameterError, match="'name' must be"):
            cat.add(bad, MINE)  # type: ignore[arg-type]
    cat.add("mine", MINE)
    assert cat.add("mine", MINE).params == MINE  # the same robot again: fine
    with pytest.raises(CatalogError, match="taken by another robot") as exc:
        cat.add("mine", MINE.replace(mass=0.05))
    assert exc.value.reason == "name_taken"
    with pytest.raises(CatalogError, match="taken by a preset"):
        cat.add("paper-30g", MINE)


def test_a_robot_that_cannot_walk_is_refused_before_it_is_stored(cat):
    # Soft legs under a 4 kg body: the springs fold, the feet never get the robot moving on level ground.
    weak = RobotParams(mass=4.0, k_l=1.0, k_r=1e-5)
    with pytest.raises(CatalogError, match="cannot walk on level ground") as exc:
        cat.add("weak", weak)
    assert exc.value.reason == "cannot_walk"
    assert not (cat.robots_dir / "weak.json").exists() and "weak" not in cat.names()


def test_a_corrupt_table_is_reported_with_its_rebuild_command_and_rebuilt(cat):
    robot = cat.add("mine", MINE)
    cat.ensure_table(robot)
    path = cat.table_path(robot)
    path.write_bytes(b"not a table")
    state, why = cat.state(robot)
    assert state == "corrupt" and "corrupt" in why
    with pytest.raises(TableError, match="hexcot robot build mine"):
        cat.load_table(robot)
    table, built = cat.ensure_table(robot)
    assert built and cat.state(robot) == ("ready", None) and table.robot == MINE
    leftovers = [p for p in cat.tables_dir.iterdir() if p != path]
    assert leftovers == []  # the rebuild wrote through a temporary name, then renamed


def test_a_damaged_robot_entry_says_so(cat):
    cat.add("mine", MINE)
    (cat.robots_dir / "mine.json").write_text("{not json")
    with pytest.raises(CatalogError, match="unreadable") as exc:
        cat.get("mine")
    assert exc.value.reason == "corrupt"


def test_the_grid_comes_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("HEXCOT_ROBOT_GRID", '{"incline_rad": [0, 0.1, 0.2], "mu": [0.3, 0.5]}')
    grid = RobotCatalog(tmp_path).grid
    assert grid.inclines == (0.0, 0.1, 0.2) and grid.mus == (0.3, 0.5) and grid.kss == TableGrid().kss
    monkeypatch.setenv("HEXCOT_ROBOT_GRID", "{oops")
    with pytest.raises(ParameterError, match="HEXCOT_ROBOT_GRID"):
        RobotCatalog(tmp_path)
    with pytest.raises(ParameterError, match="unknown grid axis"):
        grid_from_dict({"slope": [0, 1]})


def test_the_default_cache_folder_is_documented_and_overridable(monkeypatch, tmp_path):
    monkeypatch.delenv("HEXCOT_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert catalog_module.default_cache_dir() == tmp_path / "xdg" / "hexcot"
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "mine"))
    assert catalog_module.default_cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.delenv("HEXCOT_CACHE_DIR")
    assert catalog_module.default_cache_dir() == __import__("pathlib").Path(os.path.expanduser("~/.cache/hexcot"))


def test_the_heavier_preset_differs_from_the_paper_robot_where_the_physics_says():
    paper = CotTable.load(catalog_module.bundled_tables()[0])
    heavy_cat = RobotCatalog("/nonexistent")
    heavy = heavy_cat.load_table(heavy_cat.get("heavy-60g"))
    p, h = paper.robot, heavy.robot
    # Same gait and leg angles: on level ground the body moves at a fixed fraction of the leg tips' speed
    # 2 f_c alpha_step L0, so the speeds scale with it (1.2x: 1.5x the legs at 0.8x the frequency), up to the
    # slip, which grows on stiff ground.
    nominal = h.nominal_speed / p.nominal_speed
    assert nominal == pytest.approx(1.2)
    for mu, ks, tol in ((0.5, 100.0, 0.02), (0.8, 100.0, 0.02), (0.5, 1e4, 0.05)):
        assert heavy.speed(0.0, mu, ks) / paper.speed(0.0, mu, ks) == pytest.approx(nominal, rel=tol)
    # COT is per unit weight and the springs scale with the mass: on soft ground (where the surface's own
    # compliance takes most of the losses) the level COT is the same within 3 %, so a metre costs twice the
    # energy for twice the mass.
    for mu in (0.3, 0.5, 0.8):
        assert heavy.cot(0.0, mu, 100.0) == pytest.approx(paper.cot(0.0, mu, 100.0), rel=0.03)
    assert (heavy.cot(0.0, 0.5, 100.0) * h.mass) / (paper.cot(0.0, 0.5, 100.0) * p.mass) == pytest.approx(2, rel=0.03)
