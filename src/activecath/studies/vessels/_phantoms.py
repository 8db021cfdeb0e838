"""The built-in phantoms: which generator call each frozen file holds, and how to rewrite them.

The files in ``phantoms/`` are frozen data: a change to the generator does not change them.
``python -m activecath.studies.vessels._phantoms`` rewrites them from :data:`RECIPES` (after a deliberate
generator change; the test suite checks that the files and the recipes agree).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ._io import save_vessel
from ._synthetic import synthetic_coronary
from ._vessel import Vessel

__all__ = ["RECIPES", "build_phantom", "main"]

#: Typical vessels: the population means of the published statistics, random bends of seed 0.
RECIPES: dict[str, dict[str, object]] = {
    name: {"artery": name, "seed": 0, "mean_anatomy": True, "dominance": "right"} for name in ("lad", "lcx", "rca")
}

_TITLES = {"lad": "left anterior descending", "lcx": "left circumflex", "rca": "right coronary"}


def build_phantom(name: str) -> Vessel:
    """The phantom ``name`` as the generator makes it today (the frozen file should match)."""
    recipe = RECIPES[name]
    v = synthetic_coronary(**recipe)  # type: ignore[arg-type]
    return Vessel(
        name=name, points=v.points, radii=v.radii, segments=v.segments, branches=v.branches,
        description=f"phantom: typical {_TITLES[name]} artery ({v.description.split('(', 1)[1]}",
        source=v.source,
    )


def main(folder: str | None = None) -> None:
    out = Path(folder) if folder else Path(__file__).with_name("phantoms")
    for name, recipe in RECIPES.items():
        save_vessel(build_phantom(name), out / f"{name}.json", generator=dict(recipe))
        print(f"wrote {out / (name + '.json')}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
