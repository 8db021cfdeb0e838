"""The ``ik`` command: tip targets in, wire tensions out, through :mod:`activecath.kinematics.ik`.

Registered on the main parser by :func:`register` (see the registry in :mod:`activecath.cli`);
the solver is imported only when the command runs. Inputs and outputs in mm, N and deg.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import time
from pathlib import Path
from typing import Any

__all__ = ["register"]

PATH_COLUMNS = ("x_mm", "y_mm", "z_mm")
DIRECTION_COLUMNS = ("dx", "dy", "dz")
#: ``ik.solve``'s default direction_tolerance (1e-5 rad), in degrees.
DEFAULT_ANGLE_TOLERANCE_DEG = math.degrees(1e-5)


def register(subparsers: Any) -> None:
    """Add ``ik`` to the main parser's subparsers."""
    from .args import add_model_arguments

    p = subparsers.add_parser(
        "ik", help="wire tensions that put the tip at a target (inverse kinematics, any model)",
        description="Find wire tensions (each in [0, max]) whose equilibrium, by --model, puts the tip at "
        "--tip (mm, base frame) and, with --direction, its tangent along that vector; redundant wires take the "
        "least tension (smallest Euclidean norm). With --path FILE.csv (columns x_mm,y_mm,z_mm, optionally "
        "dx,dy,dz; lines starting with # are comments) every row is solved in order, each started from the "
        "previous result; --out writes one row "
        "per target and the achieved rate is printed. Exit status 3 when a target is not reached (the closest "
        "reachable shape is still printed, with the reason).",
    )
    add_model_arguments(p)
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--tip", metavar="X,Y,Z", help="target tip position, mm")
    target.add_argument("--path", metavar="FILE.csv", help="targets, one per row (x_mm,y_mm,z_mm[,dx,dy,dz])")
    p.add_argument("--direction", metavar="DX,DY,DZ", help="target tip tangent (any length), with --tip")
    p.add_argument("--max-tension-n", metavar="T[,T...]",
                   help="upper tension bound, N: one for every wire or one per wire (default: the design's "
                   "max_tension_n, else the tension that alone bends the catheter by 180 deg)")
    p.add_argument("--tolerance-um", type=float, default=1.0, metavar="UM",
                   help="tip position tolerance, um (default 1)")
    p.add_argument("--angle-tolerance-deg", type=float, default=DEFAULT_ANGLE_TOLERANCE_DEG, metavar="DEG",
                   help="tip tangent tolerance with --direction (or dx,dy,dz columns), deg "
                   f"(default {DEFAULT_ANGLE_TOLERANCE_DEG:.3g}, i.e. 1e-5 rad)")
    p.add_argument("--out", metavar="FILE.csv", help="with --path: write one row per target")
    p.set_defaults(func=cmd_ik)


def max_tension(raw: str | None, catheter):
    """``--max-tension-n``: one bound for every wire or one per wire, N; None when not given.

    A bound above a wire's ``max_tension_n`` in the design is refused: the design's limit is
    the most that wire may take, and lowering the request to it without a word hides that.
    """
    from .args import CliError

    if raw is None:
        return None
    n_wires = catheter.wire_count
    try:
        values = [float(v) for v in raw.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, n_wires) or not all(math.isfinite(v) and v > 0 for v in values):
        raise CliError(f"--max-tension-n {raw!r}: expected one number > 0 or {n_wires} numbers > 0 (N)")
    for i, wire in enumerate(catheter.wires):
        value = values[0] if len(values) == 1 else values[i]
        if wire.max_tension is not None and value > wire.max_tension:
            raise CliError(f"--max-tension-n {raw}: {value:g} N is above wire {i + 1}'s max_tension_n "
                           f"{wire.max_tension:g} N in design {catheter.name!r}; give at most "
                           f"{wire.max_tension:g} (or raise max_tension_n in the design file)")
    return values[0] if len(values) == 1 else values


