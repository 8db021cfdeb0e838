"""``report.md``: the Table II-style tables, the paper's columns beside ours, the discussion.

A cell shows the model's own number; a flagged case shows its number marked
``(not converged)``, a failed one ``failed``, an unavailable one ``n/a``.

One design: tables with the angles as rows and the models as columns. Several designs (a
:class:`~activecath.studies.compare.Comparison`): a table of the designs, then every quantity model by
model with the designs as columns and each design's difference from the first, the paper's
Table II beside the one design it belongs to, and a discussion of the designs per model
followed by each design's own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ... import __version__
from ...design.units import DEG, MM, MS
from ..compare import CaseResult, Comparison, Study
from .paper import PaperTable, common_angles, paper_table_for
from .prose import assumptions_paragraph, design_discussion, discussion, ours, paper_sentences
from .rows import angle_deg
from .terminal import case_cell

__all__ = ["method_sentence", "paper_rows", "report_markdown"]

#: How each ``--method`` drives a model, in one sentence of the report's introduction.
_METHOD_TEXT = {
    "auto": "each model's own inverse where it has one, verified by a tension-driven forward solve "
            "(converged, on target, no less tension than the previous angle), otherwise the "
            "continuation search",
    "inverse": "each model's own inverse, verified by a tension-driven forward solve",
    "search": "the same continuation search for every model (no model's own inverse is used)",
}
_SEARCH_TEXT = ("the continuation search raises the wire's tension from the previous angle's in "
                "steps of at most 15° of tip turn, each forward solve warm-started from the last and "
                "accepted only if converged and continuous, then finds the tension by Brent's method "
                "within the last step")


def method_sentence(method: str) -> str:
    """What ``method`` did, for the introduction (see :mod:`activecath.studies.compare`)."""
    return f"Method `{method}`: {_METHOD_TEXT.get(method, method)}; {_SEARCH_TEXT} (see `docs/compare.md`)."


def _cell(case: CaseResult, quantity: str, scale: float, digits: int) -> str:
    return case_cell(case, quantity, scale, digits, " (not converged)")


def _header(names: Sequence[str]) -> list[str]:
    return ["| θ (°) | " + " | ".join(f"`{m}`" for m in names) + " |", "|---:|" + "---:|" * len(names)]


def _quantity_table(study: Study, quantity: str, scale: float, digits: int) -> list[str]:
    names = study.model_names
    lines = _header(names)
    for k in np.argsort(study.angles, kind="stable"):
        cells = [f"{angle_deg(study.angles[k]):g}"] + [
            _cell(study.result(m, int(k)), quantity, scale, digits) for m in names]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _tip_table(study: Study) -> list[str]:
    names = study.model_names
    lines = _header(names)
    for k in np.argsort(study.angles, kind="stable"):
        cells = [f"{angle_deg(study.angles[k]):g}"]
        for m in names:
            c = study.result(m, int(k))
            if not c.has_result:
                cells.append("n/a" if c.status == "unavailable" else "failed")
            else:
                x, y, z = c.tip_position / MM
                cells.append(f"({x:.3f}, {y:.3f}, {z:.3f})" + ("" if c.usable else " (not converged)"))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def paper_rows(study: Study, table: PaperTable) -> list[str]:
    """The paper's printed columns beside ours with the differences (Markdown lines)."""
    idx = common_angles(table, study.angles)
    if not idx:
        return []
    header = ["θ (°)"]
    for c in table.columns:
        header += [f"paper: {c.label}", f"ours: `{c.counterpart}`", "ours − paper"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
    notes: list[str] = []
    for j, k in sorted(idx.items()):
        cells = [f"{table.angles_deg[j]:g}"]
        for c in table.columns:
            printed = c.printed[j]
            if j in c.errata:
                printed += " †"
                notes.append(f"† {table.angles_deg[j]:g}°, {c.label}: {c.errata[j][1]} (shown as printed; "
                             "differences are to the printed value).")
            value = ours(study, c.counterpart, k)
            if value is None:
                cells += [printed, "n/a", ""]
            else:
                d = value - c.values_mm[j]
                cells += [printed, f"{value:.3f}", f"{d:+.3f} ({d / c.values_mm[j] * 100:+.1f} %)"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + ([""] + notes if notes else [])


def _md_escape(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _models_table(studies: Sequence[Study], with_design: bool = False) -> list[str]:
    first = "| design " if with_design else ""
    lines = [first + "| model | status | how it was driven | setup (ms, incl. JIT) | note |",
             ("|---" if with_design else "") + "|---|---|---|---:|---|"]
    for study in studies:
        for m in study.models:
            cases = study.for_model(m.name)
            methods = sorted({c.method for c in cases if c.method})
            status = "unavailable" if not m.available else f"{sum(c.usable for c in cases)}/{len(cases)} verified"
            notes = sorted({c.reason for c in cases if c.reason and c.status != "unavailable"})
            note = m.reason if not m.available else "; ".join(notes)
            setup = f"{m.setup_time / MS:.0f}" if math.isfinite(m.setup_time) else "—"
            lines.append((f"| `{study.design}` " if with_design else "")
                         + f"| `{m.name}` | {status} | {', '.join(methods) or '—'} | {setup} | {_md_escape(note)} |")
    return lines


def report_markdown(found: Study | Comparison, figures: Sequence[str] = ()) -> str:
    """``report.md``: tables, the paper's columns beside ours (``liu2020``), discussion; for
    several designs, the designs side by side model by model (see the module docstring)."""
    comparison = Comparison.of(found)
    if not comparison.single:
        return _comparison_markdown(comparison, figures)
    study = comparison.studies[0]
    cat = study.catheter
    w = study.wire
    lines = [
        f"# Model comparison: `{cat.name}`",
        "",
        f"{cat.description}".strip(),
        "",
        f"Wire {w + 1} (at {cat.wire_angles[w] / DEG:g}°) is pulled, the other wires are left "
        f"free, until the tip has turned by each target angle relative to the base "
        f"(tolerance {study.angle_tolerance / DEG:.2g}°). {method_sentence(study.method)} "
        f"Generated by activecath {__version__}.",
        "",
        "## Models",
        "",
        *_models_table([study]),
        "",
        f"## {_QUANTITIES[0][1]}",
        "",
        f"Straight inside length ({cat.wire_inside_lengths[w] / MM:g} mm) minus the wire's geometric "
        "path length in the bent catheter; the wire's stretch is not included (as in the paper).",
        "",
        *_quantity_table(study, _QUANTITIES[0][0], *_QUANTITIES[0][2:]),
    ]
    table = paper_table_for(cat)
    sentences: list[str] = []
    if table is not None:
        sentences = paper_sentences(study, table)
        lines += ["", "## The paper's Table II beside ours", "", f"Source: {table.source}. "
                  "Printed values reproduced exactly; differences are ours minus printed, mm.", ""]
        lines += paper_rows(study, table) or ["(no common angles)"]
    for quantity, heading, scale, digits in _QUANTITIES[1:3]:
        lines += ["", f"## {heading}", "", *_quantity_table(study, quantity, scale, digits)]
    lines += ["", "## Tip position (x, y, z) in the base frame (mm)", "", *_tip_table(study)]
    for quantity, heading, scale, digits in _QUANTITIES[3:]:
        lines += ["", f"## {heading}", "", *_quantity_table(study, quantity, scale, digits)]
    lines += ["", "## Discussion", ""]
    for paragraph in sentences + discussion(study):
        if paragraph:
            lines += [paragraph, ""]
    return _finish(lines, figures)


def _finish(lines: list[str], figures: Sequence[str]) -> str:
    if figures:
        lines += ["## Figures", ""]
        for name in figures:
            lines += [f"![{name}]({name})", ""]
    return "\n".join(lines).rstrip() + "\n"


# --- several designs ------------------------------------------------------------------------
#: The quantities of the per-model tables: (CaseResult attribute, heading, scale, digits).
_QUANTITIES = (
    ("wire_shortening", "Wire shortening inside the catheter (mm) — the paper's Table II quantity", MM, 3),
    ("wire_pull", "Pull at the puller (mm) — including the wire's stretch", MM, 3),
    ("wire_tension", "Wire tension (N)", 1.0, 3),
    ("max_strain", "Largest backbone surface strain (%; `max_strain` in table.csv is the same as a fraction)",
     0.01, 3),
    ("solve_time", "Time to reach each angle (ms; one-time setup and JIT compilation excluded, see Models)",
     MS, 1),
)


def _designs_table(comparison: Comparison) -> list[str]:
    """What each design is: the geometry and the closed forms that set its pull and tension."""
    w = comparison.wire
    lines = ["| design | name | length (mm) | sections | wires | pulled wire: angle (°), routing radius (mm), "
             "guided | inside length (mm) | EI (N·mm²) | beam law (N/°) | description |",
             "|---|---|---:|---:|---:|---|---:|---:|---:|---|"]
    for s in comparison.studies:
        cat = s.catheter
        wire = cat.wires[w]
        lines.append(
            f"| `{s.design}` | `{cat.name}` | {cat.length / MM:g} | {len(cat.sections)} | {cat.wire_count} | "
            f"{w + 1}: {wire.angle / DEG:g}, {wire.routing_radius / MM:g}, {'yes' if wire.guided else 'no'} | "
            f"{cat.wire_inside_lengths[w] / MM:g} | {cat.backbone.bending_stiffness / MM**2:.4g} | "
            f"{cat.tension_per_degree[w]:.4g} | {_md_escape(cat.description)} |")
    return lines


def _difference(case: CaseResult, base: CaseResult, quantity: str, scale: float, digits: int) -> str:
    """``case - base`` in the table's unit and in %, for two verified cases at a bent target;
    else empty (at 0° both are straight: nothing to compare, and rounding noise is no
    difference)."""
    if not (case.usable and base.usable) or case.target_angle == 0.0:
        return ""
    a, b = getattr(case, quantity) / scale, getattr(base, quantity) / scale
    rel = f" ({(a - b) / b * 100:+.1f} %)" if b != 0 else ""
    return f"{a - b:+.{digits}f}{rel}"


def _design_columns(comparison: Comparison) -> tuple[list[str], list[str]]:
    designs = comparison.designs
    diffs = [f"`{d}` − `{designs[0]}`" for d in designs[1:]]
    header = ["θ (°)"] + [f"`{d}`" for d in designs] + diffs
    return ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)], designs


def _model_design_table(comparison: Comparison, model: str, quantity: str, scale: float, digits: int) -> list[str]:
    """Rows: angles; columns: the designs, then each design's difference from the first."""
    lines, _ = _design_columns(comparison)
    for k in np.argsort(comparison.angles, kind="stable"):
        cases = [s.result(model, int(k)) for s in comparison.studies]
        cells = [f"{angle_deg(comparison.angles[k]):g}"] + [_cell(c, quantity, scale, digits) for c in cases]
        cells += [_difference(c, cases[0], quantity, scale, digits) for c in cases[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _model_tip_table(comparison: Comparison, model: str) -> list[str]:
    """Tip positions per design, and each one's distance from the first design's tip."""
    designs = comparison.designs
    header = ["θ (°)"] + [f"`{d}`" for d in designs] + [f"distance `{d}` to `{designs[0]}`" for d in designs[1:]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
    for k in np.argsort(comparison.angles, kind="stable"):
        cases = [s.result(model, int(k)) for s in comparison.studies]
        cells = [f"{angle_deg(comparison.angles[k]):g}"]
        for c in cases:
            if not c.has_result:
                cells.append("n/a" if c.status == "unavailable" else "failed")
            else:
                x, y, z = c.tip_position / MM
                cells.append(f"({x:.3f}, {y:.3f}, {z:.3f})" + ("" if c.usable else " (not converged)"))
        cells += [f"{np.linalg.norm(c.tip_position - cases[0].tip_position) / MM:.3f}"
                  if c.usable and cases[0].usable else "" for c in cases[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _comparison_markdown(comparison: Comparison, figures: Sequence[str]) -> str:
    designs = comparison.designs
    w = comparison.wire
    names = comparison.model_names
    lines = [
        f"# Model comparison of {len(designs)} designs: " + ", ".join(f"`{d}`" for d in designs),
        "",
        f"In every design wire {w + 1} is pulled, the other wires are left free, until the tip has "
        f"turned by each target angle relative to the base (tolerance {comparison.angle_tolerance / DEG:.2g}°). "
        f"{method_sentence(comparison.method)} Each quantity is shown model by model with the designs side "
        f"by side and each design's difference from the first (`{designs[0]}`), verified results only. "
        f"Generated by activecath {__version__}.",
        "",
        "## Designs",
        "",
        *_designs_table(comparison),
        "",
        "## Models",
        "",
        *_models_table(comparison.studies, with_design=True),
    ]
    for quantity, heading, scale, digits in _QUANTITIES[:3]:
        lines += ["", f"## {heading}"]
        for m in names:
            lines += ["", f"### `{m}`", "", *_model_design_table(comparison, m, quantity, scale, digits)]
        if quantity == "wire_shortening":
            lines += _paper_sections(comparison)
    lines += ["", "## Tip position (x, y, z) in the base frame (mm)"]
    for m in names:
        lines += ["", f"### `{m}`", "", *_model_tip_table(comparison, m)]
    for quantity, heading, scale, digits in _QUANTITIES[3:]:
        lines += ["", f"## {heading}"]
        for m in names:
            lines += ["", f"### `{m}`", "", *_model_design_table(comparison, m, quantity, scale, digits)]
    lines += ["", "## Discussion", "", "### The designs compared, model by model", ""]
    for paragraph in design_discussion(comparison):
        lines += [paragraph, ""]
    for s in comparison.studies:
        table = paper_table_for(s.catheter)
        lines += [f"### Design `{s.design}`", ""]
        for paragraph in (paper_sentences(s, table) if table is not None else []) + \
                discussion(s, assumptions=False):
            if paragraph:
                lines += [paragraph, ""]
    why = assumptions_paragraph(comparison.studies[0], names)
    if why:
        lines += ["### What each model assumes", "", why, ""]
    return _finish(lines, figures)


def _paper_sections(comparison: Comparison) -> list[str]:
    """The paper's Table II beside the one design it belongs to (``liu2020`` as built in)."""
    lines: list[str] = []
    for s in comparison.studies:
        table = paper_table_for(s.catheter)
        if table is None:
            continue
        others = [d for d in comparison.designs if d != s.design]
        lines += ["", f"## The paper's Table II beside `{s.design}` (that design only)", "",
                  f"Source: {table.source}. Printed values reproduced exactly; differences are ours minus "
                  f"printed, mm. The paper's numbers are for `{s.catheter.name}` as built in, so they are not "
                  f"set beside {', '.join(f'`{d}`' for d in others)}.", ""]
        lines += paper_rows(s, table) or ["(no common angles)"]
    return lines
