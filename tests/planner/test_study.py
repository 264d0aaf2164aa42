"""Design studies (planner.study, ``hexcot study``): spec checks, the cache and resume, Dask, results, physics."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

import hexcot.planner.study as study
from hexcot.api.cli import main
from hexcot.costmodel.params import G, RobotParams
from hexcot.costmodel.table import CotTable, build_table

GRID = {
    "incline_rad": [0.0, 0.15, 0.3, 0.45],
    "course_rad": [0.0, math.pi / 2, math.pi],
    "mu": [0.4, 0.8],
    "k_s_n_per_m": [100.0, 1000.0],
}
SPEC = {
    "name": "tiny",
    "robot": "paper-30g",
    "grid": GRID,
    "parameters": {"mass": [0.03, 0.04], "leg_length": [0.02, 0.025]},
    "surfaces": [
        {"name": "slick", "mu": 0.4, "k_s_n_per_m": 100.0},
        {"name": "grippy", "mu": 0.8, "k_s_n_per_m": 1000.0},
    ],
    "routes": [
        {"name": "cone", "terrain": "cone_hill", "start_m": [0.5, 0.5], "goal_m": [5.5, 5.5], "surface": "grippy"}
    ],
    "ranges": [
        {"name": "cone", "terrain": "cone_hill", "start_m": [0.5, 0.5], "capacity_wh": 0.001, "surface": "grippy"}
    ],
}


def spec_with(**changes) -> dict:
    data = copy.deepcopy(SPEC)
    for k, v in changes.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    return data


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One table cache for the module's studies (each table is built once)."""
    return tmp_path_factory.mktemp("study-cache")


@pytest.fixture(scope="module")
def cluster():
    """A dask.distributed LocalCluster of 2 worker processes, 1 thread each."""
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as lc,
        distributed.Client(lc) as client,
    ):
        yield client


class Counter:
    """build_table that counts its calls (the builds a study really makes)."""

    def __init__(self):
        self.calls = 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return build_table(*args, **kwargs)


# ---- bad specs ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"parameters": {"mass": [0.03], "leg_lenght": [0.02]}}, "parameters.leg_lenght"),
        ({"parameters": {"mass": []}}, "parameters.mass"),
        ({"parameters": {"mass": [0.03, 50.0]}}, "parameters.mass[1]"),
        ({"parameters": {"freq": [-1.0]}}, "parameters.freq[0]"),
        ({"parameters": None, "lhs": {"n": 4, "seed": 1, "ranges": {"mass": [0.05, 0.05]}}}, "lhs.ranges.mass"),
        ({"parameters": None, "variants": [{"mass": 0.03}, {"k_l": 2e7}]}, "variants[1].k_l"),
        ({"parameters": {"hip_spacing": [0.04, 0.06]}}, "hip_spacing"),  # beyond half the body length
        ({"routes": [{**SPEC["routes"][0], "terrain": "atlantis"}]}, "routes[0].terrain"),
        ({"ranges": [{**SPEC["ranges"][0], "capacity_wh": 0}]}, "capacity_wh"),
        ({"routes": [{**SPEC["routes"][0], "goal_m": [500.0, 5.0]}]}, "routes[0].goal_m"),
        ({"surfaces": [{"name": "x", "mu": 2.0, "k_s_n_per_m": 100.0}]}, "surfaces[0].mu"),
        ({"robot": "paper-300g"}, "robot"),
        (  # no surface named: the terrain's default surface (mu 0.5) must be on the table grid
            {
                "grid": {**GRID, "mu": [0.6, 0.8]},
                "surfaces": [{"name": "grippy", "mu": 0.8, "k_s_n_per_m": 1000.0}],
                "routes": [{k: v for k, v in SPEC["routes"][0].items() if k != "surface"}],
                "ranges": [],
            },
            "routes[0].surface",
        ),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_bad_spec_is_refused_before_any_work_naming_the_field(tmp_path, monkeypatch, changes, named):
    def no_build(*a, **k):
        raise AssertionError("a table was built for a bad spec")

    monkeypatch.setattr(study, "build_table", no_build)
    with pytest.raises(study.StudyError, match=r"\b" + named.replace("[", r"\[").replace("]", r"\]")):
        study.parse_spec(spec_with(**changes))
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(spec_with(**changes)))
    assert main(["study", str(path), "--cache-dir", str(tmp_path / "c"), "--quiet"]) == 2
    assert not (tmp_path / "c").exists() and not (tmp_path / "bad.nc").exists()


