"""Designs read once and kept on disk, so that a command-line run need not import the reader.

:func:`activecath.design.files.load_design` validates a TOML design with pydantic; importing pydantic
and building the schema classes costs 0.1-0.15 s of a 0.6 s ``activecath solve --json``. The
command line calls :func:`load` instead: it reads the file's bytes, and when a
:class:`~activecath.design.Catheter` built from the same bytes by the same code is stored, it
returns that one (one ``pickle.load``; only :mod:`activecath.design` is imported). Otherwise it
calls ``load_design`` and stores the result.

The key is a hash of the file's bytes, where they were read from (the design remembers its
source) and the code that turns them into a Catheter (:data:`_SOURCES` and the package version),
so an edited file or reader gives a new entry. The files live in ``designs/`` of the cache
directory that also holds the IK's start tables (``$ACTIVECATH_CACHE_DIR``, else the platform's
user cache directory); a file that cannot be read or is not a Catheter is ignored and rewritten,
and a failure to write leaves the caller's result untouched. Errors of the design itself always
come from ``load_design`` (nothing invalid is ever stored).

The folder is kept small: a read entry has its time stamp renewed, and each new entry removes
the least recently used ones beyond :data:`MAX_ENTRIES` (one is kept per edited version of a
design file, so without this it would grow with every edit).
"""

from __future__ import annotations

import hashlib
import os
import pickle
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .cache_dirs import CACHE_ENV, cache_dir
from .catheter import Catheter
from .fileio import write_bytes_atomic

__all__ = ["CACHE_ENV", "MAX_ENTRIES", "cache_dir", "load"]

#: Sources that decide the Catheter a design file gives: every module of this package.
_SOURCES = tuple(sorted(p.name for p in Path(__file__).parent.glob("*.py")))
#: Stored designs kept; a new one removes the least recently used beyond this (each is a few kB).
MAX_ENTRIES = 256
#: Bumped when the stored layout changes in a way the source hash would not show.
_FORMAT = 1


@lru_cache(maxsize=1)
def _code_version() -> str:
    from .. import __version__

    root = Path(__file__).parent
    digest = hashlib.sha256(f"{_FORMAT}|{__version__}".encode())
    for name in _SOURCES:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()


def _source(design: str | os.PathLike[str]) -> tuple[str, bytes] | None:
    """(source text, bytes) of a design named as ``load_design`` resolves it, or None when it
    is not a readable file or built-in name (``load_design`` then says why)."""
    text_name = os.fspath(design)
    path = Path(text_name)
    try:
        if path.is_file():
            return str(path), path.read_bytes()
        if "/" not in text_name and not text_name.endswith(".toml"):
            builtin = resources.files("activecath.design") / "builtin" / f"{text_name}.toml"
            if builtin.is_file():
                return f"built-in design {text_name!r}", builtin.read_bytes()
    except OSError:
        return None
    return None


def _entry(source: str, raw: bytes) -> Path:
    digest = hashlib.sha256(_code_version().encode())
    digest.update(source.encode())
    digest.update(b"\0")
    digest.update(raw)
    return cache_dir() / "designs" / f"{digest.hexdigest()[:32]}.pickle"


def _read(path: Path) -> Catheter | None:
    try:
        with path.open("rb") as fh:
            value = pickle.load(fh)  # our own cache directory, written by _write below
    except Exception:  # noqa: BLE001 - missing, cut short or foreign: rebuild it
        return None
    if type(value) is not Catheter:
        return None
    try:
        os.utime(path)  # recently used: kept by _prune
    except OSError:
        pass
    return value


def _write(path: Path, catheter: Catheter) -> None:
    """Atomically (:func:`.fileio.write_bytes_atomic`); an OSError leaves no file and is not
    the caller's concern (the design was read; only its copy is missing)."""
    try:
        write_bytes_atomic(path, pickle.dumps(catheter, protocol=pickle.HIGHEST_PROTOCOL))
        _prune(path.parent)
    except OSError:
        pass


def _prune(folder: Path, keep: int | None = None) -> None:
    """Remove the least recently used entries of ``folder`` beyond ``keep`` (:data:`MAX_ENTRIES`).
    Another process may remove the same file at the same time: a missing file is not an error."""
    keep = MAX_ENTRIES if keep is None else keep
    entries = []
    for entry in folder.glob("*.pickle"):
        try:
            entries.append((entry.stat().st_mtime_ns, entry))
        except OSError:
            continue
    if len(entries) <= keep:
        return
    entries.sort(reverse=True)
    for _, entry in entries[keep:]:
        entry.unlink(missing_ok=True)


def load(design: str | os.PathLike[str] | Catheter | None) -> Catheter:
    """:func:`activecath.design.files.load_design` of ``design``, from the cache when it holds it."""
    if isinstance(design, Catheter):
        return design
    found = None if design is None else _source(design)
    path = None
    if found is not None:
        path = _entry(*found)
        cached = _read(path)
        if cached is not None:
            return cached
    from .files import load_design

    catheter = load_design(design)
    if path is not None and found is not None and catheter.source == found[0]:
        from dataclasses import replace

        _write(path, replace(catheter))  # replace: without the instance's derived-value cache
    return catheter
