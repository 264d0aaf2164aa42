"""The progress bar the CLI draws on stderr for long library calls (the library itself reports through callbacks)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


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
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
