"""The robot's battery: how much mechanical energy a route may spend (eq. 14 of the paper)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .errors import BudgetError

J_PER_WH = 3600.0


@dataclass(frozen=True)
class Battery:
    """A battery of ``capacity_wh`` [Wh], of which ``usable_fraction`` may be drawn, feeding the legs through a
    drivetrain of ``efficiency`` (motor and transmission, eq. 14; default 1.0 as in the paper, so budgets and
    route energies are mechanical energy at the legs).

    ``budget_j`` = capacity_wh * 3600 * usable_fraction * efficiency is the mechanical energy available [J].
    """

    capacity_wh: float
    usable_fraction: float = 1.0
    efficiency: float = 1.0

    def __post_init__(self):
        for name, lo_open, hi in (("capacity_wh", True, math.inf), ("usable_fraction", True, 1.0),
                                  ("efficiency", True, 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise BudgetError(f"'{name}' must be a finite number: {v!r}")
            if not (0 < v <= hi):
                rule = "> 0" if hi == math.inf else f"in (0, {hi:g}]"
                raise BudgetError(f"'{name}' must be {rule}: {v!r}")
        if not math.isfinite(self.budget_j):
            raise BudgetError(f"'capacity_wh' is too large (the energy in J overflows): {self.capacity_wh!r}")

    @property
    def budget_j(self) -> float:
        """Mechanical energy the legs may spend. [J]"""
        return self.capacity_wh * J_PER_WH * self.usable_fraction * self.efficiency

    def to_dict(self) -> dict:
        d = asdict(self)
        d["budget_j"] = self.budget_j
        d["budget_wh"] = self.budget_j / J_PER_WH
        return d
