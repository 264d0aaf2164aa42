"""Security headers (api/security.py) on every response, and the page and the interactive docs working under them.

In process: the headers on the page, its files, the docs and their assets, the schema, JSON answers and errors
(404, 405, 422, 500); the docs' HTML and the page's files hold no inline script, style or handler. In headless
Chromium against one real ``hexcot serve`` with a token file: the page, Swagger UI (/docs) and ReDoc (/redoc) run
without a Content-Security-Policy violation or a console error, and the token pasted in the page is sent as
``Authorization: Bearer`` with every request. Chromium and playwright as in tests/api/test_web.py (skipped without
them, unless ``CI`` is set).
"""

from __future__ import annotations

import asyncio
import fnmatch
import re
import tomllib
import warnings
from html.parser import HTMLParser
from pathlib import Path

import pytest
from live_server import LiveServer

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api import security
from hexcot.api.app import create_app
from hexcot.api.auth import new_token
from hexcot.api.routes.web import STATIC_DIR
from hexcot.api.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
HEADERS = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "DENY",
    "cross-origin-opener-policy": "same-origin",
}


def _directives(csp: str) -> dict[str, list[str]]:
    out = {}
    for part in csp.split(";"):
        name, *sources = part.split()
        out[name] = sources
    return out


def assert_secure(response, csp: str = security.CSP) -> None:
    """The security headers, each once, and a policy that allows no inline or eval'd script nor any framing."""
    for name, value in HEADERS.items():
        assert response.headers.get_list(name) == [value], (response.url, name)
    assert response.headers.get_list("content-security-policy") == [csp], response.url
    d = _directives(csp)
    assert d["script-src"] == ["'self'"] and d["frame-ancestors"] == ["'none'"] and d["object-src"] == ["'none'"]
    assert "'unsafe-inline'" not in csp and "'unsafe-eval'" not in csp


# --------------------------------------------------------------------------------------------------------------
# In process


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("security-data")))

    @app.get("/test-boom", include_in_schema=False)
    def boom() -> None:
        raise RuntimeError("/secret/path/of/the/server")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, raise_server_exceptions=False)


@pytest.mark.parametrize(
    "path",
    [
        "/",
        "/static/app.js",
        "/static/style.css",
        "/static/docs.js",
        "/static/docs/swagger-ui-bundle.js",
        "/static/docs/swagger-ui.css",
        "/static/docs/redoc.standalone.js",
        "/static/docs/favicon.png",
        "/docs",
        "/openapi.json",
        "/health",
        "/surfaces",
        "/terrains/switchback_hill/hillshade.png",
    ],
)
def test_every_response_carries_the_security_headers(client, path):
    r = client.get(path)
    assert r.status_code == 200, (path, r.text[:200])
    assert_secure(r)
    if path.endswith(".js"):  # nosniff: a script or style sheet must be served as one
        assert "javascript" in r.headers["content-type"], path
    elif path.endswith(".css"):
        assert r.headers["content-type"].startswith("text/css"), path
    assert_secure(client.head(path))


def test_errors_carry_them_too_and_say_nothing_of_the_server(client):
    cases = [
        (client.get("/nope"), 404, "not_found"),
        (client.get("/static/nope.js"), 404, "not_found"),
        (client.delete("/health"), 405, "method_not_allowed"),
        (client.post("/route", json={}), 422, "invalid_input"),
        (client.post("/route", content=b"{not json", headers={"content-type": "application/json"}), 422, None),
        (client.get("/test-boom"), 500, "internal"),  # answered by Starlette's outermost error middleware
    ]
    for r, status, code in cases:
        assert r.status_code == status, (r.request.url, r.text)
        assert_secure(r)
        assert r.headers["content-type"].startswith("application/json")
        if code:
            assert r.json()["error"]["code"] == code
        assert "Traceback" not in r.text and "/secret/" not in r.text
    assert "GET" in client.delete("/health").headers["allow"]  # the route's own header kept beside ours


def test_a_header_the_route_set_is_kept():
    async def app(scope, receive, send):
        headers = [(b"x-frame-options", b"SAMEORIGIN"), (b"Content-Security-Policy", b"sandbox")]
        await send({"type": "http.response.start", "status": 200, "headers": headers})
        await send({"type": "http.response.body", "body": b"ok"})

    sent = []

    async def send(message):
        sent.append(message)

    async def receive():
        return {"type": "http.request", "body": b""}

    asyncio.run(security.SecurityHeaders(app)({"type": "http", "method": "GET", "path": "/"}, receive, send))
    headers = [(k.decode().lower(), v.decode()) for k, v in sent[0]["headers"]]
    assert sorted(k for k, _ in headers) == sorted({"content-security-policy", "x-frame-options", *HEADERS})
    assert ("x-frame-options", "SAMEORIGIN") in headers and ("content-security-policy", "sandbox") in headers
    assert sent[1] == {"type": "http.response.body", "body": b"ok"}


