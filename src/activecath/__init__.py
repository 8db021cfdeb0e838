"""activecath: shape models of wire-driven active catheters and continuum robots.

One design file, one interface, every model worth trusting side by side::

    import activecath
    cat = activecath.load_design("liu2020")
    model = activecath.get_model("constant_curvature", cat)
    shape = model.solve(activecath.Actuation(displacements=[1e-3, float("nan"), float("nan")]))

The public names load on first use (PEP 562 ``__getattr__``): ``import activecath`` costs
nothing until a name is used, so the command line starts fast and imports only what a command
needs (the design reader's pydantic, a model's numba kernels ...).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    "DEFAULT_DESIGN": "design.files",
    "DesignError": "design.files",
    "catheter_to_toml": "design.files",
    "design_names": "design.files",
    "load_design": "design.files",
    "Backbone": "design.catheter",
    "Catheter": "design.catheter",
    "Material": "design.catheter",
    "Section": "design.catheter",
    "Wire": "design.catheter",
    "available_models": "models",
    "get_model": "models",
    "model_class": "models",
    "model_names": "models",
    "Actuation": "models.base",
    "BendTarget": "models.base",
    "ConvergenceError": "models.base",
    "InverseSolution": "models.base",
    "Model": "models.base",
    "ModelInputError": "models.base",
    "ModelUnavailableError": "models.base",
    "Shape": "models.base",
    "SolverInfo": "models.base",
    "ik": "kinematics.ik",
    "IKResult": "kinematics.ik",
    "workspace": "kinematics.workspace",
    "Tracker": "design.catheter",
    "WireFriction": "models.base",
    "Recording": "studies.calibration.recording",
    "load_recording": "studies.calibration.recording",
    "replay": "studies.calibration.replay",
    "calibrate": "studies.calibration.pipeline",
}

__all__ = [
    "Actuation",
    "Backbone",
    "BendTarget",
    "Catheter",
    "ConvergenceError",
    "IKResult",
    "DEFAULT_DESIGN",
    "DesignError",
    "InverseSolution",
    "Material",
    "Model",
    "ModelInputError",
    "ModelUnavailableError",
    "Section",
    "Shape",
    "SolverInfo",
    "Recording",
    "Tracker",
    "Wire",
    "WireFriction",
    "available_models",
    "calibrate",
    "catheter_to_toml",
    "design_names",
    "get_model",
    "ik",
    "load_design",
    "load_recording",
    "model_class",
    "model_names",
    "replay",
    "workspace",
]

if TYPE_CHECKING:  # what static tools see; at run time the names load lazily
    from .design.catheter import Backbone, Catheter, Material, Section, Tracker, Wire
    from .design.files import DEFAULT_DESIGN, DesignError, catheter_to_toml, design_names, load_design
    from .kinematics import ik, workspace
    from .kinematics.ik import IKResult
    from .models import available_models, get_model, model_class, model_names
    from .models.base import (
        Actuation,
        BendTarget,
        ConvergenceError,
        InverseSolution,
        Model,
        ModelInputError,
        ModelUnavailableError,
        Shape,
        SolverInfo,
        WireFriction,
    )
    from .studies.calibration.pipeline import calibrate
    from .studies.calibration.recording import Recording, load_recording
    from .studies.calibration.replay import replay


def lazy_exports(package: str, where: dict[str, str], namespace: dict[str, Any], public: list[str],
                 modules: frozenset[str] = frozenset()):
    """PEP 562 ``__getattr__`` and ``__dir__`` for ``package``: name -> submodule in ``where``.

    A name is imported from its submodule on first use and then kept in ``namespace``; a name
    in ``modules`` (``"ik": "kinematics.ik"``), or one that names its submodule exactly
    (``"x": "x"``), is the submodule itself, otherwise the submodule's attribute of that name
    (``"replay": "studies.calibration.replay"`` is the function).
    Shared by this package and :mod:`activecath.studies.report`.
    """

    def __getattr__(name: str) -> Any:
        try:
            module = where[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        submodule = importlib.import_module(f"{package}.{module}")
        value = submodule if (name in modules or module == name) else getattr(submodule, name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(public))

    return __getattr__, __dir__


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__,
                                   modules=frozenset({"ik", "workspace"}))


def _configure_kernel_cache() -> None:
    # before any kernel module is imported: numba reads its cache folder when a kernel is
    # defined, and the folder follows every kernel module's source (design/cache_dirs.py says why)
    from .design import cache_dirs

    cache_dirs.configure()


_configure_kernel_cache()
