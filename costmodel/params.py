"""Robot and surface parameters of the sliding-spring-leg model (Zarrouk & Fearing, Sec. II.D), in SI units.

The classes only hold and validate values; the equations live in :mod:`costmodel.rigid` and
:mod:`costmodel.compliant`. Conventions (also in docs/model.md):

* Body frame: x forward, y to the left, z up; the slope rises along world x.
* Leg numbering as in the paper's Fig. 1: odd legs on the left, even on the right, 1-2 front, 3-4 middle,
  5-6 back. Left tripod LT = legs 1, 4, 5; right tripod RT = legs 2, 3, 6.
* Leg angle alpha [rad] is measured from the outward lateral direction, positive *backward*, so a stance leg
  sweeps from ``alpha_0`` (= -pi/6, pointing forward) to ``alpha_0 + alpha_step`` (= +pi/6) at the constant rate
  ``leg_rate = 2 f_c alpha_step``: each tripod is in stance for half a cycle.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from .electrical import ElectricalModel, Motor
from .errors import ParameterError
from .util import check_number

G = 9.81
"""Gravitational acceleration [m/s^2]."""


def _check_positive(obj, names):
    for name in names:
        check_number(name, getattr(obj, name), error=ParameterError, gt=0)


ROBOT_LIMITS: dict[str, tuple[float, float, str]] = {
    "mass": (1e-3, 5.0, "kg"),
    "k_l": (1e-2, 1e7, "N/m"),
    "k_r": (1e-6, 1e3, "N m/rad"),
    "leg_length": (1e-3, 0.5, "m"),
    "width": (1e-3, 1.0, "m"),
    "body_length": (2e-3, 1.0, "m"),  # twice hip_spacing's least: the hips lie on the body
    "hip_spacing": (1e-3, 0.5, "m"),
    "freq": (0.1, 100.0, "Hz"),
}
"""(lowest, highest, unit) of the robot parameters: the SSL model is one of small (centimetre- to decimetre-scale)
legged robots; beyond the upper bounds a value is a typo (grams for kilograms, mm for m) rather than a design, and
below the lower ones no robot (a mass of 1e-300 kg divides to infinity in the simulator). Chosen wide (the paper's
robot is 30 g, 2 cm legs, 10 Hz, k_l 100 N/m, k_r 0.008 N m/rad; the stiff-limit studies use 1000x its springs;
at every lower bound the simulator still runs), see docs/model.md item 20."""


def check_robot_field(name: str, value) -> float:
    """``value`` of the :data:`ROBOT_LIMITS` field ``name`` as a float, or ParameterError naming the field, the
    rule and the value: ``'mass' must be finite and >= 0.001 and <= 5 [kg]: 1e-300``. The one check of these
    fields, for RobotParams and the service's schema alike."""
    low, high, unit = ROBOT_LIMITS[name]
    return check_number(name, value, error=ParameterError, ge=low, le=high, unit=unit)


