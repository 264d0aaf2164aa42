"""The progress bar the CLI draws on stderr for long library calls (the library itself reports through callbacks)."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


class ProgressBar:
    """A one-line progress bar with an ETA on a terminal (stderr); silent otherwise or when quiet.

    Called as ``bar(done, total)``: the ``progress`` callback of :func:`hexcot.costmodel.build_table`.
    """

    def __init__(self, quiet: bool, label: str = "grid points", stream: TextIO | None = None):
        self.stream = stream or sys.stderr
        self.enabled = not quiet and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = label
        self.t0 = time.perf_counter()
        self.done = 0
        self.total = 0

    def __call__(self, done: int, total: int) -> None:
        """Report ``done`` of ``total`` steps."""
        self.done, self.total = done, total
        if not self.enabled:
            return
        label = self.label
        elapsed = time.perf_counter() - self.t0
        frac = self.done / self.total if self.total else 1.0
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        self.stream.write(
            f"\r[{bar:<30}] {frac:6.1%} {self.done}/{self.total} {label}, {elapsed:5.1f} s, ETA {eta:5.1f} s "
        )
        self.stream.flush()

    def close(self) -> None:
        """End the progress line."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def compiled_cache_missing() -> bool:
    """Whether the search kernel has no compiled cache yet, so this run compiles it (numba's cache index of
    ``planner._search.grid_search`` is absent; numba's own attributes, read defensively: False if they moved)."""
    import os

    try:
        from hexcot.planner import _search

        dispatcher: Any = _search.grid_search  # numba's private cache attributes, typed or not
        index = dispatcher._cache._cache_file._index_path
    except Exception:  # another numba version, or caching off: say nothing rather than something wrong
        return False
    return not os.path.exists(index)


def note_first_compile(stream: TextIO | None = None) -> None:
    """On a terminal, say on stderr that a first run compiles the kernels (tens of seconds, once; cached after)."""
    stream = stream or sys.stderr
    if hasattr(stream, "isatty") and stream.isatty() and compiled_cache_missing():
        print("hexcot: first run: compiling the search kernels (once, some 10-30 s; cached after)", file=stream)


def load_kernels(stream: TextIO | None = None, *, ahead_of_time: bool = True) -> bool:
    """Before a one-shot search: the planner's ahead-of-time kernels (built on a first run, which says so on
    stderr; off with ``HEXCOT_AOT=0`` or ``ahead_of_time=False``), else numba's JIT, whose first compilation is
    noted on a terminal. True if the ahead-of-time kernels are in use."""
    from hexcot.planner import _compiled

    if ahead_of_time and _compiled.activate(stream=stream):
        return True
    note_first_compile(stream)
    return False
