"""Where the wires run on a given backbone: hole points on every disk face and path lengths.

Every model reports its backbone as sampled frames; these helpers turn them into the wire
paths the models, the plots and the reports share. A wire is straight inside each rigid disk
(along the disk's normal) and straight between the holes of consecutive disks (a chord); an
unguided wire (``guided = false``) runs in one straight segment from the base plate to its end
disk. The continuous offset-curve length of the Cosserat/constant-curvature view is
:func:`offset_curve_length`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .catheter import Catheter

__all__ = [
    "face_arc_lengths",
    "offset_curve_length",
    "poses_at",
    "polyline_length",
    "wire_face_arc_lengths",
    "wire_paths",
]


def poses_at(
    s_query: NDArray[np.float64],
    s: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Backbone positions and frames at ``s_query``: exact samples where present, else
    linear/slerp interpolation between neighbours."""
    s_query = np.asarray(s_query, float)
    idx = np.clip(np.searchsorted(s, s_query - 1e-12), 0, len(s) - 1)
    exact = np.abs(s[idx] - s_query) <= 1e-12
    p = positions[idx].copy()
    R = rotations[idx].copy()
    if not np.all(exact):
        q = s_query[~exact]
        p[~exact] = np.column_stack([np.interp(q, s, positions[:, k]) for k in range(3)])
        from scipy.spatial.transform import Rotation, Slerp  # here: 0.3 s to import, rarely needed

        R[~exact] = Slerp(s, Rotation.from_matrix(rotations))(np.clip(q, s[0], s[-1])).as_matrix()
    return p, R


def face_arc_lengths(catheter: Catheter) -> NDArray[np.float64]:
    """Sorted arc lengths of every disk face (lower and upper), duplicates removed."""
    return np.unique(catheter.disk_spans.ravel())


def wire_face_arc_lengths(catheter: Catheter, wire: int) -> NDArray[np.float64]:
    """Arc lengths of the faces a wire passes, base plate's lower face first.

    A guided wire meets every disk face up to its end disk; an unguided one only the base
    plate's and its end disk's faces.
    """
    spans = catheter.disk_spans
    w = catheter.wires[wire]
    end = catheter.section_ends[w.section]
    last = int(np.flatnonzero(np.abs(spans[:, 1] - end) < 1e-12)[0])
    chosen = spans[: last + 1] if w.guided else spans[[0, last]]
    return np.unique(chosen.ravel())


def wire_paths(
    catheter: Catheter,
    s: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
) -> tuple[NDArray[np.float64], ...]:
    """Each wire's polyline through its hole points, base frame, m."""
    paths = []
    for i, w in enumerate(catheter.wires):
        faces = wire_face_arc_lengths(catheter, i)
        p, R = poses_at(faces, s, positions, rotations)
        paths.append(p + R @ w.offset)
    return tuple(paths)


def polyline_length(points: NDArray[np.float64]) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def offset_curve_length(
    s: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    offset: NDArray[np.float64],
    s_end: float,
) -> float:
    """Length of the curve ``p(s) + R(s) offset`` from 0 to ``s_end`` over the samples (a fine
    polyline: second-order accurate in the sample spacing)."""
    keep = s <= s_end + 1e-12
    pts = positions[keep] + rotations[keep] @ offset
    return polyline_length(pts)
