"""Small helpers shared by every hexcot package (atomic writes, JSON cleaning, number checks, shipped data).

They live in the lowest layer so that planner and api can use them without reaching "up" (imports flow
api -> planner -> costmodel). Public for hexcot's own packages; not physics, so not re-exported by
:mod:`hexcot.costmodel`.

* Atomic writes: a temporary name in the target's folder, then a rename. A crash or an exception never leaves a
  half-written file under the target name, and no temporary file is left behind. The temporary file is created
  with O_EXCL and mode 0o666 filtered by the umask, so the result gets the same permissions as any file the process
  creates (tempfile.mkstemp would give 0o600).
* :func:`jsonable`: numpy to Python, tuples to lists, non-finite floats to None (JSON has no NaN or infinity).
* :func:`check_number`: one rule checker whose messages name the field, the rule and the value.
* :func:`data_file`: the shipped data (COT table, sample terrains), found through ``importlib.resources``.
* :func:`readonly`: an array as the compiled kernels take their inputs.
* :func:`file_lock` and :func:`lock_fd`: the one exclusive ``flock`` of hexcot (the store's commit lock, the
  robots' build lock, an upload's staging lock, the compiled kernels' build lock); no-ops where there is no
  ``fcntl`` (:data:`HAVE_FLOCK` False).
"""

from __future__ import annotations

import contextlib
import math
import numbers
import os
import secrets
import time
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import HexcotError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no locks
    fcntl = None  # type: ignore[assignment]

HAVE_FLOCK = fcntl is not None
"""Whether :func:`file_lock` and :func:`lock_fd` lock (POSIX ``flock``); without it they do nothing."""

# ---------------------------------------------------------------------------------------------------- files


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], object]) -> Path:
    """Call ``write(tmp_path)`` on a fresh temporary name beside ``path``, then rename it over ``path``."""
    path = Path(path)
    directory = path.parent
    while True:
        tmp = directory / f".{path.name}.{secrets.token_hex(6)}.tmp{path.suffix}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        break
    try:
        write(str(tmp))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (fsynced before the rename)."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write(path, write)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savefig(fig: Any, path: str | os.PathLike[str], **savefig_kw: Any) -> Path:
    """Save a matplotlib figure atomically (PNG unless ``format`` says otherwise)."""
    savefig_kw.setdefault("format", "png")
    return atomic_write(path, lambda tmp: fig.savefig(tmp, **savefig_kw))


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` as a read-only view (no copy).

    numba compiles a kernel once per argument type, and a read-only array is another type than a writable one:
    kernels whose inputs arrive now one way, now the other were compiled up to four times (~3 s each, a cold
    start's or CI's time). Every input array a kernel gets goes through this, so each kernel has one signature.
    """
    view = a.view()  # always a view: reading the flag of a broadcast array warns (numpy's warn-on-write)
    view.flags.writeable = False
    return view


def data_file(*parts: str) -> Path:
    """A file shipped in the ``hexcot.data`` package, e.g. ``data_file("terrains", "cone_hill.npz")``.

    Found through :mod:`importlib.resources`, so it works from a checkout and from an installed wheel alike; pip
    installs wheels unzipped, so the resource is a real file that rasterio and numpy can open by path.
    """
    resource = resources.files("hexcot.data").joinpath(*parts)
    return Path(str(resource))


def lock_fd(fd: int, *, blocking: bool = True) -> bool:
    """Take an exclusive ``flock`` on the open file ``fd``: wait for it (``blocking``), or try once; whether it is
    now held (always True without ``fcntl``). Closing ``fd`` releases it."""
    if fcntl is None:  # pragma: no cover
        return True
    if blocking:
        fcntl.flock(fd, fcntl.LOCK_EX)
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def file_lock(
    path: str | os.PathLike[str], *, poll_s: float | None = None, waiting: Callable[[], None] | None = None
) -> Iterator[None]:
    """Hold an exclusive ``flock`` on the file ``path`` (created empty if missing, never truncated) for the
    ``with`` block: one holder at a time across the threads' open files and the processes of a folder.

    ``poll_s``: instead of blocking, try every ``poll_s`` seconds and call ``waiting()`` between tries (it may
    raise to give up, e.g. when the service is closing). Without ``fcntl`` the block runs unlocked."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if poll_s is None:
            lock_fd(fd)
        else:
            while not lock_fd(fd, blocking=False):
                if waiting is not None:
                    waiting()
                time.sleep(poll_s)
        yield
    finally:
        os.close(fd)  # releases the lock


# ---------------------------------------------------------------------------------------------------- JSON


def finite_or_none(value: Any) -> float | None:
    """``float(value)``, or None when it is NaN or infinite (JSON has neither)."""
    v = float(value)
    return v if math.isfinite(v) else None


def jsonable(value: Any) -> Any:
    """A JSON-able copy of ``value``: dict keys to str, tuples and numpy arrays to lists, numpy scalars to Python,
    non-finite floats to None. Strings, None and anything else JSON knows pass through."""
    t = type(value)
    if t is float:  # the common cases first, without the ABC checks below (a route's profile has ~10^5 values)
        return value if math.isfinite(value) else None
    if t is int or t is str or value is None or t is bool:
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        if kind in "iub":  # ints and bools: tolist() gives Python ints and bools
            return value.tolist()
        if kind == "f":
            finite = np.isfinite(value)
            if finite.all():
                return value.astype(float).tolist()
            boxed = value.astype(float).astype(object)
            boxed[~finite] = None
            return boxed.tolist()
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return finite_or_none(value)
    return value


# ---------------------------------------------------------------------------------------------------- numbers


def is_real(value: Any) -> bool:
    """True for a real number (Python or numpy), False for bool and everything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_number(
    name: str,
    value: Any,
    *,
    error: type[HexcotError] = HexcotError,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    integer: bool = False,
    unit: str = "",
) -> Any:
    """``value`` as a float (an int with ``integer=True``) if it is a finite number within the bounds, else
    ``error`` with a message that names the field, the rule and the value: ``'mass' must be finite and > 0: -1``.

    Examples
    --------
    >>> check_number("mu", 0.5, gt=0)
    0.5
    >>> check_number("mu", -1, gt=0)
    Traceback (most recent call last):
    ...
    hexcot.costmodel.errors.HexcotError: 'mu' must be finite and > 0: -1
    """
    kind = "an integer" if integer else "a number"
    unit_txt = f" [{unit}]" if unit else ""
    if integer:
        if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
            raise error(f"'{name}' must be {kind}{unit_txt}: {value!r}")
    elif not is_real(value):
        raise error(f"'{name}' must be {kind}{unit_txt}: {value!r}")
    v: float | int = int(value) if integer else float(value)  # ints compared exactly (no overflow to float)
    rules = [f"{op} {bound:g}" for op, bound in ((">", gt), (">=", ge), ("<=", le), ("<", lt)) if bound is not None]
    ok = (
        (integer or math.isfinite(v))
        and (gt is None or v > gt)
        and (ge is None or v >= ge)
        and (le is None or v <= le)
        and (lt is None or v < lt)
    )
    if not ok:
        rule = " and ".join((["finite"] if not integer else []) + rules) or "finite"
        prefix = f"{kind} " if integer else ""
        raise error(f"'{name}' must be {prefix}{rule}{unit_txt}: {value!r}")
    return v
