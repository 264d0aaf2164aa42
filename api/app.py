"""The FastAPI application: :func:`create_app` loads the default COT table, opens the robot registry (the catalogue
and its table builder, :mod:`hexcot.api.robots`), the terrain store and the graph cache, and mounts one router per
resource. Every error, including FastAPI's own validation errors, unknown paths and
unexpected failures, is answered with one JSON shape, ``{"error": {"code", "message", "field"?, "reason"?}}``;
no traceback or file path reaches a client. See docs/api.md.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections.abc import AsyncIterator

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from hexcot.costmodel.catalog import RobotCatalog
from hexcot.costmodel.table import CotTable

from . import protocol, security
from .access import limiters_of, policy_of, require
from .budget import measured_settle_rate
from .errors import ERRORS, ApiError, responses, validation_error
from .robots import RobotRegistry, bundled_for
from .routes import catalog, cot, health, mission, plan, terrains, web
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
        return _json_error(
            413,
            "too_large",
            f"the request body exceeds {self.max_bytes} bytes (max_upload_bytes plus the form's overhead)",
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Serve one ASGI request (or pass a non-HTTP scope through)."""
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


_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def _allowed_methods(request: Request) -> str:
    """The methods some route of the app takes on this request's path, for a 405's ``Allow`` header."""
    methods = []
    for method in _METHODS:  # ask the router itself (included routers nest), one method at a time
        scope = {**request.scope, "method": method}
        if any(route.matches(scope)[0] == Match.FULL for route in request.app.router.routes):
            methods.append(method)
    if "GET" in methods and "HEAD" not in methods:  # protocol.HeadAsGet answers HEAD wherever GET
        methods.insert(methods.index("GET") + 1, "HEAD")
    return ", ".join(methods)


def _install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def api_error(request: Request, exc: ApiError):
        return JSONResponse(exc.body(), status_code=exc.status, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError):
        err = validation_error(exc.errors())
        return JSONResponse(err.body(), status_code=err.status)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        status = exc.status_code
        if status == 400:  # FastAPI's "There was an error parsing the body": invalid input like any other
            return _json_error(
                422, "invalid_input", "the request body could not be parsed (malformed JSON or multipart form)"
            )
        code = ERRORS.get(status, ("http_error",))[0].split(" ")[0]
        method = protocol.sent_method(request)
        if status == 404:
            message = f"no such endpoint: {method} {request.url.path[:200]}"
        elif status == 405:
            message = f"{method} is not allowed on {request.url.path[:200]}"
            allowed = _allowed_methods(request)
            if allowed:  # every route on this path, not only the first one Starlette tried (RFC 9110 15.5.6)
                return JSONResponse(
                    ApiError(status, code, message).body(), status_code=status, headers={"Allow": allowed}
                )
        elif status == 413:
            message = "the request body is too large"
        else:
            message = str(exc.detail) if isinstance(exc.detail, str) else "HTTP error"
        return JSONResponse(
            ApiError(status, code, message).body(), status_code=status, headers=getattr(exc, "headers", None)
        )

    @app.exception_handler(Exception)
    async def internal_error(request: Request, exc: Exception):
        log.error("internal error on %s %s", request.method, request.url.path, exc_info=exc)
        return _json_error(500, "internal", "internal error")


def _branch(prop: dict, kind: str) -> dict | None:
    """The part of a property's schema of JSON type ``kind``: the property itself, or its ``anyOf`` branch."""
    if prop.get("type") == kind:
        return prop
    return next((b for b in prop.get("anyOf", ()) if b.get("type") == kind), None)


def _table_range(schema: dict, lo: float, hi: float) -> None:
    schema.pop("exclusiveMinimum", None)
    schema.update(minimum=lo, maximum=hi)


