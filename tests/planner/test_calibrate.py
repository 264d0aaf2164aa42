"""Calibration of the electrical model on logs (planner/calibrate.py): known parameters recovered from noisy
synthetic logs within the reported uncertainty, from CSV and from a ROS 2 bag written here; each bad log refused
or warned about by name; the calibrated robot file read back as the fitted model."""

import math
import re

import numpy as np
import pytest

from hexcot.costmodel.catalog import parse_robot_json
from hexcot.costmodel.electrical import ElectricalModel, Motor
from hexcot.planner import CalibrationError, Terrain
from hexcot.planner import calibrate as cal
from hexcot.planner.graph import default_table

TRUE = ElectricalModel(idle_power_w=0.05, efficiency=0.4)
NOISE_W = 0.01  # per 10 Hz sample: a stretch's energy is then known to ~1 %
Z = 3.0  # "within the reported uncertainty": every fitted value within 3 sd of the truth (seeded, so fixed)


@pytest.fixture(scope="module")
def table():
    return default_table()


@pytest.fixture(scope="module")
def bump():
    """A 10 m x 10 m terrain (41 x 41 cells of 0.25 m) with a 1 m Gaussian hill: grades up to ~0.3, so leg work
    per second varies from stretch to stretch."""
    yy, xx = np.mgrid[0:41, 0:41] * 0.25
    return Terrain(np.exp(-((xx - 5) ** 2 + (yy - 5) ** 2) / 8.0), 0.25, name="bump")


def _logs(bump, table, model=TRUE, n=2, duration_s=300.0, seed=0, **kw):
    rng = np.random.default_rng(seed)
    return [
        cal.synthetic_log(
            bump,
            rng.uniform(1, 9, size=(5, 2)),
            table=table,
            electrical=model,
            duration_s=duration_s,
            noise_w=NOISE_W,
            seed=10 * seed + i,
            name=f"log{i}.csv",
            **kw,
        )  # fmt: skip
        for i in range(n)
    ]


@pytest.fixture(scope="module")
def logs(bump, table):
    return _logs(bump, table)


def _within(c, name, truth, z=Z):
    p = c.parameter(name)
    assert p.fitted and p.sd > 0
    assert abs(p.value - truth) <= z * p.sd, (name, p.value, p.sd, truth)
    return p


# ---- recovery --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("battery", ["power_w", "voltage_current", "energy_j"])
def test_recovers_idle_power_and_efficiency_from_csv(tmp_path, bump, table, logs, battery):
    paths = [cal.write_csv(log, tmp_path / f"log{i}.csv", battery=battery) for i, log in enumerate(logs)]
    read = [cal.read_csv_log(p) for p in paths]
    np.testing.assert_allclose(read[0].energy_j, logs[0].energy_j, rtol=1e-9, atol=1e-9)  # 12 digits in the file
    c = cal.calibrate([(r, bump) for r in read], table=table, date="2026-12-21")
    idle = _within(c, "idle_power_w", TRUE.idle_power_w)
    eta = _within(c, "efficiency", TRUE.efficiency)
    assert idle.sd < 0.02 * TRUE.idle_power_w and eta.sd < 0.03 * TRUE.efficiency  # and the sds are informative
    assert c.r2 > 0.99
    assert len(c.stretches) == 30  # 2 logs x 300 s / 20 s
    assert c.warnings == ()
    d = c.to_dict()
    for key in ("idle_power_w", "idle_power_w_sd", "efficiency", "efficiency_sd", "r2", "residuals_j", "held_out"):
        assert key in d
    assert len(d["residuals_j"]) == 30
    assert math.isclose(sum(d["residuals_j"]), sum(s.measured_j - s.predicted_j for s in c.stretches))
    # the held-out check: each log predicted from the other, within 2 % of its total energy
    assert [f.held for f in c.held_out] == [str(p) for p in paths]
    for fold in c.held_out:
        assert fold.error is None and fold.r2 > 0.98 and abs(fold.relative_error) < 0.02


