"""Every function and public method of the public API (the names in ``__all__`` of hexcot.costmodel and
hexcot.planner; hexcot.api exports none: its front doors are the service and the CLI) has annotated parameters
and a return annotation (issue 24: typed public signatures). ruff's ANN rules check the return annotations of
every public function (pyproject.toml); this checks the parameters too, of exactly the exported API (ruff cannot
tell a public function's parameters from a private one's)."""

from __future__ import annotations

import importlib
import inspect

import pytest

PENDING: dict[str, list[str]] = {}
"""Known gaps: the parameters still unannotated, by function. The test fails when one is annotated too (remove it
here)."""


def _functions(module_name: str):
    module = importlib.import_module(module_name)
    for name in module.__all__:
        obj = getattr(module, name)
        if inspect.isfunction(obj):
            yield f"{module_name}.{name}", obj
        elif inspect.isclass(obj) and obj.__module__.startswith("hexcot"):
            for attr, value in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                f = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
                f = f.fget if isinstance(f, property) else f
                if inspect.isfunction(f) and f.__module__.startswith("hexcot"):
                    yield f"{module_name}.{name}.{attr}", f


def _gaps(f) -> list[str]:
    sig = inspect.signature(f)
    missing = [
        p.name
        for p in sig.parameters.values()
        if p.annotation is inspect.Parameter.empty and p.name not in ("self", "cls")
    ]
    if sig.return_annotation is inspect.Signature.empty and f.__name__ != "__init__":
        missing.append("return")
    return missing


@pytest.mark.parametrize("module_name", ["hexcot.costmodel", "hexcot.planner"])
def test_the_public_api_is_annotated(module_name):
    found = dict(_functions(module_name))
    assert len(found) > 10, sorted(found)  # the walk finds the API (not an empty __all__)
    gaps = {name: missing for name, f in found.items() if (missing := _gaps(f))}
    assert gaps == {k: v for k, v in PENDING.items() if k.startswith(module_name + ".")}
