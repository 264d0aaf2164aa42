"""The ``hexcot`` command line: thin argument parsing over costmodel and planner.

Every subcommand prints a readable summary or, with ``--json``, one JSON object. Errors are one line,
``hexcot CMD: error: ...``, naming the flag; no traceback reaches the user. Exit status: 0 ok, 2 bad input,
3 no route / not reachable (a goal, a mission's waypoint or end, an impassable start: the message gives the
planner's reason), 1 other errors (I/O, the service failing to start), 130 interrupted.

Bad input is a :class:`~hexcot.costmodel.errors.HexcotError` (the CLI's own :class:`CliError` is one); any other
exception is a bug in hexcot, reported in one line as ``hexcot CMD: internal error, please report: TYPE: MESSAGE``
with exit status 1 (set ``HEXCOT_DEBUG=1`` to get the traceback instead).

The commands live one family to a module: :mod:`.model` (sim, reproduce, table build, cot), :mod:`.plan` (plan,
range, terrain info), :mod:`.robots` (robot list/show/add/remove/build, and the --robot flags), :mod:`.study` (design
studies), :mod:`.calibrate` (the electrical model fitted to logged runs) and :mod:`.serve`;
:mod:`.args` holds the shared argparse types and flag groups, and :mod:`.format` the printing.
"""

from __future__ import annotations

import argparse
import os
import sys

from hexcot.costmodel.errors import HexcotError

from .args import CONVENTIONS, EXIT_CODES, RAW, Parser, para
from .calibrate import add_calibrate_command
from .errors import EXIT_INTERRUPTED, EXIT_NO_ROUTE, EXIT_OK, EXIT_OTHER, EXIT_USAGE, CliError
from .mission import add_mission_command
from .model import add_model_commands
from .plan import add_planner_commands
from .robots import add_robot_commands
from .serve import add_serve_command
from .study import add_study_command
from .tokens import add_token_command

__all__ = ["main", "build_parser", "CliError", "EXIT_OK", "EXIT_OTHER", "EXIT_USAGE", "EXIT_NO_ROUTE"]

DEBUG_ENV = "HEXCOT_DEBUG"  # =1: let an internal error's traceback through


class _Version(argparse.Action):
    """``--version``: 'hexcot X.Y.Z', the installed package's version (read only when asked: it costs ~20 ms)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        import hexcot

        print(f"hexcot {hexcot.__version__}")  # on stdout, as argparse's own version action
        parser.exit(EXIT_OK)


def build_parser() -> argparse.ArgumentParser:
    """The ``hexcot`` parser: one subcommand per action, each with ``func`` set to the function that runs it."""
    parser = Parser(
        prog="hexcot",
        formatter_class=RAW,
        description=para(
            "Energy-aware route planning for small hexapedal robots (Zarrouk & Fearing's "
            "cost-of-transport model). SI units; slopes are inclination angles in radians, positive "
            "uphill."
        ),
        epilog=para(
            "Planning: 'hexcot plan' finds a route, 'hexcot range' what a battery reaches, 'hexcot terrain "
            "info' describes a terrain file, 'hexcot study' runs a design study over robot variants, 'hexcot serve' "
            "runs the HTTP service. " + CONVENTIONS,
            EXIT_CODES,
            "Run 'hexcot COMMAND --help' for a command's flags.",
        ),
    )
    parser.add_argument("--version", action=_Version, help="print hexcot's version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    add_model_commands(sub)
    add_planner_commands(sub)
    add_robot_commands(sub)
    add_mission_command(sub)
    add_study_command(sub)
    add_calibrate_command(sub)
    add_serve_command(sub)
    add_token_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``hexcot`` command; returns the exit status (0 ok, 2 bad input, 3 no route, 1 other errors)."""
    args = build_parser().parse_args(argv)
    name = " ".join(
        v
        for v in (args.command, *(getattr(args, f"{k}_command", None) for k in ("table", "terrain", "robot", "token")))
        if v
    )

    def fail(msg: str, status: int, kind: str = "error") -> int:
        print(f"hexcot {name}: {kind}: {' '.join(str(msg).split())}", file=sys.stderr)
        return status

    try:
        return args.func(args)
    except HexcotError as exc:  # bad input, CliError included
        errors = sys.modules.get("hexcot.planner.errors")  # loaded whenever a planner error can exist
        reason = getattr(exc, "reason", None)  # NoRouteError's, or a MissionError's unreachable waypoint
        if errors is not None and isinstance(exc, errors.PlannerError) and reason is not None:
            return fail(f"{exc} (reason: {reason})", EXIT_NO_ROUTE)
        return fail(str(exc), EXIT_USAGE)
    except BrokenPipeError:  # the reader went away (hexcot ... | head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OTHER
    except OSError as exc:
        return fail(f"{exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), EXIT_OTHER)
    except KeyboardInterrupt:
        return fail("interrupted", EXIT_INTERRUPTED)
    except Exception as exc:  # a bug in hexcot, not bad input: one line asking for a report, unless debugging
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        return fail(f"{type(exc).__name__}: {exc}", EXIT_OTHER, kind="internal error, please report")
