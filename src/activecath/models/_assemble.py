"""The one Shape assembler: every model's backbone samples become a :class:`~.shape.Shape`.

A model reports what only it knows — the backbone samples (s, positions, rotations), the wire
state (lengths, tensions, slack, and for pulled wires their pull) and, where it has them, its
constitutive curvatures and stress resultants — through :func:`assemble`. The Shape's rules
live here, once:

- the wire displacement (:func:`wire_displacements`): a held wire's is its pull, any other's
  the geometric shortening plus its stretch, ``compliance * tension``;
- the derived fields, vectorized and computed only when first read (:data:`RULES`): disk
  poses, wire paths and end points, per-section bends (:func:`section_bends`), curvatures from
  consecutive frames (:func:`curvatures_from_frames`), the largest bending strain.

Wire routing
------------
``"offset"``: the wires follow the backbone at their routing offset (the constant-curvature
arc and the Cosserat routing); a path is the offset curve through every sample up to the
wire's section end. ``"chord"``: the wires run straight between the holes of consecutive
disks (the disk and multibody models); a path is the polyline through the hole points on
every disk face the wire passes (:func:`activecath.design.routing.wire_face_arc_lengths`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.catheter import Catheter
from ..design.geometry import bend_from_rotation
from ..design.routing import poses_at, wire_face_arc_lengths
from ._gate import discrete_turning
from .shape import Shape

__all__ = ["RULES", "assemble", "bends_between", "curvatures_from_frames", "default", "max_bending_strain",
           "section_bends", "wire_displacements"]


def assemble(**fields: Any) -> Shape:
    """A :class:`Shape` from a model's own results (the fields of :class:`Shape`: the backbone
    samples, the wire state, ``info``, ``wire_routing``, ``state``); derived fields given as
    values or as callables of the shape replace the rules of :data:`RULES`.

    Every Shape is built here: the one place that gives it its rules."""
    return Shape(_rules=RULES, **fields)


def wire_displacements(held: NDArray[np.bool_], pulls: NDArray[np.float64] | float, shortening: NDArray[np.float64],
                       stretch: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each wire's pull at the puller, m, shape (..., n_wires): ``pulls`` for the held
    (displacement-controlled) wires, else the geometric shortening plus the wire's own stretch
    (what the puller must have drawn for that tension).

    ``stretch`` is ``compliance * tension`` (m/N times N), or where friction makes the tension
    vary along the wire its integral, ``int tension ds / EA`` plus any series compliance times
    the puller tension. ``pulls`` is read only where ``held`` (NaN elsewhere is fine); arrays
    broadcast (a batch passes (B, n_wires) shortenings and stretches)."""
    return np.where(held, pulls, shortening + stretch)


