"""Vessel geometry against closed forms: helix, circular arc, straight tube (do Carmo 1976, sec. 1-5)."""

from __future__ import annotations

import doctest
import importlib
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from activecath.studies.vessels import Branch, Segment, Vessel, VesselError

MM = 1e-3


def helix(radius=5 * MM, pitch=3 * MM, turns=1.5, n=400, r_lumen=1.0 * MM) -> Vessel:
    """x = a cos t, y = a sin t, z = b t: kappa = a / (a^2 + b^2), tau = b / (a^2 + b^2)."""
    t = np.linspace(0.0, 2 * math.pi * turns, n)
    b = pitch / (2 * math.pi)
    pts = np.c_[radius * np.cos(t), radius * np.sin(t), b * t]
    return Vessel(name="helix", points=pts, radii=np.full(n, r_lumen))


def arc(R=20 * MM, angle=math.pi / 2, n=200, r_lumen=1.5 * MM) -> Vessel:
    """Quarter circle of radius R in the x-z plane, starting along +z."""
    phi = np.linspace(0.0, angle, n)
    pts = np.c_[R * (1 - np.cos(phi)), np.zeros(n), R * np.sin(phi)]
    return Vessel(name="arc", points=pts, radii=np.full(n, r_lumen))


def test_helix_curvature_and_torsion_match_the_closed_form():
    a, p = 5 * MM, 3 * MM
    b = p / (2 * math.pi)
    v = helix(a, p)
    s = np.linspace(0.1, 0.9, 17) * v.length  # away from the ends, where an interpolating spline rings
    np.testing.assert_allclose(v.curvature(s), a / (a * a + b * b), rtol=1e-5)
    np.testing.assert_allclose(v.torsion(s), b / (a * a + b * b), rtol=1e-4)
    assert v.length == pytest.approx(2 * math.pi * 1.5 * math.hypot(a, b), rel=1e-8)


def test_arc_turning_tortuosity_and_total_turning():
    R, angle = 20 * MM, math.pi / 2
    v = arc(R, angle)
    assert v.length == pytest.approx(R * angle, rel=1e-9)
    assert v.turning_angle(0.0, v.length) == pytest.approx(angle, abs=1e-7)
    assert v.total_turning(0.0, v.length) == pytest.approx(angle, rel=1e-5)
    assert v.tortuosity() == pytest.approx(angle / (2 * math.sin(angle / 2)), rel=1e-8)
    np.testing.assert_allclose(v.curvature(np.linspace(0.1, 0.9, 9) * v.length), 1 / R, rtol=1e-6)
    np.testing.assert_allclose(v.torsion(np.linspace(0.1, 0.9, 9) * v.length), 0.0, atol=1e-6)


def test_straight_tube_has_no_curvature_torsion_or_frame_rotation():
    z = np.linspace(0.0, 50 * MM, 11)
    v = Vessel(name="tube", points=np.c_[0 * z, 0 * z, z], radii=np.full(11, 1.5 * MM))
    s = np.linspace(0, v.length, 7)
    np.testing.assert_allclose(v.curvature(s), 0.0, atol=1e-9)
    np.testing.assert_allclose(v.torsion(s), 0.0, atol=1e-12)
    np.testing.assert_allclose(v.frames(s), np.broadcast_to(np.eye(3), (7, 3, 3)), atol=1e-12)


def test_frames_are_orthonormal_and_rotation_minimizing_on_a_helix():
    v = helix()
    s = np.linspace(0.0, v.length, 2001)
    F = v.frames(s)
    gram = np.einsum("nji,njk->nik", F, F)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), gram.shape), atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-10)
    np.testing.assert_allclose(F[:, :, 2], v.tangent(s), atol=1e-12)
    # No twist about the tangent: the relative rotation of consecutive frames has no component
    # along the tangent (a Frenet frame would turn about it at the torsion rate).
    rel = Rotation.from_matrix(np.einsum("nji,njk->nik", F[:-1], F[1:])).as_rotvec()
    twist_rate = rel[:, 2] / np.diff(s)
    torsion = float(v.torsion(v.length / 2))
    assert np.max(np.abs(twist_rate)) < 1e-4 * torsion


def test_nearest_point_and_wall_clearance_on_an_arc():
    R = 20 * MM
    v = arc(R)
    phi = np.array([0.2, 0.7, 1.2])
    offsets = np.array([0.3, -0.5, 1.7]) * MM  # outward (+) / inward (-) in the arc's plane
    radial = np.c_[-np.cos(phi), np.zeros(3), np.sin(phi)]  # from the centre (R, 0, 0) outward
    centre = np.array([R, 0.0, 0.0])
    q = centre + (R + offsets)[:, None] * radial
    s, d = v.nearest(q)
    np.testing.assert_allclose(s, R * phi, atol=1e-8)
    np.testing.assert_allclose(d, np.abs(offsets), atol=1e-8)
    clearance = v.wall_clearance(q, 0.1 * MM)
    np.testing.assert_allclose(clearance, 1.5 * MM - np.abs(offsets) - 0.1 * MM, atol=1e-8)
    assert clearance[2] < 0 < clearance[0]  # 1.7 mm off a 1.5 mm lumen is through the wall


