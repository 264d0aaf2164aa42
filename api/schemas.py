"""Request and response models of the HTTP service, with their rules in ``Field(...)``.

Numbers are strict: a JSON boolean or a string is refused where a number is expected, and NaN or infinity
(which Python's JSON parser accepts) are refused everywhere. Unknown fields are refused. Units are in the field
names (``_m``, ``_j``, ``_wh``, ``_s``, ``_rad``, ``_mps``, ``_n_per_m``); bare mu and cot are dimensionless.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from hexcot.costmodel.catalog import NAME_RULE, NAME_TEXT
from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.params import ROBOT_LIMITS, SURFACES, RobotParams, check_robot_field
from hexcot.planner.battery import Battery
from hexcot.planner.mission import EXACT_MAX, Dropped, MissionBattery, MissionLeg, MissionSummary
from hexcot.planner.reach import Farthest, RangeStart, RangeSummary
from hexcot.planner.records import Record
from hexcot.planner.route import BatteryReport, RouteSummary, Vertex
from hexcot.planner.route import RouteProfile as RouteProfileRecord


def number(default: Any = ..., *, description: str, **rules) -> Any:
    """A strict, finite float field (ints accepted, booleans and strings refused)."""
    return Field(default, strict=True, allow_inf_nan=False, description=description, **rules)


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _integral(value):
    """JSON Schema's integers include 2.0 (a number with no fraction): accept it as 2; booleans, strings and
    fractions still fail StrictInt (found by the fuzzer: ``{"row": 182.0}`` was refused)."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


GridIndex = Annotated[StrictInt, Field(ge=0), BeforeValidator(_integral)]


_NUMBER: dict[str, Any] = {"type": "number"}
_INDEX: dict[str, Any] = {"type": "integer"}


def _form(given: dict, absent: tuple[str, ...]) -> dict:
    """One form of a model whose fields come in exclusive groups (a JSON Schema ``oneOf`` branch): the fields
    ``given`` are required with these schemas, the ``absent`` ones are missing or null. The model's validator
    enforces the same; the branch only tells clients (and the fuzzer) which combinations are valid."""
    return {"required": list(given), "properties": {**given, **{k: {"type": "null"} for k in absent}}}


# --------------------------------------------------------------------------------------------------------------
# Errors


class ErrorBody(BaseModel):
    """An error: its machine-readable code, the message, and the request field at fault (if any)."""

    code: str = Field(description="machine-readable error code, e.g. 'not_found', 'invalid_input', 'no_route'")
    message: str = Field(description="what is wrong, naming the field and the rule")
    field: str | None = Field(None, description="the request field at fault, dotted ('start.x'), when there is one")
    reason: str | None = Field(
        None,
        description="for 'no_route': blocked, too_steep, too_steep_to_stand, start_impassable or goal_impassable; "
        "for 'robot_not_ready': the table's state (queued, building, missing, failed, corrupt); 'cannot_walk' for a "
        "robot that cannot walk on level ground",
    )


class ErrorResponse(BaseModel):
    """The body of every error response."""

    error: ErrorBody


# --------------------------------------------------------------------------------------------------------------
# Requests


_LON: dict[str, Any] = {"type": "number", "minimum": -180, "maximum": 360}
_LAT: dict[str, Any] = {"type": "number", "minimum": -90, "maximum": 90}
_POINT_FORMS = '{"x", "y"} (map coordinates [m]), {"row", "col"} (grid cell) or {"lon", "lat"} (WGS 84 [deg])'


class Point(_Request):
    """A point on a terrain: map coordinates ``{"x", "y"}`` [m], a grid cell ``{"row", "col"}``, or a WGS 84
    longitude / latitude ``{"lon", "lat"}`` [deg] on a terrain with a CRS. Exactly one of the three."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"x": 0.25, "y": 3.0}, {"row": 60, "col": 5}, {"lon": -84.3, "lat": 36.55}],
            "oneOf": [
                _form({"x": _NUMBER, "y": _NUMBER}, ("row", "col", "lon", "lat")),
                _form({"row": _INDEX, "col": _INDEX}, ("x", "y", "lon", "lat")),
                _form({"lon": _LON, "lat": _LAT}, ("x", "y", "row", "col")),
            ],
        },
    )

    x: float | None = number(None, description="map x (east) [m]")
    y: float | None = number(None, description="map y (north) [m]")
    row: GridIndex | None = Field(None, description="grid row, 0 at the north edge")
    col: GridIndex | None = Field(None, description="grid column, 0 at the west edge")
    lon: float | None = number(
        None, ge=-180, le=360, description="WGS 84 longitude [deg], -180..180 or 0..360 (terrains with a CRS)"
    )
    lat: float | None = number(None, ge=-90, le=90, description="WGS 84 latitude [deg] (terrains with a CRS)")

    @model_validator(mode="after")
    def _one_form(self):
        forms = {
            "xy": (self.x is not None, self.y is not None),
            "rc": (self.row is not None, self.col is not None),
            "ll": (self.lon is not None, self.lat is not None),
        }
        given = [name for name, pair in forms.items() if any(pair)]
        if len(given) > 1:
            raise ValueError(f"must be exactly one of {_POINT_FORMS}, not several")
        if not given:
            raise ValueError(f"must be {_POINT_FORMS}")
        names = {"xy": "'x' and 'y' [m]", "rc": "'row' and 'col'", "ll": "'lon' and 'lat' [deg]"}
        if not all(forms[given[0]]):
            raise ValueError(f"must give both {names[given[0]]}")
        return self


class SurfaceSpec(_Request):
    """The ground: a named preset, a uniform (mu, k_s), or the terrain's own per-cell layers."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"preset": "grass"}, {"mu": 0.5, "k_s": 100}, {"layers": True}],
            "oneOf": [
                _form({"preset": {"type": "string"}}, ("mu", "k_s", "layers")),
                _form({"mu": _NUMBER, "k_s": _NUMBER}, ("preset", "layers")),
                _form({"layers": {"const": True}}, ("preset", "mu", "k_s")),
            ],
        },
    )

    preset: StrictStr | None = Field(
        None,
        description=f"a surface preset (GET /surfaces): {', '.join(SURFACES)}",
        json_schema_extra={"enum": [*SURFACES, None]},
    )
    mu: float | None = number(None, gt=0, description="Coulomb friction coefficient [-], within the COT table's range")
    k_s: float | None = number(
        None, gt=0, description="surface tangential stiffness [N/m], within the COT table's range"
    )
    layers: Literal[True] | None = Field(None, description="true: the terrain's own per-cell surface layers")

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, value: str | None) -> str | None:
        if value is not None and value not in SURFACES:
            raise ValueError(f"must be one of {sorted(SURFACES)}: {value[:40]!r}")
        return value

    @model_validator(mode="after")
    def _one_form(self):
        forms = [self.preset is not None, self.mu is not None or self.k_s is not None, self.layers is not None]
        if sum(forms) != 1:
            raise ValueError('must be exactly one of {"preset": NAME}, {"mu": .., "k_s": ..} or {"layers": true}')
        if forms[1] and (self.mu is None or self.k_s is None):
            raise ValueError("must give both 'mu' and 'k_s' [N/m]")
        return self