def section_bends(
    catheter: Catheter, s: NDArray[np.float64], rotations: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-section bending angle and direction from sampled frames (rad, rad).

    Each section's bend is the relative rotation between the frames at its start and end
    (samples must contain the section ends); the direction is measured in the start frame.
    """
    ends = catheter.section_ends
    idx_end = np.searchsorted(s, ends - 1e-12)
    idx_end = np.clip(idx_end, 0, len(s) - 1)
    if np.any(np.abs(s[idx_end] - ends) > 1e-9):
        raise ValueError("shape samples must include every section end")
    idx_start = np.concatenate([[0], idx_end[:-1]])
    return bends_between(rotations[idx_start], rotations[idx_end])


def bends_between(start: NDArray[np.float64], end: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bending angle and direction (rad) of frames ``end`` relative to frames ``start``, each
    (..., 3, 3): the rotation ``start^T end`` (:func:`activecath.design.geometry.bend_from_rotation`),
    the direction measured in the start frame. A section's bend is that of its end frame from
    its start frame (a batch passes (B, n_sections, 3, 3))."""
    return bend_from_rotation(np.einsum("...ji,...jk->...ik", start, end))


def max_bending_strain(curvatures: NDArray[np.float64], outer_radius: float) -> float:
    """Largest bending strain at the backbone surface, ``|u_bend| * outer radius`` (a fraction)."""
    u = curvatures
    return float(np.max(np.hypot(u[:, 0], u[:, 1]), initial=0.0) * outer_radius)


def curvatures_from_frames(s: NDArray[np.float64], rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Curvature vectors u (1/m, local frame) at the samples from consecutive frames, (n, 3).

    Each interval's rotation vector ``rotvec(R_k^T R_k+1) / ds`` is given to the sample that
    ends it (the first sample takes the first interval's); zero-length intervals give 0.
    """
    n = len(s)
    u = np.zeros((n, 3))
    if n < 2:
        return u
    ds = np.diff(s)
    rv = discrete_turning(rotations)
    keep = ds > 1e-15
    mid = np.zeros_like(rv)
    mid[keep] = rv[keep] / ds[keep, None]
    u[1:] = mid
    u[0] = mid[0]
    return u


def _disk_poses(shape: Shape, name: str) -> NDArray[np.float64]:
    p, R = poses_at(shape.catheter.disk_centers, shape.s, shape.positions, shape.rotations)
    shape._keep("disk_positions", p)
    shape._keep("disk_rotations", R)
    return p if name == "disk_positions" else R


def _wire_paths(shape: Shape) -> tuple[NDArray[np.float64], ...]:
    cat = shape.catheter
    s, P, R = shape.s, shape.positions, shape.rotations
    if shape.wire_routing == "offset":
        offsets = cat.wire_offsets  # (n_w, 3)
        points = P[:, None, :] + np.einsum("nij,wj->nwi", R, offsets)
        out = []
        for i, w in enumerate(cat.wires):
            last = min(int(np.searchsorted(s, cat.section_ends[w.section] + 1e-12)), len(s))
            out.append(np.ascontiguousarray(points[:last, i]))
        return tuple(out)
    paths = []
    for i, w in enumerate(cat.wires):
        faces = wire_face_arc_lengths(cat, i)
        p, Rf = poses_at(faces, s, P, R)
        paths.append(p + Rf @ w.offset)
    return tuple(paths)


def _wire_endpoints(shape: Shape) -> NDArray[np.float64]:
    if "wire_paths" in shape._lazy and not callable(shape._lazy["wire_paths"]):
        return np.array([[p[0], p[-1]] for p in shape._lazy["wire_paths"]])
    cat = shape.catheter
    s = shape.s
    ends = cat.section_ends[cat.wire_sections]
    idx = np.clip(np.searchsorted(s, ends - 1e-12), 0, len(s) - 1)
    offsets = cat.wire_offsets
    start = shape.positions[0] + offsets @ shape.rotations[0].T
    end = shape.positions[idx] + np.einsum("wij,wj->wi", shape.rotations[idx], offsets)
    return np.stack([start, end], axis=1)


def _bends(shape: Shape, name: str) -> NDArray[np.float64]:
    theta, beta = section_bends(shape.catheter, shape.s, shape.rotations)
    shape._keep("bending_angles", theta)
    shape._keep("bending_directions", beta)
    return theta if name == "bending_angles" else beta


#: Derived field -> the rule computing it from the shape (the Shape caches what a rule returns).
def _curvatures(shape: Shape) -> NDArray[np.float64]:
    return curvatures_from_frames(shape.s, shape.rotations)


def _max_strain(shape: Shape) -> float:
    return max_bending_strain(shape.curvatures, shape.catheter.backbone.outer_radius)


# (module-level functions and partials, so that a pickled Shape carries its rules by name)
RULES: dict[str, Callable[[Shape], Any]] = {
    "disk_positions": partial(_disk_poses, name="disk_positions"),
    "disk_rotations": partial(_disk_poses, name="disk_rotations"),
    "wire_paths": _wire_paths,
    "wire_endpoints": _wire_endpoints,
    "bending_angles": partial(_bends, name="bending_angles"),
    "bending_directions": partial(_bends, name="bending_directions"),
    "curvatures": _curvatures,
    "max_strain": _max_strain,
}


def default(shape: Shape, name: str) -> Any:
    """The rule's value of derived field ``name`` of ``shape`` (not cached)."""
    return RULES[name](shape)
