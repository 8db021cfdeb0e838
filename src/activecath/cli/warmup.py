"""Compile every numba kernel once, so that a user's first solve loads them from the cache.

numba compiles a kernel the first time it is called and caches the machine code beside the
module (``__pycache__``); the big rod kernels take 10-35 s each to compile on this project's
2-core machines. ``make env`` runs this module after installing, so the cost is paid at
install time, not by the first ``activecath solve``::

    python -m activecath.cli.warmup            # every model, two processes in parallel
    python -m activecath.cli.warmup cosserat   # just one

Each model is warmed in its own process (the kernels of different models compile in parallel
on several cores); a model whose optional dependency is missing is skipped with a note. The
full run (and ``python -m activecath.cli.warmup ik``) also stores the IK's table of cold starts
for each built-in design in the user's cache directory (:mod:`activecath.kinematics._ik_seeds`), so that
the first ``activecath ik`` after an install does not build it.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["warm"]

#: what each model compiles: a tension solve, a pull solve (the constant-curvature guess and
#: the active set), its Jacobian and, where it has one, its batch path
_MODELS = ("cosserat", "disk", "constant_curvature", "large_deflection", "multibody")


def warm(name: str) -> str:
    """Run small solves of model ``name`` on the built-in designs; returns a one-line report."""
    import numpy as np

    import activecath as ac

    start = time.perf_counter()
    try:
        model = ac.get_model(name, "liu2020")
    except ac.ModelUnavailableError as exc:
        return f"{name}: skipped ({exc})"
    act = ac.Actuation(tensions=[2.0, 0.0, 0.0])
    shape = model.solve(act)
    model.solve(ac.Actuation(displacements=[1e-3, np.nan, np.nan]), on_failure="flag")
    model.jacobian(act, shape=shape)
    model.solve_batch(tensions=np.array([[2.0, 0.0, 0.0], [2.5, 0.0, 0.0]]))
    if name == "constant_curvature":
        ac.get_model(name, "liu2020", wire_path="chord").solve(act)
    return f"{name}: {time.perf_counter() - start:.1f} s"


def warm_ik_tables() -> str:
    """Store the IK's table of cold starts of every built-in design (one cold ``ik.solve`` of
    the constant-curvature model each: the table depends on the design and its tension bounds,
    not on the model); returns a one-line report."""
    import activecath as ac
    from activecath.design.files import design_names
    from activecath.kinematics import ik

    start = time.perf_counter()
    names = design_names()
    for name in names:
        model = ac.get_model("constant_curvature", name)
        ik.solve(model, position=[0.0, 0.0, 0.9 * model.catheter.length])
    return f"IK start tables of {', '.join(names)}: {time.perf_counter() - start:.1f} s"


def main(argv: list[str] | None = None) -> int:
    names = list(argv if argv is not None else sys.argv[1:]) or [*_MODELS, "ik"]
    unknown = sorted(set(names) - {*_MODELS, "ik"})
    if unknown:
        print(f"activecath.cli.warmup: unknown model {', '.join(unknown)} (models: {', '.join(_MODELS)}; "
              "ik: the IK start tables)", file=sys.stderr)
        return 2
    start = time.perf_counter()
    models = [name for name in names if name != "ik"]
    if models:
        with ProcessPoolExecutor(max_workers=2) as pool:
            for line in pool.map(warm, models):
                print(f"  compiled {line}")
        print(f"numba kernels compiled and cached in {time.perf_counter() - start:.0f} s")
    if "ik" in names:
        print(f"  stored {warm_ik_tables()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
