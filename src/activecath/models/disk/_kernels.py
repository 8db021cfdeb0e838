"""Numba kernels of the ``disk`` model: a march over the disks with a local solve per gap.

The rod between two disks is integrated by the shared segment kernel
:func:`._rod_kernels.integrate_spans` (one load-free span: no tendons, no distributed load);
this module adds only what is specific to discretely routed wires: straight chords between the
holes of consecutive disks, capstan friction at the holes and the march that strings the gaps
together.

Formulation
-----------
Cut the catheter anywhere inside gap j (between disk j and disk j+1). Everything above the cut
(backbone, disks, the pieces of wire above the cut) is in equilibrium under the tip load, the
backbone's internal wrench (n, m) at the cut and the tension of every wire chord the cut
crosses. So the *total* wrench of a cut, backbone plus chords,

.. math::

    W_f = n + \\sum_i \\tau_i d_i, \\qquad
    W_m = m + p \\times n + \\sum_i c_i \\times \\tau_i d_i

(d_i the unit chord direction toward the tip, c_i any point of chord i; moments about the base
origin) is the same in every gap: ``W = (F_tip, M_tip + p_tip x F_tip)``. Disk jump
conditions (force on a disk = tension x (outgoing - incoming unit chord), moment = hole offset
x force) are exactly the differences of this identity between consecutive gaps, so they never
appear explicitly. The wires' tensions change only at holes (capstan law).

In gap j, written in the frame of disk j's upper face (origin at the backbone point, offsets
o_i of the holes), the unknowns are the backbone's n, m at the gap start. Integrating the
load-free rod over the gap gives the next disk's pose (dp, dR) and so the chords
``a_i = dp + dR o_i - o_i``; the local equations are

.. math::

    E_f = n + \\sum_i \\tau_i d_i - W_f = 0, \\qquad
    E_m = m + \\sum_i o_i \\times \\tau_i d_i - W_m = 0

with ``d_i = a_i / |a_i|`` and ``tau_i = tau_in_i exp(-sigma_i mu_i phi_i)``, ``phi_i`` the
angle between the incoming and outgoing chord at disk j's hole. They are solved by Newton on
the exact Jacobian (segment sensitivities chained through the chord geometry); the global
unknowns are only the total moment ``W_m`` (3), the tensions of pull-controlled wires and the
end-hole positions of unguided wires (one straight chord across many gaps, whose line must be
known to subtract it from the total wrench). Forward-mode tangents of everything with respect
to those unknowns are propagated through the local solves (implicit function theorem), so the
global Newton also runs on an exact Jacobian of the discrete map.

Symbols
-------
=========  ===========================================================================
code       meaning
=========  ===========================================================================
W (6,)     total wrench (W_f, W_m) in the current disk frame, W_m about its origin
y (6,)     backbone n, m at a gap start, disk frame
sm         sigma * mu: sliding direction (+1 pulling, -1 releasing) times friction
tau_in     tension of a wire where it enters the current hole (N)
d_in       unit direction of the incoming wire piece, current disk frame
TL         integral of tension over the wire's reference length (N m): stretch = TL / EA
=========  ===========================================================================

First-call compile time
-----------------------
numba compiles every njit function into its own LLVM module and links (re-optimizes and
re-emits) the code of every function it calls into it, so the big RK4 kernel costs ~1.5 s
in each function that calls it, directly or not. Hence :func:`march` calls
:func:`._rod_kernels.integrate_spans` itself (the local Newton loop is written out in it,
around a single evaluation) and :func:`_gap_residual` only post-processes the integrated
state; and no kernel assigns arrays to array slices (``a[i] = v``, ``a[:, j] = b + c``) or
uses array expressions: numba compiles a broadcasting routine with a formatted shape-mismatch
error for each, 0.1-0.3 s apiece. Written as explicit loops instead (the same floating-point
operations in the same order, so the results are bit-identical).

Rotations of the segment kernel's state are row-major (``R[i, j] = y[3 + 3 i + j]``).
Every kernel uses numpy's error model, like :mod:`._rod_kernels`: a zero pivot or a degenerate
chord gives inf/NaN, which the model reports as a non-converged solve instead of raising.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._rod_kernels import STATE_SIZE, integrate_spans

__all__ = ["sample_gaps"]

_SMALL_ANGLE = 1e-12  # below this sin(wrap angle) the capstan angle's derivative is taken as 0


@njit(cache=True, error_model="numpy")
def _cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True, error_model="numpy")
def _mm(A, B):
    """A @ B for small dense arrays (explicit loops: no BLAS call overhead)."""
    n, m = A.shape
    k = B.shape[1]
    out = np.zeros((n, k))
    for i in range(n):
        for l in range(m):
            a = A[i, l]
            if a != 0.0:
                for j in range(k):
                    out[i, j] += a * B[l, j]
    return out


@njit(cache=True, error_model="numpy")
def _mtm(A, B):
    """A.T @ B for small dense arrays."""
    m, n = A.shape
    k = B.shape[1]
    out = np.zeros((n, k))
    for l in range(m):
        for i in range(n):
            a = A[l, i]
            if a != 0.0:
                for j in range(k):
                    out[i, j] += a * B[l, j]
    return out


@njit(cache=True, error_model="numpy")
def _mv(A, v):
    """A @ v for A (3, 3)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]
    return out


