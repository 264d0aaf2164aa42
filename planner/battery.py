"""The robot's battery: how much mechanical energy a route may spend (eq. 14 of the paper)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar

from hexcot.costmodel.util import check_number

from .errors import BudgetError
from .records import Record, quantity

if TYPE_CHECKING:
    from .query import Query

J_PER_WH = 3600.0


@dataclass(frozen=True)
class Battery(Record):
    """A battery of ``capacity_wh`` [Wh], of which ``usable_fraction`` may be drawn, feeding the legs through a
    drivetrain of ``efficiency`` (motor and transmission, eq. 14; default 1.0 as in the paper, so budgets and
    route energies are mechanical energy at the legs).

    ``budget_j`` = capacity_wh * 3600 * usable_fraction * efficiency is the mechanical energy available [J].
    """

    capacity_wh: float = quantity("battery capacity [Wh]")
    usable_fraction: float = quantity("fraction of the capacity that may be drawn", default=1.0)
    efficiency: float = quantity("drivetrain efficiency (1: the paper's mechanical energy)", default=1.0)

    DERIVED: ClassVar[tuple[str, ...]] = ("budget_j", "budget_wh")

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

    @property
    def budget_wh(self) -> float:
        """The same budget [Wh]."""
        return self.budget_j / J_PER_WH


def adopt_efficiency(query: Query, battery: Battery | None) -> tuple[Query, Battery | None]:
    """The query and battery a front end plans with: a battery's scalar ``efficiency`` moves into the query's
    electrical model when that model has no drivetrain of its own (e.g. one made of ``--idle-power-w`` alone), so
    that ``--efficiency 0.5 --idle-power-w 0.1`` means a drivetrain of 0.5 and 0.1 W of electronics; otherwise
    both are returned as they are (a model with its own drivetrain and a battery efficiency other than 1 is
    refused by the search, which names both)."""
    model = query.electrical
    if battery is None or model is None or battery.efficiency == 1.0:
        return query, battery
    if model.efficiency is not None or model.motor is not None:
        return query, battery
    prov = (*model.provenance, ("efficiency", "the battery's efficiency"))
    model = replace(model, efficiency=battery.efficiency, provenance=prov)
    return replace(query, electrical=model), replace(battery, efficiency=1.0)
