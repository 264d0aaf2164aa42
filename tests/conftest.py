"""Shared pytest configuration: headless matplotlib, no network, the JIT kernels.

``HEXCOT_AOT=0``: CLI commands run in the tests (in process or as subprocesses, which inherit it) use numba's JIT
and never build the ahead-of-time kernels into the user's cache; tests/planner/test_compiled.py builds them in a
temporary folder and checks them against the JIT.
"""

import os

import matplotlib

matplotlib.use("Agg")
os.environ["HEXCOT_AOT"] = "0"
