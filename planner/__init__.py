"""hexcot.planner: terrains, the directed (uphill != downhill) grid graph, exact minimum-energy or minimum-time
search, battery range and missions. Public API: Terrain, Cell, load_terrain, save_terrain, plan_route,
reachable, plan_mission, Battery, prepare (a reusable GridGraph), and the error tree."""

from .battery import Battery
from .errors import (
    BudgetError,
    ImpassableError,
    NoRouteError,
    OutOfTerrainError,
    PlannerError,
    SearchLimitError,
    TerrainError,
)
from .graph import GridGraph, prepare
from .io import FORMATS, Format, load_terrain, save_terrain
from .mission import Mission, MissionError, plan_mission
from .reach import Range, reachable
from .route import Route, plan_route
from .samples import SAMPLES, sample_path, samples_dir
from .terrain import MAX_CELLS, Cell, LonLat, Terrain

__all__ = [
    "plan_route",
    "reachable",
    "plan_mission",
    "Mission",
    "MissionError",
    "prepare",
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
]
