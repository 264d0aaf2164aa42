"""The costmodel error tree: every error the package raises on bad input derives from CostModelError."""


class CostModelError(ValueError):
    """Base class of costmodel's errors (a ValueError, so callers may catch either)."""


class ParameterError(CostModelError):
    """A robot, surface or simulation parameter breaks its rule; the message names the field and the value."""


class TableError(CostModelError):
    """A COT table file is missing, corrupt, or from another model version; the message says what to run."""
