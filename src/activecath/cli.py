"""Command line: parse, load, call the public API, print. No physics here.

Wires and sections are numbered from 1 (file order); inputs and outputs use mm, deg, N, N·mm.
Every error is one line on stderr and a non-zero exit status (2 bad input, 3 not converged or
a failure of ours, reported as an internal error).

Start-up cost
-------------
Only what a command needs is imported, when it runs: this module imports the standard library
alone at import time, ``solve --json`` loads numpy, the design file reader and one model, and
only ``compare`` loads matplotlib, ``inverse`` scipy.optimize, ``export-mjcf`` MuJoCo.

Adding a command from another module (the registry)
---------------------------------------------------
A package outside this file (a sweep runner, a viewer, IK, workspace maps ...) contributes a
command with one line in :data:`EXTRA_COMMANDS`::

    CommandEntry("sweep", "design x actuation sweeps to a Parquet dataset",
                 "activecath.sweep.cli:register", extra="sweeps"),

and a ``register(subparsers)`` function in the named module that adds the subparser of that
name and sets its ``func``::

    def register(subparsers):
        p = subparsers.add_parser("sweep", help="...", description="...")
        p.add_argument("design")
        p.add_argument("--json", action="store_true")
        p.set_defaults(func=lazy("activecath.sweep.run:cmd_sweep"))   # imported when run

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
import json
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .report.terminal import text_table
from .units import DEG, G_STANDARD, GPA, MM, MPA, NMM

if TYPE_CHECKING:
    import numpy as np

    from .models.base import BendTarget, InverseSolution, Shape

DEFAULT_DESIGN = "liu2020"  # activecath.config.DEFAULT_DESIGN, without importing pydantic for --help


class CliError(Exception):
    """A user error, printed in one line."""


# --- argument parsing helpers ---------------------------------------------------------------
def _wire_values(items: Sequence[str] | None, flag: str, n_wires: int, scale: float) -> np.ndarray:
    import numpy as np

    values = np.full(n_wires, np.nan)
    for item in items or ():
        key, sep, raw = item.partition("=")
        try:
            wire = int(key)
            value = float(raw)
        except ValueError:
            raise CliError(f"{flag} {item!r}: expected WIRE=VALUE, e.g. {flag} 1=2.5") from None
        if not sep or not 1 <= wire <= n_wires:
            raise CliError(f"{flag} {item!r}: wire must be 1..{n_wires}")
        if not math.isfinite(value):
            raise CliError(f"{flag} {item!r}: value must be finite")
        if not math.isnan(values[wire - 1]):
            raise CliError(f"{flag}: wire {wire} given twice")
        values[wire - 1] = value * scale
    return values


def _vector(raw: str | None, flag: str, scale: float) -> np.ndarray | None:
    if raw is None:
        return None
    try:
        parts = [float(p) for p in raw.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
        raise CliError(f"{flag} {raw!r}: expected three numbers X,Y,Z")
    import numpy as np

    return np.array(parts) * scale


def _option_value(text: str) -> Any:
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _options(items: Sequence[str] | None) -> dict[str, Any]:
    options: dict[str, Any] = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise CliError(f"--option {item!r}: expected KEY=VALUE")
        options[key.replace("-", "_")] = _option_value(raw)
    return options


def _bend_targets(items: Sequence[str], n_sections: int) -> list[BendTarget]:
    from .models.base import BendTarget

    targets = []
    for item in items:
        key, sep, rest = item.partition("=")
        angle_raw, _, direction_raw = rest.partition("@")
        try:
            section = None if key == "tip" else int(key) - 1
            angle = float(angle_raw) * DEG
            direction = float(direction_raw or 0.0) * DEG
        except ValueError:
            raise CliError(f"--bend {item!r}: expected SECTION=ANGLE_DEG@DIRECTION_DEG, e.g. 1=30@0") from None
        if not sep or (section is not None and not 0 <= section < n_sections):
            raise CliError(f"--bend {item!r}: section must be 1..{n_sections} or 'tip'")
        targets.append(BendTarget(angle=angle, direction=direction, section=section))
    return targets


# --- output helpers -----------------------------------------------------------------------------
def _print_shape(shape: Shape) -> None:
    cat = shape.catheter
    d = shape.as_dict()
    info = shape.info
    status = "converged" if info.converged else "NOT CONVERGED"
    compiled = (f"; numba kernels compiled first, once: {info.compile_time:.1f} s, not counted"
                if info.compile_time > 0 else "")
    iterations = ("0 iterations: the starting guess met the tolerance" if info.iterations == 0 and info.converged
                  else f"{info.iterations} iterations")
    print(f"{shape.model} on {cat.name}: {status} ({d['solve_time_ms']:.3f} ms, {iterations}{compiled})")
    if not info.converged:
        print(f"reason: {info.reason}")
    elif info.message and info.message.strip().lower() != "converged":
        print(f"solver: {info.message}")
    x, y, z = d["tip_position_mm"]
    print(f"tip position: ({x:.4f}, {y:.4f}, {z:.4f}) mm; tip bend {d['tip_bending_angle_deg']:.4f} deg "
          f"toward {d['tip_bending_direction_deg']:.4f} deg; max strain {100 * d['max_strain']:.4f} %")
    print(text_table(
        ["section", "bend_deg", "direction_deg"],
        [[k + 1, a, b]
         for k, (a, b) in enumerate(zip(d["bending_angle_deg"], d["bending_direction_deg"], strict=True))],
    ))
    print(text_table(
        ["wire", "pull_mm", "tension_n", "length_mm", "slack"],
        [[i + 1, p, t, length, s] for i, (p, t, length, s) in enumerate(zip(
            d["wire_displacements_mm"], d["wire_tensions_n"], d["wire_lengths_mm"], d["wire_slack"], strict=True))],
    ))
    if info.warnings:
        print("warnings:")
        for warning in info.warnings:
            print(f"  - {warning}")


def _compile_notice():
    """On a terminal, a live line while numba kernels compile (the first run after an install)."""
    import contextlib

    if not sys.stderr.isatty():
        return contextlib.nullcontext()
    from .models._compile_clock import progress

    return progress(sys.stderr)


def _load(design: str):
    from ._design_cache import load  # load_design without importing pydantic when stored

    return load(design)


def _model(args: argparse.Namespace, cat):
    from .models import get_model

    return get_model(args.model, cat, **_options(args.option))


# --- commands ---------------------------------------------------------------------------------
def cmd_designs(args: argparse.Namespace) -> int:
    from .config import design_names

    rows = []
    for name in design_names():
        cat = _load(name)
        default = " (default)" if name == DEFAULT_DESIGN else ""
        rows.append([name + default, len(cat.sections), cat.wire_count, cat.length / MM, cat.description])
    if args.json:
        keys = ["design", "sections", "wires", "length_mm", "description"]
        print(json.dumps([dict(zip(keys, [r[0].removesuffix(" (default)"), *r[1:]], strict=True)) for r in rows]))
        return 0
    print(text_table(["design", "sections", "wires", "length_mm", "description"], rows))
    return 0


def cmd_models(args: argparse.Namespace) -> int:
    from .models import available_models

    status = available_models()
    if args.json:
        print(json.dumps([{"model": name, "available": why is None, "reason": why or ""}
                          for name, why in status.items()]))
        return 0
    rows = [[name, "yes" if why is None else "no", why or ""] for name, why in status.items()]
    print(text_table(["model", "available", "reason"], rows))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    cat = _load(args.design)
    bb = cat.backbone
    if args.json:
        print(json.dumps(_show_dict(cat), indent=2))
        return 0
    print(f"{cat.name}: {cat.description}  [{cat.source}]")
    print(f"backbone: OD {bb.outer_diameter / MM:g} mm, ID {bb.inner_diameter / MM:g} mm, "
          f"E {bb.material.youngs_modulus / GPA:g} GPa, G {bb.material.shear / GPA:.4g} GPa")
    print(f"  EI {bb.bending_stiffness:.5g} N·m², GJ {bb.torsional_stiffness:.5g} N·m², "
          f"EA {bb.axial_stiffness:.5g} N, kGA {bb.shear_stiffness:.5g} N"
          + (f", elastic strain limit {100 * bb.material.elastic_strain_limit:g} %"
             if bb.material.elastic_strain_limit is not None else ""))
    print(f"length {cat.length / MM:g} mm, flexible {cat.flexible_length / MM:g} mm")
    print(text_table(
        ["section", "length_mm", "disks", "thickness_mm", "diameter_mm", "flexible_mm"],
        [[k + 1, s.length / MM, s.disk_count, s.disk_thickness / MM, s.disk_diameter / MM, f / MM]
         for k, (s, f) in enumerate(zip(cat.sections, cat.flexible_lengths, strict=True))],
    ))
    print("disks (base plate first), s_mm lower..upper: "
          + ", ".join(f"{a / MM:g}..{b / MM:g}" for a, b in cat.disk_spans))
    print(text_table(
        ["wire", "section", "angle_deg", "radius_mm", "EA_n", "compliance_mm_per_n", "n_per_deg", "guided", "mu",
         "max_tension_n", "strain_limit_pct"],
        [[i + 1, w.section + 1, w.angle / DEG, w.routing_radius / MM, w.axial_stiffness,
          c / MM, tpd, w.guided, w.friction_coefficient, "" if w.max_tension is None else w.max_tension,
          "" if w.elastic_strain_limit is None else 100 * w.elastic_strain_limit]
         for i, (w, c, tpd) in enumerate(zip(cat.wires, cat.wire_compliances, cat.tension_per_degree, strict=True))],
    ))
    return 0


def _show_dict(cat) -> dict[str, Any]:
    bb = cat.backbone
    return {
        "name": cat.name,
        "description": cat.description,
        "length_mm": cat.length / MM,
        "flexible_length_mm": cat.flexible_length / MM,
        "bending_stiffness_n_m2": bb.bending_stiffness,
        "torsional_stiffness_n_m2": bb.torsional_stiffness,
        "axial_stiffness_n": bb.axial_stiffness,
        "disk_spans_mm": (cat.disk_spans / MM).tolist(),
        "wire_axial_stiffness_n": [w.axial_stiffness if math.isfinite(w.axial_stiffness) else None for w in cat.wires],
        "wire_compliance_mm_per_n": (cat.wire_compliances / MM).tolist(),
        "tension_per_degree_n": cat.tension_per_degree.tolist(),
        "youngs_modulus_gpa": bb.material.youngs_modulus / GPA,
        "wire_youngs_modulus_mpa": [None if w.youngs_modulus is None else w.youngs_modulus / MPA for w in cat.wires],
        "backbone_elastic_strain_limit_percent": None if bb.material.elastic_strain_limit is None
        else 100 * bb.material.elastic_strain_limit,
        "wire_max_tension_n": [w.max_tension for w in cat.wires],
        "wire_elastic_strain_limit_percent": [None if w.elastic_strain_limit is None else 100 * w.elastic_strain_limit
                                              for w in cat.wires],
    }


def cmd_solve(args: argparse.Namespace) -> int:
    import numpy as np

    from .models.base import Actuation, ConvergenceError

    cat = _load(args.design)
    model = _model(args, cat)
    pulls = _wire_values(args.pull, "--pull", cat.wire_count, MM)
    tensions = _wire_values(args.tension, "--tension", cat.wire_count, 1.0)
    if np.all(np.isnan(pulls)) and np.all(np.isnan(tensions)) and args.tip_force_n is None \
            and args.tip_moment_nmm is None:
        raise CliError("give at least one --pull, --tension, --tip-force-n or --tip-moment-nmm")
    actuation = Actuation(
        displacements=pulls if np.any(np.isfinite(pulls)) else None,
        tensions=tensions if np.any(np.isfinite(tensions)) else None,
        tip_force=_vector(args.tip_force_n, "--tip-force-n", 1.0),
        tip_moment=_vector(args.tip_moment_nmm, "--tip-moment-nmm", NMM),
        gravity=np.array([0.0, 0.0, -G_STANDARD]) if args.gravity else None,
    )
    try:
        with _compile_notice():
            shape = model.solve(actuation, on_failure="flag")
    except ConvergenceError as exc:
        if exc.shape is None:
            raise
        shape = exc.shape
    if args.json:
        out = shape.as_dict()
        out["max_strain_percent"] = 100.0 * out["max_strain"]  # max_strain itself is a fraction
        print(json.dumps(out))
    else:
        _print_shape(shape)
    return 0 if shape.info.converged else 3


def _inverse_dict(sol: InverseSolution) -> dict[str, Any]:
    out = {
        "success": bool(sol.success),
        "reason": sol.reason,
        "residual": sol.residual,
        "iterations": sol.iterations,
        "wire_tensions_n": sol.tensions.tolist(),
        "wire_displacements_mm": (sol.displacements / MM).tolist(),
    }
    if sol.shape is not None:
        out["forward"] = sol.shape.as_dict()
    return out


def cmd_inverse(args: argparse.Namespace) -> int:
    from .inverse import inverse  # scipy.optimize only for this command

    cat = _load(args.design)
    model = _model(args, cat)
    targets = _bend_targets(args.bend, len(cat.sections))
    sol = inverse(model, targets, numeric=args.numeric)
    if args.json:
        print(json.dumps(_inverse_dict(sol)))
        return 0 if sol.success else 3
    print(f"{model.name} inverse on {cat.name}: {'success' if sol.success else 'FAILED'}"
          + ("" if sol.success and sol.reason == "converged" else f" ({sol.reason})"))
    print(text_table(
        ["wire", "pull_mm", "tension_n"],
        [[i + 1, d / MM, t] for i, (d, t) in enumerate(zip(sol.displacements, sol.tensions, strict=True))],
    ))
    if sol.shape is not None:
        print("forward check:")
        _print_shape(sol.shape)
    return 0 if sol.success else 3


def _angle_list(raw: str) -> list[float]:
    try:
        values = [float(a) for a in raw.split(",") if a.strip()]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) for v in values):
        raise CliError(f"--angles {raw!r}: expected degrees separated by commas, e.g. 0,5,15,30")
    bad = [v for v in values if not 0.0 <= v < 180.0]
    if bad:
        raise CliError(f"--angles {raw!r}: every angle must be >= 0 and < 180 deg, got "
                       + ", ".join(f"{v:g}" for v in bad))
    return [v * DEG for v in values]


def writable_folder(flag: str, folder: str) -> None:
    """Refuse an output folder that cannot be written, before any work is done; create nothing."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise CliError(f"{flag} {folder}: exists and is not a folder")
    probe = path
    while not probe.exists():  # the folder is made later: its nearest existing parent must take it
        probe = probe.parent
    if not probe.is_dir():
        raise CliError(f"{flag} {folder}: {probe} is a file, so the folder cannot be made")
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise CliError(f"{flag} {folder}: cannot write in {probe} ({exc.strerror or exc})") from None


