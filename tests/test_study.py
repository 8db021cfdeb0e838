"""The comparison study: every number it records is the model's own direct result."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath import models as registry
from activecath.design.units import DEG
from activecath.models.base import Actuation, ConvergenceError, Model
from activecath.models.constant_curvature import ConstantCurvatureModel
from activecath.studies import compare as ac_study
from activecath.studies.compare import DEFAULT_ANGLES_DEG, drive_to_tip_angle, run_study

DATA = Path(__file__).parent / "data"

ANGLES = np.array([0.0, 5.0, 30.0, 60.0]) * DEG


class NoInverseModel(ConstantCurvatureModel):
    """Constant curvature without its closed-form inverse: forces the tension search."""

    name = "no_inverse"
    inverse_bend = Model.inverse_bend


class FlakyModel(ConstantCurvatureModel):
    """Constant curvature that refuses to converge above 8 N (a model failing on a case)."""

    name = "flaky"

    def _solve(self, actuation, control, initial_guess):
        shape = super()._solve(actuation, control, initial_guess)
        if np.max(control.value, initial=0.0) > 8.0:
            return shape.with_info(converged=False, message="test: refuses above 8 N")
        return shape


class InterruptingModel(ConstantCurvatureModel):
    """Raises KeyboardInterrupt on a bent case: a run interrupted mid-way."""

    name = "interrupting"

    def _solve(self, actuation, control, initial_guess):
        if np.max(control.value, initial=0.0) > 0.0:
            raise KeyboardInterrupt
        return super()._solve(actuation, control, initial_guess)


class SofterThanBeamLaw(Model):
    """Constant curvature on a backbone three times softer than the design says.

    The design's linear beam law (``Catheter.tension_per_degree``, the search's first
    estimate) then asks three times the tension a bend needs: at that estimate a 150 deg
    target is overshot to 450 deg, a shape whose tip reads 90 deg, and one doubling later to
    900 deg. The answer is still the beam law of the softer backbone, exactly.
    """

    name = "softer"

    def __init__(self, catheter, **options):
        super().__init__(catheter, **options)
        material = catheter.backbone.material
        soft = replace(material, youngs_modulus=material.youngs_modulus / 3.0)
        self.inner = ConstantCurvatureModel(replace(catheter, backbone=replace(catheter.backbone, material=soft)))

    def _solve(self, actuation, control, initial_guess):
        shape = self.inner.solve(actuation, on_failure="flag")
        return replace(shape, catheter=self.catheter, model=self.name)


@pytest.fixture
def fake_models(monkeypatch):
    """Register the test models (this module) and one whose module does not exist."""
    for name, cls in (("no_inverse", "NoInverseModel"), ("flaky", "FlakyModel"),
                      ("interrupting", "InterruptingModel"), ("softer", "SofterThanBeamLaw")):
        monkeypatch.setitem(registry._REGISTRY, name, f"{__name__}:{cls}")
    monkeypatch.setitem(registry._REGISTRY, "missing", "activecath.models.does_not_exist:Nothing")


@pytest.fixture(scope="module")
def cc_study():
    return run_study("liu2020", angles=ANGLES, models="constant_curvature")


def test_defaults_are_the_papers_angles():
    # Fig. 8 of the paper: 0, 5, 15, 30, 45 and 60 degrees.
    assert DEFAULT_ANGLES_DEG == (0.0, 5.0, 15.0, 30.0, 45.0, 60.0)


def test_recorded_numbers_are_the_models_direct_results(cc_study, liu2020):
    model = ac.get_model("constant_curvature", liu2020)
    for k, angle in enumerate(ANGLES):
        case = cc_study.result("constant_curvature", k)
        assert case.status == "ok" and case.converged and case.method == "inverse"
        # Recompute directly: the model's own inverse, then its forward solve at those tensions.
        sol = model.inverse_bend([ac.BendTarget(angle=float(angle), direction=0.0)])
        shape = model.solve(Actuation(tensions=sol.tensions))
        assert case.wire_tension == pytest.approx(shape.wire_tensions[0], rel=1e-12, abs=1e-15)
        assert case.wire_pull == pytest.approx(shape.wire_displacements[0], rel=1e-12, abs=1e-15)
        assert case.wire_shortening == pytest.approx(
            liu2020.wire_inside_lengths[0] - shape.wire_lengths[0], rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(case.tip_position, shape.tip_position, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(case.shape.positions, shape.positions, rtol=1e-12, atol=1e-15)
        assert case.max_strain == pytest.approx(shape.max_strain, rel=1e-12, abs=1e-15)
        assert case.tip_angle == pytest.approx(angle, abs=1e-12)
        assert case.solve_time > 0 and case.final_solve_time > 0


def test_circular_arc_closed_forms(cc_study, liu2020):
    # Eq. (5) of the paper: the pulled wire (at beta = alpha_1) shortens by r * theta; the linear
    # beam law: tension = theta EI / (r L_flex); the stretch: tension * (inside + free) / EA.
    r = 2.5e-3
    ei = 80e9 * math.pi * 0.6e-3**4 / 64
    ea = 800e6 * math.pi * 0.3e-3**2 / 4
    for k, angle in enumerate(ANGLES):
        case = cc_study.result("constant_curvature", k)
        tension = angle * ei / (r * 20e-3)
        assert case.wire_shortening == pytest.approx(r * angle, rel=1e-12, abs=1e-15)
        assert case.wire_tension == pytest.approx(tension, rel=1e-12, abs=1e-15)
        assert case.wire_pull == pytest.approx(r * angle + tension * 30e-3 / ea, rel=1e-12, abs=1e-15)
        # Tip of a 25 mm circular arc: x = L (1 - cos) / theta, z = L sin / theta.
        if angle > 0:
            np.testing.assert_allclose(
                case.tip_position,
                [25e-3 * (1 - math.cos(angle)) / angle, 0.0, 25e-3 * math.sin(angle) / angle],
                rtol=1e-12, atol=1e-15,
            )


def test_search_reaches_the_same_state_as_the_inverse(cc_study, liu2020):
    searched = run_study(liu2020, angles=ANGLES, models="constant_curvature", method="search")
    model = ac.get_model("constant_curvature", liu2020)
    for k, angle in enumerate(ANGLES):
        case = searched.result("constant_curvature", k)
        assert case.method == "tension search" and case.converged
        assert abs(case.tip_angle - angle) <= searched.angle_tolerance
        # Direct forward solve at the recorded tension, the other wires at zero.
        shape = model.solve(Actuation(tensions=[case.wire_tension, 0.0, 0.0]))
        assert case.wire_pull == pytest.approx(shape.wire_displacements[0], rel=1e-12, abs=1e-15)
        assert case.tip_angle == pytest.approx(shape.tip_bend[0], rel=1e-12, abs=1e-15)
        # Same physical state as the closed-form inverse, to the search's tolerance.
        assert case.wire_tension == pytest.approx(
            cc_study.result("constant_curvature", k).wire_tension, rel=1e-6, abs=1e-9)


def test_model_without_inverse_is_searched(fake_models, liu2020):
    model = ac.get_model("no_inverse", liu2020)
    drive = drive_to_tip_angle(model, 0, 45 * DEG)
    assert drive.method == "tension search" and drive.converged
    assert drive.shape.tip_bend[0] == pytest.approx(45 * DEG, abs=1e-5)
    # theta EI / (r L_flex), the linear beam law the model implements.
    expected = 45 * DEG * liu2020.backbone.bending_stiffness / (2.5e-3 * 20e-3)
    assert drive.shape.wire_tensions[0] == pytest.approx(expected, rel=1e-5)
    with pytest.raises(ValueError, match="has no inverse"):
        drive_to_tip_angle(model, 0, 45 * DEG, method="inverse")


def test_unavailable_and_failing_models_are_reported(fake_models):
    study = run_study("liu2020", angles=ANGLES, models=["missing", "flaky", "constant_curvature"])
    missing = study.for_model("missing")
    assert all(c.status == "unavailable" and "not available" in c.reason for c in missing)
    assert not study.entry("missing").available
    flaky = study.for_model("flaky")
    # 0, 5 and 30 deg need at most 5.3 N (linear beam law); 60 deg needs 10.7 N > 8 N.
    assert [c.status for c in flaky] == ["ok", "ok", "ok", "failed"]
    assert "refuses above 8 N" in flaky[3].reason and not flaky[3].has_result
    assert math.isnan(flaky[3].wire_pull)
    # The rest of the study is unaffected.
    assert all(c.converged for c in study.for_model("constant_curvature"))


def test_interrupt_propagates(fake_models):
    with pytest.raises(KeyboardInterrupt):
        run_study("liu2020", angles=ANGLES, models="interrupting")


def test_other_wire_and_direction(liu2020):
    study = run_study(liu2020, angles=[30 * DEG], models="constant_curvature", wire=1)
    case = study.result("constant_curvature", 0)
    assert case.tip_direction == pytest.approx(120 * DEG, abs=1e-9)
    assert case.wire_shortening == pytest.approx(2.5e-3 * 30 * DEG, rel=1e-12)


def test_angles_reported_in_callers_order(liu2020):
    study = run_study(liu2020, angles=[60 * DEG, 5 * DEG], models="constant_curvature")
    assert [c.target_angle for c in study.for_model("constant_curvature")] == [60 * DEG, 5 * DEG]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"models": "nope"}, "unknown model 'nope'"),
        ({"models": ""}, "no model given"),
        ({"wire": 3}, "wire must be 1..3"),
        ({"angles": [-1.0]}, "angles must be >= 0"),
        ({"angles": []}, "angles must be a non-empty"),
        ({"method": "guess"}, "method must be"),
        ({"angle_tolerance": 0.0}, "angle_tolerance"),
        ({"model_options": {"nope": {}}}, "model_options: unknown model"),
    ],
)
def test_bad_input(kwargs, match):
    args = {"angles": [5 * DEG], "models": "constant_curvature"} | kwargs
    with pytest.raises(ValueError, match=match):
        run_study("liu2020", **args)


def test_bad_model_option_is_reported_not_raised():
    study = run_study("liu2020", angles=[5 * DEG], models="constant_curvature",
                      model_options={"constant_curvature": {"no_such_option": 1}})
    entry = study.entry("constant_curvature")
    assert not entry.available and "no_such_option" in entry.reason
    assert study.result("constant_curvature", 0).status == "unavailable"


def test_drive_errors(liu2020):
    model = ac.get_model("constant_curvature", liu2020)
    with pytest.raises(ValueError, match="wire must be"):
        drive_to_tip_angle(model, 5, 0.1)
    with pytest.raises(ValueError, match="angle must be"):
        drive_to_tip_angle(model, 0, math.pi)
    with pytest.raises(ValueError, match="method must be"):
        drive_to_tip_angle(model, 0, 0.1, method="x")


def test_convergence_error_is_never_a_result(fake_models, liu2020):
    # The flaky model at 60 deg: the forward solve raises, nothing is returned as a shape.
    model = ac.get_model("flaky", liu2020)
    with pytest.raises(ConvergenceError):
        drive_to_tip_angle(model, 0, 60 * DEG)


def test_parallel_workers_give_the_same_numbers():
    # One model per spawned worker process; the numbers must not depend on where they ran.
    names = "constant_curvature,large_deflection"
    if ac.available_models().get("large_deflection") is not None:
        names = "constant_curvature"
    serial = run_study("liu2020", angles=ANGLES, models=names)
    parallel = run_study("liu2020", angles=ANGLES, models=names, jobs=2)
    assert parallel.model_names == serial.model_names
    for a, b in zip(serial.results, parallel.results, strict=True):
        assert (a.model, a.status, a.method) == (b.model, b.status, b.method)
        for quantity in ("wire_pull", "wire_shortening", "wire_tension", "max_strain", "tip_angle"):
            assert getattr(a, quantity) == pytest.approx(getattr(b, quantity), rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(a.shape.positions, b.shape.positions, rtol=1e-12, atol=1e-15)


def test_bad_jobs():
    with pytest.raises(ValueError, match="jobs must be"):
        run_study("liu2020", angles=[5 * DEG], models="constant_curvature", jobs=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ac.model_names())
def test_every_available_model_recorded_as_it_solves(name, liu2020):
    # Whatever models exist: each case's numbers are a direct forward solve of that model at
    # the recorded tension (fresh model, no warm start), and the tip meets the target angle.
    reason = ac.available_models()[name]
    if reason is not None:
        pytest.skip(reason)
    angles = np.array([0.0, 30.0, 60.0]) * DEG
    study = run_study(liu2020, angles=angles, models=name)
    model = ac.get_model(name, liu2020)
    for k, angle in enumerate(angles):
        case = study.result(name, k)
        assert case.status == "ok", case.reason
        assert abs(case.tip_angle - angle) <= study.angle_tolerance
        tensions = case.shape.wire_tensions
        shape = model.solve(Actuation(tensions=tensions))
        assert case.wire_tension == pytest.approx(shape.wire_tensions[0], rel=1e-9, abs=1e-12)
        assert case.wire_pull == pytest.approx(shape.wire_displacements[0], rel=1e-5, abs=1e-9)
        assert case.wire_shortening == pytest.approx(
            liu2020.wire_inside_lengths[0] - shape.wire_lengths[0], rel=1e-5, abs=1e-9)
        np.testing.assert_allclose(case.tip_position, shape.tip_position, rtol=1e-5, atol=1e-9)


def test_multi_section_pulls_only_the_chosen_wire(two_section):
    # The closed-form inverse with section=None bends both sections with the distal wires; the
    # study's experiment pulls the chosen wire alone, so it must fall back to the search.
    study = run_study(two_section, angles=[20 * DEG], models="constant_curvature", wire=0)
    case = study.result("constant_curvature", 0)
    assert case.converged and case.method == "tension search"
    assert "inverse not used" in case.reason and "not wire 1 alone" in case.reason
    tensions = case.shape.wire_tensions
    assert tensions[0] > 0 and np.all(tensions[1:] == 0)
    assert case.tip_angle == pytest.approx(20 * DEG, abs=study.angle_tolerance)
    # Wire 1 ends in section 1: linear beam law theta = T r L_flex1 / EI over section 1 only.
    w = two_section.wires[0]
    flex = two_section.flexible_lengths[: w.section + 1].sum()
    expected = 20 * DEG * two_section.backbone.bending_stiffness / (w.routing_radius * flex)
    assert case.wire_tension == pytest.approx(expected, rel=1e-5)


# --- continuation: never a false root (issue 9 item 5) ------------------------------------------
LARGE = np.array([30.0, 60.0, 90.0, 120.0, 150.0]) * DEG


def test_continuation_finds_the_first_pass_not_a_coiled_root(fake_models, liu2020):
    # The softer model's closed form: tension = theta (EI / 3) / (r L_flex), the linear beam law
    # of a backbone with a third of the design's modulus.
    study = run_study(liu2020, angles=LARGE, models="softer")
    ei = liu2020.backbone.bending_stiffness / 3.0
    tensions = []
    for k, angle in enumerate(LARGE):
        case = study.result("softer", k)
        assert case.status == "ok" and case.converged, case.reason
        assert case.tip_angle == pytest.approx(angle, abs=study.angle_tolerance)
        assert case.wire_tension == pytest.approx(angle * ei / (2.5e-3 * 20e-3), rel=1e-6)
        # r theta: the first pass through the angle, not a coil that reads the same angle.
        assert case.wire_shortening == pytest.approx(2.5e-3 * angle, rel=1e-6)
        tensions.append(case.wire_tension)
    assert np.all(np.diff(tensions) > 0)


def test_a_model_that_cannot_continue_says_so(fake_models, liu2020):
    # The flaky model refuses above 8 N: 60 deg (10.7 N) cannot be reached; its row says how
    # far the path got, and no numbers of another angle stand in for it.
    study = run_study(liu2020, angles=[30 * DEG, 60 * DEG], models="flaky", method="search")
    ok, failed = study.for_model("flaky")
    assert ok.status == "ok"
    assert failed.status == "failed" and not failed.has_result and not failed.usable
    assert "cannot be driven to 60 deg" in failed.reason and "last verified" in failed.reason
    assert "refuses above 8 N" in failed.reason


def test_an_inverse_below_the_previous_tension_is_rejected(liu2020):
    # The path is monotonic: an answer needing less tension than the previous (smaller) angle
    # did is not accepted, whatever its tip angle. Here the "previous" solution claims 100 N at
    # 20 deg, so the closed-form 8 N for 45 deg is refused, and so is the path up from 100 N.
    model = ac.get_model("constant_curvature", liu2020)
    previous = drive_to_tip_angle(model, 0, 20 * DEG).shape
    assert drive_to_tip_angle(model, 0, 45 * DEG, initial_guess=previous).converged
    claimed = replace(previous, wire_tensions=np.array([100.0, 0.0, 0.0]))
    with pytest.raises(ConvergenceError, match="not on the monotonic path"):
        drive_to_tip_angle(model, 0, 45 * DEG, initial_guess=claimed)


@pytest.mark.slow
@pytest.mark.regression  # expected values are this project's own earlier output
def test_cosserat_three_sections_pulls_wire_9_to_150_deg_on_the_first_pass():
    # The case, on the fixture design (see its comments): before continuation, cosserat
    # reported 115.6 N and a 102.7 mm shortening at 150 deg as "ok". The reference is the linear
    # beam law theta EI / (r L_flex) of the three sections (7.41 N at 150 deg), which the rod
    # model follows within a few per cent on this design; r theta = 6.545 mm is the shortening.
    cat = ac.load_design(DATA / "three_sections_12_wires.toml")
    study = run_study(cat, angles=LARGE, models="cosserat", wire=8)
    tensions = []
    for k, angle in enumerate(LARGE):
        case = study.result("cosserat", k)
        assert case.status == "ok", case.reason
        assert case.tip_angle == pytest.approx(angle, abs=study.angle_tolerance)
        beam = angle / DEG * float(cat.tension_per_degree[8])
        assert case.wire_tension == pytest.approx(beam, rel=0.05)
        assert case.wire_shortening == pytest.approx(2.5e-3 * angle, rel=0.05)
        tensions.append(case.wire_tension)
    assert np.all(np.diff(tensions) > 0)
    # Regression value (this model, this design): 7.4138 N at 150 deg.
    assert tensions[-1] == pytest.approx(7.4138, rel=1e-3)


# --- several designs side by side (issue 12 item 6) ----------------------------------------------
def _wires_on(catheter, radius_mm: float, name: str):
    """``catheter`` with every wire routed on ``radius_mm`` (a design variant)."""
    wires = tuple(replace(w, routing_radius=radius_mm * 1e-3) for w in catheter.wires)
    return replace(catheter, name=name, wires=wires)


def test_comparison_of_two_designs_follows_each_designs_closed_forms(liu2020):
    # Eq. (5): shortening r theta; linear beam law: tension theta EI / (r L_flex), with each
    # design's own routing radius r (2.5 mm and 2.0 mm; EI and L_flex = 20 mm are shared).
    variant = _wires_on(liu2020, 2.0, "liu2020_r2")
    both = ac_study.run_comparison([liu2020, variant], angles=ANGLES, models="constant_curvature")
    assert both.designs == ["liu2020", "liu2020_r2"]
    ei = liu2020.backbone.bending_stiffness
    for study, r in zip(both.studies, (2.5e-3, 2.0e-3), strict=True):
        for k, angle in enumerate(ANGLES):
            case = study.result("constant_curvature", k)
            assert case.status == "ok"
            assert case.wire_shortening == pytest.approx(r * angle, rel=1e-12, abs=1e-15)
            assert case.wire_tension == pytest.approx(angle * ei / (r * 20e-3), rel=1e-12, abs=1e-15)
    # Each design's study is exactly what run_study gives for it alone.
    alone = run_study(variant, angles=ANGLES, models="constant_curvature")
    for a, b in zip(alone.results, both.study("liu2020_r2").results, strict=True):
        assert a.wire_tension == b.wire_tension and a.wire_pull == b.wire_pull


def test_comparison_checks_every_design_before_any_solve(fake_models, liu2020, tmp_path):
    # The interrupting model raises KeyboardInterrupt on its first bent solve (the warm-up): a
    # ValueError instead proves that nothing was solved before the bad input was found.
    bad = tmp_path / "bad.toml"
    bad.write_text(ac.catheter_to_toml(liu2020).replace("routing_radius_mm = 2.5", "routing_radius_mm = 9.0", 1))
    with pytest.raises(ac.DesignError, match=r"bad\.toml: wires\[1\]\.routing_radius_mm = 9"):
        ac_study.run_comparison(["liu2020", bad], angles=[30 * DEG], models="interrupting")
    three = ac.load_design(DATA / "three_sections_12_wires.toml")
    with pytest.raises(ValueError, match=r"wire must be 1\.\.3, got 9 \(design 'liu2020' has 3 wires\)"):
        ac_study.run_comparison([three, "liu2020"], angles=[30 * DEG], models="interrupting", wire=8)
    with pytest.raises(ValueError, match="'liu2020' is given more than once"):
        ac_study.run_comparison(["liu2020", "liu2020"], angles=[30 * DEG], models="interrupting")
    with pytest.raises(ValueError, match="no design given"):
        ac_study.run_comparison([], angles=[30 * DEG], models="interrupting")


def test_design_labels(liu2020, tmp_path):
    # Names where they differ; the name or path given where two designs share a name.
    two_units = ac.load_design("liu2020_two_units")
    assert ac_study.design_labels(["liu2020", "liu2020_two_units"], [liu2020, two_units]) == [
        "liu2020", "liu2020_two_units"]
    copy = tmp_path / "copy.toml"
    assert ac_study.design_labels(["liu2020", copy], [liu2020, liu2020]) == ["liu2020", str(copy)]
    assert ac_study.design_labels([liu2020, liu2020], [liu2020, liu2020]) == ["liu2020 #1", "liu2020 #2"]


def test_parallel_design_model_pairs_give_the_same_numbers(liu2020):
    # One (design, model) pair per spawned worker: the numbers do not depend on where they ran.
    designs = [liu2020, _wires_on(liu2020, 2.0, "liu2020_r2")]
    serial = ac_study.run_comparison(designs, angles=ANGLES, models="constant_curvature")
    parallel = ac_study.run_comparison(designs, angles=ANGLES, models="constant_curvature", jobs=2)
    assert parallel.designs == serial.designs
    for s, p in zip(serial.studies, parallel.studies, strict=True):
        for a, b in zip(s.results, p.results, strict=True):
            assert (a.model, a.status) == (b.model, b.status)
            assert a.wire_tension == pytest.approx(b.wire_tension, rel=1e-12, abs=1e-15)
            assert a.wire_shortening == pytest.approx(b.wire_shortening, rel=1e-12, abs=1e-15)
