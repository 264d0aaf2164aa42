"""Shared pytest configuration: headless matplotlib, no network, the JIT kernels.

``HEXCOT_AOT=0``: CLI commands run in the tests (in process or as subprocesses, which inherit it) use numba's JIT
and never build the ahead-of-time kernels into the user's cache; tests/planner/test_compiled.py builds them in a
temporary folder and checks them against the JIT.
"""

import os

import fuzzing  # noqa: F401  (registers and loads the Hypothesis profile: fixed seed, stored examples)
import matplotlib
import pytest

matplotlib.use("Agg")
os.environ["HEXCOT_AOT"] = "0"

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
    "test_readme.py",
    "test_web.py",
    "test_study.py",
    *SERIAL_MODULES,
    "test_reproduce.py",
    "test_compiled.py",
    "test_robots.py",
    "test_security_headers.py",
    "test_fuzz.py",
)
"""The modules that take longest (`make test` lists the slowest tests), handed out first so that the two workers
finish together rather than one waiting on the last long module."""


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