def refine_openapi(schema: dict, table: CotTable) -> dict:
    r"""Put into the OpenAPI schema the rules only the default COT table knows, so that a request the schema
    accepts is not refused for a rule it does not state (found by the fuzzer, tests/api/test_fuzz.py):

    * ``mu`` and ``k_s`` (queries of ``/cot``, ``/cot/curve``; a route's or range's uniform surface) lie within
      the default table's axes (another robot's table, named by ``robot``, may cover less: then they are refused
      with 422 naming the field; ``robot`` is a free id, as the catalogue changes while the service runs);
    * an upload's optional form fields are absent rather than null: a multipart form has no null, so a client
      that sent the text ``null`` (as a generator reading ``anyOf [number, null]`` does) was told it is not a
      number; and the form takes no other fields (``additionalProperties: false``), as the route enforces;
    * an upload's ``name`` and ``crs`` are not blank (``allOf: [{pattern: "\S"}]`` beside their own pattern,
      :func:`hexcot.api.routes.terrains.no_blank_text`).
    """
    ranges = {"mu": (float(table.mus[0]), float(table.mus[-1])), "ks": (float(table.kss[0]), float(table.kss[-1]))}
    ranges["k_s"] = ranges["ks"]
    for path in ("/cot", "/cot/curve"):
        for param in schema["paths"][path]["get"].get("parameters", ()):
            if param["name"] in ranges:
                _table_range(param["schema"], *ranges[param["name"]])
    components = schema["components"]["schemas"]
    for name in ("mu", "k_s"):
        number = _branch(components["SurfaceSpec"]["properties"][name], "number")
        if number is not None:
            _table_range(number, *ranges[name])
    for name, model in components.items():
        if not name.startswith("Body_upload_terrain"):
            continue
        model["additionalProperties"] = False
        for key, prop in model["properties"].items():
            branches = [b for b in prop.get("anyOf", ()) if b.get("type") != "null"]
            if len(branches) == 1 and key not in model.get("required", ()):
                prop.pop("anyOf")
                prop.update(branches[0])
        for key in terrains.BLANK_REFUSED:
            if key in model["properties"]:
                model["properties"][key]["allOf"] = [{"pattern": r"\S"}]
    return schema


def _lifespan(robots: RobotRegistry):
    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        robots.open()
        try:
            yield
        finally:
            robots.close()  # a running build stops after its chunk; it is resumed at the next start

    return lifespan


def create_app(settings: Settings | None = None, *, executor=None) -> FastAPI:
    """Build the service: load the default COT table (raises costmodel.errors.TableError when it is missing,
    corrupt or from another model version), open the robot catalogue and the terrain store in
    ``settings.data_dir`` (queueing the table builds a crash cut short), and mount the routers.

    ``settings`` default: :meth:`Settings.from_env` (``HEXCOT_*`` variables). ``executor``: any
    ``concurrent.futures.Executor`` to run the robots' table builds on (e.g. a Dask cluster's, docs/scaling.md);
    default a thread pool in this process. Also uvicorn's factory:
    ``uvicorn.run("hexcot.api.app:create_app", factory=True)``.
    """
    settings = Settings.from_env() if settings is None else settings
    table = CotTable.load(settings.table_path)
    store = TerrainStore(
        settings.data_dir,
        max_cells=settings.max_cells,
        keep_loaded=settings.graph_cache_size,
        max_storage_bytes=settings.max_storage_bytes,
    )
    robot_catalog = RobotCatalog(settings.data_dir, settings.robot_grid, bundled=bundled_for(settings.table_path))
    robots = RobotRegistry(
        robot_catalog,
        table,
        max_queue=settings.max_build_queue,
        cache_bytes=settings.table_cache_bytes,
        executor=executor,
    )

    app = FastAPI(
        title="hexcot",
        version=health.VERSION,
        summary="energy-aware route planning for small hexapods",
        description=DESCRIPTION,
        lifespan=_lifespan(robots),
        docs_url=None,  # /docs and /redoc come from api/security.py: no CDN, no inline script (the CSP)
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.table = table
    app.state.robots = robots
    app.state.store = store
    app.state.graphs = LruCache(settings.graph_cache_size)
    app.state.queries = threading.BoundedSemaphore(settings.max_concurrent_queries)
    app.state.settle_rate = settings.settle_rate or measured_settle_rate(table)

    _install_error_handlers(app)
    build_openapi = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            app.openapi_schema = refine_openapi(build_openapi(), table)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way to extend the schema
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.cors_origins:  # off unless configured: no Access-Control-Allow-Origin header at all
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST"],
            allow_headers=["content-type", "authorization"],
            allow_credentials=False,
            max_age=600,
        )
    app.state.access = policy_of(settings)  # SettingsError (a bad token file) stops the start-up, naming the line
    app.state.limiters = limiters_of(settings)
    app.include_router(health.router)  # public: probes need no token
    for module in (catalog, cot, terrains, plan, mission):  # every one needs the read role (open without a token file)
        app.include_router(module.router, dependencies=[Depends(require("read"))], responses=responses(401, 403))
    app.include_router(web.router)
    app.mount("/static", StaticFiles(directory=web.STATIC_DIR), name="static")
    security.install(app)
    protocol.install(app)  # outermost: HEAD wherever GET
    return app
