"""Arcs, frames and rotation helpers shared by every model (SI, arrays index-first).

Conventions
-----------
A bend of angle ``theta`` toward direction ``beta`` (both rad) rotates the base frame by
``R = Rz(beta) Ry(theta) Rz(-beta)``: the tangent tilts toward ``(cos beta, sin beta, 0)`` and the
frame is carried without twist. This is exactly the paper's (A.11) (Liu, Xu, Qi, Appendix).

Written once here and used everywhere: the rotation log map (:func:`rotation_vectors_between`
over a stack of frames; its jitted kernel ``relative_rotation_vector`` is in
:mod:`.rotation_kernels`, imported on first use so that this module does not load numba), the nearest rotation by
Newton–Schulz steps (:func:`nearest_rotations`) and rotation-minimizing frames
(:func:`rotation_minimizing_frames`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "arc_poses",
    "bend_from_rotation",
    "bend_vector",
    "nearest_rotations",
    "rotation_from_bend",
    "rotation_minimizing_frames",
    "rotation_vectors_between",
    "rotations_orthonormal_error",
]


def rotation_from_bend(theta: ArrayLike, beta: ArrayLike) -> NDArray[np.float64]:
    """Rotation ``Rz(beta) Ry(theta) Rz(-beta)`` for a twist-free bend, shape ``(..., 3, 3)``.

    Examples
    --------
    >>> R = rotation_from_bend(np.pi / 2, 0.0)
    >>> np.round(R[:, 2], 12).tolist()   # the tangent now points along +x
    [1.0, 0.0, 0.0]
    """
    theta, beta = np.broadcast_arrays(np.asarray(theta, float), np.asarray(beta, float))
    ct, st = np.cos(theta), np.sin(theta)
    cb, sb = np.cos(beta), np.sin(beta)
    R = np.empty(theta.shape + (3, 3))
    R[..., 0, 0] = cb * cb * ct + sb * sb
    R[..., 0, 1] = cb * sb * (ct - 1.0)
    R[..., 0, 2] = cb * st
    R[..., 1, 0] = cb * sb * (ct - 1.0)
    R[..., 1, 1] = sb * sb * ct + cb * cb
    R[..., 1, 2] = sb * st
    R[..., 2, 0] = -cb * st
    R[..., 2, 1] = -sb * st
    R[..., 2, 2] = ct
    return R


def bend_from_rotation(R: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bending angle and direction of a relative rotation, each shape ``(...)``.

    ``theta`` is the angle between the two tangents (0..pi); ``beta`` the azimuth of the end
    tangent in the start frame's x-y plane (-pi..pi], 0 where ``theta`` is 0.
    """
    R = np.asarray(R, float)
    tz = R[..., :, 2]
    lateral = np.hypot(tz[..., 0], tz[..., 1])
    theta = np.arctan2(lateral, tz[..., 2])
    beta = np.where(lateral > 1e-15, np.arctan2(tz[..., 1], tz[..., 0]), 0.0)
    return theta, beta


def bend_vector(theta: ArrayLike, beta: ArrayLike) -> NDArray[np.float64]:
    """``theta * (cos beta, sin beta)``: a bend as a 2-vector, linear in the wire displacements."""
    theta = np.asarray(theta, float)
    beta = np.asarray(beta, float)
    return np.stack([theta * np.cos(beta), theta * np.sin(beta)], axis=-1)