MIN_CAPACITY_WH = 1e-9
MAX_CAPACITY_WH = 1e6
MIN_FRACTION = 1e-3
"""Battery bounds: 1 nWh .. 1 MWh, usable fraction and efficiency >= 0.1 %. Found by the fuzzer: 1e308 Wh made an
infinite budget and 5e-324 Wh an infinite ``used_fraction`` (both a 500, a non-finite number where the answer's
schema has a number); within these bounds every budget and ratio is finite."""
MAX_TIME_COST_W = 1e6
MAX_DURATION_S = 1e7
"""The longest duration budget of a time range [s] (~116 days)."""
"""The price of time of objective "mix" is at most 1 MW, so energy + price * time stays finite."""


class BatterySpec(_Request):
    """A battery: ``capacity_wh`` [Wh], of which ``usable_fraction`` may be drawn, through a drivetrain of
    ``efficiency``; the mechanical budget is capacity_wh * 3600 * usable_fraction * efficiency [J]."""

    capacity_wh: float = number(ge=MIN_CAPACITY_WH, le=MAX_CAPACITY_WH, description="battery capacity [Wh]")
    usable_fraction: float = number(
        1.0, ge=MIN_FRACTION, le=1, description="fraction of the capacity that may be drawn"
    )
    efficiency: float = number(
        1.0, ge=MIN_FRACTION, le=1, description="drivetrain efficiency (1: the paper's mechanical energy)"
    )


Connectivity = Literal[4, 8, 16, 32]

_TERRAIN = Field(description="terrain id (GET /terrains)", examples=["cone_hill"])
_ROBOT = Field(
    None,
    description="robot id (GET /robots): a preset or an added robot whose COT table is ready; default the "
    "service's default table's robot (paper-30g)",
)
_SURFACE = Field(
    None, description="default: the terrain's own layers if it has them, else the 'paper' surface (mu 0.5, k_s 100 N/m)"
)
_CONNECTIVITY: Any = Field(16, description="neighbours per cell: 4, 8, 16 or 32")
_REGEN = Field(False, description="credit braking work on descents (a battery that takes energy back)")
_IDLE: Any = number(
    None,
    ge=0,
    le=1e4,
    description="the electronics' power [W], drawn whenever the robot is on: overrides the robot's electrical "
    "model's (a model of only that when the robot has none)",
)


SERVICE_MAX_SAMPLES = 32
"""The most Monte Carlo samples one request may ask for (``uncertainty.samples``): each is one or two exact
searches, counted in the request's time budget."""


Spread = dict[str, Any] | list[float]
"""A distribution in JSON: ``{"mean", "sd", "min", "max"}`` (min and max optional), ``{"uniform": [lo, hi]}``, or a
list of samples (hexcot.planner.uncertainty.Distribution.of)."""


class ClassSpread(_Request):
    """One legend class's uncertain surface: ``mu`` and ``k_s`` distributions (either may be left out)."""

    mu: Spread | None = Field(None, description="the friction coefficient's distribution [-]")
    k_s: Spread | None = Field(None, description="the tangential stiffness's distribution [N/m]")


class UncertaintySpec(_Request):
    """Uncertain inputs (hexcot.planner.uncertainty): ``samples`` exact searches, each on a sample of the inputs
    drawn from ``seed``; each spread a normal around the nominal value (the surface's mu and k_s, the battery's
    capacity, the electrical model's idle power and drivetrain efficiency), cut to the COT table's grid."""

    samples: Annotated[StrictInt, BeforeValidator(_integral)] = Field(
        ge=1, le=SERVICE_MAX_SAMPLES, description="Monte Carlo samples N"
    )
    seed: Annotated[StrictInt, BeforeValidator(_integral)] = Field(
        0, ge=0, le=2**32 - 1, description="the samples' seed (the same seed, the same answer)"
    )
    mu_sd: float | None = number(None, ge=0, le=1, description="the friction coefficient's standard deviation [-]")
    ks_rel_sd: float | None = number(None, ge=0, le=10, description="k_s's relative standard deviation [-]")
    capacity_rel_sd: float | None = number(
        None, ge=0, le=1 / 3, description="the battery capacity's relative standard deviation [-], cut at +-3 sd"
    )
    idle_power_sd_w: float | None = number(None, ge=0, le=1e4, description="the idle power's standard deviation [W]")
    efficiency_sd: float | None = number(
        None, ge=0, le=1, description="the drivetrain efficiency's standard deviation [-]"
    )
    classes_vary: Literal["independently", "together"] | None = Field(
        None,
        description="with 'classes': whether the legend classes vary independently (the default) or together (one "
        "draw for all: a wet day makes every surface slippery)",
    )
    classes: dict[str, ClassSpread] | None = Field(
        None,
        description="per class code of the terrain's legend, its mu and k_s [N/m] distributions (on a terrain with "
        "surface classes and no 'surface')",
        examples=[{"1": {"mu": {"mean": 0.5, "sd": 0.05}}, "2": {"k_s": {"uniform": [5000, 20000]}}}],
    )


