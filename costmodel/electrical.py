"""The battery's side of the robot: from the legs' mechanical work to the energy the battery pays.

The paper counts the legs' work only (its eq. 14 with both efficiencies 1). A battery also pays the drivetrain's
losses and the electronics, which draw power whenever the robot is on. :class:`ElectricalModel` holds both; the
energy chain of a stretch walked in ``duration_s`` seconds is (docs/model.md, "The energy chain"):

    battery = W_pos / eta  -  eta_r * W_neg  +  c_cu * Q  +  P_idle * t

* ``W_pos`` [J]: the positive work of the motors (the table's ``cot`` without regeneration x m g d, or for one
  motor per leg :meth:`~hexcot.costmodel.CotTable.motor_cot` with ``shared_by="leg"``), ``W_neg`` the braking work
  (W_pos minus the net work), credited only with regeneration, through the motor at ``eta_r``.
* ``eta``: a scalar drivetrain efficiency (battery to legs), or a DC motor's gearbox efficiency ``eta_g``.
* ``c_cu * Q``: a DC motor's copper (winding) losses R I^2 integrated over time. With torque constant k_t, gear
  ratio N and gearbox efficiency eta_g, a motor driving the summed leg torque tau of its legs carries the current
  I = tau / (N eta_g k_t), so the losses are R / (N eta_g k_t)^2 times Q, the integral of tau^2 over time, which the
  table stores per metre for each grouping of legs on a motor (:meth:`~hexcot.costmodel.CotTable.torque_sq`).
  Assumed: the gearbox's loss acts as a torque loss in both directions of power flow (the current of a braking
  leg is counted as if it drove: an upper bound), no-load (friction) current is part of ``idle_power_w``, and
  the supply can always give the back-EMF voltage (a motor that cannot reach the gait's speed is not modelled).
* ``P_idle * t``: controller, radio, sensors: drawn the whole time the robot is on.

With ``resistance_ohm`` 0 a motor is the scalar ``efficiency`` = ``gearbox_efficiency`` exactly, and with no
electrical model at all every figure is the legs' mechanical work, as in the paper.

Examples
--------
>>> from hexcot.costmodel.electrical import ElectricalModel, Motor
>>> m = ElectricalModel(idle_power_w=0.1, efficiency=0.5)
>>> m.battery_j(legs_pos_j=2.0, duration_s=10.0)
5.0
>>> dc = ElectricalModel(0.1, motor=Motor(resistance_ohm=5.0, torque_constant_nm_per_a=1e-3, gear_ratio=25.0))
>>> round(dc.copper_factor, 3)  # R / (N eta_g k_t)^2 [W per (N m)^2]
12800.0
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import ParameterError
from .util import check_number

FloatOrArray = float | np.ndarray
"""A number, or an array of them (the chain applies elementwise)."""

MOTOR_GROUPINGS = ("leg", "tripod", "robot")
"""Which legs share one motor: one motor per leg, one per tripod, or one for the whole robot (DASH-like). The
table's "tripod" and "robot" read the same arrays (:data:`hexcot.costmodel.table.MOTOR_GROUPINGS`, the same
tuple): the swing legs are massless and carry no torque."""

ELECTRICAL_FIELDS = ("idle_power_w", "efficiency", "regen_efficiency", "motor", "provenance")
MOTOR_FIELDS = ("resistance_ohm", "torque_constant_nm_per_a", "gear_ratio", "gearbox_efficiency", "shared_by")

PROVENANCE_KEYS = (*ELECTRICAL_FIELDS, *(f"motor.{m}" for m in MOTOR_FIELDS))
"""The fields a model's provenance may name."""

MAX_IDLE_POWER_W = 1e4
"""The largest idle power accepted [W]: beyond it a value is a unit slip (mW given as W) for a small robot."""


