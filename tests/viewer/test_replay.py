"""``activecath view --replay DIR``: a navigation folder stepped through in its vessel (port-0 server)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from activecath.cli.app import main
from activecath.design.units import MM
from activecath.viewer import CatheterViewer
from activecath.viewer.meshes import TUBE_SIDES

pytest.importorskip("mujoco")
pytest.importorskip("pyarrow")


@pytest.fixture(scope="module")
def navigation(tmp_path_factory):
    """A short navigation (a 12 mm lead-in and a 30 deg bend) written by the command."""
    from activecath.design.files import catheter_to_toml
    from activecath.studies.vessels import Vessel, design_for, save_vessel

    a = np.linspace(0.0, np.radians(30.0), 25)
    bend = 15 * MM
    lead = np.arange(0.0, 3.0, 0.5) * MM
    pts = np.concatenate([np.c_[0 * lead, 0 * lead, lead],
                          np.c_[bend * (1 - np.cos(a)), 0 * a, 3 * MM + bend * np.sin(a)][1:]])
    vessel = Vessel(name="bend", points=pts, radii=np.full(len(pts), 1.6 * MM))
    folder = tmp_path_factory.mktemp("replay")
    save_vessel(vessel, folder / "bend.json")
    catheter_to_toml(design_for(vessel).catheter, folder / "bend.toml")
    out = folder / "nav"
    assert main(["navigate", str(folder / "bend.toml"), str(folder / "bend.json"), "--out", str(out),
                 "--step-mm", "1", "--json"]) == 0
    return out


def _backbone_centres(viewer, n):
    handle = viewer.live.handles[viewer.live.backbone_name]
    rings = np.asarray(handle.vertices[: n * TUBE_SIDES], dtype=float)
    return rings.reshape(n, TUBE_SIDES, 3).mean(axis=1)


@pytest.mark.slow
def test_replay_steps_through_the_navigation_in_its_vessel(navigation, capsys):
    from activecath.studies.vessels.navigation_files import load_navigation

    data = load_navigation(navigation)
    viewer = CatheterViewer(replay=navigation, port=0)
    try:
        assert viewer.catheter.name == data.catheter.name
        assert viewer.replay.step == data.steps - 1  # starts at the end
        last = data.shapes[-1]
        n = len(last.positions)
        np.testing.assert_allclose(_backbone_centres(viewer, n), last.positions / MM, atol=1e-4)
        assert viewer.vessel_mesh is not None and viewer.guide_mesh is not None
        # The slider moves the catheter to that step (a shape in the vessel's frame).
        viewer.replay.slider.value = 0
        np.testing.assert_allclose(_backbone_centres(viewer, n), data.shapes[0].positions / MM, atol=1e-4)
        assert "**step 0 of" in viewer.replay.readout.content
        assert viewer.shape is viewer.replay.data.shapes[0]
        # Nothing is solved in a replay: update() redraws the step shown.
        assert viewer.update() and viewer.shape is viewer.replay.data.shapes[0]
        # The tip readout and the replayed tip agree with the navigation's own table.
        np.testing.assert_allclose(viewer.shape.tip_position / MM,
                                   [data.table[f"tip_{c}_mm"][0] for c in "xyz"], atol=1e-9)
    finally:
        viewer.stop()


@pytest.mark.slow
def test_view_replay_command_writes_the_scene(navigation, tmp_path, capsys):
    glb = tmp_path / "replay.glb"
    assert main(["view", "--replay", str(navigation), "--glb", str(glb), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["replay"]["steps"] >= 2 and d["replay"]["step"] == d["replay"]["steps"] - 1
    assert d["model"] == "multibody (replay)"
    assert glb.read_bytes()[:4] == b"glTF"


def test_replay_of_a_folder_that_is_not_a_navigation(tmp_path, capsys):
    code = main(["view", "--replay", str(tmp_path), "--glb", str(tmp_path / "x.glb")])
    err = capsys.readouterr().err
    assert code == 2 and "navigation.json is missing" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.glb").exists()
