"""The IK's table of cold starts, built once per design and kept on disk across processes.

:func:`seed_table` gives least-tension samples of the constant-curvature workspace and their
tips (see :func:`build_seed_table` for how they are made); :func:`._ik_engine.cold_starts`
picks the samples nearest a target. Building the table takes a second or two (16,384 rows for a
two-section design, and ``scipy.stats`` to import for the Sobol points); a command-line ``ik``
is a new process each time, so the table is stored in the user's cache directory
(:func:`cache_dir`) under a key made of the design, the tension bounds and the code and library
versions that shape it (:func:`table_key`), written atomically, and rebuilt when any of them
changes or the file cannot be read.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import os
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..design.catheter import Catheter
from ._ik_step import bounded_steps

__all__ = ["CACHE_ENV", "SeedTable", "bend_per_tension", "build_seed_table", "cache_dir",
           "constant_curvature_model", "seed_table", "table_key"]

#: Environment variable naming the cache directory (default: the platform's user cache
#: directory for ``activecath``, e.g. ``~/.cache/activecath`` on Linux).
CACHE_ENV = "ACTIVECATH_CACHE_DIR"
#: Bumped when the table's layout or its construction changes in a way the source hash of
#: :data:`_SOURCES` would not show.
TABLE_FORMAT = 1
#: Sources whose code decides the table's numbers (relative to ``activecath/``; a folder stands
#: for its ``*.py`` files, not its subfolders): any change to them gives a new key. The design
#: enters the key by value. ``models`` is the models' interface (Shape, the gate, the
#: strategy ...), whichever of its modules a change lands in.
_SOURCES = ("kinematics/_ik_seeds.py", "kinematics/_ik_step.py", "design", "models", "models/constant_curvature")

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True, slots=True)
class SeedTable:
    """Starting tensions (k, n_wires) in N, their Euclidean norms (k,) and tips (k, 3) in m."""

    tensions: NDArray[np.float64]
    norms: NDArray[np.float64]
    tips: NDArray[np.float64]

    def nearest(self, target: NDArray[np.float64], count: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Distances (m) and indices of the ``count`` samples whose tips are nearest ``target``,
        nearest first.

        A brute-force pass over the tips (a fraction of a millisecond for 16,384 of them): one
        query per cold start does not repay building a k-d tree, and ``scipy.spatial`` alone
        takes about a second to import.
        """
        d2 = np.einsum("ki,ki->k", self.tips - target, self.tips - target)
        count = min(count, len(d2))
        pick = np.argpartition(d2, count - 1)[:count] if count < len(d2) else np.arange(len(d2))
        pick = pick[np.lexsort((pick, d2[pick]))]  # by distance, ties by index
        return np.sqrt(d2[pick]), pick


# --- the table ---------------------------------------------------------------------------------
@lru_cache(maxsize=16)
def constant_curvature_model(catheter: Catheter):
    """The constant-curvature model of ``catheter`` (kept: the IK asks for it per target)."""
    from ..models import get_model

    return get_model("constant_curvature", catheter)


@lru_cache(maxsize=32)
def bend_per_tension(catheter: Catheter) -> NDArray[np.float64]:
    """(2 n_sections, n_wires): each section's bend vector per newton on each wire, from the
    constant-curvature model (linear beam law with arc routing: exactly linear in tension)."""
    result = constant_curvature_model(catheter).solve_batch(tensions=np.eye(catheter.wire_count))
    theta = np.asarray(result.bending_angles)  # (n_wires, n_sections)
    beta = np.asarray(result.bending_directions)
    b = np.stack([theta * np.cos(beta), theta * np.sin(beta)], axis=2)
    return b.reshape(catheter.wire_count, -1).T


def build_seed_table(catheter: Catheter, upper: tuple[float, ...]) -> SeedTable:
    """Least-tension samples of the constant-curvature workspace, computed (no cache).

    Sobol points (seed 0) in the space of section bends (each section's bend vector uniform
    over the disk of turns up to 180 deg), each turned into the least tension that makes it
    (a convex problem, solved exactly by :func:`._ik_step.bounded_steps` within the bounds
    ``upper``, N). Near any target the table then holds starting tensions close to least
    tension for every model (they differ from the constant-curvature model's by the physics,
    not by the branch). Samples whose forward solve is not converged are left out.
    """
    from scipy.stats import qmc

    n, n_sec = catheter.wire_count, len(catheter.sections)
    power = min(10 + 2 * n_sec, 15)
    u = qmc.Sobol(2 * n_sec, scramble=True, seed=0).random_base2(power).reshape(-1, n_sec, 2)
    theta, beta = math.pi * np.sqrt(u[..., 0]), 2.0 * math.pi * u[..., 1]
    bends = np.stack([theta * np.cos(beta), theta * np.sin(beta)], axis=2).reshape(len(u), -1)
    M = bend_per_tension(catheter)  # bend per N
    k = len(bends)
    tensions = np.zeros((k, n))
    bounded_steps(np.ascontiguousarray(np.broadcast_to(M, (k,) + M.shape)), bends, np.zeros((k, n)),
                  np.asarray(upper, dtype=float), np.zeros(k), 1e-9, np.zeros((k, n), dtype=np.int8),
                  tensions, np.arange(k))
    # only the tips are read: the batch leaves the warnings of rows past 180 deg unmade
    result = constant_curvature_model(catheter).solve_batch(tensions=tensions)
    tips = np.asarray(result.tip_positions, dtype=float)
    good = np.asarray(result.converged, dtype=bool) & np.all(np.isfinite(tips), axis=1)
    kept = np.ascontiguousarray(tensions[good])
    return SeedTable(kept, np.linalg.norm(kept, axis=1), np.ascontiguousarray(tips[good]))


