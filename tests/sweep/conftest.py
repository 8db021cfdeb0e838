"""Fixtures of the sweep tests: the small sweep file and an uninterrupted reference run."""

from __future__ import annotations

from pathlib import Path

import pytest
from sweep_cases import SMALL_SWEEP, write


@pytest.fixture(scope="session")
def small_sweep(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("sweepfile"), SMALL_SWEEP)


@pytest.fixture(scope="session")
def reference_run(small_sweep, tmp_path_factory):
    """An uninterrupted run of SMALL_SWEEP on an in-process LocalCluster (two processes)."""
    from activecath.studies.sweep import run_sweep

    out = tmp_path_factory.mktemp("reference")
    summary = run_sweep(small_sweep, out, workers=2, progress=False, log=lambda line: None)
    return summary, out
