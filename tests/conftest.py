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


IN_ORDER_MODULES = {
    "test_readme.py",  # the README's commands in order, in one folder: `robot add` before `robot remove`
}
"""Modules whose tests build on each other's state in their order: one xdist worker runs each, in order."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SERIAL_MODULES:
            item.add_marker(pytest.mark.xdist_group("service"))
        elif item.path.name in IN_ORDER_MODULES:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