_UNCERTAINTY = Field(
    None,
    description="uncertain inputs: per cell the probability of reaching (and returning), or the route's energy "
    "quantiles and the probability that the battery covers it; needs a battery",
)


class RouteRequest(_Request):
    """``POST /route``: the least-energy (or least-time) route between two points of a terrain."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "terrain": "cone_hill",
                    "start": {"row": 60, "col": 5},
                    "goal": {"row": 60, "col": 60},
                    "battery": {"capacity_wh": 0.0005},
                    "profile": False,
                }
            ],
            # time_cost_w goes with objective "mix", and only with it
            "anyOf": [
                {
                    "required": ["objective", "time_cost_w"],
                    "properties": {"objective": {"const": "mix"}, "time_cost_w": _NUMBER},
                },
                {
                    "properties": {
                        "objective": {"enum": ["energy", "battery", "time"]},
                        "time_cost_w": {"type": "null"},
                    }
                },
            ],
        },
    )

    terrain: StrictStr = _TERRAIN
    start: Point
    goal: Point
    surface: SurfaceSpec | None = _SURFACE
    robot: StrictStr | None = _ROBOT
    objective: Literal["energy", "battery", "time", "mix"] = Field(
        "energy",
        description="minimise the legs' energy, the battery's energy (the robot's electrical model), time, or "
        "energy + time_cost_w * time ('mix')",
    )
    time_cost_w: float | None = number(
        None, ge=0, le=MAX_TIME_COST_W, description="for objective 'mix': the price of time [W = J/s]"
    )
    connectivity: Connectivity = _CONNECTIVITY
    battery: BatterySpec | None = Field(None, description="report the battery use along the route")
    idle_power_w: float | None = _IDLE
    regen: StrictBool = _REGEN
    profile: StrictBool = Field(True, description="include the per-vertex profile")
    uncertainty: UncertaintySpec | None = _UNCERTAINTY
    robust: StrictBool = Field(
        False,
        description="with 'uncertainty': answer with the robust route, the path (of the nominal route and every "
        "sample's own) that arrives within the battery on the most samples when followed (ties: lowest p95 energy)",
    )
    confidence: float | None = number(
        None,
        gt=0,
        le=1,
        description="with 'uncertainty' and 'battery': the point of no return at this confidence, the last vertex "
        "from which the robot gets back to the start on at least this share of the samples",
    )

    @model_validator(mode="after")
    def _mix_needs_price(self):
        if self.robust and self.uncertainty is None:
            raise ValueError("'robust' needs 'uncertainty' (the samples the route must arrive on)")
        if self.confidence is not None and (self.uncertainty is None or self.battery is None):
            raise ValueError(
                "'confidence' needs 'uncertainty' and 'battery' (the point of no return at that confidence)"
            )
        if self.objective == "mix" and self.time_cost_w is None:
            raise ValueError("'time_cost_w' [W] is required with objective 'mix'")
        if self.objective != "mix" and self.time_cost_w is not None:
            raise ValueError("'time_cost_w' applies only to objective 'mix'")
        return self


class RangeRequest(_Request):
    """``POST /range``: the cells reachable from a start on a battery, one way or out and back."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "terrain": "cone_hill",
                    "start": {"row": 60, "col": 5},
                    "battery": {"capacity_wh": 0.0001},
                    "round_trip": True,
                },
                {"terrain": "cone_hill", "start": {"row": 60, "col": 5}, "objective": "time", "max_duration_s": 10},
            ],
            # a battery goes with objective "energy" (the default), max_duration_s with "time": one of the two
            "anyOf": [
                {
                    "required": ["battery"],
                    "properties": {
                        "objective": {"enum": ["energy", "battery"]},
                        "battery": {"type": "object"},
                        "max_duration_s": {"type": "null"},
                    },
                },
                {
                    "required": ["objective", "max_duration_s"],
                    "properties": {
                        "objective": {"const": "time"},
                        "max_duration_s": _NUMBER,
                        "battery": {"type": "null"},
                        "uncertainty": {"type": "null"},
                    },
                },
            ],
        },
    )

    terrain: StrictStr = _TERRAIN
    start: Point
    objective: Literal["energy", "battery", "time"] = Field(
        "energy",
        description="'energy' (or 'battery'): the cells a battery reaches by least energy (the battery's with an "
        "electrical model); 'time': the cells reached within max_duration_s by least time (an isochrone)",
    )
    battery: BatterySpec | None = Field(None, description="the budget of an energy range (required for it)")
    max_duration_s: float | None = number(
        None, gt=0, le=MAX_DURATION_S, description="the budget of a time range [s] (required for objective 'time')"
    )
    round_trip: StrictBool = Field(False, description="out and back to the start on the one budget")
    surface: SurfaceSpec | None = _SURFACE
    robot: StrictStr | None = _ROBOT
    connectivity: Connectivity = _CONNECTIVITY
    idle_power_w: float | None = _IDLE
    regen: StrictBool = _REGEN
    raster: Literal["array", "png", "geotiff"] | None = Field(
        None,
        description="also return the range as a raster: nested lists, a base64 16-bit greyscale PNG, or a "
        "base64 GeoTIFF (cost to reach, movement direction, reachable mask; the terrain's transform and CRS). "
        "For the GeoTIFF file itself send 'Accept: image/tiff'",
    )
    uncertainty: UncertaintySpec | None = _UNCERTAINTY

    @model_validator(mode="after")
    def _one_budget(self):
        if self.objective in ("energy", "battery"):
            if self.max_duration_s is not None:
                raise ValueError("'max_duration_s' applies only to objective 'time'; an energy range takes 'battery'")
            if self.battery is None:
                raise ValueError("'battery' is required with objective 'energy' (or give objective 'time' and "
                                 "'max_duration_s')")  # fmt: skip
        else:
            if self.max_duration_s is None:
                raise ValueError("'max_duration_s' [s] is required with objective 'time'")
            if self.battery is not None:
                raise ValueError("'battery' applies only to objective 'energy'; a time range takes 'max_duration_s'")
            if self.uncertainty is not None:
                raise ValueError("'uncertainty' applies to an energy range (a battery), not objective 'time'")
        return self


