"""Model registry: every model by name, behind one interface (:class:`~.model.Model`).

The interface, one small module each: :mod:`.errors`, :mod:`.actuation`, :mod:`.state`
(ModelState), :mod:`.shape` (Shape, SolverInfo), :mod:`.solutions`, :mod:`.batch`,
:mod:`.model` (Model, Capabilities); :func:`assemble` builds every Shape. :mod:`.base` re-exports
them under the former name.

Models are imported on first use, so a missing optional engine (e.g. MuJoCo) affects only the
model that needs it, and :func:`available_models` can say why: for an engine that an extra
installs, which one (``pip install 'activecath[multibody]'``, see :mod:`activecath.models.extras`).
"""

from __future__ import annotations

import importlib
from typing import Any

from ..design.catheter import Catheter
from ._assemble import assemble
from .actuation import Actuation, BendTarget, WireControl, WireFriction
from .batch import BatchResult
from .errors import ConvergenceError, ModelInputError, ModelUnavailableError
from .extras import install_hint
from .model import Capabilities, Model
from .shape import Shape, SolverInfo
from .solutions import InverseSolution, TipSolution
from .state import ModelState

__all__ = [
    "Actuation",
    "BatchResult",
    "BendTarget",
    "Capabilities",
    "ConvergenceError",
    "InverseSolution",
    "Model",
    "ModelInputError",
    "ModelState",
    "ModelUnavailableError",
    "Shape",
    "SolverInfo",
    "TipSolution",
    "WireControl",
    "WireFriction",
    "assemble",
    "available_models",
    "get_model",
    "model_class",
    "model_names",
]

_REGISTRY: dict[str, str] = {
    "constant_curvature": "activecath.models.constant_curvature:ConstantCurvatureModel",
    "cosserat": "activecath.models.cosserat:CosseratModel",
    "disk": "activecath.models.disk:DiskModel",
    "large_deflection": "activecath.models.large_deflection:LargeDeflectionModel",
    "multibody": "activecath.models.multibody:MultibodyModel",
}


def model_names() -> list[str]:
    """Every registered model name, available here or not."""
    return list(_REGISTRY)


def model_class(name: str) -> type[Model]:
    """The class registered as ``name``.

    Raises
    ------
    ValueError
        Unknown name (the message lists the known ones).
    ModelUnavailableError
        Known, but its module or a dependency cannot be imported here.
    """
    try:
        target = _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r} (models: {', '.join(_REGISTRY)})") from None
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
        return getattr(module, attr)
    except ImportError as exc:
        hint = install_hint(exc)
        raise ModelUnavailableError(f"model {name!r} is not available: {hint or exc}") from exc
    except AttributeError as exc:
        raise ModelUnavailableError(f"model {name!r} is not available: {exc}") from exc


def get_model(name: str, catheter: Catheter | None = None, **options: Any) -> Model:
    """Build model ``name`` for ``catheter`` (default: the built-in ``liu2020``).

    Raises
    ------
    ModelInputError
        An option or design this model refuses, with the field named; also a numerical failure
        while building it (never a foreign exception: the engine's text stays on the chain).
    """
    from ..design.files import load_design

    cls = model_class(name)
    cat = load_design(catheter)
    try:
        return cls(cat, **options)
    except (ModelInputError, ModelUnavailableError):
        raise
    except ValueError as exc:  # the models' own checks (a design field, an option)
        raise ModelInputError(f"model {name!r}: {exc}") from exc
    except Exception as exc:
        raise ModelInputError(f"model {name!r} cannot be built for design {cat.name!r} "
                              f"({type(exc).__name__} while setting it up)") from exc


def available_models() -> dict[str, str | None]:
    """``{name: None}`` for usable models, ``{name: reason}`` for the others."""
    status: dict[str, str | None] = {}
    for name in _REGISTRY:
        try:
            model_class(name)
            status[name] = None
        except ModelUnavailableError as exc:
            status[name] = str(exc)
    return status
