"""costmodel.reproduce: figures, report and machine-readable claims (quick mode, one run shared by the tests;
the CLI command is tested in tests/api/test_cli_model.py)."""

import json
import math

import pytest

from hexcot.costmodel.reproduce import FIGURES, reproduce

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    report = reproduce(out, quick=True)
    return report, out


def test_reproduce_returns_the_report_it_wrote(quick_run):
    report, out = quick_run
    assert report == out / "reproduction.md" and report.is_file()


def test_reproduce_writes_report_figures_and_sane_json(quick_run):
    _, out = quick_run
    report = out / "reproduction.md"
    text = report.read_text(encoding="utf-8")
    assert text.startswith("# Reproduction of")
    assert "hexcot reproduce --out docs" in text
    for name in FIGURES:
        png = out / "figures" / name
        data = png.read_bytes()
        assert len(data) > 1000 and data[:8] == PNG_SIGNATURE, name
        assert f"figures/{name}" in text  # embedded with a relative link
    assert not list(out.rglob("*.tmp")), "temporary files left behind"

    payload = json.loads((out / "reproduction.json").read_text(encoding="utf-8"))
    assert payload["quick"] is True
    ids = {c["id"] for c in payload["claims"]}
    assert {
        "energy_balance",
        "speed",
        "cot_linear_then_critical",
        "coc_optimum",
        "elastic_fraction",
        "frequency",
        "compliant_vs_rigid",
        "torque_shape",
    } <= ids
    assert all(c["agrees"] in ("yes", "partly", "no") for c in payload["claims"])
    assert all(f"| **{c['agrees']}** |" in text for c in payload["claims"])

    v = payload["values"]
    assert v["balance"]["default_max"] < 0.004
    assert v["balance"]["order"]["0.2"] == pytest.approx(2.0, abs=0.4)  # second order in dt
    assert 0.2 < v["coc_optimum"]["rigid"]["argmin"] < 0.4
    assert 0.05 < v["coc_optimum"]["compliant"]["argmin"] < 0.4
    for model in ("rigid", "compliant"):
        crit = v["critical_slope"][model]
        assert 0.3 < crit["feasible_up_to"] < crit["infeasible_from"] <= math.atan(0.5) + 1e-9
        for slope in ("0", "0.2"):
            assert 0.3 < v["speed_mps"][model][slope] < 0.45
    assert 0.05 < v["elastic"]["fraction_0.2"] < 0.2
    assert v["stiff_limit"]["max_torque_rel"]["0.2"] < 0.02


def test_reproduce_heading_held_by_default_free_yaw_only_in_the_study(quick_run):
    _, out = quick_run
    text = (out / "reproduction.md").read_text(encoding="utf-8")
    assert "heading held by an ideal steering torque, the default" in text
    assert "docs/model.md item 13" in text
    assert "frozen" not in text.lower() and "inertia x10000" not in text  # the old diagnostic is gone

    v = json.loads((out / "reproduction.json").read_text(encoding="utf-8"))["values"]
    assert v["heading_hold"] is True
    assert "frozen_heading" not in v and "yaw" not in v
    hc = v["heading_comparison"]
    # The headline compliant critical slope is the held heading's, and its feasibility is monotone around it.
    held = hc["held"]
    assert held["critical_slope"][0] == v["critical_slope"]["compliant"]["feasible_up_to"]
    assert 0.40 < held["critical_slope"][0] < 0.42
    assert held["scan"]["monotone"] is True
    assert v["feasibility_scan"]["compliant"]["monotone"] is True
    # Speed falls smoothly towards 0 with the heading held.
    assert 0.0 < held["speed_at_critical_mps"] < held["speed_0.01_below_mps"] < 0.15
    # Free yaw: its own critical slope (a finite number below atan(mu)); COT close to the held heading's.
    free = hc["free"]
    assert 0.3 < free["critical_slope"][0] < free["critical_slope"][1] <= math.atan(0.5) + 0.1
    assert hc["cot_rel_max_abs"] < 0.02
    assert hc["held_max_abs_yaw"] == 0.0
    assert hc["inertia_check"]["cot_rel"] == pytest.approx(0.0, abs=1e-12)
    # The yaw study runs with free yaw: the offset grows on slope 0.3 with a finite, positive e-folding time.
    yaw = v["yaw_free"]
    assert 0.0 < yaw["0.3"]["efold_cycles"] < 100.0
    assert abs(yaw["0.3"]["yaw_at_cycle_60"]) > abs(yaw["0.3"]["yaw_at_cycle_20"]) > 0.0
    assert yaw["0"]["efold_cycles"] is None  # level ground: constant offset, e-folding infinite (null in JSON)
