"""Where activecath keeps what it can rebuild: its cache directory, and numba's kernels in it.

:func:`cache_dir`: stored designs (:mod:`.cache`) and the IK's start tables live there
(``$ACTIVECATH_CACHE_DIR``, else the platform's user cache directory). This module imports
neither numpy nor numba: :mod:`activecath` calls :func:`configure` when it is imported.

numba's kernels: one folder per version of their sources
---------------------------------------------------------

numba checks a stored kernel against the file that defines it, and against nothing else
(its cache index holds that one file's modification time and size). Our kernels call and
inline kernels of other modules: the cosserat entry compiles in the strategy's row driver
(:mod:`.models._strategy_rows`), the shared Newton and the rod's segment kernel. After an edit
of one of those alone (a ``git pull`` on an editable install, a change while developing) the
stored entry would load and compute with the old code, silently.

So the kernels' cache folder is chosen by a hash of the bytes of every module that defines a
kernel (:data:`KERNEL_MODULES`): any change to any of them gives a new folder, compiled afresh
once; going back to a version finds its folder again. The folder is
``<base>/kernels-<hash>``, with ``<base>`` the user's ``NUMBA_CACHE_DIR`` when it is set (so a
fresh ``NUMBA_CACHE_DIR`` is still a fresh cache) and otherwise ``numba/`` in activecath's cache
directory (:func:`cache_dir`). A new folder removes all but the
:data:`KEEP_VERSIONS` most recent others of ``<base>``.

:func:`configure` runs when :mod:`activecath` is imported, before any kernel module is (numba
reads the folder when a kernel is defined); it reads the sources (about 0.3 MB, well under a
millisecond) and imports no numba.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

__all__ = ["CACHE_ENV", "KERNEL_MODULES", "KEEP_VERSIONS", "cache_dir", "configure", "kernel_folder",
           "sources_hash"]

#: Environment variable naming the cache directory (default: the platform's user cache
#: directory for ``activecath``, e.g. ``~/.cache/activecath`` on Linux).
CACHE_ENV = "ACTIVECATH_CACHE_DIR"

#: Every module of the package that defines a numba kernel, and every module of ours that
#: those import (numba freezes an imported module's constants and structs into a kernel),
#: relative to the package folder; ``tests/test_architecture.py`` checks that this is all of them.
KERNEL_MODULES = (
    "design/rotation_kernels.py",
    "kinematics/_ik_step.py",
    "models/_gate_kernels.py",
    "models/_linalg.py",
    "models/_newton.py",
    "models/_rod_kernels.py",
    "models/_rod_strains.py",
    "models/_strategy_kernels.py",
    "models/_strategy_rows.py",
    "models/_threads.py",
    "models/constant_curvature/_kernels.py",
    "models/constant_curvature/_rows.py",
    "models/cosserat/_kernels.py",
    "models/cosserat/_structs.py",
    "models/disk/_kernels.py",
    "models/disk/_march.py",
)

#: Versions of the kernels' cache kept side by side in one base folder.
KEEP_VERSIONS = 4

_PACKAGE = Path(__file__).resolve().parent.parent
_PREFIX = "kernels-"


def cache_dir() -> Path:
    """Where activecath keeps data it can rebuild: ``$ACTIVECATH_CACHE_DIR`` when set, else the
    platform's user cache directory (``platformdirs.user_cache_dir("activecath")``)."""
    given = os.environ.get(CACHE_ENV, "").strip()
    if given:
        return Path(given).expanduser()
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("activecath", appauthor=False))


def sources_hash(root: Path = _PACKAGE, modules: tuple[str, ...] = KERNEL_MODULES) -> str:
    """Hash of the kernel modules' bytes, 16 hex digits (numba itself tells apart its own and
    Python's versions). A missing module counts as empty."""
    digest = hashlib.sha256()
    for name in modules:
        digest.update(name.encode() + b"\0")
        try:
            digest.update((root / name).read_bytes())
        except OSError:
            pass
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def kernel_folder(base: Path, root: Path = _PACKAGE) -> Path:
    """The kernels' cache folder in ``base`` for the sources under ``root``."""
    return base / f"{_PREFIX}{sources_hash(root)}"


def configure() -> Path | None:
    """Point numba's cache at the folder of these sources and return it (None when no cache
    directory can be found: numba's own default place then stays).

    The base is ``NUMBA_CACHE_DIR`` when the user set it. A process started by one of ours
    inherits the folder itself: a ``kernels-*`` folder counts as its base's (the same folder for
    the same sources, a sibling for others).
    """
    given = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if given:
        base = Path(given).expanduser()
        if base.name.startswith(_PREFIX):
            base = base.parent
    else:
        try:
            base = cache_dir() / "numba"
        except Exception:  # noqa: BLE001 - no user cache directory here: numba's default place
            return None
    folder = kernel_folder(base)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before us: it read the variable then
        numba.config.CACHE_DIR = str(folder)
    if not folder.exists():
        _prune(base, keep=KEEP_VERSIONS - 1)
    return folder


def _prune(base: Path, keep: int) -> None:
    """Remove all but the ``keep`` most recently changed kernel folders of ``base``
    (another process may be removing the same one: what is gone is not an error)."""
    try:
        found = [(p.stat().st_mtime_ns, p) for p in base.glob(f"{_PREFIX}*") if p.is_dir()]
    except OSError:
        return
    found.sort(reverse=True)
    for _, old in found[keep:]:
        shutil.rmtree(old, ignore_errors=True)
