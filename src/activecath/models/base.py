"""The models' interface under its former name: re-exports, for code that imports from here.

The interface lives in small modules, one idea each: :mod:`.errors`, :mod:`.actuation`
(Actuation, the per-wire control, wire friction, BendTarget), :mod:`.state` (ModelState),
:mod:`.shape` (Shape, SolverInfo), :mod:`._assemble` (the one Shape builder and its rules),
:mod:`.solutions` (InverseSolution, TipSolution), :mod:`.batch` (BatchResult, batch inputs,
LazyRows), :mod:`.model` (Model, Capabilities) and :mod:`._parallel` (the batch thread pool).
New code imports from those (or from :mod:`activecath.models`).
"""

from __future__ import annotations

from ._assemble import curvatures_from_frames as discrete_curvatures
from ._assemble import section_bends
from ._threads import in_parallel
from .actuation import DISPLACEMENT, FREE, TENSION, Actuation, BendTarget, WireControl, WireFriction
from .batch import BatchResult, LazyRows, batch_actuations, batch_arrays
from .errors import ConvergenceError, ModelInputError, ModelUnavailableError, numerical_failure
from .model import Capabilities, Guess, Model, OnFailure
from .shape import DERIVED_FIELDS, Shape, SolverInfo
from .solutions import InverseSolution, TipSolution
from .state import ModelState

__all__ = [
    "DERIVED_FIELDS",
    "DISPLACEMENT",
    "FREE",
    "TENSION",
    "Actuation",
    "BatchResult",
    "BendTarget",
    "Capabilities",
    "ConvergenceError",
    "Guess",
    "InverseSolution",
    "LazyRows",
    "Model",
    "ModelInputError",
    "ModelState",
    "ModelUnavailableError",
    "OnFailure",
    "Shape",
    "SolverInfo",
    "TipSolution",
    "WireControl",
    "WireFriction",
    "batch_actuations",
    "batch_arrays",
    "discrete_curvatures",
    "in_parallel",
    "numerical_failure",
    "section_bends",
]
