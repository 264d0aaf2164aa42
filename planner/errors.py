"""The planner error tree: every error the package raises on bad input or an impossible request derives from
PlannerError, itself a :class:`hexcot.costmodel.errors.HexcotError` (a ValueError, so callers may catch either)."""

from hexcot.costmodel.errors import HexcotError


class PlannerError(HexcotError):
    """Base class of the planner's errors."""


class TerrainError(PlannerError):
    """A terrain file or array breaks a rule; the message names the file (when there is one), the rule and the
    value."""


class OutOfTerrainError(PlannerError):
    """A point or cell lies outside the terrain; the message names the point and the terrain's bounds."""


class ImpassableError(PlannerError):
    """A point lies on an impassable (nodata or NaN) cell; the message names the point and the cell."""


class NoRouteError(PlannerError):
    """No route exists. ``reason`` says why, one of :data:`NoRouteError.REASONS`:

    * ``"blocked"``: the goal is not connected to the start through passable cells;
    * ``"too_steep"``: it is connected, but every connection has a step too steep for the robot to walk (climb,
      or cross, on any course);
    * ``"too_steep_to_stand"``: every connection crosses ground steeper than atan(mu), where the robot slides on
      any course (the message names such a cell and its inclination);
    * ``"start_impassable"`` / ``"goal_impassable"``: the start / goal cell itself cannot be entered.
    """

    REASONS = ("blocked", "too_steep", "too_steep_to_stand", "start_impassable", "goal_impassable")

    def __init__(self, message: str, reason: str):
        if reason not in self.REASONS:
            raise ValueError(f"'reason' must be one of {list(self.REASONS)}: {reason!r}")
        super().__init__(message)
        self.reason = reason

    def __reduce__(self):  # keep the reason when pickled across processes (multiprocessing, executors)
        return (type(self), (str(self), self.reason))


class BudgetError(PlannerError):
    """A battery or energy budget input breaks its rule (e.g. ``'battery_wh' must be finite and > 0``)."""


class SearchLimitError(PlannerError):
    """A search settled more cells than its per-query limit (``max_settled``) allows, and was stopped."""


class CalibrationError(PlannerError):
    """A log cannot be fitted (:mod:`hexcot.planner.calibrate`): the message names the log file, the field or
    column, the rule and the value (unsorted or repeated times, positions off the terrain, negative power, a unit
    that cannot be right, too few or too similar stretches to identify a parameter)."""


class UncertaintyError(PlannerError):
    """An uncertain input refused (planner.uncertainty): a spread, a distribution's support or a sample count."""
