"""HTTP semantics FastAPI leaves to the application: HEAD wherever GET, and 415 for a body of the wrong type.

* :class:`HeadAsGet`: RFC 9110 section 9.3.2 asks a server to answer HEAD wherever it answers GET, with the GET's
  status and headers and no content. FastAPI's routes take only the methods they declare (HEAD on a GET route
  was 405), and declaring HEAD on each would put a second operation per path into the OpenAPI schema. So this
  pure ASGI middleware, outermost, runs a HEAD request as the GET and drops the body of the answer (its
  Content-Length, the GET's, is kept, as 9.3.2 allows). A 405 for HEAD names HEAD and lists the path's methods.
* :func:`json_body` and :func:`form_body`: route dependencies answering 415 ``unsupported_media_type`` (RFC 9110
  section 15.5.16) when the request's Content-Type is not the one the endpoint reads. FastAPI reads any body as
  JSON only when it is declared JSON and otherwise validates the raw bytes, which gave "the request body must be
  a JSON object" for JSON sent as ``text/plain``; a form endpoint sent JSON saw an empty form.

See docs/api.md ("Errors").
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .errors import ApiError

HEAD_MARK = "hexcot.head"
"""Scope key set on a HEAD request run as GET (so that a 405 can name the method the client sent)."""


class HeadAsGet:
    """Pure ASGI middleware: a HEAD request runs as the GET of its path; the answer keeps the status and headers
    and loses the body (uvicorn would not send it either, but the app says so itself)."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Serve one ASGI request (or pass a non-HTTP scope through)."""
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        done = False

        async def send_head(message: Message) -> None:
            nonlocal done
            if message["type"] == "http.response.body":
                if done:
                    return
                if message.get("more_body", False):  # wait for the end, then close with one empty body
                    return
                done = True
                message = {"type": "http.response.body", "body": b"", "more_body": False}
            await send(message)

        await self.app({**scope, "method": "GET", HEAD_MARK: True}, receive, send_head)


def sent_method(request: Request) -> str:
    """The method the client sent (HEAD for a HEAD request that :class:`HeadAsGet` runs as GET)."""
    return "HEAD" if request.scope.get(HEAD_MARK) else request.method


def install(app: FastAPI) -> None:
    """Wrap the whole middleware stack in :class:`HeadAsGet` (called by create_app after ``security.install``,
    so that HEAD is outermost: the 500 of Starlette's outermost error middleware loses its body too)."""
    build_stack = app.build_middleware_stack

    def build_with_head() -> ASGIApp:
        return HeadAsGet(build_stack())

    app.build_middleware_stack = build_with_head  # type: ignore[method-assign]


def media_type(request: Request) -> str:
    """The request's Content-Type without its parameters, lower case ('' when absent)."""
    return request.headers.get("content-type", "").split(";", 1)[0].strip().lower()


def _shown(value: str) -> str:
    return repr(value if len(value) <= 60 else value[:57] + "...") if value else "none given"


def _unsupported(request: Request, expected: str, got: str) -> ApiError:
    return ApiError(
        415,
        "unsupported_media_type",
        f"'Content-Type' must be {expected} for {request.method} {request.url.path[:200]}: {_shown(got)}",
    )


async def json_body(request: Request) -> None:
    """415 unless the body is declared JSON: ``application/json`` or a ``+json`` type (FastAPI reads no other
    body as JSON, one without a Content-Type included)."""
    got = media_type(request)
    if got != "application/json" and not got.endswith("+json"):
        raise _unsupported(request, "application/json", got)


async def form_body(request: Request) -> None:
    """415 unless the body is ``multipart/form-data`` (an upload: the file is a part of the form)."""
    got = media_type(request)
    if got != "multipart/form-data":
        raise _unsupported(request, "multipart/form-data (the file as a part of the form)", got)
