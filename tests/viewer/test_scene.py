"""The scene on a viser server (port 0): node names, and poses equal to the Shape drawn."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

import activecath
from activecath import Actuation
from activecath.design.units import MM
from activecath.viewer.meshes import TUBE_SIDES


def _matrix(wxyz) -> np.ndarray:
    return Rotation.from_quat(np.asarray(wxyz, dtype=float), scalar_first=True).as_matrix()


def _ring_centres(vertices: np.ndarray, rings: int) -> np.ndarray:
    """Centre of each ring of a capped tube (the mean of a regular polygon's vertices)."""
    return np.asarray(vertices[: rings * TUBE_SIDES], dtype=float).reshape(rings, TUBE_SIDES, 3).mean(axis=1)


def test_node_names_follow_the_catheter(fresh):
    cat = fresh.catheter
    names = set(fresh.node_names())
    expected = {"/catheter/backbone", "/catheter/base_plate", "/catheter/tip"}
    expected |= {f"/catheter/disks/disk_{j}" for j in range(1, len(cat.disk_spans))}
    expected |= {f"/catheter/wires/wire_{i}" for i in range(1, cat.wire_count + 1)}
    assert names == expected
    assert len(cat.disk_spans) == 5  # liu2020: the base plate and four disks (Table I)


def test_poses_equal_the_shape(fresh):
    assert fresh.set_controls(tensions=[6.0, 1.0, 0.0], tip_force=[0.0, 0.2, 0.0])
    shape = fresh.shape
    h = fresh.live.handles
    for j in range(len(shape.disk_positions)):
        node = h[fresh.live.disk_name(j)]
        np.testing.assert_allclose(node.position, shape.disk_positions[j] / MM, atol=1e-9)
        np.testing.assert_allclose(_matrix(node.wxyz), shape.disk_rotations[j], atol=1e-9)
    tip = h["/catheter/tip"]
    np.testing.assert_allclose(tip.position, shape.tip_position / MM, atol=1e-9)
    np.testing.assert_allclose(_matrix(tip.wxyz), shape.tip_rotation, atol=1e-9)
    # Meshes are stored as float32: compare to its resolution (about 2e-6 mm at 25 mm).
    backbone = h["/catheter/backbone"]
    np.testing.assert_allclose(_ring_centres(backbone.vertices, len(shape.positions)),
                               shape.positions / MM, atol=1e-5)
    for i, path in enumerate(shape.wire_paths):
        wire = h[f"/catheter/wires/wire_{i + 1}"]
        np.testing.assert_allclose(_ring_centres(wire.vertices, len(path)), path / MM, atol=1e-5)
    # The backbone is drawn with the design's outer diameter.
    ring0 = np.asarray(backbone.vertices[:TUBE_SIDES], dtype=float)
    radius = np.linalg.norm(ring0 - shape.positions[0] / MM, axis=1)
    np.testing.assert_allclose(radius, fresh.catheter.backbone.outer_diameter / 2 / MM, rtol=1e-5)


def test_slider_callback_solves_and_redraws(fresh):
    before_tip = np.array(fresh.live.handles["/catheter/tip"].position)
    updates = fresh.updates
    fresh.wire_sliders[0].value = 5.0  # what a browser's slider move does, through the same callback
    assert fresh.updates == updates + 1
    shape = fresh.shape
    assert shape.wire_tensions[0] == 5.0
    # The drawn shape is the model's answer for that actuation (an independent cold solve).
    direct = activecath.get_model("cosserat", fresh.catheter).solve(Actuation(tensions=[5.0, 0.0, 0.0]))
    np.testing.assert_allclose(shape.tip_position, direct.tip_position, atol=1e-9)
    after_tip = np.array(fresh.live.handles["/catheter/tip"].position)
    assert np.linalg.norm(after_tip - before_tip) > 1.0  # mm: 5 N bends liu2020 by about 28 deg
    assert after_tip[0] > 0  # toward wire 1 at 0 deg


def _scene_state(viewer) -> dict[str, np.ndarray]:
    out = {}
    for name, handle in viewer.live.handles.items():
        out[name + ":position"] = np.array(handle.position)
        out[name + ":wxyz"] = np.array(handle.wxyz)
        if hasattr(handle, "vertices"):
            out[name + ":vertices"] = np.array(handle.vertices)
    return out


def test_bad_values_leave_the_scene_unchanged(fresh):
    fresh.wire_sliders[1].value = 3.0
    good_shape = fresh.shape
    before = _scene_state(fresh)
    # 200 N on wire 1 would fold the wire back on itself (the plausibility gate flags it); the
    # slider's range (to 32 N) would bring a typed 200 into it, so widen it for this test
    top = fresh.wire_sliders[0].max
    fresh.wire_sliders[0].max = 300.0
    try:
        fresh.wire_sliders[0].value = 200.0
    finally:
        fresh.wire_sliders[0].max = top
    assert fresh.shape is good_shape
    assert "fold back" in fresh.status
    assert "last solve failed" in fresh.readout.content
    after = _scene_state(fresh)
    assert before.keys() == after.keys()
    for key in before:
        np.testing.assert_array_equal(before[key], after[key], err_msg=key)
    # A non-finite value never reaches a model.
    fresh.wire_sliders[0].value = float("nan")
    assert "finite" in fresh.status and fresh.shape is good_shape
    # And a good value afterwards is drawn again.
    fresh.wire_sliders[0].value = 2.0
    assert fresh.status == "" and fresh.shape.wire_tensions[0] == 2.0


def test_set_controls_refuses_values_outside_the_sliders(fresh):
    import pytest

    with pytest.raises(ValueError, match=r"tensions\[1\] = 500"):
        fresh.set_controls(tensions=[500.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="3 controls"):
        fresh.set_controls(tensions=[1.0, 0.0])
    assert fresh.shape.wire_tensions.tolist() == [0.0, 0.0, 0.0]
