"""The viewer's controls end to end on a port-0 server: modes, models, overlay, exports, extras."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
import pytest

import activecath
from activecath import Actuation
from activecath.design.units import MM
from activecath.viewer import CatheterViewer
from activecath.viewer.meshes import TUBE_SIDES


def test_pull_mode_keeps_the_shape_and_drives_by_displacement(fresh):
    fresh.set_controls(tensions=[5.0, 0.0, 0.0])
    tip = fresh.shape.tip_position.copy()
    fresh.set_mode("pull (mm)")
    assert fresh.actuation().displacements is not None and fresh.actuation().tensions is None
    assert all(p.visible for p in fresh.pull_sliders) and not any(t.visible for t in fresh.wire_sliders)
    # Same catheter, now held by the pulls that 5 N produced (wires 2 and 3 let out, at zero tension).
    np.testing.assert_allclose(fresh.shape.tip_position, tip, atol=1e-7)
    np.testing.assert_allclose(fresh.shape.wire_tensions, [5.0, 0.0, 0.0], atol=1e-5)
    fresh.pull_sliders[0].value = 2.0
    assert fresh.shape.wire_displacements[0] == pytest.approx(2.0 * MM)


def test_reset_straightens(fresh):
    fresh.set_controls(tensions=[4.0, 0.0, 2.0], tip_moment=[0.0, 5e-3, 0.0])
    fresh.reset()
    np.testing.assert_allclose(fresh.shape.tip_position, [0.0, 0.0, fresh.catheter.length], atol=1e-12)


def test_model_selector_and_load_sliders(fresh):
    assert all(h.visible for h in fresh.force_sliders)  # cosserat takes tip loads
    fresh.set_controls(tensions=[3.0, 0.0, 0.0])
    assert fresh.select_model("constant_curvature")
    assert fresh.model.name == "constant_curvature" and fresh.shape.model == "constant_curvature"
    assert not any(h.visible for h in fresh.force_sliders)
    assert "constant_curvature" in fresh.readout.content
    assert not fresh.select_model("no_such_model")
    assert "unknown model" in fresh.status and fresh.model.name == "constant_curvature"


def test_all_models_overlay_draws_a_ghost_per_other_model(fresh):
    fresh.set_controls(tensions=[4.0, 0.0, 0.0])
    fresh.overlay_box.value = True  # the checkbox's callback draws the ghosts
    assert set(fresh.ghosts) == {"constant_curvature"}
    ghost = fresh.ghosts["constant_curvature"]
    assert "/ghosts/constant_curvature/backbone" in ghost.handles
    direct = activecath.get_model("constant_curvature", fresh.catheter).solve(Actuation(tensions=[4.0, 0.0, 0.0]))
    np.testing.assert_allclose(ghost.shape.tip_position, direct.tip_position, atol=1e-12)
    # A ghost is the backbone and the wires of its model, drawn where that model puts them.
    prefix = "/ghosts/constant_curvature"
    assert set(ghost.handles) == {f"{prefix}/backbone"} | {f"{prefix}/wires/wire_{i}" for i in (1, 2, 3)}
    n = len(direct.positions)
    rings = np.asarray(ghost.handles[f"{prefix}/backbone"].vertices[: n * TUBE_SIDES], dtype=float)
    np.testing.assert_allclose(rings.reshape(n, TUBE_SIDES, 3).mean(axis=1), direct.positions / MM, atol=1e-5)
    fresh.overlay_box.value = False
    assert fresh.ghosts == {}


def test_ghosts_follow_the_sliders(fresh):
    """With the overlay on, a slider move redraws the ghosts too (in the overlay's own thread)."""
    import time

    fresh.overlay_box.value = True
    fresh.wire_sliders[2].value = 5.0
    deadline = time.monotonic() + 30.0
    ghost = fresh.ghosts["constant_curvature"]
    while time.monotonic() < deadline and ghost.shape.wire_tensions[2] != 5.0:
        time.sleep(0.02)
    assert ghost.shape.wire_tensions.tolist() == [0.0, 0.0, 5.0]
    assert "constant_curvature: tip" in fresh.overlay_legend.content


def test_glb_export_holds_the_drawn_meshes_in_metres(fresh):
    import trimesh

    fresh.set_controls(tensions=[6.0, 0.0, 0.0])
    scene = trimesh.load(io.BytesIO(fresh.scene_glb()), file_type="glb")
    names = set(scene.graph.nodes_geometry)
    assert {"catheter/backbone", "catheter/base_plate", "catheter/disks/disk_4", "catheter/wires/wire_3"} <= names
    backbone = scene.dump(concatenate=False)
    top = max(float(m.bounds[1, 2]) for m in backbone)
    # The highest point of the scene is the tip disk's rim, within a disk radius of the tip.
    assert abs(top - fresh.shape.tip_position[2]) < 0.5 * fresh.catheter.sections[0].disk_diameter


def test_export_button_writes_a_file(fresh):
    fresh._on_glb(None)
    written = sorted(fresh.export_dir.glob("*.glb"))
    assert written and written[-1].stat().st_size > 1000


@pytest.mark.skipif(pytest.importorskip("pyarrow") is None, reason="pyarrow missing")
def test_workspace_points_are_drawn(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(7)
    xyz = rng.normal(size=(50, 3)) * 5 + [0, 0, 20]
    converged = rng.random(50) > 0.2
    pq.write_table(pa.table({"sample_id": np.arange(50), "tip_x_mm": xyz[:, 0], "tip_y_mm": xyz[:, 1],
                             "tip_z_mm": xyz[:, 2], "converged": converged}), tmp_path / "workspace.parquet")
    with CatheterViewer("liu2020", "constant_curvature", port=0, workspace=tmp_path) as v:
        # Scene unit mm; viser sends point clouds as float16 (3 significant digits).
        np.testing.assert_allclose(v.workspace_cloud.points, xyz, rtol=2e-3, atol=2e-3)
        colors = np.asarray(v.workspace_cloud.colors)
        assert (colors[converged] == [40, 150, 240]).all() and (colors[~converged] == [230, 60, 60]).all()
        assert v.workspace_box.visible
        v.workspace_box.value = False
        assert not v.workspace_cloud.visible


def test_workspace_errors_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="no workspace.parquet"):
        CatheterViewer("liu2020", "constant_curvature", port=0, workspace=tmp_path)


def test_vessel_lumen_is_a_tube_of_the_lumen_radius():
    s = np.linspace(0.0, 40e-3, 30)
    vessel = SimpleNamespace(name="straight", points=np.c_[0 * s, 0 * s, s], radii=np.full(30, 2e-3))
    with CatheterViewer("liu2020", "constant_curvature", port=0, vessel=vessel) as v:
        verts = np.asarray(v.vessel_mesh.vertices, dtype=float).reshape(30, 24, 3)
        np.testing.assert_allclose(np.hypot(verts[..., 0], verts[..., 1]), 2.0, rtol=1e-5)  # mm
        assert v.vessel_box.visible


def test_vessel_by_name_needs_the_vessels_module():
    try:
        import activecath.studies.vessels  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="activecath.studies.vessels"):
            CatheterViewer("liu2020", "constant_curvature", port=0, vessel="lad")
    else:
        with CatheterViewer("liu2020", "constant_curvature", port=0, vessel="lad") as v:
            assert len(np.asarray(v.vessel_mesh.vertices)) > 0


