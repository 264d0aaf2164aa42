"""hexcot range / plan --samples: Monte Carlo flags, their JSON, raster bands and GeoJSON contours, and refusals
naming the flag (planner.uncertainty)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hexcot.api.cli import main
from hexcot.costmodel.params import Surface
from hexcot.planner import Battery, Cell, Query, Terrain
from hexcot.planner.io.npz import save_npz
from hexcot.planner.uncertainty import Uncertainty, uncertain_range

WH = 0.043 / 3600.0  # about 1.5 m on level ground at mu 0.5
START = "4,30"


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    path = tmp_path_factory.mktemp("mc") / "flat.npz"
    save_npz(Terrain(np.zeros((9, 61)), 0.05), path)
    return str(path)


def run_json(capsys, argv):
    assert main([*argv, "--json"]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    return json.loads(out.out)


def base(flat, *more):
    return ["range", flat, "--start", START, "--px", "--mu", "0.5", "--ks", "100000", "--battery-wh", repr(WH), *more]


def test_range_samples_json_matches_the_library(capsys, flat):
    out = run_json(capsys, [*base(flat, "--return"), "--samples", "8", "--seed", "3", "--mu-sd", "0.1"])
    unc = Uncertainty.of(samples=8, seed=3, surface=Surface(mu=0.5, k_s=1e5), mu_sd=0.1)
    from hexcot.planner import load_terrain

    terrain = load_terrain(flat)
    lib = uncertain_range(terrain, Cell(4, 30), Battery(WH), unc, query=Query.of(surface=Surface(0.5, 1e5)),
                          round_trip=True)  # fmt: skip
    contours = out["probability_contours"]
    assert list(contours) == ["0.5", "0.9", "0.95"]
    for level, c in contours.items():
        assert c["cells"] == int((lib.probability_return >= float(level)).sum())
    assert out["uncertainty"]["samples"] == 8 and out["uncertainty"]["mu"]["sd"] == 0.1
    p = lib.probability_return
    assert out["standard_error"]["probability_max"] == pytest.approx(float(np.sqrt(p * (1 - p) / 8).max()))
    assert out["reachable_cells"] == int(lib.nominal.reachable.sum())  # the nominal range as without --samples


def test_range_without_samples_is_unchanged(capsys, flat):
    out = run_json(capsys, base(flat))
    assert "probability_contours" not in out and "standard_error" not in out


def test_range_raster_bands_and_geojson(capsys, flat, tmp_path):
    tif, gj = tmp_path / "r.tif", tmp_path / "r.geojson"
    argv = [*base(flat, "--return"), "--samples", "6", "--mu-sd", "0.1", "--raster", str(tif), "--geojson", str(gj)]
    run_json(capsys, argv)
    import rasterio

    with rasterio.open(tif) as ds:
        names = list(ds.descriptions)
        p = ds.read(names.index("probability_return") + 1)
    assert names[-2:] == ["probability_reach", "probability_return"]
    assert p[4, 30] == 1.0 and p.min() == 0.0
    roles = [f["properties"]["role"] for f in json.loads(gj.read_text())["features"]]
    assert roles.count("probability_contour") == 3
    run_json(capsys, [*base(flat), "--raster", str(tif)])
    with rasterio.open(tif) as ds:
        assert "probability_reach" not in ds.descriptions  # only with samples


def test_range_human_output(capsys, flat):
    assert main([*base(flat), "--samples", "4", "--mu-sd", "0.05", "--capacity-sd", "0.1"]) == 0
    text = capsys.readouterr().out
    assert "4 samples (seed 0): mu sd 0.05, capacity sd 10.0%" in text
    assert "probability  of reaching: p >= 0.5:" in text and "standard error <=" in text


def test_plan_samples_quantiles_and_success(capsys, flat):
    argv = ["plan", flat, "--start", "4,0", "--goal", "4,16", "--px", "--mu", "0.5", "--ks", "100000",
            "--battery-wh", repr(WH)]  # fmt: skip
    out = run_json(capsys, [*argv, "--samples", "12", "--seed", "4", "--mu-sd", "0.1", "--return"])
    q = out["energy_quantiles_j"]
    assert q["p5"] <= q["p50"] <= q["p95"] and q["p5"] < q["p95"]
    p = out["success_probability"]
    assert 0 <= p <= 1
    assert out["standard_error"]["success_probability"] == pytest.approx((p * (1 - p) / 12) ** 0.5)
    zero = run_json(capsys, [*argv, "--samples", "3", "--mu-sd", "0"])
    q = zero["energy_quantiles_j"]
    assert q["p5"] == q["p50"] == q["p95"] == q["mean"] == zero["energy_j"]  # no electrical model: legs = battery
    assert zero["success_probability"] == 1.0  # 0.8 m one way on 1.5 m of battery
    assert main([*argv, "--samples", "3", "--mu-sd", "0.02"]) == 0
    text = capsys.readouterr().out
    assert "energy  mean" in text and "success      the battery covers it with probability" in text
    assert main([*argv, "--return"]) == 2  # --return goes with --samples
    assert "--return goes with --samples" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--samples", "4", "--mu-sd", "-0.1"], "--mu-sd: 'mu_sd' must be >= 0: -0.1"),
        (["--mu-sd", "0.1"], "--mu-sd need --samples N"),
        (["--samples", "5000"], "--samples must be in [1, 4096]: '5000'"),
        (["--samples", "4", "--capacity-sd", "0.5"], "--capacity-sd: 'capacity_rel_sd' must be in"),
        (["--samples", "4", "--mu-sd", "0.1", "--levels", "0.5,2"], "--levels must be probabilities in (0, 1]"),
    ],
)
def test_refusals_name_the_flag(capsys, flat, extra, message):
    try:
        status = main([*base(flat), *extra])
    except SystemExit as exc:  # argparse's own checks (--samples' bound) exit
        status = exc.code
    assert status == 2
    assert message in capsys.readouterr().err


def test_a_normal_at_the_tables_edge_is_cut_not_refused(capsys, flat):
    argv = ["range", flat, "--start", START, "--px", "--mu", "0.1", "--ks", "100000", "--battery-wh", repr(WH)]
    assert main([*argv, "--samples", "2", "--mu-sd", "0.05"]) == 0  # a normal without bounds is cut at 0.1
    capsys.readouterr()


def test_mission_samples_print_the_probability_that_the_planned_tour_completes(capsys, flat):
    argv = ["mission", flat, "--start", START, "--px", "--waypoints", "4,20;4,40", "--return", "--mu", "0.5",
            "--ks", "100000", "--battery-wh", repr(WH)]  # fmt: skip
    argv += ["--samples", "8", "--seed", "3", "--capacity-sd", "0.1"]
    out = run_json(capsys, argv)
    assert 0.0 <= out["success_probability"] <= 1.0 and out["uncertainty"]["samples"] == 8
    assert set(out["energy_quantiles_j"]) >= {"mean", "p5", "p50", "p95"}
    assert main(argv) == 0
    assert "success      the battery covers it with probability" in capsys.readouterr().out


def test_plan_robust_reports_the_route_that_arrives_on_the_most_samples(capsys, tmp_path):
    # planner/test_uncertainty.py's ridge: on mu 0.45 the least-energy route climbs flanks that a robot on lower mu
    # cannot walk; with --robust the route reported is the path that arrives on every sample.
    import math

    x = np.arange(40) * 0.05
    h = np.tile(np.clip(0.05 - np.abs(x - 1.0) * math.tan(0.37), 0.0, None), (60, 1))
    h[-4:, :] = 0.0
    path = tmp_path / "ridge.npz"
    save_npz(Terrain(h, 0.05), path)
    argv = ["plan", str(path), "--start", "7,5", "--goal", "7,35", "--px", "--mu", "0.45", "--ks", "100",
            "--battery-wh", "0.0002", "--samples", "16", "--seed", "3", "--mu-sd", "0.05"]  # fmt: skip
    nominal = run_json(capsys, argv)
    robust = run_json(capsys, [*argv, "--robust"])
    assert nominal["robust"] is None and nominal["uncertainty"]["robust"] is False
    r = robust["robust"]
    assert robust["uncertainty"]["robust"] is True and r["nominal_energy_j"] == nominal["energy_j"]
    assert r["success_probability"] == 1.0 > r["nominal_success_probability"]
    assert robust["energy_j"] > nominal["energy_j"]  # the robust path, dearer on the nominal ground
    assert robust["success_probability"] == nominal["success_probability"]  # each sample's own route: the same
    assert main([*argv, "--robust"]) == 0
    text = capsys.readouterr().out
    assert "robust       the route shown: sample " in text and "the nominal route followed: " in text
    assert main([*argv[:-6], "--robust"]) == 2  # --robust goes with --samples
    assert "--robust goes with --samples" in capsys.readouterr().err


def test_plan_confidence_prints_the_point_of_no_return_at_that_confidence(capsys, flat):
    argv = ["plan", flat, "--start", "4,0", "--goal", "4,40", "--px", "--mu", "0.5", "--ks", "100000",
            "--battery-wh", repr(WH), "--samples", "24", "--seed", "5", "--mu-sd", "0.1"]  # fmt: skip
    out = run_json(capsys, [*argv, "--confidence", "0.9"])
    nr = out["no_return"]
    pnr = nr["point_of_no_return"]
    assert nr["confidence"] == 0.9 and out["uncertainty"]["confidence"] == 0.9
    assert len(nr["return_probability"]) == nr["vertices"] == out["vertices"]
    assert nr["return_probability"][pnr["index"]] >= 0.9 > max(nr["return_probability"][pnr["index"] + 1 :])
    assert pnr["index"] < out["battery"]["point_of_no_return"]["index"]  # more cautious than the nominal one
    assert run_json(capsys, argv)["no_return"] is None
    assert main([*argv, "--confidence", "0.9"]) == 0
    assert f"no return    with probability >= 0.9: vertex {pnr['index']} " in capsys.readouterr().out
    assert main([*argv[:-6], "--confidence", "0.9"]) == 2
    assert "--confidence goes with --samples N and --battery-wh" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--confidence", "1.5"])
    assert exc.value.code == 2 and "--confidence must be in (0, 1]: '1.5'" in capsys.readouterr().err


def test_mission_confidence_drops_waypoints_until_the_tour_completes_on_that_share(capsys, flat):
    base = ["mission", flat, "--start", START, "--px", "--waypoints", "4,20;4,40", "--return", "--mu", "0.5",
            "--ks", "100000"]  # fmt: skip
    wh = run_json(capsys, base)["battery_j"] / 3600.0  # a battery that just covers the whole tour
    argv = [*base, "--battery-wh", repr(wh), "--samples", "16", "--seed", "3", "--capacity-sd", "0.1"]
    plain = run_json(capsys, argv)
    sure = run_json(capsys, [*argv, "--confidence", "0.95"])
    assert not plain["dropped"] and plain["success_probability"] < 0.95 <= sure["success_probability"]
    assert len(sure["dropped"]) == 1 and "at confidence 0.95" in sure["dropped"][0]["reason"]
    assert sure["uncertainty"]["confidence"] == 0.95
    assert main([*argv[:-6], "--confidence", "0.95"]) == 2
    assert "--confidence goes with --samples N and --battery-wh" in capsys.readouterr().err


@pytest.fixture(scope="module")
def classed(tmp_path_factory):
    """A flat 9 x 61 GeoTIFF (0.05 m cells), its class raster (class 1 west of column 30, class 2 east) and a legend
    whose class 1 gives mu as a distribution."""
    import rasterio
    from affine import Affine

    folder = tmp_path_factory.mktemp("classed")
    transform = Affine(0.05, 0, 500000.0, 0, -0.05, 4100000.0)
    codes = np.where(np.arange(61)[None, :] < 30, 1, 2).repeat(9, axis=0).astype(np.uint8)
    for name, data, dtype in (("dem.tif", np.zeros((9, 61)), "float64"), ("cls.tif", codes, "uint8")):
        with rasterio.open(folder / name, "w", driver="GTiff", height=9, width=61, count=1, dtype=dtype,
                           crs="EPSG:32614", transform=transform) as ds:  # fmt: skip
            ds.write(data.astype(dtype), 1)
    legend = {
        "1": {"mu": {"mean": 0.5, "sd": 0.1, "min": 0.3, "max": 0.7}, "k_s": 1e5, "name": "grass"},
        "2": {"mu": 0.7, "k_s": {"uniform": [5e4, 1e5]}, "name": "gravel"},
    }
    (folder / "legend.json").write_text(json.dumps(legend))
    return folder


def classed_argv(folder, *more):
    return ["range", str(folder / "dem.tif"), "--classes", str(folder / "cls.tif"), "--legend",
            str(folder / "legend.json"), "--start", "4,30", "--px", "--battery-wh", repr(WH), *more]  # fmt: skip


def test_legend_distributions_are_sampled_with_samples_and_their_means_without(capsys, classed):
    from hexcot.planner import load_terrain

    nominal_legend = {1: {"mu": 0.5, "k_s": 1e5, "name": "grass"}, 2: {"mu": 0.7, "k_s": 75000.0, "name": "gravel"}}
    terrain = load_terrain(classed / "dem.tif", classes=classed / "cls.tif", legend=nominal_legend)
    plain = run_json(capsys, classed_argv(classed))
    from hexcot.planner import reachable

    assert plain["reachable_cells"] == int(reachable(terrain, Cell(4, 30), Battery(WH)).reachable.sum())
    assert "probability_contours" not in plain
    spreads = {"1": {"mu": {"mean": 0.5, "sd": 0.1, "min": 0.3, "max": 0.7}}, "2": {"k_s": {"uniform": [5e4, 1e5]}}}
    for vary in ("independently", "together"):
        out = run_json(capsys, [*classed_argv(classed), "--samples", "8", "--seed", "3", "--classes-vary", vary])
        unc = Uncertainty(samples=8, seed=3, classes=spreads, together=vary == "together")
        lib = uncertain_range(terrain, Cell(4, 30), Battery(WH), unc, query=Query.of())
        got = {level: c["cells"] for level, c in out["probability_contours"].items()}
        assert got == {level: int((lib.probability_reach >= float(level)).sum()) for level in got}
        assert out["uncertainty"]["classes_vary"] == vary
        assert out["uncertainty"]["classes"]["1"]["mu"]["sd"] == 0.1
        assert out["uncertainty"]["classes"]["2"]["k_s_n_per_m"] == {"uniform": [5e4, 1e5]}
    p = lib.probability_reach[4]
    assert 0 < p[2] < 1 and p[30] == 1.0  # the grass half is uncertain at its far end; the start always reached


def test_legend_distribution_refusals_name_the_flag(capsys, classed, tmp_path):
    assert main([*classed_argv(classed), "--classes-vary", "together"]) == 2
    assert "--classes-vary need --samples N" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"1": {"mu": {"mean": 0.5, "sd": -0.1}, "k_s": 1e5}, "2": {"mu": 0.7, "k_s": 1e5}}))
    argv = classed_argv(classed)
    argv[argv.index("--legend") + 1] = str(bad)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"--legend {bad}: 'legend[1].mu.sd' must be >= 0: -0.1" in err
    wide = tmp_path / "wide.json"  # a distribution outside the table's mu axis
    wide.write_text(json.dumps({"1": {"mu": {"uniform": [0.05, 0.5]}, "k_s": 1e5}, "2": {"mu": 0.7, "k_s": 1e5}}))
    argv[argv.index("--legend") + 1] = str(wide)
    assert main([*argv, "--samples", "4"]) == 2
    err = capsys.readouterr().err
    assert "--legend: 'classes[1].mu' must lie within the COT table's mu axis [0.1, 1.2]: 0.05" in err


def test_calibration_samples_the_fitted_model_jointly(capsys, flat, tmp_path):
    from hexcot.costmodel.electrical import ElectricalModel
    from hexcot.planner import load_terrain

    model = ElectricalModel(idle_power_w=0.004, efficiency=0.5)
    report = {"idle_power_w": 0.004, "idle_power_w_sd": 0.001, "efficiency": 0.5, "efficiency_sd": 0.05,
              "correlation": {"parameters": ["idle_power_w", "efficiency"], "matrix": [[1, 0.8], [0.8, 1]]},
              "electrical": model.to_dict(), "r2": 0.99}  # fmt: skip
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(report))
    wh = 3 * WH  # the battery pays the drivetrain and the electronics too
    argv = [*base(flat, "--return"), "--samples", "8", "--seed", "2", "--calibration", str(path)]
    argv[argv.index("--battery-wh") + 1] = repr(wh)
    out = run_json(capsys, argv)
    unc = Uncertainty.from_calibration(report, samples=8, seed=2)
    q = Query.of(surface=Surface(0.5, 1e5), electrical=model)
    lib = uncertain_range(load_terrain(flat), Cell(4, 30), Battery(wh), unc, query=q, round_trip=True)
    p = lib.probability_return
    assert ((p > 0) & (p < 1)).sum() > 0
    for level, c in out["probability_contours"].items():
        assert c["cells"] == int((p >= float(level)).sum())
    assert out["uncertainty"]["model_correlation"]["matrix"][0][1] == 0.8
    assert out["uncertainty"]["idle_power_w"]["sd"] == 0.001
    assert main([*argv, "--idle-power-sd", "0.1"]) == 2
    assert "--calibration gives the electrical model's spreads" in capsys.readouterr().err
    path.write_text("{}")
    assert main(argv) == 2
    assert f"--calibration {path}: not the JSON of hexcot calibrate --json" in capsys.readouterr().err


def test_a_surface_file_gives_distributions_sampled_with_samples_and_its_means_without(capsys, flat, tmp_path):
    from hexcot.planner import load_terrain, reachable
    from hexcot.planner.uncertainty import Distribution

    spec = {"mu": {"mean": 0.5, "sd": 0.1, "min": 0.3, "max": 0.7}, "k_s": {"uniform": [5e4, 1e5]}, "name": "wet"}
    path = tmp_path / "wet.json"
    path.write_text(json.dumps(spec))
    argv = ["range", flat, "--start", START, "--px", "--surface", str(path), "--battery-wh", repr(WH)]
    plain = run_json(capsys, argv)
    nominal = Surface(0.5, 7.5e4)
    terrain = load_terrain(flat)
    assert plain["reachable_cells"] == int(
        reachable(terrain, Cell(4, 30), Battery(WH), query=Query.of(surface=nominal)).reachable.sum()
    )
    assert plain["surface"] == "wet.json (mu 0.5, k_s 75000 N/m)"
    out = run_json(capsys, [*argv, "--samples", "8", "--seed", "4"])
    unc = Uncertainty(samples=8, seed=4, mu=Distribution.of("mu", spec["mu"]), k_s=Distribution.of("k_s", spec["k_s"]))
    lib = uncertain_range(terrain, Cell(4, 30), Battery(WH), unc, query=Query.of(surface=nominal))
    p = lib.probability_reach
    assert ((p > 0) & (p < 1)).sum() > 0
    for level, c in out["probability_contours"].items():
        assert c["cells"] == int((p >= float(level)).sum())
    assert out["uncertainty"]["k_s_n_per_m"] == {"uniform": [5e4, 1e5]}
    path.write_text(json.dumps({**spec, "k_s": {"uniform": [5e4, 1.2e5]}}))
    assert main([*argv, "--samples", "8"]) == 2
    assert f"--surface {path}: 'k_s' must lie within the COT table's k_s axis [N/m] [20, 100000]: 120000.0" in (
        capsys.readouterr().err
    )
    assert main([*argv, "--samples", "8", "--mu-sd", "0.1"]) == 2
    assert "gives mu and k_s distributions: not with --mu-sd" in capsys.readouterr().err
    path.write_text(json.dumps({"mu": {"mean": 0.5, "sd": -1}, "k_s": 100}))
    assert main(argv) == 2
    assert f"--surface {path}: 'mu.sd' must be >= 0: -1" in capsys.readouterr().err
    path.write_text(json.dumps({"mu": 0.5}))
    assert main(argv) == 2
    assert 'must be {"mu": .., "k_s": .., "name": ..}' in capsys.readouterr().err
