"""Shared pytest configuration: headless matplotlib, no network, the JIT kernels, and the fixtures more than one
module uses (``browser``: the system's headless Chromium, for tests/api/test_web.py and test_security_headers.py).

``HEXCOT_AOT=0``: CLI commands run in the tests (in process or as subprocesses, which inherit it) use numba's JIT
and never build the ahead-of-time kernels into the user's cache; tests/planner/test_compiled.py builds them in a
temporary folder and checks them against the JIT.

Bytecode is cached even where ``PYTHONDONTWRITEBYTECODE`` is set (as in some sandboxes and CI images): without the
cache every pytest-xdist worker rewrites the asserts of some 440 modules (the tests' and those of the hypothesis
and schemathesis plugins, which pytest rewrites too) and every CLI or ``hexcot serve`` subprocess compiles hexcot's
sources again, some 10 s per worker and a fraction of a second per subprocess, each run. The caches are the usual
``__pycache__`` folders (git ignores them).
"""

import os
import shutil
import sys
import tempfile

import fuzzing  # noqa: F401  (registers and loads the Hypothesis profile: fixed seed, stored examples)
import matplotlib
import pytest

matplotlib.use("Agg")
os.environ["HEXCOT_AOT"] = "0"
sys.dont_write_bytecode = False  # this process's test modules; the workers and subprocesses inherit the variable
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

SERIAL_MODULES = {
    "test_supervision.py",  # kills a worker under a load of its own and waits for the service to recover
    "test_e2e.py",  # the real `hexcot serve`: start-up, shutdown, ports
    "test_faults.py",  # a time budget compared with the search it bounds, crashes mid-flight
    "test_budget.py",  # CPU-time budgets
    "test_access.py",  # rate limits per client
}
"""Modules whose tests time a live service or load it themselves: under pytest-xdist (`make test`) they share one
worker (``--dist loadgroup``), so that two of them never load the machine at once; every timing they check is
also taken against a deadline or a baseline of the same test, never a fixed count in a fixed time."""


HEAVY_FIRST = (
    "test_web.py",
    "test_study.py",
    "test_readme.py",
    "test_uncertainty.py",
    *sorted(SERIAL_MODULES),  # sorted: the same order on every worker, whatever the hash seed
    "test_reproduce.py",
    "test_robots.py",
    "test_check.py",
    "test_cli_uncertainty.py",
    "test_layers.py",
    "test_security_headers.py",
    "test_cli_robots.py",
    "test_app.py",
    "test_compiled.py",
    "test_table.py",
    "test_cli_plan.py",
)
"""The modules that take longest (`make test` lists the slowest tests), longest first (by their wall time in a
suite run on 2 workers), handed out first so that the two workers finish together rather than one waiting on the
last long module; the many short modules after them fill the gaps. pytest-xdist would otherwise hand out the
groups with the most tests first (``--loadscope-reorder``, its default): a module of five long tests went last.
:func:`pytest_configure` turns that off, so that the groups go in this order."""


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):  # pytest-xdist is there (``-p no:xdist`` takes it away)
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``) a module's tests run on one worker, in order: its module-scoped
    fixtures (a live server, the AOT build, a reproduction run) are set up once, not once per worker, and tests
    that build on each other's state (the README's `robot add` before `robot remove`) keep their order. The
    SERIAL_MODULES share one worker between them."""
    for item in items:
        group = "service" if item.path.name in SERIAL_MODULES else str(item.path.relative_to(config.rootpath))
        item.add_marker(pytest.mark.xdist_group(group))
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each module keeps its order


# --------------------------------------------------------------------------------------------------------------
# The browser (tests/api/test_web.py, tests/api/test_security_headers.py)

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
BROWSER_HOW_TO = "to run it: apt-get install chromium, and pip install playwright (in .venv: pip install -e '.[test]')"
BROWSER_VIEWPORT = {"width": 1280, "height": 800}


def in_ci() -> bool:
    """Whether ``CI`` is set (then a browser test that cannot run fails instead of skipping)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def system_chromium() -> str | None:
    """The system's Chromium (never a downloaded one), or None."""
    for candidate in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium (the system's) with a fresh profile and a 1280 x 800 viewport, for the module; skipped
    without Chromium or playwright, failed instead when ``CI`` is set."""
    missing = []
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing.append("the playwright package")
    exe = system_chromium()
    if exe is None:
        missing.append("Chromium (/usr/bin/chromium)")
    if missing:
        message = f"the browser tests need {' and '.join(missing)}; {BROWSER_HOW_TO}"
        if in_ci():
            pytest.fail(f"CI is set, so the browser tests must run: {message}")
        pytest.skip(message)
    with tempfile.TemporaryDirectory(prefix="hexcot-chromium-") as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=exe, headless=True, args=CHROMIUM_ARGS, viewport=BROWSER_VIEWPORT
        )
        try:
            yield context
        finally:
            context.close()