def arc_poses(
    curvature: ArrayLike, beta: ArrayLike, s: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions and rotations along a twist-free circular arc from the identity pose.

    Parameters
    ----------
    curvature : array_like, shape (...)
        1/m, >= 0.
    beta : array_like, shape (...)
        Bending direction, rad.
    s : array_like, shape (n,)
        Arc lengths along the arc, m.

    Returns
    -------
    positions : ndarray, shape (..., n, 3)
    rotations : ndarray, shape (..., n, 3, 3)
    """
    kappa = np.asarray(curvature, float)[..., None]
    beta = np.asarray(beta, float)[..., None]
    s = np.asarray(s, float)
    theta = kappa * s
    # (1 - cos(k s)) / k and sin(k s) / k, written to stay exact as k -> 0.
    half = 0.5 * theta
    sinc_half = np.sinc(half / np.pi)
    radial = s * half * sinc_half**2  # = (1 - cos theta) / kappa
    axial = s * np.sinc(theta / np.pi)  # = sin theta / kappa
    positions = np.stack(
        [radial * np.cos(beta), radial * np.sin(beta), axial * np.ones_like(beta)], axis=-1
    )
    rotations = rotation_from_bend(theta, np.broadcast_to(beta, theta.shape))
    return positions, rotations


def rotations_orthonormal_error(R: ArrayLike) -> float:
    """Largest ``|R^T R - I|`` entry over a stack of rotations (a check, not a fix)."""
    R = np.asarray(R, float)
    eye = np.eye(3)
    return float(np.max(np.abs(np.einsum("...ji,...jk->...ik", R, R) - eye)))


def rotation_vectors_between(rotations: ArrayLike) -> NDArray[np.float64]:
    """``log(R_k^T R_k+1)^vee`` for k = 0 .. n-2 (:func:`relative_rotation_vector`), shape (n-1, 3):
    the turning between consecutive frames, in the first one's axes (the curvature vector times
    the interval's length), exact for any angle below pi."""
    from .rotation_kernels import vectors_between

    R = np.ascontiguousarray(rotations, dtype=np.float64)
    out = np.zeros((max(R.shape[0] - 1, 0), 3))
    if R.shape[0] > 1:
        vectors_between(R, out)
    return out


def nearest_rotations(R: ArrayLike, steps: int = 1) -> NDArray[np.float64]:
    """Newton–Schulz steps ``R <- R (3 I - R^T R) / 2`` toward the nearest rotation of each matrix
    in a stack (..., 3, 3): each step squares the orthonormality error (Björck and Bowie 1971,
    eq. 2.6; Higham, *Functions of Matrices*, 2008, eq. 8.20), for matrices already near SO(3)
    (an integrator's frames)."""
    out = np.asarray(R, dtype=np.float64)
    eye3 = 3.0 * np.eye(3)
    for _ in range(steps):
        gram = np.einsum("...ji,...jk->...ik", out, out)
        out = 0.5 * np.einsum("...ij,...jk->...ik", out, eye3 - gram)
    return out


def rotation_minimizing_frames(points: ArrayLike, tangents: ArrayLike, first_normal: ArrayLike) -> NDArray[np.float64]:
    """Rotation-minimizing frames along a polyline by double reflection (Wang, Jüttler, Zheng,
    Liu, "Computation of rotation minimizing frames", ACM Trans. Graph. 27(1), 2008, Algorithm 1;
    doi:10.1145/1330511.1330513).

    Parameters
    ----------
    points : array_like (n, 3)
    tangents : array_like (n, 3)
        Unit tangents at the points.
    first_normal : array_like (3,)
        The first frame's normal (unit, orthogonal to the first tangent).

    Returns
    -------
    ndarray (n, 3, 3)
        Columns: normal, ``tangent x normal``, tangent. Each normal is reflected across the
        chord to the next point, then across the bisector of the reflected and the next
        tangent, and re-orthonormalized against the tangent. A repeated point (zero chord)
        keeps the previous normal.
    """
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(tangents, dtype=np.float64)
    m = len(p)
    frames = np.empty((m, 3, 3))
    x = np.array(first_normal, dtype=np.float64)
    for i in range(m):
        if i > 0:
            v1 = p[i] - p[i - 1]
            c1 = np.dot(v1, v1)
            if c1 >= 1e-30:
                xl = x - (2.0 / c1) * np.dot(v1, x) * v1
                tl = t[i - 1] - (2.0 / c1) * np.dot(v1, t[i - 1]) * v1
                v2 = t[i] - tl
                c2 = np.dot(v2, v2)
                x = xl - (2.0 / c2) * np.dot(v2, xl) * v2 if c2 > 1e-30 else xl
            x = x - np.dot(x, t[i]) * t[i]
            x /= np.linalg.norm(x)
        frames[i, :, 0] = x
        frames[i, :, 1] = np.cross(t[i], x)
        frames[i, :, 2] = t[i]
    return frames
