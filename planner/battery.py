"""The robot's battery: how much mechanical energy a route may spend (eq. 14 of the paper)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from hexcot.costmodel.util import check_number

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
        check_number("capacity_wh", self.capacity_wh, error=BudgetError, gt=0, unit="Wh")
        for name in ("usable_fraction", "efficiency"):
            check_number(name, getattr(self, name), error=BudgetError, gt=0, le=1)
        if not math.isfinite(self.budget_j):
            raise BudgetError(f"'capacity_wh' is too large (the energy in J overflows): {self.capacity_wh!r}")

    @property
    def budget_j(self) -> float:
        """Mechanical energy the legs may spend. [J]"""
        return self.capacity_wh * J_PER_WH * self.usable_fraction * self.efficiency

    def to_dict(self) -> dict:
        """The battery as JSON, with its energy budget."""
        d = asdict(self)
        d["budget_j"] = self.budget_j
        d["budget_wh"] = self.budget_j / J_PER_WH
        return d
