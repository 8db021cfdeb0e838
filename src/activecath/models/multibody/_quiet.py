"""MuJoCo's own warnings: silent inside activecath's calls, a Python warning elsewhere."""

from __future__ import annotations

import contextlib
import threading
import warnings
from collections.abc import Iterator

import mujoco

__all__ = ["quiet_mujoco"]

_quiet = threading.local()


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warning hook: silent inside activecath (the data's warning counters carry the
    information and our messages say what it means); elsewhere a Python warning, never
    MuJoCo's default of printing and writing MUJOCO_LOG.TXT into the working directory."""
    if getattr(_quiet, "depth", 0) == 0:
        warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


@contextlib.contextmanager
def quiet_mujoco() -> Iterator[None]:
    """Inside activecath's calls MuJoCo's warnings are not printed (this thread)."""
    _quiet.depth = getattr(_quiet, "depth", 0) + 1
    try:
        yield
    finally:
        _quiet.depth -= 1


if mujoco.get_mju_user_warning() is None:  # leave a handler the user installed alone
    mujoco.set_mju_user_warning(_mujoco_warning)
