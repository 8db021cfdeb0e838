"""Coronary vessels: centrelines with their lumen, synthetic arteries, phantoms and design-for.

- :class:`Vessel` — a centreline and lumen radius in SI units, with named segments and branches,
  curvature, torsion, turning angle and tortuosity along it, rotation-minimizing frames,
  nearest-point and wall-clearance queries and the lumen as a tube mesh.
- :func:`load_vessel` — CSV, JSON, VTP (vmtk centrelines, optional ``vtk``) or a phantom name;
  :func:`save_vessel` writes CSV or JSON.
- :func:`synthetic_coronary` — LAD, LCx or RCA drawn from published statistics, seeded.
- :func:`phantom` — the three frozen phantoms ``lad``, ``lcx``, ``rca``.
- :func:`design_for` — a catheter design that fits a vessel and makes its bends.
- :mod:`activecath.studies.vessels.navigate` — the design inserted along the vessel in the multibody
  model, steered to follow it (``from activecath.studies.vessels.navigate import navigate``; its files
  and the replay reader in :mod:`activecath.studies.vessels.navigation_files`).

Names are imported on first use (PEP 562), so that the command line, which registers this
package's commands, does not pay for scipy until a vessel command runs.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ARTERY_NAMES": "._synthetic",
    "synthetic_coronary": "._synthetic",
    "REFERENCES": "._anatomy",
    "STATISTICS": "._anatomy",
    "Statistic": "._anatomy",
    "load_vessel": "._io",
    "phantom": "._io",
    "phantom_names": "._io",
    "save_vessel": "._io",
    "Branch": "._vessel",
    "Segment": "._vessel",
    "Vessel": "._vessel",
    "VesselError": "._vessel",
    "DesignForResult": "._design_for",
    "design_for": "._design_for",
    "RESIDUAL_FRACTION": "._fitting",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
