"""The COT table: the shipped file is exactly the simulator's output, interpolation rules, and file validation."""

import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from hexcot.costmodel.compliant import simulate
from hexcot.costmodel.errors import TableError
from hexcot.costmodel.params import RobotParams, Surface
from hexcot.costmodel.table import MODEL_VERSION, CotTable, TableGrid, build_table, default_table_path


@pytest.fixture(scope="module")
def table():
    return CotTable.load()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    grid = TableGrid(slopes=(-0.1, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5), mus=(0.4, 0.6), kss=(50.0, 500.0))
    t = build_table(grid=grid)
    path = t.save(tmp_path_factory.mktemp("table") / "small.npz")
    return path, t


def test_shipped_table_matches_current_robot_and_model_version(table):
    assert table.metadata["model_version"] == MODEL_VERSION
    assert table.robot == RobotParams()
    assert table.path == default_table_path()
    g = TableGrid()
    np.testing.assert_array_equal(table.slopes, g.slopes)
    assert table.slopes[0] == -0.6 and table.slopes[-1] == 0.6 and np.max(np.diff(table.slopes)) <= 0.02 + 1e-12
    assert table.mus.size >= 8 and table.kss.size >= 8 and table.kss[0] == 20 and table.kss[-1] == 1e5


def test_shipped_entries_are_exactly_what_the_simulator_gives(table):
    rng = np.random.default_rng(2026)
    feasible = np.argwhere(table.arrays["feasible"])
    infeasible = np.argwhere(~table.arrays["feasible"])
    picks = [tuple(feasible[i]) for i in rng.choice(len(feasible), 5, replace=False)]
    picks.append(tuple(infeasible[rng.integers(len(infeasible))]))
    for i, j, k in picks:
        s, m, ks = table.slopes[i], table.mus[j], table.kss[k]
        r = simulate(RobotParams(), Surface(mu=m, k_s=ks), s)
        assert table.arrays["feasible"][i, j, k] == r.feasible
        pairs = {
            "cot_no_regen": r.cot_no_regen,
            "cot_regen": r.cot,
            "coc": r.coc,
            "speed_mps": r.speed_mps if r.feasible else 0.0,
        }
        if r.feasible:
            pairs.update({f"frac_{n}": v for n, v in r.fractions.items()})
        for key, value in pairs.items():
            stored = table.arrays[key][i, j, k]
            if math.isnan(value):  # fractions of a negative (braking) input are undefined
                assert math.isnan(stored), (key, s, m, ks)
            elif math.isinf(value):
                assert stored == value, (key, s, m, ks)
            else:
                assert stored == pytest.approx(value, rel=1e-9, abs=1e-15), (key, s, m, ks)


def test_interpolation_is_exact_at_grid_points(table):
    s, m, k = np.meshgrid(table.slopes, table.mus, table.kss, indexing="ij")
    got = table.cot(s, m, k)
    # A grid point is passable when the simulator found a steady gait there and it is not above the surface's
    # critical slope (the first stall above level ground; with the heading held the gait stops cleanly there,
    # but an isolated gait above it would still count as impassable).
    passable = table.arrays["feasible"] & (s <= table.critical[None, :, :])
    assert (table.arrays["feasible"] & ~passable).sum() <= 0.01 * passable.size
    want = np.where(passable, table.arrays["cot_no_regen"], np.inf)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(table.speed(s, m, k), np.where(passable, table.arrays["speed_mps"], 0), rtol=1e-12)


def test_interpolation_is_linear_in_slope_and_log_ks(table):
    j, k = list(table.mus).index(0.5), list(table.kss).index(100.0)
    i = int(np.searchsorted(table.slopes, 0.1))
    a, b = table.arrays["cot_no_regen"][i : i + 2, j, k]
    mid = 0.5 * (table.slopes[i] + table.slopes[i + 1])
    assert table.cot(mid, 0.5, 100.0) == pytest.approx(0.5 * (a + b), rel=1e-12)
    c, d = table.arrays["cot_no_regen"][i, j, k : k + 2]
    kmid = math.sqrt(table.kss[k] * table.kss[k + 1])  # the midpoint in log k_s
    assert table.cot(table.slopes[i], 0.5, kmid) == pytest.approx(0.5 * (c + d), rel=1e-12)


def test_monotone_where_the_data_is(table):
    j, k = list(table.mus).index(0.5), list(table.kss).index(100.0)
    uphill = (table.slopes >= 0) & table.arrays["feasible"][:, j, k]
    data = table.arrays["cot_no_regen"][uphill, j, k]
    assert np.all(np.diff(data) > 0)  # COT rises with slope on this surface
    fine = np.linspace(table.slopes[uphill][0], table.slopes[uphill][-1], 500)
    assert np.all(np.diff(table.cot(fine, 0.5, 100.0)) >= 0)


def test_out_of_range_surface_raises_with_the_range(table):
    with pytest.raises(ValueError, match=r"'mu' must be within the table's range \[0.1, 1.2\]: 1.5"):
        table.cot(0.1, 1.5, 100.0)
    with pytest.raises(ValueError, match=r"'k_s' must be within .*\[20, 100000\]"):
        table.speed(0.1, 0.5, np.array([100.0, 5.0]))
    with pytest.raises(ValueError, match="'mu'"):
        table.cot(0.1, math.nan, 100.0)


