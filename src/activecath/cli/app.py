"""Command line: parse, load, call the public API, print. No physics here.

Wires and sections are numbered from 1 (file order); inputs and outputs use mm, deg, N, N·mm.
Every error is one line on stderr and a non-zero exit status (2 bad input, 3 not converged or
a failure of ours, reported as an internal error).

Start-up cost
-------------
Only what a command needs is imported, when it runs: this module imports the standard library
and the argument helpers (:mod:`.args`, :mod:`.solve`: no numpy) at import time,
``solve --json`` loads numpy, the design file reader and one model, and
only ``compare`` loads matplotlib, ``inverse`` scipy.optimize, ``export-mjcf`` MuJoCo.

Adding a command from another module (the registry)
---------------------------------------------------
A command module of this package (``cli/sweep.py``, ``cli/ik.py``, ...) contributes its
command with one line in :data:`EXTRA_COMMANDS`::

    CommandEntry("sweep", "design x actuation sweeps to a Parquet dataset",
                 "activecath.cli.sweep:register", extra="sweeps"),

and a ``register(subparsers)`` function in the named module that adds the subparser of that
name and sets its ``func``::

    def register(subparsers):
        p = subparsers.add_parser("sweep", help="...", description="...")
        p.add_argument("design")
        p.add_argument("--json", action="store_true")
        p.set_defaults(func=lazy("activecath.studies.sweep.engine:run_command"))   # imported when run

The rules that keep the CLI fast and whole:

- The registering module is imported only when its command is the one being run (``--help``
  lists it from the entry's help text), so it may import what it likes; the heavy part should
  still sit behind :func:`lazy` or inside the command function.
- A command function takes the parsed ``argparse.Namespace`` and returns the exit status
  (0 ok, 3 not converged); it raises :class:`CliError` or ``ValueError`` for bad input (exit
  2, one line) and lets ``ConvergenceError`` through (exit 3). ``--help`` and ``--json`` are
  expected of every command.
- When the module or one of its dependencies is missing, the command still appears and says
  which extra to install (``pip install 'activecath[sweeps]'``) instead of a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .args import DEFAULT_DESIGN, CliError, add_json, add_model_arguments, model_names
from .solve import cmd_compare, cmd_designs, cmd_export_mjcf, cmd_inverse, cmd_models, cmd_show, cmd_solve


# --- the command registry -----------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class CommandEntry:
    """A command contributed by another module (see the module docstring).

    Attributes
    ----------
    name : str
        The subcommand (``activecath NAME ...``).
    help : str
        One line for ``activecath --help`` (shown without importing the module).
    register : str
        ``"module:function"``; the function takes the subparsers object and adds ``name``.
    extra : str or None
        The optional extra that brings the command's dependencies, for the message shown when
        they are missing.
    """

    name: str
    help: str
    register: str
    extra: str | None = None


#: Commands contributed by other modules: one line each (see the module docstring).
EXTRA_COMMANDS: tuple[CommandEntry, ...] = (
    CommandEntry("sweep", "design x actuation sweeps, locally or on a dask cluster, to a Parquet dataset",
                 "activecath.cli.sweep:register", extra="sweeps"),
    CommandEntry("vessels", "the built-in vessel phantoms (or given vessel files) with their key numbers",
                 "activecath.cli.vessels:register_vessels"),
    CommandEntry("design-for", "a catheter design that fits a vessel and makes its bends (checked with cosserat)",
                 "activecath.cli.vessels:register_design_for"),
    CommandEntry("navigate", "insert a design along a vessel in the multibody model, steered to follow it",
                 "activecath.cli.vessels:register_navigate", extra="multibody"),
    CommandEntry("view", "the catheter in a browser, live: sliders per wire, models side by side (viser)",
                 "activecath.cli.view:register", extra="viewer"),
    CommandEntry("ik", "wire tensions that put the tip at a target (inverse kinematics, any model)",
                 "activecath.cli.ik:register"),
    CommandEntry("workspace", "reachable tip set of a design: Sobol samples of the tensions, table, volume, figure",
                 "activecath.cli.workspace:register", extra="sweeps"),
    CommandEntry("replay", "predict every row of a recording in order, with the wires' friction history",
                 "activecath.cli.calibration:register_replay", extra="sweeps"),
    CommandEntry("calibrate", "fit a design to a recording (registration, zero offsets, compliance, friction)",
                 "activecath.cli.calibration:register_calibrate", extra="report"),
)


def lazy(target: str) -> Callable[[argparse.Namespace], int]:
    """A command function ``"module:function"`` imported only when the command runs.

    A missing optional dependency becomes a one-line error naming the extra to install.
    """
    module_name, _, attr = target.partition(":")

    def run(args: argparse.Namespace) -> int:
        try:
            function = getattr(importlib.import_module(module_name), attr)
        except ImportError as exc:
            raise CliError(_missing(args.command, exc, None)) from exc
        return function(args)

    run.__qualname__ = run.__name__ = f"lazy({target})"
    return run


def _missing(command: str, exc: ImportError, extra: str | None) -> str:
    from ..models.extras import install_hint

    hint = install_hint(exc)
    if hint is None and extra is not None:
        hint = f"install it with: pip install 'activecath[{extra}]'"
    return f"command {command!r} is not available here: {hint or exc}"


def _unavailable(command: str, exc: ImportError, extra: str | None) -> Callable[[argparse.Namespace], int]:
    message = _missing(command, exc, extra)

    def run(args: argparse.Namespace) -> int:
        raise CliError(message)

    return run


def _add_extra_command(sub: Any, entry: CommandEntry, selected: bool) -> None:
    """The real parser of ``entry`` when it is the command being run, else a stub for --help."""
    if selected:
        module_name, _, attr = entry.register.partition(":")
        try:
            register = getattr(importlib.import_module(module_name), attr)
        except ImportError as exc:
            p = sub.add_parser(entry.name, help=entry.help, add_help=False)
            p.add_argument("rest", nargs=argparse.REMAINDER)
            p.set_defaults(func=_unavailable(entry.name, exc, entry.extra))
            return
        register(sub)
        if entry.name not in sub.choices:
            raise RuntimeError(f"{entry.register} did not add the command {entry.name!r}")
        return
    p = sub.add_parser(entry.name, help=entry.help, add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; ``argv`` (when given) says which contributed command is run, so that only its
    module is imported."""
    parser = argparse.ArgumentParser(
        prog="activecath",
        description="Shapes of wire-driven active catheters by every model, side by side. "
        "DESIGN is a built-in name (see 'activecath designs') or a path to a .toml design file.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("designs", help="list the built-in designs")
    add_json(p)
    p.set_defaults(func=cmd_designs)

    p = sub.add_parser("models", help="list the models and whether they are available here")
    add_json(p)
    p.set_defaults(func=cmd_models)

    p = sub.add_parser("show", help="a design's parameters and derived quantities")
    p.add_argument("design", nargs="?", default=DEFAULT_DESIGN, help="name or path (default liu2020)")
    p.add_argument("--json", action="store_true", help="one JSON object instead of tables")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser(
        "solve", help="shape for given wire pulls and/or tensions",
        description="Solve the shape. Wires not given are free (tension 0). Exit status 3 when the "
        "solver did not converge (the flagged result is still printed, with the reason).",
    )
    add_model_arguments(p)
    p.add_argument("--pull", action="append", metavar="WIRE=MM", help="pull wire WIRE by MM at the puller")
    p.add_argument("--tension", action="append", metavar="WIRE=N", help="tension wire WIRE with N newtons")
    p.add_argument("--tip-force-n", metavar="FX,FY,FZ", help="tip force in the base frame, N")
    p.add_argument("--tip-moment-nmm", metavar="MX,MY,MZ", help="tip moment in the base frame, N·mm")
    p.add_argument("--gravity", action="store_true", help="standard gravity along -z of the base frame")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser(
        "inverse", help="wire pulls and tensions that reach target bends",
        description="Find what to pull so that each SECTION bends by ANGLE_DEG toward DIRECTION_DEG "
        "(SECTION 1-based, or 'tip' for the tip relative to the base).",
    )
    add_model_arguments(p)
    p.add_argument("--bend", action="append", required=True, metavar="SECTION=ANGLE_DEG@DIRECTION_DEG")
    p.add_argument("--numeric", action="store_true", help="numerical inverse even where a closed form exists")
    p.set_defaults(func=cmd_inverse)

    p = sub.add_parser(
        "compare", help="every model driven to the same bends, side by side (the paper's Table II)",
        description="Pull one wire until the tip reaches each angle, with every model, on one design "
        "or several side by side (e.g. liu2020 variant.toml); write table.csv, results.json, "
        "report.md and figures to --out, print the summary table. The figures need the [report] extra "
        "(matplotlib); without it the tables and report.md are written and a line says so.",
    )
    p.add_argument("design", nargs="*", default=[DEFAULT_DESIGN],
                   help="names or paths, one or more (default liu2020); several are compared side by side")
    p.add_argument("--angles", default="0,5,15,30,45,60", help="target tip angles, deg (default 0,5,15,30,45,60)")
    p.add_argument("--models", default="all", help=f"'all' or a comma-separated list of: {', '.join(model_names())}")
    p.add_argument("--wire", type=int, default=1, help="wire to pull, 1-based (default 1)")
    p.add_argument("--method", choices=("auto", "search"), default="auto",
                   help="auto: a model's own inverse where it has one (verified), else the continuation "
                   "search; search: the continuation search for every model")
    p.add_argument("--out", default="activecath-report", help="output folder (default ./activecath-report)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes, one (design, model) pair each (overlaps first-time JIT "
                   "compilation; default 1)")
    p.add_argument("--json", action="store_true", help="the rows (and the files written) as one JSON object")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser(
        "export-mjcf", help="write the multibody model as MuJoCo MJCF (open it in MuJoCo's viewer)",
        description="Generate the multibody model of DESIGN (rigid disks, jointed backbone, wires as "
        "tendons with pull servos) and write it as an MJCF file, e.g. for 'python -m mujoco.viewer'. "
        "Needs the [multibody] extra (mujoco).",
    )
    p.add_argument("design", help="name or path")
    p.add_argument("-o", "--output", required=True, metavar="FILE.xml", help="MJCF file to write")
    p.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="multibody model option, e.g. links_per_gap=4")
    add_json(p)
    p.set_defaults(func=cmd_export_mjcf)

    chosen = _command_of(argv)
    for entry in EXTRA_COMMANDS:
        _add_extra_command(sub, entry, selected=entry.name == chosen)
    return parser


