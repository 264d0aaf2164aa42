"""hexcot.planner: terrains, the directed (uphill != downhill) grid graph, exact minimum-energy or minimum-time
search, battery range and missions. Public API: Terrain, Cell, load_terrain, save_terrain, plan_route,
reachable, plan_mission, Battery, Query (the settings of a query), prepare (a reusable GridGraph), and the error
tree."""

from importlib import import_module
from typing import TYPE_CHECKING, Any

# The errors are light and every front end catches them: loaded at once. The rest loads on first use (PEP 562), so
# that importing one submodule (the CLI reads planner.io's constants to build its flags) imports no numba:
# `hexcot cot` loads no planner kernel.
from .errors import (
    BudgetError,
    CalibrationError,
    ImpassableError,
    NoRouteError,
    OutOfTerrainError,
    PlannerError,
    SearchLimitError,
    TerrainError,
)

_LAZY = {
    "Battery": "battery",
    "GridGraph": "graph",
    "prepare": "graph",
    "FORMATS": "io",
    "Format": "io",
    "load_terrain": "io",
    "save_terrain": "io",
    "Mission": "mission",
    "MissionError": "mission",
    "plan_mission": "mission",
    "Query": "query",
    "Range": "reach",
    "reachable": "reach",
    "Route": "route",
    "plan_route": "route",
    "SAMPLES": "samples",
    "sample_path": "samples",
    "samples_dir": "samples",
    "MAX_CELLS": "terrain",
    "Cell": "terrain",
    "LonLat": "terrain",
    "Terrain": "terrain",
}

__all__ = [
    "plan_route",
    "reachable",
    "plan_mission",
    "Mission",
    "MissionError",
    "prepare",
    "Query",
    "Battery",
    "Route",
    "Range",
    "GridGraph",
    "Terrain",
    "Cell",
    "LonLat",
    "MAX_CELLS",
    "load_terrain",
    "save_terrain",
    "FORMATS",
    "Format",
    "SAMPLES",
    "sample_path",
    "samples_dir",
    "PlannerError",
    "TerrainError",
    "OutOfTerrainError",
    "ImpassableError",
    "NoRouteError",
    "BudgetError",
    "SearchLimitError",
    "CalibrationError",
]


def __getattr__(name: str) -> Any:
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from .battery import Battery
    from .graph import GridGraph, prepare
    from .io import FORMATS, Format, load_terrain, save_terrain
    from .mission import Mission, MissionError, plan_mission
    from .query import Query
    from .reach import Range, reachable
    from .route import Route, plan_route
    from .samples import SAMPLES, sample_path, samples_dir
    from .terrain import MAX_CELLS, Cell, LonLat, Terrain