def test_variants_grid_list_and_seeded_latin_hypercube():
    grid = study.parse_spec(SPEC)
    assert grid.mode == "grid" and grid.parameters == ("mass", "leg_length") and len(grid.changes) == 4
    assert grid.variants()[1] == RobotParams().replace(mass=0.03, leg_length=0.025)
    lhs = {"n": 8, "seed": 3, "ranges": {"mass": [0.02, 0.06], "freq": [6.0, 12.0]}}
    a = study.parse_spec(spec_with(parameters=None, lhs=lhs))
    b = study.parse_spec(spec_with(parameters=None, lhs=lhs))
    assert a.changes == b.changes and a.mode == "lhs"
    masses = np.array([c["mass"] for c in a.changes])
    strata = np.floor((masses - 0.02) / 0.04 * 8).astype(int)
    assert sorted(strata) == list(range(8))  # one point in each of the 8 strata


# ---- Dask ---------------------------------------------------------------------------------------------------------


def test_table_built_on_a_local_cluster_is_bit_identical(cluster):
    spec = study.parse_spec(SPEC)
    robot = RobotParams(mass=0.035)
    local = build_table(robot, spec.grid)
    remote = build_table(robot, spec.grid, executor=cluster.get_executor())
    assert remote.metadata["checksum"] == local.metadata["checksum"]


def test_monte_carlo_samples_on_the_cluster_give_the_local_maps(cluster):
    # issue 27: the samples of an uncertain range run on the cluster, one share per worker (the terrain, query and
    # battery sent with each share); the same seed gives the same maps as local threads, bit for bit.
    from hexcot.costmodel.params import Surface
    from hexcot.planner import Battery, Cell, Query, Terrain
    from hexcot.planner.uncertainty import Distribution, Uncertainty, uncertain_range

    x = np.arange(40) * 0.05
    h = np.tile(np.clip(0.05 - np.abs(x - 1.0) * math.tan(0.37), 0.0, None), (30, 1))  # a ridge (test_uncertainty)
    terrain = Terrain(h, 0.05)
    query = Query.of(surface=Surface(0.45, 100.0))
    unc = Uncertainty(samples=6, seed=3, mu=Distribution.normal("mu", 0.45, 0.05, 0.3, 0.6), capacity_rel_sd=0.1)
    battery = Battery(0.000008)  # 0.029 J: about 1 m on level ground, so the ridge at 1 m decides
    local = uncertain_range(terrain, Cell(15, 5), battery, unc, query=query, round_trip=True)
    remote = uncertain_range(
        terrain, Cell(15, 5), battery, unc, query=query, round_trip=True, executor=cluster.get_executor()
    )
    np.testing.assert_array_equal(remote.probability_reach, local.probability_reach)
    np.testing.assert_array_equal(remote.probability_return, local.probability_return)
    assert 0.0 < float(local.probability_return.mean()) < float(local.probability_reach.mean()) < 1.0


def test_cli_range_samples_on_a_running_cluster_print_the_local_answer(cluster, tmp_path, capsys):
    from hexcot.planner import Terrain
    from hexcot.planner.io.npz import save_npz

    path = tmp_path / "flat.npz"
    save_npz(Terrain(np.zeros((9, 41)), 0.05), path)
    argv = ["range", str(path), "--start", "4,20", "--px", "--mu", "0.5", "--ks", "100000", "--battery-wh",
            "0.000008", "--return", "--samples", "6", "--seed", "2", "--mu-sd", "0.1", "--json"]  # fmt: skip
    assert main(argv) == 0
    local = json.loads(capsys.readouterr().out)
    assert main([*argv, "--scheduler", cluster.scheduler.address]) == 0
    out = capsys.readouterr()
    assert "the samples run on the Dask cluster at " in out.err
    remote = json.loads(out.out)
    assert remote["probability_contours"] == local["probability_contours"]
    assert remote["standard_error"] == local["standard_error"]
    assert main(argv[:-7] + ["--json", "--scheduler", cluster.scheduler.address]) == 2  # needs --samples
    assert "--scheduler, --cluster and --workers go with --samples N" in capsys.readouterr().err