def test_recovers_from_a_ros2_bag_written_here(tmp_path, bump, table, logs):
    pytest.importorskip("rosbags")
    odom = cal.write_bag(logs[0], tmp_path / "run_odom", pose="odometry")
    pose = cal.write_bag(logs[1], tmp_path / "run_pose", pose="pose")
    a, b = cal.read_log(odom), cal.read_log(pose)
    assert a.source == str(odom)
    # BatteryState's current is negative when discharging (the ROS convention the writer follows): the power read
    # back is positive, the energy the same as the log's to float32 (BatteryState's voltage and current are float32:
    # ~6e-8 each, ~1e-6 accumulated over 3000 samples)
    np.testing.assert_allclose(a.energy_j, logs[0].energy_j, rtol=5e-6, atol=1e-9)
    np.testing.assert_allclose(b.x, logs[1].x)
    c = cal.calibrate([(a, bump), (b, bump)], table=table)
    _within(c, "idle_power_w", TRUE.idle_power_w)
    _within(c, "efficiency", TRUE.efficiency)


def test_bag_current_positive_when_discharging_is_read_too(tmp_path, logs):
    """A driver that reports discharge as positive current (against REP's convention): the sign is the log's
    median's, so the energy comes out the same."""
    pytest.importorskip("rosbags")
    flipped = cal.Log("x", logs[0].time_s, logs[0].x, logs[0].y, logs[0].energy_j, -logs[0].power_w)
    path = cal.write_bag(flipped, tmp_path / "pos")
    np.testing.assert_allclose(cal.read_log(path).energy_j, logs[0].energy_j, rtol=5e-6, atol=1e-9)  # float32


def test_bag_battery_slower_than_the_pose_is_interpolated_and_poses_past_it_dropped(tmp_path, logs):
    """A BatteryState every 7th pose: its energy (trapezoid on its own times) interpolated onto the pose times; the
    3 poses after the last battery message are dropped, and the warning says so."""
    pytest.importorskip("rosbags")
    log = logs[0]
    path = cal.write_bag(log, tmp_path / "b", battery_every=7)
    got = cal.read_bag_log(path)
    assert got.time_s.size == log.time_s.size - 3
    assert len(got.warnings) == 1 and "3 of 3000 poses on /odom lie outside the battery's time span" in got.warnings[0]
    p = log.power_w[::7].astype(np.float32).astype(float)
    e7 = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * 0.7)])
    np.testing.assert_allclose(got.energy_j[::7], e7, rtol=1e-6, atol=1e-9)  # at the battery's own samples
    with pytest.raises(CalibrationError, match=r"no battery topic .*BatteryState.* named '/nope'"):
        cal.read_bag_log(path, battery_topic="/nope")


def test_bag_fixed_offset_reading_equals_the_deserialiser(tmp_path, logs):
    """The bag reader reads BatteryState, Odometry and PoseStamped at fixed CDR offsets (20x faster); here on
    every message of bags written here, frame ids of odd lengths included, it equals rosbags' deserialiser."""
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader

    short = cal.Log(
        "s", logs[0].time_s[:50], logs[0].x[:50], logs[0].y[:50], logs[0].energy_j[:50], logs[0].power_w[:50]
    )
    for pose, frame in (("odometry", "map_1"), ("pose", "m")):  # frame ids whose CDR strings need padding
        path = cal.write_bag(short, tmp_path / pose, pose=pose, frame_id=frame)
        with AnyReader([path]) as reader:
            n = 0
            for conn, _, raw in reader.messages():
                assert cal._fast(raw, conn.msgtype) == cal._slow(reader.deserialize(raw, conn.msgtype), conn.msgtype)
                n += 1
        assert n == 100


def test_one_log_held_out_by_halves(bump, table, logs):
    c = cal.calibrate([(logs[0], bump)], table=table)
    assert [f.held for f in c.held_out] == ["first half of the stretches", "second half of the stretches"]
    assert all(f.error is None and abs(f.relative_error) < 0.03 for f in c.held_out)


MOTOR = Motor(resistance_ohm=4.0, torque_constant_nm_per_a=1e-3, gear_ratio=40.0, gearbox_efficiency=0.7)


