"""Render every report file in memory, then write each one atomically.

:func:`write_report` renders everything first (tables, text, PNGs) and only then writes each
file through :mod:`activecath.design.fileio` (temporary file + rename): an exception or an interrupt
before the writes leaves the folder untouched, one during them leaves every file either old or
new, never half-written.
"""

from __future__ import annotations

import json
from pathlib import Path

from ...design.fileio import write_bytes_atomic
from ..compare import Comparison, Study
from .markdown import report_markdown
from .paper import paper_table_for
from .rows import results_dict, table_csv

__all__ = ["DEFAULT_OUT", "FIGURES_NEED", "FIGURE_NAMES", "matplotlib_available", "render_report", "write_report"]

DEFAULT_OUT = Path("activecath-report")

FIGURE_NAMES: tuple[str, ...] = ("deflection.png", "shapes.png", "pull_vs_angle.png", "tension_vs_angle.png")


def render_report(found: Study | Comparison, *, figures: bool = True, dpi: int = 110) -> dict[str, bytes]:
    """Every output file's content, in memory: ``{file name: bytes}``, for one design or
    several side by side.

    Raises
    ------
    ModelUnavailableError
        ``figures=True`` without matplotlib (the ``[report]`` extra); the message says what to
        install.
    """
    comparison = Comparison.of(found)
    files: dict[str, bytes] = {
        "table.csv": table_csv(comparison).encode("utf-8"),
        "results.json": json.dumps(results_dict(comparison), indent=1, allow_nan=False).encode("utf-8"),
    }
    names: list[str] = []
    if figures:
        from ...models.extras import require

        require("matplotlib", "report", "the report's figures")
        from .. import figures as plots

        points = []
        for s in comparison.studies:  # the paper's printed points, named for their design
            paper = paper_table_for(s.catheter)
            of = "" if comparison.single else f" ({s.design})"
            points += [(f"{c.label}{of}", paper.angles_deg, c.values_mm) for c in paper.columns] \
                if paper is not None else []
        for name, build in (
            ("deflection.png", lambda: plots.deflection_figure(comparison)),
            ("shapes.png", lambda: plots.shapes_figure(comparison)),
            ("pull_vs_angle.png", lambda: plots.pull_figure(comparison, points)),
            ("tension_vs_angle.png", lambda: plots.tension_figure(comparison)),
        ):
            files[name] = plots.figure_png(build(), dpi=dpi)
            names.append(name)
    text = report_markdown(comparison, names)
    if not figures and not matplotlib_available():
        text += f"\n## Figures\n\n{FIGURES_NEED}\n"
    files["report.md"] = text.encode("utf-8")
    return files


#: What a report without figures says about them where matplotlib is missing.
FIGURES_NEED = ("The figures were not drawn: they need matplotlib, which is not installed here; "
                "install it with: pip install 'activecath[report]'")


def matplotlib_available() -> bool:
    """Whether the report's figures can be drawn here (the ``[report]`` extra)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def write_report(
    found: Study | Comparison, out_dir: str | Path = DEFAULT_OUT, *, figures: bool = True, dpi: int = 110
) -> dict[str, Path]:
    """Render everything (one design or several), then write each file atomically into ``out_dir``.

    Returns
    -------
    dict
        ``{file name: path written}``.
    """
    out = Path(out_dir)
    files = render_report(found, figures=figures, dpi=dpi)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for name, data in files.items():
        path = out / name
        write_bytes_atomic(path, data)
        written[name] = path
    return written
