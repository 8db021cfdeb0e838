"""The ``replay`` and ``calibrate`` commands (registered on the main parser, see :mod:`activecath.cli`)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

__all__ = ["register_calibrate", "register_replay"]


def _finite(value: Any) -> Any:
    """JSON without NaN/inf: non-finite numbers become null (and are named nowhere as numbers)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def register_replay(subparsers: Any) -> None:
    """Add ``replay``."""
    p = subparsers.add_parser(
        "replay", help="predict every row of a recording in order, with the wires' friction history",
        description="Replay RECORDING (CSV: pull_<k>_mm or tension_<k>_n per wire, optional time_s, phase and "
        "measured tip_x_mm, tip_y_mm, tip_z_mm) on DESIGN row by row, warm-started, carrying each wire's friction "
        "state (sliding or stuck) from one row to the next. Writes --out/replay.parquet (one row per recording "
        "row) and --out/replay.png. Exit status 3 when rows do not converge (they are still predicted where "
        "possible and flagged). Needs pyarrow ([sweeps]) and matplotlib ([report]).")
    p.add_argument("design", help="name or path")
    p.add_argument("recording", help="recording CSV")
    p.add_argument("--model", default="cosserat", help="model name (default cosserat)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (made if missing)")
    p.add_argument("--json", action="store_true", help="one JSON object: the replay's metrics")
    p.set_defaults(func=cmd_replay)


def register_calibrate(subparsers: Any) -> None:
    """Add ``calibrate``."""
    from ..studies.calibration.fit import DEFAULT_FIT, OPTIONAL_FIT

    p = subparsers.add_parser(
        "calibrate", help="fit a design to a recording (registration, zero offsets, compliance, friction)",
        description="Fit DESIGN's unmeasurable parameters to RECORDING by bounded nonlinear least squares on the "
        "replayed marker positions, then replay the training and --validate recordings before and after. Writes "
        "--out/calibrated.toml (a design file that replays alone), --out/report.md with figures. Parameter groups "
        f"(--fit): {', '.join(DEFAULT_FIT)} (default), {', '.join(OPTIONAL_FIT)} (on request). Needs matplotlib "
        "([report]).")
    p.add_argument("design", help="name or path")
    p.add_argument("recording", help="training recording CSV (with measured tips)")
    p.add_argument("--validate", metavar="RECORDING", help="validation recording, never used in the fit")
    p.add_argument("--fit", metavar="NAME[,NAME...]", help=f"parameter groups (default {','.join(DEFAULT_FIT)})")
    p.add_argument("--model", default="cosserat", help="model name (default cosserat)")
    p.add_argument("--max-evaluations", type=int, default=40, metavar="N",
                   help="most residual evaluations of the fit, Jacobians apart (default 40)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (made if missing)")
    p.add_argument("--json", action="store_true", help="one JSON object: parameters, train, validation metrics")
    p.set_defaults(func=cmd_calibrate)


def cmd_replay(args: argparse.Namespace) -> int:
    from ..models.extras import require
    from ..studies.calibration.replay import replay, write_replay
    from .args import CliError, writable_folder

    require("pyarrow", "sweeps", "replay.parquet")
    require("matplotlib", "report", "the replay figure")
    writable_folder("--out", args.out)
    result = replay(args.design, args.recording, model=args.model, progress=not args.json)
    try:
        write_replay(result, args.out)
    except OSError as exc:
        raise CliError(f"--out {args.out}: cannot write the files: {exc.strerror or exc}") from None
    metrics = _finite(result.metrics)
    if args.json:
        print(json.dumps(metrics))
    else:
        for key, value in metrics.items():
            print(f"{key:22s} {value if not isinstance(value, float) else f'{value:.4g}'}")
        print(f"wrote {args.out}/replay.parquet and replay.png")
    return 3 if result.metrics["non_converged"] else 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from ..models.extras import require
    from ..studies.calibration.pipeline import calibrate, write_calibration
    from .args import CliError, writable_folder

    require("matplotlib", "report", "the calibration report's figures")
    writable_folder("--out", args.out)
    if args.max_evaluations < 1:
        raise CliError(f"--max-evaluations {args.max_evaluations}: must be >= 1")
    groups = None if not args.fit else tuple(g.strip() for g in args.fit.split(",") if g.strip())
    cal = calibrate(args.design, args.recording, validate=args.validate, fit=groups, model=args.model,
                    progress=not args.json, max_evaluations=args.max_evaluations)
    try:
        paths = write_calibration(cal, args.out)
    except OSError as exc:
        raise CliError(f"--out {args.out}: cannot write the files: {exc.strerror or exc}") from None
    out = _finite(cal.as_json(str(paths["calibrated_design"])))
    if args.json:
        print(json.dumps(out))
    else:
        for name, p in out["parameters"].items():
            err = "-" if p["std_error"] is None else f"{p['std_error']:.3g}"
            print(f"{name:40s} {p['value']:12.6g} +- {err} {p['unit']}")
        for part in ("train", "validation"):
            if out[part] is not None:
                print(f"{part}: tip RMSE {out[part]['rmse_mm']:.3f} mm ({out[part]['rmse_percent_length']:.2f} % "
                      f"of length), loading {out[part]['loading_rmse_mm']:.3f}, unloading "
                      f"{out[part]['unloading_rmse_mm']:.3f} mm")
        print(f"wrote {paths['calibrated_design']} and {paths['report']}")
    bad = cal.train.metrics["non_converged"]
    if cal.validation is not None:
        bad += cal.validation.metrics["non_converged"]
    return 3 if bad else 0
