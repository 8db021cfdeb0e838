"""Triangle meshes of a catheter's parts: tubes along curves and disks with their holes.

Pure functions on arrays (no viser), shared by the live scene and the GLB export, so what is
exported is what is drawn. Units are whatever the caller passes (the scene uses mm, the GLB
export metres).

The tube generator is our own because it must run at slider rate: the backbone and every wire
are re-meshed on each update, and only the vertices change (the faces depend on the sample
count alone and are cached). Disks are meshed once with trimesh (polygon with holes through
shapely, triangulated by earcut, extruded) and only moved afterwards.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.geometry import rotation_minimizing_frames

__all__ = [
    "disk_mesh",
    "transport_frames",
    "tube_faces",
    "tube_vertices",
]

#: Sides of the polygon that stands for a circular tube cross-section.
TUBE_SIDES = 12


@lru_cache(maxsize=64)
def tube_faces(n_rings: int, sides: int = TUBE_SIDES, capped: bool = True) -> NDArray[np.uint32]:
    """Triangles of a tube of ``n_rings`` rings of ``sides`` vertices (see :func:`tube_vertices`).

    Parameters
    ----------
    n_rings : int
        Rings along the tube, >= 2.
    sides : int
        Vertices per ring, >= 3.
    capped : bool
        Close both ends (two extra vertices, the end centres, follow the rings).

    Returns
    -------
    ndarray of uint32, shape (F, 3)
        Counter-clockwise seen from outside (normals point away from the axis).

    Examples
    --------
    >>> tube_faces(3, 4).shape        # 2 x 4 quads of 2 triangles, and 2 caps of 4
    (24, 3)
    """
    if n_rings < 2 or sides < 3:
        raise ValueError(f"a tube needs >= 2 rings and >= 3 sides, got {n_rings} and {sides}")
    ring = np.arange(n_rings - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    a = ring + j
    b = ring + (j + 1) % sides
    c = a + sides
    d = b + sides
    quads = np.stack([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=2).reshape(-1, 3)
    if not capped:
        return quads.astype(np.uint32)
    start, end = n_rings * sides, n_rings * sides + 1
    k = np.arange(sides)
    k1 = (k + 1) % sides
    last = (n_rings - 1) * sides
    caps = np.concatenate([
        np.column_stack([np.full(sides, start), k1, k]),
        np.column_stack([np.full(sides, end), last + k, last + k1]),
    ])
    return np.concatenate([quads, caps]).astype(np.uint32)


def transport_frames(points: ArrayLike) -> NDArray[np.float64]:
    """Rotation-minimising frames along a polyline (double reflection, Wang et al. 2008:
    :func:`activecath.design.geometry.rotation_minimizing_frames`), with vertex tangents the mean of
    the adjacent segment directions.

    Parameters
    ----------
    points : array_like, shape (n, 3)

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Columns: normal, binormal, tangent. Repeated points take the previous frame.

    References
    ----------
    W. Wang, B. Jüttler, D. Zheng, Y. Liu, "Computation of rotation minimizing frames",
    ACM Trans. Graph. 27(1), 2008. doi:10.1145/1330511.1330513
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    seg = np.diff(p, axis=0)
    length = np.linalg.norm(seg, axis=1)
    tangent = np.empty((n, 3))
    good = length > 1e-15
    t_seg = np.where(good[:, None], seg / np.where(good, length, 1.0)[:, None], 0.0)
    # Vertex tangents: mean of the adjacent segment directions (ends: their one segment).
    tangent[0] = t_seg[0] if n > 1 else (0.0, 0.0, 1.0)
    tangent[-1] = t_seg[-1] if n > 1 else (0.0, 0.0, 1.0)
    if n > 2:
        tangent[1:-1] = t_seg[:-1] + t_seg[1:]
    norms = np.linalg.norm(tangent, axis=1)
    for i in range(n):  # a zero tangent (repeated point or reversal) keeps the last good one
        if norms[i] < 1e-12:
            tangent[i] = tangent[i - 1] if i else (0.0, 0.0, 1.0)
            norms[i] = 1.0
    tangent /= norms[:, None]
    # First normal: the world axis least aligned with the tangent, made orthogonal.
    t0 = tangent[0]
    axis = np.eye(3)[int(np.argmin(np.abs(t0)))]
    r = axis - np.dot(axis, t0) * t0
    r /= np.linalg.norm(r)
    return rotation_minimizing_frames(p, tangent, r)


@lru_cache(maxsize=8)
def _ring(sides: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    angle = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    return np.cos(angle), np.sin(angle)


def tube_vertices(
    points: ArrayLike,
    radius: float | ArrayLike,
    frames: ArrayLike | None = None,
    sides: int = TUBE_SIDES,
    capped: bool = True,
) -> NDArray[np.float32]:
    """Vertices of a tube around a curve, matching :func:`tube_faces` ``(len(points), sides)``.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The tube's axis.
    radius : float or array_like, shape (n,)
        Tube radius, constant or per point (a vessel lumen).
    frames : array_like, shape (n, 3, 3), optional
        Cross-section frames (columns local x, y, tangent), e.g. a :class:`~activecath.Shape`'s
        backbone ``rotations``; default :func:`transport_frames` of the points.
    sides : int
    capped : bool
        Append the two end centres (for capped faces).

    Returns
    -------
    ndarray of float32, shape (n * sides [+ 2], 3)
    """
    p = np.asarray(points, dtype=np.float64)
    R = transport_frames(p) if frames is None else np.asarray(frames, dtype=np.float64)
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(p),))
    cos, sin = _ring(sides)
    rings = p[:, None, :] + r[:, None, None] * (
        cos[None, :, None] * R[:, None, :, 0] + sin[None, :, None] * R[:, None, :, 1]
    )
    out = rings.reshape(-1, 3)
    if capped:
        out = np.concatenate([out, p[[0, -1]]])
    return out.astype(np.float32)


def disk_mesh(
    diameter: float,
    thickness: float,
    hole_centres: ArrayLike,
    hole_diameter: float,
    centre_hole_diameter: float = 0.0,
):
    """A disk of the catheter as a closed mesh: a plate with a hole per wire that passes it.

    Parameters
    ----------
    diameter, thickness : float
        Outer diameter and length along the backbone; the disk spans z in
        ``[-thickness / 2, thickness / 2]`` of its own frame (centre at the origin, x toward wire
        angle 0, as :attr:`~activecath.Shape.disk_rotations`).
    hole_centres : array_like, shape (k, 2)
        x, y of each wire hole in the disk frame.
    hole_diameter : float
    centre_hole_diameter : float
        The backbone's bore (0 = none).

    Returns
    -------
    trimesh.Trimesh
    """
    import trimesh
    from shapely.geometry import Point

    plate = Point(0.0, 0.0).buffer(0.5 * diameter, quad_segs=16)
    holes = [Point(float(x), float(y)).buffer(0.5 * hole_diameter, quad_segs=4)
             for x, y in np.asarray(hole_centres, dtype=np.float64).reshape(-1, 2)]
    if centre_hole_diameter > 0:
        holes.append(Point(0.0, 0.0).buffer(0.5 * centre_hole_diameter, quad_segs=6))
    for hole in holes:
        plate = plate.difference(hole)
    mesh = trimesh.creation.extrude_polygon(plate, height=thickness, engine="earcut")
    mesh.apply_translation((0.0, 0.0, -0.5 * thickness))
    return mesh
