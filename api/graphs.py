"""The service's cache of prepared graphs: which settings make a graph, and building one on a miss.

A prepared graph (:class:`hexcot.planner.GridGraph`) costs a terrain-sized sampling and neighbour table; the
service keeps the most recently used ones per worker (``LruCache``, its size ``graph_cache_size``) and shares them
between the route and range endpoints. The key names everything the graph depends on, so a changed terrain
(a new version) or other settings never reuse a stale graph.
"""

from __future__ import annotations

from hexcot.costmodel.errors import CostModelError
from hexcot.planner import GridGraph, PlannerError, Query, Terrain
from hexcot.planner.graph import prepare_query

from .errors import ApiError, from_planner
from .store import LruCache, TerrainRecord


def get_graph(
    graphs: LruCache,
    record: TerrainRecord,
    terrain: Terrain,
    query: Query,
    *,
    edge_table_bytes: int = 0,
) -> GridGraph:
    """The prepared graph of a stored terrain for a :class:`hexcot.planner.Query`, from the LRU cache (built with
    ``planner.prepare`` on a miss).

    Key: (terrain id, terrain version, query): the query names the robot and its table, the surface, the
    objective, the connectivity and regeneration, and equal queries prepare equal graphs. A new graph keeps its
    edge tables (both directions) when each fits in ``edge_table_bytes`` (``GridGraph.tabulate``;
    Settings.edge_table_bytes).
    """
    key = (record.id, record.version, query)

    def build():
        graph = prepare_query(terrain, query)
        graph.tabulate(max_bytes=edge_table_bytes)
        return graph

    try:
        graph, _ = graphs.get_or_build(key, build)
    except PlannerError as exc:
        raise from_planner(exc, field="surface") from None
    except CostModelError as exc:  # a surface layer outside the table's range (ParameterError)
        raise ApiError(422, "invalid_input", f"'surface': {exc}", field="surface") from None
    return graph
