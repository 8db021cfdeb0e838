"""One state type (issue 18, item 2): every model's ``Shape.state`` is its own frozen
:class:`ModelState`, and ``initial_guess`` is resolved once, by the rules of
:mod:`activecath.models.state` — never a silent fallback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import activecath as ac
from activecath.design.catheter import replace
from activecath.models import ModelInputError, ModelState
from activecath.models.model import Guess

ACT = ac.Actuation(tensions=[1.0, 0.0, 0.0])
NEXT = ac.Actuation(tensions=[1.3, 0.0, 0.0])
STATEFUL = ["cosserat", "disk", "large_deflection", "multibody"]


@pytest.fixture(scope="module")
def solved():
    cat = ac.load_design("liu2020")
    out = {}
    for name in ac.model_names():
        model = ac.get_model(name, cat, **({"links_per_gap": 1} if name == "multibody" else {}))
        out[name] = (model, model.solve(ACT))
    return out


@pytest.mark.parametrize("name", ac.model_names())
def test_each_model_states_its_own_frozen_state_type(solved, name):
    model, shape = solved[name]
    if model.State is None:
        assert shape.state is None and name == "constant_curvature"
        return
    assert issubclass(model.State, ModelState) and model.State.model == name
    assert type(shape.state) is model.State
    field = dataclasses.fields(shape.state)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(shape.state, field, None)


@pytest.mark.parametrize("name", STATEFUL)
def test_a_state_and_its_shape_start_the_same_solve(solved, name):
    # initial_guess = the Shape or its state: one resolution, the same warm start
    model, shape = solved[name]
    from_shape = model.solve(NEXT, initial_guess=shape)
    from_state = model.solve(NEXT, initial_guess=shape.state)
    np.testing.assert_allclose(from_state.positions, from_shape.positions, atol=1e-12)
    assert "initial_guess" not in from_shape.info.extra and "initial_guess" not in from_state.info.extra
    assert model.resolve_guess(shape) == Guess(state=shape.state, shape=shape)


@pytest.mark.parametrize("name", STATEFUL)
def test_another_models_state_is_refused_by_name(solved, name):
    model, _ = solved[name]
    other = next(n for n in STATEFUL if n != name)
    foreign = solved[other][1].state
    with pytest.raises(ModelInputError, match=f"model '{name}'.*{type(foreign).__name__}.*{model.State.__name__}"):
        model.solve(NEXT, initial_guess=foreign)


def test_a_guess_that_is_neither_shape_nor_state_is_refused(solved):
    model, shape = solved["disk"]
    with pytest.raises(ModelInputError, match="initial_guess must be a Shape, a DiskState or None, got dict"):
        model.solve(NEXT, initial_guess={"qpos": shape.positions})
    cc, _ = solved["constant_curvature"]
    with pytest.raises(ModelInputError, match="'constant_curvature' keeps no state"):
        cc.solve(NEXT, initial_guess=shape.state)


@pytest.mark.parametrize("name", ["disk", "large_deflection"])
def test_another_models_shape_is_an_announced_cold_start(solved, name):
    model, _ = solved[name]
    guided = model.solve(NEXT, initial_guess=solved["cosserat"][1])
    cold = model.solve(NEXT)
    assert "'cosserat' Shape" in guided.info.extra["initial_guess"]  # the announcement names the guess
    np.testing.assert_allclose(guided.positions, cold.positions, atol=1e-9)


def test_cosserat_seeds_from_another_models_shape_and_says_it_has_no_warm_state(solved):
    model, _ = solved["cosserat"]
    guided = model.solve(NEXT, initial_guess=solved["constant_curvature"][1])
    assert guided.info.converged and "'constant_curvature' Shape" in guided.info.extra["initial_guess"]
    np.testing.assert_allclose(guided.positions, model.solve(NEXT).positions, atol=1e-9)


def test_a_state_of_another_size_is_refused_and_its_shape_starts_cold(solved):
    # a cosserat state of a 4-wire design cannot start a 3-wire one
    cat = ac.load_design("liu2020")
    four = replace(cat, name="four", wires=cat.wires + (dataclasses.replace(cat.wires[0], angle=np.pi),))
    other = ac.get_model("cosserat", four).solve(ac.Actuation(tensions=[1.0, 0.0, 0.0, 0.0]))
    model, _ = solved["cosserat"]
    with pytest.raises(ModelInputError, match=r"unknowns has shape \(7,\), this model needs \(6,\)"):
        model.solve(NEXT, initial_guess=other.state)
    shape = model.solve(NEXT, initial_guess=other)
    assert "design 'four'" in shape.info.extra["initial_guess"]


def test_a_multibody_state_of_another_chain_is_refused(solved):
    model, shape = solved["multibody"]
    bad = dataclasses.replace(shape.state, qpos=np.append(shape.state.qpos, 0.0))
    with pytest.raises(ModelInputError, match="its qpos has shape"):
        model.solve(NEXT, initial_guess=bad)
    cold = model.solve(NEXT, initial_guess=dataclasses.replace(shape, state=bad))
    assert "qpos" in cold.info.extra["initial_guess"]
    assert "warm_start" not in cold.info.extra  # no warm start was tried, so none was retried


def test_nothing_changes_a_shape_after_it_is_built(solved):
    # the multibody state used to be a dict filled in after the Shape was made
    model, shape = solved["multibody"]
    assert shape.state.ctrl is not None and shape.state.mode.tolist() == [2, 2, 2]
    with pytest.raises(dataclasses.FrozenInstanceError):
        shape.state = None
