"""Fixed-width text tables for the terminal: the one table helper of the CLI and the report.

Kept free of heavy imports (no matplotlib, no study at import time) so that the CLI can print
a table without loading what only ``compare`` needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ...design.units import MM

if TYPE_CHECKING:
    from ..compare import CaseResult, Comparison, Study

__all__ = ["case_cell", "format_cell", "summary_text", "text_table"]


def format_cell(value: Any) -> str:
    """A cell as text: floats to 4 decimals (4 significant digits when large), the rest as is."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:.4f}" if abs(value) < 1e5 else f"{value:.4g}"
    return str(value)


def text_table(headers: Sequence[Any], rows: Sequence[Sequence[Any]]) -> str:
    """Right-aligned columns under a dashed rule; cells through :func:`format_cell`."""
    cells = [[str(h) for h in headers]] + [[format_cell(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def case_cell(case: CaseResult, quantity: str, scale: float, digits: int, flag: str = "*") -> str:
    """One quantity of a case for a table: ``n/a`` (unavailable), ``failed`` (no numbers), the
    value in ``1/scale`` units, or the value followed by ``flag`` when it is not verified."""
    if case.status == "unavailable":
        return "n/a"
    if not case.has_result:
        return "failed"
    value = getattr(case, quantity) / scale
    if abs(value) < 0.5 * 10.0**-digits:
        value = 0.0  # a rounding-level negative (e.g. the straight catheter's -0.000) reads as 0
    text = f"{value:.{digits}f}"
    return text if case.usable else text + flag


def summary_text(found: Study | Comparison) -> str:
    """The terminal summary: shortening, pull and tension per model and angle, design by
    design, then (several designs) the designs side by side at the largest angle.

    A flagged (not verified) value is marked ``*``; the notes under the tables say why.
    """
    from ..compare import Comparison

    comparison = Comparison.of(found)
    if comparison.single:
        return _study_summary(comparison.studies[0])
    blocks = []
    for s in comparison.studies:
        rule = "=" * 8
        blocks.append(f"{rule} design {s.design} ({s.catheter.description or s.catheter.name}) {rule}\n\n"
                      + _study_summary(s))
    blocks.append(_designs_side_by_side(comparison))
    return "\n\n".join(blocks)


def _designs_side_by_side(comparison: Comparison) -> str:
    """Rows: models; columns: each design's shortening and tension at the largest angle."""
    import numpy as np

    from .rows import angle_deg

    top = int(np.argmax(comparison.angles))
    headers = ["model"] + [f"{d} {what}" for what in ("mm", "N") for d in comparison.designs]
    rows = []
    for m in comparison.model_names:
        cases = [s.result(m, top) for s in comparison.studies]
        rows.append([m] + [case_cell(c, "wire_shortening", MM, 3) for c in cases]
                    + [case_cell(c, "wire_tension", 1.0, 3) for c in cases])
    return (f"Designs side by side at {angle_deg(comparison.angles[top]):g} deg, wire {comparison.wire + 1}: "
            "shortening inside the catheter (mm) and tension (N)\n" + text_table(headers, rows))


def _study_summary(study: Study) -> str:
    """:func:`summary_text` of one design."""
    import numpy as np

    from .paper import paper_table_for
    from .rows import angle_deg

    names = study.model_names
    paper = paper_table_for(study.catheter)
    headers = ["angle_deg"] + names
    blocks = []
    for title, quantity, scale, digits in (
        ("Wire shortening inside the catheter, mm (Table II)", "wire_shortening", MM, 3),
        ("Pull at the puller incl. stretch, mm", "wire_pull", MM, 3),
        ("Wire tension, N", "wire_tension", 1.0, 3),
    ):
        rows = []
        for k in np.argsort(study.angles, kind="stable"):
            row = [f"{angle_deg(study.angles[k]):g}"]
            row += [case_cell(study.result(m, int(k)), quantity, scale, digits) for m in names]
            rows.append(row)
        extra_headers: list[str] = []
        if paper is not None and quantity == "wire_shortening":
            extra_headers = [f"paper:{c.short}" for c in paper.columns]
            for row in rows:
                a = float(row[0])
                j = next((j for j, pa in enumerate(paper.angles_deg) if abs(pa - a) < 1e-6), None)
                row += [c.printed[j] + ("†" if j in c.errata else "") if j is not None else ""
                        for c in paper.columns]
        blocks.append(title + "\n" + text_table(headers + extra_headers, rows))
    notes = [f"  {m.name}: unavailable — {m.reason}" for m in study.models if not m.available]
    notes += [f"  {c.model} at {angle_deg(c.target_angle):g} deg: {c.status} — {c.reason}"
              for c in study.results if c.status in ("failed", "not_converged")]
    text = "\n\n".join(blocks)
    legend = (["† printed value is a typo (see report.md)"] if paper is not None else []) + \
        (["* not converged (flagged; not used in the discussion)"]
         if any(c.has_result and not c.usable for c in study.results) else [])
    if legend:
        text += "\n" + "; ".join(legend)
    if notes:
        text += "\n\nNot available or not converged:\n" + "\n".join(notes)
    return text
