"""The result folder: atomic batch files, the sweep record, refusing another sweep's folder."""

from __future__ import annotations

import json

import pyarrow as pa
import pytest

from activecath.studies.sweep.spec import SweepError
from activecath.studies.sweep.store import ResultStore


def _table(ids):
    return pa.table({"point_id": ids, "converged": [True] * len(ids)})


def test_batches_land_whole_in_hive_partitions(tmp_path):
    store = ResultStore(tmp_path / "out")
    store.prepare({"sweep_id": "a", "name": "t"})
    first = store.write_batch(_table(["p1", "p2"]), "cosserat", "b" * 32)
    store.write_batch(_table(["p3"]), "constant_curvature", "c" * 32)
    assert first.parent.name == "model=cosserat" and first.name.startswith("part-bbbbbbbbbbbbbbbb-")
    # a second file of the same batch (e.g. a rerun after an edited folder) never overwrites the first
    again = store.write_batch(_table(["p4"]), "cosserat", "b" * 32)
    assert again != first and first.exists()
    table = store.dataset().to_table()
    assert sorted(table.column("point_id").to_pylist()) == ["p1", "p2", "p3", "p4"]
    assert set(table.column("model").to_pylist()) == {"cosserat", "constant_curvature"}


def test_a_half_written_batch_is_never_read_and_is_cleared(tmp_path):
    store = ResultStore(tmp_path / "out")
    store.prepare({"sweep_id": "a"})
    store.write_batch(_table(["p1"]), "cosserat", "b" * 32)
    leftover = store.results / "model=cosserat" / ".part-x.parquet.abc.tmp"  # as a SIGKILL leaves it
    leftover.write_bytes(b"PAR1 truncated")
    assert store.stored().column("point_id").to_pylist() == ["p1"]
    store.prepare({"sweep_id": "a"})
    assert not leftover.exists()
    assert store.stored().column("point_id").to_pylist() == ["p1"]


def test_another_sweeps_folder_is_refused_unless_forced(tmp_path):
    out = tmp_path / "out"
    store = ResultStore(out)
    store.prepare({"sweep_id": "a", "name": "first"})
    store.write_batch(_table(["p1"]), "cosserat", "b" * 32)
    (out / "notes.txt").write_text("mine")
    store.prepare({"sweep_id": "a", "name": "first"})  # the same sweep resumes
    with pytest.raises(SweepError, match=r"holds results of a different sweep \('first'.*--force"):
        store.prepare({"sweep_id": "b", "name": "second"})
    store.prepare({"sweep_id": "b", "name": "second"}, force=True)
    assert json.loads((out / "sweep.json").read_text())["name"] == "second"
    assert store.dataset() is None and (out / "notes.txt").read_text() == "mine"  # only ours deleted


def test_results_without_a_record_and_unusable_folders_are_refused(tmp_path):
    out = tmp_path / "out"
    (out / "results" / "model=x").mkdir(parents=True)
    with pytest.raises(SweepError, match="no sweep.json"):
        ResultStore(out).prepare({"sweep_id": "a"})
    afile = tmp_path / "file"
    afile.write_text("")
    with pytest.raises(SweepError, match="exists and is not a folder"):
        ResultStore(afile).prepare({"sweep_id": "a"})
    with pytest.raises(SweepError, match="cannot write there"):
        ResultStore(afile / "below").prepare({"sweep_id": "a"})
