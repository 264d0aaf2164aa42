"""The ahead-of-time kernels (planner/_compiled.py): the same bits as the JIT, no numba at run time, safe fallbacks.

The module is built into a temporary cache folder (some 20 s; the conftest turns the AOT path off everywhere
else) and the build kept for the next session in the suite's own folder (:func:`kept_build`, never the user's
cache), keyed by everything the build depends on: the module's name (the kernels' source, the specs, numpy, the
interpreter), ``planner/_compiled.py`` itself and numba's version. Any change to them builds afresh, and a build
always checks the first-run note; a session that finds the kept build copies it into its temporary cache, and
the note is checked by a build that copies it (``test_a_first_run_says_it_compiles_and_then_loads_its_build``).
"""

import hashlib
import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexcot.costmodel import _interp
from hexcot.planner import Cell, Terrain, _compiled, _search, plan_route, prepare
from hexcot.planner.samples import sample_path

JACKSBORO = ["plan", str(sample_path("jacksboro")), "--start", "740000,4050000", "--goal", "755000,4060000"]


FIRST_RUN_NOTE = "first run: compiling the search kernels ahead of time"


def kept_build() -> Path:
    """Where the suite keeps its AOT build between sessions (``$XDG_CACHE_HOME/hexcot-tests/aot``, not hexcot's
    cache folder): a file named after :func:`_compiled.module_name` and a hash of ``_compiled.py`` and numba's
    version, so that a change to the kernels, the specs, the builder or the compiler is built afresh."""
    import numba

    h = hashlib.sha256(Path(_compiled.__file__).read_bytes())
    h.update(numba.__version__.encode())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    suffix = _compiled.module_path().name[len(_compiled.module_name()) :]
    return base / "hexcot-tests" / "aot" / f"{_compiled.module_name()}_{h.hexdigest()[:12]}{suffix}"


@pytest.fixture(scope="module")
def aot(tmp_path_factory):
    """The AOT module in a temporary cache folder, built there (and kept, :func:`kept_build`) or copied from the
    kept build; active for the test, the JIT again afterwards."""
    cache = tmp_path_factory.mktemp("hexcot-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("HEXCOT_CACHE_DIR", str(cache))
    mp.setenv("HEXCOT_AOT", "1")
    kept = kept_build()
    notes = io.StringIO()
    if kept.is_file():
        _compiled.module_path().parent.mkdir(parents=True)
        shutil.copy2(kept, _compiled.module_path())
        assert _compiled.activate(stream=notes) and notes.getvalue() == ""  # there: loaded, not built
    else:
        assert _compiled.activate(stream=notes), notes.getvalue()
        assert FIRST_RUN_NOTE in notes.getvalue()
        try:  # kept under a temporary name, then renamed: a second suite running at once reads a whole file
            kept.parent.mkdir(parents=True, exist_ok=True)
            part = kept.with_name(f".{kept.name}.{os.getpid()}")
            shutil.copy2(_compiled.module_path(), part)
            os.replace(part, kept)
            _compiled.prune(kept.parent, kept)  # the suite's builds unused for a month
        except OSError:  # a read-only home: the next session builds again
            pass
    _compiled.deactivate()
    yield cache
    _compiled.deactivate()
    mp.undo()


@pytest.fixture
def active(aot, monkeypatch):
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(aot))
    monkeypatch.setenv("HEXCOT_AOT", "1")
    notes = io.StringIO()
    assert _compiled.activate(build=False, stream=notes) and notes.getvalue() == ""  # built: loaded, silently
    yield
    _compiled.deactivate()


def layered_hill(n=40):
    y, x = np.mgrid[0:n, 0:n] * 0.05
    z = 0.4 * np.exp(-((x - 1.0) ** 2 + (y - 1.0) ** 2) / 0.3) + 0.05 * np.sin(3 * x)
    classes = ((x + y) > 2.0).astype(np.int64)
    legend = {0: {"mu": 0.5, "k_s": 100.0, "name": "a"}, 1: {"mu": 0.9, "k_s": 1e4, "name": "b"}}
    return Terrain(z, 0.05, classes=classes, legend=legend)