SERVICE_MAX_WAYPOINTS = 20
"""The most waypoints ``POST /mission`` plans: fewer than the library's :data:`hexcot.planner.mission.MAX_WAYPOINTS`
(64), so that a request's searches (one per point) stay within its time budget."""


class MissionRequest(_Request):
    """``POST /mission``: visit waypoints from a start in the best (or given) order, within a battery."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "terrain": "cone_hill",
                    "start": {"row": 60, "col": 5},
                    "waypoints": [{"row": 100, "col": 100}, {"row": 20, "col": 90}, {"row": 10, "col": 10}],
                    "return_to_start": True,
                    "battery": {"capacity_wh": 0.0002},
                }
            ]
        },
    )

    terrain: StrictStr = _TERRAIN
    start: Point
    waypoints: list[Point] = Field(min_length=1, max_length=SERVICE_MAX_WAYPOINTS, description="the points to visit")
    return_to_start: StrictBool = Field(False, description="finish back at the start")
    end: Point | None = Field(None, description="finish here instead (not with return_to_start)")
    order: Literal["best", "given"] = Field(
        "best", description=f"best: least total cost (exact up to {EXACT_MAX} waypoints); given: as listed"
    )
    priorities: list[float] | None = Field(
        None, description="per waypoint, > 0: with a battery that cannot cover all, keep the highest total"
    )
    surface: SurfaceSpec | None = _SURFACE
    robot: StrictStr | None = _ROBOT
    objective: Literal["energy", "battery", "time"] = Field(
        "energy", description="minimise the legs' energy, the battery's energy or time"
    )
    connectivity: Connectivity = _CONNECTIVITY
    battery: BatterySpec | None = Field(None, description="drop what it cannot cover; report what is left")
    idle_power_w: float | None = _IDLE
    regen: StrictBool = _REGEN
    profile: StrictBool = Field(False, description="include each leg's per-vertex profile")
    uncertainty: UncertaintySpec | None = Field(
        None,
        description="uncertain inputs: the planned tour's battery energy over the samples (each leg's path priced "
        "exactly on each sample's edge costs) and, with a battery, the probability that it completes",
    )
    confidence: float | None = number(
        None,
        gt=0,
        le=1,
        description="with 'uncertainty' and 'battery': drop waypoints until the planned tour completes on at least "
        "this share of the samples (each dropped one reported with the share that dropped it)",
    )

    @model_validator(mode="after")
    def _consistent(self):
        if self.return_to_start and self.end is not None:
            raise ValueError("give 'end' or 'return_to_start', not both")
        if self.confidence is not None and (self.uncertainty is None or self.battery is None):
            raise ValueError("'confidence' needs 'uncertainty' and 'battery' (the tour must fit on that share)")
        if self.priorities is not None:
            if len(self.priorities) != len(self.waypoints):
                raise ValueError(
                    f"'priorities' must give one number per waypoint: {len(self.priorities)} for {len(self.waypoints)}"
                )
            if not all(math.isfinite(v) and v > 0 for v in self.priorities):
                raise ValueError("'priorities' must be numbers > 0")
        return self


_DEFAULT = RobotParams()
_ROBOT_FIELDS = {
    "mass": "body mass [kg]",
    "k_l": "axial stiffness of one leg [N/m]",
    "k_r": "torsional stiffness of one leg at the hip [N m/rad]",
    "leg_length": "unloaded leg length [m]",
    "width": "distance between the left and right hip rows [m]",
    "freq": "stride frequency [Hz]",
    "body_length": "body length [m]",
    "hip_spacing": "distance between neighbouring hips along the body [m], at most body_length / 2",
}


def _limited(name: str) -> Any:
    """A field of :data:`ROBOT_LIMITS`: its bounds in the schema (minimum, maximum), checked by the costmodel's own
    :func:`~hexcot.costmodel.params.check_robot_field` (RobotParamsIn._within_limits), so that the service refuses
    a value with the CLI's words: ``'params.mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300``."""
    low, high, _ = ROBOT_LIMITS[name]
    return number(
        getattr(_DEFAULT, name),
        description=_ROBOT_FIELDS[name],
        json_schema_extra={"minimum": low, "maximum": high},
    )


class RobotParamsIn(_Request):
    """A robot's parameters (:class:`hexcot.costmodel.RobotParams`, SI units); a field left out takes the paper's
    robot's value. Rules a schema cannot state: ``hip_spacing <= body_length / 2`` and ``alpha_0 + alpha_step <
    pi/2``."""

    mass: float = _limited("mass")
    k_l: float = _limited("k_l")
    k_r: float = _limited("k_r")
    leg_length: float = _limited("leg_length")
    alpha_0: float = number(
        _DEFAULT.alpha_0, gt=-math.pi / 2, lt=math.pi / 2, description="leg angle at touchdown [rad]"
    )
    alpha_step: float = number(
        _DEFAULT.alpha_step,
        gt=0,
        lt=math.pi,
        description="angle a leg sweeps in its stance [rad]; alpha_0 + alpha_step < pi/2",
    )
    width: float = _limited("width")
    freq: float = _limited("freq")
    body_length: float = _limited("body_length")
    hip_spacing: float = _limited("hip_spacing")
    inertia: float | None = number(
        None, gt=0, description="yaw moment of inertia [kg m^2]; default (null) m (body_length^2 + width^2) / 12"
    )
    com_height: float = number(
        _DEFAULT.com_height, ge=0, le=1, description="centre of mass above the feet [m] (0: the paper's planar model)"
    )

    @field_validator(*ROBOT_LIMITS, mode="before")
    @classmethod
    def _within_limits(cls, value: Any, info: ValidationInfo) -> float:
        # the value as sent (50, not 50.0); ParameterError is a ValueError: a 422 in the costmodel's words
        return check_robot_field(str(info.field_name), value)

    def to_params(self) -> RobotParams:
        """The RobotParams (ParameterError, naming the field, for a rule between fields)."""
        return RobotParams(**self.model_dump())


class MotorIn(_Request):
    """A DC motor behind a gearbox (:class:`hexcot.costmodel.Motor`): copper losses R I^2 from the legs' torque."""

    resistance_ohm: float = number(ge=0, le=1e4, description="winding resistance R [ohm]")
    torque_constant_nm_per_a: float = number(gt=0, le=10, description="torque constant k_t [N m/A]")
    gear_ratio: float = number(1.0, gt=0, le=1e5, description="motor turns per leg turn [-]")
    gearbox_efficiency: float = number(1.0, gt=0, le=1, description="gearbox efficiency [-]")
    shared_by: Literal["leg", "tripod", "robot"] = Field(
        "robot", description="which legs share one motor: one per leg, one per tripod, one for the robot (DASH)"
    )