@dataclass(frozen=True)
class RobotParams:
    """A hexapod of the SSL model. Defaults are the paper's (Sec. II.D), plus the geometry it leaves unstated.

    Parameters
    ----------
    mass : Body mass m. [kg]
    k_l : Axial stiffness of one leg. [N/m]
    k_r : Torsional stiffness of one leg at the hip. [N m/rad]
    leg_length : Unloaded leg length L0. [m]
    alpha_0 : Leg angle at touchdown. [rad]
    alpha_step : Angle swept by a leg during its stance. [rad]
    width : Lateral distance between the left and right hip rows, the paper's w. [m]
        (The paper gives w = 0.04 m without saying what it measures; we take it as the hip track width.)
    freq : Cycle (stride) frequency f_c; one cycle is two steps, LT then RT. [Hz]
    body_length : Length of the rectangular body, for the inertia and the hip positions. [m]
        (Not in the paper: chosen, see docs/model.md.)
    hip_spacing : Longitudinal distance between front and middle (and middle and back) hips. [m]
        (Not in the paper: chosen, see docs/model.md.)
    inertia : Yaw moment of inertia I about the centre of mass. [kg m^2]
        Defaults to a uniform rectangle, m (body_length^2 + width^2) / 12 (not in the paper).
    com_height : Height of the centre of mass above the feet' plane, for the load transfer between the feet on a
        slope (pitch and roll moments of the weight). [m] (Not in the paper, whose model is planar: chosen as
        0.01 m, half the leg length, for a sprawled centimetre-scale hexapod; 0 gives the paper's equal load
        split, :data:`PAPER_MODE`. See docs/model.md.)
    """

    mass: float = 0.03
    k_l: float = 100.0
    k_r: float = 0.008
    leg_length: float = 0.02
    alpha_0: float = -math.pi / 6
    alpha_step: float = math.pi / 3
    width: float = 0.04
    freq: float = 10.0
    body_length: float = 0.10
    hip_spacing: float = 0.04
    inertia: float | None = field(default=None)
    com_height: float = 0.01

    def __post_init__(self):
        for name in ROBOT_LIMITS:
            check_robot_field(name, getattr(self, name))
        _check_positive(self, ["alpha_step"])
        if 2 * self.hip_spacing > self.body_length:
            raise ParameterError(
                "'hip_spacing' must be <= body_length / 2 so that the front and back hips lie on the body: "
                f"{self.hip_spacing!r} with body_length {self.body_length!r} [m]"
            )
        a0 = check_number("alpha_0", self.alpha_0, error=ParameterError)
        if not (-math.pi / 2 < a0 and a0 + self.alpha_step < math.pi / 2):
            raise ParameterError(
                "'alpha_0' and 'alpha_0 + alpha_step' must lie in (-pi/2, pi/2) so a leg stays on its side: "
                f"{a0!r}, {a0 + self.alpha_step!r}"
            )
        if self.inertia is None:
            object.__setattr__(self, "inertia", self.mass * (self.body_length**2 + self.width**2) / 12.0)
        else:
            _check_positive(self, ["inertia"])
        check_number("com_height", self.com_height, error=ParameterError, ge=0, le=1, unit="m")

    # Derived kinematics (eq. 2, and our reading of eq. 3; see docs/model.md).
    @property
    def leg_rate(self) -> float:
        """Angular speed of a stance leg about its hip, 2 f_c alpha_step. [rad/s]"""
        return 2.0 * self.freq * self.alpha_step

    @property
    def step_time(self) -> float:
        """Duration of one step (one tripod's stance), 1 / (2 f_c). [s]"""
        return 0.5 / self.freq

    @property
    def step_length(self) -> float:
        """Nominal step length L_step = 2 L0 sin(alpha_step / 2), eq. (2). [m]"""
        return 2.0 * self.leg_length * math.sin(self.alpha_step / 2.0)

    @property
    def nominal_speed(self) -> float:
        """Tip speed of a leg relative to the body, leg_rate * L0 = 2 f_c alpha_step L0. [m/s]

        The paper's eq. (3) prints 4 f_c alpha_step L0 (0.84 m/s for its robot), which does not fit its own
        ~0.4 m/s; with each tripod in stance for half a cycle the legs turn at 2 f_c alpha_step, giving 0.42 m/s.
        """
        return self.leg_rate * self.leg_length

    def to_dict(self) -> dict:
        """The parameters as a dict (JSON-able)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RobotParams:
        """Parameters from :meth:`to_dict`'s dict (unknown keys refused, the inertia re-derived unless given)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(f"unknown robot parameter(s) {unknown}; valid: {sorted(known)}")
        return cls(**data)

    def replace(self, **changes: Any) -> RobotParams:
        """A copy with some fields changed; the inertia is re-derived unless given."""
        if "inertia" not in changes:
            changes["inertia"] = None
        return replace(self, **changes)

    def stiffened(self, factor: float) -> RobotParams:
        """The same robot with both leg springs ``factor`` times stiffer (for the stiff-limit comparison)."""
        return replace(self, k_l=self.k_l * factor, k_r=self.k_r * factor)


@dataclass(frozen=True)
class Surface:
    """Ground contact: Coulomb friction coefficient mu (static = kinetic, as in the paper) and the surface's
    linear tangential stiffness k_s (Sec. V.A, eq. 25). [-], [N/m]"""

    mu: float = 0.5
    k_s: float = 100.0

    def __post_init__(self):
        _check_positive(self, ["mu", "k_s"])

    def to_dict(self) -> dict:
        """The surface as a dict."""
        return asdict(self)


@dataclass(frozen=True)
class SurfacePreset:
    """A named ground type: its :class:`Surface` and where the numbers come from."""

    name: str
    surface: Surface
    description: str
    source: str

    def to_dict(self) -> dict:
        """The preset as a dict."""
        return {
            "name": self.name,
            "mu": self.surface.mu,
            "k_s_n_per_m": self.surface.k_s,
            "description": self.description,
            "source": self.source,
        }


# Friction coefficients of small plastic/rubber-tipped feet and the surface's tangential stiffness are not
# measured in the paper beyond its defaults; the other values are order-of-magnitude choices within the COT
# table's range (mu 0.1..1.2, k_s 20..1e5 N/m), stated as assumed.
SURFACES: dict[str, SurfacePreset] = {
    p.name: p
    for p in (
        SurfacePreset(
            "paper", Surface(0.5, 100.0), "the paper's default contact (Sec. II.D)", "Zarrouk & Fearing, Sec. II.D"
        ),
        SurfacePreset("concrete", Surface(0.8, 1e5), "dry concrete or rock: stiff, high friction", "assumed"),
        SurfacePreset(
            "grass",
            Surface(0.5, 100.0),
            "short grass: compliant (a Winkler-like foundation, Sec. V.A), moderate friction",
            "assumed",
        ),
        SurfacePreset("gravel", Surface(0.45, 2e3), "loose gravel: fairly stiff, lower friction", "assumed"),
        SurfacePreset("sand", Surface(0.4, 300.0), "dry sand: soft, low friction", "assumed"),
        SurfacePreset("ice", Surface(0.1, 1e5), "ice or wet polished stone: stiff, very low friction", "assumed"),
    )
}
"""Named surfaces for the planner's front ends (``--surface NAME``, ``GET /surfaces``)."""


