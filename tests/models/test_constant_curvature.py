"""Constant-curvature model: the paper's circular arc hypothesis, eqs. (5)-(9)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import activecath as ac
from activecath.design.routing import polyline_length
from activecath.design.units import DEG, MM
from activecath.models import _gate
from activecath.models.constant_curvature import (
    ConstantCurvatureBatch,
    bend_from_wire_displacements,
    paper_bend_from_wire_lengths,
    wire_displacements_from_bend,
)

NAN = math.nan


@pytest.fixture(scope="module")
def model(liu2020):
    return ac.get_model("constant_curvature", liu2020)


def shortening(shape):
    return shape.catheter.wire_inside_lengths - shape.wire_lengths


def test_table2_circular_arc_column(model, table2):
    # Table II of the paper: the circular-arc column is r*theta with r = 2.5 mm, truncated to
    # 3 decimals; its 60 deg entry (2.610) is a typo for 2.618 (errata).
    for k, (angle, printed) in enumerate(zip(table2["angle_deg"], table2["circular_arc_mm"], strict=True)):
        sol = model.inverse_bend([ac.BendTarget(angle=angle * DEG, direction=0.0)])
        assert sol.success
        ours = shortening(sol.shape)[0] / MM
        assert ours == pytest.approx(2.5 * angle * DEG, rel=1e-12)
        if k == table2["circular_arc_typo_index"]:
            assert round(ours, 3) == pytest.approx(2.618)  # errata: r theta = 2.618 mm
            assert printed == pytest.approx(2.610)
        else:
            assert math.floor(ours * 1000 + 1e-9) / 1000 == pytest.approx(printed, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(theta=st.floats(0.01, 2.5), beta=st.floats(-math.pi + 1e-3, math.pi - 1e-3))
def test_paper_inverse_equals_least_squares(liu2020, theta, beta):
    # Eqs. (5)-(7) forward, then the errata's corrected (8)-(9) and our least squares back.
    d = wire_displacements_from_bend(liu2020, [theta], [beta])
    l1, l2, l3 = liu2020.length - d
    t_paper, b_paper = paper_bend_from_wire_lengths(l1, l2, l3, liu2020.length, 2.5e-3)
    t_ls, b_ls = bend_from_wire_displacements(liu2020, d)
    assert t_paper == pytest.approx(theta, rel=1e-10)
    assert b_paper == pytest.approx(beta, abs=1e-10)
    assert t_ls[0] == pytest.approx(theta, rel=1e-10)
    assert b_ls[0] == pytest.approx(beta, abs=1e-10)


@settings(max_examples=25, deadline=None)
@given(theta=st.floats(0.0, 2.0), beta=st.floats(-math.pi, math.pi))
def test_round_trip_inverse_then_forward(model, theta, beta):
    sol = model.inverse_bend([ac.BendTarget(angle=theta, direction=beta)])
    assert sol.success
    for actuation in (sol.pull_actuation(), sol.tension_actuation()):
        shape = model.solve(actuation)
        assert shape.bending_angles[0] == pytest.approx(theta, abs=1e-10)
        if theta > 1e-6:
            assert math.cos(shape.bending_directions[0] - beta) == pytest.approx(1.0, abs=1e-10)
        np.testing.assert_allclose(shape.wire_tensions, sol.tensions, atol=1e-9)


def test_straight_when_nothing_pulls(model):
    shape = model.solve(ac.Actuation(tensions=[0.0, 0.0, 0.0]))
    np.testing.assert_allclose(shape.positions[:, :2], 0.0, atol=1e-15)
    np.testing.assert_allclose(shape.positions[:, 2], shape.s, atol=1e-15)
    np.testing.assert_allclose(shape.wire_displacements, 0.0, atol=1e-15)


def test_single_wire_tension_follows_linear_beam_law(model, liu2020):
    tau = 3.0
    shape = model.solve(ac.Actuation(tensions=[tau, 0.0, 0.0]))
    theta = tau * 2.5e-3 * liu2020.flexible_length / liu2020.backbone.bending_stiffness
    assert shape.bending_angles[0] == pytest.approx(theta, rel=1e-12)
    # pull at the puller = geometric shortening r*theta + stretch tau * L_total / EA
    stretch = tau * 30e-3 / liu2020.wires[0].axial_stiffness
    assert shape.wire_displacements[0] == pytest.approx(2.5e-3 * theta + stretch, rel=1e-12)


def test_tip_is_the_closed_form_arc(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[0.0, 4.0, 0.0]))
    theta, beta = shape.bending_angles[0], shape.bending_directions[0]
    assert beta == pytest.approx(120 * DEG)
    radius = liu2020.length / theta
    expected = radius * np.array([(1 - math.cos(theta)) * math.cos(beta),
                                  (1 - math.cos(theta)) * math.sin(beta), math.sin(theta)])
    np.testing.assert_allclose(shape.tip_position, expected, rtol=1e-12, atol=1e-15)


def test_three_wire_symmetry(model):
    a = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]))
    b = model.solve(ac.Actuation(tensions=[0.0, 2.0, 0.0]))
    rot = np.array([[math.cos(2 * math.pi / 3), -math.sin(2 * math.pi / 3), 0],
                    [math.sin(2 * math.pi / 3), math.cos(2 * math.pi / 3), 0], [0, 0, 1]])
    np.testing.assert_allclose(b.positions, a.positions @ rot.T, atol=1e-15)
    np.testing.assert_allclose(b.wire_displacements, np.roll(a.wire_displacements, 1), atol=1e-15)


def test_frames_orthonormal_and_arc_length_preserved(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[5.0, 1.0, 0.0]))
    eye = np.einsum("nji,njk->nik", shape.rotations, shape.rotations)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(shape.rotations), 1.0, atol=1e-13)
    # Chords between samples of an arc of curvature k: 2 sin(k h / 2) / k each.
    h = np.diff(shape.s)
    k = shape.bending_angles[0] / liu2020.length
    chords = np.linalg.norm(np.diff(shape.positions, axis=0), axis=1)
    np.testing.assert_allclose(chords, 2 * np.sin(k * h / 2) / k, rtol=1e-10)


def test_multi_section_composition_hand_derived(two_section):
    # Section 1 bends t1 toward +x, section 2 bends t2 toward +y (in its own base frame).
    # By hand: p1 = (L/t1)(1 - cos t1, 0, sin t1), R1 = Ry(t1),
    # p_tip = p1 + R1 (L/t2)(0, 1 - cos t2, sin t2).
    model = ac.get_model("constant_curvature", two_section)
    t1, t2, L = 0.4, 0.7, 0.2
    sol = model.inverse_bend([ac.BendTarget(angle=t1, direction=0.0, section=0),
                              ac.BendTarget(angle=t2, direction=math.pi / 2, section=1)])
    assert sol.success
    p1 = L / t1 * np.array([1 - math.cos(t1), 0.0, math.sin(t1)])
    R1 = np.array([[math.cos(t1), 0, math.sin(t1)], [0, 1, 0], [-math.sin(t1), 0, math.cos(t1)]])
    tip = p1 + R1 @ (L / t2 * np.array([0.0, 1 - math.cos(t2), math.sin(t2)]))
    np.testing.assert_allclose(sol.shape.tip_position, tip, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sol.shape.bending_angles, [t1, t2], rtol=1e-12)
    # A section-2 wire shortens over both sections: r t1 cos(0 - a) + r t2 cos(pi/2 - a).
    a = two_section.wires[4].angle
    expected = 10e-3 * (t1 * math.cos(-a) + t2 * math.cos(math.pi / 2 - a))
    assert (two_section.wire_inside_lengths - sol.shape.wire_lengths)[4] == pytest.approx(expected, rel=1e-12)


def test_paid_out_wire_goes_slack(model):
    free = model.solve(ac.Actuation(displacements=[1e-3, NAN, NAN]))
    paid_out = model.solve(ac.Actuation(displacements=[1e-3, -1e-3, NAN]))
    assert paid_out.wire_slack.tolist() == [False, True, False]
    assert paid_out.wire_tensions[1] == 0.0
    assert paid_out.bending_angles[0] == pytest.approx(free.bending_angles[0], rel=1e-12)


def test_held_wire_resists(model):
    free = model.solve(ac.Actuation(displacements=[1e-3, NAN, NAN]))
    held = model.solve(ac.Actuation(displacements=[1e-3, 0.0, NAN]))
    assert held.wire_tensions[1] > 0
    assert held.bending_angles[0] < free.bending_angles[0]


def test_inextensible_overconstrained_pull_is_reported(liu2020):
    # Inextensible wires all held: pulling one needs the others to stretch -> impossible.
    rigid = ac.Catheter(name="rigid", backbone=liu2020.backbone, sections=liu2020.sections,
                        wires=tuple(ac.Wire(section=0, angle=w.angle, routing_radius=w.routing_radius)
                                    for w in liu2020.wires))
    model = ac.get_model("constant_curvature", rigid)
    with pytest.raises(ac.ConvergenceError, match="did not converge"):
        model.solve(ac.Actuation(displacements=[1e-3, 0.0, 0.0]))
    flagged = model.solve(ac.Actuation(displacements=[1e-3, 0.0, 0.0]), on_failure="flag")
    assert not flagged.info.converged


def test_chord_single_gap_hand_derived(liu2020):
    # gaps mode: each 5 mm gap bends by theta/4; a wire on the inside of the bend at r runs
    # a chord 2 (1/k - r) sin(k g / 2) per gap and 1 mm straight in each disk (hand derivation).
    model = ac.get_model("constant_curvature", liu2020, bending_region="gaps", wire_path="chord")
    theta = 40 * DEG
    sol = model.inverse_bend([ac.BendTarget(angle=theta, direction=0.0)])
    g, r = 5e-3, 2.5e-3
    k = theta / 20e-3
    length = 5 * 1e-3 + 4 * 2 * (1 / k - r) * math.sin(k * g / 2)
    assert sol.shape.wire_lengths[0] == pytest.approx(length, rel=1e-12)
    assert sol.success
    arc = ac.get_model("constant_curvature", liu2020, bending_region="gaps")
    arc_len = arc.inverse_bend([ac.BendTarget(angle=theta, direction=0.0)]).shape.wire_lengths[0]
    assert sol.shape.wire_lengths[0] < arc_len  # a chord is shorter than the arc it spans


def test_chord_forward_round_trip(liu2020):
    model = ac.get_model("constant_curvature", liu2020, wire_path="chord")
    sol = model.inverse_bend([ac.BendTarget(angle=50 * DEG, direction=30 * DEG)])
    shape = model.solve(sol.pull_actuation())
    assert shape.bending_angles[0] == pytest.approx(50 * DEG, abs=1e-10)
    assert shape.bending_directions[0] == pytest.approx(30 * DEG, abs=1e-10)


def test_gaps_mode_keeps_disks_straight(liu2020):
    model = ac.get_model("constant_curvature", liu2020, bending_region="gaps")
    shape = model.solve(ac.Actuation(tensions=[4.0, 0.0, 0.0]))
    in_disk = (shape.s > 6e-3 + 1e-9) & (shape.s < 7e-3 - 1e-9)
    np.testing.assert_allclose(shape.curvatures[in_disk], 0.0)
    section = ac.get_model("constant_curvature", liu2020).solve(ac.Actuation(tensions=[4.0, 0.0, 0.0]))
    assert shape.bending_angles[0] == pytest.approx(section.bending_angles[0], rel=1e-12)


def test_refuses_loads_and_bad_input(model):
    with pytest.raises(ac.ModelInputError, match="constant_curvature.*tip_force"):
        model.solve(ac.Actuation(tensions=[1.0, 0, 0], tip_force=[0, 0, 1.0]))
    with pytest.raises(ac.ModelInputError, match="gravity"):
        model.solve(ac.Actuation(tensions=[1.0, 0, 0], gravity=[0, 0, -9.81]))
    with pytest.raises(ac.ModelInputError, match="displacements has 2 entries"):
        model.solve(ac.Actuation(displacements=[1e-3, 0.0]))
    with pytest.raises(ac.ModelInputError, match="wire 1 has both"):
        model.solve(ac.Actuation(displacements=[1e-3, NAN, NAN], tensions=[1.0, NAN, NAN]))
    with pytest.raises(ac.ModelInputError, match="tensions must be >= 0"):
        ac.Actuation(tensions=[-1.0, 0, 0])
    with pytest.raises(ac.ModelInputError, match="unknown option wire_pth"):
        ac.get_model("constant_curvature", "liu2020", wire_pth="chord")
    with pytest.raises(ac.ModelInputError, match="wire_path must be"):
        ac.get_model("constant_curvature", "liu2020", wire_path="spline")
    with pytest.raises(ac.ModelInputError, match="target section 2 does not exist"):
        model.inverse_bend([ac.BendTarget(angle=0.1, section=1)])


# --- designs for the checks below --------------------------------------------------------------
def _limited(cat: ac.Catheter) -> ac.Catheter:
    """``cat`` with a backbone strain limit, wire breaking loads and wire strain limits, so that
    every check and warning of the plausibility gate can fire (values chosen for that, not
    from a data sheet)."""
    material = replace(cat.backbone.material, elastic_strain_limit=0.04)
    wires = tuple(replace(w, max_tension=55.0, elastic_strain_limit=0.5) for w in cat.wires)
    return replace(cat, backbone=replace(cat.backbone, material=material), wires=wires)


def _inextensible(cat: ac.Catheter) -> ac.Catheter:
    return replace(cat, wires=tuple(replace(w, youngs_modulus=None, diameter=None) for w in cat.wires))


def _random_controls(rng, B, n_w, max_pull=6e-3, max_tension=80.0):
    """Rows mixing free, pulled (some paid out) and tensioned wires."""
    kind = rng.integers(0, 3, (B, n_w))
    D = np.where(kind == 1, rng.uniform(-1e-3, max_pull, (B, n_w)), NAN)
    T = np.where(kind == 2, rng.uniform(0.0, max_tension, (B, n_w)), NAN)
    return D, T


def _single(model, d, t):
    """solve() of one row, flagged, as the batch must report it: (shape, reason)."""
    try:
        shape = model.solve(ac.Actuation(displacements=d, tensions=t), on_failure="flag")
    except ac.ConvergenceError as exc:
        return exc.shape, str(exc)
    return shape, "" if shape.info.converged else shape.info.message


def assert_batch_is_single(model, D, T):
    """Every batch row equals the single solve: numbers to 1e-9 m, verdict, reason, warnings."""
    batch = model.solve_batch(displacements=D, tensions=T)
    assert isinstance(batch, ConstantCurvatureBatch)
    for r in range(len(batch)):
        shape, reason = _single(model, D[r], T[r])
        assert bool(batch.converged[r]) == (reason == ""), (r, reason)
        assert batch.reasons[r] == reason
        assert batch.warnings[r] == tuple(shape.info.warnings)
        if batch.converged[r]:
            assert _gate.check(shape, offset_routing=model.offset_routing) is None
        if "non-finite" in reason:  # the single solve raised; the batch row holds NaN there
            continue
        np.testing.assert_allclose(batch.tip_positions[r], shape.tip_position, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.tip_rotations[r], shape.tip_rotation, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.bending_angles[r], shape.bending_angles, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.bending_directions[r], shape.bending_directions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.tensions[r], shape.wire_tensions, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch.displacements[r], shape.wire_displacements, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.wire_lengths[r], shape.wire_lengths, rtol=0, atol=1e-12)
        assert batch.slack[r].tolist() == shape.wire_slack.tolist()
        strain = shape.max_strain if math.isfinite(shape.max_strain) else NAN  # batch rows: NaN, not inf
        np.testing.assert_allclose(batch.max_strain[r], strain, rtol=1e-12, atol=1e-15, equal_nan=True)
    return batch


# --- batch = single, verdict included ------------------------------------------------------------
@pytest.mark.parametrize("options", [{}, {"wire_path": "chord"}, {"bending_region": "gaps"},
                                     {"bending_region": "gaps", "wire_path": "chord"}])
def test_batch_rows_are_single_solves_with_the_gates_verdict(liu2020, options):
    model = ac.get_model("constant_curvature", _limited(liu2020), **options)
    rng = np.random.default_rng(11)
    D, T = _random_controls(rng, 60, 3)
    # absurd rows: a 1e9 N pull (the wire's path would be negative), one beyond float accuracy
    T[0], D[0] = [1e9, NAN, 0.0], [NAN, NAN, NAN]
    T[1], D[1] = [1e308, NAN, NAN], [NAN, 0.0, NAN]
    batch = assert_batch_is_single(model, D, T)
    # the sample covers every outcome: converged clean, converged with warnings, refused
    assert batch.converged.sum() >= 10
    assert any(batch.warnings[r] for r in np.flatnonzero(batch.converged))
    assert (~batch.converged).sum() >= 3
    assert "not positive" in batch.reasons[0] or "fold back" in batch.reasons[0]
    assert not batch.converged[1]


def test_batch_rows_multi_section_and_inextensible(two_section, liu2020):
    rng = np.random.default_rng(5)
    for cat in (two_section, _inextensible(liu2020), _inextensible(two_section)):
        model = ac.get_model("constant_curvature", cat)
        D, T = _random_controls(rng, 40, cat.wire_count, max_pull=4e-3, max_tension=20.0)
        batch = assert_batch_is_single(model, D, T)
        assert batch.converged.any()
    # inextensible wires all held: pulling one needs the others to stretch (flagged, with why)
    model = ac.get_model("constant_curvature", _inextensible(liu2020))
    batch = model.solve_batch(displacements=[[1e-3, 0.0, 0.0], [1e-3, NAN, NAN]])
    assert batch.converged.tolist() == [False, True]
    assert "inextensible" in batch.reasons[0]


def test_batch_rows_past_180_deg_in_all_are_converged_and_warned_when_read(two_section, monkeypatch):
    # Rows past 180 deg in all (each section within its own 180 deg) pass every check of the
    # gate with a margin; only their warnings (a section past 180 deg, self-contact) need the
    # Shape. The batch marks them converged at once and makes their warnings from the single
    # solve when they are read; the rows equal the single solves, warnings included.
    model = ac.get_model("constant_curvature", _limited(two_section))
    # each section's turn, deg (the linear beam law: tensions scale with the turn)
    pairs = [(10, 5), (200, 0), (170, 170), (180, 180), (90, 250), (90, 0)]
    per_90 = [model.inverse_bend([ac.BendTarget(angle=90 * DEG, direction=0.3, section=k)]).tensions
              for k in (0, 1)]
    T = np.array([a / 90 * per_90[0] + b / 90 * per_90[1] for a, b in pairs])
    D = np.full_like(T, NAN)
    calls = []
    single = model._single
    monkeypatch.setattr(model, "_single", lambda d, t: calls.append(1) or single(d, t))
    batch = model.solve_batch(tensions=T)
    assert batch.converged.all() and calls == []  # nothing re-solved for the verdict
    warned = [r for r in range(len(pairs)) if batch.warnings[r]]
    assert len(calls) == 4  # the four rows past 180 deg in all, on reading their warnings
    assert warned == [1, 3, 4]  # a section past 180 deg (1, 4), the backbone touching itself (3)
    assert "past 180 deg" in batch.warnings[1][0] and "passes through itself" in batch.warnings[3][0]
    monkeypatch.undo()
    assert_batch_is_single(model, D, T)


def test_batch_threads_give_the_serial_answers(liu2020):
    # 6,000 rows go through the thread pool; solved 100 at a time they stay serial
    model = ac.get_model("constant_curvature", liu2020)
    D, T = _random_controls(np.random.default_rng(2), 6000, 3, max_tension=20.0)
    whole = model.solve_batch(displacements=D, tensions=T)
    for lo in range(0, 6000, 1500):
        part = model.solve_batch(displacements=D[lo:lo + 100], tensions=T[lo:lo + 100])
        np.testing.assert_array_equal(part.tip_positions, whole.tip_positions[lo:lo + 100])
        np.testing.assert_array_equal(part.converged, whole.converged[lo:lo + 100])
    assert whole.tip_positions.shape == (6000, 3) and whole.tip_rotations.shape == (6000, 3, 3)


def test_batch_broadcasts_rows_and_checks_input(model):
    one = model.solve_batch(tensions=[2.0, 0.0, 0.0])
    assert len(one) == 1 and one.converged[0]
    empty = model.solve_batch(tensions=np.zeros((0, 3)))
    assert len(empty) == 0 and empty.tip_positions.shape == (0, 3)
    both = model.solve_batch(displacements=[[1e-3, NAN, NAN], [2e-3, NAN, NAN]], tensions=[NAN, 0.5, 0.5])
    single = model.solve(ac.Actuation(displacements=[2e-3, NAN, NAN], tensions=[NAN, 0.5, 0.5]))
    np.testing.assert_allclose(both.tip_positions[1], single.tip_position, atol=1e-15)
    with pytest.raises(ac.ModelInputError, match=r"tensions\[1, 2\] = -1 N.*cannot push"):
        model.solve_batch(tensions=[[0, 0, 0], [0, 0, -1.0]])
    with pytest.raises(ac.ModelInputError, match=r"displacements\[0, 0\] is inf"):
        model.solve_batch(displacements=[[np.inf, NAN, NAN]])
    with pytest.raises(ac.ModelInputError, match="row 0, wire 1 has both"):
        model.solve_batch(displacements=[[1e-3, NAN, NAN]], tensions=[[1.0, NAN, NAN]])
    with pytest.raises(ac.ModelInputError, match=r"shape \(B, 3\)"):
        model.solve_batch(tensions=[[1.0, 2.0]])
    with pytest.raises(ac.ModelInputError, match="different batch sizes"):
        model.solve_batch(tensions=np.zeros((2, 3)), displacements=np.full((3, 3), NAN))
    for loads in ({"tip_forces": [0, 0, 1.0]}, {"tip_moments": [[0, 1e-3, 0]]}, {"gravity": [0, 0, -9.81]}):
        with pytest.raises(ac.ModelInputError, match="constant_curvature.*does not support"):
            model.solve_batch(tensions=[1.0, 0, 0], **loads)
    # zero loads are no loads (as in Actuation)
    assert model.solve_batch(tensions=[1.0, 0, 0], tip_forces=np.zeros(3)).converged[0]


# --- issue 9: absurd input is refused, strain agrees with the tension law -----------------------
@pytest.mark.parametrize("options", [{}, {"wire_path": "chord"}, {"bending_region": "gaps"},
                                     {"bending_region": "gaps", "wire_path": "chord"}])
def test_a_billion_newtons_is_not_converged(liu2020, options):
    # `activecath solve liu2020 --tension 1=1e9`: a bend far tighter than the routing radius
    model = ac.get_model("constant_curvature", liu2020, **options)
    shape = model.solve(ac.Actuation(tensions=[1e9, 0.0, 0.0]), on_failure="flag")
    assert not shape.info.converged
    assert ("not positive" in shape.info.message or "fold back" in shape.info.message)
    with pytest.raises(ac.ConvergenceError):
        model.solve(ac.Actuation(tensions=[1e9, 0.0, 0.0]))
    batch = model.solve_batch(tensions=[[1e9, 0.0, 0.0]])
    assert not batch.converged[0] and batch.reasons[0] == shape.info.message


def test_chord_routing_names_the_fold(liu2020):
    model = ac.get_model("constant_curvature", liu2020, wire_path="chord")
    shape = model.solve(ac.Actuation(tensions=[1e9, 0.0, 0.0]), on_failure="flag")
    assert shape.info.message.startswith("wire 1 would fold back on itself: section 1 bends at")


@pytest.mark.parametrize("region", ["section", "gaps"])
def test_strain_uses_the_flexible_length_like_the_tension_law(liu2020, region):
    # Beam law: a wire of tension tau at radius r bends the flexible gaps at tau r / EI; the
    # surface strain is that times the backbone's outer radius, whatever region is drawn bent.
    model = ac.get_model("constant_curvature", liu2020, bending_region=region)
    tau = 4.0
    shape = model.solve(ac.Actuation(tensions=[tau, 0.0, 0.0]))
    expected = tau * 2.5e-3 / liu2020.backbone.bending_stiffness * 0.3e-3
    assert shape.max_strain == pytest.approx(expected, rel=1e-12)
    assert model.solve_batch(tensions=[tau, 0, 0]).max_strain[0] == pytest.approx(expected, rel=1e-12)
    # and equals theta / L_flex, the law's own curvature, not theta / L (the drawn arc's)
    assert shape.max_strain == pytest.approx(shape.bending_angles[0] / 20e-3 * 0.3e-3, rel=1e-12)


def test_bend_past_180_deg_reads_the_angle_between_tangents(liu2020):
    model = ac.get_model("constant_curvature", liu2020)
    tau = 60.0
    theta = tau * 2.5e-3 * 20e-3 / liu2020.backbone.bending_stiffness  # linear beam law, > pi
    assert theta > math.pi
    shape = model.solve(ac.Actuation(tensions=[0.0, tau, 0.0]))
    assert shape.info.extra["unfolded_bending_angles"][0] == pytest.approx(theta, rel=1e-12)
    assert shape.bending_angles[0] == pytest.approx(2 * math.pi - theta, rel=1e-12)
    assert shape.bending_directions[0] == pytest.approx(120 * DEG - math.pi, abs=1e-12)
    assert any("past 180 deg" in w for w in shape.info.warnings)
    batch = model.solve_batch(tensions=[0.0, tau, 0.0])
    assert batch.unfolded_bending_angles[0, 0] == pytest.approx(theta, rel=1e-12)


def test_ten_thousand_disks_scale(liu2020):
    # A valid 10,000-disk zero-thickness design: the samples stay bounded (the faces plus a
    # few), and with zero-thickness disks the section arc is the plain closed form.
    section = replace(liu2020.sections[0], disk_count=10_000, disk_thickness=0.0)
    cat = replace(liu2020, sections=(section,))
    model = ac.get_model("constant_curvature", cat)
    assert len(model.layout.s) <= 10_001 + 10
    shape = model.solve(ac.Actuation(tensions=[3.0, 0.0, 0.0]))
    theta = 3.0 * 2.5e-3 * 25e-3 / cat.backbone.bending_stiffness
    radius = 25e-3 / theta
    np.testing.assert_allclose(shape.tip_position, [radius * (1 - math.cos(theta)), 0.0, radius * math.sin(theta)],
                               rtol=0, atol=1e-15)
    assert shape.disk_positions.shape == (10_001, 3)
    assert_batch_is_single(model, np.full((3, 3), NAN), np.array([[3.0, 0, 0], [0, 50.0, 0], [1e9, 0, 0]]))


# --- issue 11: the Jacobian ---------------------------------------------------------------------
def _pose(shape, k):
    return shape.positions[k], shape.rotations[k]


def _pose_difference(plus, minus, h):
    """(position, base-frame rotation vector) derivative from poses at x + h and x - h."""
    from scipy.spatial.transform import Rotation

    dp = (plus[0] - minus[0]) / (2 * h)
    dphi = Rotation.from_matrix(plus[1] @ minus[1].T).as_rotvec() / (2 * h)
    return np.concatenate([dp, dphi])


@pytest.mark.parametrize("options", [{}, {"wire_path": "chord"}, {"bending_region": "gaps"},
                                     {"bending_region": "gaps", "wire_path": "chord"}])
def test_jacobian_tensions_matches_central_differences(two_section, options):
    model = ac.get_model("constant_curvature", two_section, **options)
    tau = np.array([3.0, 0.0, 1.0, 0.0, 2.0, 0.5])
    base = model.solve(ac.Actuation(tensions=tau))
    h = 1e-4
    for k in (len(base.s) - 1, len(base.s) // 3, 7):
        J = model.jacobian(ac.Actuation(tensions=tau), wrt="tensions", at=base.s[k])
        assert J.shape == (6, 6)
        for j in range(6):
            step = np.zeros(6)
            step[j] = h
            if tau[j] > h:  # central
                fd = _pose_difference(_pose(model.solve(ac.Actuation(tensions=tau + step)), k),
                                      _pose(model.solve(ac.Actuation(tensions=tau - step)), k), h)
            else:  # a wire at 0 N: one-sided, second order, tension rising
                x0, x1, x2 = (_pose(model.solve(ac.Actuation(tensions=tau + m * step)), k) for m in (0, 1, 2))
                d1, d2 = _pose_difference(x1, x0, h / 2), _pose_difference(x2, x0, h)
                fd = 2 * d1 - d2
            np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-9 * np.abs(J).max())


@pytest.mark.parametrize("options", [{}, {"wire_path": "chord"}])
def test_jacobian_displacements_matches_central_differences(liu2020, options):
    # wires 1 and 2 held taut, wire 3 paid out (slack): its column is zero, as the difference is
    model = ac.get_model("constant_curvature", liu2020, **options)
    d = np.array([1.5e-3, 2e-4, -1e-3])
    shape = model.solve(ac.Actuation(displacements=d))
    assert shape.wire_tensions[0] > 0 and shape.wire_tensions[1] > 0 and shape.wire_slack[2]
    J = model.jacobian(ac.Actuation(displacements=d), wrt="displacements")
    h = 1e-7
    n = len(shape.s) - 1
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        fd = _pose_difference(_pose(model.solve(ac.Actuation(displacements=d + step)), n),
                              _pose(model.solve(ac.Actuation(displacements=d - step)), n), h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-9 * np.abs(J).max())
    np.testing.assert_array_equal(J[:, 2], 0.0)


def test_jacobian_displacements_holds_taut_tensioned_wires(liu2020):
    # Tension control of wire 1 becomes a held pull at its solved displacement; the free wires
    # carry nothing and stay slack (zero columns). Inextensible wires: one wire, one pull.
    for cat in (liu2020, _inextensible(liu2020)):
        model = ac.get_model("constant_curvature", cat)
        act = ac.Actuation(tensions=[3.0, NAN, NAN])
        d1 = model.solve(act).wire_displacements[0]
        J = model.jacobian(act, wrt="displacements")
        h = 1e-7
        fd = _pose_difference(*(
            _pose(model.solve(ac.Actuation(displacements=[d1 + m * h, NAN, NAN])), -1) for m in (1, -1)), h)
        np.testing.assert_allclose(J[:, 0], fd, rtol=1e-6, atol=1e-12)
        np.testing.assert_array_equal(J[:, 1:], 0.0)


def test_jacobian_closed_form_single_arc(liu2020):
    # Tip of one arc: p = L/theta (1 - cos theta, 0, sin theta) toward +x, theta = c tau with
    # c = r L_flex / EI; so dp/dtau1 = c L (theta sin - 1 + cos, 0, theta cos - sin) / theta^2
    # and the tip turns about +y at c rad/N.
    model = ac.get_model("constant_curvature", liu2020)
    tau, L = 4.0, 25e-3
    c = 2.5e-3 * 20e-3 / liu2020.backbone.bending_stiffness
    t = c * tau
    J = model.jacobian(ac.Actuation(tensions=[tau, 0.0, 0.0]))
    expected = c * L / t**2 * np.array([t * math.sin(t) - 1 + math.cos(t), 0.0, t * math.cos(t) - math.sin(t)])
    np.testing.assert_allclose(J[:3, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(J[3:, 0], [0.0, c, 0.0], rtol=1e-12, atol=1e-18)
    # at the base nothing moves
    np.testing.assert_array_equal(model.jacobian(ac.Actuation(tensions=[tau, 0, 0]), at=0.0), 0.0)


def test_jacobian_refusals(model):
    act = ac.Actuation(tensions=[1.0, 0, 0])
    with pytest.raises(ac.ModelInputError, match="wrt must be"):
        model.jacobian(act, wrt="angles")
    with pytest.raises(ac.ModelInputError, match="at = 0.03 m must lie on the backbone"):
        model.jacobian(act, at=0.03)
    with pytest.raises(ac.ModelInputError, match="no tip loads, so it has no tip compliance"):
        model.compliance(act)
    with pytest.raises(ac.ConvergenceError):
        model.jacobian(ac.Actuation(tensions=[1e9, 0, 0]))


# --- chords: closed-form derivatives against differences, unguided wires against the polyline --
def test_chord_geometric_stiffness_is_the_derivative_of_the_jacobian(two_section):
    model = ac.get_model("constant_curvature", two_section, wire_path="chord")
    b = np.array([0.4, -0.2, -0.3, 0.5])
    tau = np.array([1.0, 2.0, 0.0, 0.5, 3.0, 1.5])
    _, J, H = model._chords(b, tau)
    h = 1e-6
    fd = np.empty((4, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        fd[:, k] = tau @ (model._chords(b + e, tau)[1] - model._chords(b - e, tau)[1]) / (2 * h)
    np.testing.assert_allclose(H, fd, rtol=1e-6, atol=1e-9 * np.abs(H).max())
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        np.testing.assert_allclose(J[:, k], (model._chords(b + e, tau)[0] - model._chords(b - e, tau)[0]) / (2 * h),
                                   rtol=1e-6, atol=1e-12)


def test_unguided_chord_wire_is_the_straight_line_between_its_holes():
    # liu2020_two_units (thick disks, two sections); wire 5 ends at the tip and is unguided
    base = ac.load_design("liu2020_two_units")
    wires = list(base.wires)
    wires[4] = replace(wires[4], guided=False)
    cat = replace(base, wires=tuple(wires))
    tau = np.array([2.0, 0.0, 0.0, 0.0, 3.0, 0.0])
    for region in ("section", "gaps"):
        model = ac.get_model("constant_curvature", cat, wire_path="chord", bending_region=region)
        shape = model.solve(ac.Actuation(tensions=tau))
        assert len(shape.wire_paths[4]) == 4  # base plate faces and end disk faces only
        assert shape.wire_lengths[4] == pytest.approx(polyline_length(shape.wire_paths[4]), rel=1e-12)
        for i in (0, 5):  # guided wires: the chords through every hole
            assert shape.wire_lengths[i] == pytest.approx(polyline_length(shape.wire_paths[i]), rel=1e-12)
        assert_batch_is_single(model, np.full((2, 6), NAN), np.array([tau, [0, 1, 0, 0, 0, 4.0]]))
        J = model.jacobian(ac.Actuation(tensions=tau))
        h = 1e-4
        for j in (0, 4):
            step = np.zeros(6)
            step[j] = h
            fd = _pose_difference(*(_pose(model.solve(ac.Actuation(tensions=tau + m * step)), -1)
                                    for m in (1, -1)), h)
            np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-9 * np.abs(J).max())
