"""hexcot.planner: terrain grids, and (later) the anisotropic grid graph, search and battery range on them."""

from .errors import (
    BudgetError,
    ImpassableError,
    NoRouteError,
    OutOfTerrainError,
    PlannerError,
    TerrainError,
)
from .terrain import MAX_CELLS, Cell, Terrain, load_terrain, save_terrain

__all__ = [
    "Terrain",
    "Cell",
    "MAX_CELLS",
    "load_terrain",
    "save_terrain",
    "PlannerError",
    "TerrainError",
    "OutOfTerrainError",
    "ImpassableError",
    "NoRouteError",
    "BudgetError",
]