def surface_preset(name: str) -> Surface:
    """The named surface; an unknown name raises ParameterError listing the valid ones."""
    try:
        return SURFACES[name].surface
    except (KeyError, TypeError):
        raise ParameterError(f"unknown surface {name!r}; valid: {sorted(SURFACES)}") from None


PAPER_MODE = {"com_height": 0.0}
"""The fields that make a robot the paper's planar model: no load transfer between the feet (the paper's
1/4, 1/2, 1/4 split on any slope). ``RobotParams(**PAPER_MODE)`` is the robot ``hexcot reproduce`` uses."""


@dataclass(frozen=True)
class RobotPreset:
    """A named robot: its :class:`RobotParams` and where the numbers come from."""

    name: str
    params: RobotParams
    description: str
    source: str
    electrical: ElectricalModel | None = None


PAPER_30G_DC = ElectricalModel(
    idle_power_w=0.1,
    motor=Motor(
        resistance_ohm=4.0, torque_constant_nm_per_a=1.0e-3, gear_ratio=40.0, gearbox_efficiency=0.7, shared_by="robot"
    ),
    provenance=(
        ("idle_power_w", "assumed: a microcontroller, an IMU and a low-power radio on a 3.7 V cell"),
        ("motor.resistance_ohm", "assumed: a 6-7 mm coreless DC motor's terminal resistance (2-10 ohm)"),
        ("motor.torque_constant_nm_per_a", "assumed: the same motor class (0.5-1.5 mN m/A)"),
        ("motor.gear_ratio", "assumed: chosen so the motor turns near half its no-load speed at 10 Hz strides"),
        ("motor.gearbox_efficiency", "assumed: a small spur gearbox of two stages and the crank linkage"),
        ("motor.shared_by", "one motor for all six legs, as on DASH-like robots (Birkmeyer et al. 2009)"),
    ),
)
"""The electrical side of the ``paper-30g-dc`` preset: assumed values of the right order for a 30 g robot, not a
measured robot's (calibrate your own with ``hexcot calibrate``)."""

ROBOT_PRESETS: dict[str, RobotPreset] = {
    p.name: p
    for p in (
        RobotPreset(
            "paper-30g",
            RobotParams(),
            "the paper's 30 g hexapod: 2 cm legs, 10 Hz, tripod gait",
            "Zarrouk & Fearing, Sec. II.D (geometry the paper leaves unstated: docs/model.md)",
        ),
        RobotPreset(
            "heavy-60g",
            RobotParams(mass=0.06, k_l=200.0, k_r=0.016, leg_length=0.03, freq=8.0),
            "a heavier robot of the same family: twice the mass, 3 cm legs, 8 Hz",
            "assumed, not a measured robot: the paper's robot with twice the mass and leg springs scaled with it "
            "(the same k/m, so the same spring-mass frequencies), legs 1.5x longer and a lower stride frequency, "
            "as a larger motor turns slower; body, hips and leg angles as the paper's",
        ),
        RobotPreset(
            "paper-30g-dc",
            RobotParams(),
            "the paper's 30 g hexapod with a battery's side: one DC motor for all legs, 0.1 W of electronics",
            "mechanics: Zarrouk & Fearing (as paper-30g, the same table); electrical model assumed, each value's "
            "provenance in its 'electrical.provenance'",
            PAPER_30G_DC,
        ),
    )
}
"""Named robot presets (``--robot NAME``, ``GET /robots``). Only ``paper-30g`` ships with its COT table; the
others' tables are built on first use (:mod:`hexcot.costmodel.catalog`)."""

ROBOTS: dict[str, RobotParams] = {name: p.params for name, p in ROBOT_PRESETS.items()}
"""The presets' parameters by name."""


def robot_preset(name: str) -> RobotParams:
    """The named robot preset; an unknown name raises ParameterError listing the valid ones."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown robot {name!r}; valid: {sorted(ROBOTS)}") from None


def normal_loads(robot: RobotParams, slope: float) -> tuple[float, float, float]:
    """Normal force on the three stance feet (outer, centre, outer). [N]

    The load m g cos(lambda) is split 1/4, 1/2, 1/4: the weight is shared equally by the left and right sides and
    the tripod's centre leg is alone on its side (Sec. II.B).
    """
    n = robot.mass * G * math.cos(slope)
    return 0.25 * n, 0.5 * n, 0.25 * n


REASONS = ("stalls", "slides", "tips")
"""Why a run is infeasible (``SteadyState.reason``): ``"stalls"``, it cannot advance on its course (stalled,
runaway downhill, no steady state, or a crab angle beyond the limit); ``"slides"``, its feet cannot hold it on the
plane at all (the static friction limit, tan(incline) > mu, found by simulating a standing tripod); ``"tips"``, a
stance foot's normal load would be negative."""
