"""Number and phrase formatting shared by the claims table and the report (one place, so both spell alike)."""

from __future__ import annotations

import math
from collections.abc import Iterable


def num(v: float | None, spec: str = ".3g") -> str:
    """Format a number for the report; inf and NaN spelt out ("inf", "-inf", "n/a"), None is "n/a"."""
    if v is None:
        return "n/a"
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if math.isnan(v):
        return "n/a"
    return format(v, spec)


def pct(v: float | None, spec: str = ".1f") -> str:
    """A fraction [-] as a percentage, ``0.0123`` -> ``"1.2 %"``; non-finite values as :func:`num` spells them."""
    if v is None or not math.isfinite(float(v)):
        return num(v)
    return format(100.0 * float(v), spec) + " %"


def ends(beyond: dict) -> str:
    """How a run from rest ends, in words: 'stalls after 2 cycles'."""
    verb = {"stalled": "stalls", "runaway": "runs away"}.get(beyond["status"], f"ends '{beyond['status']}'")
    n = beyond["cycles"]
    return f"{verb} after {n} cycle{'s' if n != 1 else ''}"


def slopes(values: Iterable[float]) -> str:
    """A list of slopes [rad] as the report writes them: ``"0, 0.1, 0.2"``."""
    return ", ".join(f"{x:g}" for x in values)
