"""``activecath sweep FILE.toml --out DIR``: the command line of :mod:`activecath.studies.sweep`.

:func:`register` adds the subcommand; it imports nothing heavy, so that every other command
starts without dask or pyarrow.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["register"]


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..studies.sweep.engine import run_sweep

    summary = run_sweep(args.file, args.out, scheduler=args.scheduler, workers=args.workers,
                        force=args.force)
    if not args.json:
        rate = summary.computed / summary.seconds if summary.seconds > 0 else 0.0
        print(f"{summary.out}: {summary.done} of {summary.expected} points stored "
              f"({summary.failed} not converged or invalid; {summary.skipped} were already there; "
              f"{summary.computed} solved now in {summary.seconds:.1f} s, {rate:.0f} points/s)")
    for error in summary.errors[:5]:
        print(f"activecath sweep: batch failed: {' '.join(error.split())}", file=sys.stderr)
    print(json.dumps(summary.as_dict()))
    # 0 when every point is stored (failed points are results: see the 'failed' count);
    # 3 when some could not be solved at all (rerun the same command to retry them)
    return 0 if summary.complete else 3


def register(subparsers: Any) -> None:
    """Add ``sweep`` to the CLI's subparsers."""
    p = subparsers.add_parser(
        "sweep", help="design x actuation sweep on a dask cluster, to a resumable Parquet dataset",
        description="Solve every point of the sweep FILE (base designs, varied design fields, "
        "actuations, models) on a local dask cluster or an existing one, and store one row per "
        "point under DIR/results/ (Parquet, one folder per model). Rerun the same command after "
        "an interruption: only missing points are solved. The last line printed is JSON: "
        '{"expected", "done", "failed", "skipped", "out"}. Exit status 0 when every point is '
        "stored (points that did not converge are stored and counted as failed), 2 for bad input, "
        "3 when some batches could not be solved.",
    )
    p.add_argument("file", metavar="FILE.toml", help="the sweep file (see docs/sweeps.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="result folder (created; resumed when it holds this sweep)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing dask scheduler, e.g. tcp://127.0.0.1:8786 (default: a local cluster)")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per core)")
    p.add_argument("--force", action="store_true", help="start over when DIR holds another sweep's results")
    p.add_argument("--json", action="store_true", help="print only the final JSON line")
    p.set_defaults(func=cmd_sweep)
