"""``GET /robots`` and ``GET /surfaces``: the named presets."""

from __future__ import annotations

from fastapi import APIRouter

from hexcot.costmodel.params import ROBOTS, SURFACES

from ..deps import TableDep
from ..errors import responses
from ..schemas import RobotsOut, SurfacesOut

router = APIRouter(tags=["catalog"])


@router.get("/robots", response_model=RobotsOut, responses=responses(500))
def list_robots(table: TableDep) -> dict:
    """The robot presets with their parameters (SI units), and whether the loaded COT table is for each."""
    robot = table.robot
    data = [{"name": name, "table": params == robot, "params": params.to_dict()} for name, params in ROBOTS.items()]
    return {"data": data, "count": len(data)}


@router.get("/surfaces", response_model=SurfacesOut, responses=responses(500))
def list_surfaces() -> dict:
    """The surface presets: mu [-], k_s [N/m], a description and where the numbers come from."""
    data = [preset.to_dict() for preset in SURFACES.values()]
    return {"data": data, "count": len(data)}
