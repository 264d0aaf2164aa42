"""Which compiled kernels the planner runs: numba's JIT (the default), or an ahead-of-time module. Private.

The search kernels live in :mod:`hexcot.planner._search`, decorated with numba's ``njit``; importing that module
imports numba (0.2 s), and the first call of a cached kernel makes numba fill its typing and lowering registries
(0.3 s, which imports ``scipy.linalg``). A warm service never notices; a one-shot ``hexcot plan`` spends half a
second in it before any work (docs/startup.md). So the kernels a plan or a range calls (and those of
:mod:`._sampling`, for layered terrains) can also be compiled ahead of time, with ``numba.pycc``, from the very
same functions (``dispatcher.py_func``), into an ordinary extension module that needs only numpy at run time:

- :func:`search` returns the kernels to call: the AOT module's where :func:`activate` loaded one, else
  :mod:`._search` itself (the JIT dispatchers). Callers write ``_compiled.search().grid_search(...)``;
  :func:`sampling` likewise for :mod:`._sampling`.
- :func:`activate` (the CLI's ``plan`` and ``range`` call it) loads the module for this exact source, numpy and
  Python from the cache folder, building it first when it is absent (once, tens of seconds; said on stderr).
  ``HEXCOT_AOT=0`` turns it off; a build that fails (no C compiler) warns once and leaves the JIT in place.
- The module is keyed by a hash of ``_search.py``, ``_sampling.py``, ``costmodel/_interp.py``, :data:`SPECS`,
  numpy's version and the interpreter, so a changed kernel or upgraded numpy is never served by a stale build.
- The kernels take their arrays in groups, named tuples defined once here (:data:`GROUPS`: ``Grid``,
  ``Neighbours``, ``Curves``, ``SearchArgs``), each field with its argument kind: the call sites make them with
  ``Group.of(source, **fields)`` (field names are the source object's attributes), and :data:`SPECS` names
  them by word, so the AOT signatures, the checks below and the JIT's read-only wrapping all come from the same
  definition (``grid_search`` takes 7 arguments, not 28). ``numba.pycc`` exports named tuple arguments as it
  does arrays.
- An AOT function trusts its arguments' types (a wrong dtype would crash the process), so each is wrapped:
  arguments of exactly the declared kinds go to it, anything else to the JIT version (as do kernels the module
  does not hold). The AOT functions hold the GIL, so the service and the library (threaded searches) keep the
  JIT; the CLI runs a small mission's searches in turn on them.

Results are the same bits either way (tests/planner/test_compiled.py).
"""

from __future__ import annotations

import collections
import hashlib
import importlib.machinery
import importlib.util
import os
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

STATUS_DONE, STATUS_TARGET, STATUS_BUDGET, STATUS_LIMIT = 0, 1, 2, 3
"""How a search ended: the queue emptied; the target (or every stop) settled; the cost budget; the node limit."""


class _Group(tuple):
    """Base of the argument groups below: a named tuple of arrays and scalars whose fields carry their argument
    kinds (:data:`SPECS`' notation) in ``KINDS``. numba takes it as one argument (a named tuple type) in the JIT
    and in the ahead-of-time module alike; the fields' names are the attributes of the objects it is made from."""

    __slots__ = ()
    _fields: tuple[str, ...] = ()
    KINDS: tuple[str, ...] = ()

    @classmethod
    def of(cls, source: Any = None, /, **given: Any) -> Any:
        """The group from ``given`` fields, the others read off ``source`` (an attribute of the field's name);
        scalars converted to their kind (``float``, ``int``, ``bool``), arrays passed as they are."""
        unknown = set(given) - set(cls._fields)
        if unknown:
            raise TypeError(f"{cls.__name__} has no field {sorted(unknown)[0]!r}: {cls._fields}")
        values = []
        for name, kind in zip(cls._fields, cls.KINDS, strict=True):
            value = given[name] if name in given else getattr(source, name)
            values.append(_SCALARS[kind](value) if kind in _SCALARS else value)
        return cls(*values)


