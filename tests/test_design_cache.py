"""Designs stored once for the command line (activecath.design.cache): the stored Catheter is
the one load_design gives, a changed file gives a new one, a damaged entry is rebuilt, and an
invalid design is never stored."""

from __future__ import annotations

import os
import time

import pytest

from activecath.design import cache as C
from activecath.design import files as config


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache" / "designs"


def test_stored_design_is_load_design_and_is_read_without_the_reader(cache, monkeypatch):
    first = C.load("two_section")
    assert first == config.load_design("two_section") and first.source == "built-in design 'two_section'"
    assert len(list(cache.glob("*.pickle"))) == 1

    def no_reader(design):
        raise AssertionError("the stored design should have been used")

    monkeypatch.setattr(config, "load_design", no_reader)
    again = C.load("two_section")
    assert again == first and again.source == first.source
    assert again.wire_compliances.tolist() == first.wire_compliances.tolist()


def test_an_edited_file_is_read_again(cache, tmp_path):
    path = tmp_path / "mine.toml"
    text = config.catheter_to_toml(config.load_design("liu2020"))
    path.write_text(text)
    before = C.load(path)
    path.write_text(text.replace('name = "liu2020"', 'name = "mine"'))
    after = C.load(path)
    assert before.name == "liu2020" and after.name == "mine"
    assert after == config.load_design(path)


def test_a_damaged_entry_is_rebuilt(cache):
    C.load("liu2020")
    (entry,) = cache.glob("*.pickle")
    entry.write_bytes(b"not a pickle")
    assert C.load("liu2020") == config.load_design("liu2020")
    assert entry.read_bytes() != b"not a pickle"


def test_an_invalid_design_is_refused_and_not_stored(cache, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("this is = = not toml")
    with pytest.raises(config.DesignError):
        C.load(path)
    assert not list(cache.glob("*.pickle"))


def test_the_least_recently_used_entries_go_beyond_the_limit(cache, tmp_path, monkeypatch):
    monkeypatch.setattr(C, "MAX_ENTRIES", 3)
    text = config.catheter_to_toml(config.load_design("liu2020"))
    path = tmp_path / "edited.toml"

    def version(k):  # one edit of the file: a new stored entry
        path.write_text(text.replace('name = "liu2020"', f'name = "v{k}"'))
        before = set(cache.glob("*.pickle"))
        C.load(path)
        return (set(cache.glob("*.pickle")) - before).pop() if k not in seen else seen[k]

    seen = {}
    now = time.time()
    for k in range(3):
        seen[k] = version(k)
        os.utime(seen[k], (now - 30 + 10 * k, now - 30 + 10 * k))  # ages 30, 20, 10 s
    assert version(0) == seen[0]  # read again: renewed, so it is the most recently used
    newest = version(3)  # a fourth entry: the least recently used one (v1) goes
    assert set(cache.glob("*.pickle")) == {seen[0], seen[2], newest}
