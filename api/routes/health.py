"""``GET /health``: the service is up, which COT table it runs on, the graph cache's counters and the limits."""

from __future__ import annotations

from fastapi import APIRouter

from ..deps import GraphsDep, RobotsDep, SettingsDep, SettleRateDep, StoreDep, TableDep
from ..errors import responses
from ..schemas import Health

router = APIRouter(tags=["health"])


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hexcot")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "0+unknown"


VERSION = _version()


@router.get("/health", response_model=Health, responses=responses(500))
def health(
    table: TableDep,
    graphs: GraphsDep,
    robots: RobotsDep,
    store: StoreDep,
    settings: SettingsDep,
    settle_rate: SettleRateDep,
) -> dict:
    """Status, the default COT table (robot, model version, grid; no file path), the prepared-graph cache's and
    the robot-table cache's counters, the number of terrains, and the limits."""
    info = table.info()
    info.pop("path", None)
    return {
        "status": "ok",
        "version": VERSION,
        "table": info,
        "graph_cache": graphs.stats(),
        "table_cache": robots.stats(),
        "terrains": store.counts(),
        "limits": {**settings.limits(), "settle_rate_cells_per_s": round(settle_rate)},
    }
