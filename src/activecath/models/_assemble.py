"""The one Shape assembler: every model's backbone samples become a :class:`~.base.Shape`.

A model reports what only it knows — the backbone samples (s, positions, rotations), the wire
state (lengths, pulls, tensions, slack) and, where it has them, its constitutive curvatures
and stress resultants — through :func:`assemble`. Everything else a Shape offers is derived
here, vectorized, and only when first read (:func:`default`): disk poses, wire paths and end
points, per-section bends, curvatures from consecutive frames, the largest strain.

Wire routing
------------
``"offset"``: the wires follow the backbone at their routing offset (the constant-curvature
arc and the Cosserat routing); a path is the offset curve through every sample up to the
wire's section end. ``"chord"``: the wires run straight between the holes of consecutive
disks (the disk and multibody models); a path is the polyline through the hole points on
every disk face the wire passes (:func:`activecath.design.routing.wire_face_arc_lengths`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.routing import poses_at, wire_face_arc_lengths
from .base import Shape, section_bends

__all__ = ["assemble", "curvatures_from_frames", "default"]


def assemble(**fields: Any) -> Shape:
    """A :class:`Shape` from a model's own results (the fields of :class:`Shape`: the backbone
    samples, the wire state, ``info``, ``wire_routing``); derived fields given as values or as
    callables of the shape replace the defaults of :func:`default`."""
    return Shape(**fields)


def curvatures_from_frames(s: NDArray[np.float64], rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Curvature vectors u (1/m, local frame) at the samples from consecutive frames, (n, 3).

    Each interval's rotation vector ``rotvec(R_k^T R_k+1) / ds`` is given to the sample that
    ends it (the first sample takes the first interval's); zero-length intervals give 0.
    """
    from ._gate import discrete_turning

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


def _disk_poses(shape: Shape) -> None:
    p, R = poses_at(shape.catheter.disk_centers, shape.s, shape.positions, shape.rotations)
    shape._lazy["disk_positions"] = p
    shape._lazy["disk_rotations"] = R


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


def _bends(shape: Shape) -> None:
    theta, beta = section_bends(shape.catheter, shape.s, shape.rotations)
    shape._lazy["bending_angles"] = theta
    shape._lazy["bending_directions"] = beta


def default(shape: Shape, name: str) -> Any:
    """The default value of derived field ``name`` of ``shape`` (cached by the Shape)."""
    if name in ("disk_positions", "disk_rotations"):
        _disk_poses(shape)
        return shape._lazy[name]
    if name == "wire_paths":
        return _wire_paths(shape)
    if name == "wire_endpoints":
        return _wire_endpoints(shape)
    if name in ("bending_angles", "bending_directions"):
        _bends(shape)
        return shape._lazy[name]
    if name == "curvatures":
        return curvatures_from_frames(shape.s, shape.rotations)
    if name == "max_strain":
        u = shape.curvatures
        return float(np.max(np.hypot(u[:, 0], u[:, 1]), initial=0.0) * shape.catheter.backbone.outer_radius)
    raise KeyError(name)