def test_recovers_a_dc_motors_resistance(bump, table):
    """The motor path on the shipped table's torque-squared integrals (CotTable.torque_sq): resistance and idle
    power within 3 sd, the gearbox efficiency fixed from the file, then fitted too."""
    true = ElectricalModel(idle_power_w=0.1, motor=MOTOR)
    logs = _logs(bump, table, true, seed=1)
    prior = ElectricalModel(idle_power_w=0.3, motor=Motor(1.0, 1e-3, 40.0, 0.7))  # R and P to be found
    fixed = cal.calibrate([(log, bump) for log in logs], table=table, electrical=prior, fix_gearbox_efficiency=True)
    _within(fixed, "resistance_ohm", 4.0)
    _within(fixed, "idle_power_w", 0.1)
    assert fixed.parameter("gearbox_efficiency") == cal.Parameter("gearbox_efficiency", 0.7, 0.0, fitted=False)
    assert fixed.electrical.motor == MOTOR.__class__(
        **{**MOTOR.to_dict(), "resistance_ohm": fixed.electrical.motor.resistance_ohm}
    )
    both = cal.calibrate([(log, bump) for log in logs], table=table, electrical=prior, fix_gearbox_efficiency=False)
    _within(both, "resistance_ohm", 4.0)
    _within(both, "gearbox_efficiency", 0.7)
    assert both.parameter("resistance_ohm").sd > fixed.parameter("resistance_ohm").sd  # one unknown more


class _ProportionalTorque:
    """The shipped table with a torque-squared integral proportional to the COT: the copper term is then a fixed
    multiple of the leg work in every stretch, so 1/eta_g and the copper factor cannot be told apart."""

    def __init__(self, table):
        self._table = table

    def __getattr__(self, name):
        return getattr(self._table, name)

    def torque_sq(self, *args, shared_by):
        return 1e-5 * np.asarray(self._table.cot(*args))


def test_gearbox_efficiency_is_fixed_with_a_warning_when_it_cannot_be_told_apart(bump, table):
    fake = _ProportionalTorque(table)
    true = ElectricalModel(idle_power_w=0.1, motor=MOTOR)
    logs = _logs(bump, fake, true, seed=4)
    c = cal.calibrate([(log, bump) for log in logs], table=fake, electrical=true)
    assert not c.parameter("gearbox_efficiency").fitted
    assert any(
        w.startswith("gearbox_efficiency fixed at the robot file's 0.7: the stretches cannot tell") for w in c.warnings
    )
    _within(c, "resistance_ohm", 4.0)
    with pytest.raises(CalibrationError, match=r"too similar stretches to tell 1/efficiency, the copper-loss factor"):
        cal.calibrate([(log, bump) for log in logs], table=fake, electrical=true, fix_gearbox_efficiency=False)


def test_motor_per_leg_reads_its_own_work_and_torque(bump, table):
    true = ElectricalModel(idle_power_w=0.1, motor=Motor(4.0, 1e-3, 40.0, 0.7, shared_by="leg"))
    log = _logs(bump, table, true, n=1, seed=2)[0]
    legs = cal.track_steps(log, bump, table, shared_by="leg")
    shared = cal.track_steps(log, bump, table, shared_by="robot")
    assert np.all(legs.legs_j >= shared.legs_j - 1e-12) and legs.legs_j.sum() > shared.legs_j.sum()
    c = cal.calibrate([(log, bump)], table=table, electrical=true, fix_gearbox_efficiency=True)
    _within(c, "resistance_ohm", 4.0)


# ---- the model along the logged track ------------------------------------------------------------------------------


def test_track_steps_on_flat_ground_is_cot_m_g_d(table):
    flat = Terrain(np.zeros((9, 9)), 0.5)
    t = np.arange(5.0)
    x = np.array([1.0, 1.2, 1.2, 1.5, 2.0])
    log = cal.log_from_arrays("f", t, x, np.full(5, 2.0), power_w=np.ones(5))
    steps = cal.track_steps(log, flat, table)
    cot = float(table.cot(0.0, 0.0, 0.5, 100.0))  # the planner's default surface
    np.testing.assert_allclose(steps.legs_j, cot * table.robot.mass * 9.81 * np.diff(x), rtol=1e-12)
    assert steps.legs_j[1] == 0.0  # standing still costs no leg work


