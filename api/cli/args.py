"""argparse pieces shared by the commands: one-line parse errors, value types that name their flag, the flag groups
of plan/range/terrain info, and the help text's conventions."""

from __future__ import annotations

import argparse
import difflib
import math
import re
import textwrap
from collections.abc import Callable
from typing import NoReturn

from .errors import EXIT_USAGE

CONVENTIONS = (
    "Coordinates are the terrain's map coordinates in metres: x east, y north (a terrain without a CRS has its "
    "origin at the centre of the lower-left cell); on a terrain with a CRS, points may be given as WGS 84 "
    "longitude,latitude in degrees instead (--start-lonlat). Slopes are inclination angles in radians, positive "
    "uphill. "
    "Energies are mechanical energy at the legs; a battery supplies capacity x --usable-fraction x "
    "--efficiency of it. "
    "Negative values need no '=': --start -1.5,2 and --start-lonlat -84.3,36.5 work."
)
EXIT_CODES = (
    "Exit status: 0 ok, 2 bad input, 3 no route / not reachable (a goal, a waypoint, the start's own cell), 1 other "
    "errors, 130 interrupted (Ctrl-C)."
)
RAW = argparse.RawDescriptionHelpFormatter  # keeps the paragraphs of para()


NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.,;:eE+\- ]*$")
"""A value that starts with '-' and is made of numbers: -1.5, -84.3,36.5 (a pair), -0.6:0.6:0.02 (an axis),
-1,2;3,4 (waypoints), -1e-3. argparse's own pattern (``^-\\d+$|^-\\d*\\.\\d+$``) knows single numbers only, so
``--start -1.5,2`` read '-1.5,2' as a flag ("expected one argument")."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: 'hexcot CMD: error: ...' and exit status 2, without the usage block; values
    like -84.3,36.5 read as values (:data:`NEGATIVE_VALUE`); an unknown flag named first, with the closest known
    one ("unknown argument --strat; did you mean --start?"), before any "required" error."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE  # no hexcot flag looks like a number
        self._positional_seen = False

    def error(self, message: str) -> NoReturn:
        """Exit with argparse's usage message and ``message`` (status 2)."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")

    def format_help(self) -> str:
        """The help text, its description built first when it is a callable."""
        if callable(self.description):  # a description built only when the help is shown
            self.description = self.description()
        return super().format_help()

    def parse_known_args(self, args=None, namespace=None):  # noqa: ANN201  # argparse's own (overloaded) return
        """argparse's parse, with the positional-argument bookkeeping reset."""
        self._positional_seen = False
        return super().parse_known_args(args, namespace)

    def _parse_optional(self, arg_string):
        """argparse's reading of one argument (None: a value or a positional), plus: an argument that looks like a
        flag but is none of this parser's is an error naming it, at once. A parser with subcommands checks only
        the arguments before its subcommand (the rest are the subcommand's)."""
        parsed = super()._parse_optional(arg_string)
        if parsed is None:
            self._positional_seen = True
            return parsed
        first = parsed[0] if isinstance(parsed, list) else parsed  # Python >= 3.12.7: a list of tuples
        if first[0] is None and not (self._subparsers is not None and self._positional_seen):
            self.error(unknown_flag(arg_string, self._option_string_actions))
        return parsed


def unknown_flag(arg: str, known) -> str:
    """'unknown argument --strat; did you mean --start?' (the suggestion from difflib, when one is close)."""
    name = arg.split("=", 1)[0]
    close = difflib.get_close_matches(name, [k for k in known if k.startswith("--")] or list(known), n=1)
    return f"unknown argument {name}" + (f"; did you mean {close[0]}?" if close else "")


def para(*paragraphs: str) -> str:
    """Help text: each paragraph filled to 79 columns, a blank line between them (for :data:`RAW`)."""
    return "\n\n".join(textwrap.fill(p, 79, break_on_hyphens=False) for p in paragraphs)


# ---- value types: each names its flag in the message -------------------------------------------------------------


