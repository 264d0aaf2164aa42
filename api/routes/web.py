"""The web page: ``GET /`` (the page, its files under ``/static``) and the hillshade it draws the terrain with,
``GET /terrains/{terrain_id}/hillshade.png`` and its companion ``GET /terrains/{terrain_id}/hillshade.json``
(where the image lies in map coordinates, and its colour ramp). See docs/web.md."""

from __future__ import annotations

import html
import threading
from importlib import resources
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, Response
from pydantic import BaseModel, Field

from ..access import principal
from ..deps import StoreDep
from ..errors import ApiError, from_store, responses
from ..images import render_hillshade
from ..store import LruCache, StoreError, TerrainStore

router = APIRouter(tags=["web"])

STATIC_DIR = Path(str(resources.files("hexcot.api").joinpath("static")))
"""The page's files (HTML, CSS, JavaScript), served under ``/static``; nothing is fetched from elsewhere."""

HILLSHADE_CACHE_SIZE = 16
"""Rendered hillshades kept per worker (LRU), keyed by terrain id and version."""

_STYLE = "1"  # bump when the rendering changes, so that clients' cached images (ETag) are refetched


class HillshadeOut(BaseModel):
    """A hillshade image's metadata (``GET /terrains/{id}/hillshade``)."""

    terrain: str
    bounds_m: list[float] = Field(
        description="[xmin, ymin, xmax, ymax] of the terrain's outer cell edges [m] (as in GET /terrains/{terrain_id})"
    )
    image_bounds_m: list[float] = Field(
        description="[xmin, ymin, xmax, ymax] [m] that the image covers: the "
        "terrain's bounds, or a little more when it is drawn at a stride that "
        "does not divide its size (the last pixels stand for whole blocks)"
    )
    image_size: list[int] = Field(
        description="[width, height] of the image [px]; pixel (0, 0) is the north-west corner"
    )
    stride: int = Field(description="cells per pixel along each axis (1 up to MAX_IMAGE_PX cells)")
    height_range_m: list[float] = Field(
        description="[min, max] height of the passable cells [m], the ends of the colour ramp"
    )
    ramp: list[str] = Field(description="the height colour ramp, low to high, as '#rrggbb'")
    impassable_colour: str = Field(description="the colour of impassable cells, '#rrggbb'")
    png_url: str


_CACHE_LOCK = threading.Lock()


def _cache(request: Request) -> LruCache:
    """The app's hillshade cache, made on first use (kept on ``app.state`` beside the graph cache)."""
    state = request.app.state
    with _CACHE_LOCK:
        cache = getattr(state, "hillshades", None)
        if cache is None:
            cache = state.hillshades = LruCache(HILLSHADE_CACHE_SIZE)
    return cache


def _hillshade(request: Request, store: TerrainStore, terrain_id: str) -> tuple[bytes, dict, str]:
    """(PNG bytes, placement, ETag) of a terrain's hillshade, rendered once per terrain version."""
    try:
        terrain, record = store.terrain(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None
    key = (record.id, record.version, str(store.bundled_dir), _STYLE)
    (png, meta), _ = _cache(request).get_or_build(key, lambda: render_hillshade(terrain))
    etag = f'"{record.version[:16]}-{len(png)}-{_STYLE}"'
    return png, {"terrain": record.id, **meta, "png_url": f"/terrains/{record.id}/hillshade.png"}, etag


def _no_such_terrain(terrain_id: str) -> HTMLResponse:
    """The page's 404 for ``?terrain=`` naming no terrain: a short HTML message (no script, no style)."""
    shown = html.escape(terrain_id if len(terrain_id) <= 80 else terrain_id[:77] + "...")
    text = f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>hexcot: no terrain {shown}</title>
</head>
<body>
<h1>No terrain &lsquo;{shown}&rsquo;</h1>
<p id="message" data-code="not_found">There is no terrain with the id &lsquo;{shown}&rsquo; (given as
<code>?terrain=</code>): it may have been deleted, or the link is mistyped.</p>
<p><a href="/">Open the page</a> (on its default terrain), or see the list at <a href="/terrains">/terrains</a>.</p>
</body>
</html>
"""
    return HTMLResponse(text, status_code=404, headers={"Cache-Control": "no-cache"})


@router.get("/", include_in_schema=False)
def page(request: Request, store: StoreDep, terrain: str | None = None) -> Response:
    """The web page (static HTML; its script and style sheet are under /static).

    ``?terrain=ID`` opens it on that terrain; one that names no terrain is answered with a 404 page saying so
    (the page would otherwise open silently on the first terrain). The id is checked only when the request may
    read terrains (no token file, or a read token sent): a browser's navigation carries no token, and the page
    must not tell an anonymous client which ids exist, so with a token file the page is served unchecked.
    """
    if terrain:  # an empty one is left out, as the page's script takes it
        try:
            may_read = request.app.state.access.refusal(principal(request), "read") is None
        except ApiError:  # a malformed Authorization header: not a reader
            may_read = False
        if may_read and not _exists(store, terrain):
            return _no_such_terrain(terrain)
    return FileResponse(
        STATIC_DIR / "index.html", media_type="text/html; charset=utf-8", headers={"Cache-Control": "no-cache"}
    )


def _exists(store: TerrainStore, terrain_id: str) -> bool:
    try:
        store.record(terrain_id)
    except StoreError:
        return False
    return True


@router.get(
    "/terrains/{terrain_id}/hillshade.png",
    response_class=Response,
    responses={
        200: {
            "content": {"image/png": {}},
            "description": "the hillshade, one pixel per cell (or per `stride` cells; see hillshade.json), north up",
        },
        304: {"description": "not modified (If-None-Match matched the ETag)"},
        **responses(404, 410, 422, 500),
    },
)
def hillshade_png(terrain_id: str, request: Request, store: StoreDep) -> Response:
    """The terrain as a hillshade (light from the north-west, true vertical scale) tinted by height, impassable
    cells grey: the page's map. Its placement in map coordinates and its colour ramp are in hillshade.json."""
    png, _, etag = _hillshade(request, store, terrain_id)
    headers = {"ETag": etag, "Cache-Control": "no-cache"}
    if etag in [t.strip() for t in request.headers.get("if-none-match", "").split(",")]:
        return Response(status_code=304, headers=headers)
    return Response(png, media_type="image/png", headers=headers)


@router.get(
    "/terrains/{terrain_id}/hillshade.json", response_model=HillshadeOut, responses=responses(404, 410, 422, 500)
)
def hillshade_json(terrain_id: str, request: Request, store: StoreDep) -> dict:
    """Where the hillshade lies in map coordinates [m] (to turn clicks into points), its size and stride, and its
    height colour ramp."""
    _, meta, _ = _hillshade(request, store, terrain_id)
    return meta
