"""The ``vessels``, ``design-for`` and ``navigate`` commands: parse, call :mod:`activecath.studies.vessels`, print.

Registered on the main parser by one ``register_*`` function each; nothing heavy is imported
until a command runs. Errors are ``ValueError`` subclasses (one line, exit 2); an infeasible
design and a navigation that does not reach its target exit 3.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

__all__ = ["register_design_for", "register_navigate", "register_vessels"]


def register_vessels(subparsers: Any) -> None:
    """Add ``vessels`` to the main parser's subparsers."""
    p = subparsers.add_parser(
        "vessels", help="the built-in vessel phantoms (or given vessel files) with their key numbers",
        description="List the built-in phantoms (lad, lcx, rca), or the VESSEL files given (.csv, .json, .vtp, "
        ".vtk), with length, proximal and narrowest lumen diameter, left main length, bifurcation angle, largest "
        "curvature and tortuosity. A measured file (no labels needed) is smoothed as its estimated noise calls "
        "for; the smoothing and the fit residual are reported. A lumen that overlaps itself (a cusp, a "
        "reversal, a loop) is refused, naming where.",
    )
    p.add_argument("vessel", nargs="*", help="phantom names or vessel files (default: every phantom)")
    _vessel_arguments(p)
    p.add_argument("--json", action="store_true", help="one JSON object instead of a table")
    p.set_defaults(func=cmd_vessels)


def _vessel_arguments(p: argparse.ArgumentParser) -> None:
    """How a vessel file is read: smoothing, which path of a branching centreline."""
    p.add_argument("--smoothing-mm", type=float, metavar="MM",
                   help="RMS noise of the points, mm (0: interpolate); default: estimated from a measured file, "
                   "the fit residual bounded by half the local lumen radius")
    p.add_argument("--path", type=int, metavar="N",
                   help="VTP/VTK with several outlets: root-to-leaf path N (0-based, default 0)")
    p.add_argument("--path-near", metavar="X,Y,Z",
                   help="VTP/VTK with several outlets: the path ending nearest this point (mm)")


def load_design_arg(args: argparse.Namespace, name: str):
    from ..design.units import MM
    from ..studies.vessels import VesselError, load_vessel

    near = None
    if args.path_near is not None:
        try:
            near = [float(x) * MM for x in args.path_near.split(",")]
        except ValueError:
            near = []
        if len(near) != 3:
            raise VesselError(f"--path-near must be three numbers X,Y,Z in mm, got {args.path_near!r}")
        if args.path is not None:
            raise VesselError("--path and --path-near: give one of them")
    smoothing = None if args.smoothing_mm is None else args.smoothing_mm * MM
    if smoothing is not None and not (smoothing >= 0 and smoothing < float("inf")):
        raise VesselError(f"--smoothing-mm must be a finite number >= 0, got {args.smoothing_mm!r}")
    return load_vessel(name, smoothing=smoothing, path=args.path, near=near)


def _target_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", metavar="SEGMENT", help="segment whose distal end is the target (default: proximal, "
                       "or the whole vessel without labels)")
    p.add_argument("--target-mm", type=float, metavar="S", help="the target S mm from the ostium along the "
                       "centreline (for a vessel without segment labels)")


def register_design_for(subparsers: Any) -> None:
    """Add ``design-for`` to the main parser's subparsers."""
    p = subparsers.add_parser(
        "design-for", help="a catheter design that fits a vessel and makes its bends (checked with cosserat)",
        description="Design a catheter for VESSEL (a phantom name or a vessel file): disks that fit the narrowest "
        "lumen from the ostium to the target with 0.25 mm clearance per side, sections placed on the bends, "
        "backbone strain and wire tension within their limits; the tensions that make the bends come from "
        "the cosserat model and are checked by an independent forward solve. Writes the design file to --out. "
        "Exit status 3 when no feasible design was found (the best attempt is still written and printed).",
    )
    p.add_argument("vessel", help="phantom name (see 'activecath vessels') or a .csv/.json/.vtp/.vtk file")
    _target_arguments(p)
    _vessel_arguments(p)
    p.add_argument("--base", metavar="DESIGN", help="design whose proportions and materials to scale (default liu2020)")
    p.add_argument("--sections", type=int, metavar="N",
                   help="number of sections, 1..12 (default: the fewest that fit, up to 12 or what the wires allow)")
    p.add_argument("--out", required=True, metavar="DESIGN.toml", help="design file to write")
    p.add_argument("--json", action="store_true", help="one JSON object (the output contract)")
    p.set_defaults(func=cmd_design_for)