def test_tube_vertices_lie_on_the_wall():
    v = arc()
    vertices, faces = v.tube(n_around=12, spacing=1 * MM)
    _, d = v.nearest(vertices)
    np.testing.assert_allclose(d, 1.5 * MM, rtol=1e-9)
    assert faces.shape[1] == 3 and faces.max() == len(vertices) - 1
    # Outward winding: the normal of each face points away from the centreline.
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    s, _ = v.nearest(tri.mean(axis=1))
    assert np.all(np.einsum("ij,ij->i", normal, tri.mean(axis=1) - v.position(s)) > 0)


def test_radius_is_linear_between_points_and_narrowest_is_found():
    z = np.linspace(0.0, 10 * MM, 11)
    r = np.linspace(2.0, 1.0, 11) * MM
    r[7] = 0.8 * MM
    v = Vessel(name="taper", points=np.c_[0 * z, 0 * z, z], radii=r)
    assert v.radius(2.5 * MM) == pytest.approx(0.5 * (r[2] + r[3]))
    s, d = v.narrowest()
    assert s == pytest.approx(7 * MM) and d == pytest.approx(1.6 * MM)


def test_resample_keeps_the_curve():
    v = helix()
    w = v.resample(0.2 * MM)
    s = np.linspace(0.05, 0.95, 9) * v.length
    np.testing.assert_allclose(w.position(s), v.position(s), atol=1e-7)
    assert w.length == pytest.approx(v.length, rel=1e-7)


def test_segment_properties_and_bifurcation_angle():
    z = np.linspace(0.0, 20 * MM, 21)
    v = Vessel(
        name="lm", points=np.c_[0 * z, 0 * z, z], radii=np.full(21, 2 * MM),
        segments=(Segment("left_main", 0.0, 8 * MM), Segment("bifurcation", 8 * MM, 10 * MM),
                  Segment("proximal", 10 * MM, 20 * MM)),
        branches=(Branch("lcx", 8 * MM, (math.sin(0.5), 0.0, math.cos(0.5)), 3 * MM),),
    )
    assert v.left_main_length == pytest.approx(8 * MM)
    assert v.proximal_diameter == pytest.approx(4 * MM)
    assert v.bifurcation_angle == pytest.approx(0.5, abs=1e-9)
    with pytest.raises(VesselError, match="no segment 'distal'.*left_main, bifurcation, proximal"):
        v.segment("distal")
    plain = Vessel(name="tube", points=v.points, radii=v.radii)
    assert plain.left_main_length is None and plain.bifurcation_angle is None
    # Without labels: the mean diameter over the first 5 mm (a taper 4 -> 2 mm over 20 mm:
    # 4 - 0.5 * 5 * 2 / 20 = 3.75 mm at the mean).
    taper = Vessel(name="taper", points=v.points, radii=np.linspace(2, 1, 21) * MM)
    assert taper.proximal_diameter == pytest.approx(3.75 * MM, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"points": np.zeros((3, 3)), "radii": np.ones(3)}, "at least 6 points"),
        ({"points": np.c_[np.zeros(6), np.zeros(6), [0, 1, 1, 2, 3, 4]], "radii": np.ones(6)},
         "points 2 and 3: the same point twice"),
        ({"points": np.c_[np.zeros(6), np.zeros(6), np.arange(6.0)], "radii": [1, 1, -1, 1, 1, 1]},
         "point 3: radius must be a finite number > 0"),
        ({"points": np.c_[np.zeros(6), np.zeros(6), np.arange(6.0)], "radii": np.ones(5)}, "5 values for 6 points"),
        ({"points": np.c_[np.zeros(6), np.zeros(6), np.arange(6.0)], "radii": np.ones(6),
          "segments": (Segment("a", 0.0, 3.0), Segment("b", 2.0, 4.0))}, "segment 'b'.*overlaps"),
        ({"points": np.c_[np.zeros(6), np.zeros(6), [0, 1, 2, np.nan, 4, 5]], "radii": np.ones(6)},
         "point 4: coordinates must be finite"),
    ],
)
def test_invalid_vessels_are_refused_with_the_point_named(kwargs, match):
    with pytest.raises(VesselError, match=match):
        Vessel(name="bad", **kwargs)


def test_arc_length_outside_the_vessel_is_refused():
    v = arc()
    with pytest.raises(VesselError, match="arc length must be in"):
        v.position(v.length * 1.01)


@pytest.mark.parametrize("name", ["activecath.studies.vessels._vessel", "activecath.studies.vessels._anatomy",
                                  "activecath.studies.vessels._synthetic"])
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0