def _group(name: str, doc: str, **kinds: str) -> Any:
    """A named tuple class (a :class:`_Group`) with these fields and argument kinds, importable from this module
    under ``name`` (numba's cache pickles the class of a named tuple argument by its qualified name)."""
    base = collections.namedtuple(name, list(kinds))  # type: ignore[misc]
    cls: Any = type(name, (base, _Group), {"__slots__": (), "__doc__": doc, "__module__": __name__})
    cls.KINDS = tuple(kinds.values())
    return cls


Grid = _group(
    "Grid",
    "A terrain's arrays: heights (H x W) [m], surface classes (H x W, < 0 impassable), each cell's height "
    "gradient rows (H*W x 2, dz/dx and dz/dy; a (1, 2) placeholder when the costs ignore the cross-slope).",
    z="f8:2",
    classes="i4:2",
    grad="f8:2",
)
Neighbours = _group(
    "Neighbours",
    "A neighbour table's arrays (:class:`hexcot.planner.neighbours.NeighbourTable`, made with ``of(table)``) "
    "and its cell size [m].",
    offsets="i8:2",
    run="f8:1",
    cells="i8:3",
    share="f8:2",
    n_cells="i8:1",
    cross_weights="f8:3",
    dx="f8",
    dy="f8",
)
Curves = _group(
    "Curves",
    "Cost curves per horizontal metre (C x n grades x m cross grades) on a uniform grade grid from ``grade0`` "
    "by ``step`` and cross grades by ``cross_step`` (:class:`hexcot.planner.costs.CostCurves`), and the search's "
    "padded copy of them (``_search._padded``; a (0, 1, 1) placeholder where a kernel does not read it).",
    weights="f8:3",
    grade0="f8",
    step="f8",
    cross_step="f8",
    padded="f8:3",
)
SearchArgs = _group(
    "SearchArgs",
    "One search's settings (:func:`hexcot.planner._search.grid_search`).",
    source="i8",
    target="i8",
    stop_at_target="b1",
    max_cost="f8",
    max_settled="i8",
    potential="f8",
    reverse="b1",
    h_rate="f8",
    true_max="f8",
)
GROUPS: dict[str, Any] = {"grid": Grid, "nbr": Neighbours, "curves": Curves, "search": SearchArgs}
"""The argument groups by their name in :data:`SPECS`."""

SPECS: dict[str, dict[str, str]] = {
    # module -> kernel -> its arguments: "f8", "i8", "b1" scalars; "f8:2" a C-contiguous 2-D float64 array
    # (read-only: an input), "f8:2!" one the kernel writes; a word of GROUPS one group (a named tuple argument)
    "planner": {
        "grid_search": "grid b1:2 nbr curves search f8:1 i8:1",
        "horn": "f8:2 b1:2 f8 f8 f8:2! f8",
        "_padded": "f8:3",
        "path_weights": "grid i8:1 i8:1 nbr curves curves",
        "tree_costs": "grid i1:1 b1:1 i8 nbr curves b1 f8:1",
        "reachable_components": "i4:2 i8 nbr",
    },
    "sampling": {  # planner/_sampling.py: the curves of a layered terrain's many surface classes
        "table_curves": "f8:2! f8:2! f8:1 f8:1 f8:1 f8:1 f8 f8",
        "reweighted_min": "f8:3 f8:1 f8",
    },
    "costmodel": {
        "interp4": "f8:1 f8:1 f8:1 f8:1 f8:4 f8:4 f8:4 f8:1 f8:1 f8:1 f8:1 f8 f8:1!",
        "interp4_planes": "f8:1 f8:1 f8:1 f8:1 f8:4 f8:4 f8:4 f8:1 f8:1 f8:1 f8:1 f8:1 f8:1 f8 f8:2!",
        "per_metre": "f8:2! f8:2 f8:1 f8:2 b1 b1",
    },
}
_SCALARS: dict[str, Callable[[Any], Any]] = {"f8": float, "i8": int, "b1": bool}
_DTYPES = {"f8": np.float64, "i8": np.int64, "i4": np.int32, "i1": np.int8, "b1": np.bool_}
_ACTIVE: types.SimpleNamespace | None = None
FALLBACKS: dict[str, int] = {}
"""Calls of an AOT kernel that went to the JIT because their argument types differ from the compiled ones."""
_SAMPLING: types.SimpleNamespace | None = None
_HERE = Path(__file__).resolve().parent


