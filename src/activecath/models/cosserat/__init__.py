"""The ``cosserat`` model: Cosserat rod statics with Rucker & Webster's tendon routing.

:mod:`.model` (the model and its options), :mod:`._plan` (where it integrates),
:mod:`._problem` (the shooting problem for the shared strategy), :mod:`._kernels` (numba),
:mod:`._state` (what a solve leaves for the next).
"""

from ._state import CosseratState
from .model import CosseratModel, CosseratOptions, FastResult

__all__ = ["CosseratModel", "CosseratOptions", "CosseratState", "FastResult"]