def _read_path(path: str):
    """Targets (k, 3) m and directions (k, 3) or None from a CSV file; one-line errors."""
    import numpy as np

    from ..design.units import MM
    from .args import CliError

    file = Path(path)
    if not file.is_file():
        raise CliError(f"--path {path}: no such file")
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise CliError(f"--path {path}: cannot read it ({type(exc).__name__})") from None
    # as in vessel files: blank lines and lines starting with '#' are skipped (line numbers kept)
    kept = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not kept:
        raise CliError(f"--path {path}: empty (needs a header {','.join(PATH_COLUMNS)})")
    records = list(csv.reader([line for _, line in kept]))
    columns = [c.strip() for c in records[0]]
    missing = [c for c in PATH_COLUMNS if c not in columns]
    if missing:
        raise CliError(f"--path {path}: line {kept[0][0]}: column {', '.join(missing)} missing "
                       f"(needs {','.join(PATH_COLUMNS)})")
    given = [c for c in DIRECTION_COLUMNS if c in columns]
    if given and len(given) < len(DIRECTION_COLUMNS):
        absent = [c for c in DIRECTION_COLUMNS if c not in columns]
        raise CliError(f"--path {path}: line {kept[0][0]}: direction column {', '.join(absent)} missing: a "
                       f"direction needs all of {','.join(DIRECTION_COLUMNS)} (or none)")
    with_directions = bool(given)
    wanted = PATH_COLUMNS + (DIRECTION_COLUMNS if with_directions else ())
    rows = []
    for (line, _), fields in zip(kept[1:], records[1:], strict=True):
        record = dict(zip(columns, fields, strict=False))
        try:
            values = [float(record[c]) for c in wanted]
        except (KeyError, TypeError, ValueError):
            bad = next(c for c in wanted if not _is_number(record.get(c)))
            raise CliError(f"--path {path}: line {line}: {bad} = {record.get(bad)!r} is not a number") from None
        if not all(math.isfinite(v) for v in values):
            raise CliError(f"--path {path}: line {line}: values must be finite")
        rows.append(values)
    if not rows:
        raise CliError(f"--path {path}: no targets (the file has a header only)")
    arr = np.array(rows)
    directions = arr[:, 3:6] if with_directions else None
    if directions is not None and np.any(np.linalg.norm(directions, axis=1) == 0):
        raise CliError(f"--path {path}: a direction dx,dy,dz is the zero vector")
    return arr[:, :3] * MM, directions


def _is_number(text: Any) -> bool:
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


def _row(result, index: int, target_mm) -> dict[str, Any]:
    d = result.as_dict()
    out: dict[str, Any] = {"target": index + 1, "x_mm": target_mm[0], "y_mm": target_mm[1], "z_mm": target_mm[2],
                           "success": d["success"]}
    for i, t in enumerate(d["wire_tensions_n"]):
        out[f"tension_{i + 1}_n"] = t
    for i, p in enumerate(d["wire_displacements_mm"]):
        out[f"pull_{i + 1}_mm"] = p
    tip = d["tip_position_mm"]
    out.update({"tip_x_mm": tip[0], "tip_y_mm": tip[1], "tip_z_mm": tip[2],
                "position_error_mm": d["position_error_mm"], "direction_error_deg": d["direction_error_deg"],
                "iterations": d["iterations"], "solve_time_ms": d["solve_time_ms"], "reason": d["reason"]})
    return out