def test_redoc_has_its_own_policy_with_a_fresh_style_nonce(client):
    first, second = client.get("/redoc"), client.get("/redoc")
    nonces = []
    for r in (first, second):
        assert r.status_code == 200
        nonce = re.search(r'data-style-nonce="([A-Za-z0-9_-]{20,})"', r.text).group(1)
        nonces.append(nonce)
        csp = r.headers["content-security-policy"]
        assert_secure(r, csp)
        d = _directives(csp)
        assert d["style-src"] == ["'self'", f"'nonce-{nonce}'", *security.REDOC_STYLE_HASHES]
        assert d["worker-src"] == ["'self'", "blob:"]  # its search index is built in a blob: worker
        assert {k: v for k, v in d.items() if k not in ("style-src", "worker-src")} == {
            k: v for k, v in _directives(security.CSP).items() if k != "style-src"
        }
    assert nonces[0] != nonces[1]


class _Html(HTMLParser):
    """The tags of a page: (tag, attributes, text inside a script or style)."""

    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict, str]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs), ""))

    def handle_data(self, data):
        if self.tags and self.tags[-1][0] in ("script", "style"):
            tag, attrs, text = self.tags[-1]
            self.tags[-1] = (tag, attrs, text + data)


def _tags(text: str) -> list[tuple[str, dict, str]]:
    parser = _Html()
    parser.feed(text)
    return parser.tags


def assert_no_inline_code(text: str, where: str) -> list[str]:
    """No inline script or style, no handler attribute, no javascript: URL; the same-origin URLs it references."""
    urls = []
    for tag, attrs, inner in _tags(text):
        assert tag != "style", where
        assert not (tag == "script" and (inner.strip() or "src" not in attrs)), (where, inner[:80])
        assert "style" not in attrs and not any(a.startswith("on") for a in attrs), (where, tag, attrs)
        for key in ("src", "href", "action"):
            url = attrs.get(key)
            if url is None:
                continue
            assert not url.lower().startswith("javascript:"), (where, url)
            assert url.startswith("/") and not url.startswith("//") or url.startswith("data:"), (where, url)
            urls.append(url)
    return urls


@pytest.mark.parametrize("path", ["/docs", "/redoc"])
def test_the_docs_are_self_hosted_with_no_inline_code(client, path):
    r = client.get(path)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    urls = assert_no_inline_code(r.text, path)
    scripts = [a["src"] for t, a, _ in _tags(r.text) if t == "script"]
    assert scripts[-1] == "/static/docs.js" and all(s.startswith(security.ASSETS_URL) for s in scripts[:-1])
    for url in urls:
        assert client.get(url).status_code == 200, url
    assert re.search(r'data-openapi-url="/openapi.json"', r.text)
    spec = client.get("/openapi.json").json()
    assert not {"/docs", "/redoc", "/static/docs"} & set(spec["paths"])


def test_the_page_and_its_files_hold_nothing_the_policy_blocks():
    assert_no_inline_code((STATIC_DIR / "index.html").read_text(encoding="utf-8"), "index.html")
    blocked = [
        r"\beval\s*\(",
        r"new\s+Function\b",
        r"\bFunction\s*\(",
        r"innerHTML|outerHTML|insertAdjacentHTML|document\.write",  # HTML parsed from strings: style= would be blocked
        r"setAttribute\(\s*['\"](style|on)",
        r"cssText",
        r"javascript:",
        r"set(Timeout|Interval)\(\s*['\"`]",  # a string to evaluate
    ]
    for path in STATIC_DIR.glob("*.js"):
        text = path.read_text(encoding="utf-8")
        for pattern in blocked:
            assert not re.search(pattern, text), (path.name, pattern)


def test_the_docs_assets_and_pages_ship():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert any(d.replace(" ", "").startswith("fastapi-offline>=") for d in project["project"]["dependencies"])
    patterns = project["tool"]["setuptools"]["package-data"]["hexcot.api.static"]
    for path in STATIC_DIR.iterdir():
        if path.is_file():
            assert any(fnmatch.fnmatch(path.name, p) for p in patterns), path.name
    for name in ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png"):
        assert (security.ASSETS_DIR / name).is_file(), name
    assert f"`{security.CSP}`" in (ROOT / "docs" / "api.md").read_text(encoding="utf-8")  # documented as sent


# --------------------------------------------------------------------------------------------------------------
# In the browser (the ``browser`` fixture: tests/conftest.py)