def finite(flag: str, positive: bool = False) -> Callable[[str], float]:
    """A finite float (and > 0 when ``positive``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be a number: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{flag} must be finite: {text!r}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"{flag} must be > 0: {text!r}")
        return value

    return parse


def fraction(flag: str) -> Callable[[str], float]:
    """A finite float in (0, 1]."""

    def parse(text: str) -> float:
        value = finite(flag)(text)
        if not 0 < value <= 1:
            raise argparse.ArgumentTypeError(f"{flag} must be in (0, 1]: {text!r}")
        return value

    return parse


def int_in(flag: str, lo: int, hi: int) -> Callable[[str], int]:
    """An integer in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be an integer: {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{flag} must be in [{lo}, {hi}]: {text!r}")
        return value

    return parse


def pair(flag: str) -> Callable[[str], tuple[float, float]]:
    """'A,B' as two finite floats (X,Y map coordinates [m], or ROW,COL with --px)."""

    def parse(text: str) -> tuple[float, float]:
        parts = text.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            a, b = (float(p) for p in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{flag} must be two numbers X,Y [m] (ROW,COL with --px): {text!r}"
            ) from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise argparse.ArgumentTypeError(f"{flag} must be finite: {text!r}")
        return a, b

    return parse


def lonlat(flag: str) -> Callable[[str], tuple[float, float]]:
    """'LON,LAT' as two finite floats [deg], lon within [-180, 360], lat within [-90, 90]."""

    def parse(text: str) -> tuple[float, float]:
        parts = text.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            lon, lat = (float(p) for p in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be two numbers LON,LAT [deg]: {text!r}") from None
        if not (math.isfinite(lon) and math.isfinite(lat)):
            raise argparse.ArgumentTypeError(f"{flag} must be finite: {text!r}")
        if not (-180.0 <= lon <= 360.0 and -90.0 <= lat <= 90.0):
            raise argparse.ArgumentTypeError(
                f"{flag} must be a longitude in [-180, 360] and a latitude in [-90, 90] [deg]: {text!r}"
            )
        return lon, lat

    return parse


def axis(flag: str, log_ok: bool = False) -> Callable[[str], tuple[float, ...]]:
    """An axis: a comma list 'a,b,c', a range 'start:stop:step' (stop included), or 'log:start:stop:n'."""

    def parse(text: str) -> tuple[float, ...]:
        import numpy as np

        try:
            if text.startswith("log:"):
                if not log_ok:
                    raise ValueError
                lo, hi, n = text[4:].split(":")
                values = np.geomspace(float(lo), float(hi), int(n))
            elif ":" in text:
                start, stop, step = (float(v) for v in text.split(":"))
                if not step > 0:
                    raise ValueError
                values = np.arange(start, stop + step / 2, step)
            else:
                values = np.array([float(v) for v in text.split(",")])
        except ValueError:
            forms = "'a,b,c', 'start:stop:step'" + (" or 'log:start:stop:n'" if log_ok else "")
            raise argparse.ArgumentTypeError(f"{flag} must be {forms}: {text!r}") from None
        return tuple(float(v) for v in np.round(values, 12))

    return parse


# ---- flag groups of plan, range and terrain info -----------------------------------------------------------------


def add_terrain_args(p: argparse.ArgumentParser) -> None:
    """TERRAIN (a file, or a sample terrain's name), --cell-size, --z-scale, --band, --resampling, --crs,
    --classes and --legend."""
    from hexcot.planner.io import DEFAULT_RESAMPLING, RESAMPLING

    p.add_argument(
        "terrain",
        metavar="TERRAIN",
        help="terrain file: GeoTIFF (.tif), PNG heightmap (.png: needs --cell-size and --z-scale), "
        ".npy heights (needs --cell-size), .npz (hexcot's own, with optional surface layers) or ESRI "
        "ASCII grid (.asc); or the name of a sample terrain shipped with hexcot, e.g. cone_hill",
    )
    p.add_argument(
        "--cell-size",
        type=finite("--cell-size", positive=True),
        metavar="M",
        help="cell size [m], for .png and .npy files (the others carry their own)",
    )
    p.add_argument(
        "--z-scale",
        type=finite("--z-scale", positive=True),
        metavar="M",
        help="height per grey level [m] for .png; a factor on the heights for .tif (default 1)",
    )
    p.add_argument(
        "--band",
        type=int_in("--band", 1, 65535),
        metavar="N",
        help=".tif: the band of heights (1 first); required when the file has more than one band",
    )
    p.add_argument(
        "--resampling",
        choices=RESAMPLING,
        help="how a geographic (degrees) .tif or .asc is resampled onto its UTM grid: nearest keeps every "
        f"height a sample of the file (peaks exactly), bilinear smooths, cubic is smoother but may overshoot "
        f"(default {DEFAULT_RESAMPLING})",
    )
    p.add_argument(
        "--crs",
        metavar="CRS",
        help=".asc and .npy: the grid's CRS, e.g. EPSG:32616 or EPSG:4326 (degrees: reprojected to UTM) or WKT; "
        "for .asc it overrides a .prj beside the file, which is read otherwise",
    )
    p.add_argument(
        "--classes",
        metavar="FILE.tif",
        help="with --legend, for a .tif or .asc: a GeoTIFF of integer surface classes on the terrain's own grid "
        "(same shape, transform and CRS); cells where it has no data are impassable",
    )
    p.add_argument(
        "--legend",
        metavar="FILE.json",
        help='with --classes: the classes\' surfaces, {"<class>": {"mu": .., "k_s": .. [N/m], "name": ..}}; with '
        '--samples, mu and k_s may be distributions: {"mean": .., "sd": .., "min": .., "max": ..}, '
        '{"uniform": [lo, hi]} or a list of samples (their means otherwise)',
    )


def add_point_args(p: argparse.ArgumentParser, goal: bool) -> None:
    """--start or --start-lonlat (and --goal or --goal-lonlat when ``goal``), --px."""
    for what in ("start", "goal") if goal else ("start",):
        group = p.add_mutually_exclusive_group(required=True)
        help = f"{what} point: map coordinates x (east), y (north) [m]; ROW,COL with --px"
        group.add_argument(f"--{what}", type=pair(f"--{what}"), metavar="X,Y", help=help)
        group.add_argument(
            f"--{what}-lonlat",
            type=lonlat(f"--{what}-lonlat"),
            metavar="LON,LAT",
            help=f"{what} point as WGS 84 longitude, latitude [deg], on a terrain with a CRS (e.g. "
            f"--{what}-lonlat -84.3,36.5)",
        )
    p.add_argument(
        "--px",
        action="store_true",
        help="read the points as grid indices ROW,COL instead (row first; row 0 is the top, northern, "
        "row of the raster, col 0 the western column)",
    )


def add_cost_args(p: argparse.ArgumentParser, battery_required: bool, battery_help: str | None = None) -> None:
    """--surface or --mu/--ks, --connectivity, --regen, and the battery's --battery-wh (``battery_help`` after
    "battery capacity [Wh]"), --usable-fraction, --efficiency."""
    from hexcot.costmodel.params import SURFACES

    names = ", ".join(f"{n} (mu {s.surface.mu:g}, k_s {s.surface.k_s:g})" for n, s in SURFACES.items())
    p.add_argument(
        "--surface",
        metavar="NAME|FILE.json",
        help=f'one surface for every cell: {names}; or a FILE.json {{"mu": .., "k_s": ..}}, each a number or '
        'a distribution ({"mean": .., "sd": ..}, {"uniform": [lo, hi]}, a list) sampled with --samples (its mean '
        "otherwise). Default: the terrain's own surface layers, or the paper's contact where it has none",
    )
    p.add_argument(
        "--mu",
        type=finite("--mu", positive=True),
        help="with --ks instead of --surface: friction coefficient, within the COT table's range",
    )
    p.add_argument(
        "--ks",
        type=finite("--ks", positive=True),
        help="with --mu: surface tangential stiffness k_s [N/m], within the COT table's range",
    )
    p.add_argument(
        "--connectivity",
        type=int,
        choices=(4, 8, 16, 32),
        help="moves per cell: 4, 8, 16 or 32 neighbours (default: the planner's, 16)",
    )
    p.add_argument(
        "--regen",
        action="store_true",
        help="credit braking work on descents (default: none, a battery that takes no energy back)",
    )
    p.add_argument(
        "--battery-wh",
        type=finite("--battery-wh", positive=True),
        required=battery_required,
        metavar="WH",
        help="battery capacity [Wh]"
        + (
            battery_help
            if battery_help is not None
            else (
                "" if battery_required else ": report the fraction used, where it runs out and the point of no return"
            )
        ),
    )
    p.add_argument(
        "--usable-fraction",
        type=fraction("--usable-fraction"),
        metavar="F",
        help="share of the capacity that may be drawn, in (0, 1] (default 1.0)",
    )
    p.add_argument(
        "--efficiency",
        type=fraction("--efficiency"),
        metavar="ETA",
        help="drivetrain efficiency, battery to legs, in (0, 1] (default 1.0, as in the paper: "
        "the battery's figures are then mechanical energy at the legs); for a robot without an electrical model",
    )
    p.add_argument(
        "--idle-power-w",
        type=finite("--idle-power-w", positive=False),
        metavar="W",
        help="the electronics' power [W], drawn whenever the robot is on: overrides the robot's electrical "
        "model's (a model of only that when it has none); the battery then pays it for every second walked",
    )


def add_output_args(p: argparse.ArgumentParser) -> None:
    """--geojson, --plot, --json."""
    p.add_argument(
        "--geojson",
        metavar="OUT",
        help="also write a GeoJSON file (lon/lat when the terrain has a CRS, else map metres), atomically",
    )
    p.add_argument("--plot", metavar="OUT.png", help="also draw a map over the hillshaded terrain (PNG), atomically")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")


def add_uncertainty_args(p: argparse.ArgumentParser, *, route: bool) -> None:
    """The Monte Carlo flags of range and plan (planner.uncertainty): --samples, --seed, the spreads, --levels."""
    g = p.add_argument_group(
        "uncertain inputs (Monte Carlo: N exact searches, one per sample of the inputs)",
    )
    g.add_argument(
        "--samples",
        type=int_in("--samples", 1, 4096),
        metavar="N",
        help="draw N samples of the uncertain inputs below and search each exactly: "
        + (
            "the distribution of the route's battery energy and the probability that --battery-wh covers it"
            if route
            else "per cell the probability of reaching it (with --return: and returning)"
        ),
    )
    g.add_argument("--seed", type=int_in("--seed", 0, 2**32 - 1), default=0, metavar="S", help="the samples' seed (0)")
    g.add_argument(
        "--mu-sd",
        type=finite("--mu-sd"),
        metavar="ABS",
        help="the surface's friction coefficient: a normal of this standard deviation around --mu (or --surface's), "
        "cut to the COT table's mu axis",
    )
    g.add_argument(
        "--ks-sd",
        type=finite("--ks-sd"),
        metavar="REL",
        help="the surface's stiffness k_s: a normal of this relative standard deviation, cut to the table's k_s axis",
    )
    g.add_argument(
        "--capacity-sd",
        type=finite("--capacity-sd"),
        metavar="REL",
        help="the battery's capacity: a normal of this relative standard deviation (at most 1/3), cut at +-3 sd",
    )
    g.add_argument(
        "--idle-power-sd",
        type=finite("--idle-power-sd"),
        metavar="ABS",
        help="the electronics' idle power: a normal of this standard deviation [W] around the model's (or "
        "--idle-power-w), cut at 0",
    )
    g.add_argument(
        "--efficiency-sd",
        type=finite("--efficiency-sd"),
        metavar="ABS",
        help="the drivetrain efficiency: a normal of this standard deviation around the model's, cut to (0, 1]",
    )
    g.add_argument(
        "--calibration",
        metavar="CAL.json",
        help="the JSON of hexcot calibrate --json: the robot's electrical model becomes the calibrated one, and its "
        "fitted parameters (idle power, efficiency or a motor's resistance and gearbox efficiency) are drawn from "
        "normals of their values and sds, jointly with the fit's correlations",
    )
    g.add_argument(
        "--classes-vary",
        choices=("independently", "together"),
        help='with --legend distributions of mu or k_s (e.g. "mu": {"mean": 0.5, "sd": 0.05}): whether the '
        "classes vary independently (the default) or together (one draw for all: a wet day makes every surface "
        "slippery)",
    )
    if not route:
        g.add_argument(
            "--levels",
            metavar="P,P,..",
            help="the probability levels of the contours (default 0.5,0.9,0.95)",
        )