def test_impassable_is_inf_never_extrapolated(table):
    assert table.cot(0.61, 0.5, 100.0) == math.inf  # beyond the table
    assert table.cot(-0.7, 0.5, 100.0) == math.inf
    crit = table.critical_slope(0.5, 100.0)
    assert table.cot(crit + 1e-3, 0.5, 100.0) == math.inf
    assert table.speed(crit + 1e-3, 0.5, 100.0) == 0.0
    assert not table.feasible(0.55, 0.5, 100.0) and table.feasible(0.1, 0.5, 100.0)
    assert table.coc(0.0, 0.5, 100.0) == math.inf and math.isfinite(table.coc(0.2, 0.5, 100.0))
    assert table.cot(math.nan, 0.5, 100.0) == math.inf


def test_critical_slope_brackets_the_simulator(table):
    # The bisection's bracket, re-simulated: a gait at the critical slope, a stall one bisection step above it.
    crit = table.critical_slope(0.5, 100.0)
    assert 0.3 < crit < 0.45
    step = 0.02 / 2**7
    assert simulate(surface=Surface(0.5, 100.0), slope=crit).feasible
    assert not simulate(surface=Surface(0.5, 100.0), slope=crit + step).feasible
    # More friction climbs steeper.
    assert table.critical_slope(0.8, 1e4) > table.critical_slope(0.5, 1e4) > table.critical_slope(0.2, 1e4)


def test_optimal_climb_slope_minimises_coc(table):
    opt = table.optimal_climb_slope(0.5, 100.0)
    assert 0.0 < opt < table.critical_slope(0.5, 100.0)
    best = table.coc(opt, 0.5, 100.0)
    for other in (opt - 0.06, opt + 0.06):
        assert table.coc(other, 0.5, 100.0) > best
    assert np.shape(table.optimal_climb_slope(np.array([0.5, 0.8]), 100.0)) == (2,)


def test_downhill_costs_less_than_flat_and_regen_can_go_negative(table):
    assert table.cot(-0.1, 0.5, 100.0) < table.cot(0.0, 0.5, 100.0)
    assert table.cot(-0.3, 0.5, 100.0, regen=True) < 0 <= table.cot(-0.3, 0.5, 100.0)
    assert table.min_cot_per_metre(0.5, 100.0) <= table.cot(-0.1, 0.5, 100.0)


def test_small_build_round_trip_and_executor_gives_identical_arrays(small):
    path, built = small
    loaded = CotTable.load(path)
    assert loaded.metadata["checksum"] == built.metadata["checksum"]
    with ThreadPoolExecutor(max_workers=2) as ex:
        again = build_table(
            grid=TableGrid(slopes=tuple(built.slopes), mus=tuple(built.mus), kss=tuple(built.kss)), executor=ex
        )
    assert again.metadata["checksum"] == built.metadata["checksum"]
    r = simulate(surface=Surface(0.6, 500.0), slope=0.2)
    assert loaded.cot(0.2, 0.6, 500.0) == pytest.approx(r.cot_no_regen, rel=1e-12)


def _rewrite(src, dst, *, drop=None, change=None, metadata=None):
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    if drop:
        data.pop(drop)
    if change:
        key, value = change
        a = data[key].copy()
        a.flat[0] = value
        data[key] = a
    if metadata:
        md = json.loads(str(data["metadata"]))
        md.update(metadata)
        data["metadata"] = np.array(json.dumps(md))
    np.savez(dst, **data)


def test_bad_files_are_refused_with_the_file_and_the_fix(small, tmp_path):
    path, _ = small
    with pytest.raises(TableError, match=r"not found: .*nope.npz; rebuild it with: hexcot table build"):
        CotTable.load(tmp_path / "nope.npz")
    raw = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TableError, match=r"trunc.npz is unreadable or corrupt"):
        CotTable.load(tmp_path / "trunc.npz")
    (tmp_path / "junk.npz").write_text("not a table")
    with pytest.raises(TableError, match="junk.npz"):
        CotTable.load(tmp_path / "junk.npz")
    _rewrite(path, tmp_path / "nokey.npz", drop="coc")
    with pytest.raises(TableError, match=r"lacks \['coc'\]"):
        CotTable.load(tmp_path / "nokey.npz")
    _rewrite(path, tmp_path / "tampered.npz", change=("cot_no_regen", 0.123))
    with pytest.raises(TableError, match="fails its checksum"):
        CotTable.load(tmp_path / "tampered.npz")
    _rewrite(path, tmp_path / "old.npz", metadata={"model_version": "ssl-0"})
    with pytest.raises(
        TableError, match=rf"model version 'ssl-0', but this code is '{MODEL_VERSION}'.*hexcot table build"
    ):
        CotTable.load(tmp_path / "old.npz")


def test_failed_save_leaves_the_old_file_and_no_temporary(small, tmp_path, monkeypatch):
    path, built = small
    target = tmp_path / "t.npz"
    built.save(target)
    before = target.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError, match="disk full"):
        built.save(target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npz"]
