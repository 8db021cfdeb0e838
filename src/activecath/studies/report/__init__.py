"""Tables and reports of a comparison study: CSV, JSON, Markdown and figures, written atomically.

One module per job:

- :mod:`.paper` — the paper's printed numbers (Table II, package data beside the design);
- :mod:`.rows` — a study as rows in edge units: ``table.csv`` and ``results.json``;
- :mod:`.prose` — the discussion generated from the numbers;
- :mod:`.markdown` — ``report.md``'s tables;
- :mod:`.terminal` — fixed-width tables (shared with the CLI) and the terminal summary;
- :mod:`.files` — render in memory, then write each file atomically.

Every function takes a :class:`~activecath.studies.compare.Study` (one design) or a
:class:`~activecath.studies.compare.Comparison` (several designs side by side, from
:func:`~activecath.studies.compare.run_comparison`); a comparison of one design gives exactly the files
of its study.

Files (in the output folder)
----------------------------
``table.csv``
    Long form, one row per design, model and angle; the unit is in every column name
    (:data:`~.rows.COLUMN_UNITS` spells out the rest: ``max_strain`` is a fraction).
``results.json``
    The same rows and their units, plus the curves (backbone, disks, wires), the models'
    assumptions and, for ``liu2020``, the paper's Table II (per design under ``designs``
    when there are several).
``report.md``
    The Table II-style tables (rows: angles, columns: models; with several designs, one table
    per model with the designs as columns and their differences), the paper's printed columns
    beside ours with the differences (``liu2020`` only), and a discussion generated from the
    numbers and the models' ``assumptions``.
``deflection.png``, ``shapes.png``, ``pull_vs_angle.png``, ``tension_vs_angle.png``
    See :mod:`activecath.studies.figures` (the ``[report]`` extra: matplotlib).

The names below are loaded on first use (PEP 562), so that ``activecath.studies.report.terminal``
costs the CLI no more than itself.
"""

from __future__ import annotations

from ... import lazy_exports

__all__ = [
    "COLUMN_UNITS",
    "CSV_COLUMNS",
    "DEFAULT_OUT",
    "FIGURE_NAMES",
    "LIU2020_TABLE_II",
    "PaperColumn",
    "PaperTable",
    "case_row",
    "case_rows",
    "discussion",
    "paper_table_for",
    "render_report",
    "report_markdown",
    "results_dict",
    "summary_text",
    "table_csv",
    "text_table",
    "write_report",
]

_WHERE = {
    "COLUMN_UNITS": "rows", "CSV_COLUMNS": "rows", "case_row": "rows", "case_rows": "rows",
    "results_dict": "rows", "table_csv": "rows",
    "LIU2020_TABLE_II": "paper", "PaperColumn": "paper", "PaperTable": "paper", "paper_table_for": "paper",
    "discussion": "prose",
    "report_markdown": "markdown",
    "summary_text": "terminal", "text_table": "terminal",
    "DEFAULT_OUT": "files", "FIGURE_NAMES": "files", "render_report": "files", "write_report": "files",
}


__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals(), __all__)
