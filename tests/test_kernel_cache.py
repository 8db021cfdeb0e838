"""numba's kernels are cached in a folder per version of every kernel source
(activecath.design.cache_dirs): numba itself checks a stored kernel against its own file only,
so an edit of a kernel it inlines from another module would load the stale one."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from activecath.design import cache_dirs as C

PROBE = "import json, os, activecath, numba; print(json.dumps([os.environ['NUMBA_CACHE_DIR'], numba.config.CACHE_DIR]))"


def _probe(env_cache: str | None, **extra) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if env_cache is not None:
        env["NUMBA_CACHE_DIR"] = env_cache
    env.update(extra)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_a_change_of_any_kernel_source_gives_another_hash(tmp_path):
    modules = ("a.py", "sub/b.py")
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    first = C.sources_hash(tmp_path, modules)
    assert C.sources_hash(tmp_path, modules) == first  # the bytes decide, nothing else
    os.utime(tmp_path / "a.py", (0, 0))
    assert C.sources_hash(tmp_path, modules) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")  # the imported module alone changes
    changed = C.sources_hash(tmp_path, modules)
    assert changed != first
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")  # back again: the old folder again
    assert C.sources_hash(tmp_path, modules) == first


def test_the_package_sets_numbas_folder_in_the_users_base_and_children_keep_it(tmp_path):
    base = tmp_path / "numba-base"
    env_dir, config_dir = _probe(str(base))
    expected = str(C.kernel_folder(base))
    assert env_dir == config_dir == expected
    assert Path(expected).parent == base and Path(expected).name == f"kernels-{C.sources_hash()}"
    # a process started with the folder itself (inherited environment) uses the same folder
    assert _probe(expected) == [expected, expected]
    # without NUMBA_CACHE_DIR: numba/ in activecath's cache directory
    home = tmp_path / "home-cache"
    assert _probe(None, ACTIVECATH_CACHE_DIR=str(home))[1] == str(C.kernel_folder(home / "numba"))


def test_a_new_version_keeps_only_the_most_recent_others(tmp_path, monkeypatch):
    base = tmp_path / "b"
    for k in range(6):
        old = base / f"kernels-{k:016x}"
        old.mkdir(parents=True)
        os.utime(old, (1000 + k, 1000 + k))
    (base / "mine").mkdir()  # not a kernels folder: left alone
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(base))
    import numba

    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)  # restored afterwards
    folder = C.configure()
    kept = sorted(p.name for p in base.iterdir())
    assert folder == C.kernel_folder(base) and os.environ["NUMBA_CACHE_DIR"] == str(folder)
    assert kept == sorted(["mine"] + [f"kernels-{k:016x}" for k in range(6 - (C.KEEP_VERSIONS - 1), 6)])