WAIT_MS = 20_000
START, GOAL = (0.25, 3.0), (3.0, 3.0)  # switchback_hill, as in tests/api/test_web.py
WATCH = """
window.__violations = [];
document.addEventListener("securitypolicyviolation", (e) => window.__violations.push(
  {directive: e.effectiveDirective, blocked: e.blockedURI, source: e.sourceFile, line: e.lineNumber}));
"""
# ReDoc's sidebar shows Redocly's logo from its CDN; the policy keeps that request from being made (the image hides
# itself when it fails). Nothing else may be blocked.
REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"


@pytest.fixture(scope="module")
def tokens(tmp_path_factory) -> dict[str, str]:
    """A write token and a read token, and the token file holding their hashes."""
    folder = tmp_path_factory.mktemp("security-tokens")
    made = {role: new_token(role) for role in ("write", "read")}
    (folder / "tokens").write_text("".join(f"{line}\n" for _, line in made.values()))
    return {"file": str(folder / "tokens"), **{role: token for role, (token, _) in made.items()}}


@pytest.fixture(scope="module")
def server(browser, tokens, tmp_path_factory):
    """``hexcot serve`` with the token file: every query needs a token. Its base URL."""
    with LiveServer(tmp_path_factory.mktemp("security-e2e-data"), "--token-file", tokens["file"]) as srv:
        yield srv.base


class Tab:
    """A fresh tab that records its CSP violations, console errors, page errors and requests."""

    def __init__(self, browser, init: str = ""):
        self.page = browser.new_page()
        self.page.set_default_timeout(WAIT_MS)
        self.page.add_init_script(WATCH + init)
        self.errors: list[str] = []
        self.requests: list = []
        self.page.on("pageerror", lambda exc: self.errors.append(f"page error: {exc}"))
        self.page.on("console", self._console)
        self.page.on("request", self.requests.append)

    def _console(self, msg) -> None:
        if msg.type == "error" or "Content Security Policy" in msg.text or "Content-Security-Policy" in msg.text:
            self.errors.append(f"console {msg.type}: {msg.text}")

    def violations(self) -> list[dict]:
        return self.page.evaluate("() => window.__violations")

    def api_requests(self, base: str, since: int = 0) -> list:
        """The requests to the service's API (not the page, its files or the docs) from the ``since``-th on."""
        public = ("/static/", "/docs", "/redoc", "/openapi.json", "/favicon")
        own = [r for r in self.requests[since:] if r.url.startswith(base)]
        return [r for r in own if r.url[len(base) :] not in ("", "/") and not r.url[len(base) :].startswith(public)]

    def close(self, allowed: tuple[str, ...] = ()) -> None:
        """Close the tab; fail on any console error or page error but those containing one of ``allowed``."""
        self.page.close()
        problems = [e for e in self.errors if not any(a in e for a in allowed)]
        assert not problems, problems


def _wait_ready(page, seq: int) -> str:
    page.wait_for_function(
        "seq => Number(document.body.dataset.seq) > seq && document.body.dataset.state !== 'busy'", arg=seq
    )
    return page.get_attribute("body", "data-state")


def _act(page, action) -> str:
    seq = int(page.get_attribute("body", "data-seq"))
    action()
    return _wait_ready(page, seq)


def _click_map(page, x: float, y: float) -> None:
    point = page.evaluate("([x, y]) => window.hexcot.toClient(x, y)", [x, y])
    page.mouse.click(point["x"], point["y"])


def _centre_pixel(page, selector: str) -> list[int]:
    js = "c => Array.from(c.getContext('2d').getImageData(c.width / 2, c.height / 2, 1, 1).data)"
    return page.eval_on_selector(selector, js)


def _bearer(request) -> str | None:
    return request.all_headers().get("authorization")


