"""``activecath view --vessel``: the lumen is drawn in the catheter's frame (base at the ostium)."""

from __future__ import annotations

import numpy as np
import pytest

from activecath.studies.vessels import phantom
from activecath.viewer.overlays import vessel_arrays


def test_plain_vessel_is_drawn_in_the_catheter_frame():
    lad = phantom("lad")
    points, radii = vessel_arrays(lad, in_catheter_frame=True)
    # The catheter's base plate is at the origin pointing along +z: so must the vessel's ostium be.
    assert np.allclose(points[0], 0.0, atol=1e-12)
    t0 = (points[1] - points[0]) / np.linalg.norm(points[1] - points[0])
    assert t0 @ np.array([0.0, 0.0, 1.0]) == pytest.approx(1.0, abs=1e-4)
    # A rigid motion: distances along the vessel unchanged, radii those of the vessel.
    raw, raw_r = vessel_arrays(lad)
    assert np.allclose(np.linalg.norm(np.diff(points, axis=0), axis=1), np.linalg.norm(np.diff(raw, axis=0), axis=1))
    assert np.allclose(radii, raw_r)
    # A vessel somewhere else, heading along -x: drawn raw it would miss the catheter entirely;
    # in the catheter's frame its ostium is at the base and it heads along +z.
    from scipy.spatial.transform import Rotation

    from activecath.studies.vessels import Vessel

    turn = Rotation.from_euler("y", -90, degrees=True).as_matrix()
    moved = Vessel(name="moved", points=lad.points @ turn.T + np.array([0.03, -0.01, 0.02]), radii=lad.radii)
    far, _ = vessel_arrays(moved)
    near, _ = vessel_arrays(moved, in_catheter_frame=True)
    assert np.linalg.norm(far[0]) > 0.03 and np.allclose(near[0], 0.0, atol=1e-12)
    # The same drawing as the unmoved vessel's, up to a roll about the base axis (the frame's x
    # axis is taken nearest the global +x, which the move turned).
    assert np.allclose(near[:, 2], points[:, 2], atol=1e-6)
    assert np.allclose(np.hypot(near[:, 0], near[:, 1]), np.hypot(points[:, 0], points[:, 1]), atol=1e-6)