def register_navigate(subparsers: Any) -> None:
    """Add ``navigate`` to the main parser's subparsers."""
    p = subparsers.add_parser(
        "navigate", help="insert a design along a vessel in the multibody model, steered to follow it",
        description="Insert DESIGN into VESSEL from a straight guide at the ostium, in the multibody model "
        "(MuJoCo) with the lumen wall as contact geometry, bending the sections at every step to follow the "
        "centreline (tensions from the steering model's inverse), until the tip reaches the target (default: "
        "the end of the proximal segment). Writes navigation.png, navigation.gif, navigation.parquet, "
        "navigation.json and the files for 'activecath view --replay DIR' to --out. Exit status 3 when the "
        "target was not reached (everything up to there is still written).",
    )
    p.add_argument("design", help="design name or .toml file (e.g. one written by 'activecath design-for')")
    p.add_argument("vessel", help="phantom name (see 'activecath vessels') or a .csv/.json/.vtp/.vtk file")
    p.add_argument("--model", default="multibody", help="the model to insert (multibody: the one with walls)")
    _target_arguments(p)
    _vessel_arguments(p)
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the figures, animation and data")
    p.add_argument("--step-mm", type=float, default=0.5, help="insertion per step, mm (default 0.5)")
    p.add_argument("--steering", default="cosserat", choices=("cosserat", "constant_curvature", "none"),
                   help="model whose inverse gives each step's tensions; none: a passive catheter (default cosserat)")
    p.add_argument("--max-wall-force-n", type=float, metavar="N", help="stop when the wall's total force exceeds N")
    p.add_argument("--max-insertion-force-n", type=float, metavar="N",
                   help="stop (blocked) when the push at the hub exceeds N")
    p.add_argument("--friction", type=float, metavar="MU", default=None,
                   help="Coulomb friction coefficient catheter-wall (default 0.1, hydrophilic coating; "
                   "0: frictionless)")
    p.add_argument("--wall-thickness-mm", type=float, metavar="MM", default=1.0,
                   help="thickness of the wall tiles, mm (default 1; thinner by itself where the vessel bends tightly)")
    p.add_argument("--links-per-gap", type=int, default=2, help="multibody links per disk gap (default 2)")
    p.add_argument("--json", action="store_true", help="one JSON object (the output contract)")
    p.set_defaults(func=cmd_navigate)


def _summary(vessel) -> dict[str, Any]:
    import numpy as np

    from ..design.units import DEG, MM

    narrow_s, narrow_d = vessel.narrowest()
    lm = vessel.left_main_length
    angle = vessel.bifurcation_angle
    return {
        "name": vessel.name,
        "length_mm": vessel.length / MM,
        "proximal_diameter_mm": None if vessel.proximal_diameter is None else vessel.proximal_diameter / MM,
        "narrowest_diameter_mm": narrow_d / MM,
        "narrowest_at_mm": narrow_s / MM,
        "left_main_length_mm": None if lm is None else lm / MM,
        "bifurcation_angle_deg": None if angle is None else angle / DEG,
        "max_curvature_per_mm": vessel.max_curvature * MM,
        "tortuosity": vessel.tortuosity(),
        "smoothing_mm": vessel.smoothing / MM,
        "radius_smoothing_mm": vessel.radius_smoothing / MM,
        "fit_residual_rms_mm": float(np.sqrt(np.mean(vessel.fit_residuals**2))) / MM,
        "fit_residual_max_mm": float(np.max(vessel.fit_residuals)) / MM,
        "fit_residual_max_of_radius": float(np.max(vessel.fit_residuals / vessel.radius(vessel.s))),
        "branches": [{"name": b.name, "s_mm": b.s / MM, "diameter_mm": b.diameter / MM} for b in vessel.branches],
        "segments": [{"name": g.name, "start_mm": g.start / MM, "end_mm": g.end / MM} for g in vessel.segments],
        "description": vessel.description,
    }


