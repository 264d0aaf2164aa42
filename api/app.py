"""The FastAPI application: :func:`create_app` loads the COT table, opens the terrain store and the graph cache,
and mounts one router per resource. Every error, including FastAPI's own validation errors, unknown paths and
unexpected failures, is answered with one JSON shape, ``{"error": {"code", "message", "field"?, "reason"?}}``;
no traceback or file path reaches a client. See docs/api.md.
"""

from __future__ import annotations

import logging
import threading

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from costmodel.table import CotTable

from .routes import catalog, cot, health, plan, terrains
from .routes.errors import ERRORS, ApiError, validation_error
from .settings import Settings
from .store import LruCache, TerrainStore

log = logging.getLogger("hexcot.api")

DESCRIPTION = """Energy-aware route planning for small hexapod robots on the cost-of-transport model of Zarrouk
& Fearing. SI units; the unit is in each field's name. Errors are `{"error": {"code", "message"}}`; see
docs/api.md for the error table and the limits."""


def _json_error(status: int, code: str, message: str, **extra) -> JSONResponse:
    return JSONResponse(ApiError(status, code, message, **extra).body(), status_code=status)


class BodyLimit:
    """Refuse request bodies over ``max_bytes`` with 413 ``too_large``, before reading them all.

    A declared Content-Length over the limit is refused before any of the body is read; otherwise the bytes are
    counted as they arrive and the request is cut off as soon as the count passes the limit (whatever the route
    made of the truncated body is discarded and the 413 sent instead).
    """

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    def _response(self) -> JSONResponse:
        return _json_error(413, "too_large", f"the request body exceeds {self.max_bytes} bytes (max_upload_bytes "
                           "plus the form's overhead)")

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = None
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = None
        if declared is not None and declared > self.max_bytes:
            await self._response()(scope, receive, send)
            return
        seen = 0
        over = False

        async def limited_receive() -> Message:
            nonlocal seen, over
            if over:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    over = True
                    return {"type": "http.disconnect"}  # the route's body parser stops here
            return message

        async def guarded_send(message: Message) -> None:
            if not over:
                await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except Exception:
            if not over:
                raise
        if over:
            await self._response()(scope, receive, send)


def _install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def api_error(request: Request, exc: ApiError):
        return JSONResponse(exc.body(), status_code=exc.status)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError):
        err = validation_error(exc.errors())
        return JSONResponse(err.body(), status_code=err.status)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        status = exc.status_code
        if status == 400:  # FastAPI's "There was an error parsing the body": invalid input like any other
            return _json_error(422, "invalid_input", "the request body could not be parsed (malformed JSON or "
                               "multipart form)")
        code = ERRORS.get(status, ("http_error",))[0].split(" ")[0]
        if status == 404:
            message = f"no such endpoint: {request.method} {request.url.path[:200]}"
        elif status == 405:
            message = f"{request.method} is not allowed on {request.url.path[:200]}"
        elif status == 413:
            message = "the request body is too large"
        else:
            message = str(exc.detail) if isinstance(exc.detail, str) else "HTTP error"
        return JSONResponse(ApiError(status, code, message).body(), status_code=status,
                            headers=getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def internal_error(request: Request, exc: Exception):
        log.error("internal error on %s %s", request.method, request.url.path, exc_info=exc)
        return _json_error(500, "internal", "internal error")


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the service: load the COT table (raises costmodel.errors.TableError when it is missing, corrupt or
    from another model version), open the terrain store in ``settings.data_dir``, and mount the routers.

    ``settings`` default: :meth:`Settings.from_env` (``HEXCOT_*`` variables). Also uvicorn's factory:
    ``uvicorn.run("api.app:create_app", factory=True)``.
    """
    settings = Settings.from_env() if settings is None else settings
    table = CotTable.load(settings.table_path)
    store = TerrainStore(settings.data_dir, max_cells=settings.max_cells, keep_loaded=settings.graph_cache_size)

    app = FastAPI(title="hexcot", version=health.VERSION, summary="energy-aware route planning for small hexapods",
                  description=DESCRIPTION)
    app.state.settings = settings
    app.state.table = table
    app.state.store = store
    app.state.graphs = LruCache(settings.graph_cache_size)
    app.state.queries = threading.BoundedSemaphore(settings.max_concurrent_queries)

    _install_error_handlers(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    for module in (health, catalog, cot, terrains, plan):
        app.include_router(module.router)
    return app

