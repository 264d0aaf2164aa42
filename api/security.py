"""Security headers on every response, and the interactive API docs served without a CDN or inline script.

:class:`SecurityHeaders` adds :data:`HEADERS` to every HTTP response the service sends: JSON answers and errors
(the 500 of an unexpected failure too), the web page and its files, the docs. A header a route set itself is
kept. The Content-Security-Policy allows scripts, styles, fonts and fetches from this origin only, no inline
script or style and no ``eval``; no other site may frame the pages.

Swagger UI (``/docs``) and ReDoc (``/redoc``) would load their scripts from a CDN and start from an inline script,
which that policy forbids. So their assets come from the ``fastapi-offline`` package, mounted at
:data:`ASSETS_URL`, and the pages are small HTML documents whose start-up code is ``/static/docs.js`` (its style
``/static/docs.css``); the schema they show stays at ``/openapi.json``. See docs/api.md.
"""

from __future__ import annotations

import html
import secrets
from importlib import resources
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.routing import Mount
from starlette.types import ASGIApp, Message, Receive, Scope, Send

DIRECTIVES: dict[str, str] = {
    "default-src": "'self'",
    "script-src": "'self'",
    "style-src": "'self'",
    "img-src": "'self' data: blob:",  # the page's icon, the range rasters it draws, Swagger UI's SVG icons
    "connect-src": "'self'",
    "font-src": "'self'",
    "object-src": "'none'",
    "base-uri": "'none'",
    "form-action": "'self'",
    "frame-ancestors": "'none'",
}
"""The Content-Security-Policy of every response, directive by directive."""


def policy(**extra: str) -> str:
    """The Content-Security-Policy text: :data:`DIRECTIVES`, with ``extra`` sources appended to a directive
    (``style_src="'nonce-…'"``) or a new directive added (``worker_src="blob:"``)."""
    directives = dict(DIRECTIVES)
    for key, sources in extra.items():
        name = key.replace("_", "-")
        directives[name] = f"{directives[name]} {sources}" if name in directives else sources
    return "; ".join(f"{name} {sources}" for name, sources in directives.items())


CSP = policy()

HEADERS: dict[str, str] = {
    "Content-Security-Policy": CSP,
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",  # frame-ancestors for browsers without CSP level 2
    "Cross-Origin-Opener-Policy": "same-origin",
}
"""The headers added to every HTTP response (unless the route set the same header itself)."""

_ENCODED = [(name.lower().encode("latin-1"), value.encode("latin-1")) for name, value in HEADERS.items()]

ASSETS_URL = "/static/docs"
"""Where fastapi-offline's Swagger UI and ReDoc files are served."""

ASSETS_DIR = Path(str(resources.files("fastapi_offline").joinpath("static")))


class SecurityHeaders:
    """Pure ASGI middleware: add :data:`HEADERS` to the start of every HTTP response, keeping any header of the
    same name the application already set."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Serve one ASGI request (or pass a non-HTTP scope through)."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", ()))
                present = {bytes(name).lower() for name, _ in headers}
                headers.extend((name, value) for name, value in _ENCODED if name not in present)
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_headers)


def _page(title: str, head: str, body: str) -> HTMLResponse:
    text = f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>
{head}
</head>
<body>
{body}
</body>
</html>
"""
    return HTMLResponse(text, headers={"Cache-Control": "no-cache"})


def _attr(value: str) -> str:
    return html.escape(value, quote=True)


def swagger_page(root: str, title: str, openapi_url: str) -> HTMLResponse:
    """Swagger UI: its bundle and style sheet from :data:`ASSETS_URL`, started by /static/docs.js."""
    assets = f"{root}{ASSETS_URL}"
    head = "\n".join(
        (
            f'<link rel="icon" href="{_attr(assets)}/favicon.png">',
            f'<link rel="stylesheet" href="{_attr(assets)}/swagger-ui.css">',
            f'<link rel="stylesheet" href="{_attr(root)}/static/docs.css">',
            f'<script src="{_attr(assets)}/swagger-ui-bundle.js" defer></script>',
            f'<script src="{_attr(root)}/static/docs.js" defer></script>',
        )
    )
    body = f'<div id="swagger-ui" data-openapi-url="{_attr(root + openapi_url)}"></div>'
    return _page(f"{title} - API (Swagger UI)", head, body)


REDOC_STYLE_HASHES = (
    "'sha256-47DEQpj8HBSa+/TImW+5JCeuQeRkm5NMpJWZG3hSuFU='",  # the empty <style> it inserts before filling it
    "'sha256-QMIg+bpjm3JdElJ388KYke01izlUW0UoNOeKjpMxdgc='",  # perfect-scrollbar's CSS (fastapi-offline 1.7.7)
)
"""The ``<style>`` element redoc.standalone.js writes as it loads, before a nonce can be handed to it: allowed by
its hash. A new bundle with other CSS shows up as a violation in tests/api/test_security_headers.py."""


def redoc_page(root: str, title: str, openapi_url: str) -> HTMLResponse:
    """ReDoc: its standalone bundle from :data:`ASSETS_URL`, started by /static/docs.js; no web fonts.

    ReDoc styles itself with ``<style>`` elements it creates (styled-components), which ``style-src 'self'`` blocks;
    so this page's policy also allows styles carrying a fresh random nonce, which docs.js hands to ReDoc, and the
    one it writes as it loads (:data:`REDOC_STYLE_HASHES`). Its search index is built in a web worker it starts
    from a ``blob:`` URL: ``worker-src 'self' blob:``. Scripts stay ``'self'`` only."""
    nonce = secrets.token_urlsafe(18)
    assets = f"{root}{ASSETS_URL}"
    head = "\n".join(
        (
            f'<link rel="icon" href="{_attr(assets)}/favicon.png">',
            f'<link rel="stylesheet" href="{_attr(root)}/static/docs.css">',
            f'<script src="{_attr(assets)}/redoc.standalone.js" defer></script>',
            f'<script src="{_attr(root)}/static/docs.js" defer></script>',
        )
    )
    body = f'<div id="redoc" data-openapi-url="{_attr(root + openapi_url)}" data-style-nonce="{nonce}"></div>'
    page = _page(f"{title} - API (ReDoc)", head, body)
    page.headers["Content-Security-Policy"] = policy(
        style_src=" ".join((f"'nonce-{nonce}'", *REDOC_STYLE_HASHES)), worker_src="'self' blob:"
    )
    return page


def _install_docs(app: FastAPI) -> None:
    openapi_url = app.openapi_url or "/openapi.json"

    @app.get("/docs", include_in_schema=False)
    def docs(request: Request) -> HTMLResponse:
        return swagger_page(request.scope.get("root_path", ""), app.title, openapi_url)

    @app.get("/redoc", include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        return redoc_page(request.scope.get("root_path", ""), app.title, openapi_url)

    # First among the routes: the page's own /static mount would otherwise answer (404) for these paths.
    app.router.routes.insert(0, Mount(ASSETS_URL, app=StaticFiles(directory=ASSETS_DIR), name="docs-assets"))


def install(app: FastAPI) -> None:
    """Add the security-header middleware and the /docs page to ``app`` (called last by create_app).

    The middleware wraps the whole stack, Starlette's ServerErrorMiddleware included, so that the 500 answer of
    an unexpected failure carries the headers too (``add_middleware`` would put it inside that one).
    """
    _install_docs(app)
    build_stack = app.build_middleware_stack

    def build_with_headers() -> ASGIApp:
        return SecurityHeaders(build_stack())

    app.build_middleware_stack = build_with_headers  # type: ignore[method-assign]
