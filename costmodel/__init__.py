"""hexcot.costmodel: the physics of a small hexapedal robot's locomotion, and its cost-of-transport table.

The robot is the paper's sliding-spring-leg (SSL) model: a rigid body on six massless compliant legs in two
alternating tripods, with Coulomb stick/slip at the feet (:func:`simulate`), and its rigid-leg limit, the ODE (13)
(:func:`simulate_rigid`). Both run from rest to steady state and keep a full energy ledger (motor input, sliding,
gravity, kinetic and elastic losses), summarised in a :class:`SteadyState` (speed, COT eq. (1), COC eq. (22)).
:func:`build_table` sweeps the model over slope, friction and ground stiffness into a :class:`CotTable`, the
planner's source of edge costs; one ships with hexcot (:func:`default_table_path`).

Parameters are frozen dataclasses with the paper's defaults (:class:`RobotParams`, :class:`Surface`, the named
presets :data:`ROBOTS` and :data:`SURFACES`); :class:`RobotCatalog` holds named robots and builds each one's
table once (:mod:`hexcot.costmodel.catalog`). Bad values raise :class:`ParameterError`, a table that cannot be
used :class:`TableError`, both :class:`HexcotError`. SI units throughout; slopes are inclination angles [rad],
positive uphill.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553. Equation numbers in hexcot's
docstrings are this paper's; docs/model.md records where hexcot had to choose.

Examples
--------
>>> from hexcot.costmodel import CotTable
>>> table = CotTable.load()
>>> round(float(table.cot(0.0, 0.5, 100.0)), 3)  # level ground, mu 0.5, k_s 100 N/m
0.065
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

# The errors are light and everything else imports them: loaded at once. The rest loads on first use (PEP 562), so
# that importing one submodule (or the CLI's error classes) does not compile the simulators.
from .errors import CatalogError, CostModelError, HexcotError, ParameterError, RobotNotFound, TableError

_LAZY = {
    "RobotParams": "params",
    "Surface": "params",
    "SurfacePreset": "params",
    "ROBOTS": "params",
    "SURFACES": "params",
    "robot_preset": "params",
    "surface_preset": "params",
    "normal_loads": "params",
    "G": "params",
    "SimOptions": "compliant",
    "DEFAULT_OPTIONS": "compliant",
    "simulate": "compliant",
    "simulate_trace": "compliant",
    "simulate_batch": "compliant",
    "pack_params": "compliant",
    "BatchResult": "compliant",
    "Trace": "compliant",
    "simulate_rigid": "rigid",
    "simulate_rigid_trace": "rigid",
    "thrust_rigid": "rigid",
    "torque_rigid": "rigid",
    "SteadyState": "energy",
    "cost_of_transport": "energy",
    "cost_of_climbing": "energy",
    "CotTable": "table",
    "TableGrid": "table",
    "build_table": "table",
    "default_table_path": "table",
    "MODEL_VERSION": "table",
    "MOTOR_GROUPINGS": "table",
    "RobotPreset": "params",
    "ROBOT_PRESETS": "params",
    "Robot": "catalog",
    "RobotCatalog": "catalog",
    "table_key": "catalog",
    "default_cache_dir": "catalog",
    "DEFAULT_ROBOT": "catalog",
    "ElectricalModel": "electrical",
    "Motor": "electrical",
    "MOTOR_SHARING": "electrical",
}
"""Public name -> the submodule that defines it (imported when the name is first used)."""

__all__ = [
    "RobotParams",
    "Surface",
    "SurfacePreset",
    "ROBOTS",
    "SURFACES",
    "robot_preset",
    "surface_preset",
    "normal_loads",
    "G",
    "SimOptions",
    "DEFAULT_OPTIONS",
    "simulate",
    "simulate_trace",
    "simulate_batch",
    "pack_params",
    "BatchResult",
    "Trace",
    "simulate_rigid",
    "simulate_rigid_trace",
    "thrust_rigid",
    "torque_rigid",
    "SteadyState",
    "cost_of_transport",
    "cost_of_climbing",
    "CotTable",
    "TableGrid",
    "build_table",
    "default_table_path",
    "MODEL_VERSION",
    "MOTOR_GROUPINGS",
    "RobotPreset",
    "ROBOT_PRESETS",
    "Robot",
    "RobotCatalog",
    "table_key",
    "default_cache_dir",
    "DEFAULT_ROBOT",
    "HexcotError",
    "CostModelError",
    "ParameterError",
    "TableError",
    "CatalogError",
    "RobotNotFound",
    "ElectricalModel",
    "Motor",
    "MOTOR_SHARING",
]


def __getattr__(name: str) -> Any:
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from .catalog import DEFAULT_ROBOT, Robot, RobotCatalog, default_cache_dir, table_key
    from .compliant import (
        DEFAULT_OPTIONS,
        BatchResult,
        SimOptions,
        Trace,
        pack_params,
        simulate,
        simulate_batch,
        simulate_trace,
    )
    from .electrical import MOTOR_SHARING, ElectricalModel, Motor
    from .energy import SteadyState, cost_of_climbing, cost_of_transport
    from .params import (
        ROBOT_PRESETS,
        ROBOTS,
        SURFACES,
        G,
        RobotParams,
        RobotPreset,
        Surface,
        SurfacePreset,
        normal_loads,
        robot_preset,
        surface_preset,
    )
    from .rigid import simulate_rigid, simulate_rigid_trace, thrust_rigid, torque_rigid
    from .table import MODEL_VERSION, MOTOR_GROUPINGS, CotTable, TableGrid, build_table, default_table_path
