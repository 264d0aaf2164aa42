"""The service's error codes: :class:`ApiError`, the mapping of planner and store errors to it, the wording of
request-validation errors, and the ``responses=`` entries that put every error in the OpenAPI schema.

Every error body is ``{"error": {"code": .., "message": .., "field"?: .., "reason"?: ..}}``.
"""

from __future__ import annotations

import json
import math
import re

from hexcot.costmodel.errors import HexcotError
from hexcot.planner import BudgetError, ImpassableError, NoRouteError, OutOfTerrainError, PlannerError, SearchLimitError

from .schemas import ErrorResponse

ERRORS = {
    401: (
        "unauthorized",
        "the service has a token file and the request sent no token, or a malformed or unknown one "
        "(send 'Authorization: Bearer <token>'); WWW-Authenticate says so",
    ),
    403: (
        "forbidden",
        "the token's role may not do this (reads need 'read', writes 'write', deleting another client's upload "
        "'admin'), writes are off for anonymous clients (the service listens beyond loopback without a token "
        "file), or the terrain or robot is bundled and cannot be deleted",
    ),
    404: ("not_found", "unknown terrain id, robot id or endpoint"),
    405: ("method_not_allowed", "the endpoint does not take this method"),
    409: (
        "robot_not_ready | name_taken",
        "the robot's COT table is not ready (reason: queued, building, missing, failed or corrupt; the message says "
        "how to build it), or a robot's name is taken by one with other parameters",
    ),
    410: (
        "terrain_corrupt",
        "a stored terrain failed its integrity check (its file is damaged or missing): it was quarantined and is no "
        "longer served; upload it again",
    ),
    413: ("too_large", "the upload (or request body) exceeds max_upload_bytes"),
    415: (
        "unsupported_media_type",
        "the request body's Content-Type is missing or not the endpoint's: application/json (or a +json type), "
        "multipart/form-data for an upload; the message names both",
    ),
    422: (
        "invalid_input | out_of_terrain | no_route | bad_terrain | over_limit",
        "invalid input (naming the field and the rule; also a body that cannot be parsed; reason cannot_walk: a "
        "robot that cannot walk on level ground), a point outside the terrain, no route (with the reason), an "
        "unreadable or unsupported terrain file, or a query over the per-query search limit",
    ),
    429: (
        "queue_full | rate_limited",
        "the robot-table build queue is full (max_build_queue), or this client sent more route/range queries, "
        "uploads or robot builds than its rate limit (reason: queries, uploads or builds); retry after "
        "Retry-After seconds",
    ),
    500: ("internal", "an unexpected server error (no details are given)"),
    507: ("storage_full", "storing the upload would pass max_storage_bytes (the stored terrains' disk cap)"),
}
"""Status -> (code(s), when): the error table of docs/api.md."""


class InterfaceError(HexcotError):
    """Base class of hexcot.api's errors: the service's (:class:`ApiError`), its terrain store's
    (:class:`StoreError`) and its settings' (:class:`SettingsError`); the CLI's CliError (kept light, in
    hexcot.api.cli.errors) derives from HexcotError directly."""


class SettingsError(InterfaceError):
    """A service setting (an argument or a HEXCOT_* variable) breaks its rule; the message names it."""


class StoreError(InterfaceError):
    """Base class of the store's errors."""


class TerrainNotFound(StoreError):
    """No terrain has this id (or the id is not a valid one)."""

    def __init__(self, terrain_id: str):
        shown = terrain_id if len(terrain_id) <= 80 else terrain_id[:77] + "..."
        super().__init__(f"no terrain {shown!r}; GET /terrains lists them")
        self.terrain_id = terrain_id


class TerrainProtected(StoreError):
    """A bundled terrain cannot be deleted."""

    def __init__(self, terrain_id: str):
        super().__init__(f"terrain {terrain_id!r} is bundled with the service; bundled terrains cannot be deleted")
        self.terrain_id = terrain_id


class TerrainCorrupt(StoreError):
    """A stored terrain's file is missing or fails its SHA-256; the store has quarantined it. The message names
    the terrain's id, never a server path (the log has the paths)."""

    def __init__(self, terrain_id: str, problem: str = "fails its checksum"):
        super().__init__(
            f"stored terrain {terrain_id!r} is damaged (its stored file {problem}); it was quarantined and is no "
            "longer served: upload it again"
        )
        self.terrain_id = terrain_id


class UploadError(StoreError):
    """An upload is refused. ``code`` is ``"too_large"``, ``"bad_terrain"``, ``"invalid_input"`` or
    ``"storage_full"``; ``field`` names the form field at fault, if one is."""

    def __init__(self, code: str, message: str, field: str | None = None):
        super().__init__(message)
        self.code = code
        self.field = field


class ApiError(InterfaceError):
    """An error the service reports: HTTP ``status``, a ``code``, a message naming the field and the rule."""

    def __init__(
        self,
        status: int,
        code: str,
        message: str,
        *,
        field: str | None = None,
        reason: str | None = None,
        headers: dict[str, str] | None = None,
    ):
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.reason = reason
        self.headers = headers

    def body(self) -> dict:
        """The JSON body of the error response: ``{"error": {"code", "message", ...}}``."""
        err = {"code": self.code, "message": self.message}
        if self.field is not None:
            err["field"] = self.field
        if self.reason is not None:
            err["reason"] = self.reason
        return {"error": err}