@dataclass(frozen=True)
class Motor:
    """A brushed DC motor behind a gearbox, driving the legs of ``shared_by`` (see the module docstring).

    Attributes
    ----------
    resistance_ohm : winding resistance R [ohm], >= 0.
    torque_constant_nm_per_a : torque constant k_t [N m / A], > 0.
    gear_ratio : motor turns per leg turn N [-], > 0.
    gearbox_efficiency : eta_g in (0, 1].
    shared_by : ``"leg"`` (one motor per leg), ``"tripod"`` or ``"robot"`` (one motor for all legs).
    """

    resistance_ohm: float
    torque_constant_nm_per_a: float
    gear_ratio: float = 1.0
    gearbox_efficiency: float = 1.0
    shared_by: str = "robot"

    def __post_init__(self):
        check_number("motor.resistance_ohm", self.resistance_ohm, error=ParameterError, ge=0, le=1e4, unit="ohm")
        check_number(
            "motor.torque_constant_nm_per_a", self.torque_constant_nm_per_a, error=ParameterError, gt=0, le=10,
            unit="N m/A",
        )  # fmt: skip
        check_number("motor.gear_ratio", self.gear_ratio, error=ParameterError, gt=0, le=1e5)
        check_number("motor.gearbox_efficiency", self.gearbox_efficiency, error=ParameterError, gt=0, le=1)
        if self.shared_by not in MOTOR_GROUPINGS:
            raise ParameterError(f"'motor.shared_by' must be one of {list(MOTOR_GROUPINGS)}: {self.shared_by!r}")

    @property
    def copper_factor(self) -> float:
        """R / (N eta_g k_t)^2: copper loss [W] per (summed leg torque [N m])^2."""
        return self.resistance_ohm / (self.gear_ratio * self.gearbox_efficiency * self.torque_constant_nm_per_a) ** 2

    def to_dict(self) -> dict:
        """The motor as JSON."""
        return {k: getattr(self, k) for k in MOTOR_FIELDS}

    @classmethod
    def from_dict(cls, data: Any) -> Motor:
        """A motor from its JSON object; ParameterError naming an unknown or missing field."""
        if not isinstance(data, dict):
            raise ParameterError(f"'motor' must be an object with {list(MOTOR_FIELDS)}: {data!r}"[:300])
        unknown = sorted(set(data) - set(MOTOR_FIELDS))
        if unknown:
            raise ParameterError(f"unknown field(s) in 'motor': {unknown}; valid: {list(MOTOR_FIELDS)}")
        for name in ("resistance_ohm", "torque_constant_nm_per_a"):
            if name not in data:
                raise ParameterError(f"'motor.{name}' is required")
        return cls(**data)


