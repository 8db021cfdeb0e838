"""A study as rows in edge units: ``table.csv`` and ``results.json``.

Every column carries its unit in its name (``wire_pull_mm``); the few that cannot
(``max_strain``, a fraction kept under that name because other tools read it) are spelled out
in :data:`COLUMN_UNITS`, which ``results.json`` carries too. The first column, ``design``,
names the design of the row: one schema whether one design was compared or several
(:class:`~activecath.studies.compare.Comparison`, rows design-major).
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from ... import __version__
from ...design.units import DEG, MM, MS
from ..compare import CaseResult, Comparison, Study
from .paper import paper_table_for

__all__ = ["COLUMN_UNITS", "CSV_COLUMNS", "angle_deg", "case_row", "case_rows", "results_dict", "table_csv"]

#: Columns of ``table.csv`` (and of each case in ``results.json``) and their units.
COLUMN_UNITS: dict[str, str] = {
    "design": "design label (its name; the name or path given where two designs share a name)",
    "model": "registry name",
    "angle_deg": "deg (target tip angle)",
    "status": "ok / not_converged / failed / unavailable",
    "converged": "true when the answer is verified",
    "method": "inverse or tension search",
    "tip_angle_deg": "deg",
    "tip_direction_deg": "deg",
    "wire_pull_mm": "mm (at the puller, stretch included)",
    "wire_shortening_mm": "mm (geometric, inside the catheter: the paper's Table II)",
    "wire_tension_n": "N",
    "tip_x_mm": "mm",
    "tip_y_mm": "mm",
    "tip_z_mm": "mm",
    "max_strain": "fraction, not % (0.01 = 1 %): largest backbone surface bending strain",
    "max_strain_percent": "% (100 x max_strain)",
    "solve_time_ms": "ms",
    "final_solve_time_ms": "ms",
    "forward_solves": "count",
    "reason": "text",
    "warnings": "text (what is possible but unwise, '; '-separated)",
}
CSV_COLUMNS: tuple[str, ...] = tuple(COLUMN_UNITS)


def angle_deg(angle: float) -> float:
    """A target angle in degrees as the user gave it (15 * DEG / DEG is 14.999999999999998)."""
    return round(angle / DEG, 9)


def _num(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def case_row(case: CaseResult, design: str = "") -> dict[str, Any]:
    """One case of ``design`` as a flat dict in edge units (None where there is no number)."""
    tip = case.tip_position / MM
    return {
        "design": design,
        "model": case.model,
        "angle_deg": angle_deg(case.target_angle),
        "status": case.status,
        "converged": bool(case.converged),
        "method": case.method,
        "tip_angle_deg": _num(case.tip_angle / DEG),
        "tip_direction_deg": _num(case.tip_direction / DEG),
        "wire_pull_mm": _num(case.wire_pull / MM),
        "wire_shortening_mm": _num(case.wire_shortening / MM),
        "wire_tension_n": _num(case.wire_tension),
        "tip_x_mm": _num(tip[0]),
        "tip_y_mm": _num(tip[1]),
        "tip_z_mm": _num(tip[2]),
        "max_strain": _num(case.max_strain),
        "max_strain_percent": _num(100.0 * case.max_strain),
        "solve_time_ms": _num(case.solve_time / MS),
        "final_solve_time_ms": _num(case.final_solve_time / MS),
        "forward_solves": int(case.forward_solves),
        "reason": case.reason,
        "warnings": "; ".join(case.warnings),
    }


def case_rows(found: Study | Comparison) -> list[dict[str, Any]]:
    """Every case as a flat row (:data:`CSV_COLUMNS`), design by design."""
    return [case_row(c, s.design) for s in Comparison.of(found).studies for c in s.results]


def table_csv(found: Study | Comparison) -> str:
    """``table.csv``: long form, full float precision, empty cells where there is no number."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in case_rows(found):
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                         for k, v in row.items()})
    return buffer.getvalue()


def _curves(case: CaseResult) -> dict[str, Any]:
    shape = case.shape
    if shape is None:
        return {"s_mm": None, "backbone_mm": None, "disks_mm": None, "wire_paths_mm": None,
                "wire_tensions_n": None, "wire_pulls_mm": None}
    return {
        "s_mm": (shape.s / MM).tolist(),
        "backbone_mm": (shape.positions / MM).tolist(),
        "disks_mm": (shape.disk_positions / MM).tolist(),
        "wire_paths_mm": [(p / MM).tolist() for p in shape.wire_paths],
        "wire_tensions_n": shape.wire_tensions.tolist(),
        "wire_pulls_mm": (shape.wire_displacements / MM).tolist(),
    }


def _design_header(study: Study) -> dict[str, Any]:
    """What ``results.json`` says about one design: its catheter, pulled wire, models, paper."""
    cat = study.catheter
    paper = paper_table_for(cat)
    return {
        "design": study.design,
        "design_name": cat.name,
        "design_description": cat.description,
        "pulled_wire": study.wire + 1,
        "pulled_wire_angle_deg": float(cat.wire_angles[study.wire] / DEG),
        "wire_inside_length_mm": float(cat.wire_inside_lengths[study.wire] / MM),
        "models": [
            {
                "name": m.name,
                "available": m.available,
                "reason": m.reason,
                "class": m.class_name,
                "assumptions": list(m.assumptions),
                "references": list(m.references),
                "options": m.options,
                "setup_time_ms": _num(m.setup_time / MS),
            }
            for m in study.models
        ],
        "paper": paper.as_dict() if paper is not None else None,
    }


def results_dict(found: Study | Comparison) -> dict[str, Any]:
    """``results.json``: the rows, their units, the curves, the models and the paper's table.

    One design: its header (:func:`_design_header`: ``design``, ``models``, ``paper`` ...) at
    the top level. Several: a ``designs`` list of those headers. ``cases`` is always one flat
    list of rows with their ``design``.
    """
    comparison = Comparison.of(found)
    common = {
        "generated_by": f"activecath {__version__}",
        "method": comparison.method,
        "angle_tolerance_deg": comparison.angle_tolerance / DEG,
        "angles_deg": [angle_deg(a) for a in comparison.angles],
        "units": dict(COLUMN_UNITS),
    }
    cases = [case_row(c, s.design) | _curves(c) for s in comparison.studies for c in s.results]
    if comparison.single:
        return _design_header(comparison.studies[0]) | common | {"cases": cases}
    return common | {"designs": [_design_header(s) for s in comparison.studies], "cases": cases}
