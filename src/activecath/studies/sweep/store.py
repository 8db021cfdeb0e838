"""The result folder: ``sweep.json`` and a hive-partitioned Parquet dataset under ``results/``.

Layout of ``DIR``::

    sweep.json                               the sweep file, its id, versions, the expected count
    results/model=cosserat/part-*.parquet    one file per finished batch (hive partitions)
    .activecath-sweep.lock                   the writer's lock (who holds it: pid, host, start)

Each batch is one Parquet file with a basename unique to the batch and the run, written to a
hidden temporary name and renamed: a reader, or a run killed at any moment (SIGKILL included),
sees a batch whole or not at all, so a rerun computes exactly the missing batches — nothing
lost, nothing doubled. One process writes a folder at a time: a run holds an exclusive
``fcntl.flock`` on the lock file for its whole length (the kernel drops it when the process
ends, however it ends), and a second run into the same folder refuses at once, naming the
holder. Rows stored twice all the same (a folder written by an activecath before the lock, or
copied by hand) are removed when a run resumes. Read the folder with ``pyarrow.dataset.dataset(DIR / "results",
partitioning="hive")``, ``pandas.read_parquet`` or duckdb's ``read_parquet(...,
hive_partitioning = true)``.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import socket
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from ...design.fileio import write_bytes_atomic, write_text_atomic
from .spec import SweepError

__all__ = ["LOCK_NAME", "ResultStore"]

#: The writer's lock file in the output folder (hidden; never removed: removing a lock file
#: another process is about to take would let two writers in).
LOCK_NAME = ".activecath-sweep.lock"


class ResultStore:
    """One sweep's output folder.

    Parameters
    ----------
    out : path
        The folder (``--out``); created when missing.
    """

    def __init__(self, out: str | os.PathLike[str]) -> None:
        self.out = Path(out)
        self.results = self.out / "results"
        self.record_path = self.out / "sweep.json"

    # --- one writer at a time ----------------------------------------------------------------
    @contextlib.contextmanager
    def writer_lock(self) -> Iterator[None]:
        """Hold the folder's writer lock while the block runs; refuse if another process holds it.

        Raises
        ------
        SweepError
            ``--out`` is not a usable folder, or another run is writing there.
        """
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"--out {self.out}: exists and is not a folder")
        lock_path = self.out / LOCK_NAME
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise SweepError(f"--out {self.out}: cannot write there: {exc.strerror or exc}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
                raise SweepError(
                    f"--out {self.out}: another sweep is writing there ({holder}); wait until it ends "
                    f"(then the same command resumes, solving only what is missing) or give another --out"
                ) from None
            os.ftruncate(fd, 0)
            started = datetime.now(UTC).isoformat(timespec="seconds")
            os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {started}\n".encode(), 0)
            yield
        finally:
            os.close(fd)  # closing the last descriptor releases the flock

    # --- the sweep record ------------------------------------------------------------------
    def prepare(self, record: dict[str, Any], *, force: bool = False) -> None:
        """Make the folder ready for ``record``'s sweep, or refuse a folder of another sweep.

        The same sweep (same ``sweep_id``: same points, batches and activecath version) resumes;
        anything else is refused unless ``force``, which deletes ``results/`` and
        ``sweep.json`` (and nothing else in the folder) to start over.

        Raises
        ------
        SweepError
            ``--out`` is not a usable folder, or holds another sweep's results.
        """
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"--out {self.out}: exists and is not a folder")
        old = self._read_record()
        if not force:
            if old is not None and old.get("sweep_id") != record["sweep_id"]:
                raise SweepError(
                    f"--out {self.out}: holds results of a different sweep ({old.get('name')!r} from "
                    f"{old.get('sweep_file')}, activecath {old.get('versions', {}).get('activecath')}); "
                    f"the sweep file, a base design or the activecath version changed: use --force to "
                    f"start over or another --out"
                )
            if old is None and self.results.exists() and any(self.results.iterdir()):
                raise SweepError(f"--out {self.out}: has results/ but no sweep.json; use --force to start over")
        if force:
            shutil.rmtree(self.results, ignore_errors=True)
            self.record_path.unlink(missing_ok=True)
            old = None
        try:
            self.results.mkdir(parents=True, exist_ok=True)
            self.clear_partial()
            if old is None:
                write_text_atomic(self.record_path, json.dumps(record, indent=2) + "\n")
        except OSError as exc:
            raise SweepError(f"--out {self.out}: cannot write there: {exc.strerror or exc}") from None

    def _read_record(self) -> dict[str, Any] | None:
        if not self.record_path.is_file():
            return None
        try:
            return json.loads(self.record_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise SweepError(f"{self.record_path}: unreadable ({exc}); use --force to start over") from None

    # --- results -----------------------------------------------------------------------------
    def dataset(self) -> ds.Dataset | None:
        """The results as a :class:`pyarrow.dataset.Dataset` (``model`` from the folder names)."""
        if not self.results.is_dir() or not any(self.results.rglob("*.parquet")):
            return None
        return ds.dataset(self.results, format="parquet", partitioning="hive")

    def stored(self, columns: tuple[str, ...] = ("point_id", "converged")) -> pa.Table:
        """The stored rows' ``columns`` (all rows of every finished batch)."""
        data = self.dataset()
        if data is None:
            return pa.table({c: pa.array([], type=pa.string() if c == "point_id" else pa.bool_())
                             for c in columns})
        return data.to_table(columns=list(columns))

    def write_batch(self, table: pa.Table, model: str, batch_id: str) -> Path:
        """Write one batch's rows atomically into the ``model=...`` partition; returns the file.

        The Parquet bytes go through :func:`activecath.design.fileio.write_bytes_atomic` (a hidden
        temporary file in the same folder, fsync, rename), so the name appears only when the
        whole file is there.
        """
        if not re.fullmatch(r"[A-Za-z0-9_]+", model):  # a registry name: safe as a folder name
            raise RuntimeError(f"sweep: model name {model!r} cannot name a partition")
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        target = self.results / f"model={model}" / f"part-{batch_id[:16]}-{uuid.uuid4().hex[:8]}.parquet"
        write_bytes_atomic(target, sink.getvalue().to_pybytes())
        return target

    def remove_duplicates(self) -> int:
        """Delete rows whose ``point_id`` is stored already; returns how many were removed.

        Files are visited in name order; a file whose every row is stored already is deleted, one
        with some such rows is rewritten (atomically) without them. Call it holding the lock.
        """
        seen: set[str] = set()
        removed = 0
        for file in sorted(self.results.glob("model=*/part-*.parquet")):
            ids = pq.read_table(file, columns=["point_id"]).column("point_id").to_pylist()
            keep = []
            for pid in ids:
                keep.append(pid not in seen)
                seen.add(pid)
            dropped = keep.count(False)
            if dropped == len(ids):
                file.unlink()
            elif dropped:
                table = pq.read_table(file).filter(pa.array(keep))
                sink = pa.BufferOutputStream()
                pq.write_table(table, sink, compression="zstd")
                write_bytes_atomic(file, sink.getvalue().to_pybytes())
            removed += dropped
        return removed

    def clear_partial(self) -> None:
        """Remove temporary files a killed run left (hidden, never read as results)."""
        for leftover in self.results.glob("model=*/.*.tmp"):
            leftover.unlink(missing_ok=True)