def test_stretches_cut_at_gaps_and_merge_a_short_tail():
    t = np.concatenate([np.arange(0, 50, 1.0), np.arange(200, 230, 1.0)])
    bounds, notes = cal.stretch_bounds(t, 20.0)
    assert [(t[a], t[b]) for a, b in bounds] == [(0, 20), (20, 49), (200, 229)]  # 9 s tails merged
    assert "1 gap(s)" in notes[0] and "the longest 151 s after time_s 49" in notes[0]


# ---- bad logs ------------------------------------------------------------------------------------------------------


def _csv(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_unsorted_and_repeated_times_are_refused(tmp_path):
    p = _csv(tmp_path, "time_s,x_m,y_m,power_w\n0,1,1,1\n2,1,1,1\n1,1,1,1\n")
    with pytest.raises(CalibrationError, match=r"bad\.csv: 'time_s' must increase strictly \(unsorted times\): row 3"):
        cal.read_csv_log(p)
    p = _csv(tmp_path, "time_s,x_m,y_m,power_w\n0,1,1,1\n1,1,1,1\n1,1,1,1\n")
    with pytest.raises(CalibrationError, match=r"\(repeated times\): row 3 has 1 s after 1 s \(row 2\)"):
        cal.read_csv_log(p)


def test_missing_and_bad_columns_are_named(tmp_path):
    with pytest.raises(CalibrationError, match="no battery column"):
        cal.read_csv_log(_csv(tmp_path, "time_s,x_m,y_m\n0,1,1\n1,1,1\n2,1,1\n"))
    with pytest.raises(CalibrationError, match="'x_m','y_m' or 'lon','lat'"):
        cal.read_csv_log(_csv(tmp_path, "time_s,x,y,power_w\n0,1,1,1\n"))
    with pytest.raises(CalibrationError, match=r"'power_w' must be a number: row 2: 'n/a'"):
        cal.read_csv_log(_csv(tmp_path, "time_s,x_m,y_m,power_w\n0,1,1,1\n1,1,1,n/a\n2,1,1,1\n"))
    with pytest.raises(CalibrationError, match="give 'voltage_v' with 'current_a'"):
        cal.read_csv_log(_csv(tmp_path, "time_s,x_m,y_m,voltage_v\n0,1,1,7\n1,1,1,7\n2,1,1,7\n"))
    with pytest.raises(CalibrationError, match="empty file"):
        cal.read_csv_log(_csv(tmp_path, ""))


def test_positions_off_the_terrain_or_on_nodata_are_refused(bump, table, logs):
    log = logs[0]
    x = log.x.copy()
    x[100] = 12.0
    off = cal.Log("off.csv", log.time_s, x, log.y, log.energy_j)
    with pytest.raises(CalibrationError, match=r"off\.csv: positions must lie on the terrain bump .* first at row 101"):
        cal.calibrate([(off, bump)], table=table)
    z = bump.heights.copy()
    row, col = bump.cell_of(float(log.x[50]), float(log.y[50]))
    z[row, col] = np.nan
    holed = Terrain(z, 0.25, name="holed")
    with pytest.raises(CalibrationError, match=r"passable cells of the terrain holed: .* is nodata"):
        cal.calibrate([(log, holed)], table=table)


def test_lonlat_needs_a_terrain_with_a_crs(bump, table):
    log = cal.log_from_arrays("ll.csv", np.arange(3.0), [1, 1, 1], [2, 2, 2], power_w=[1, 1, 1], lonlat=True)
    with pytest.raises(CalibrationError, match="'lon','lat' but the terrain bump has no CRS"):
        cal.track_steps(log, bump, table)


def test_gaps_are_warned_about_and_no_stretch_spans_one(bump, table, logs):
    log = logs[0]
    keep = (log.time_s < 100) | (log.time_s >= 160)  # a minute lost
    gap = cal.log_from_arrays("gap.csv", log.time_s[keep], log.x[keep], log.y[keep], energy_j=log.energy_j[keep])
    c = cal.calibrate([(gap, bump), (logs[1], bump)], table=table)
    assert any("gap.csv: 1 gap(s)" in w and "60.1 s after time_s 99.9" in w for w in c.warnings), c.warnings
    assert not any(s.start_s < 100 < s.end_s for s in c.stretches if s.log == "gap.csv")


def test_position_noise_and_positions_in_the_wrong_unit_are_warned_about(bump, table, logs):
    log = logs[0]
    assert 0.95 < cal.track_steps(log, bump, table).speed_ratio() < 1.05  # the generator walks at the model's speed
    assert 1.0 <= cal.track_jitter(log, bump) < 1.05
    rng = np.random.default_rng(5)  # 3 cm of position noise at 10 Hz: every standing sample becomes a step
    noisy = cal.Log("jitter.csv", log.time_s, log.x + rng.normal(0, 0.03, log.x.size), log.y, log.energy_j)
    c = cal.calibrate([(noisy, bump), (logs[1], bump)], table=table)
    assert any(w.startswith("jitter.csv: the logged track is") and "position noise" in w for w in c.warnings)
    # positions 10x too large (a unit slip): a 10x longer track in the same time, 10x faster than the gait
    big = Terrain(np.zeros((41, 41)), 2.5, name="big")
    wide = cal.Log("x10.csv", log.time_s, 10 * log.x, 10 * log.y, log.energy_j)
    assert 9 < cal.track_steps(wide, big, table).speed_ratio() < 11
    c = cal.calibrate([(wide, big), (logs[1], bump)], table=table)
    assert any(
        re.match(r"x10\.csv: the logged track moves (9\.\d+|10\.\d+)x faster than the robot walks", w)
        for w in c.warnings
    )


def test_negative_power_is_refused_or_warned_about(logs):
    log = logs[0]
    p = log.power_w.copy()
    p[10:40] = -0.2  # 3 s of charging: ~6 J of the log's ~23 J
    with pytest.raises(CalibrationError, match=r"neg\.csv: negative power in 30 of 3000 samples .* first at row 11"):
        cal.log_from_arrays("neg.csv", log.time_s, log.x, log.y, power_w=p)
    p = log.power_w.copy()
    p[10] = -0.05
    ok = cal.log_from_arrays("neg.csv", log.time_s, log.x, log.y, power_w=p)
    assert len(ok.warnings) == 1 and "integrated as logged" in ok.warnings[0]


def test_power_in_the_wrong_unit_is_refused(bump, table, logs):
    log = logs[0]
    mw = cal.Log("mw.csv", log.time_s, log.x, log.y, log.energy_j * 1000)  # mW read as W
    with pytest.raises(CalibrationError, match=r"mw\.csv: the mean battery power .* W per kg .* in mW"):
        cal.calibrate([(mw, bump)], table=table)
    kw = cal.Log("kw.csv", log.time_s, log.x, log.y, log.energy_j / 1000)  # W logged as kW
    with pytest.raises(CalibrationError, match=r"kw\.csv: the battery energy .* under 0.5x the model's leg work"):
        cal.calibrate([(kw, bump)], table=table)


def test_too_few_stretches_are_refused(bump, table):
    log = _logs(bump, table, n=1, duration_s=60.0)[0]
    with pytest.raises(CalibrationError, match=r"too few stretches to identify 2 parameter\(s\): 3, need at least 5"):
        cal.calibrate([(log, bump)], table=table)


def test_too_similar_stretches_are_refused(table):
    """On level ground at one speed without pauses, leg work is proportional to time: 1/efficiency and idle
    power cannot be told apart."""
    flat = Terrain(np.zeros((41, 41)), 0.25, name="flat")
    log = cal.synthetic_log(flat, [(1, 5), (9, 5)], table=table, electrical=TRUE, duration_s=200, pause_s=0)
    with pytest.raises(CalibrationError, match=r"too similar stretches .* condition number is .* \(> 1000\)"):
        cal.calibrate([(log, flat)], table=table)


def test_an_efficiency_over_one_stops_at_its_bound_and_says_so(bump, table, logs):
    """Logs that pay less than the model's leg work (here: 0.7 of it, plus idle) give efficiency 1, warned."""
    low = [
        cal.synthetic_log(bump, [(1, 1), (9, 9), (1, 9)], table=table, electrical=TRUE, duration_s=300, seed=s)
        for s in range(2)
    ]
    steps = [cal.track_steps(log, bump, table) for log in low]
    scaled = [
        cal.log_from_arrays(
            f"low{i}",
            log.time_s,
            log.x,
            log.y,
            energy_j=np.concatenate([[0], np.cumsum(0.7 * st.legs_j + 0.05 * st.duration_s)]),
        )  # fmt: skip
        for i, (log, st) in enumerate(zip(low, steps, strict=True))
    ]
    c = cal.calibrate([(log, bump) for log in scaled], table=table)
    eta = c.parameter("efficiency")
    assert eta.value == 1.0 and eta.at_bound
    assert any("'efficiency' stopped at its bound" in w for w in c.warnings)


# ---- the calibrated robot file -------------------------------------------------------------------------------------


def test_robot_file_reads_back_as_the_fitted_model(tmp_path, bump, table, logs):
    c = cal.calibrate([(log, bump) for log in logs], table=table, date="2026-12-21")
    path = cal.write_robot_file(tmp_path / "new.json", c, table.robot, name="mine")
    import json

    params, model, name, _ = parse_robot_json(json.loads(path.read_text()))
    assert params == table.robot and name == "mine"
    assert model == c.electrical
    assert model.idle_power_w == c.parameter("idle_power_w").value
    assert model.efficiency == c.parameter("efficiency").value
    prov = dict(model.provenance)
    assert prov["efficiency"].startswith("calibrated by hexcot calibrate on log0.csv, log1.csv (2026-12-21): sd ")


def test_lonlat_logs_on_a_terrain_with_a_crs_are_projected(tmp_path, bump, table, logs):
    """The same log as lon/lat on a UTM terrain (zone 14N) gives the same model along the track as in map metres."""
    a, _, c, _, e, f = bump.affine
    utm = Terrain(bump.heights, 0.25, transform=(a, 0.0, c + 500000.0, 0.0, e, f + 3600000.0), crs="EPSG:32614")
    log = logs[0]
    moved = cal.Log("m", log.time_s, log.x + 500000.0, log.y + 3600000.0, log.energy_j, log.power_w)
    path = cal.write_csv(moved, tmp_path / "ll.csv", crs=utm.crs)
    assert path.read_text().splitlines()[0] == "time_s,lon,lat,power_w"
    ll = cal.read_csv_log(path)
    assert ll.lonlat
    got = cal.track_steps(ll, utm, table)
    want = cal.track_steps(log, bump, table)
    np.testing.assert_allclose(got.legs_j.sum(), want.legs_j.sum(), rtol=1e-6)  # 12-digit degrees: ~1e-7 m


def test_the_reported_correlation_matches_refits_on_independent_logs(bump, table):
    # The delta-method correlation of (idle power, efficiency) against their spread over 12 calibrations, each on
    # its own seeded log: fitted idle power and efficiency trade off (more idle power, less drivetrain loss).
    reported, fits = [], []
    for seed in range(12):
        logs = _logs(bump, table, seed=seed, n=1, duration_s=200.0)
        c = cal.calibrate([(log, bump) for log in logs], table=table, date="2026-12-21")
        assert [p.name for p in c.parameters] == ["idle_power_w", "efficiency"]
        m = np.array(c.correlation)
        assert m.shape == (2, 2) and np.allclose(m, m.T) and np.all(np.diag(m) == 1.0)
        reported.append(m[0, 1])
        fits.append((c.parameter("idle_power_w").value, c.parameter("efficiency").value))
    empirical = np.corrcoef(np.array(fits).T)[0, 1]
    assert 0.5 < np.mean(reported) < 0.99 and abs(empirical - np.mean(reported)) < 0.2
    d = c.to_dict()["correlation"]
    assert d["parameters"] == ["idle_power_w", "efficiency"] and d["matrix"][0][1] == m[0, 1]


def test_a_fixed_parameter_is_uncorrelated(bump, table):
    true = ElectricalModel(idle_power_w=0.1, motor=MOTOR)
    logs = _logs(bump, table, true, seed=1)
    prior = ElectricalModel(idle_power_w=0.3, motor=Motor(1.0, 1e-3, 40.0, 0.7))
    fixed = cal.calibrate([(log, bump) for log in logs], table=table, electrical=prior, fix_gearbox_efficiency=True)
    names = [p.name for p in fixed.parameters]
    m = np.array(fixed.correlation)
    k = names.index("gearbox_efficiency")
    assert np.array_equal(m[k], np.eye(len(names))[k]) and -1 < m[0, names.index("resistance_ohm")] < 1