def cmd_vessels(args: argparse.Namespace) -> int:
    from ..studies.report.terminal import text_table
    from ..studies.vessels import REFERENCES, RESIDUAL_FRACTION, phantom_names

    names = args.vessel or phantom_names()
    rows = [_summary(load_design_arg(args, name)) for name in names]
    if args.json:
        print(json.dumps({"vessels": rows, "references": list(REFERENCES)}))
        return 0
    print(text_table(
        ["vessel", "length_mm", "proximal_d_mm", "narrowest_d_mm", "left_main_mm", "bifurcation_deg",
         "max_curvature_1/mm", "tortuosity"],
        [[r["name"], r["length_mm"], r["proximal_diameter_mm"], r["narrowest_diameter_mm"],
          "none (no left main)" if r["left_main_length_mm"] is None else r["left_main_length_mm"],
          r["bifurcation_angle_deg"], r["max_curvature_per_mm"], r["tortuosity"]] for r in rows],
    ))
    for r in rows:
        print(f"{r['name']}: {r['description'] or 'no description'}; segments "
              + (", ".join(f"{g['name']} {g['start_mm']:.1f}-{g['end_mm']:.1f}" for g in r["segments"]) or "none"))
        if r["smoothing_mm"] or r["radius_smoothing_mm"]:
            print(f"  smoothed (measurement noise): {r['smoothing_mm']:.3g} mm RMS on the points, "
                  f"{r['radius_smoothing_mm']:.3g} mm on the radii; fit residual RMS "
                  f"{r['fit_residual_rms_mm']:.3g} mm, "
                  f"largest {r['fit_residual_max_mm']:.3g} mm = {r['fit_residual_max_of_radius']:.2f} of the local "
                  f"lumen radius (bound {RESIDUAL_FRACTION:g})")
        if r["branches"]:
            print("  branches: " + ", ".join(f"{b['name']} at {b['s_mm']:.1f} mm ({b['diameter_mm']:.2f} mm)"
                                           for b in r["branches"]))
    return 0


