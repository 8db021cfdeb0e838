"""Whole sweeps on dask: an in-process LocalCluster, kill -9 and resume, a dask scheduler + worker.

Every run here solves the same small sweep (96 points, 48 batches); each must store exactly
the points an uninterrupted run stores, once each, with the same numbers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sweep_cases import SMALL_EXPECTED, SMALL_INVALID

from activecath.studies.sweep import run_sweep

pytestmark = pytest.mark.slow  # worker processes start and import activecath (a few s per run)

SOLVE_TIME = "solve_time_ms"  # the one column that differs between runs


def _frame(out: Path) -> pd.DataFrame:
    frame = pd.read_parquet(out / "results")
    frame["model"] = frame["model"].astype(str)
    return frame.sort_values("point_id").reset_index(drop=True)


def assert_same_results(out: Path, reference: Path) -> None:
    """Same rows (unique ids, same count) and the same values, bit for bit, as the reference."""
    got, want = _frame(out), _frame(reference)
    assert got["point_id"].is_unique and len(got) == len(want) == SMALL_EXPECTED
    assert list(got["point_id"]) == list(want["point_id"])
    for column in want.columns.drop(SOLVE_TIME):
        if want[column].dtype.kind == "f":
            np.testing.assert_array_equal(got[column].to_numpy(), want[column].to_numpy(), err_msg=column)
        else:
            assert got[column].tolist() == want[column].tolist(), column


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "activecath.cli", "sweep", *args]


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def test_local_cluster_sweep_stores_every_point_once(reference_run, small_sweep):
    summary, out = reference_run
    assert summary.as_dict() == {"expected": SMALL_EXPECTED, "done": SMALL_EXPECTED, "failed": SMALL_INVALID,
                                 "skipped": 0, "out": str(out)}
    assert summary.errors == () and summary.computed == SMALL_EXPECTED
    frame = _frame(out)
    assert frame["point_id"].is_unique and len(frame) == SMALL_EXPECTED
    assert frame.groupby("model").size().to_dict() == {"constant_curvature": 48, "cosserat": 48}
    invalid = frame[frame["wires_all_routing_radius_mm"] == 12.0]
    assert (invalid["status"] == "invalid").all() and invalid["tip_x_mm"].isna().all()
    valid = frame[frame["wires_all_routing_radius_mm"] != 12.0]
    assert (valid["status"] == "ok").all() and valid["tip_x_mm"].notna().all()
    assert len(list((out / "results").rglob("*.parquet"))) == 48  # one file per batch
    # the same command again finds everything stored and solves nothing (no cluster started)
    again = run_sweep(small_sweep, out, progress=False, log=lambda line: None)
    assert again.as_dict()["skipped"] == SMALL_EXPECTED and again.computed == 0
    assert again.done == SMALL_EXPECTED


def test_kill_9_mid_run_then_resume_loses_and_doubles_nothing(reference_run, small_sweep, tmp_path):
    out = tmp_path / "out"
    # its own process group: SIGKILL reaches the client and its worker processes at once, as
    # when a job scheduler or a closed terminal ends the run
    run = subprocess.Popen(_cli(str(small_sweep), "--out", str(out), "--workers", "2", "--json"),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and run.poll() is None:
            if len(list((out / "results").glob("model=*/part-*.parquet"))) >= 3:
                break
            time.sleep(0.01)
        assert run.poll() is None, f"the run ended before it could be killed: {run.communicate()}"
        os.killpg(run.pid, signal.SIGKILL)
        run.wait(timeout=30)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
        run.communicate()
    stored_before = len(_frame(out))
    assert 0 < stored_before < SMALL_EXPECTED
    resumed = subprocess.run(_cli(str(small_sweep), "--out", str(out), "--workers", "2", "--json"),
                             capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert _last_json(resumed.stdout) == {"expected": SMALL_EXPECTED, "done": SMALL_EXPECTED,
                                          "failed": SMALL_INVALID, "skipped": stored_before, "out": str(out)}
    assert_same_results(out, reference_run[1])


def test_existing_dask_scheduler_and_worker_give_the_same_results(reference_run, small_sweep, tmp_path):
    """``dask scheduler`` and ``dask worker`` started here on 127.0.0.1, on free ports."""
    address_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    processes = []
    try:
        processes.append(subprocess.Popen(
            # --dashboard-address too: this dask opens :8787 on every interface despite --no-dashboard
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(address_file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        processes.append(subprocess.Popen(
            [*dask, "worker", "--scheduler-file", str(address_file), "--host", "127.0.0.1",
             "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "out"
        done = subprocess.run(_cli(str(small_sweep), "--out", str(out), "--scheduler", address, "--json"),
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        assert _last_json(done.stdout)["done"] == SMALL_EXPECTED
        assert_same_results(out, reference_run[1])
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_unreachable_scheduler_is_bad_input(small_sweep, tmp_path):
    import socket

    with socket.socket() as free:  # a port nobody listens on
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    quick = os.environ | {"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}  # dask's own setting
    done = subprocess.run(_cli(str(small_sweep), "--out", str(tmp_path / "out"), "--scheduler",
                               f"tcp://127.0.0.1:{port}"), capture_output=True, text=True, timeout=120, env=quick)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].startswith(f"activecath sweep: error: --scheduler tcp://127.0.0.1:{port}")


def test_results_read_the_same_in_duckdb(reference_run):
    duckdb = pytest.importorskip("duckdb")
    out = reference_run[1]
    query = f"""
        SELECT model, count(*) AS points, sum(CAST(NOT converged AS INT)) AS failed
        FROM read_parquet('{out}/results/*/*.parquet', hive_partitioning = true)
        GROUP BY model ORDER BY model
    """
    rows = duckdb.sql(query).fetchall()
    assert rows == [("constant_curvature", 48, SMALL_INVALID // 2), ("cosserat", 48, SMALL_INVALID // 2)]


# --- issue 22 item 1: two sweeps into one --out ---------------------------------------------
def _lock_held(out: Path) -> bool:
    """True when some process holds the folder's writer lock (probed without keeping it)."""
    import fcntl

    from activecath.studies.sweep.store import LOCK_NAME

    path = out / LOCK_NAME
    if not path.exists():
        return False
    with path.open("a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
        return False


def test_a_second_sweep_into_the_same_folder_refuses_and_nothing_is_doubled(reference_run, small_sweep, tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen(_cli(str(small_sweep), "--out", str(out), "--workers", "1", "--json"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not _lock_held(out) and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first.poll() is None, f"the first run ended before the second started: {first.communicate()}"
        second = subprocess.run(_cli(str(small_sweep), "--out", str(out), "--workers", "1", "--json"),
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2
        assert "another sweep is writing there (pid " in second.stderr and str(first.pid) in second.stderr
        assert second.stderr.count("\n") == 1
        stdout, stderr = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()
    assert first.returncode == 0, stderr
    assert _last_json(stdout)["done"] == SMALL_EXPECTED
    assert_same_results(out, reference_run[1])  # every point once


def test_a_resume_removes_rows_stored_twice(reference_run, small_sweep, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(reference_run[1], out)
    files = sorted((out / "results").rglob("part-*.parquet"))
    # what two unlocked writers left: each batch twice under another name, and one file holding
    # a new row beside a duplicated one (the partly doubled file is rewritten, not dropped)
    for file in files[:5]:
        shutil.copy(file, file.with_name(file.stem + "-again.parquet"))
    frame = pd.read_parquet(files[6])  # rows A, B: A stays, B moves to a file that repeats A
    frame.iloc[:1].to_parquet(files[6], index=False)
    pd.concat([frame.iloc[1:], frame.iloc[:1]]).to_parquet(files[6].with_name("part-zz-mixed.parquet"),
                                                           index=False)
    assert len(_frame(out)) == SMALL_EXPECTED + 11
    again = run_sweep(small_sweep, out, progress=False, log=lambda line: None)
    assert again.duplicates_removed == 11 and again.computed == 0 and again.done == SMALL_EXPECTED
    assert_same_results(out, reference_run[1])
    assert len(pd.read_parquet(files[6].with_name("part-zz-mixed.parquet"))) == 1  # B, kept