ProvenanceKey = Literal[
    "idle_power_w",
    "efficiency",
    "regen_efficiency",
    "motor",
    "provenance",
    "motor.resistance_ohm",
    "motor.torque_constant_nm_per_a",
    "motor.gear_ratio",
    "motor.gearbox_efficiency",
    "motor.shared_by",
]
"""The fields an electrical model's provenance may name (hexcot.costmodel.electrical.ElectricalModel.from_dict)."""


class ElectricalIn(_Request):
    """The battery's side of a robot (:class:`hexcot.costmodel.ElectricalModel`): electronics and drivetrain.
    Give the drivetrain as ``efficiency`` or as ``motor``, not both (neither: efficiency 1)."""

    idle_power_w: float = number(0.0, ge=0, le=1e4, description="drawn whenever the robot is on [W]")
    efficiency: float | None = number(None, gt=0, le=1, description="scalar drivetrain efficiency, battery to legs")
    motor: MotorIn | None = Field(None, description="a DC motor model instead of 'efficiency'")
    regen_efficiency: float | None = number(
        None, ge=0, le=1, description="share of braking work returned with regeneration (default the drivetrain's)"
    )
    provenance: dict[ProvenanceKey, StrictStr] = Field(
        default_factory=dict, description="where each value comes from: field name (motor's as motor.NAME) -> text"
    )

    def to_model(self) -> ElectricalModel:
        """The costmodel's ElectricalModel (ParameterError naming a rule between fields)."""
        return ElectricalModel.from_dict(self.model_dump(exclude_none=True))


DESCRIPTION_PATTERN = r"^[^\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]*$"


class RobotIn(_Request):
    """``POST /robots``: a robot to add (its table is built in the background)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"name": "scout-45g", "params": {"mass": 0.045, "freq": 12.0}, "description": "our scout"}]
        },
    )

    name: StrictStr = Field(
        description=f"the robot's id: {NAME_TEXT}",
        json_schema_extra={"pattern": NAME_RULE.pattern, "minLength": 1, "maxLength": 64},
    )
    params: RobotParamsIn = Field(description="RobotParams fields (SI units); left out: the paper's robot's value")
    electrical: ElectricalIn | None = Field(
        None, description="the battery's side: idle power and drivetrain (not part of the table's key)"
    )
    description: StrictStr = Field(
        "", max_length=500, pattern=DESCRIPTION_PATTERN, description="a line about the robot (no control characters)"
    )

    @field_validator("name")
    @classmethod
    def _valid_name(cls, value: str) -> str:
        if not NAME_RULE.fullmatch(value):
            shown = value if len(value) <= 40 else value[:37] + "..."
            raise ValueError(f"must be {NAME_TEXT}: {shown!r}")
        return value


# --------------------------------------------------------------------------------------------------------------
# Responses


class TableInfo(BaseModel):
    """The default COT table: model version, robot, grid axes, build date (UTC) and checksum."""

    model_version: str | None
    robot: dict | None = Field(description="the robot the table was built for (RobotParams fields, SI units)")
    grid: dict = Field(description="per axis [first, last, count]: slope_rad, mu, k_s_n_per_m")
    built_utc: str | None
    checksum: str | None


class CacheStats(BaseModel):
    """The prepared-graph cache's counters: capacity, size, hits, misses, evictions."""

    capacity: int
    size: int
    hits: int
    misses: int
    evictions: int


class Health(BaseModel):
    """``GET /health``: the service is up; its version, default table, caches, terrains and limits."""

    status: Literal["ok"]
    version: str
    table: TableInfo
    graph_cache: CacheStats = Field(
        description="the prepared-graph cache: a repeated query on one terrain with the same settings is a hit"
    )
    table_cache: TableCacheStats = Field(description="the robots' COT tables in memory and the build queue")
    terrains: dict[str, int] = Field(description="how many terrains there are of each kind")
    limits: dict[str, int | float | dict[str, str]] = Field(
        description="max_upload_bytes, max_cells, max_settled, "
        "max_raster_cells, graph_cache_size, max_concurrent_queries, "
        "max_storage_bytes, time_budget_s [s], max_build_queue, table_cache_bytes, settle_rate_cells_per_s (what "
        "the time budget is converted to cells with), rate_limits_per_client (queries, uploads, builds)"
    )