@dataclass(frozen=True)
class ElectricalModel:
    """What the battery pays beyond the legs' work: electronics and the drivetrain (module docstring).

    Attributes
    ----------
    idle_power_w : power drawn whenever the robot is on, moving or not [W], >= 0.
    efficiency : a scalar drivetrain efficiency, battery to legs, in (0, 1] (default 1 without a motor); give it
        or ``motor``, not both.
    motor : a :class:`Motor` (winding losses from the legs' torque), or None.
    regen_efficiency : with regeneration, the fraction of the braking work that returns to the battery, in
        [0, 1] (default: the drivetrain's efficiency, eta or eta_g).
    provenance : where each value comes from, as ``((field, source), ...)`` (JSON: an object); not compared.
    """

    idle_power_w: float = 0.0
    efficiency: float | None = None
    motor: Motor | None = None
    regen_efficiency: float | None = None
    provenance: tuple[tuple[str, str], ...] = field(default=(), compare=False)

    def __post_init__(self):
        check_number("idle_power_w", self.idle_power_w, error=ParameterError, ge=0, le=MAX_IDLE_POWER_W, unit="W")
        if self.motor is not None and self.efficiency is not None:
            raise ParameterError(
                "give the drivetrain as 'efficiency' or as 'motor' (whose 'gearbox_efficiency' is its efficiency), "
                "not both"
            )
        if self.motor is not None and not isinstance(self.motor, Motor):
            raise ParameterError(f"'motor' must be a Motor: {self.motor!r}"[:300])
        if self.efficiency is not None:
            check_number("efficiency", self.efficiency, error=ParameterError, gt=0, le=1)
        if self.regen_efficiency is not None:
            check_number("regen_efficiency", self.regen_efficiency, error=ParameterError, ge=0, le=1)
        if isinstance(self.provenance, dict):
            object.__setattr__(self, "provenance", tuple((str(k), str(v)) for k, v in self.provenance.items()))

    # -- the chain ------------------------------------------------------------------------------------------------
    @property
    def drivetrain_efficiency(self) -> float:
        """eta: the scalar efficiency, or the motor's gearbox efficiency (1 when neither is given)."""
        if self.motor is not None:
            return self.motor.gearbox_efficiency
        return 1.0 if self.efficiency is None else float(self.efficiency)

    @property
    def regen_fraction(self) -> float:
        """eta_r: the share of braking work returned with regeneration."""
        return self.drivetrain_efficiency if self.regen_efficiency is None else float(self.regen_efficiency)

    @property
    def copper_factor(self) -> float:
        """The motor's R / (N eta_g k_t)^2 [W / (N m)^2]; 0 without a motor."""
        return 0.0 if self.motor is None else self.motor.copper_factor

    @property
    def shared_by(self) -> str:
        """The motor grouping whose positive work and torque the chain reads ("robot" without a motor: the work
        of the legs together, the table's ``cot``)."""
        return "robot" if self.motor is None else self.motor.shared_by

    def battery_j(
        self,
        legs_pos_j: FloatOrArray,
        duration_s: FloatOrArray,
        *,
        legs_neg_j: FloatOrArray = 0.0,
        torque_sq: FloatOrArray = 0.0,
    ) -> FloatOrArray:
        """The energy the battery pays [J] for a stretch (or, given arrays, for each of many): positive leg work
        ``legs_pos_j`` [J], braking work ``legs_neg_j`` [J] credited (regeneration), the torque-squared integral
        ``torque_sq`` [N^2 m^2 s] of the motor's grouping, walked in ``duration_s`` [s]."""
        return (
            legs_pos_j / self.drivetrain_efficiency
            - self.regen_fraction * legs_neg_j
            + self.copper_factor * torque_sq
            + self.idle_power_w * duration_s
        )

    def with_idle_power(self, idle_power_w: float) -> ElectricalModel:
        """The same model with another idle power (a front end's ``--idle-power-w``)."""
        prov = tuple((k, v) for k, v in self.provenance if k != "idle_power_w") + (("idle_power_w", "given"),)
        return replace(self, idle_power_w=idle_power_w, provenance=prov)

    def describe(self) -> str:
        """One line: the chain from leg work to the battery."""
        if self.motor is not None:
            m = self.motor
            drive = (
                f"DC motor per {m.shared_by} (R {m.resistance_ohm:g} ohm, k_t {m.torque_constant_nm_per_a:g} N m/A, "
                f"gear {m.gear_ratio:g}:1, gearbox {m.gearbox_efficiency:g})"
            )
        else:
            drive = f"drivetrain efficiency {self.drivetrain_efficiency:g}"
        return f"legs' work -> {drive} -> battery, plus electronics {self.idle_power_w:g} W whenever on"

    # -- JSON -------------------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The model as the robot file's ``electrical`` object (fields left at their default omitted)."""
        out: dict[str, Any] = {"idle_power_w": self.idle_power_w}
        if self.motor is not None:
            out["motor"] = self.motor.to_dict()
        elif self.efficiency is not None:
            out["efficiency"] = self.efficiency
        if self.regen_efficiency is not None:
            out["regen_efficiency"] = self.regen_efficiency
        if self.provenance:
            out["provenance"] = dict(self.provenance)
        return out

    @classmethod
    def from_dict(cls, data: Any) -> ElectricalModel:
        """A model from a robot file's ``electrical`` object; ParameterError naming a bad or unknown field."""
        if not isinstance(data, dict):
            raise ParameterError(f"'electrical' must be an object with {list(ELECTRICAL_FIELDS)}: {data!r}"[:300])
        unknown = sorted(set(data) - set(ELECTRICAL_FIELDS))
        if unknown:
            raise ParameterError(f"unknown field(s) in 'electrical': {unknown}; valid: {list(ELECTRICAL_FIELDS)}")
        prov = data.get("provenance", {})
        if not isinstance(prov, dict) or not all(isinstance(v, str) for v in prov.values()):
            raise ParameterError(f"'electrical.provenance' must map field names to text: {prov!r}"[:300])
        bad = sorted(set(prov) - set(PROVENANCE_KEYS))
        if bad:
            raise ParameterError(f"'electrical.provenance' names unknown field(s): {bad}")
        motor = data.get("motor")
        return cls(
            idle_power_w=data.get("idle_power_w", 0.0),
            efficiency=data.get("efficiency"),
            motor=None if motor is None else Motor.from_dict(motor),
            regen_efficiency=data.get("regen_efficiency"),
            provenance=tuple((str(k), v) for k, v in prov.items()),
        )
