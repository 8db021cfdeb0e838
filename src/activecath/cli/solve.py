"""The model commands: ``designs``, ``models``, ``show``, ``solve``, ``inverse``, ``compare``,
``export-mjcf``. Parse, load, call the public API, print; no physics here."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..design.units import DEG, G_STANDARD, GPA, MM, MPA, NMM
from ..studies.report.terminal import text_table
from .args import (
    DEFAULT_DESIGN,
    CliError,
    angle_list,
    bend_targets,
    compile_notice,
    load_design_arg,
    model_from_args,
    options,
    vector,
    wire_values,
    writable_folder,
)

if TYPE_CHECKING:
    from ..models.base import InverseSolution, Shape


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


# --- commands ---------------------------------------------------------------------------------
def cmd_designs(args: argparse.Namespace) -> int:
    from ..design.files import design_names

    rows = []
    for name in design_names():
        cat = load_design_arg(name)
        default = " (default)" if name == DEFAULT_DESIGN else ""
        rows.append([name + default, len(cat.sections), cat.wire_count, cat.length / MM, cat.description])
    if args.json:
        keys = ["design", "sections", "wires", "length_mm", "description"]
        print(json.dumps([dict(zip(keys, [r[0].removesuffix(" (default)"), *r[1:]], strict=True)) for r in rows]))
        return 0
    print(text_table(["design", "sections", "wires", "length_mm", "description"], rows))
    return 0


def cmd_models(args: argparse.Namespace) -> int:
    from ..models import available_models

    status = available_models()
    if args.json:
        print(json.dumps([{"model": name, "available": why is None, "reason": why or ""}
                          for name, why in status.items()]))
        return 0
    rows = [[name, "yes" if why is None else "no", why or ""] for name, why in status.items()]
    print(text_table(["model", "available", "reason"], rows))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    cat = load_design_arg(args.design)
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

    from ..models.base import Actuation, ConvergenceError

    cat = load_design_arg(args.design)
    model = model_from_args(args, cat)
    pulls = wire_values(args.pull, "--pull", cat.wire_count, MM)
    tensions = wire_values(args.tension, "--tension", cat.wire_count, 1.0)
    if np.all(np.isnan(pulls)) and np.all(np.isnan(tensions)) and args.tip_force_n is None \
            and args.tip_moment_nmm is None:
        raise CliError("give at least one --pull, --tension, --tip-force-n or --tip-moment-nmm")
    actuation = Actuation(
        displacements=pulls if np.any(np.isfinite(pulls)) else None,
        tensions=tensions if np.any(np.isfinite(tensions)) else None,
        tip_force=vector(args.tip_force_n, "--tip-force-n", 1.0),
        tip_moment=vector(args.tip_moment_nmm, "--tip-moment-nmm", NMM),
        gravity=np.array([0.0, 0.0, -G_STANDARD]) if args.gravity else None,
    )
    try:
        with compile_notice():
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
    from ..kinematics.inverse import inverse  # scipy.optimize only for this command

    cat = load_design_arg(args.design)
    model = model_from_args(args, cat)
    targets = bend_targets(args.bend, len(cat.sections))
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


def cmd_compare(args: argparse.Namespace) -> int:
    from ..studies import compare as study
    from ..studies import report
    from ..studies.report.files import FIGURES_NEED, matplotlib_available

    figures = matplotlib_available()  # the numbers need no figures: without them, say so

    angles = angle_list(args.angles)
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
    from ..design.fileio import write_text_atomic
    from ..models.extras import require

    require("mujoco", "multibody", "export-mjcf")
    from ..models.multibody import export_mjcf  # MuJoCo only for this command

    cat = load_design_arg(args.design)
    result = export_mjcf(cat, **options(args.option))
    write_text_atomic(Path(args.output), result.xml)
    if args.json:
        print(json.dumps({"output": str(args.output), "design": cat.name, "warnings": list(result.warnings)}))
        return 0
    print(f"wrote {args.output}: MuJoCo model of {cat.name} (SI units; actuator pull<i> = pull of wire i, m)")
    for note in result.warnings:  # e.g. MuJoCo's XML parser cannot reload a very deep chain
        print(f"warning: {note}")
    return 0
