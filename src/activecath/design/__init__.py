"""The design layer: what a catheter is, before any model looks at it.

- :mod:`.units`: the one place that converts (SI inside; mm, deg, N, MPa, GPa at the edges);
- :mod:`.catheter`: the frozen dataclasses (:class:`Catheter`, sections, wires, backbone);
- :mod:`.files`: design files (TOML) <-> :class:`Catheter`, validated (pydantic only here),
  and the built-in designs in ``builtin/``;
- :mod:`.routing`: where each wire runs, section by section;
- :mod:`.geometry`: arcs, frames, the rotation log map, rotation-minimising frames;
- :mod:`.fileio`: atomic writes (a reader sees the old file or the whole new one).

Nothing here imports a model. Names load on first use, so ``from activecath.design import
Catheter`` does not import pydantic.
"""

from __future__ import annotations

from .. import lazy_exports

_EXPORTS: dict[str, str] = {
    "Backbone": "catheter",
    "Catheter": "catheter",
    "Material": "catheter",
    "Section": "catheter",
    "Tracker": "catheter",
    "Wire": "catheter",
    "DEFAULT_DESIGN": "files",
    "DesignError": "files",
    "catheter_to_toml": "files",
    "design_names": "files",
    "load_design": "files",
}
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)
