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

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hexcot")
except PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
    __version__ = "0+unknown"

__all__ = ["__version__"]