class BuildProgress(BaseModel):
    """How far a robot's COT table build has got, in grid points."""

    done: int = Field(description="grid points simulated")
    total: int = Field(description="grid points of the table (the critical inclines are refined after the last)")


class TableStateOut(BaseModel):
    """A robot's COT table's state, with the build's progress or queue place, or the reason."""

    state: Literal["queued", "building", "ready", "failed", "missing", "corrupt"] = Field(
        description="queued, building, ready (routes can be planned), failed (reason), missing (POST /robots "
        "builds it), corrupt (reason; POST /robots rebuilds it)"
    )
    progress: BuildProgress | None = Field(None, description="while building")
    queue_position: int | None = Field(None, description="while queued: 1 is next")
    reason: str | None = Field(None, description="why the build failed or the table cannot be read")


class KeyParameters(BaseModel):
    """A robot's numbers at a glance: mass [kg], leg length [m], stride frequency [Hz], nominal speed [m/s]."""

    mass_kg: float
    leg_length_m: float
    freq_hz: float
    nominal_speed_mps: float = Field(description="leg tip speed 2 f alpha_step L0 [m/s]")


class RobotOut(BaseModel):
    """A robot (``GET /robots/{robot_id}``, one of ``GET /robots``): its parameters (SI units) and its table's state."""

    id: str = Field(description="the robot's id (its name): 'robot' in /route, /range and /cot")
    name: str
    preset: bool = Field(description="a built-in robot (hexcot.costmodel.params.ROBOT_PRESETS)")
    default: bool = Field(description="the robot of a request that names none")
    description: str
    source: str = Field(description="where the numbers come from (presets)")
    params: dict = Field(
        description="RobotParams fields: mass [kg], k_l [N/m], k_r [N m/rad], leg_length [m], "
        "alpha_0 and alpha_step [rad], width [m], freq [Hz], body_length [m], hip_spacing [m], "
        "inertia [kg m^2], com_height [m] (centre of mass above the feet; 0: the paper's planar model)"
    )
    electrical: dict | None = Field(
        None,
        description="the electrical model (idle_power_w [W], efficiency or motor, provenance); left out: none, "
        "every energy is the legs' mechanical work",
    )
    key_parameters: KeyParameters
    table: TableStateOut


class RobotsOut(BaseModel):
    """``GET /robots``: every robot, the presets first, then the added ones by name."""

    data: list[RobotOut]
    count: int


class RobotAccepted(BaseModel):
    """``POST /robots``'s 202: the robot is stored and its table is queued or building."""

    id: str
    state: Literal["queued", "building"]
    status_url: str = Field(description="GET it to follow the build (also the Location header)")


class TableCacheStats(BaseModel):
    """The robots' COT table cache's counters (memory in bytes) and the build queue's."""

    budget_bytes: int = Field(description="table_cache_bytes")
    size: int = Field(description="robots' tables in memory (the default table is kept apart)")
    bytes: int
    hits: int
    loads: int = Field(description="tables read from disk")
    evictions: int
    builds: int = Field(description="tables built by this process")
    queued: int
    building: int


class SurfaceOut(BaseModel):
    """A surface preset: friction mu [-], tangential stiffness k_s [N/m], what it is and the source."""

    name: str
    mu: float
    k_s_n_per_m: float
    description: str
    source: str


class SurfacesOut(BaseModel):
    """``GET /surfaces``: the surface presets."""

    data: list[SurfaceOut]
    count: int


class CotOut(BaseModel):
    """``GET /cot``: cost of transport, climbing and speed of a robot on one incline, course and surface."""

    robot: str | None = Field(description="the robot's id (null: the default table's robot has no name)")
    slope_rad: float = Field(description="the along-path slope atan(tan(incline) cos(course)) [rad]")
    incline_rad: float = Field(description="the plane's inclination [rad] (|slope| on the fall line)")
    course_rad: float = Field(description="the course from the uphill fall line [rad] (0 up, pi down)")
    mu: float
    k_s_n_per_m: float
    feasible: bool
    reason: Literal["stalls", "slides", "tips"] | None = Field(
        description="why the nearest grid point is infeasible (null: feasible): cannot advance on the course, the "
        "feet cannot hold the robot on the plane, or a foot would lift"
    )
    crab_rad: float | None = Field(description="heading offset that holds the course [rad]; null: impassable")
    critical_incline_rad: float = Field(description="steepest incline walkable on this course and surface [rad]")
    cot: float | None = Field(description="cost of transport without regeneration [-]; null: impassable")
    cot_regen: float | None = Field(description="cost of transport with braking work credited [-]")
    coc: float | None = Field(description="cost of climbing, eq. (22) [-]; null unless climbing and feasible")
    speed_mps: float = Field(description="steady forward speed [m/s]; 0 where impassable")
    critical_slope_rad: float = Field(description="steepest climbable slope on this surface [rad]")


class CotCurveOut(BaseModel):
    """``GET /cot/curve``: COT, COC and speed against the table's slopes for one surface."""

    robot: str | None
    mu: float
    k_s_n_per_m: float
    slope_rad: list[float]
    cot: list[float | None]
    cot_regen: list[float | None]
    coc: list[float | None]
    speed_mps: list[float | None]
    critical_slope_rad: float
    optimal_climb_slope_rad: float | None


class SurfaceClass(BaseModel):
    """One entry of a terrain's class-map legend: a class id, its mu [-] and k_s [N/m], a name."""

    class_id: int
    mu: float
    k_s_n_per_m: float
    name: str | None


