"""Jitted kernels of :mod:`activecath.design.geometry` (kept apart so that importing the geometry does
not load numba)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["relative_rotation_vector", "vectors_between"]


@njit(cache=True, error_model="numpy")
def relative_rotation_vector(A, B, out):
    """The rotation log map of ``A^T B`` into ``out`` (3,), exact for angles below pi.

    ``log(Q)^vee = angle / (2 sin angle) (Q32 - Q23, Q13 - Q31, Q21 - Q12)`` with
    ``cos angle = (tr Q - 1) / 2`` (Rodrigues' formula inverted; e.g. Murray, Li, Sastry, *A
    Mathematical Introduction to Robotic Manipulation*, 1994, eq. 2.17-2.18); below a sine of
    1e-8 the factor is its series ``1/2 + angle^2 / 12``.
    """
    rel = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += A[k, i] * B[k, j]
            rel[i, j] = acc
    ax0 = rel[2, 1] - rel[1, 2]
    ax1 = rel[0, 2] - rel[2, 0]
    ax2 = rel[1, 0] - rel[0, 1]
    c = 0.5 * (rel[0, 0] + rel[1, 1] + rel[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    angle = math.acos(c)
    sn = math.sqrt(max(1.0 - c * c, 0.0))
    scale = angle / (2.0 * sn) if sn > 1e-8 else 0.5 + angle * angle / 12.0
    out[0] = ax0 * scale
    out[1] = ax1 * scale
    out[2] = ax2 * scale


@njit(cache=True, error_model="numpy")
def vectors_between(R, out):
    """:func:`relative_rotation_vector` of every consecutive pair of a stack R (n, 3, 3) into out (n-1, 3)."""
    for q in range(R.shape[0] - 1):
        relative_rotation_vector(R[q], R[q + 1], out[q])