@lru_cache(maxsize=16)
def seed_table(catheter: Catheter, upper: tuple[float, ...]) -> SeedTable:
    """The table for ``catheter`` and the tension bounds ``upper`` (N): from memory, else from
    the cache directory, else built (:func:`build_seed_table`) and stored there."""
    key = table_key(catheter, upper)
    path = cache_dir() / "ik-starts" / f"{key}.npz"
    table = _read(path, key, catheter.wire_count)
    if table is None:
        table = build_seed_table(catheter, upper)
        _write(path, key, table)
    return table


# --- the cache ---------------------------------------------------------------------------------
def cache_dir() -> Path:
    """Where activecath keeps data it can rebuild: ``$ACTIVECATH_CACHE_DIR`` when set, else
    the platform's user cache directory (``platformdirs.user_cache_dir("activecath")``)."""
    given = os.environ.get(CACHE_ENV, "").strip()
    if given:
        return Path(given).expanduser()
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("activecath", appauthor=False))


def _design_fields(value: object) -> object:
    """A nested, order-preserving structure of ``value`` for hashing: dataclasses by their
    compared fields (those with ``compare=False``, such as the file a design was read from, do
    not change its numbers), floats exactly (``float.hex``), arrays by dtype, shape and bytes."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__, tuple((f.name, _design_fields(getattr(value, f.name)))
                                            for f in dataclasses.fields(value) if f.compare))
    if isinstance(value, tuple | list):
        return tuple(_design_fields(v) for v in value)
    if isinstance(value, float | np.floating):
        return float(value).hex()
    if isinstance(value, np.ndarray):
        return (str(value.dtype), value.shape, value.tobytes().hex())
    return repr(value)


@lru_cache(maxsize=1)
def _code_version() -> str:
    """Hash of the sources in :data:`_SOURCES` and of the versions of the libraries the table
    is computed with."""
    import numba
    import scipy

    from .. import __version__

    root = Path(__file__).parents[1]
    digest = hashlib.sha256(f"{TABLE_FORMAT}|{__version__}|{np.__version__}|{scipy.__version__}|"
                            f"{numba.__version__}".encode())
    for name in _SOURCES:
        entry = root / name
        files = sorted(entry.glob("*.py")) if entry.is_dir() else [entry]
        for file in files:
            digest.update(file.relative_to(root).as_posix().encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()


def table_key(catheter: Catheter, upper: tuple[float, ...]) -> str:
    """The cache key of a table: a hash of the design (by value), the bounds and the code."""
    digest = hashlib.sha256(_code_version().encode())
    digest.update(repr(_design_fields(catheter)).encode())
    digest.update(repr(tuple(float(u).hex() for u in upper)).encode())
    return digest.hexdigest()[:32]


def _read(path: Path, key: str, n_wires: int) -> SeedTable | None:
    """The stored table, or None where there is none or it is not one of this key (a file
    cut short, written by other code, or holding non-finite numbers is rebuilt)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            stored_key = str(data["key"])
            tensions, tips = np.array(data["tensions"], dtype=float), np.array(data["tips"], dtype=float)
    except FileNotFoundError:
        return None
    except Exception as exc:  # a damaged or foreign file: rebuild it
        _log.info("activecath: IK start table %s unreadable (%s); rebuilding it", path, exc)
        return None
    k = len(tensions)
    if (stored_key != key or k == 0 or tensions.shape != (k, n_wires) or tips.shape != (k, 3)
            or not (np.all(np.isfinite(tensions)) and np.all(np.isfinite(tips)))):
        _log.info("activecath: IK start table %s does not match its key; rebuilding it", path)
        return None
    return SeedTable(tensions, np.linalg.norm(tensions, axis=1), tips)


def _write(path: Path, key: str, table: SeedTable) -> None:
    """Store ``table`` at ``path`` atomically (a temporary file in the same directory, then
    renamed over it): a reader sees the old file or the whole new one, never a part. A cache
    that cannot be written costs only the rebuild next time, so it is reported, not raised."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.stem}-", suffix=".npz",
                                         delete=False) as handle:
            tmp = Path(handle.name)
            np.savez(handle, key=np.array(key), tensions=table.tensions, tips=table.tips)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        _log.warning("activecath: could not store the IK start table in %s (%s); it is rebuilt "
                     "in every process (set %s to a writable directory)", path.parent, exc, CACHE_ENV)
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