def searches(terrain, objective):
    """Costs, predecessors and settled counts of forward, reverse, A* and budgeted searches, and a route's parts."""
    graph = prepare(terrain, objective=objective)
    out = []
    for kw in ({}, {"reverse": True}, {"target": 40 * 39 + 39}, {"max_cost": 5.0}):
        r = graph.search(0, **kw)
        out.append((r.cost, r.pred, r.settled, r.status))
    route = plan_route(terrain, Cell(0, 0), Cell(39, 39), objective=objective)
    out.append((route.energy_j, route.duration_s, route.cells))
    return out


def continuous_hill(n=40):
    t = layered_hill(n)
    mu = np.round(np.random.default_rng(2).uniform(0.4, 1.0, t.shape), 2)  # ~60 distinct values: many classes
    return Terrain(t.heights, 0.05, mu=mu, k_s=np.full(t.shape, 1000.0))


@pytest.mark.parametrize("make, objective", [(layered_hill, "energy"), (continuous_hill, "time")])
def test_the_aot_kernels_search_to_the_jit_bits(aot, monkeypatch, objective, make):
    t = make()
    jit = searches(t, objective)
    assert not _compiled.using_aot()
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(aot))
    monkeypatch.setenv("HEXCOT_AOT", "1")
    assert _compiled.activate(build=False)
    _compiled.FALLBACKS.clear()
    try:
        assert _compiled.using_aot()
        fast = searches(t, objective)
    finally:
        _compiled.deactivate()
    assert _compiled.FALLBACKS == {}  # every kernel call went to the AOT module
    for a, b in zip(jit, fast, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)


def test_the_aot_interpolation_gives_the_jit_bits(active):
    rng = np.random.default_rng(5)
    from hexcot.planner.graph import default_table

    table = default_table()
    n = 5000  # above _interp.SMALL: the compiled kernels
    inc = rng.uniform(0, 0.5, n)
    course = rng.uniform(0, np.pi, n)
    mu = rng.uniform(table.mus[0], table.mus[-1], n)
    ks = np.exp(rng.uniform(np.log(table.kss[0]), np.log(table.kss[-1]), n))
    assert _interp.for_size(n) is not _interp.kernels(True)
    fast = table.cot(inc, course, mu, ks)
    _interp.use_compiled(None)
    jit = table.cot(inc, course, mu, ks)
    assert np.isfinite(jit).sum() > n // 2
    assert np.array_equal(fast, jit, equal_nan=True)


def test_a_call_of_other_types_goes_to_the_jit_not_to_a_crash(active):
    z = np.random.default_rng(0).random((6, 7))
    ok = np.ones(z.shape, dtype=bool)
    kernels = _compiled.search()
    want = _search.horn(z, ok, 1.0, 1.0, np.empty((z.size, 2)), 0.0)
    # float32 heights and a Fortran-ordered mask: not what the AOT function was compiled for
    _compiled.FALLBACKS.clear()
    got = kernels.horn(z.astype(np.float32), np.asfortranarray(ok), 1.0, 1.0, np.empty((z.size, 2)), 0.0)
    assert np.allclose(got, want, rtol=1e-6) and _compiled.FALLBACKS == {"horn": 1}
    assert kernels.horn(z, ok, 1.0, 1.0, np.empty((z.size, 2)), 0.0).tolist() == want.tolist()
    assert kernels.edge_table is _compiled._jit("planner").edge_table  # not in the module: the JIT's
    assert kernels.STATUS_LIMIT == _compiled.STATUS_LIMIT == _search.STATUS_LIMIT == 3


def test_a_fresh_plan_with_the_module_imports_no_numba_and_prints_the_jit_route(aot):
    code = (
        "import sys; from hexcot.api.cli import main\n"
        "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
        "print('numba' in sys.modules, 'scipy' in sys.modules, file=sys.stderr)"
    )
    env = dict(os.environ, HEXCOT_CACHE_DIR=str(aot), HEXCOT_AOT="1")
    fast = subprocess.run([sys.executable, "-c", code, *JACKSBORO], env=env, capture_output=True, text=True)
    assert fast.stderr.strip() == "False False", fast.stderr
    env["HEXCOT_AOT"] = "0"
    jit = subprocess.run([sys.executable, "-c", code, *JACKSBORO], env=env, capture_output=True, text=True)
    assert jit.stderr.strip() == "True True", jit.stderr
    assert "energy" in fast.stdout and fast.stdout == jit.stdout


