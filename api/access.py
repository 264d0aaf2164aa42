"""The service's access control and fair use as FastAPI dependencies: who sent a request (its bearer token), whether
that role may do what the route does (401/403), and the per-client rate limits (429 with Retry-After).

The rule (:mod:`hexcot.api.auth`, docs/security.md): with a token file every request but ``/health``, the page,
its static files and the docs needs a ``read`` token, writes a ``write`` token, deleting someone else's upload
``admin``; without one, reads are open and writes follow ``Settings.anonymous_writes``.
"""

from __future__ import annotations

import math
from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Request

from .auth import AccessPolicy, Principal, TokenFile
from .errors import ApiError
from .ratelimit import Limit, RateLimiter
from .settings import RATE_FIELDS, Settings

KINDS = tuple(name[5:] for name in RATE_FIELDS)  # "queries", "uploads", "builds"


def policy_of(settings: Settings) -> AccessPolicy:
    """The access policy of a service's settings (SettingsError on a bad token file)."""
    tokens = TokenFile.load(settings.token_file) if settings.token_file is not None else None
    return AccessPolicy(tokens, settings.anonymous_writes)


def limiters_of(settings: Settings) -> dict[str, RateLimiter]:
    """The per-client rate limiters of a service, by limit (``queries``, ``uploads``, ``builds``)."""
    return {name[5:]: RateLimiter(Limit.parse(name, getattr(settings, name))) for name in RATE_FIELDS}


def principal(request: Request) -> Principal:
    """Who sent the request (computed once per request); 401 for a malformed or unknown token."""
    cached = getattr(request.state, "principal", None)
    if cached is not None:
        return cached
    policy: AccessPolicy = request.app.state.access
    client = request.client.host if request.client else ""
    who, problem = policy.principal(request.headers.get("authorization"), client)
    if problem is not None:
        raise ApiError(401, "unauthorized", problem, headers={"WWW-Authenticate": 'Bearer realm="hexcot"'})
    request.state.principal = who
    return who


def require(role: str) -> Callable[[Request], Awaitable[Principal]]:
    """A dependency: the request's principal, refused with 401 (no token where one is needed) or 403 (a role too
    low, or anonymous writes off) unless it has ``role``."""

    async def dependency(request: Request) -> Principal:
        who = principal(request)
        refusal = request.app.state.access.refusal(who, role)
        if refusal is not None:
            status, message = refusal
            headers = {"WWW-Authenticate": 'Bearer realm="hexcot"'} if status == 401 else None
            raise ApiError(status, "unauthorized" if status == 401 else "forbidden", message, headers=headers)
        return who

    dependency.__name__ = f"require_{role}"
    return dependency


def take_rate(request: Request, kind: str) -> None:
    """Take one request of ``kind`` ("queries", "uploads", "builds") from the client's bucket, or raise 429
    ``rate_limited`` with Retry-After (for a gate inside a handler, e.g. a robot build only when one queues)."""
    who = principal(request)
    wait = request.app.state.limiters[kind].take(who.limit_key)
    if wait > 0:
        seconds = max(1, math.ceil(wait))
        limit = getattr(request.app.state.settings, f"rate_{kind}")
        raise ApiError(
            429,
            "rate_limited",
            f"too many {kind} from this client (limit {limit}); retry in {seconds} s",
            reason=kind,
            headers={"Retry-After": str(seconds)},
        )


def rate_limit(kind: str) -> Callable[[Request], Awaitable[None]]:
    """A dependency: :func:`take_rate` of ``kind`` before the handler runs."""
    if kind not in KINDS:
        raise ValueError(kind)

    async def dependency(request: Request) -> None:
        take_rate(request, kind)

    dependency.__name__ = f"rate_limit_{kind}"
    return dependency


Reader = Annotated[Principal, Depends(require("read"))]
Writer = Annotated[Principal, Depends(require("write"))]
