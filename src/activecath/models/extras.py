"""Optional extras: which ``pip install 'activecath[...]'`` brings which dependency.

The core (numpy, scipy, numba, pydantic, tomli-w, tqdm) runs every model but ``multibody``,
reads and writes design files and computes the comparison study. Everything else is an extra,
imported only by the model or command that needs it; when it is missing, the error says which
extra to install instead of showing Python's ``No module named ...``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRA_OF", "ModelUnavailableError", "install_hint", "require"]

#: Top-level module -> the extra that installs it (keep in step with pyproject.toml).
EXTRA_OF: dict[str, str] = {
    "mujoco": "multibody",
    "matplotlib": "report",
    "mpl_toolkits": "report",
    "viser": "viewer",
    "dask": "sweeps",
    "distributed": "sweeps",
    "pyarrow": "sweeps",
    "vtkmodules": "vtk",
}


class ModelUnavailableError(RuntimeError):
    """A registered model, or a command's optional part, that cannot be used here (module or
    dependency missing). Re-exported as :class:`activecath.models.errors.ModelUnavailableError`;
    defined here, below the models, so that this module imports nothing of the package."""


def install_hint(exc: ImportError) -> str | None:
    """``pip install 'activecath[extra]'`` for an ImportError of an extra's module, else None."""
    missing = (exc.name or "").partition(".")[0]
    extra = EXTRA_OF.get(missing)
    if extra is None:
        return None
    return f"{missing} is not installed; install it with: pip install 'activecath[{extra}]'"


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` or raise :class:`ModelUnavailableError` saying that ``what`` needs the
    extra ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ModelUnavailableError(
            f"{what} need{'s' if not what.endswith('s') else ''} {module.partition('.')[0]}, which is not "
            f"installed here; install it with: pip install 'activecath[{extra}]'"
        ) from exc
