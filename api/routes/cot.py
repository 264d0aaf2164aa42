"""``GET /cot`` and ``GET /cot/curve``: a robot's COT table at one point, or against slope for one surface."""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Query

from hexcot.costmodel.table import CotTable
from hexcot.costmodel.util import finite_or_none

from ..deps import RobotsDep
from ..errors import ApiError, responses
from ..schemas import CotCurveOut, CotOut

router = APIRouter(prefix="/cot", tags=["cot"])

Mu = Annotated[float, Query(gt=0, allow_inf_nan=False, description="Coulomb friction coefficient [-]")]
Ks = Annotated[float, Query(gt=0, allow_inf_nan=False, description="surface tangential stiffness k_s [N/m]")]
Slope = Annotated[
    float,
    Query(
        gt=-math.pi / 2,
        lt=math.pi / 2,
        allow_inf_nan=False,
        description="inclination [rad], positive uphill; with 'course', the plane's incline (>= 0)",
    ),
]
Course = Annotated[
    float | None,
    Query(
        allow_inf_nan=False,
        description="the course on a plane of incline 'slope' [rad], from the uphill fall line: 0 up, pi/2 across "
        "(uphill on the right), pi down; any finite value (angles wrap: 2 pi + c is c); default: the fall line of "
        "'slope'",
    ),
]
RobotId = Annotated[
    str | None,
    Query(description="robot id (GET /robots) whose table is ready; default the default table's robot (paper-30g)"),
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


@router.get("", response_model=CotOut, responses=responses(404, 409, 422, 500))
def cot_point(robots: RobotsDep, slope: Slope, mu: Mu, ks: Ks, course: Course = None, robot: RobotId = None) -> dict:
    """Steady-state COT (without and with regeneration), COC, speed and crab at one slope (or a plane's incline
    and a course on it) and surface, for a robot; null where impassable (the table's inf)."""
    rt = robots.table_for(robot)
    table = rt.table
    check_surface(table, mu, ks)
    if course is None:
        incline, course_rad = abs(slope), (0.0 if slope >= 0 else math.pi)
    elif slope < 0:
        message = f"'slope' is the plane's incline with 'course' and must be >= 0: {slope!r}"
        raise ApiError(422, "invalid_input", message, field="slope")
    else:
        incline, course_rad = slope, course
    args = (incline, course_rad, mu, ks)
    cot = table.cot(*args)
    return {
        "robot": rt.name,
        "slope_rad": math.atan(math.tan(incline) * math.cos(course_rad)) if course is not None else slope,
        "incline_rad": incline,
        "course_rad": course_rad,
        "mu": mu,
        "k_s_n_per_m": ks,
        "feasible": bool(math.isfinite(cot)),
        "reason": table.reason(*args),
        "cot": finite_or_none(cot),
        "cot_regen": finite_or_none(table.cot(*args, regen=True)),
        "coc": finite_or_none(table.coc(*args)),
        "speed_mps": float(table.speed(*args)),
        "crab_rad": finite_or_none(table.crab(*args)),
        "critical_slope_rad": float(table.critical_slope(mu, ks)),
        "critical_incline_rad": float(table.critical_incline(course_rad, mu, ks)),
    }


@router.get("/curve", response_model=CotCurveOut, responses=responses(404, 409, 422, 500))
def cot_curve(robots: RobotsDep, mu: Mu, ks: Ks, robot: RobotId = None) -> dict:
    """COT, COC and speed against the table's slopes for one surface and robot, with its critical and optimal
    climbing slopes (``CotTable.curve``)."""
    rt = robots.table_for(robot)
    check_surface(rt.table, mu, ks)
    return {"robot": rt.name, **rt.table.curve(mu, ks)}
