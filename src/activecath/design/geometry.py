"""Arcs, frames and rotation helpers shared by every model (SI, arrays index-first).

Conventions
-----------
A bend of angle ``theta`` toward direction ``beta`` (both rad) rotates the base frame by
``R = Rz(beta) Ry(theta) Rz(-beta)``: the tangent tilts toward ``(cos beta, sin beta, 0)`` and the
frame is carried without twist. This is exactly the paper's (A.11) (Liu, Xu, Qi, Appendix).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "arc_poses",
    "bend_from_rotation",
    "bend_vector",
    "rotation_from_bend",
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