def _csv_text(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _writable_file(flag: str, name: str) -> Path:
    from .args import CliError

    path = Path(name)
    if path.is_dir():
        raise CliError(f"{flag} {name}: is a folder; give a file name, e.g. {path / 'ik.csv'}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"{flag} {name}: folder {parent} does not exist")
    return path


def cmd_ik(args: argparse.Namespace) -> int:
    import numpy as np

    from ..design.fileio import write_text_atomic
    from ..design.units import DEG, MM
    from ..kinematics import ik
    from ..studies.report.terminal import text_table
    from .args import CliError, load_design_arg, model_from_args, vector

    if args.direction is not None and args.path is not None:
        raise CliError("--direction goes with --tip; give per-target directions as dx,dy,dz columns of --path")
    if args.out is not None and args.path is None:
        raise CliError("--out goes with --path")
    if not (math.isfinite(args.tolerance_um) and args.tolerance_um > 0):
        raise CliError(f"--tolerance-um {args.tolerance_um!r}: must be a number > 0")
    if not (math.isfinite(args.angle_tolerance_deg) and 0 < args.angle_tolerance_deg < 180):
        raise CliError(f"--angle-tolerance-deg {args.angle_tolerance_deg!r}: must be > 0 and < 180 deg")
    out_path = _writable_file("--out", args.out) if args.out is not None else None
    cat = load_design_arg(args.design)
    model = model_from_args(args, cat)
    limit = max_tension(args.max_tension_n, cat)
    tolerance = args.tolerance_um * 1e-6
    angle_tolerance = args.angle_tolerance_deg * DEG
    if args.tip is not None:
        position = vector(args.tip, "--tip", MM)
        direction = vector(args.direction, "--direction", 1.0)
        if direction is not None and not np.any(direction):
            raise CliError("--direction: must not be the zero vector")
        result = ik.solve(model, position=position, direction=direction, max_tension=limit, tolerance=tolerance,
                          direction_tolerance=angle_tolerance)
        if args.json:
            out = result.as_dict()
            out.update({"model": model.name, "design": cat.name, "target_mm": (position / MM).tolist()})
            print(json.dumps(out, allow_nan=False))
        else:
            _print_result(result, model, cat, position, text_table)
        return 0 if result.success else 3
    targets, directions = _read_path(args.path)
    start = time.perf_counter()
    results = ik.track(model, targets, directions, max_tension=limit, tolerance=tolerance,
                       direction_tolerance=angle_tolerance)
    elapsed = time.perf_counter() - start
    rows = [_row(r, i, t / MM) for i, (r, t) in enumerate(zip(results, targets, strict=True))]
    if out_path is not None:
        try:
            write_text_atomic(out_path, _csv_text(rows))
        except OSError as exc:
            raise CliError(f"--out {args.out}: cannot write it ({exc.strerror or exc})") from None
    reached = sum(r.success for r in results)
    rate = len(results) / max(elapsed, 1e-9)
    if args.json:
        summary = {"model": model.name, "design": cat.name, "targets": len(results), "reached": reached,
                   "seconds": elapsed, "targets_per_s": rate, "out": None if out_path is None else str(out_path)}
        if out_path is None:
            summary["results"] = rows
        print(json.dumps(summary, allow_nan=False))
    else:
        print(f"{model.name} ik on {cat.name}: {reached} of {len(results)} targets reached in {elapsed:.3f} s "
              f"({rate:.0f} targets/s)" + ("" if out_path is None else f"; wrote {out_path}"))
        missed = [(row["target"], r.reason) for r, row in zip(results, rows, strict=True) if not r.success]
        for target, reason in missed[:5]:
            print(f"  target {target}: {reason}")
        if len(missed) > 5:
            print(f"  ... and {len(missed) - 5} more not reached" + ("" if out_path is None else f" (see {out_path})"))
    return 0 if reached == len(results) else 3


def _print_result(result, model, cat, position, text_table) -> None:
    from ..design.units import DEG, MM

    d = result.as_dict()
    status = "reached" if result.success else "NOT REACHED"
    print(f"{model.name} ik on {cat.name}: {status} ({d['solve_time_ms']:.3f} ms, {d['iterations']} iterations, "
          f"{d['evaluations']} forward solves)")
    if not result.success:
        print(f"reason: {result.reason}")
    x, y, z = d["tip_position_mm"]
    tx, ty, tz = position / MM
    print(f"target ({tx:.4f}, {ty:.4f}, {tz:.4f}) mm; tip ({x:.4f}, {y:.4f}, {z:.4f}) mm; error "
          f"{d['position_error_mm'] * 1e3:.4g} um" + (f", tangent {result.direction_error / DEG:.4g} deg off"
                                                       if result.direction_error else ""))
    print(text_table(["wire", "tension_n", "pull_mm"],
                     [[i + 1, t, p] for i, (t, p) in enumerate(zip(result.tensions, result.displacements / MM,
                                                                    strict=True))]))