class Reprojection(BaseModel):
    """How a geographic (degrees) file was reprojected to a UTM (or UPS) grid."""

    from_crs: str = Field(description="the file's geographic CRS")
    to_crs: str = Field(description="the terrain's UTM (or UPS) CRS: the zone of the file's centre")
    utm_zone: str = Field(description="e.g. '16N'; 'UPS North' / 'UPS South' beyond 84 N / 80 S")
    zones_spanned: list[int] = Field(description="the UTM zones the file covers, west to east")
    resampling: Literal["nearest", "bilinear", "cubic"] = Field(description="how the heights were resampled")


class TerrainOut(BaseModel):
    """A terrain: grid shape and cell size [m], bounds [m], CRS, heights [m], surfaces and provenance."""

    id: str
    kind: Literal["bundled", "uploaded"]
    name: str | None
    shape: list[int] = Field(description="[rows, cols]")
    cell_size_m: list[float] = Field(description="[dx, dy] [m]")
    bounds_m: list[float] = Field(description="[xmin, ymin, xmax, ymax] of the outer cell edges, map coordinates [m]")
    crs: str | None = Field(
        description="the map CRS (metric), or null: local coordinates, origin at the centre of the lower-left cell"
    )
    height_range_m: list[float]
    passable_fraction: float
    has_surface_layers: bool
    surface_classes: list[SurfaceClass] | None = Field(description="the class map's legend, when the terrain has one")
    reprojection: Reprojection | None = Field(
        default=None, description="how a geographic (degrees) file was reprojected to UTM; null: the file's own grid"
    )
    source_filename: str | None = Field(description="uploaded: the client's file name")
    uploaded_utc: str | None
    sha256: str | None = Field(description="uploaded: SHA-256 of the stored .npz")
    size_bytes: int | None = Field(description="uploaded: size of the file as uploaded [bytes]")
    owner: str | None = Field(
        default=None,
        description="uploaded with a token: the uploader's id (its token hash's first 16 hex digits), who may "
        "delete it (and any admin); null for bundled terrains and anonymous uploads",
    )


class TerrainsOut(BaseModel):
    """``GET /terrains``: the bundled terrains, then the uploaded ones (oldest first)."""

    data: list[TerrainOut]
    count: int


class SurfaceUsed(BaseModel):
    """The surface a result was planned on: uniform (a preset or mu, k_s [N/m]) or the terrain's layers."""

    kind: Literal["uniform", "layers"]
    preset: str | None = None
    mu: float | None = None
    k_s_n_per_m: float | None = None


# The results' models: built from the planner's records (hexcot.planner.records), so that a field the planner
# reports is a field of the answer, with the one description; the service's own fields (terrain, robot, surface,
# settled_cells, geojson, raster) around them.


def _api_type(hint: Any, finite: bool) -> Any:
    """The response type of a record field's type: records as their models, NaN-able numbers nullable."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [_api_type(a, finite) for a in typing.get_args(hint) if a is not type(None)]
        return typing.Union[(*args, type(None))]  # built from a tuple of types
    if origin in (list, tuple):
        return list[_api_type(typing.get_args(hint)[0], finite)]  # type: ignore[misc]
    if isinstance(hint, type) and issubclass(hint, Record):
        return record_model(hint)
    if hint is float and not finite:
        return float | None
    return hint


def _record_fields(cls: type[Record]) -> dict[str, Any]:
    """name -> (type, Field) of a record's JSON keys, in order (:func:`hexcot.planner.records.json_keys`)."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if meta.get("flatten"):
            out.update(_record_fields(hints[f.name]))
            continue
        default = None if meta.get("omit_none") else ...
        out[f.name] = (
            _api_type(hints[f.name], meta.get("finite", True)),
            Field(default, description=meta["description"]),
        )
    for name in cls.DERIVED:
        getter = getattr(cls, name).fget
        doc = (getter.__doc__ or "").strip().splitlines()[0]
        out[name] = (typing.get_type_hints(getter)["return"], Field(description=doc))
    return out


_MODEL_NAMES = {
    "Vertex": "RouteVertex",
    "BatteryReport": "BatteryUseOut",
    "RouteProfile": "RouteProfile",
    "Battery": "BatteryOut",
    "RangeStart": "StartOut",
    "Farthest": "FarthestOut",
    "Dropped": "DroppedOut",
    "MissionLeg": "MissionLegOut",
    "MissionBattery": "MissionBatteryOut",
}
_MODELS: dict[type, type[BaseModel]] = {}


def record_model(
    cls: type[Record], name: str | None = None, *, before: dict | None = None, after: dict | None = None
) -> type[BaseModel]:
    """The response model of a planner record: its JSON keys (typed, described), with the service's fields
    ``before`` and ``after`` them (name -> (type, Field)). Without extras, one model per record."""
    if not before and not after and cls in _MODELS:
        return _MODELS[cls]
    fields = {**(before or {}), **_record_fields(cls), **(after or {})}
    doc = (cls.__doc__ or "").strip()
    model = create_model(name or _MODEL_NAMES.get(cls.__name__, cls.__name__ + "Out"), __doc__=doc, **fields)
    if not before and not after:
        _MODELS[cls] = model
    return model


RouteVertex = record_model(Vertex)
BatteryUseOut = record_model(BatteryReport)
RouteProfile = record_model(RouteProfileRecord)
BatteryOut = record_model(Battery)
StartOut = record_model(RangeStart)
FarthestOut = record_model(Farthest)
DroppedOut = record_model(Dropped)
MissionLegOut = record_model(MissionLeg)
MissionBatteryOut = record_model(MissionBattery)

