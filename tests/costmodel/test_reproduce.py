"""costmodel.reproduce: figures, report and machine-readable claims (quick mode, one run shared by the tests;
the CLI command is tested in tests/api/test_cli_model.py), and the slopes-as-surfaces study (Figs. 10-12)."""

import json
import math

import pytest

from hexcot.costmodel.reproduce import FIGURES, reproduce

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER_FIGURES = (
    "fig3_torque.png",
    "fig4_footprints.png",
    "fig5_energy_per_step.png",
    "fig6_cot_coc.png",
    "fig7_elastic.png",
    "fig8_energy_by_factor.png",
    "fig9_cot_vs_freq.png",
)
SURFACE_FIGURES = ("fig10_cot_vs_course.png", "fig11_feasible_region.png", "fig12_crab.png")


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
    assert FIGURES == PAPER_FIGURES + SURFACE_FIGURES  # the paper's in its order, then hexcot's
    for name in FIGURES:
        png = out / "figures" / name
        data = png.read_bytes()
        assert len(data) > 1000 and data[:8] == PNG_SIGNATURE, name
        assert f"figures/{name}" in text  # embedded with a relative link
    assert not list(out.rglob("*.tmp")), "temporary files left behind"

    payload = json.loads((out / "reproduction.json").read_text(encoding="utf-8"))
    assert payload["quick"] is True
    assert payload["figures"] == [f"figures/{name}" for name in FIGURES]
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


def test_reproduce_slopes_as_surfaces_default_robot_on_the_paper_surface(quick_run):
    _, out = quick_run
    text = (out / "reproduction.md").read_text(encoding="utf-8")
    section = text[text.index("## 6. Slopes as surfaces") : text.index("## Observations on the simulator")]
    assert "`RobotParams()`, with its load transfer" in section
    for name in SURFACE_FIGURES:
        assert f"figures/{name}" in section
    payload = json.loads((out / "reproduction.json").read_text(encoding="utf-8"))
    assert "surfaces" not in payload["values"]  # the paper's values (paper mode) stay as they were
    sf = payload["surfaces"]
    assert sf["robot"] == {"com_height_m": 0.01, "load_transfer": True}
    assert sf["surface"] == {"mu": 0.5, "k_s_n_per_m": 100.0}

    curves = {k: {round(r["course"], 6): r for r in rows} for k, rows in sf["curves"].items()}
    up, across, down = round(0.0, 6), round(math.pi / 2, 6), round(math.pi, 6)
    assert set(curves) == {"0.1", "0.2", "0.3", "0.4"} and {up, across, down} <= set(curves["0.2"])
    # Across a 0.2 rad slope (no along-path slope) dearer than level ground, cheaper than straight up.
    level = sf["level"]["cot_no_regen"]
    assert 0.06 < level < 0.07
    assert level < curves["0.2"][across]["cot_no_regen"] < curves["0.2"][up]["cot_no_regen"]
    assert curves["0.2"][across]["cot_no_regen"] == pytest.approx(0.0991, rel=0.01)
    for key, rows in curves.items():
        # The fall line is the 1-D model (no crab); in between the robot turns into the slope (right: crab < 0).
        assert rows[up]["crab"] == 0.0 and rows[down]["crab"] == 0.0, key
        between = [r for c, r in rows.items() if 0 < c < math.pi]
        assert all(r["crab"] < 0 for r in between if r["feasible"]), key
        # Uphill the robot is slower than downhill on the same plane.
        assert rows[up]["speed_mps"] < rows[across]["speed_mps"] < rows[down]["speed_mps"], key
    crabs = [abs(r["crab"]) for rows in curves.values() for r in rows.values() if r["feasible"]]
    assert sf["largest_crab"]["crab"] == -max(crabs) and 0.3 < max(crabs) < 1.2  # below the 1.2 rad hold limit
    assert abs(sf["mirror"]["cot_rel"]) < 2e-3 and abs(sf["mirror"]["crab_sum"]) < 2e-3  # -c mirrors c

    # The feasible region: the sliding boundary brackets atan(mu) on every course, grid step 0.05 in quick mode.
    reg = sf["region"]
    atan_mu = math.atan(0.5)
    assert sf["sliding"]["atan_mu"] == pytest.approx(0.4636476, abs=1e-7)
    assert len(reg["labels"]) == len(reg["inclines"]) and all(len(row) == len(reg["courses"]) for row in reg["labels"])
    assert len(reg["per_course"]) == len(reg["courses"]) == 5
    for pc in reg["per_course"]:
        assert pc["holds_at"] == pytest.approx(0.45) and pc["slides_from"] == pytest.approx(0.5), pc["course"]
        assert pc["holds_at"] < atan_mu < pc["slides_from"] and pc["slides_above_onset"]
        assert 0.35 < pc["feasible_up_to"] < atan_mu  # it stalls before it slides, on every course
    for incline, row in zip(reg["inclines"], reg["labels"], strict=True):
        assert ("slides" in row) == (incline > atan_mu)
        if incline <= 0.35:
            assert set(row) == {"feasible"}, incline
    assert reg["counts"]["tips"] == 0  # the paper's robot would tip only at tan(incline) > 2
    assert sum(reg["counts"].values()) == len(reg["inclines"]) * len(reg["courses"])
    # The fall line's limits are the 1-D model's: the default robot's critical slope, and a little more downhill.
    lim = sf["fall_line_limits"]
    assert 0.40 < lim["up"][0] < lim["up"][1] < 0.42 < lim["down"][0] < atan_mu


def test_reproduce_level_gap_section_and_claim_7_note(quick_run):
    _, out = quick_run
    text = (out / "reproduction.md").read_text(encoding="utf-8")
    section = text[text.index("## 7. The level-ground gap") : text.index("## Observations on the simulator")]
    assert "**So hexcot's defaults stay**" in section
    payload = json.loads((out / "reproduction.json").read_text(encoding="utf-8"))
    gap = payload["level_gap"]
    assert gap["rows"][0]["group"] == "default" and not gap["rows"][0]["paper_like"]
    assert gap["unknown_max_shift_0"] < 0.005  # hips, com height, free heading: < 0.5 percentage points
    assert 2.0 < gap["threshold"]["factor"] < 6.0  # k_l and k_s x3.7 close the level gap to -15 %
    note = next(c for c in payload["claims"] if c["id"] == "compliant_vs_rigid")["note"]
    assert "Section 7" in note and "defaults stay" in note
