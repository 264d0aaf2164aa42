"""hexcot reproduce: figures, report and machine-readable claims (quick mode, one run shared by the tests)."""

import json
import math

import pytest

from api.cli import main
from costmodel.reproduce import FIGURES

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    status = main(["reproduce", "--out", str(out), "--quick"])
    return status, out


def test_cli_reproduce_quick_returns_0(quick_run):
    status, _ = quick_run
    assert status == 0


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
    assert {"energy_balance", "speed", "cot_linear_then_critical", "coc_optimum", "elastic_fraction",
            "frequency", "compliant_vs_rigid", "torque_shape"} <= ids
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
