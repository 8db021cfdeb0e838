"""A batch that cannot be solved (a worker lost) is reported, left missing, and solved by the rerun."""

from __future__ import annotations

import contextlib
import json

from sweep_cases import write

from activecath.cli.app import main
from activecath.studies.sweep import engine, solve

SWEEP = """
name = "three"
designs = ["two_section"]
models = ["constant_curvature"]
batch_size = 1
[actuation]
control = "tension"
[actuation.wires]
1 = [1.0, 2.0, 3.0]
"""


@contextlib.contextmanager
def _threads(scheduler, workers, log):
    """An in-process dask cluster (threads), so that the patched task below is the one that runs."""
    from distributed import Client, LocalCluster

    with LocalCluster(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client


def test_failed_batch_is_exit_3_then_the_rerun_completes(tmp_path, monkeypatch, capsys):
    path = write(tmp_path, SWEEP)
    out = tmp_path / "out"
    real = solve.solve_batch

    def lost_at_two_newtons(batch):
        if batch.actuations[0] == (2.0,):
            raise OSError("connection to the worker closed")
        return real(batch)

    monkeypatch.setattr(engine, "dask_client", _threads)
    monkeypatch.setattr(solve, "solve_batch", lost_at_two_newtons)
    assert main(["sweep", str(path), "--out", str(out), "--json"]) == 3
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"expected": 3, "done": 2, "failed": 0, "skipped": 0, "out": str(out)}
    assert "batch failed" in captured.err and "OSError: connection to the worker closed" in captured.err
    monkeypatch.setattr(solve, "solve_batch", real)
    assert main(["sweep", str(path), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"expected": 3, "done": 3, "failed": 0, "skipped": 2,
                                                   "out": str(out)}


def _no_cluster(scheduler, workers, log):
    raise AssertionError("a cluster was started for a single batch")


def test_single_batch_is_solved_here_with_the_clusters_rows(tmp_path, monkeypatch, capsys):
    import pyarrow.dataset as ds

    def rows(out):
        table = ds.dataset(out / "results", format="parquet", partitioning="hive").to_table()
        return {pid: (x, z, ok) for pid, x, z, ok in zip(*(table.column(c).to_pylist() for c in (
            "point_id", "tip_x_mm", "tip_z_mm", "converged")), strict=True)}

    monkeypatch.setattr(engine, "dask_client", _threads)
    assert main(["sweep", str(write(tmp_path, SWEEP)), "--out", str(tmp_path / "cluster"), "--json"]) == 0
    one_batch = tmp_path / "one"
    one_batch.mkdir()
    monkeypatch.setattr(engine, "dask_client", _no_cluster)
    assert main(["sweep", str(write(one_batch, SWEEP.replace("batch_size = 1", "batch_size = 3"))),
                 "--out", str(tmp_path / "here"), "--json"]) == 0
    capsys.readouterr()
    here, cluster = rows(tmp_path / "here"), rows(tmp_path / "cluster")
    assert len(here) == 3 and here == cluster


def test_single_batch_failing_here_is_exit_3_then_the_rerun_completes(tmp_path, monkeypatch, capsys):
    path = write(tmp_path, SWEEP.replace("batch_size = 1", "batch_size = 3"))
    out = tmp_path / "out"
    real = solve.solve_batch

    def lost(batch):
        raise OSError("out of memory")

    monkeypatch.setattr(engine, "dask_client", _no_cluster)
    monkeypatch.setattr(solve, "solve_batch", lost)
    assert main(["sweep", str(path), "--out", str(out), "--json"]) == 3
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"expected": 3, "done": 0, "failed": 0, "skipped": 0, "out": str(out)}
    assert "batch failed" in captured.err and "OSError: out of memory" in captured.err
    monkeypatch.setattr(solve, "solve_batch", real)
    assert main(["sweep", str(path), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["done"] == 3
