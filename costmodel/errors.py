"""hexcot's error root and the costmodel error tree.

Every error hexcot raises on bad input or an impossible request derives from :class:`HexcotError` (a ValueError,
so callers may catch either); each package hangs its own small tree from it (``costmodel``: CostModelError,
``planner``: PlannerError, ``api``: ApiError and StoreError). Anything else that escapes is a bug.
"""

from collections.abc import Iterable


class HexcotError(ValueError):
    """Root of every error hexcot raises on bad input or an impossible request; the message names the field, the
    rule and the value."""


class CostModelError(HexcotError):
    """Base class of costmodel's errors."""


class ParameterError(CostModelError):
    """A robot, surface or simulation parameter breaks its rule; the message names the field and the value."""


class TableError(CostModelError):
    """A COT table file is missing, corrupt, or from another model version; the message says what to run."""


class CatalogError(CostModelError):
    """A robot-catalogue request that cannot be carried out (unknown robot, name taken, a robot that cannot walk,
    a damaged entry); ``reason`` is a short machine-readable code."""

    def __init__(self, message: str, reason: str):
        super().__init__(message)
        self.reason = reason


class RobotNotFound(CatalogError):
    """No robot of that name in the catalogue (reason ``not_found``); the message lists the known ones."""

    def __init__(self, name: str, known: Iterable[str]):
        super().__init__(f"unknown robot {name!r}; known: {sorted(known)}", "not_found")