def _check_out(out: str) -> Path:
    from ..studies.vessels import VesselError

    path = Path(out)
    if path.is_dir():
        raise VesselError(f"--out {out}: is a folder; give a design file name, e.g. {path / 'design.toml'}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise VesselError(f"--out {out}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise VesselError(f"--out {out}: folder {parent} is not writable")
    return path


def cmd_design_for(args: argparse.Namespace) -> int:
    from ..design.files import catheter_to_toml
    from ..design.units import DEG, MM
    from ..studies.report.terminal import text_table
    from ..studies.vessels import design_for

    out = _check_out(args.out)  # before any solve
    vessel = load_design_arg(args, args.vessel)
    target_s = None if args.target_mm is None else args.target_mm * MM
    result = design_for(vessel, target=args.target, target_s=target_s, base=args.base, sections=args.sections)
    catheter_to_toml(result.catheter, out)
    d = result.as_dict(design_path=str(out))
    if args.json:
        print(json.dumps(d))
        return 0 if result.feasible else 3
    status = "FEASIBLE" if result.feasible else "NOT FEASIBLE"
    print(f"design-for {result.vessel.name}: {status} (checked with cosserat, "
          f"{'converged' if result.converged else 'NOT converged'}); wrote {out}")
    print(f"path: ostium to the end of {result.target!r} ({result.target_s / MM:.1f} mm); narrowest lumen "
          f"{result.narrowest_lumen_diameter / MM:.2f} mm at {result.narrowest_at / MM:.1f} mm; "
          f"disks {result.catheter.sections[0].disk_diameter / MM:.2f} mm, backbone "
          f"{result.catheter.backbone.outer_diameter / MM:.2f} mm, routing radius "
          f"{result.catheter.wires[0].routing_radius / MM:.2f} mm")
    print(text_table(
        ["section", "span_mm", "units", "unit_mm", "required_bend_deg", "achieved_deg", "direction_deg"],
        [[k + 1, f"{a:.2f}-{b:.2f}", s["unit_count"], s["unit_length_mm"], req, ach, dr]
         for k, ((a, b), s, req, ach, dr) in enumerate(zip(
             d["section_spans_mm"], d["design"]["sections"], d["required_bend_deg"], d["achieved_bend_deg"],
             d["bend_direction_deg"], strict=True))],
    ))
    print(text_table(
        ["wire", "section", "angle_deg", "tension_n"],
        [[i + 1, w.section + 1, w.angle / DEG, t] for i, (w, t) in enumerate(
            zip(result.catheter.wires, result.wire_tensions, strict=True))],
    ))
    print(f"max strain {100 * result.max_strain:.3g} % (limit {100 * result.strain_limit:g} %), largest tension "
          f"{max(result.wire_tensions, default=0.0):.3g} N (allowed {result.wire_tension_limit:.3g} N), "
          f"smallest wall clearance {result.min_wall_clearance / MM:.3g} mm")
    for line in result.reasons:
        print(f"  {line}")
    for line in result.notes:
        print(f"  note: {line}")
    return 0 if result.feasible else 3


def _check_out_dir(out: str) -> Path:
    from ..studies.vessels import VesselError

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise VesselError(f"--out {out}: is a file; give a folder (it is created if missing)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise VesselError(f"--out {out}: folder {parent} does not exist")
    if not os.access(path if path.is_dir() else parent, os.W_OK):
        raise VesselError(f"--out {out}: not writable")
    return path


def cmd_navigate(args: argparse.Namespace) -> int:
    import sys

    from ..design.units import MM
    from ..models.extras import require
    from ..studies.vessels import VesselError

    if args.model != "multibody":
        raise VesselError(f"--model {args.model}: navigate needs the wall as contact geometry, which only the "
                          "'multibody' model has")
    for module, extra in (("mujoco", "multibody"), ("matplotlib", "report"), ("pyarrow", "viewer")):
        require(module, extra, "activecath navigate")
    out = _check_out_dir(args.out)  # before any simulation
    vessel = load_design_arg(args, args.vessel)
    target_s = None if args.target_mm is None else args.target_mm * MM
    from tqdm import tqdm

    from ..studies.vessels.navigate import DEFAULT_FRICTION, NavigationOptions, navigate
    from ..studies.vessels.navigation_files import write_navigation

    options = NavigationOptions(step=args.step_mm * MM, steering=args.steering,
                                max_wall_force=args.max_wall_force_n, links_per_gap=args.links_per_gap,
                                max_insertion_force=args.max_insertion_force_n,
                                friction=DEFAULT_FRICTION if args.friction is None else args.friction,
                                wall_thickness=args.wall_thickness_mm * MM)
    with tqdm(desc="inserting", unit="step", file=sys.stderr, disable=None, leave=False) as bar:
        def progress(step: int, depth: float, tip_s: float) -> None:
            bar.update(1)
            bar.set_postfix_str(f"{depth / MM:.1f} mm in, tip at {tip_s / MM:.1f} mm")

        result = navigate(args.design, vessel, target=args.target, target_s=target_s, options=options,
                          progress=progress)
    summary = result.as_dict()
    summary["files"] = write_navigation(result, out, summary)
    if args.json:
        print(json.dumps(summary))
        return 0 if result.reached else 3
    status = "REACHED" if result.reached else "NOT REACHED"
    print(f"navigate {summary['design']} in {summary['vessel']}: {status} the target {summary['target']!r} "
          f"({summary['target_s_mm']:.1f} mm along the vessel) after {summary['steps']} steps, "
          f"{summary['insertion_depth_mm']:.1f} mm inserted, in {summary['run_time_s']:.1f} s")
    print(f"  {summary['reason']}")
    print(f"  push at the hub up to {summary['max_insertion_force_n']:.3g} N (friction {summary['friction']:g}, "
          f"{summary['final_insertion_force_n']:.3g} N at the end)")
    print(f"  max wall force {summary['max_wall_force_n']:.3g} N (largest contact "
          f"{summary['max_contact_force_n']:.3g} N), max penetration {summary['max_penetration_mm']:.3g} mm, "
          f"max strain {100 * summary['max_strain']:.3g} %, tip {summary['tip_offset_mm']:.2f} mm off the "
          "centreline at the end")
    for line in summary["notes"]:
        print(f"  note: {line}")
    for kind in ("figure", "animation", "parquet", "json"):
        print(f"wrote {summary['files'][kind]}")
    return 0 if result.reached else 3