def cmd_compare(args: argparse.Namespace) -> int:
    from . import report, study
    from .report.files import FIGURES_NEED, matplotlib_available

    figures = matplotlib_available()  # the numbers need no figures: without them, say so

    angles = _angle_list(args.angles)
    writable_folder("--out", args.out)
    # Every design is loaded and checked (and the wire found in each) before the first solve.
    result = study.run_comparison(
        args.design or [DEFAULT_DESIGN], angles=angles, models=args.models, wire=args.wire - 1,
        method=args.method, progress=not args.json, jobs=args.jobs,
    )
    try:
        written = report.write_report(result, args.out, figures=figures)
    except OSError as exc:
        raise CliError(f"--out {args.out}: cannot write the report: {exc}") from exc
    if not figures:
        print(f"activecath compare: {FIGURES_NEED}", file=sys.stderr)
    if args.json:
        single = {"design": result.designs[0]} if result.single else {}
        print(json.dumps(single | {"designs": result.designs, "units": report.COLUMN_UNITS,
                                   "cases": report.case_rows(result),
                                   "files": {k: str(v) for k, v in written.items()}}, allow_nan=False))
        return 0
    print(report.summary_text(result))
    print(f"\nreport: {written['report.md']}  (also {', '.join(n for n in written if n != 'report.md')})")
    return 0


