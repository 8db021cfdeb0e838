"""Design x actuation sweeps on dask.distributed, stored as a resumable Parquet dataset.

A sweep file (TOML, :mod:`.spec`) names base designs, the design fields to vary (grid or
Sobol, by design-file path), the actuations and the models. :func:`run_sweep` cuts it into
batches (:mod:`.points`), solves them with each model's ``solve_batch`` on a local or existing
dask cluster (:mod:`.engine`, :mod:`.solve`) and writes each finished batch atomically into
``DIR/results/`` (:mod:`.store`), so a killed run resumes where it stopped::

    from activecath.studies.sweep import run_sweep
    summary = run_sweep("examples/sweeps/two_section_lengths.toml", "lengths-out")
    summary.as_dict()   # {"expected": ..., "done": ..., "failed": ..., "skipped": ..., "out": ...}

This package imports dask and pyarrow only when a sweep runs (the CLI registers the command
through :mod:`.command`, which imports neither).
"""

from __future__ import annotations

from typing import Any

__all__ = ["SweepError", "SweepSummary", "plan", "read_sweep", "run_sweep"]

_LAZY = {
    "SweepError": ".spec",
    "read_sweep": ".spec",
    "plan": ".points",
    "SweepSummary": ".engine",
    "run_sweep": ".engine",
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name], __name__), name)
