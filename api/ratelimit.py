"""Fair use: per-client token buckets on the expensive endpoints (route, range, uploads, robot builds).

A limit is ``RATE/PERIOD`` with a burst, e.g. ``10/s`` (burst 20) or ``6/min``: a client (its token, else its
address: :attr:`hexcot.api.auth.Principal.limit_key`) may send ``burst`` requests at once and then ``RATE`` per
``PERIOD`` on average; past that it gets 429 with ``Retry-After`` (whole seconds until a request would pass).
The buckets live in each worker process: with N workers a client spread over them may get up to N times the
rate (docs/security.md says so); the limits bound what one client can take from a worker.
"""

from __future__ import annotations

import math
import re
import threading
import time
from dataclasses import dataclass

from .errors import SettingsError

PERIODS = {"s": 1.0, "min": 60.0, "h": 3600.0}
_SPEC = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*/\s*(s|min|h)\s*(?:burst\s+([0-9]+))?\s*$")
MAX_CLIENTS = 10_000
"""Buckets kept per limit; the idlest are dropped past it (a full bucket is the same as none)."""


@dataclass(frozen=True)
class Limit:
    """``rate`` requests per second on average, ``burst`` at once."""

    rate: float
    burst: int

    @classmethod
    def parse(cls, name: str, text: str) -> Limit:
        """``"10/s"``, ``"6/min burst 3"``, ``"100/h"``; the burst defaults to twice the per-period count (at
        least 1). SettingsError naming ``name`` otherwise."""
        m = _SPEC.match(str(text))
        if not m or float(m.group(1)) <= 0:
            raise SettingsError(f"'{name}' must be RATE/PERIOD [burst N] (PERIOD s, min or h; RATE > 0): {text!r}")
        count, period = float(m.group(1)), PERIODS[m.group(2)]
        burst = int(m.group(3)) if m.group(3) else max(1, int(math.ceil(2 * count)))
        if burst < 1:
            raise SettingsError(f"'{name}': the burst must be >= 1: {text!r}")
        return cls(count / period, burst)

    def describe(self) -> str:
        """The limit in words: ``RATE/s, burst N``."""
        return f"{self.rate:g}/s, burst {self.burst}"


class RateLimiter:
    """Token buckets per client key for one :class:`Limit` (thread-safe)."""

    def __init__(self, limit: Limit, clock=time.monotonic):
        self.limit = limit
        self.clock = clock
        self._buckets: dict[str, tuple[float, float]] = {}  # key -> (tokens, last time)
        self._lock = threading.Lock()

    def take(self, key: str) -> float:
        """Take one request for ``key``: 0.0 when it may go, else the seconds until it would be allowed."""
        now = self.clock()
        rate, burst = self.limit.rate, self.limit.burst
        with self._lock:
            tokens, last = self._buckets.get(key, (float(burst), now))
            tokens = min(float(burst), tokens + (now - last) * rate)
            if tokens >= 1.0:
                self._buckets[key] = (tokens - 1.0, now)
                wait = 0.0
            else:
                self._buckets[key] = (tokens, now)
                wait = (1.0 - tokens) / rate
            if len(self._buckets) > MAX_CLIENTS:
                for k, _ in sorted(self._buckets.items(), key=lambda kv: kv[1][1])[: len(self._buckets) // 10]:
                    del self._buckets[k]
        return wait
