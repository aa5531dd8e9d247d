"""The ``bigfoot`` command line.

The library works in SI units; the command line speaks the paper's units (pulse lengths and areas
in ms, angles in degrees, durations in s). Usage errors print one line ``bigfoot: error: ...`` to
stderr and exit with status 2.

Other installed packages add sub-commands through the entry-point group `PLUGIN_GROUP`
(``bigfoot evaluate`` comes from ``bigfoot_agents`` this way); see `_add_plugins`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points

from bigfoot_gym import __version__
from bigfoot_gym.actuation import paper
from bigfoot_gym.analysis.executor import add_executor_options
from bigfoot_gym.argtypes import integer, real
from bigfoot_gym.model.params import PROFILE_NAMES, PROFILES, BigFootParams

PROG = "bigfoot"
EXIT_USAGE = 2
EXIT_UNAVAILABLE = 1
#: Entry-point group of the plug-in sub-commands: ``NAME = "module:function"``, where
#: ``function(subparsers)`` adds the sub-command NAME to the command line's sub-parsers.
PLUGIN_GROUP = "bigfoot_gym.commands"


class _UsageError(Exception):
    """A command-line argument is missing or invalid."""


class _PluginError(Exception):
    """A plug-in sub-command that was asked for could not be loaded."""


class _Parser(argparse.ArgumentParser):
    """Argument parser that raises :class:`_UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Raise the parse error for :func:`main` to report on one line."""
        raise _UsageError(message)


def _cmd_params(args: argparse.Namespace) -> int:
    """Print the model parameters of a profile (SI units) as a table or as JSON.

    A field whose value the profile sets differently from the paper's carries the note of
    where that value comes from (``profile_note``; None for the paper's values).
    """
    notes = {k: note for k, (_, note) in PROFILES[args.profile].items()}
    rows = BigFootParams.describe(BigFootParams.profile(args.profile))
    for row in rows:
        row["profile_note"] = notes.get(row["name"])
    if args.json:
        # JSON has no infinity: an ideal limit (coil_cutoff_hz = inf) is written "inf"
        print(json.dumps([_finite_json(row) for row in rows], indent=2, allow_nan=False))
        return 0
    table = [("name", "value", "unit", "range / allowed", "provenance", "description")]
    for row in rows:
        if row["allowed"] is None:
            value = f"{row['value']:.6g}"
            opening = "(" if row["positive"] else "["
            admissible = f"{opening}{row['min']:.6g}, {row['max']:.6g}]"
        else:
            value = row["value"]
            admissible = " | ".join(row["allowed"])
        provenance = row["provenance"] if row["profile_note"] is None else args.profile
        table.append((row["name"], value, row["unit"], admissible, provenance, row["doc"]))
    widths = [max(len(line[i]) for line in table) for i in range(len(table[0]) - 1)]
    for line in table:
        cells = [cell.ljust(width) for cell, width in zip(line[:-1], widths)]
        print("  ".join([*cells, line[-1]]))
    if notes:
        print(f"\nprofile {args.profile!r}: the values that differ from the paper's profile")
        for name, note in notes.items():
            print(f"  {name}: {note}")
    return 0


def _finite_json(row: dict) -> dict:
    """The row with every infinite float written as the string "inf" (or "-inf")."""
    return {
        k: (("inf" if v > 0 else "-inf") if isinstance(v, float) and math.isinf(v) else v)
        for k, v in row.items()
    }


def _add_profile_option(p: argparse.ArgumentParser) -> None:
    """``--profile``: the model profile (`BigFootParams.profile`)."""
    p.add_argument(
        "--profile",
        choices=list(PROFILE_NAMES),
        default="paper",
        help="model profile: paper (the paper's model as calibrated: no slip, ideal pulses) or "
        "prototype (the lab's hardware: coils with a 5 Hz cut-off, lab-fixed field; "
        "`bigfoot params --profile prototype` lists it) (default: %(default)s)",
    )


# --------------------------------------------------------------------------------------------
# Simulator hook: the ``simulate`` command is carried out by bigfoot_gym.analysis.walk.run.
# It receives the parsed arguments in the command line's units (ms, degrees, s) and converts them
# to SI itself; it returns an exit status (or None for success). It is imported only here, after
# the arguments have been validated, so that usage errors never need the simulator.
# --------------------------------------------------------------------------------------------
def _cmd_simulate(args: argparse.Namespace) -> int:
    """Run the ``simulate`` command through ``bigfoot_gym.analysis.walk.run``."""
    try:
        from bigfoot_gym.analysis.walk import run
    except ModuleNotFoundError as err:
        print(f"{PROG}: error: the simulator could not be imported ({err})", file=sys.stderr)
        return EXIT_UNAVAILABLE
    status = run(args)
    return 0 if status is None else int(status)


def _cmd_sweep(args: argparse.Namespace) -> int:
    """Run the ``sweep`` command through ``bigfoot_gym.analysis.sweep_cli.run``."""
    from bigfoot_gym.analysis.sweep_cli import run

    status = run(args)
    return 0 if status is None else int(status)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    """Run the ``calibrate`` command through ``bigfoot_gym.analysis.calibrate.run``."""
    from bigfoot_gym.analysis.calibrate import run

    return int(run(args) or 0)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the ``reproduce`` command through ``bigfoot_gym.analysis.reproduce.run``."""
    from bigfoot_gym.analysis.reproduce import run

    return int(run(args) or 0)


def _ms_set(values) -> str:
    """``(5.0, 22.5)`` -> ``"{5, 22.5}"``."""
    return "{" + ", ".join(f"{v:g}" for v in values) + "}"


def _add_pulse_options(p: argparse.ArgumentParser, *, pulse_length, pulse_area) -> None:
    """The options shared by ``simulate`` and ``sweep`` (paper units)."""
    grid = " (default: the paper's grid)" if pulse_length is None else " (default: %(default)s)"
    p.add_argument(
        "--scheme",
        choices=list(paper.SCHEMES),
        default="heel-strike",
        help="pulse scheme: heel-strike starts a pulse at each heel strike; constant-pulse-wave "
        "is the open-loop square wave with off time --t-off (default: %(default)s)",
    )
    p.add_argument(
        "--phi-m",
        type=real("deg", max_abs=90.0),
        default=paper.PHI_M_DEG,
        metavar="DEG",
        help="field elevation phi_m in degrees, |phi_m| <= 90 (default: %(default)s)",
    )
    p.add_argument(
        "--psi-m",
        type=real("deg", max_abs=180.0),
        default=paper.PSI_M_DEG,
        metavar="DEG",
        help="field azimuth psi_m in degrees, |psi_m| <= 180 (default: %(default)s)",
    )
    p.add_argument(
        "--pulse-length",
        type=real("ms", positive=True),
        default=pulse_length,
        metavar="MS",
        help="pulse length P_L in ms, > 0" + grid,
    )
    p.add_argument(
        "--pulse-area",
        type=real("ms", positive=True),
        default=pulse_area,
        metavar="MS",
        help="pulse area P_Area = P_L * P_m in ms, > 0" + grid,
    )
    p.add_argument(
        "--t-off",
        type=real("ms", max_abs=10000.0),
        default=paper.T_OFF_MS,
        metavar="MS",
        help="off time between pulses of the constant pulse wave in ms, >= 0 "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--warmup-pulse-length",
        type=real("ms", positive=True),
        default=None,
        metavar="MS",
        help="start from a heel-strike gait with this pulse length (same area) walked from rest "
        "for --warmup-duration, instead of from rest (continuation)",
    )
    p.add_argument(
        "--warmup-duration",
        type=real("s", positive=True),
        default=5.0,
        metavar="S",
        help="duration of the warm-up walk in s (default: %(default)s)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")


# --------------------------------------------------------------------------------------------
# Plug-in hook: sub-commands of other packages, found through the entry points of PLUGIN_GROUP.
# A plug-in is imported only when its command is asked for, or for the overview of --help; one
# that fails to import is reported when its command is used and listed as unavailable in --help,
# so that it never breaks the other commands.
# --------------------------------------------------------------------------------------------
def _requested_command(argv: Sequence[str]) -> str | None:
    """The command named in ``argv``: its first argument that is not an option, if any.

    The top-level parser takes no option with a value, so that argument names the command.
    """
    return next((a for a in argv if not a.startswith("-")), None)


def _add_plugins(commands, requested: str | None) -> None:
    """Add the sub-commands of the entry points of `PLUGIN_GROUP` (none replaces a built-in).

    The plug-in of the ``requested`` command is loaded, and every one when no command is
    requested (the overview of ``--help``); the others are added by name only.

    Raises:
        _PluginError: the requested plug-in could not be loaded.
    """
    plugins = {ep.name: ep for ep in entry_points(group=PLUGIN_GROUP)}
    for name, ep in sorted(plugins.items()):
        if name in commands.choices:
            continue
        if requested not in (None, name):
            commands.add_parser(name)  # its name among the choices; it is not parsed
            continue
        try:
            add_parser = ep.load()
            add_parser(commands)
        except Exception as err:  # whatever a plug-in raises stays with its own command
            reason = f"{ep.value}: {type(err).__name__}: {err}"
            if requested == name:
                raise _PluginError(f"the {name} command could not be loaded ({reason})") from err
            if name not in commands.choices:
                commands.add_parser(name, help=f"unavailable ({reason})")


def _build_parser(argv: Sequence[str] | None = None) -> _Parser:
    """Build the argument parser with its subcommands, for the command line ``argv``.

    Args:
        argv: the arguments to be parsed, to load only the plug-in they ask for; None loads
            every plug-in.

    Raises:
        _PluginError: the plug-in of the requested command could not be loaded.
    """
    parser = _Parser(
        prog=PROG,
        description="Simulate the Big Foot magnetic biped. "
        "Options use the paper's units (ms, degrees, s); the library works in SI.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    params = commands.add_parser(
        "params", help="print the model parameters with units, ranges and provenance (SI)"
    )
    params.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _add_profile_option(params)
    params.set_defaults(handler=_cmd_params)

    simulate = commands.add_parser(
        "simulate",
        help="simulate a walk under a pulse scheme (paper units)",
        description="Simulate a walk under a pulse scheme. Options are in the paper's units: "
        "pulse lengths and areas in ms, angles in degrees, the duration in s.",
    )
    _add_pulse_options(
        simulate, pulse_length=paper.REFERENCE_MS[0], pulse_area=paper.REFERENCE_MS[1]
    )
    simulate.add_argument(
        "--slope",
        type=real("deg", max_abs=30.0),
        default=0.0,
        metavar="DEG",
        help="slope of the walking surface in degrees, |slope| <= 30 (default: %(default)s)",
    )
    simulate.add_argument(
        "--duration",
        type=real("s", positive=True),
        default=10.0,
        metavar="S",
        help="simulated time in s, > 0 (default: %(default)s)",
    )
    _add_profile_option(simulate)
    simulate.set_defaults(handler=_cmd_simulate)

    sweep = commands.add_parser(
        "sweep",
        help=f"the paper's slope protocol: {paper.SLOPE_STEP_DEG:g} deg steps until the gait is "
        "lost (paper units)",
        description="Raise the slope in steps from 0 deg, continuing each run from the previous "
        "one, until the robot walks backward or loses locomotion. Without --pulse-length and "
        f"--pulse-area, runs the paper's grid P_L in {_ms_set(paper.PULSE_LENGTHS_MS)} ms x "
        f"P_Area in {_ms_set(paper.PULSE_AREAS_MS)} ms.",
    )
    _add_pulse_options(sweep, pulse_length=None, pulse_area=None)
    sweep.add_argument(
        "--step",
        type=real("deg", positive=True, max_abs=10.0),
        default=paper.SLOPE_STEP_DEG,
        metavar="DEG",
        help="slope increment in degrees (default: %(default)s)",
    )
    sweep.add_argument(
        "--max-slope",
        type=real("deg", positive=True, max_abs=45.0),
        default=30.0,
        metavar="DEG",
        help="stop at this slope at the latest (default: %(default)s)",
    )
    sweep.add_argument(
        "--duration",
        type=real("s", positive=True),
        default=10.0,
        metavar="S",
        help="simulated time per slope in s (default: %(default)s)",
    )
    sweep.add_argument(
        "--no-floquet", action="store_true", help="skip the Floquet multipliers (faster)"
    )
    add_executor_options(sweep)
    sweep.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="append each finished setting to FILE (JSON lines); a rerun skips the settings "
        "already there",
    )
    _add_profile_option(sweep)
    sweep.set_defaults(handler=_cmd_sweep)

    calibrate = commands.add_parser(
        "calibrate",
        help="fit the free parameters to the paper's three calibration targets",
        description="Fit magnet strength, friction, damping, geometry, leg mass and inertia "
        "scale (within physically plausible bounds) to the three calibration targets, test the "
        "best points under +-10 %% parameter changes, write the result as the package's default "
        "parameters and print the residuals (mm/s, mm, degrees).",
    )
    calibrate.add_argument(
        "--budget",
        type=integer(0),
        default=96,
        metavar="N",
        help="target evaluations of the search, about 1 s each (default: %(default)s)",
    )
    calibrate.add_argument(
        "--population",
        type=integer(1),
        default=8,
        metavar="N",
        help="candidates per generation (default: %(default)s)",
    )
    calibrate.add_argument("--seed", type=integer(0), default=0, help="search seed (default: 0)")
    add_executor_options(calibrate)
    calibrate.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="where to write the calibration (default: the package's calibration.json, which "
        "supplies BigFootParams' defaults)",
    )
    calibrate.add_argument("--no-write", action="store_true", help="only print the result")
    calibrate.add_argument(
        "--quick",
        action="store_true",
        help="short protocol runs (2 s instead of 5 + 10 s, ladder to 1 deg) for smoke tests; "
        "its numbers are not the calibration",
    )
    calibrate.add_argument("--quiet", action="store_true", help="no progress bar")
    calibrate.add_argument("--json", action="store_true", help="print JSON instead of text")
    calibrate.set_defaults(handler=_cmd_calibrate)

    reproduce = commands.add_parser(
        "reproduce",
        help="run the paper's simulation study and write its figures, data and a report",
        description="Run the paper's simulation study (both schemes over the pulse grid, the "
        "slope protocol, Floquet multipliers, return maps, regimes, the experiment protocols) "
        "and write PNG figures, JSON data and docs/REPRODUCTION.md.",
    )
    reproduce.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder for figures and data (default: docs/reproduction, or reproduction-quick "
        "with --quick)",
    )
    reproduce.add_argument(
        "--report",
        default=None,
        metavar="FILE",
        help="where to write the Markdown report (default: docs/REPRODUCTION.md without --out "
        "and --quick, else DIR/REPRODUCTION.md)",
    )
    reproduce.add_argument(
        "--quick",
        action="store_true",
        help="a small version for a smoke test: a reduced grid and short runs (minutes -> s)",
    )
    add_executor_options(reproduce)
    _add_profile_option(reproduce)
    reproduce.add_argument("--quiet", action="store_true", help="no progress bar")
    reproduce.add_argument("--json", action="store_true", help="print a JSON summary")
    reproduce.set_defaults(handler=_cmd_reproduce)
    _add_plugins(commands, None if argv is None else _requested_command(argv))
    return parser


def _error(message: str) -> int:
    """Print a one-line error message to stderr and return the usage exit status."""
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``bigfoot`` command line.

    Args:
        argv: Arguments without the program name; ``sys.argv[1:]`` when omitted.

    Returns:
        The exit status: 0 on success, 1 when the command's simulator or plug-in cannot be
        imported, 2 on a usage error or an invalid value.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = _build_parser(argv)
    except _PluginError as err:
        print(f"{PROG}: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        return _error(str(err))
    except SystemExit as exc:  # --help and --version exit early with status 0
        return exc.code if isinstance(exc.code, int) else 0
    if args.command is None:
        return _error(
            "a command is required: params, simulate, sweep, calibrate, reproduce (see --help)"
        )
    try:
        return args.handler(args)
    except ValueError as err:  # invalid values found by the library, e.g. BigFootParams
        return _error(str(err))