def search() -> Any:
    """The search kernels to call: the ahead-of-time module's (after :func:`activate`), else the JIT's."""
    if _ACTIVE is not None:
        return _ACTIVE
    return _jit("planner")


def sampling() -> Any:
    """The sampling kernels of :mod:`._sampling` (a layered terrain's curves): the AOT module's, else the JIT's."""
    if _SAMPLING is not None:
        return _SAMPLING
    return _jit("sampling")


def using_aot() -> bool:
    """Whether :func:`search` and :func:`sampling` serve the ahead-of-time kernels."""
    return _ACTIVE is not None


class _ReadOnlyInputs:
    """A module's JIT kernels, each called with its input arrays read-only (:func:`hexcot.costmodel.util.readonly`)
    and the arrays it writes (marked ``!`` in :data:`SPECS`) as they are: numba then compiles one signature per
    kernel, not one per mix of read-only and writable inputs. Other attributes are the module's own."""

    def __init__(self, module: types.ModuleType, part: str):
        self._module = module
        self._part = part

    def __getattr__(self, name: str):
        f = getattr(self._module, name)
        if name.startswith("__") or not hasattr(f, "py_func"):  # constants, plain helpers
            return f
        from hexcot.costmodel.util import readonly

        kinds = SPECS.get(self._part, {}).get(name, "").split()
        written = frozenset(i for i, k in enumerate(kinds) if k.endswith("!"))

        def call(*args):
            return f(*(a if i in written else _readonly(a, readonly) for i, a in enumerate(args)))

        call.__name__ = name
        setattr(self, name, call)  # made once per kernel
        return call


def _readonly(a: Any, readonly: Callable[[np.ndarray], np.ndarray]) -> Any:
    """An input argument with its arrays read-only: an array, or the arrays of a group (:class:`_Group`)."""
    if type(a) is np.ndarray:
        return readonly(a)
    if isinstance(a, _Group):
        return a._make(readonly(v) if type(v) is np.ndarray else v for v in a)  # type: ignore[attr-defined]
    return a


_JIT: dict[str, _ReadOnlyInputs] = {}


def _jit(part: str) -> _ReadOnlyInputs:
    if part not in _JIT:
        from . import _sampling, _search

        _JIT[part] = _ReadOnlyInputs(_search if part == "planner" else _sampling, part)
    return _JIT[part]


def enabled() -> bool:
    """Whether ahead-of-time kernels may be used (``HEXCOT_AOT`` unset or not ``0``)."""
    return os.environ.get("HEXCOT_AOT", "1").strip().lower() not in ("0", "false", "no", "off")


def cache_dir() -> Path:
    """Where the AOT module is kept: the ``aot/`` folder of hexcot's cache folder (``$HEXCOT_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/hexcot``, else ``~/.cache/hexcot``; :func:`hexcot.costmodel.catalog.default_cache_dir`)."""
    from hexcot.costmodel.catalog import default_cache_dir

    return default_cache_dir() / "aot"


def module_name() -> str:
    """The AOT module's name for this source, these specs, numpy and interpreter (a new build for any change)."""
    h = hashlib.sha256()
    for path in (_HERE / "_search.py", _HERE / "_sampling.py", _HERE.parent / "costmodel" / "_interp.py"):
        h.update(path.read_bytes())
    h.update(repr(sorted((m, sorted(k.items())) for m, k in SPECS.items())).encode())
    h.update(repr(sorted((word, g.__name__, g._fields, g.KINDS) for word, g in GROUPS.items())).encode())
    h.update(f"{np.__version__} {sys.version} {sys.platform} {os.uname().machine}".encode())
    return "_hexcot_aot_" + h.hexdigest()[:16]


