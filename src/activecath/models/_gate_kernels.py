"""The plausibility gate's arithmetic in numba (one pass over the samples, no temporaries).

:mod:`._gate` states the checks and formats the reasons; these kernels compute the numbers.
Each returns a code (0 = passed) and the values the reason needs, so Python only formats a
message when a check fails.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..design.rotation_kernels import relative_rotation_vector as _rotvec  # the rotation log map

__all__ = ["CHECK_FOLD", "CHECK_LENGTH", "CHECK_NONFINITE", "CHECK_ROTATION", "CHECK_SHORT_WIRE",
           "CHECK_WIRE_LENGTH", "clash", "plausibility", "turning_summary"]

CHECK_NONFINITE, CHECK_ROTATION, CHECK_LENGTH, CHECK_WIRE_LENGTH, CHECK_SHORT_WIRE, CHECK_FOLD = 1, 2, 3, 4, 5, 6


@njit(cache=True, error_model="numpy")
def plausibility(s, P, R, lengths, displacements, tensions, offsets, wire_end_s, allowed_length,
                 fold, tol_orthonormal, rel_length):
    """Checks 1-4 of :mod:`._gate` over the samples; returns (code, index, value_a, value_b).

    ``offsets`` (n_w, 3) routing offsets, ``wire_end_s`` (n_w,) arc length of each wire's end,
    ``allowed_length`` the longest the backbone can stretch to, ``fold`` whether the wires follow
    the backbone at their offset (then 1 + (u x r)_z > 0 along each wire is checked).
    """
    n = s.shape[0]
    nw = offsets.shape[0]
    for arr in (s, lengths, displacements, tensions):
        for v in arr.ravel():
            if not np.isfinite(v):
                return CHECK_NONFINITE, 0, 0.0, 0.0
    for v in P.ravel():
        if not np.isfinite(v):
            return CHECK_NONFINITE, 1, 0.0, 0.0
    for v in R.ravel():
        if not np.isfinite(v):
            return CHECK_NONFINITE, 2, 0.0, 0.0
    worst = 0.0
    det_min = np.inf
    for q in range(n):
        Rq = R[q]
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += Rq[k, i] * Rq[k, j]
                if i == j:
                    acc -= 1.0
                if abs(acc) > worst:
                    worst = abs(acc)
        det = (Rq[0, 0] * (Rq[1, 1] * Rq[2, 2] - Rq[1, 2] * Rq[2, 1])
               - Rq[0, 1] * (Rq[1, 0] * Rq[2, 2] - Rq[1, 2] * Rq[2, 0])
               + Rq[0, 2] * (Rq[1, 0] * Rq[2, 1] - Rq[1, 1] * Rq[2, 0]))
        if det < det_min:
            det_min = det
    if worst > tol_orthonormal or det_min <= 0.0:
        return CHECK_ROTATION, 0, worst, det_min
    poly = 0.0
    for q in range(n - 1):
        d0 = P[q + 1, 0] - P[q, 0]
        d1 = P[q + 1, 1] - P[q, 1]
        d2 = P[q + 1, 2] - P[q, 2]
        poly += math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if poly > allowed_length:
        return CHECK_LENGTH, 0, poly, allowed_length
    for i in range(nw):
        if not lengths[i] > 0.0:
            return CHECK_WIRE_LENGTH, i, lengths[i], 0.0
    for i in range(nw):
        # the sample at the wire's end: the first at or beyond it
        e = 0
        while e < n - 1 and s[e] < wire_end_s[i] - 1e-12:
            e += 1
        a = np.zeros(3)
        b = np.zeros(3)
        for k in range(3):
            a[k] = P[0, k] + R[0, k, 0] * offsets[i, 0] + R[0, k, 1] * offsets[i, 1] + R[0, k, 2] * offsets[i, 2]
            b[k] = P[e, k] + R[e, k, 0] * offsets[i, 0] + R[e, k, 1] * offsets[i, 1] + R[e, k, 2] * offsets[i, 2]
        straight = math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2)
        if lengths[i] < straight * (1.0 - rel_length) - 1e-12:
            return CHECK_SHORT_WIRE, i, lengths[i], straight
    if fold:
        u = np.empty(3)
        for q in range(n - 1):
            ds = s[q + 1] - s[q]
            if ds <= 1e-15:
                continue
            _rotvec(R[q], R[q + 1], u)
            ux = u[0] / ds
            uy = u[1] / ds
            mid = 0.5 * (s[q] + s[q + 1])
            for i in range(nw):
                if mid > wire_end_s[i] + 1e-12:
                    continue
                if 1.0 + ux * offsets[i, 1] - uy * offsets[i, 0] <= 1e-9:
                    return CHECK_FOLD, i, math.sqrt(ux * ux + uy * uy), mid
    return 0, 0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def turning_summary(s, R, section_starts, section_ends):
    """Per-section total bend turning (rad), the whole backbone's, and the largest bend curvature
    over the intervals (1/m) from consecutive frames."""
    n = s.shape[0]
    ns = section_starts.shape[0]
    per = np.zeros(ns)
    total = 0.0
    kmax = 0.0
    u = np.empty(3)
    for q in range(n - 1):
        _rotvec(R[q], R[q + 1], u)
        t = math.sqrt(u[0] * u[0] + u[1] * u[1])
        total += t
        ds = s[q + 1] - s[q]
        if ds > 1e-15 and t / ds > kmax:
            kmax = t / ds
        mid = 0.5 * (s[q] + s[q + 1])
        for k in range(ns):
            if mid > section_starts[k] and mid < section_ends[k]:
                per[k] += t
                break
    return per, total, kmax


@njit(cache=True, error_model="numpy")
def clash(P, R, half_thickness, radius, rim_points):
    """Largest rim overlap of consecutive disks (m; <= 0: none) and the first disk of that pair.

    The lower face's rim of disk k+1 (``rim_points`` directions) measured against the plane of
    disk k's upper face."""
    nd = P.shape[0]
    worst = 0.0
    where = -1
    for k in range(nd - 1):
        top0 = P[k, 0] + half_thickness[k] * R[k, 0, 2]
        top1 = P[k, 1] + half_thickness[k] * R[k, 1, 2]
        top2 = P[k, 2] + half_thickness[k] * R[k, 2, 2]
        Rn = R[k + 1]
        rn, tn = radius[k + 1], half_thickness[k + 1]
        for m in range(rim_points.shape[0]):
            c, sn = rim_points[m, 0], rim_points[m, 1]
            x = P[k + 1, 0] + rn * (Rn[0, 0] * c + Rn[0, 1] * sn) - tn * Rn[0, 2]
            y = P[k + 1, 1] + rn * (Rn[1, 0] * c + Rn[1, 1] * sn) - tn * Rn[1, 2]
            z = P[k + 1, 2] + rn * (Rn[2, 0] * c + Rn[2, 1] * sn) - tn * Rn[2, 2]
            h = (x - top0) * R[k, 0, 2] + (y - top1) * R[k, 1, 2] + (z - top2) * R[k, 2, 2]
            if -h > worst:
                worst = -h
                where = k
    return worst, where