def responses(*statuses: int) -> dict:
    """``responses=`` for a route: each status with the Error model and what it means here."""
    out = {}
    for status in statuses:
        code, when = ERRORS[status]
        out[status] = {"model": ErrorResponse, "description": f"`{code}`: {when}"}
    return out


# --------------------------------------------------------------------------------------------------------------
# Domain errors


def from_store(exc: Exception) -> ApiError:
    """The ApiError of a terrain store's error (404, 410, 403, or the status it carries)."""
    if isinstance(exc, TerrainNotFound):
        return ApiError(404, "not_found", str(exc), field="terrain")
    if isinstance(exc, TerrainCorrupt):
        return ApiError(410, "terrain_corrupt", str(exc), field="terrain")
    if isinstance(exc, TerrainProtected):
        return ApiError(403, "forbidden", str(exc), field="terrain")
    if isinstance(exc, UploadError):
        status = {"too_large": 413, "storage_full": 507}.get(exc.code, 422)
        return ApiError(status, exc.code, str(exc), field=exc.field)
    raise exc


def from_planner(exc: PlannerError, *, field: str | None = None) -> ApiError:
    """The API error for an error of a route or range query (their messages name points, cells and the
    terrain's name, never a file: terrains are loaded before a query starts)."""
    msg = str(exc)
    if isinstance(exc, NoRouteError):
        return ApiError(
            422,
            "no_route",
            msg,
            reason=exc.reason,
            field=field or {"start_impassable": "start", "goal_impassable": "goal"}.get(exc.reason),
        )
    if isinstance(exc, ImpassableError):
        return ApiError(422, "no_route", msg, reason=f"{field or 'start'}_impassable", field=field)
    if isinstance(exc, OutOfTerrainError):
        return ApiError(422, "out_of_terrain", msg, field=field)
    if isinstance(exc, BudgetError):
        return ApiError(422, "invalid_input", msg, field=field or "battery")
    if isinstance(exc, SearchLimitError):
        return ApiError(422, "over_limit", msg, field=field)
    return ApiError(422, "invalid_input", msg, field=field)


# --------------------------------------------------------------------------------------------------------------
# Request validation


def _show(value) -> str:
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    if isinstance(value, float) and not math.isfinite(value):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _field(loc) -> str:
    parts = list(loc)
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        parts = parts[1:]
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


def _rule(err: dict) -> tuple[str, bool]:
    """The rule an error breaks, worded for a message, and whether to show the input after it."""
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind in ("float_type", "float_parsing"):
        return ("must be a number, not a boolean" if isinstance(value, bool) else "must be a number"), True
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return ("must be an integer, not a boolean" if isinstance(value, bool) else "must be an integer"), True
    if kind in ("bool_type", "bool_parsing"):
        return "must be true or false", True
    if kind in ("string_type", "string_unicode"):
        return "must be a string", True
    if kind == "finite_number":
        return "must be a finite number", True
    if kind == "missing":
        return "is required", False
    if kind == "extra_forbidden":
        return "is not a known field", False
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return "must be a JSON object", False
    if kind == "list_type":
        return "must be a list", False
    if kind in ("literal_error", "enum"):
        return f"must be one of {ctx.get('expected')}", True
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in ctx and kind.startswith(("greater", "less")):
            return f"must be {op} {ctx[key]}", True
    if kind == "string_too_short":
        return f"must have at least {ctx.get('min_length')} character(s)", False
    if kind == "string_too_long":
        return f"must have at most {ctx.get('max_length')} characters", False
    if kind == "string_pattern_mismatch":
        return "must not contain control characters or bidirectional controls", False
    if kind == "value_error":
        text = str(ctx.get("error", err.get("msg", "")))
        if text.startswith("Expected UploadFile"):  # a plain form field where a file part belongs
            return "must be a file (a multipart part with a file name)", False
        return text, False
    return str(err.get("msg", "is invalid")).lower(), False


def describe(err: dict) -> tuple[str, str | None]:
    """One validation error as (message, field)."""
    if err.get("type") == "json_invalid":
        detail = (err.get("ctx") or {}).get("error")
        return (
            f"the request body is not valid JSON ({detail})" if detail else "the request body is not valid JSON",
            None,
        )
    field = _field(err.get("loc", ()))
    rule, show = _rule(err)
    named = re.match(r"'([A-Za-z_][\w.]*)'", rule)
    if named and err.get("type") == "value_error":  # a validator's message naming its own field
        if field.rsplit(".", 1)[-1] != named.group(1):  # a model's validator names a field within it
            field = f"{field}.{named.group(1)}" if field else named.group(1)
        msg = f"'{field}'{rule[named.end() :]}"
    else:
        msg = f"'{field}' {rule}" if field else f"the request body {rule}"
    if show and "input" in err:
        msg += f": {_show(err['input'])}"
    return msg, field or None


def validation_error(errors) -> ApiError:
    """The 422 ``invalid_input`` error for pydantic / FastAPI validation errors (the first three described)."""
    described = [describe(e) for e in errors] or [("the request is invalid", None)]
    message = "; ".join(m for m, _ in described[:3])
    if len(described) > 3:
        message += f" (and {len(described) - 3} more)"
    return ApiError(422, "invalid_input", message, field=described[0][1])