def test_tip_gizmo_drives_the_wires_by_ik(fresh):
    """activecath.kinematics.ik behind the gizmo: a reachable target is met and the sliders take the
    tensions; an unreachable one shows the closest shape and says why."""
    assert fresh.ik is not None
    # A reachable target: where 3 N and 1 N put the tip (an independent forward solve).
    target = activecath.get_model("cosserat", fresh.catheter).solve(
        Actuation(tensions=[3.0, 1.0, 0.0])).tip_position
    assert fresh.move_tip_to(target), fresh.status
    np.testing.assert_allclose(fresh.shape.tip_position, target, atol=1e-5)
    np.testing.assert_allclose([h.value for h in fresh.wire_sliders], fresh.shape.wire_tensions, atol=1e-9)
    fresh.set_gizmo(True)
    np.testing.assert_allclose(fresh.gizmo.position, fresh.shape.tip_position / MM, atol=1e-6)
    fresh.set_gizmo(False)
    assert not fresh.move_tip_to(np.array([0.0, 0.0, 40.0]) * MM)  # longer than the catheter
    assert fresh.status.startswith("ik:") and "not reachable" in fresh.status


def test_gizmo_toggle_follows_the_ik_module(fresh):
    from activecath.viewer.app import ik_module

    assert fresh.ik_box.visible == (ik_module() is not None)


def test_ik_module_when_present():
    from activecath.viewer.app import ik_module

    assert ik_module() is not None
    with CatheterViewer("liu2020", "cosserat", port=0, models=["cosserat"]) as v:
        target = v.model.solve(Actuation(tensions=[3.0, 1.0, 0.0])).tip_position
        assert v.move_tip_to(target), v.status
        np.testing.assert_allclose(v.shape.tip_position, target, atol=1e-5)


def test_a_typed_value_outside_the_range_is_brought_into_it_and_said(fresh):
    """Issue 22 item 11: the box showed 40 N while the shape was the last good one."""
    slider = fresh.wire_sliders[0]
    top = slider.max
    slider.value = top + 10.0  # as a value typed into the slider's number box
    assert slider.value == pytest.approx(top)
    assert fresh.shape.wire_tensions[0] == pytest.approx(top, rel=1e-9)
    assert "is outside its range" in fresh.readout.content and f"set to {top:g}" in fresh.readout.content
    slider.value = 1.0
    assert "outside its range" not in fresh.readout.content
