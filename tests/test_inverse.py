"""Model-agnostic inverse kinematics, checked on the constant-curvature model's closed form."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath.design.units import DEG
from activecath.kinematics.inverse import inverse, inverse_tip_position, tension_for_tip_angle
from test_study import SofterThanBeamLaw

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def model(liu2020):
    return ac.get_model("constant_curvature", liu2020)


def test_numeric_inverse_matches_closed_form(model):
    target = ac.BendTarget(angle=40 * DEG, direction=75 * DEG)
    exact = model.inverse_bend([target])
    numeric = inverse(model, target, numeric=True)
    assert numeric.success
    np.testing.assert_allclose(numeric.tensions, exact.tensions, rtol=1e-7, atol=1e-9)


def test_multi_section_numeric_inverse(two_section):
    model = ac.get_model("constant_curvature", two_section)
    targets = [ac.BendTarget(angle=0.5, direction=0.3, section=0),
               ac.BendTarget(angle=0.8, direction=2.0, section=1)]
    sol = inverse(model, targets, numeric=True)
    assert sol.success
    np.testing.assert_allclose(sol.shape.bending_angles, [0.5, 0.8], atol=1e-8)


def test_tension_for_tip_angle_is_linear_beam_law(model, liu2020):
    # CC + linear beam law: tau = EI theta / (r L_flex) exactly.
    sol = tension_for_tip_angle(model, 0, 45 * DEG)
    assert sol.success
    expected = liu2020.backbone.bending_stiffness * 45 * DEG / (2.5e-3 * 20e-3)
    assert sol.tensions[0] == pytest.approx(expected, rel=1e-9)
    assert sol.tensions[1:].tolist() == [0.0, 0.0]


def test_tension_for_tip_angle_reports_unreachable(model):
    sol = tension_for_tip_angle(model, 0, 60 * DEG, max_tension=1.0)
    assert not sol.success and "not reached" in sol.reason


# --- the paper's procedure never lands on a coiled false root -------------------------------
@pytest.mark.regression  # expected values are this project's own earlier output
def test_tension_for_tip_angle_takes_the_first_pass_on_cosserat():
    # tests/data/three_sections_12_wires.toml, wire 9 to 150 deg (see the file's comments). The
    # old procedure (a root find from zero whose bracket doubled from the beam law) went
    # 7.41 -> 14.8 N, past the 180 deg fold (the tip then reads 60 deg), doubled on into coils
    # and ended on a coil or a failed solve. The first pass through 150 deg is near the linear
    # beam law theta EI / (r L_flex) = 7.41 N, and the wire shortens by about r theta = 6.545 mm
    # (eq. (5) of the paper), not by most of the catheter's 150 mm.
    cat = ac.load_design(DATA / "three_sections_12_wires.toml")
    model = ac.get_model("cosserat", cat)
    angle = 150 * DEG
    sol = tension_for_tip_angle(model, 8, angle)
    assert sol.success, sol.reason
    assert sol.shape.tip_bend[0] == pytest.approx(angle, abs=1e-9)
    beam = 150 * float(cat.tension_per_degree[8])
    assert sol.tensions[8] == pytest.approx(beam, rel=0.05)
    assert np.all(np.delete(sol.tensions, 8) == 0.0)
    shortening = cat.wire_inside_lengths[8] - sol.shape.wire_lengths[8]
    assert shortening == pytest.approx(2.5e-3 * angle, rel=0.05)
    # The same tension as compare's continuation reaches (regression value of that test, same
    # model and design: 7.4138 N).
    assert sol.tensions[8] == pytest.approx(7.4138, rel=1e-3)


def test_tension_for_tip_angle_when_the_beam_law_overshoots(liu2020):
    # A backbone three times softer than the design says: the design's beam law (the old first
    # guess) bends it to 450 deg, whose tip reads 90 deg. The answer is the beam law of the
    # softer backbone, exactly (constant curvature): theta (EI / 3) / (r L_flex).
    model = SofterThanBeamLaw(liu2020)
    ei = liu2020.backbone.bending_stiffness / 3.0
    previous = None
    for degrees in (60.0, 120.0, 150.0, 170.0):
        angle = degrees * DEG
        sol = tension_for_tip_angle(model, 0, angle, initial_guess=previous)
        assert sol.success, sol.reason
        assert sol.tensions[0] == pytest.approx(angle * ei / (2.5e-3 * 20e-3), rel=1e-9)
        # r theta: the first pass through the angle, not a coil that reads the same angle.
        assert liu2020.wire_inside_lengths[0] - sol.shape.wire_lengths[0] == pytest.approx(
            2.5e-3 * angle, rel=1e-9)
        previous = sol.shape


def test_tension_for_tip_angle_continues_from_a_smaller_angle(model, liu2020):
    # Walked on from the 30 deg answer, or from zero: the same closed form (theta EI / (r L_flex)).
    first = tension_for_tip_angle(model, 0, 30 * DEG)
    warm = tension_for_tip_angle(model, 0, 45 * DEG, initial_guess=first.shape)
    expected = liu2020.backbone.bending_stiffness * 45 * DEG / (2.5e-3 * 20e-3)
    assert warm.success and warm.tensions[0] == pytest.approx(expected, rel=1e-9)
    # A guess that pulls another wire is not a point of this wire's path: ignored.
    other = model.solve(ac.Actuation(tensions=[1.0, 1.0, 0.0]))
    sol = tension_for_tip_angle(model, 0, 45 * DEG, initial_guess=other)
    assert sol.success and sol.tensions[0] == pytest.approx(expected, rel=1e-9)


def test_tension_for_tip_angle_that_cannot_be_walked_has_no_numbers(model):
    sol = tension_for_tip_angle(model, 0, 60 * DEG, max_tension=1.0)
    assert not sol.success and sol.shape is None
    assert np.isnan(sol.tensions[0]) and np.all(np.isnan(sol.displacements))
    assert "last verified" in sol.reason
    with pytest.raises(ac.ModelInputError, match="max_tension"):
        tension_for_tip_angle(model, 0, 0.1, max_tension=-1.0)


def test_tip_position_target_reached(model):
    reachable = model.solve(ac.Actuation(tensions=[3.0, 1.0, 0.0])).tip_position
    sol = inverse_tip_position(model, reachable)
    assert sol.success, sol.reason
    np.testing.assert_allclose(sol.shape.tip_position, reachable, atol=1e-6)


def test_unreachable_tip_position_is_not_success(model):
    sol = inverse_tip_position(model, [0.0, 0.0, 0.05])  # beyond the catheter's length
    assert not sol.success and "not reachable" in sol.reason  # activecath.kinematics.ik's verdict
    assert sol.residual == pytest.approx(0.05 - model.catheter.length, rel=1e-3)


def test_bad_targets(model):
    with pytest.raises(ac.ModelInputError, match="target angle"):
        ac.BendTarget(angle=-0.1)
    with pytest.raises(ac.ModelInputError, match="wire 4 does not exist"):
        tension_for_tip_angle(model, 3, 0.1)