def test_the_page_runs_under_the_policy_and_sends_the_pasted_token(browser, server, tokens):
    tab = Tab(browser)
    page = tab.page
    # No token: the service's 401 is shown where the page shows problems, and the token field is opened.
    page.goto(f"{server}/")
    page.wait_for_function("() => document.body.dataset.state === 'error'")
    message = page.locator("#message")
    assert message.get_attribute("data-code") == "unauthorized"
    assert "Access token needed" in message.inner_text() and "'read' role" in message.inner_text()
    assert page.evaluate("() => document.getElementById('access').open") is True
    before = tab.api_requests(server)
    assert before and all(_bearer(r) is None for r in before)

    # The write token, pasted and used: the page loads, every request carrying it, and plans a route.
    since = len(tab.requests)
    page.fill("#token", tokens["write"])
    page.click("#token-save")
    page.wait_for_function("() => window.hexcot.state.terrain && document.body.dataset.state === 'ready'")
    assert page.is_hidden("#message") and page.inner_text("#token-state") == "set"
    _click_map(page, *START)
    assert _act(page, lambda: _click_map(page, *GOAL)) == "ready"
    page.wait_for_selector("#route-totals [data-key='energy_j']")
    assert 0.85 < float(page.get_attribute("#route-totals [data-key='energy_j']", "data-value")) < 0.95
    assert _centre_pixel(page, "#map")[:3] != [0xE9, 0xEC, 0xEE]  # the terrain, not the empty map's background
    sent = tab.api_requests(server, since)
    paths = {r.url[len(server) :].split("?")[0] for r in sent}
    assert {"/surfaces", "/robots", "/terrains", "/route", "/terrains/switchback_hill/hillshade.png"} <= paths
    assert all(_bearer(r) == f"Bearer {tokens['write']}" for r in sent), [(r.url, _bearer(r)) for r in sent]

    # Kept for the tab: a reload starts with it.
    page.reload()
    page.wait_for_function("() => window.hexcot.state.terrain && document.body.dataset.state === 'ready'")
    assert page.input_value("#token") == tokens["write"]
    assert page.evaluate("() => sessionStorage.getItem('hexcot.token')") == tokens["write"]

    # A read token may not add a robot: the service's 403, shown as clearly.
    assert page.evaluate("() => document.getElementById('access').open") is False  # nothing to ask for
    page.click("#access summary")
    page.fill("#token", tokens["read"])
    page.click("#token-save")
    page.click("#add-robot summary")
    page.fill("#robot-name", "not-allowed")
    assert _act(page, lambda: page.click("#robot-button")) == "error"
    assert message.get_attribute("data-code") == "forbidden"
    assert "Not allowed" in message.inner_text() and "'write' role" in message.inner_text()

    # Forgotten: nothing is sent any more.
    since = len(tab.requests)
    page.click("#token-forget")
    page.wait_for_function("() => document.body.dataset.state === 'error'")
    assert page.evaluate("() => sessionStorage.getItem('hexcot.token')") is None
    assert all(_bearer(r) is None for r in tab.api_requests(server, since))
    assert tab.violations() == []
    tab.close(allowed=("status of 401", "status of 403"))  # Chromium logs refused requests as failed resources


def test_swagger_ui_renders_and_works_under_the_policy(browser, server, tokens):
    # The page's token, left in this tab's session storage, is what /docs sends too.
    tab = Tab(browser, f"sessionStorage.setItem('hexcot.token', {tokens['read']!r});")
    page = tab.page
    page.goto(f"{server}/docs")
    route = page.locator(".opblock-summary-path[data-path='/route']")
    route.wait_for(state="visible")
    assert page.locator(".opblock").count() >= 10
    page.locator("#operations-catalog-list_surfaces_surfaces_get .opblock-summary").click()
    block = page.locator("#operations-catalog-list_surfaces_surfaces_get")
    block.locator(".try-out__btn").click()
    since = len(tab.requests)
    block.locator(".execute").click()
    status = block.locator(".live-responses-table tbody .response-col_status").first
    status.wait_for(state="visible")
    assert status.inner_text().strip() == "200"
    sent = [r for r in tab.requests[since:] if r.url == f"{server}/surfaces"]
    assert sent and _bearer(sent[0]) == f"Bearer {tokens['read']}"
    route.click()  # an operation with a request body: its schema and example are drawn
    page.locator(".opblock-post .opblock-body").first.wait_for(state="visible")
    assert _background(page, ".opblock-post") != "rgba(0, 0, 0, 0)"  # its style sheet applies
    assert tab.violations() == []
    assert all(r.url.startswith(server) or r.url.startswith("data:") for r in tab.requests), [
        r.url for r in tab.requests if not r.url.startswith(server)
    ]
    tab.close()


def _background(page, selector: str) -> str:
    return page.eval_on_selector(selector, "e => getComputedStyle(e).backgroundColor")


def test_redoc_renders_under_the_policy(browser, server):
    tab = Tab(browser)
    page = tab.page
    page.goto(f"{server}/redoc")
    page.locator("h2", has_text="Battery Range").first.wait_for(state="visible")
    assert page.locator("h2", has_text="Route").count() >= 1
    assert _background(page, ".operation-type.post") != "rgba(0, 0, 0, 0)"  # its own (nonce'd) styles apply
    page.fill("input.search-input", "range")  # its search index is built in a blob: worker
    page.locator("[data-role='search:results'] li[aria-label='Battery Range']").wait_for(state="visible")
    blocked = tab.violations()
    assert [v["blocked"] for v in blocked] in ([], [REDOC_LOGO]), blocked
    tab.close(allowed=(REDOC_LOGO,))
