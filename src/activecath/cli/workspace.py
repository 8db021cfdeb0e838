"""The ``workspace`` command: Sobol samples of the wire tensions -> reachable set, map, figure.

Registered on the main parser by :func:`register` (see the registry in :mod:`activecath.cli`);
the sampler is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``workspace`` to the main parser's subparsers."""
    from .args import add_model_arguments

    p = subparsers.add_parser(
        "workspace", help="reachable tip set of a design: Sobol samples of the tensions, table, volume, figure",
        description="Sample the wire tensions with a scrambled Sobol sequence (deterministic for --seed) in "
        "[0, max tension] per wire, solve every sample with --model through its batch path and the "
        "plausibility gate, and write --out/workspace.parquet (one row per sample; flagged samples have "
        "converged = false and a reason), --out/summary.json (reachable volume, or area for one section, with "
        "method, resolution and its change from half the samples; bounding box; manipulability) and "
        "--out/workspace.png (projections, the catheter at rest drawn in). Needs pyarrow ([sweeps] or "
        "[viewer]) and matplotlib ([report]). Exit status 3 when no sample converged.",
    )
    add_model_arguments(p)
    p.add_argument("--samples", type=int, required=True, metavar="N", help="number of samples (>= 8)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="Sobol scrambling seed (default 0)")
    p.add_argument("--max-tension-n", metavar="T[,T...]",
                   help="upper tension of the box, N: one for every wire or one per wire (default: the design's "
                   "max_tension_n, else the tension that alone bends the catheter by 180 deg, scaled down so that no "
                   "corner of the box folds a wire back on itself; above the design's max_tension_n is refused)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (made if missing)")
    p.set_defaults(func=cmd_workspace)


def cmd_workspace(args: argparse.Namespace) -> int:
    from ..kinematics import workspace
    from ..models.extras import require
    from ..studies import workspace_files
    from ..studies.report.terminal import text_table
    from .args import load_design_arg, model_from_args, writable_folder
    from .ik import max_tension

    require("pyarrow", "sweeps", "the workspace table")
    require("matplotlib", "report", "the workspace figure")
    writable_folder("--out", args.out)
    cat = load_design_arg(args.design)
    model = model_from_args(args, cat)
    limit = max_tension(args.max_tension_n, cat)
    ws = workspace.sample(model, args.samples, args.seed, limit, progress=not args.json)
    try:
        paths = workspace_files.write(ws, cat, args.out)
    except OSError as exc:
        from .args import CliError

        raise CliError(f"--out {args.out}: cannot write the files: {exc.strerror or exc}") from None
    info = workspace_files.json_safe(workspace.summary(ws, cat))
    if args.json:
        print(json.dumps({**info, "files": {k: str(v) for k, v in paths.items()}}, allow_nan=False))
        return 0 if info["converged"] else 3
    if "reachable_volume_mm3" in info:
        size = ("reachable volume", info["reachable_volume_mm3"], "mm^3", info["voxel_mm"], "mm voxels")
    else:
        size = ("reachable area (one section: a surface)", info["reachable_area_mm2"], "mm^2", None, "")
    change = info["relative_change_from_half_samples"]
    print(f"{model.name} workspace of {cat.name}: {info['converged']} of {info['samples']} samples converged "
          f"({info['flagged']} flagged) in {info['solve_time_s']:.2f} s")
    notes = ([f"{size[3]:.3g} {size[4]}"] if size[3] is not None else []) + \
        ([f"+/- {info['estimated_error']:.2g} {size[2]}: {100 * change:+.2f} % from half the samples"]
         if change is not None else [])
    print(f"{size[0]}: {size[1]:.5g} {size[2]}" + (f" ({'; '.join(notes)})" if notes else ""))
    if not info["size_converged"]:
        print(f"  NOT CONVERGED: the {size[0].split(' (')[0]} still changes by more than 5 % when the samples "
              f"double; treat it as an estimate and give more --samples")
    box = info["bounding_box_mm"]
    if box is not None:
        print(text_table(["axis", "min_mm", "max_mm"],
                         [[a, lo, hi] for a, lo, hi in zip("xyz", box["min"], box["max"], strict=True)]))
    m = info["manipulability"]
    if m["median"] is not None:
        print(f"manipulability ({m['unit']}): min {m['min']:.4g}, median {m['median']:.4g}, max {m['max']:.4g}")
    for kind, count in list(info["flagged_reasons"].items())[:5]:
        print(f"  flagged x{count}: {info['flagged_examples'][kind]}" + (" (and alike)" if count > 1 else ""))
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0 if info["converged"] else 3
