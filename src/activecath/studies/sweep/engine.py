"""Run a sweep on dask.distributed: a local cluster of processes, or an existing scheduler.

The distribution is dask's, not ours: without an address a
:class:`distributed.LocalCluster` starts one single-threaded worker process per core on
127.0.0.1 (where only one batch is to be solved, it is solved in this process instead: one
batch runs on one worker anyway, and the cluster's start and stop take seconds); with
``scheduler="tcp://host:port"`` the same batches go to a cluster started with ``dask scheduler``
and ``dask worker``. The client ships each missing batch as one task
(:func:`activecath.studies.sweep.solve.solve_batch`), writes each finished batch as it arrives
(:class:`~activecath.studies.sweep.store.ResultStore`) and shows a tqdm bar on a terminal. The
workers need activecath installed (the same version: it is checked per batch), not the
client's file system.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ... import __version__
from .points import Batch, Plan, plan
from .spec import SweepError, read_sweep
from .store import ResultStore

__all__ = ["SweepSummary", "run_sweep"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepSummary:
    """What a run left in the folder (the CLI's final JSON line) and how long it took.

    ``done`` counts the stored points of this sweep, ``failed`` those among them with
    ``converged = false`` (invalid designs included), ``skipped`` those already stored when the
    run started; ``errors`` are batches that could not be solved (a worker lost, a version
    mismatch): their points are missing and a rerun tries them again.
    """

    expected: int
    done: int
    failed: int
    skipped: int
    out: str
    computed: int = 0
    seconds: float = 0.0
    errors: tuple[str, ...] = ()
    duplicates_removed: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"expected": self.expected, "done": self.done, "failed": self.failed,
                "skipped": self.skipped, "out": self.out}

    @property
    def complete(self) -> bool:
        return self.done == self.expected


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"activecath": __version__, "python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "pydantic", "pyarrow", "dask", "distributed", "mujoco"):
        with contextlib.suppress(PackageNotFoundError):
            out[name] = version(name)
    return out


def _record(the_plan: Plan, sweep_file: Path, text: str) -> dict[str, Any]:
    layout = the_plan.layout
    return {
        "format": "activecath-sweep/1",
        "name": the_plan.spec.name,
        "description": the_plan.spec.description,
        "sweep_id": the_plan.sweep_id,
        "expected": the_plan.expected,
        "batches": len(the_plan.batches),
        "duplicates_dropped": the_plan.duplicates,
        "parameters": layout.parameters,
        "control": layout.control,
        "wires": list(layout.wires),
        "sweep_file": str(sweep_file),
        "sweep_text": text,
        "sweep": the_plan.spec.model_dump(mode="json"),
        "versions": _versions(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None, log: Callable[[str], None]) -> Iterator[Any]:
    """A :class:`distributed.Client` on ``scheduler``, or on a new local cluster of processes."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:  # dask's connect timeout (distributed.comm.timeouts.connect, 30 s unless configured)
            client = Client(scheduler)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect ({type(exc).__name__})") from None
        try:
            client.wait_for_workers(1, timeout=120)
        except TimeoutError:
            client.close()
            raise SweepError(f"--scheduler {scheduler}: no worker joined within 120 s "
                             f"(start one with: dask worker {scheduler})") from None
        cluster = None
    else:
        n = workers or os.cpu_count() or 1
        dashboard = "127.0.0.1:0" if importlib.util.find_spec("bokeh") else None
        # one single-threaded process per core; numba threads too, so workers do not fight
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=dashboard, silence_logs=logging.ERROR,
                               env={"NUMBA_NUM_THREADS": "1"})
        client = Client(cluster)
    try:
        if "dashboard" in client.scheduler_info().get("services", {}):
            log(f"dask dashboard: {client.dashboard_link}")
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _pending(the_plan: Plan, stored_ids: set[str]) -> list[Batch]:
    """Batches with a point not stored yet (normally whole batches: they are written whole)."""
    from dataclasses import replace

    out = []
    for batch in the_plan.batches:
        missing = [i for i, pid in enumerate(batch.point_ids) if pid not in stored_ids]
        if len(missing) == len(batch.point_ids):
            out.append(batch)
        elif missing:  # a batch only partly stored (a folder edited by hand): solve the rest
            out.append(replace(batch, point_ids=tuple(batch.point_ids[i] for i in missing),
                               actuations=tuple(batch.actuations[i] for i in missing)))
    return out


def _stored(store: ResultStore, expected_ids: set[str]) -> dict[str, bool]:
    """``{point_id: converged}`` of the stored points of this sweep (unique ids)."""
    table = store.stored()
    pairs = zip(table.column("point_id").to_pylist(), table.column("converged").to_pylist(), strict=True)
    return {pid: bool(ok) for pid, ok in pairs if pid in expected_ids}