def test_a_first_run_says_it_compiles_and_then_loads_its_build(aot, monkeypatch, tmp_path):
    # activate's first run with the build itself replaced by a copy of the module (the fixture built or copied
    # it; a real build checks the same note): the note names the folder, and the module it built is the one used
    built = aot / "aot" / _compiled.module_path().name
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("HEXCOT_AOT", "1")
    calls = []

    def build_module(path=None):
        path = _compiled.module_path() if path is None else Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built, path)
        calls.append(path)
        return path

    monkeypatch.setattr(_compiled, "build_module", build_module)
    notes = io.StringIO()
    try:
        assert _compiled.activate(stream=notes) and _compiled.using_aot()
    finally:
        _compiled.deactivate()
    assert calls == [tmp_path / "aot" / built.name]
    assert FIRST_RUN_NOTE in notes.getvalue() and str(tmp_path / "aot") in notes.getvalue()
    notes = io.StringIO()
    try:  # the second run loads it silently
        assert _compiled.activate(stream=notes) and notes.getvalue() == "" and len(calls) == 1
    finally:
        _compiled.deactivate()


def test_the_module_name_follows_the_source_and_the_specs(monkeypatch):
    name = _compiled.module_name()
    assert name.startswith("_hexcot_aot_") and name == _compiled.module_name()
    specs = {part: dict(kernels) for part, kernels in _compiled.SPECS.items()}
    specs["planner"]["horn"] = "f8:2 b1:2 f8 f8 f8:2 f8 f8"
    monkeypatch.setattr(_compiled, "SPECS", specs)
    assert _compiled.module_name() != name


def test_off_or_unbuildable_leaves_the_jit_and_says_why(monkeypatch, tmp_path):
    monkeypatch.setenv("HEXCOT_AOT", "0")
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "cache"))
    assert not _compiled.activate() and not (tmp_path / "cache").exists()
    monkeypatch.setenv("HEXCOT_AOT", "1")
    assert not _compiled.activate(build=False) and not (tmp_path / "cache").exists()
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "file"))
    notes = io.StringIO()
    assert not _compiled.activate(stream=notes)
    assert "could not compile the kernels ahead of time" in notes.getvalue() and "using numba's JIT" in notes.getvalue()
    assert not _compiled.using_aot()
    # a broken module file: not loaded, and the message says how to rebuild
    monkeypatch.setenv("HEXCOT_CACHE_DIR", str(tmp_path / "broken"))
    path = _compiled.module_path()
    path.parent.mkdir(parents=True)
    path.write_bytes(b"\x7fELF not really")
    notes = io.StringIO()
    assert not _compiled.activate(stream=notes) and "delete the file to rebuild" in notes.getvalue()
    assert not _compiled.using_aot()


def test_builds_unused_for_a_month_are_pruned_and_the_one_in_use_kept(tmp_path):
    keep = tmp_path / "_hexcot_aot_aaaa.so"
    old, recent = tmp_path / "_hexcot_aot_bbbb.so", tmp_path / "_hexcot_aot_cccc.so"
    other = tmp_path / "notes.txt"
    for f in (keep, old, recent, other):
        f.write_bytes(b"x")
    now = 1e9
    month = _compiled.PRUNE_AFTER_S
    for f, age in ((keep, 2 * month), (old, month + 60), (recent, month - 60), (other, 2 * month)):
        os.utime(f, (now - age, now - age))
    assert _compiled.prune(tmp_path, keep, now=now) == [old]
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(f.name for f in (keep, recent, other))


def test_the_jit_kernels_get_their_inputs_read_only_and_their_outputs_as_they_are():
    # numba compiles one signature per kernel only if every caller passes inputs of one writability
    seen = []

    def horn(*args):
        seen.append([a.flags.writeable if isinstance(a, np.ndarray) else a for a in args])
        return "ran"

    horn.py_func = horn  # what marks a numba dispatcher
    fake = type(sys)("fake_search")
    fake.horn, fake.BIG = horn, 1e200
    kernels = _compiled._ReadOnlyInputs(fake, "planner")
    z, ok, out = np.zeros((3, 3)), np.ones((3, 3), dtype=bool), np.empty((9, 2))
    assert kernels.horn(z, ok, 1.0, 1.0, out, 0.0) == "ran" and kernels.BIG == 1e200
    assert seen == [[False, False, 1.0, 1.0, True, 0.0]]  # out (marked "f8:2!") stays writable
    assert z.flags.writeable and ok.flags.writeable  # the caller's arrays are untouched (read-only views)
    assert _compiled.search().horn is _compiled.search().horn  # the wrapper is made once


