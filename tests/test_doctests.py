"""The examples in the front doors' docstrings run and give what they say (doctest)."""

import doctest
import importlib

import pytest

MODULES = [
    "hexcot.costmodel",
    "hexcot.costmodel.util",
    "hexcot.planner",
    "hexcot.planner.route",
    "hexcot.planner.io.registry",
    "hexcot.planner.query",
    "hexcot.planner.samples",
    "hexcot.api.budget",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True)
    assert failed == 0
    if name != "hexcot.planner":  # the package docstring is prose; its submodules carry the examples
        assert attempted > 0, f"{name} has no examples left to run"