def test_study_on_the_cluster_equals_the_study_on_the_local_pool(cluster, cache, tmp_path):
    spec = study.parse_spec(spec_with(parameters={"mass": [0.03, 0.045]}))
    # the local pool builds into the module's cache (test_critical_slope_follows_the_table_and_friction reads
    # the same two tables from it); the cluster into a folder of its own, so that it builds both
    pool = study.to_dataset(study.run_study(spec, cache))
    dask = study.run_study(spec, tmp_path / "dask", executor=cluster.get_executor())
    assert dask.built == 2
    assert study.to_dataset(dask).identical(pool)


def test_cli_scheduler_builds_on_a_running_cluster(cluster, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(spec_with(parameters={"mass": [0.032]}, routes=[], ranges=[])))
    out = tmp_path / "r.nc"
    argv = ["study", str(path), "--out", str(out), "--cache-dir", str(tmp_path / "c")]
    assert main([*argv, "--scheduler", cluster.scheduler.address]) == 0
    err = capsys.readouterr().err
    assert f"on the Dask cluster at {cluster.scheduler.address} (2 workers)" in err and "1 table(s) built" in err
    assert len(list((tmp_path / "c" / "tables").glob("*.npz"))) == 1 and out.is_file()
    assert main([*argv, "--scheduler", "localhost:8786"]) == 2  # not an address: refused, naming the flag
    assert "'scheduler' must be an address tcp://HOST:PORT" in capsys.readouterr().err


# ---- cache and resume ---------------------------------------------------------------------------------------------