def test_each_spec_names_as_many_arguments_as_its_kernel_takes():
    # the specs are derived from the groups, but a kernel's positional arity is still written once in SPECS
    import inspect

    from hexcot.planner import _sampling

    sources = {"planner": _search, "sampling": _sampling, "costmodel": _interp.kernels(False)}
    for part, kernels in _compiled.SPECS.items():
        for name, spec in kernels.items():
            f = getattr(sources[part], name)
            params = list(inspect.signature(getattr(f, "py_func", f)).parameters)
            assert len(params) == len(spec.split()), (part, name, params, spec)
    assert _compiled.SPECS["planner"]["grid_search"] == "grid b1:2 nbr curves search f8:1 i8:1"  # 7, not 28


def test_a_group_is_made_from_its_source_object_and_converts_its_scalars():
    from hexcot.planner.neighbours import neighbour_table

    nb = neighbour_table(16, 0.5, 0.25)
    g = _compiled.Neighbours.of(nb)
    assert g._fields == _compiled.Neighbours._fields and g.offsets is nb.offsets and g.dy == 0.25
    assert len(_compiled.Neighbours.KINDS) == len(g) == 8
    s = _compiled.SearchArgs.of(
        source=np.int32(3), target=-1, stop_at_target=1, max_cost=5, max_settled=10, potential=0, reverse=0,
        h_rate=0, true_max=np.inf,
    )  # fmt: skip
    assert [type(v) for v in s] == [int, int, bool, float, int, float, bool, float, float]
    with pytest.raises(TypeError, match="no field 'step_m'"):
        _compiled.Curves.of(None, step_m=1.0)
    with pytest.raises(AttributeError):  # a field neither given nor on the source
        _compiled.Curves.of(nb)


def test_a_group_with_other_types_goes_to_the_jit_not_to_a_crash(active):
    from hexcot.planner.neighbours import neighbour_table

    nb = neighbour_table(8, 1.0, 1.0)
    cls = np.zeros((5, 6), dtype=np.int32)
    cls[:, 3] = -1  # a wall: the right half is not reachable
    kernels = _compiled.search()
    want = kernels.reachable_components(cls, 0, _compiled.Neighbours.of(nb))
    assert want.sum() == 15
    _compiled.FALLBACKS.clear()
    assert kernels.reachable_components(cls, 0, _compiled.Neighbours.of(nb)).tolist() == want.tolist()
    assert _compiled.FALLBACKS == {}  # the AOT module's
    narrow = _compiled.Neighbours.of(nb, offsets=nb.offsets.astype(np.int32))  # not the compiled field type
    assert kernels.reachable_components(cls, 0, narrow).tolist() == want.tolist()
    plain = tuple(_compiled.Neighbours.of(nb))  # a plain tuple is not the group
    assert kernels.reachable_components(cls, 0, plain).tolist() == want.tolist()
    assert _compiled.FALLBACKS == {"reachable_components": 2}


def test_the_jit_kernels_get_the_arrays_of_a_group_read_only():
    seen = []

    def reachable_components(*args):
        seen.append((type(args[2]), [a.flags.writeable for a in args[2] if isinstance(a, np.ndarray)]))
        return "ran"

    reachable_components.py_func = reachable_components
    fake = type(sys)("fake_search")
    fake.reachable_components = reachable_components
    kernels = _compiled._ReadOnlyInputs(fake, "planner")
    from hexcot.planner.neighbours import neighbour_table

    nb = neighbour_table(4, 1.0, 1.0)
    writable = _compiled.Neighbours.of(nb, **{f: getattr(nb, f).copy() for f in ("offsets", "run", "cells")})
    assert kernels.reachable_components(np.zeros((2, 2), dtype=np.int32), 0, writable) == "ran"
    assert seen == [(_compiled.Neighbours, [False] * 6)] and writable.offsets.flags.writeable


def test_the_module_name_follows_the_groups(monkeypatch):
    name = _compiled.module_name()
    groups = dict(_compiled.GROUPS)
    kinds = dict(zip(_compiled.Curves._fields, _compiled.Curves.KINDS, strict=True))
    groups["curves"] = _compiled._group("Curves", "a field of another kind", **{**kinds, "padded": "f8:2"})
    monkeypatch.setattr(_compiled, "GROUPS", groups)
    assert _compiled.module_name() != name
