"""hexcot installs as one package (hexcot.costmodel, hexcot.planner, hexcot.api, hexcot.data) whose data is found
through importlib.resources, and leaves the generic names api, planner and costmodel to the user."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import hexcot
from hexcot.costmodel.util import data_file

ROOT = Path(__file__).resolve().parents[1]


def test_a_users_own_api_planner_and_costmodel_packages_coexist_with_hexcot(tmp_path):
    for name in ("api", "planner", "costmodel"):
        pkg = tmp_path / name
        pkg.mkdir()
        (pkg / "__init__.py").write_text(f"WHO = 'the user s {name}'\n")
    script = textwrap.dedent("""
        import api, planner, costmodel
        from hexcot.costmodel import RobotParams
        from hexcot.planner import plan_route, load_terrain, sample_path
        from hexcot.api.app import create_app
        assert (api.WHO, planner.WHO, costmodel.WHO) == ("the user s api", "the user s planner",
                                                         "the user s costmodel")
        route = plan_route(load_terrain(sample_path("switchback_hill")), (0.25, 3.0), (3.0, 3.0))
        print(api.WHO, "|", round(route.energy_j, 6), "|", RobotParams().mass)
    """)
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    who, energy, mass = (s.strip() for s in proc.stdout.split("|"))
    assert who == "the user s api" and float(energy) > 0 and float(mass) == 0.03


def test_hexcot_installs_no_generic_top_level_names():
    top = {p.split(".")[0] for p in _declared_packages()}
    assert top == {"hexcot"}


def _declared_packages():
    import tomllib

    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]


@pytest.mark.parametrize(
    "parts", [("cot_table.npz",), ("terrains", "switchback_hill.npz"), ("terrains", "jacksboro.tif")]
)
def test_shipped_data_is_found_through_the_package(parts):
    path = data_file(*parts)
    assert path.is_file() and path.stat().st_size > 1000
    assert path == ROOT.joinpath("data", *parts)  # in a checkout (editable install), the repo's own file


def test_every_package_folder_is_declared():
    declared = set(_declared_packages())
    found = set()
    for top, name in (("costmodel", "hexcot.costmodel"), ("planner", "hexcot.planner"), ("api", "hexcot.api")):
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top).parts
            found.add(".".join((name, *rel)))
    assert found <= declared, f"not declared in pyproject.toml: {sorted(found - declared)}"


def test_version_is_the_distributions():
    from importlib.metadata import version

    assert hexcot.__version__ == version("hexcot")


def test_costmodel_front_door_exports_resolve_and_load_lazily():
    import hexcot.costmodel as costmodel

    errors = {"HexcotError", "CostModelError", "ParameterError", "TableError", "CatalogError", "RobotNotFound"}
    assert set(costmodel.__all__) == set(costmodel._LAZY) | errors
    for name in costmodel.__all__:
        assert getattr(costmodel, name) is not None
    # Importing the error classes (as every front end does first) does not compile the simulators.
    proc = subprocess.run(
        [sys.executable, "-c", "import sys, hexcot.costmodel.errors; print('numba' in sys.modules)"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.stdout.strip() == "False", proc.stderr