def cmd_export_mjcf(args: argparse.Namespace) -> int:
    from .extras import require
    from .fileio import write_text_atomic

    require("mujoco", "multibody", "export-mjcf")
    from .models.multibody import export_mjcf  # MuJoCo only for this command

    cat = _load(args.design)
    result = export_mjcf(cat, **_options(args.option))
    write_text_atomic(Path(args.output), result.xml)
    if args.json:
        print(json.dumps({"output": str(args.output), "design": cat.name, "warnings": list(result.warnings)}))
        return 0
    print(f"wrote {args.output}: MuJoCo model of {cat.name} (SI units; actuator pull<i> = pull of wire i, m)")
    for note in result.warnings:  # e.g. MuJoCo's XML parser cannot reload a very deep chain
        print(f"warning: {note}")
    return 0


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
                 "activecath.sweep.command:register", extra="sweeps"),
    CommandEntry("vessels", "the built-in vessel phantoms (or given vessel files) with their key numbers",
                 "activecath.vessels.cli:register_vessels"),
    CommandEntry("design-for", "a catheter design that fits a vessel and makes its bends (checked with cosserat)",
                 "activecath.vessels.cli:register_design_for"),
    CommandEntry("navigate", "insert a design along a vessel in the multibody model, steered to follow it",
                 "activecath.vessels.cli:register_navigate", extra="multibody"),
    CommandEntry("view", "the catheter in a browser, live: sliders per wire, models side by side (viser)",
                 "activecath.viewer.command:register", extra="viewer"),
    CommandEntry("ik", "wire tensions that put the tip at a target (inverse kinematics, any model)",
                 "activecath.ik_cli:register"),
    CommandEntry("workspace", "reachable tip set of a design: Sobol samples of the tensions, table, volume, figure",
                 "activecath.workspace_cli:register", extra="sweeps"),
    CommandEntry("replay", "predict every row of a recording in order, with the wires' friction history",
                 "activecath.calibration.cli:register_replay", extra="sweeps"),
    CommandEntry("calibrate", "fit a design to a recording (registration, zero offsets, compliance, friction)",
                 "activecath.calibration.cli:register_calibrate", extra="report"),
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
    from .extras import install_hint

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


