"""``GET /cot`` and ``GET /cot/curve``: the COT table at one point, or against slope for one surface."""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Query

from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import finite_or_none

from ..deps import TableDep
from ..errors import ApiError, responses
from ..schemas import CotCurveOut, CotOut

router = APIRouter(prefix="/cot", tags=["cot"])

Mu = Annotated[float, Query(gt=0, allow_inf_nan=False, description="Coulomb friction coefficient [-]")]
Ks = Annotated[float, Query(gt=0, allow_inf_nan=False, description="surface tangential stiffness k_s [N/m]")]
Slope = Annotated[
    float, Query(gt=-math.pi / 2, lt=math.pi / 2, allow_inf_nan=False, description="inclination [rad], positive uphill")
]


def check_surface(table: CotTable, mu: float, k_s: float, fields: tuple[str, str] = ("mu", "ks")) -> None:
    """422 ``invalid_input`` unless (mu, k_s) lies within the table's axes."""
    for name, value, axis, unit in ((fields[0], mu, table.mus, ""), (fields[1], k_s, table.kss, " N/m")):
        lo, hi = float(axis[0]), float(axis[-1])
        if not lo <= value <= hi:
            raise ApiError(
                422,
                "invalid_input",
                f"'{name}' must be within the COT table's range [{lo:g}, {hi:g}]{unit}: {value!r}",
                field=name,
            )


@router.get("", response_model=CotOut, responses=responses(422, 500))
def cot_point(table: TableDep, slope: Slope, mu: Mu, ks: Ks) -> dict:
    """Steady-state COT (without and with regeneration), COC and speed at one slope and surface; null where
    impassable (the table's inf)."""
    check_surface(table, mu, ks)
    cot = table.cot(slope, mu, ks)
    return {
        "slope_rad": slope,
        "mu": mu,
        "k_s_n_per_m": ks,
        "feasible": bool(math.isfinite(cot)),
        "cot": finite_or_none(cot),
        "cot_regen": finite_or_none(table.cot(slope, mu, ks, regen=True)),
        "coc": finite_or_none(table.coc(slope, mu, ks)),
        "speed_mps": float(table.speed(slope, mu, ks)),
        "critical_slope_rad": float(table.critical_slope(mu, ks)),
    }


@router.get("/curve", response_model=CotCurveOut, responses=responses(422, 500))
def cot_curve(table: TableDep, mu: Mu, ks: Ks) -> dict:
    """COT, COC and speed against the table's slopes for one surface, with its critical and optimal climbing
    slopes (``CotTable.curve``)."""
    check_surface(table, mu, ks)
    return table.curve(mu, ks)