@njit(cache=True, error_model="numpy")
def _mtv(A, v):
    """A.T @ v for A (3, 3)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[0, i] * v[0] + A[1, i] * v[1] + A[2, i] * v[2]
    return out


@njit(cache=True, error_model="numpy")
def _skew_mat(a, B):
    """[a]x @ B for B (3, k)."""
    k = B.shape[1]
    out = np.empty((3, k))
    for j in range(k):
        out[0, j] = a[1] * B[2, j] - a[2] * B[1, j]
        out[1, j] = a[2] * B[0, j] - a[0] * B[2, j]
        out[2, j] = a[0] * B[1, j] - a[1] * B[0, j]
    return out


@njit(cache=True, error_model="numpy")
def _wrap(d_in, d):
    """Wrap angle between unit vectors and its gradients w.r.t. d and d_in (both tangential)."""
    co = d_in[0] * d[0] + d_in[1] * d[1] + d_in[2] * d[2]
    c = _cross(d_in, d)
    s = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    phi = math.atan2(s, co)
    g_d = np.zeros(3)
    g_in = np.zeros(3)
    if s > _SMALL_ANGLE:
        for a in range(3):
            g_d[a] = -(d_in[a] - co * d[a]) / s
            g_in[a] = -(d[a] - co * d_in[a]) / s
    return phi, g_d, g_in


@njit(cache=True, error_model="numpy")
def _project_rotation(ye, Ye):
    """One Newton-Schulz step toward SO(3) on the rotation of ``ye``, with its derivative.

    RK4 does not keep R orthonormal (an error ~ (h kappa)^5 per step); the march expresses the
    constant total wrench in every disk frame with R^T, so that error would accumulate into
    the wrench. ``R <- R (3 I - R^T R) / 2`` squares the orthonormality error; ``Ye`` gets the
    exact derivative of this map, so Jacobians stay exact for the discrete scheme.
    """
    k = Ye.shape[1]
    A = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            A[r, c] = ye[3 + 3 * r + c]
    N = _mtm(A, A)
    B = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            B[r, c] = (3.0 if r == c else 0.0) - N[r, c]
    AB = _mm(A, B)
    dA = np.empty((3, 3))
    dN = np.empty((3, 3))
    for j in range(k):
        for r in range(3):
            for c in range(3):
                dA[r, c] = Ye[3 + 3 * r + c, j]
        N1 = _mtm(dA, A)
        N2 = _mtm(A, dA)
        for r in range(3):
            for c in range(3):
                dN[r, c] = N1[r, c] + N2[r, c]
        P1 = _mm(dA, B)
        P2 = _mm(A, dN)
        for r in range(3):
            for c in range(3):
                Ye[3 + 3 * r + c, j] = 0.5 * (P1[r, c] - P2[r, c])
    for r in range(3):
        for c in range(3):
            ye[3 + 3 * r + c] = 0.5 * AB[r, c]


@njit(cache=True, error_model="numpy")
def _gap_start(y):
    """Segment state at a gap start: disk frame (p = 0, R = I), backbone wrench ``y`` (6,)."""
    y0 = np.zeros(STATE_SIZE)
    y0[3] = 1.0
    y0[7] = 1.0
    y0[11] = 1.0
    for a in range(6):
        y0[12 + a] = y[a]
    return y0


@njit(cache=True, error_model="numpy")
def _gap_residual(y, ye, Ye, W, act, offsets, tau_in, d_in, sm, lever):
    """Local residual, Jacobian and chord data of one gap at backbone wrench ``y``.

    ``ye, Ye``: the load-free segment integrated over the gap from :func:`_gap_start` (y)
    (projected onto SO(3) here, in place). The integration itself is left to the caller,
    :func:`march`: that keeps the big RK4 kernel out of this function's compiled module
    (numba re-optimizes every callee inside each caller's module).

    Returns (E (6,), J (6, 6), res (N), ye (18,), Ye (18, 6), d (na, 3), ell (na,),
    tau (na,), g (na,), S (na, 3, 6), phi (na,), gd (na, 3), gin (na, 3)).
    """
    na = act.shape[0]
    _project_rotation(ye, Ye)
    E = np.empty(6)
    J = np.zeros((6, 6))
    for a in range(6):
        E[a] = y[a] - W[a]
        J[a, a] = 1.0
    d = np.empty((na, 3))
    ell = np.empty(na)
    tau = np.empty(na)
    gg = np.empty(na)
    S = np.empty((na, 3, 6))
    phi = np.empty(na)
    gd = np.empty((na, 3))
    gin = np.empty((na, 3))
    P = np.empty((3, 3))
    D = np.empty((3, 3))
    DS = np.empty((3, 6))
    for q in range(na):
        i = act[q]
        ox_, oy_, oz_ = offsets[i, 0], offsets[i, 1], offsets[i, 2]
        a0 = ye[0] + ye[3] * ox_ + ye[4] * oy_ + ye[5] * oz_ - ox_
        a1 = ye[1] + ye[6] * ox_ + ye[7] * oy_ + ye[8] * oz_ - oy_
        a2 = ye[2] + ye[9] * ox_ + ye[10] * oy_ + ye[11] * oz_ - oz_
        for r in range(3):
            for c in range(6):
                S[q, r, c] = Ye[r, c] + Ye[3 + 3 * r, c] * ox_ + Ye[4 + 3 * r, c] * oy_ + Ye[5 + 3 * r, c] * oz_
        L = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        d0, d1, d2 = a0 / L, a1 / L, a2 / L
        e0, e1, e2 = d_in[q, 0], d_in[q, 1], d_in[q, 2]
        co = e0 * d0 + e1 * d1 + e2 * d2
        c0 = e1 * d2 - e2 * d1
        c1 = e2 * d0 - e0 * d2
        c2 = e0 * d1 - e1 * d0
        sn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        ph = math.atan2(sn, co)
        if sn > _SMALL_ANGLE:
            gd[q, 0] = -(e0 - co * d0) / sn
            gd[q, 1] = -(e1 - co * d1) / sn
            gd[q, 2] = -(e2 - co * d2) / sn
            gin[q, 0] = -(d0 - co * e0) / sn
            gin[q, 1] = -(d1 - co * e1) / sn
            gin[q, 2] = -(d2 - co * e2) / sn
        else:
            for r in range(3):
                gd[q, r] = 0.0
                gin[q, r] = 0.0
        g = math.exp(-sm[q] * ph)
        t = tau_in[q] * g
        d[q, 0] = d0
        d[q, 1] = d1
        d[q, 2] = d2
        ell[q] = L
        tau[q] = t
        gg[q] = g
        phi[q] = ph
        E[0] += t * d0
        E[1] += t * d1
        E[2] += t * d2
        E[3] += t * (oy_ * d2 - oz_ * d1)
        E[4] += t * (oz_ * d0 - ox_ * d2)
        E[5] += t * (ox_ * d1 - oy_ * d0)
        # D = d(tau d)/da = tau P + d (dtau/da),  P = (I - d d^T) / L,  dtau/da = -sm tau g_d P
        for r in range(3):
            for c in range(3):
                P[r, c] = ((1.0 if r == c else 0.0) - d[q, r] * d[q, c]) / L
        for c in range(3):
            dt = 0.0
            if sm[q] != 0.0:
                dt = -sm[q] * t * (gd[q, 0] * P[0, c] + gd[q, 1] * P[1, c] + gd[q, 2] * P[2, c])
            for r in range(3):
                D[r, c] = t * P[r, c] + d[q, r] * dt
        for r in range(3):
            for c in range(6):
                DS[r, c] = D[r, 0] * S[q, 0, c] + D[r, 1] * S[q, 1, c] + D[r, 2] * S[q, 2, c]
        for c in range(6):
            J[0, c] += DS[0, c]
            J[1, c] += DS[1, c]
            J[2, c] += DS[2, c]
            J[3, c] += oy_ * DS[2, c] - oz_ * DS[1, c]
            J[4, c] += oz_ * DS[0, c] - ox_ * DS[2, c]
            J[5, c] += ox_ * DS[1, c] - oy_ * DS[0, c]
    res = 0.0
    for a in range(3):
        res = max(res, abs(E[a]), abs(E[3 + a]) / lever)
    return E, J, res, ye, Ye, d, ell, tau, gg, S, phi, gd, gin


@njit(cache=True, error_model="numpy", nogil=True)
def sample_gaps(y_gaps, gap_len, gap_steps, kse, kbt, p_disk, R_disk, disk_t):
    """States at every RK4 step of every gap, base frame: (rows, 18) per gap stacked.

    Row block j has ``gap_steps[j] + 1`` rows starting at the upper face of disk j; n and m are
    the backbone's own (load-free segment), rotated to the base frame.
    """
    ng = gap_len.shape[0]
    rows = 0
    for j in range(ng):
        rows += gap_steps[j] + 1
    out = np.empty((rows, STATE_SIZE))
    zero3 = np.zeros(3)
    none = np.zeros(0)
    none0 = np.zeros((0, 0))
    span_len = np.empty(1)
    span_steps = np.empty(1, dtype=np.int64)
    span_rigid = np.zeros(1, dtype=np.bool_)
    span_nw = np.zeros(1, dtype=np.int64)
    span_row = np.zeros(1, dtype=np.int64)
    span_pf = np.zeros((1, 3))
    row = 0
    for j in range(ng):
        n = gap_steps[j]
        y0 = _gap_start(y_gaps[j])
        local = np.empty((n + 1, STATE_SIZE))
        span_len[0] = gap_len[j]
        span_steps[0] = n
        integrate_spans(y0, np.zeros((STATE_SIZE, 0)), span_len, span_steps, span_rigid, span_nw,
                        span_row, span_pf, kse, kbt, zero3, zero3, np.zeros((0, 3)), none, none0,
                        local, none, none0)
        P = p_disk[j]
        R = R_disk[j]
        for s in range(n + 1):
            for r in range(3):
                acc = P[r]
                for c in range(3):
                    acc += R[r, c] * local[s, c]
                out[row + s, r] = acc
                for c in range(3):
                    acc2 = 0.0
                    for b in range(3):
                        acc2 += R[r, b] * local[s, 3 + 3 * b + c]
                    out[row + s, 3 + 3 * r + c] = acc2
                fn = 0.0
                fm = 0.0
                for c in range(3):
                    fn += R[r, c] * local[s, 12 + c]
                    fm += R[r, c] * local[s, 15 + c]
                out[row + s, 12 + r] = fn
                out[row + s, 15 + r] = fm
        row += n + 1
    return out