def module_path() -> Path:
    """The file of the AOT module :func:`module_name` in :func:`cache_dir`."""
    return cache_dir() / (module_name() + importlib.machinery.EXTENSION_SUFFIXES[0])


def activate(*, build: bool = True, stream=None) -> bool:
    """Use the ahead-of-time kernels from now on, building them first if absent and ``build``; True if in use.

    Off with ``HEXCOT_AOT=0``. A first build says so on ``stream`` (default stderr); a failed one warns there
    once and returns False (the JIT stays)."""
    global _ACTIVE, _SAMPLING
    if _ACTIVE is not None:
        return True
    if not enabled():
        return False
    stream = sys.stderr if stream is None else stream
    path = module_path()
    if not path.exists():
        if not build:
            return False
        print(
            f"hexcot: first run: compiling the search kernels ahead of time (once, some 10-30 s) into {path.parent}",
            file=stream,
        )
        try:
            build_module(path)
        except Exception as exc:  # no compiler, a read-only cache: the JIT still works
            print(f"hexcot: could not compile the kernels ahead of time ({exc}); using numba's JIT", file=stream)
            return False
    try:
        module = _load(path)
    except Exception as exc:  # a broken file: say so, use the JIT; a rebuild happens after it is removed
        print(f"hexcot: could not load {path} ({exc}); using numba's JIT (delete the file to rebuild)", file=stream)
        return False
    try:
        os.utime(path)  # "used now": builds for other sources or numpy versions unused for a month are pruned
    except OSError:  # a read-only cache
        pass
    from hexcot.costmodel import _interp

    _ACTIVE = _namespace(module, "planner", _jit_search)
    _SAMPLING = _namespace(module, "sampling", _jit_sampling)
    _interp.use_compiled(_namespace(module, "costmodel", lambda: _interp.kernels(True)))
    return True


def deactivate() -> None:
    """Back to the JIT kernels (tests)."""
    global _ACTIVE, _SAMPLING
    from hexcot.costmodel import _interp

    _ACTIVE = _SAMPLING = None
    _interp.use_compiled(None)


def _jit_search() -> Any:
    return _jit("planner")


def _jit_sampling() -> Any:
    return _jit("sampling")


def _load(path: Path) -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(path.name.split(".")[0], path)
    if spec is None or spec.loader is None:
        raise ImportError(f"not an extension module: {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _test(kind: str) -> Callable[[Any], bool]:
    """A test that one argument is exactly of ``kind`` (what the AOT function was compiled for)."""
    if kind in GROUPS:
        group = GROUPS[kind]
        fields = [_test(k) for k in group.KINDS]

        def grouped(a) -> bool:
            return type(a) is group and all(t(v) for t, v in zip(fields, a, strict=True))

        return grouped
    if ":" in kind:
        code, nd = kind.rstrip("!").split(":")
        dtype, ndim = np.dtype(_DTYPES[code]), int(nd)

        def array(a) -> bool:
            return (
                type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous
                and a.flags.aligned
            )  # fmt: skip

        return array
    if kind == "f8":
        return lambda v: type(v) is float or type(v) is np.float64
    if kind == "i8":
        return lambda v: type(v) is int or type(v) is np.int64
    if kind == "b1":
        return lambda v: type(v) is bool or type(v) is np.bool_
    raise ValueError(f"unknown argument kind {kind!r}")


def _checker(kinds: list[str]) -> Callable[[tuple], bool]:
    """A test that a call's arguments are exactly of ``kinds`` (what the AOT function was compiled for)."""
    tests = [_test(kind) for kind in kinds]

    def check(args: tuple) -> bool:
        return len(args) == len(tests) and all(t(a) for t, a in zip(tests, args, strict=True))

    return check


class _Kernels(types.SimpleNamespace):
    """The AOT functions, each behind its argument check; other names (and mismatched calls) go to the JIT."""

    def __init__(self, jit: Callable[[], Any], **functions):
        super().__init__(**functions)
        self._jit = jit

    def __getattr__(self, name: str):  # only for names the module does not hold: constants, other kernels
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._jit(), name)


