"""The IK's table of cold starts (activecath.kinematics._ik_seeds): kept on disk per design and code version.

Checks that a stored table is read back equal without rebuilding, that the key changes with the
design, the tension bounds and the code version, that a damaged, foreign or unwritable cache
costs a rebuild and never a wrong table or an exception, that writing leaves no partial file,
and that the nearest-tip search agrees with an independent one (scipy's k-d tree).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree

import activecath as ac
from activecath.kinematics import _ik_seeds as S
from activecath.kinematics import ik


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(S.CACHE_ENV, str(tmp_path))
    S.seed_table.cache_clear()
    yield tmp_path / "ik-starts"
    S.seed_table.cache_clear()


def _upper(cat) -> tuple[float, ...]:
    return tuple(float(t) for t in 2.0 * 180.0 * cat.tension_per_degree)


def _no_build(*args, **kwargs):
    raise AssertionError("the table was rebuilt instead of read from the cache")


def test_table_is_stored_once_and_read_back_equal(cache, liu2020, monkeypatch):
    upper = _upper(liu2020)
    built = S.seed_table(liu2020, upper)
    files = list(cache.iterdir())
    assert [f.name for f in files] == [f"{S.table_key(liu2020, upper)}.npz"]  # no temporary left
    assert len(built.tensions) > 1000 and built.tips.shape == (len(built.tensions), 3)
    # a new process: nothing in memory, the file is read and nothing is built
    S.seed_table.cache_clear()
    monkeypatch.setattr(S, "build_seed_table", _no_build)
    read = S.seed_table(liu2020, upper)
    np.testing.assert_array_equal(read.tensions, built.tensions)
    np.testing.assert_array_equal(read.tips, built.tips)
    np.testing.assert_array_equal(read.norms, built.norms)


def test_stored_table_equals_a_fresh_build(cache, liu2020):
    upper = _upper(liu2020)
    S.seed_table(liu2020, upper)
    S.seed_table.cache_clear()
    fresh = S.build_seed_table(liu2020, upper)
    read = S.seed_table(liu2020, upper)
    np.testing.assert_array_equal(read.tensions, fresh.tensions)
    np.testing.assert_array_equal(read.tips, fresh.tips)


def test_key_follows_design_bounds_and_code(liu2020, monkeypatch):
    upper = _upper(liu2020)
    key = S.table_key(liu2020, upper)
    assert S.table_key(ac.load_design("liu2020"), upper) == key  # the same design read again
    assert S.table_key(dataclasses.replace(liu2020, source="elsewhere.toml"), upper) == key
    wire = dataclasses.replace(liu2020.wires[0], routing_radius=liu2020.wires[0].routing_radius * (1 + 1e-12))
    moved = dataclasses.replace(liu2020, wires=(wire,) + liu2020.wires[1:])
    assert S.table_key(moved, upper) != key  # a change in the last digits is a new design
    assert S.table_key(liu2020, (upper[0] * 0.5,) + upper[1:]) != key
    monkeypatch.setattr(S, "_code_version", lambda: "another version of the code")
    assert S.table_key(liu2020, upper) != key


def test_code_version_hashes_the_sources_it_names():
    root = S.Path(S.__file__).parents[1]
    for name in S._SOURCES:
        assert (root / name).exists(), name
    assert len(S._code_version()) == 64


@pytest.mark.parametrize("damage", ["truncated", "foreign key", "non-finite", "not a zip"])
def test_damaged_or_foreign_file_is_rebuilt(cache, liu2020, damage):
    upper = _upper(liu2020)
    good = S.seed_table(liu2020, upper)
    path = cache / f"{S.table_key(liu2020, upper)}.npz"
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:1000])
    elif damage == "foreign key":
        np.savez(path, key=np.array("someone else's"), tensions=good.tensions[:5], tips=good.tips[:5])
    elif damage == "non-finite":
        tips = good.tips.copy()
        tips[3, 1] = np.nan
        np.savez(path, key=np.array(S.table_key(liu2020, upper)), tensions=good.tensions, tips=tips)
    else:
        path.write_text("not a table")
    S.seed_table.cache_clear()
    again = S.seed_table(liu2020, upper)
    np.testing.assert_array_equal(again.tips, good.tips)
    S.seed_table.cache_clear()
    with np.load(path) as data:  # and the file was put right
        np.testing.assert_array_equal(data["tips"], good.tips)


def test_unwritable_cache_is_reported_and_the_table_still_built(tmp_path, monkeypatch, liu2020, caplog):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv(S.CACHE_ENV, str(blocker))  # its "ik-starts" folder cannot be made
    S.seed_table.cache_clear()
    try:
        with caplog.at_level(logging.WARNING, logger=S.__name__):
            table = S.seed_table(liu2020, _upper(liu2020))
    finally:
        S.seed_table.cache_clear()
    assert len(table.tensions) > 1000
    assert any(S.CACHE_ENV in r.getMessage() for r in caplog.records)


def test_failed_write_leaves_no_partial_file(cache, liu2020, monkeypatch):
    def broken(handle, **arrays):
        handle.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")

    monkeypatch.setattr(S.np, "savez", broken)
    S.seed_table(liu2020, _upper(liu2020))
    assert list(cache.iterdir()) == []


def test_default_cache_dir_is_the_platforms_user_cache(monkeypatch):
    from platformdirs import user_cache_dir

    monkeypatch.delenv(S.CACHE_ENV, raising=False)
    assert S.cache_dir() == S.Path(user_cache_dir("activecath", appauthor=False))
    monkeypatch.setenv(S.CACHE_ENV, "~/somewhere")
    assert S.cache_dir() == S.Path("~/somewhere").expanduser()


def test_nearest_agrees_with_a_kd_tree():
    rng = np.random.default_rng(4)
    tips = rng.normal(size=(5000, 3))
    table = S.SeedTable(np.zeros((5000, 3)), np.zeros(5000), tips)
    tree = cKDTree(tips)
    for target in rng.normal(size=(20, 3)):
        distance, index = table.nearest(target, 32)
        want_distance, want_index = tree.query(target, k=32)
        np.testing.assert_array_equal(index, want_index)
        np.testing.assert_allclose(distance, want_distance, rtol=1e-12, atol=0)
    distance, index = table.nearest(np.zeros(3), 10_000)  # more than there are: all, in order
    assert sorted(index.tolist()) == list(range(5000)) and np.all(np.diff(distance) >= 0)


def test_ik_in_a_new_process_reads_the_stored_table(cache, two_section, monkeypatch):
    model = ac.get_model("constant_curvature", two_section)
    target = np.array([60.0, 20.0, 370.0]) * 1e-3
    first = ik.solve(model, position=target)
    assert list(cache.iterdir())  # stored
    S.seed_table.cache_clear()
    monkeypatch.setattr(S, "build_seed_table", _no_build)
    second = ik.solve(ac.get_model("constant_curvature", two_section), position=target)
    assert first.success and second.success
    np.testing.assert_array_equal(first.tensions, second.tensions)


def test_warmup_stores_the_tables_the_cli_reads(cache, monkeypatch, capsys):
    from activecath.cli import app as cli
    from activecath.cli import warmup

    assert warmup.main(["ik"]) == 0
    out = capsys.readouterr().out
    from activecath.design.files import design_names

    assert all(name in out for name in design_names())  # it names every design it stored

    assert len(list(cache.iterdir())) == len(design_names())  # one per built-in design
    S.seed_table.cache_clear()
    monkeypatch.setattr(S, "build_seed_table", _no_build)
    assert cli.main(["ik", "two_section", "--tip", "60,20,370", "--json"]) == 0
    assert '"success": true' in capsys.readouterr().out
    assert warmup.main(["ik", "no_such_model"]) == 2


def test_cli_ik_with_a_stored_table_imports_no_sampling_or_tree_library(cache, tmp_path):
    # what a new process pays for: the table read back needs neither scipy.stats (the Sobol
    # points) nor scipy.spatial (no k-d tree), nor any plotting or cluster library
    code = ("import sys; from activecath import cli; "
            "status = cli.main(['ik', 'two_section', '--tip', '60,20,370', '--json']); "
            "heavy = sorted(m for m in ('scipy.stats', 'scipy.spatial', 'matplotlib', 'distributed', "
            "'pyarrow') if m in sys.modules); print(status, heavy, file=sys.stderr)")
    env = {**os.environ, S.CACHE_ENV: str(cache.parent)}
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert first.stderr.strip().splitlines()[-1].startswith("0 ")  # built (scipy.stats used then)
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert again.stderr.strip().splitlines()[-1] == "0 []"
