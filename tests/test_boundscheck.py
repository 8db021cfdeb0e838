"""Every numba path of every model, run with numba's bounds checking on (``make test-boundscheck``).

numba does not check array bounds by default: a kernel that writes past an array corrupts
memory silently (the cosserat kernel once sized the shared Newton's status array with 12 of its
13 slots). This module runs only when ``NUMBA_BOUNDSCHECK=1`` (with a private, empty
``NUMBA_CACHE_DIR``, so that no kernel compiled without the checks is loaded from the cache);
``make test-boundscheck`` does that and ``make test`` calls it. An index out of bounds raises
``IndexError`` inside the kernel; the library turns numerical exceptions into
:class:`~activecath.ConvergenceError` (or a flagged row), so every test here also records the
exceptions handed to :func:`activecath.models.base.numerical_failure` and fails on any that is
not numerical (an ``IndexError`` above all), whether or not the call went on.

Covered, on small designs: tension, pull and mixed control; tip force, tip moment and gravity;
single solves and batches of both controls; Jacobians and compliance; ``ik.solve`` and
``ik.track``; workspace sampling; one sweep batch; design-for's solves.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import activecath as ac
from activecath.models import base

pytestmark = [
    pytest.mark.boundscheck,
    pytest.mark.skipif(os.environ.get("NUMBA_BOUNDSCHECK") != "1",
                       reason="bounds-checked run only: make test-boundscheck (NUMBA_BOUNDSCHECK=1)"),
]

MODELS = ("constant_curvature", "cosserat", "disk", "large_deflection", "multibody")
BATCH_MODELS = ("constant_curvature", "cosserat", "disk", "large_deflection")


#: what a kernel may honestly raise on a hard problem; anything else converted to a
#: ConvergenceError here (IndexError, a workspace check's ValueError ...) is a bug of ours
NUMERICAL = (ArithmeticError, np.linalg.LinAlgError)


@pytest.fixture(autouse=True)
def no_kernel_bugs(monkeypatch):
    """Fail the test if an exception handed to ``numerical_failure`` was not numerical."""
    seen: list[BaseException] = []
    original = base.numerical_failure

    def recording(model, stage, exc):
        seen.append(exc)
        return original(model, stage, exc)

    monkeypatch.setattr(base, "numerical_failure", recording)
    yield
    bugs = [e for e in seen if not isinstance(e, NUMERICAL)]
    assert not bugs, f"a kernel failed for a reason that is not numerical (out of bounds?): {bugs[0]!r}"


def _model(name: str, design: str):
    try:
        return ac.get_model(name, design)
    except ac.ModelUnavailableError as exc:  # e.g. multibody without mujoco
        pytest.skip(str(exc))


def _solve(model, actuation):
    """A solve whose model may refuse the request (e.g. tip loads on constant_curvature)."""
    try:
        return model.solve(actuation, on_failure="flag")
    except ac.ModelInputError:
        return None


def test_bounds_checking_is_on():
    """The run really checks bounds: an out-of-range index in a fresh kernel raises IndexError."""
    from numba import njit

    @njit
    def past_the_end(a):
        return a[a.shape[0]]

    with pytest.raises(IndexError):
        past_the_end(np.zeros(3))


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("design", ["liu2020", "two_section"])
def test_single_solves(name, design):
    if name == "multibody" and design == "two_section":
        pytest.skip("multibody is exercised on liu2020 (its kernels are the gate's, the same for both)")
    model = _model(name, design)
    n = model.catheter.wire_count
    tension = np.zeros(n)
    tension[0] = 2.0
    pull = np.full(n, np.nan)
    pull[0] = 0.4e-3
    mixed = np.full(n, np.nan)
    mixed[0] = 0.3e-3
    mixed_tension = np.zeros(n)
    mixed_tension[1] = 1.0
    cases = [
        ac.Actuation(tensions=tension),
        ac.Actuation(displacements=pull),
        ac.Actuation(displacements=mixed, tensions=np.where(np.isnan(mixed), mixed_tension, np.nan)),
        ac.Actuation(tensions=tension, tip_force=[0.0, 0.02, -0.01], tip_moment=[0.0, 0.0, 1e-4]),
        ac.Actuation(tensions=tension, gravity=[0.0, -9.81, 0.0]),
        ac.Actuation(displacements=pull, tip_force=[0.01, 0.0, 0.0]),
    ]
    if model.capabilities.wire_friction:
        # wire friction: per-span tensions in the fast lane (a warm start too) and the strategy
        from activecath.models.actuation import WireFriction

        s = np.linspace(0.0, model.catheter.length, 11)
        fr = WireFriction(sliding=np.ones(n), coefficients=np.full(n, 0.2), s=s, wrap=s / model.catheter.length)
        cases += [ac.Actuation(tensions=tension, wire_friction=fr), ac.Actuation(displacements=pull, wire_friction=fr)]
    solved = [_solve(model, a) for a in cases]
    assert solved[0] is not None and np.all(np.isfinite(solved[0].tip_position))
    warm = solved[1]
    if warm is not None and warm.info.converged:  # a warm-started pull solve (its taut set and Jacobians)
        model.solve(ac.Actuation(displacements=pull * 1.1), initial_guess=warm, on_failure="flag")


@pytest.mark.parametrize("name", BATCH_MODELS)
@pytest.mark.parametrize("design", ["liu2020", "two_section"])
def test_batches_of_both_controls(name, design):
    model = _model(name, design)
    n = model.catheter.wire_count
    tensions = np.zeros((6, n))
    tensions[:, 0] = np.linspace(0.0, 3.0, 6)
    tensions[3:, 1 % n] = 0.5
    tb = model.solve_batch(tensions=tensions)
    assert tb.converged.any()
    pulls = np.full((5, n), np.nan)
    pulls[:, 0] = np.linspace(0.0, 0.6e-3, 5)
    model.solve_batch(displacements=pulls)
    try:
        model.solve_batch(tensions=tensions[:3], tip_forces=np.tile([0.0, 0.01, 0.0], (3, 1)),
                          gravity=[0.0, -9.81, 0.0])
    except ac.ModelInputError:
        pass  # a model without loads (constant_curvature) refuses them


@pytest.mark.parametrize("name", BATCH_MODELS)
def test_jacobian_and_compliance(name):
    model = _model(name, "two_section")
    tension = np.zeros(model.catheter.wire_count)
    tension[0] = 2.0
    act = ac.Actuation(tensions=tension)
    J = model.jacobian(act, wrt="tensions")
    assert J.shape == (6, model.catheter.wire_count)
    pull = np.full(model.catheter.wire_count, np.nan)
    pull[0] = 0.4e-3
    model.jacobian(ac.Actuation(displacements=pull), wrt="displacements")
    try:
        C = model.compliance(act)
        assert C.shape == (6, 6)
    except ac.ModelInputError:
        pass  # no compliance without tip loads (constant_curvature)


@pytest.mark.parametrize("name", ["constant_curvature", "cosserat"])
@pytest.mark.parametrize("design", ["liu2020", "two_section"])
def test_ik_solve_and_track(name, design):
    model = _model(name, design)
    tension = np.zeros(model.catheter.wire_count)
    tension[0], tension[1] = 2.0, 0.5
    tip = model.solve(ac.Actuation(tensions=tension)).tip_position
    result = ac.ik.solve(model, tip)
    assert np.isfinite(result.position_error)
    path = tip + np.linspace(0.0, 1.0, 4)[:, None] * np.array([0.0, 0.2e-3, 0.0])
    results = ac.ik.track(model, path)
    assert len(results) == 4


def test_workspace_sampling():
    from activecath.kinematics import workspace

    ws = workspace.sample(_model("cosserat", "liu2020"), 16, seed=1)
    assert len(ws.tip_positions) == 16


def test_sweep_batch(tmp_path):
    pytest.importorskip("pyarrow")
    from activecath.studies.sweep import plan, read_sweep
    from activecath.studies.sweep.solve import solve_batch

    text = """
name = "bounds"
designs = ["liu2020"]
models = ["constant_curvature", "cosserat", "disk"]
batch_size = 3
[actuation]
control = "tension"
[actuation.wires]
1 = [0.0, 1.0, 2.5]
"""
    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    spec, _ = read_sweep(path)
    for batch in plan(spec, tmp_path).batches:
        _, table = solve_batch(batch)
        assert table.num_rows == 3


def test_design_for():
    from activecath.studies.vessels import design_for

    result = design_for("lad")
    assert result.feasible