_WHO = {
    "terrain": (str, Field(description="the terrain's id")),
    "robot": (
        str | None,
        Field(description="the robot planned for (null: the default table's robot has no name)"),
    ),
}
_SURFACE_USED = {"surface": (SurfaceUsed, Field(description="the surface planned on"))}
_SETTLED = {"settled_cells": (int, Field(description="cells the search settled (the per-query limit counts these)"))}

RouteOut = record_model(
    RouteSummary,
    "RouteOut",
    before=_WHO,
    after={
        **_SURFACE_USED,
        **_SETTLED,
        "geojson": (
            dict,
            Field(description="a GeoJSON Feature (LineString) of the route, planner.geojson.route_feature"),
        ),
        "uncertainty": (dict | None, Field(None, description="with 'uncertainty': the inputs, N and the seed")),
        "energy_quantiles_j": (
            dict | None,
            Field(None, description="with 'uncertainty': the battery energy's mean, p5, p50, p95 [J], standard errors"),
        ),
        "success_probability": (
            float | None,
            Field(None, description="with 'uncertainty' and a battery: the share of samples the battery covers"),
        ),
        "standard_error": (dict | None, Field(None, description="with 'uncertainty': Monte Carlo standard errors")),
        "robust": (
            dict | None,
            Field(
                None,
                description="with 'robust': where the route (then the robust one) came from, the paths compared, "
                "its energy quantiles and success probability followed on every sample, and the nominal route's",
            ),
        ),
        "no_return": (
            dict | None,
            Field(
                None,
                description="with 'confidence': the point of no return at that confidence and the probability of "
                "getting back from each vertex",
            ),
        ),
    },
)
"""``POST /route``'s answer: :class:`hexcot.planner.route.RouteSummary` (Route.to_dict) and the service's fields."""


class RasterOut(BaseModel):
    """A range as a raster: per-cell energy [J] or time [s] to reach, as arrays, a 16-bit PNG or a GeoTIFF."""

    format: Literal["array", "png", "geotiff"]
    shape: list[int] = Field(description="[rows, cols], row 0 at the north edge")
    energy_to_reach_j: list[list[float | None]] | None = Field(
        None,
        description="array: least energy from the start to each cell [J] (a time range: the energy along the "
        "fastest path); null outside the range",
    )
    duration_to_reach_s: list[list[float | None]] | None = Field(
        None, description="array, time ranges: least time from the start to each cell [s]; null outside the range"
    )
    geotiff_base64: str | None = Field(
        None, description="geotiff: the GeoTIFF file (as with 'Accept: image/tiff'), base64; bands in 'bands'"
    )
    bands: list[str] | None = Field(None, description="geotiff: the bands' descriptions, in order")
    png_base64: str | None = Field(
        None,
        description="png: 16-bit greyscale PNG, base64; level 0 outside the "
        "range, else energy_j = offset_j + (level - 1) * level_j",
    )
    offset_j: float | None = None
    level_j: float | None = None
    offset_s: float | None = Field(None, description="png of a time range: as offset_j, in seconds")
    level_s: float | None = Field(None, description="png of a time range: as level_j, in seconds")


RangeOut = record_model(
    RangeSummary,
    "RangeOut",
    before=_WHO,
    after={
        **_SURFACE_USED,
        **_SETTLED,
        "geojson": (
            dict,
            Field(
                description="a GeoJSON FeatureCollection: reachable area, start, farthest point "
                "(planner.geojson.range_features)"
            ),
        ),
        "raster": (RasterOut | None, Field(None, description="the range as a raster, when asked")),
        "uncertainty": (
            dict | None,
            Field(None, description="with 'uncertainty': the inputs, N, the seed, the expected area [m^2]"),
        ),
        "probability_contours": (
            dict | None,
            Field(None, description="with 'uncertainty': per level (0.5, 0.9, 0.95) a GeoJSON MultiPolygon, area"),
        ),
        "standard_error": (
            dict | None,
            Field(None, description="with 'uncertainty': the largest per-cell standard error sqrt(p (1 - p) / N)"),
        ),
    },
)
"""``POST /range``'s answer: :class:`hexcot.planner.reach.RangeSummary` (Range.to_dict) and the service's fields."""

MissionOut = record_model(
    MissionSummary,
    "MissionOut",
    before={**_WHO, **_SURFACE_USED},
    after={
        "geojson": (dict, Field(description="FeatureCollection: one LineString per leg, numbered waypoint Points")),
        "uncertainty": (
            dict | None,
            Field(None, description="with 'uncertainty': the inputs, N, the seed (and the confidence asked for)"),
        ),
        "energy_quantiles_j": (
            dict | None,
            Field(None, description="with 'uncertainty': the tour's battery energy's mean, p5, p50, p95 [J]"),
        ),
        "success_probability": (
            float | None,
            Field(None, description="with 'uncertainty' and a battery: the share of samples the tour completes on"),
        ),
        "standard_error": (dict | None, Field(None, description="with 'uncertainty': Monte Carlo standard errors")),
    },
)
"""``POST /mission``'s answer: :class:`hexcot.planner.mission.MissionSummary` (Mission.to_dict) and the service's
fields."""

SERVICE_FIELDS = {
    "RouteOut": (
        "terrain",
        "robot",
        "surface",
        "settled_cells",
        "geojson",
        "uncertainty",
        "energy_quantiles_j",
        "success_probability",
        "standard_error",
        "robust",
        "no_return",
    ),
    "RangeOut": (
        "terrain",
        "robot",
        "surface",
        "settled_cells",
        "geojson",
        "raster",
        "uncertainty",
        "probability_contours",
        "standard_error",
    ),
    "MissionOut": (
        "terrain",
        "robot",
        "surface",
        "geojson",
        "uncertainty",
        "energy_quantiles_j",
        "success_probability",
        "standard_error",
    ),
}
"""The fields the service adds to each result's to_dict() (the rest are the planner's)."""