def test_interrupted_study_resumes_without_recomputing_cached_variants(tmp_path, monkeypatch):
    counter = Counter()
    monkeypatch.setattr(study, "build_table", counter)
    spec = study.parse_spec(SPEC)

    def interrupt(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        study.run_study(spec, tmp_path, builders=1, progress=interrupt)
    saved = len(list((tmp_path / "tables").glob("*.npz")))  # each table saved as it finished (the one running
    assert 2 <= saved < 4 and counter.calls == saved  # when the interrupt came finishes too)
    assert not list((tmp_path / "tables").glob(".*"))  # no temporary file left
    result = study.run_study(spec, tmp_path)
    assert result.built == 4 - saved and counter.calls == 4
    assert study.run_study(spec, tmp_path).built == 0 and counter.calls == 4
    # the catalogue's layout: tables/<table_key>.npz, loadable as any table
    for v, key in zip(result.variants, spec.keys(), strict=True):
        assert CotTable.load(tmp_path / "tables" / f"{key}.npz").robot == spec.variants()[v.index]


def test_a_shipped_table_on_the_study_grid_is_used_not_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setattr(study, "build_table", Counter())
    data = spec_with(parameters=None, variants=[{"mass": 0.03}], grid=None, routes=[], ranges=[])
    result = study.run_study(study.parse_spec(data), tmp_path)  # the paper's robot on the default grid
    assert result.built == 0 and study.build_table.calls == 0
    assert not (tmp_path / "tables").exists()


# ---- results ------------------------------------------------------------------------------------------------------


def test_cli_writes_netcdf_with_units_and_spec_and_plots(tmp_path, cache, capsys):
    xr = pytest.importorskip("xarray")
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SPEC))
    out = tmp_path / "r.nc"
    args = ["study", str(path), "--out", str(out), "--plots", str(tmp_path / "p"), "--cache-dir", str(cache)]
    assert main([*args, "--quiet"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("hexcot study tiny: 4 variants of paper-30g (a grid over mass, leg_length)\n")
    assert "best range_cone_area_m2" in text and f"wrote {out}" in text
    ds = xr.open_dataset(out, engine="scipy").load()
    assert dict(ds.sizes) == {"mass": 2, "leg_length": 2, "surface": 2}
    assert ds["route_cone_energy_j"].attrs["units"] == "J" and ds["range_cone_area_m2"].attrs["units"] == "m^2"
    assert json.loads(ds.attrs["spec"]) == SPEC
    assert ds["range_cone_round_trip_area_m2"].values.max() <= ds["range_cone_area_m2"].values.max()
    for name in ("range_vs_mass", "range_vs_leg_length", "map_range_cone_area_m2", "best"):
        assert (tmp_path / "p" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main([*args, "--json", "--quiet"]) == 0
    best = json.loads(capsys.readouterr().out)["best"]
    assert best["flat_cot[grippy]"]["units"] == "1" and set(best["range_cone_area_m2"]["parameters"]) == {
        "mass",
        "leg_length",
    }


# ---- physics ------------------------------------------------------------------------------------------------------


def test_range_scales_inversely_with_mass_at_the_same_cot(cache):
    """Mass, both leg springs and the ground's tangential stiffness k_s scaled together (the same k/m everywhere)
    give the same motion, so the same COT; and the planner's flat range is budget / (COT m g). Together: at the
    same COT, doubling the mass halves the range."""
    variants = [{"mass": 0.03, "k_l": 100.0, "k_r": 0.008}, {"mass": 0.06, "k_l": 200.0, "k_r": 0.016}]
    grid = {**GRID, "k_s_n_per_m": [100.0, 200.0, 1000.0]}
    surfaces = [{"name": "s100", "mu": 0.4, "k_s_n_per_m": 100.0}, {"name": "s200", "mu": 0.4, "k_s_n_per_m": 200.0}]
    ranges = [{**SPEC["ranges"][0], "surface": "s100"}]
    data = spec_with(parameters=None, variants=variants, grid=grid, surfaces=surfaces, routes=[], ranges=ranges)
    spec = study.parse_spec(data)
    ds = study.to_dataset(study.run_study(spec, cache))
    light = float(ds["flat_cot"].sel(surface="s100")[0])
    heavy = float(ds["flat_cot"].sel(surface="s200")[1])
    assert heavy == pytest.approx(light, rel=1e-6)
    cot = ds["flat_cot"].sel(surface="s100").values
    rng = ds["range_cone_flat_range_m"].values
    budget = spec.ranges[0].battery.budget_j
    assert rng * cot * ds["mass"].values * G == pytest.approx([budget, budget], rel=1e-9)
    same_cot_ratio = (budget / (light * 0.03 * G)) / (budget / (heavy * 0.06 * G))
    assert same_cot_ratio == pytest.approx(2.0, rel=1e-6)


def test_critical_slope_follows_the_table_and_friction(cache):
    """The critical slope is the table's, and never steeper than the static friction limit atan(mu) (the feet
    would slide); more friction never makes it shallower."""
    spec = study.parse_spec(spec_with(parameters={"mass": [0.03, 0.045]}, routes=[], ranges=[]))
    result = study.run_study(spec, cache)
    ds = study.to_dataset(result)
    mus = np.array([s.surface.mu for s in spec.surfaces])
    crit = ds["critical_slope_rad"].values  # (mass, surface)
    assert np.all(crit <= np.arctan(mus) + 1e-9) and np.all(crit > 0)
    assert np.all(crit[:, 1] >= crit[:, 0])
    for i, key in enumerate(spec.keys()):
        table = CotTable.load(cache / "tables" / f"{key}.npz")
        for j, s in enumerate(spec.surfaces):
            assert crit[i, j] == table.critical_slope(s.surface.mu, s.surface.k_s)


def test_a_range_with_electronics_spends_the_battery_s_energy(cache):
    """With ``idle_power_w`` a study's range is the battery's: level range = budget / (COT m g / eta + P / v),
    the battery's efficiency taken as the drivetrain's."""
    ranges = [{**SPEC["ranges"][0], "idle_power_w": 0.2, "efficiency": 0.5}]
    data = spec_with(parameters={"mass": [0.03]}, routes=[], ranges=ranges)
    spec = study.parse_spec(data)
    ds = study.to_dataset(study.run_study(spec, cache))
    cot = float(ds["flat_cot"].sel(surface="grippy")[0])
    speed = float(ds["flat_speed_mps"].sel(surface="grippy")[0])
    budget = 0.001 * 3600.0  # the battery's own energy: its efficiency is the drivetrain's now
    expect = budget / (cot * 0.03 * G / 0.5 + 0.2 / speed)
    assert float(ds["range_cone_flat_range_m"][0]) == pytest.approx(expect, rel=1e-9)
    with pytest.raises(study.StudyError, match=r"'ranges\[0\]': 'ranges\[0\].idle_power_w' must be finite and >= 0"):
        study.parse_spec(spec_with(ranges=[{**SPEC["ranges"][0], "idle_power_w": -1}]))
