"""Hypothesis for the suite and for ``make fuzz``: one place that says how property tests draw their examples.

The suite (``make test``) must not pass or fail by chance: every property test draws from one fixed seed
(``--hypothesis-seed`` in pytest's addopts, ``PYTHONHASHSEED=0`` from the Makefile so that set and dict orders
inside the strategies are fixed too), and replays first the examples stored in ``tests/hypothesis-examples``
(read-only: the suite never writes there). ``make fuzz`` (profile ``fuzz``) is the open-ended exploration: a new
seed each run, ``FUZZ_SCALE`` times the examples, and the same folder writable, so that a failing example it
finds is saved there; commit it and the suite replays it from then on.
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import settings
from hypothesis.database import DirectoryBasedExampleDatabase, ReadOnlyDatabase

EXAMPLES_DIR = Path(__file__).resolve().parent / "hypothesis-examples"
FUZZ_SCALE = 10
"""How many times the suite's examples ``make fuzz`` draws per test."""

# Both profiles start from Hypothesis's own defaults, not from the profile in force: with CI set, Hypothesis loads
# its "ci" profile (derandomize=True, no database), which would drop the stored examples and the seed.
_BASE = settings.get_profile("default")
settings.register_profile(
    "suite",
    parent=_BASE,
    database=ReadOnlyDatabase(DirectoryBasedExampleDatabase(EXAMPLES_DIR)),
    derandomize=False,
    deadline=None,
    print_blob=True,
)
settings.register_profile(
    "fuzz",
    parent=_BASE,
    database=DirectoryBasedExampleDatabase(EXAMPLES_DIR),
    derandomize=False,
    deadline=None,
    print_blob=True,
)


def profile() -> str:
    """The profile in force: ``fuzz`` under ``make fuzz`` (``HEXCOT_FUZZ=1``), else ``suite``."""
    return "fuzz" if os.environ.get("HEXCOT_FUZZ") == "1" else "suite"


def examples(n: int) -> int:
    """``n`` examples in the suite, ``FUZZ_SCALE * n`` under ``make fuzz``."""
    return n * FUZZ_SCALE if profile() == "fuzz" else n


settings.load_profile(profile())