def _namespace(module: types.ModuleType, part: str, jit: Callable[[], Any]) -> _Kernels:
    functions = {}
    for name, kinds in SPECS[part].items():
        fast = getattr(module, f"{part}__{name}")
        check = _checker(kinds.split())

        def call(*args, _fast=fast, _check=check, _name=name):
            if _check(args):
                return _fast(*args)
            FALLBACKS[_name] = FALLBACKS.get(_name, 0) + 1
            return getattr(jit(), _name)(*args)

        call.__name__ = name
        functions[name] = call
    return _Kernels(jit, **functions)


def _numba_type(kind: str):
    from numba import types as nt

    if kind in GROUPS:  # the named tuple type numba's typeof gives the group (inputs read-only)
        group = GROUPS[kind]
        return nt.BaseTuple.from_types([_numba_type(k) for k in group.KINDS], group)
    scalar = {"f8": nt.float64, "i8": nt.int64, "i4": nt.int32, "i1": nt.int8, "b1": nt.boolean}
    if ":" in kind:  # the types the JIT compiles for (inputs read-only), so that the build reuses its cache
        code, nd = kind.rstrip("!").split(":")
        return nt.Array(scalar[code], int(nd), "C", readonly=not kind.endswith("!"))
    return scalar[kind]


def build_module(path: Path | None = None) -> Path:
    """Compile the kernels of :data:`SPECS` ahead of time into ``path`` (default :func:`module_path`): written
    under a temporary name in the same folder and renamed, under a lock, so concurrent first runs build once.

    Each kernel is compiled from its JIT dispatcher's own Python function; the JIT types it first to learn the
    return type (numba's on-disk cache makes that quick after a first JIT run)."""
    import shutil
    import tempfile

    from hexcot.costmodel.util import file_lock

    path = module_path() if path is None else Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with file_lock(path.parent / ".lock"):
        if path.exists():  # another process built it while this one waited
            return path
        import warnings

        with warnings.catch_warnings():  # pycc is "pending deprecation" in numba since 0.57; still shipped in 0.68
            warnings.simplefilter("ignore")
            from numba.pycc import CC

        from hexcot.costmodel import _interp

        from . import _sampling, _search

        sources = {"planner": _search, "sampling": _sampling, "costmodel": _interp.kernels(True)}
        name = path.name.split(".")[0]
        cc = CC(name)
        cc.target_cpu = "host"  # built where it runs, like the JIT
        for part, kernels in SPECS.items():
            for kernel, kinds in kernels.items():
                dispatcher = getattr(sources[part], kernel)
                args = tuple(_numba_type(k) for k in kinds.split())
                dispatcher.compile(args)
                signature = dispatcher.overloads[args].signature
                cc.export(f"{part}__{kernel}", signature.return_type(*args))(dispatcher.py_func)
        work = Path(tempfile.mkdtemp(prefix=".build-", dir=path.parent))
        try:
            cc.output_dir = str(work)
            cc.compile()
            built = work / path.name
            os.replace(built, path)
        finally:
            shutil.rmtree(work, ignore_errors=True)
        prune(path.parent, keep=path)
    return path


PRUNE_AFTER_S = 30 * 86400.0
"""A build of the kernels not loaded for this long (another source, numpy or Python) is removed by the next build."""


def prune(folder: Path, keep: Path, now: float | None = None) -> list[Path]:
    """Remove the AOT modules in ``folder`` other than ``keep`` that were last used (loaded: :func:`activate`
    touches the file) more than :data:`PRUNE_AFTER_S` ago; the removed paths. Several virtual environments may
    share the cache folder, each with its own build; one in use is touched at every run and stays."""
    import time

    now = time.time() if now is None else now
    gone = []
    for other in folder.glob("_hexcot_aot_*"):
        try:
            if other != keep and now - other.stat().st_mtime > PRUNE_AFTER_S:
                other.unlink()
                gone.append(other)
        except OSError:  # removed meanwhile, or not ours to remove
            continue
    return gone