def _solve_here(batch: Batch, store: ResultStore, errors: list[str]) -> int:
    """Solve ``batch`` in this process and store it; a failure is recorded as a lost batch
    would be (the rerun retries it). Returns the rows stored."""
    from . import solve

    try:
        _, table = solve.solve_batch(batch)
    except Exception as exc:  # as a failed task of the cluster: reported, the batch left missing
        errors.append(f"batch {batch.batch_id} ({batch.design}, {batch.model}): {type(exc).__name__}: {exc}")
        return 0
    store.write_batch(table, batch.model, batch.batch_id)
    return table.num_rows


def run_sweep(
    sweep_file: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
) -> SweepSummary:
    """Run (or resume) the sweep of ``sweep_file`` into the folder ``out``.

    Parameters
    ----------
    sweep_file : path
        The sweep file (TOML, see :mod:`activecath.studies.sweep.spec`).
    out : path
        Result folder: ``sweep.json`` and the Parquet dataset ``results/``.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:port``); default a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default one per core).
    force : bool
        Start over in a folder that holds another sweep's results.
    progress : bool, optional
        tqdm bar on stderr; default only when stderr is a terminal.
    log : callable, optional
        Receives one-line notes (the dashboard link); default: print to stderr.

    Returns
    -------
    SweepSummary

    Raises
    ------
    SweepError
        A bad sweep file, an unusable ``out``, a folder of another sweep, an unreachable
        scheduler, or another run writing into ``out`` (one writer per folder).
    """
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    if scheduler is not None and workers is not None:
        raise SweepError("--workers: only for the local cluster; an existing cluster has its own workers")
    if workers is not None and workers < 1:
        raise SweepError(f"--workers {workers}: must be >= 1")
    started = time.perf_counter()
    sweep_file = Path(sweep_file)
    spec, text = read_sweep(sweep_file)
    try:
        the_plan = plan(spec, sweep_file.parent)
    except SweepError as exc:  # a base design's or a variation's error: name the sweep file too
        raise SweepError(f"{sweep_file}: {exc}") from None
    store = ResultStore(out)
    with store.writer_lock():  # one writer per folder: a second run refuses, naming the first
        return _run_locked(the_plan, sweep_file, text, store, out, scheduler=scheduler, workers=workers,
                           force=force, progress=progress, log=log, started=started)


def _run_locked(the_plan: Plan, sweep_file: Path, text: str, store: ResultStore, out: Any, *,
                scheduler: str | None, workers: int | None, force: bool, progress: bool | None,
                log: Callable[[str], None], started: float) -> SweepSummary:
    """:func:`run_sweep`'s work, holding the folder's writer lock."""
    from tqdm import tqdm

    spec = the_plan.spec
    store.prepare(_record(the_plan, sweep_file.resolve(), text), force=force)
    duplicates = store.remove_duplicates()
    if duplicates:
        log(f"{out}: removed {duplicates} rows stored twice (each point is now stored once)")
    expected_ids = {pid for b in the_plan.batches for pid in b.point_ids}
    stored_ids = set(_stored(store, expected_ids))
    skipped = len(stored_ids)
    pending = _pending(the_plan, stored_ids)
    errors: list[str] = []
    computed = 0
    if pending and scheduler is None and len(pending) == 1:
        # one batch runs on one single-threaded worker anyway: solving it here spares the
        # start and stop of a local cluster of processes (seconds) and gives the same rows
        computed = _solve_here(pending[0], store, errors)
    elif pending:
        from distributed import as_completed

        from .solve import solve_batch

        show = sys.stderr.isatty() if progress is None else progress
        with dask_client(scheduler, workers, log) as client, \
                tqdm(total=sum(len(b.point_ids) for b in pending), unit="pt", desc=spec.name,
                     disable=not show, file=sys.stderr, dynamic_ncols=True) as bar:
            futures = client.map(solve_batch, pending, pure=False)
            batches = {f.key: b for f, b in zip(futures, pending, strict=True)}
            for future in as_completed(futures):
                batch = batches[future.key]
                if future.status != "finished":
                    errors.append(f"batch {batch.batch_id} ({batch.design}, {batch.model}): "
                                  f"{type(future.exception()).__name__}: {future.exception()}")
                else:
                    version, table = future.result()
                    if version != __version__:
                        errors.append(f"batch {batch.batch_id}: a worker runs activecath {version}, "
                                      f"this client {__version__}")
                    else:
                        store.write_batch(table, batch.model, batch.batch_id)
                        computed += table.num_rows
                future.release()
                bar.update(len(batch.point_ids))
    final = _stored(store, expected_ids)
    return SweepSummary(expected=the_plan.expected, done=len(final), failed=sum(not ok for ok in final.values()),
                        skipped=skipped,
                        out=str(out), computed=computed, seconds=time.perf_counter() - started,
                        errors=tuple(errors), duplicates_removed=duplicates)
