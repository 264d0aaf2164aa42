"""hexcot: energy-aware route planning for small hexapedal robots.

The code lives in three layers, each with its own front door; imports flow one way, api -> planner -> costmodel:

* :mod:`hexcot.costmodel`: the physics (robot parameters, the compliant and rigid leg models, energy accounting,
  the cost-of-transport table) of Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal
  Robot", IEEE International Conference on Robotics and Automation (ICRA), 2013, pp. 2548-2553.
* :mod:`hexcot.planner`: terrains, the directed grid graph, minimum-energy / minimum-time search, battery range.
* :mod:`hexcot.api`: the HTTP service, the ``hexcot`` command line and the web page.

In the source tree the folders ``costmodel/``, ``planner/`` and ``api/`` sit at the top of the repository;
pyproject.toml maps them onto this namespace (this folder holds only this file).
"""

__all__ = ["__version__"]


def __getattr__(name: str) -> str:
    """``__version__`` on first use (PEP 562): reading the installed metadata takes ~20 ms of every one-shot
    command otherwise."""
    if name != "__version__":
        raise AttributeError(f"module 'hexcot' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("hexcot")
    except PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
        value = "0+unknown"
    globals()["__version__"] = value
    return value