# --- parser -------------------------------------------------------------------------------------
def _model_names() -> list[str]:
    from .models import model_names

    return model_names()


def _add_model_arguments(p: argparse.ArgumentParser) -> None:
    """DESIGN, --model, --option and --json: shared by the commands that run one model."""
    p.add_argument("design", help="name or path")
    p.add_argument("--model", default="constant_curvature", help=f"model name: {', '.join(_model_names())}")
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help="model option, e.g. wire_path=chord")
    p.add_argument("--json", action="store_true", help="one JSON object (the output contract)")


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="JSON instead of tables")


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
    _add_json(p)
    p.set_defaults(func=cmd_designs)

    p = sub.add_parser("models", help="list the models and whether they are available here")
    _add_json(p)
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
    _add_model_arguments(p)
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
    _add_model_arguments(p)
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
    p.add_argument("--models", default="all", help=f"'all' or a comma-separated list of: {', '.join(_model_names())}")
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
    _add_json(p)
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
    here = str(Path(__file__).resolve().parent)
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
    program = argv is None  # the console script: this process ends when the command does
    argv = _negative_values(sys.argv[1:] if argv is None else list(argv))
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    stdout = sys.stdout = _PipeSafeStdout(sys.stdout)
    try:
        return _run(args)
    finally:
        stdout.flush()  # while still guarded: a reader gone by now costs nothing
        sys.stdout = stdout._stream
        if program:
            _skip_final_collection()


def _skip_final_collection() -> None:
    """Keep the interpreter's last garbage collection off the objects alive now.

    Tearing down numba's typing and LLVM objects in the collection at exit took 0.3 s of a
    0.9 s ``solve --json`` (2-core machine); the process is ending, so the operating system
    frees that memory anyway. Exit handlers and stream flushing still run. Only for the
    console script (``main()`` without ``argv``): a caller that keeps its process would keep
    these objects uncollected."""
    import gc

    gc.freeze()


def _run(args: argparse.Namespace) -> int:
    try:
        from .models.base import ConvergenceError, ModelUnavailableError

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
