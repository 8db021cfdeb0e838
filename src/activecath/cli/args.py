"""Argument helpers shared by every command: one place that turns the command line's strings
(mm, deg, N, 1-based wire numbers) into the library's inputs, and a bad value into a one-line
error naming the flag, the value and what is allowed (exit status 2)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..design.units import DEG

if TYPE_CHECKING:
    import numpy as np

    from ..models.base import BendTarget


DEFAULT_DESIGN = "liu2020"  # activecath.design.files.DEFAULT_DESIGN, without importing pydantic for --help


class CliError(Exception):
    """A user error, printed in one line."""


# --- argument parsing helpers ---------------------------------------------------------------
def wire_values(items: Sequence[str] | None, flag: str, n_wires: int, scale: float) -> np.ndarray:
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


def vector(raw: str | None, flag: str, scale: float) -> np.ndarray | None:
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


def option_value(text: str) -> Any:
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def options(items: Sequence[str] | None) -> dict[str, Any]:
    options: dict[str, Any] = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise CliError(f"--option {item!r}: expected KEY=VALUE")
        options[key.replace("-", "_")] = option_value(raw)
    return options


def bend_targets(items: Sequence[str], n_sections: int) -> list[BendTarget]:
    from ..models.base import BendTarget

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


def compile_notice():
    """On a terminal, a live line while numba kernels compile (the first run after an install)."""
    import contextlib

    if not sys.stderr.isatty():
        return contextlib.nullcontext()
    from ..models.compile_clock import progress

    return progress(sys.stderr)


def load_design_arg(design: str):
    from ..design.files import load_design

    return load_design(design)


def model_from_args(args: argparse.Namespace, cat):
    from ..models import get_model

    return get_model(args.model, cat, **options(args.option))


def angle_list(raw: str) -> list[float]:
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


# --- parser -------------------------------------------------------------------------------------
def model_names() -> list[str]:
    from ..models import model_names

    return model_names()


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """DESIGN, --model, --option and --json: shared by the commands that run one model."""
    p.add_argument("design", help="name or path")
    p.add_argument("--model", default="constant_curvature", help=f"model name: {', '.join(model_names())}")
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help="model option, e.g. wire_path=chord")
    p.add_argument("--json", action="store_true", help="one JSON object (the output contract)")


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="JSON instead of tables")
