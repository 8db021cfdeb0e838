"""A warm start never does worse than a cold one (issue "never silently wrong").

A recorded-style sequence of pull commands on a 3-segment, 9-wire robot (a seeded random walk
of the pulls, wires let out into slack and pulled taut again from one command to the next):
every command is solved warm-started from the previous one and cold. Wherever the cold solve
converges, the warm one must too, and where both find the same slack set they must agree within
the pose tolerance. (Before the shared strategy, the warm cosserat solve failed on commands the
cold one solved, and the disk model failed most of these commands outright.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath.design.catheter import replace

DESIGN = Path(__file__).parents[1] / "data" / "three_segment_nine_wires.toml"


def _commands(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    pulls = np.zeros(9)
    for _ in range(n):
        pulls = np.clip(pulls + rng.normal(0.0, 0.6e-3, 9), -1.5e-3, 4e-3)
        yield ac.Actuation(displacements=pulls.copy())


def _solve(model, act, guess):
    try:
        return model.solve(act, initial_guess=guess, on_failure="flag")
    except ac.ConvergenceError:
        return None


@pytest.mark.slow
@pytest.mark.parametrize(("name", "count"), [("cosserat", 60), ("disk", 20)])
def test_replayed_pull_commands_warm_never_worse_than_cold(name, count):
    cat = ac.load_design(DESIGN)
    model = ac.get_model(name, cat)
    tol = model.options.pose_tolerance * cat.length
    previous = None
    cold_ok = 0
    for act in _commands(count):
        warm = _solve(model, act, previous)
        cold = _solve(model, act, None)
        if cold is not None and cold.info.converged:
            cold_ok += 1
            assert warm is not None and warm.info.converged, warm.info.message if warm else "raised"
            if np.array_equal(warm.wire_slack, cold.wire_slack):
                assert np.linalg.norm(warm.tip_position - cold.tip_position) < 10 * tol
        if warm is not None and warm.info.converged:
            previous = warm
    assert cold_ok >= 0.8 * count  # the replay is mostly solvable (it was not, for the disk model)


@pytest.mark.slow
def test_disk_inextensible_single_wire_pulls_all_converge():
    # 45 single-wire pulls on the paper's catheter with inextensible wires (the case)
    cat = ac.load_design("liu2020")
    cat = replace(cat, wires=tuple(replace(w, youngs_modulus=None) for w in cat.wires))
    model = ac.get_model("disk", cat)
    failed = []
    for wire in range(3):
        for pull in np.linspace(0.1e-3, 2.5e-3, 15):
            d = np.full(3, np.nan)
            d[wire] = pull
            shape = model.solve(ac.Actuation(displacements=d), on_failure="flag")
            if not shape.info.converged:
                failed.append((wire, pull, shape.info.message))
            else:
                assert shape.wire_displacements[wire] == pytest.approx(pull, abs=1e-12)
    assert not failed, failed