def _command_of(argv: Sequence[str] | None) -> str | None:
    """The subcommand named in ``argv`` (its first word that is not an option)."""
    for word in argv or ():
        if not word.startswith("-"):
            return word
    return None


_NUMBER_LIST = re.compile(r"^-\.?\d")


def _negative_values(argv: Sequence[str]) -> list[str]:
    """``--angles -5,10`` -> ``--angles=-5,10``: argparse would read ``-5,10`` as an option.

    A word that starts with a minus and a digit is never one of our options, so when it follows
    an option given without ``=``, it is that option's value.
    """
    out: list[str] = []
    for word in argv:
        if _NUMBER_LIST.match(word) and out and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={word}"
        else:
            out.append(word)
    return out


#: Exit status of a command (README "Exit status"): 0 ok, 2 the user's input is wrong (one line
#: naming the field), 3 not converged / not reached, or a failure of ours (an internal error).
EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED = 0, 2, 3


class _PipeSafeStdout:
    """``sys.stdout`` that survives its reader going away (``activecath ik ... | head``).

    Python's advice for ``BrokenPipeError`` (docs, "Note on SIGPIPE"): point stdout at devnull
    so that nothing more is written and the interpreter's flush at exit does not fail. Doing that
    where the write fails, rather than at the top, lets the command finish and keep its own
    exit status: a broken pipe must not turn a failed solve (3) into a success (0).
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.broken = False

    def _to_devnull(self) -> None:
        self.broken = True
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, self._stream.fileno())
        finally:
            os.close(devnull)

    def write(self, text: str) -> int:
        if self.broken:
            return len(text)
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._to_devnull()
            return len(text)

    def flush(self) -> None:
        if self.broken:
            return
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._to_devnull()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _is_users_value_error(exc: ValueError) -> bool:
    """True for a ``ValueError`` that says the user's input is wrong.

    Ours are raised in activecath's own code (or by pydantic reading a design file, which we
    reword); one raised inside numpy, scipy, numba ... is a failure of ours, not bad input.
    """
    if type(exc).__module__.startswith("pydantic"):
        return True
    tb = exc.__traceback__
    last = None
    while tb is not None:
        last = tb
        tb = tb.tb_next
    if last is None:
        return True
    here = str(Path(__file__).resolve().parents[1])  # activecath/, not cli/
    return str(Path(last.tb_frame.f_code.co_filename).resolve()).startswith(here)


def _internal_error(command: str, exc: BaseException) -> int:
    """A failure of ours: exit 3 and one plain line (the traceback with ACTIVECATH_DEBUG=1)."""
    if os.environ.get("ACTIVECATH_DEBUG"):
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    what = " ".join(str(exc).split()) or "no message"
    print(f"activecath {command}: internal error ({type(exc).__name__}: {what}); this is a fault in "
          "activecath, not in your input: please report it (ACTIVECATH_DEBUG=1 shows the traceback)",
          file=sys.stderr)
    return EXIT_FAILED


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; the exit status is 0 ok, 2 bad input, 3 not converged or our failure."""
    argv = _negative_values(sys.argv[1:] if argv is None else list(argv))
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    stdout = sys.stdout = _PipeSafeStdout(sys.stdout)
    try:
        return _run(args)
    finally:
        stdout.flush()  # while still guarded: a reader gone by now costs nothing
        sys.stdout = stdout._stream


def _run(args: argparse.Namespace) -> int:
    try:
        from ..models.base import ConvergenceError, ModelUnavailableError

        try:
            return int(args.func(args) or 0)
        except ConvergenceError as exc:  # a numerical failure: exit 3, never "bad input"
            message = " ".join(str(exc).split())
            print(f"activecath {args.command}: not converged: {message}", file=sys.stderr)
            return EXIT_FAILED
    except (CliError, ModelUnavailableError) as exc:  # the input, or an extra to install
        print(f"activecath {args.command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as exc:
        if not _is_users_value_error(exc):
            return _internal_error(args.command, exc)
        print(f"activecath {args.command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"activecath {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - anything else is ours: one line, exit 3, not a traceback
        return _internal_error(args.command, exc)


if __name__ == "__main__":
    sys.exit(main())
