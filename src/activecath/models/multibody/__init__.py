"""Multibody model on MuJoCo: the paper's Adams simulation (Sec. IV) rebuilt from a design file.

Modules
-------
- :mod:`._layout`: the disk-and-joint chain (bodies, joints, masses and their floors, wire
  sites) and its size estimate;
- :mod:`._obstacles`: rigid walls (plane, tube segment, curved lumen);
- :mod:`._spec`: the chain as a ``mujoco.MjSpec`` and its MJCF text;
- :mod:`._statics`: one solve's workspace, Newton and the settle solver;
- :mod:`._history`: the paper's constant-speed pull;
- :mod:`._model`: the model (options, solve, Shape), export and the one-call helpers.

See :mod:`._model` for the physics, its assumptions and sources.
"""

from __future__ import annotations

import mujoco

if int(mujoco.__version__.split(".")[0]) != 4:  # pragma: no cover - pinned in pyproject
    raise ImportError(f"activecath's multibody model needs MuJoCo 4.x, found {mujoco.__version__}")

from ._history import PullHistory  # noqa: E402
from ._layout import ChainLayout, ChainSize, chain_layout, chain_size  # noqa: E402
from ._model import (  # noqa: E402
    MjcfExport,
    MjcfReloadWarning,
    MultibodyModel,
    MultibodyOptions,
    export_mjcf,
    mjcf_from_catheter,
    simulate_pull,
)
from ._obstacles import LumenObstacle, PlaneObstacle, TubeObstacle  # noqa: E402
from ._state import MultibodyState  # noqa: E402

__all__ = [
    "ChainLayout",
    "ChainSize",
    "LumenObstacle",
    "MjcfExport",
    "MjcfReloadWarning",
    "MultibodyModel",
    "MultibodyOptions",
    "MultibodyState",
    "PlaneObstacle",
    "PullHistory",
    "TubeObstacle",
    "chain_layout",
    "chain_size",
    "export_mjcf",
    "mjcf_from_catheter",
    "simulate_pull",
]
