"""The contract every registered model must meet (STYLE.md: a fixture over the registry).

Straight when unactuated, orthonormal frames, arc length preserved, symmetric for symmetric
wires, honest shapes (samples at every disk face and section end), and inverse then forward
reaching the target.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import activecath as ac
from activecath.design.units import DEG
from activecath.kinematics.inverse import inverse

STRICT = True  # every registered model must be importable: all engines are hard dependencies


@pytest.fixture(scope="module", params=ac.model_names())
def model(request, liu2020):
    try:
        return ac.get_model(request.param, liu2020)
    except ac.ModelUnavailableError as exc:
        if STRICT:
            pytest.fail(str(exc))
        pytest.skip(str(exc))


def test_straight_when_unactuated(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[0.0, 0.0, 0.0]))
    assert shape.info.converged
    np.testing.assert_allclose(shape.positions[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(shape.tip_position[2], liu2020.length, rtol=1e-6)
    np.testing.assert_allclose(shape.bending_angles, 0.0, atol=1e-7)


def test_samples_cover_faces_and_section_ends(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    needed = np.concatenate([[0.0], liu2020.disk_spans.ravel(), liu2020.section_ends])
    for s in needed:
        assert np.min(np.abs(shape.s - s)) < 1e-12, f"no sample at s = {s}"
    assert np.all(np.diff(shape.s) > 0)
    assert shape.positions.shape == (len(shape.s), 3)
    assert shape.rotations.shape == (len(shape.s), 3, 3)
    assert shape.disk_positions.shape == (len(liu2020.disk_spans), 3)
    assert len(shape.wire_paths) == liu2020.wire_count


def test_frames_orthonormal_and_length_kept(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[4.0, 1.0, 0.0]))
    eye = np.einsum("nji,njk->nik", shape.rotations, shape.rotations)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-8)
    np.testing.assert_allclose(np.linalg.det(shape.rotations), 1.0, atol=1e-8)
    chords = np.linalg.norm(np.diff(shape.positions, axis=0), axis=1).sum()
    # A polyline through an inextensible curve is no longer than it, and close for fine samples.
    assert chords <= liu2020.length * (1 + 1e-4)
    assert chords >= liu2020.length * (1 - 2e-3)


def test_bends_toward_the_pulled_wire_and_symmetric(model):
    a = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]))
    b = model.solve(ac.Actuation(tensions=[0.0, 2.0, 0.0]))
    assert a.tip_position[0] > 0 and abs(a.tip_position[1]) < 1e-9
    assert a.bending_directions[0] == pytest.approx(0.0, abs=1e-7)
    rot = np.array([[math.cos(2 * math.pi / 3), -math.sin(2 * math.pi / 3), 0],
                    [math.sin(2 * math.pi / 3), math.cos(2 * math.pi / 3), 0], [0, 0, 1]])
    np.testing.assert_allclose(b.tip_position, rot @ a.tip_position, atol=1e-9)
    assert b.bending_angles[0] == pytest.approx(a.bending_angles[0], rel=1e-7)


def test_inverse_then_forward(model):
    target = ac.BendTarget(angle=30 * DEG, direction=50 * DEG)
    sol = inverse(model, target)
    assert sol.success, sol.reason
    shape = model.solve(ac.Actuation(tensions=sol.tensions))
    assert shape.bending_angles[0] == pytest.approx(target.angle, abs=1e-6)
    assert shape.bending_directions[0] == pytest.approx(target.direction, abs=1e-6)


def test_as_dict_is_the_json_contract(model):
    d = model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0])).as_dict()
    for key in ("model", "converged", "tip_position_mm", "tip_rotation", "bending_angle_deg",
                "bending_direction_deg", "wire_displacements_mm", "wire_tensions_n", "backbone_mm",
                "disks_mm", "solve_time_ms"):
        assert key in d
    assert d["model"] == model.name
    assert len(d["tip_position_mm"]) == 3 and len(d["tip_rotation"]) == 3
    assert all(math.isfinite(x) for x in d["tip_position_mm"])


@pytest.mark.parametrize("design", ["liu2020_two_units", "two_section"])
def test_multi_section_designs(model, design):
    # Every model on the multi-section presets: converged, samples at every face, orthonormal
    # frames, each section bending toward the net moment of the wires through it (section 1:
    # wire 1 at 0 deg against nothing; section 2: wire 5 at 180 deg), and the numerical or
    # closed-form inverse reaching per-section targets.
    cat = ac.load_design(design)
    m = ac.get_model(model.name, cat)
    tau = np.zeros(cat.wire_count)
    tau[0], tau[4] = 1.0, 0.8
    shape = m.solve(ac.Actuation(tensions=tau))
    needed = np.concatenate([[0.0], cat.disk_spans.ravel(), cat.section_ends])
    assert max(np.min(np.abs(shape.s - x)) for x in needed) < 1e-12
    eye = np.einsum("nji,njk->nik", shape.rotations, shape.rotations)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-8)
    assert math.cos(shape.bending_directions[0]) == pytest.approx(1.0, abs=1e-7)
    assert math.cos(shape.bending_directions[1]) == pytest.approx(-1.0, abs=1e-7)
    # the linear beam law is the small-load limit of every model: within 1 % here
    flex = cat.flexible_lengths
    ei = cat.backbone.bending_stiffness
    r = cat.wire_radii
    expected = np.array([(tau[0] * r[0] - tau[4] * r[4]) * flex[0] / ei, tau[4] * r[4] * flex[1] / ei])
    np.testing.assert_allclose(shape.bending_angles, expected, rtol=1e-2)
    targets = [ac.BendTarget(angle=0.3, direction=0.2, section=0),
               ac.BendTarget(angle=0.5, direction=1.5, section=1)]
    sol = inverse(m, targets)
    assert sol.success, sol.reason
