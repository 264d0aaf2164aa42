"""Dependencies of the routes: the app's settings, default COT table, robots, terrain store and graph cache (built
once by :func:`api.app.create_app` and kept on ``app.state``).

They are ``async``: FastAPI runs a plain ``def`` dependency in its thread pool, and these lookups (like the access
checks of :mod:`api.access`) cost far less than that hop, of which a /route request made ten (one client of
benchmarks/load.py: 78-86 route requests/s against 62-74 with them as ``def``)."""

from __future__ import annotations

import threading
from typing import Annotated

from fastapi import Depends, Request

from hexcot.costmodel.table import CotTable

from .robots import RobotRegistry
from .settings import Settings
from .store import LruCache, TerrainStore


async def get_settings(request: Request) -> Settings:
    """The app's :class:`Settings` (a FastAPI dependency)."""
    return request.app.state.settings


async def get_table(request: Request) -> CotTable:
    """The default robot's COT table (a FastAPI dependency)."""
    return request.app.state.table


async def get_robots(request: Request) -> RobotRegistry:
    """The app's robot registry (a FastAPI dependency)."""
    return request.app.state.robots


async def get_store(request: Request) -> TerrainStore:
    """The app's terrain store (a FastAPI dependency)."""
    return request.app.state.store


async def get_graphs(request: Request) -> LruCache:
    """The app's cache of prepared search graphs (a FastAPI dependency)."""
    return request.app.state.graphs


async def get_settle_rate(request: Request) -> float:
    """Cells per second a search settles (``settle_rate``, or measured when the app started) [1/s]."""
    return request.app.state.settle_rate


async def get_query_slots(request: Request) -> threading.BoundedSemaphore:
    """The ``max_concurrent_queries`` slots: a route or range search holds one while it runs."""
    return request.app.state.queries


SettingsDep = Annotated[Settings, Depends(get_settings)]
TableDep = Annotated[CotTable, Depends(get_table)]
RobotsDep = Annotated[RobotRegistry, Depends(get_robots)]
StoreDep = Annotated[TerrainStore, Depends(get_store)]
GraphsDep = Annotated[LruCache, Depends(get_graphs)]
QuerySlotsDep = Annotated[threading.BoundedSemaphore, Depends(get_query_slots)]
SettleRateDep = Annotated[float, Depends(get_settle_rate)]
