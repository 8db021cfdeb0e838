"""Numba kernels for one Cosserat rod segment, with or without straight-routed tendons.

One implementation of the rod segment, shared by the ``cosserat`` model (tendons routed along
the backbone, Rucker & Webster 2011) and the ``disk`` model (load-free rod between disks: pass
no tendons). Pure functions on float64 arrays, ``@njit(cache=True, error_model="numpy")``; the signatures below are
a stable API.

State layout (``STATE_SIZE = 18``, one float64 vector ``y``)
-------------------------------------------------------------
=========  =======  ===========================================================================
slice      symbol   meaning
=========  =======  ===========================================================================
y[0:3]     p        backbone point in the base frame, m
y[3:12]    R        backbone frame, **row-major**: ``R[i, j] = y[3 + 3 i + j]``; columns of R
                    are the local x, y and tangent axes in the base frame
y[12:15]   n        internal force in the base frame, N: the force the distal part (s+) exerts
                    on the proximal part (s-). With tendons: the *total* cross-section force,
                    backbone plus the tendons cut at s (see below); without tendons, the
                    backbone's.
y[15:18]   m        internal moment about p, base frame, N·m (total with tendons, likewise)
=========  =======  ===========================================================================

Sensitivities are a matrix ``Y`` of shape (18, k): column j is dy/dx_j for any k parameters
x (e.g. the shooting unknowns n(0), m(0): ``Y0 = [0; 0; I6]``, k = 6). Tendon tensions may
depend on the parameters through ``dtensions`` (n_tendons, k).

Equations (Antman's Cosserat rod; Rucker & Webster 2011, Sec. II-III)
--------------------------------------------------------------------
::

    p' = R v,   R' = R [u]x,   n' = -f,   m' = -p' x n - l

with the linear constitutive law of a straight, unstressed rod (v* = e3, u* = 0)::

    Kse (v - e3) = R^T n_b,   Kbt u = R^T m_b,   Kse = diag(GA, GA, EA), Kbt = diag(EI, EI, GJ)

where n_b, m_b are the backbone's internal force and moment. ``f`` and ``l`` are distributed
external force and moment per length in the base frame, constant along the segment (gravity:
``f = rho A g``). Arc length s is the reference (unstretched) length.

Tendons (straight routing at fixed offsets ``r_i`` in the cross-section frame, tension tau_i)
follow ``p_i = p + R r_i``. Rucker & Webster apply the tendon's distributed load on the
backbone, f_t = sum tau_i d/ds(p_i'/|p_i'|) (and its moment), and the termination point loads,
which needs p_i'' and so a linear solve for (u', v'). Here the same physics is written for the
**total** wrench of a cut through backbone and tendons, ``n = n_b + sum tau_i t_i`` and
``m = m_b + sum (R r_i) x tau_i t_i`` with ``t_i = p_i'/|p_i'|``: the tendon-backbone contact
forces are internal to that cut, so n and m obey the load-free equations above (with only
external f, l), and they are continuous where a tendon terminates (the termination point load
of Rucker & Webster is the jump of n_b, m_b, recovered by :func:`._rod_strains.backbone_wrench`). The
constitutive law becomes the 6x6 nonlinear system (body frame, w_i = v + u x r_i)::

    Kse (v - e3) + sum tau_i w_i/|w_i|              = R^T n
    Kbt u        + sum tau_i r_i x w_i/|w_i|         = R^T m

solved for (v, u) by Newton at each right-hand-side evaluation (warm-started from the previous
evaluation; usually 1-2 iterations). The system is the stationarity condition of a convex
energy, so its Jacobian is symmetric positive definite (Cholesky). Its Jacobian also gives the exact derivative for the
sensitivities (implicit function theorem). Each tendon's path length inside the segment is
integrated alongside: L_i' = |p_i'| = |w_i| (|R w| = |w|).

Integrator
----------
Classical RK4 with ``steps`` equal steps. The sensitivities are the RK4 scheme applied to the
variational equations with the same steps, i.e. the *exact* derivative of the discrete RK4 map
(forward mode; with tendons, exact up to the inner constitutive solve, converged to a step
below 1e-8), so a Newton method on top of it sees a consistent Jacobian.

API
---
- :func:`rod_integrate` (y0, length, steps, kse, kbt, f, l, offsets, tensions, samples,
  wire_lengths) -> y_end
- :func:`rod_integrate_sens` (y0, Y0, length, steps, kse, kbt, f, l, offsets, tensions,
  dtensions, samples, wire_lengths, dwire_lengths) -> (y_end, Y_end)
- :func:`rigid_transfer` (y0, Y0, length, f) -> (y_end, Y_end): a rigid straight piece (a disk).
- :func:`._rod_strains.backbone_wrench` (y, kse, kbt, offsets, tensions) -> (n_b, m_b, v, u);
  :func:`._rod_strains.backbone_strains` for many states. Plain numpy, not numba (reporting helpers, called
  from Python; no compile cost).
- :func:`initial_state` (p, R) -> y with zero wrench.
- :func:`integrate_spans` (y, Y, span_len, span_steps, span_rigid, span_nw, span_row,
  point_force, kse, kbt, f, l, offsets, tensions, dtensions, samples, lengths, dlengths):
  many consecutive segments (flexible or rigid) in one call, state updated in place; the two
  integrators above are one-span wrappers of it.
The ``cosserat`` model's shooting residual lives beside it (:mod:`.cosserat._kernels`); the
Newton iteration is the shared one (:mod:`._newton`).

Performance note: numba calls with many array arguments cost ~10 ns per array (reference
counting), more than this right-hand side's arithmetic, so the whole RK4 loop, the tendon
constitutive solve and the forward-mode sensitivities are written out in
:func:`integrate_spans`, with reciprocals instead of divisions. Measured (Xeon VM, one core):
~80 ns per right-hand-side evaluation for a load-free rod, ~290 ns in the two_section
benchmark case (four taut tendons), plus ~95 ns per sensitivity column.

References
----------
D. C. Rucker and R. J. Webster III, "Statics and Dynamics of Continuum Robots With General
Tendon Routing and External Loading", IEEE T-RO 27(6):1033-1044, 2011,
doi:10.1109/TRO.2011.2160469.
S. S. Antman, *Nonlinear Problems of Elasticity*, 2nd ed., Springer, 2005 (Ch. 8).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "STATE_SIZE",
    "initial_state",
    "integrate_spans",
    "rigid_transfer",
    "rod_integrate",
    "rod_integrate_sens",
]

STATE_SIZE = 18
# Every kernel uses numpy's error model: a division by zero gives inf/NaN (reported as a
# non-finite, non-converged result) instead of raising inside the hot loop.
_CONSTRAINT_TOL = 1e-8
_CONSTRAINT_MAXIT = 20


@njit(cache=True, error_model="numpy")
def initial_state(p, R):
    """State vector with position ``p`` (3,), frame ``R`` (3, 3) and zero internal wrench."""
    y = np.zeros(STATE_SIZE)
    for i in range(3):
        y[i] = p[i]
        for j in range(3):
            y[3 + 3 * i + j] = R[i, j]
    return y


@njit(cache=True, error_model="numpy", inline="always")
def _cholesky_solve(A, g):
    """``g <- (L L^T)^-1 g`` in place, ``L`` the lower triangle of ``A`` with its diagonal
    stored as reciprocals (as :func:`tendon_constitutive_newton` leaves it)."""
    for r in range(6):
        s2 = g[r]
        for j2 in range(r):
            s2 -= A[r, j2] * g[j2]
        g[r] = s2 * A[r, r]
    for r in range(5, -1, -1):
        s2 = g[r]
        for j2 in range(r + 1, 6):
            s2 -= A[j2, r] * g[j2]
        g[r] = s2 * A[r, r]


@njit(cache=True, error_model="numpy", inline="always")
def tendon_constitutive_newton(nb, mb, na, tensions, offsets, kse, kbt, vu, A, g):
    """Newton on the tendon constitutive system of the module docstring: the body-frame strains
    ``vu = (v, u)`` (6, in: the first guess, out: the solution) at which the backbone's own
    wrench plus the first ``na`` tendons' pull balances the cut's total wrench ``(nb, mb)``
    (body frame). The one implementation (the hot loop of :func:`integrate_spans`,
    :func:`._rod_strains.backbone_strains`, the cosserat strain maximum).

    ``A`` (6, 6) holds on return the Cholesky factor of the last Jacobian (lower triangle, the
    diagonal as reciprocals: the hot loop's chord predictor reuses it); ``g`` (6,) is scratch.
    Stops when a step is below ``_CONSTRAINT_TOL`` (curvature steps weighted by 1e-3 m) or
    after ``_CONSTRAINT_MAXIT`` iterations.
    """
    for _ in range(_CONSTRAINT_MAXIT):
        # residual g and the lower triangle of the SPD Jacobian A
        for a in range(6):
            for b in range(a + 1):
                A[a, b] = 0.0
        for a in range(3):
            A[a, a] = kse[a]
            A[3 + a, 3 + a] = kbt[a]
            g[a] = kse[a] * vu[a] - nb[a]
            g[3 + a] = kbt[a] * vu[3 + a] - mb[a]
        g[2] -= kse[2]
        ux = vu[3]
        uy = vu[4]
        uz = vu[5]
        for i in range(na):
            tau = tensions[i]
            if tau == 0.0:
                continue
            rx = offsets[i, 0]
            ry = offsets[i, 1]
            rz = offsets[i, 2]
            wx = vu[0] + uy * rz - uz * ry
            wy = vu[1] + uz * rx - ux * rz
            wz = vu[2] + ux * ry - uy * rx
            inv = 1.0 / np.sqrt(wx * wx + wy * wy + wz * wz)
            tx = wx * inv
            ty = wy * inv
            tz = wz * inv
            g[0] += tau * tx
            g[1] += tau * ty
            g[2] += tau * tz
            g[3] += tau * (ry * tz - rz * ty)
            g[4] += tau * (rz * tx - rx * tz)
            g[5] += tau * (rx * ty - ry * tx)
            # P = tau (I - t t^T)/|w| = d(tau t)/dv; d(tau t)/du = -P [r]x
            s_ = tau * inv
            P00 = s_ * (1.0 - tx * tx)
            P01 = -s_ * tx * ty
            P02 = -s_ * tx * tz
            P11 = s_ * (1.0 - ty * ty)
            P12 = -s_ * ty * tz
            P22 = s_ * (1.0 - tz * tz)
            # C = [r]x P (block (u-rows, v-cols)); block (u, u) = C [r]x^T
            C00 = -rz * P01 + ry * P02
            C01 = -rz * P11 + ry * P12
            C02 = -rz * P12 + ry * P22
            C10 = rz * P00 - rx * P02
            C11 = rz * P01 - rx * P12
            C12 = rz * P02 - rx * P22
            C20 = -ry * P00 + rx * P01
            C21 = -ry * P01 + rx * P11
            C22 = -ry * P02 + rx * P12
            A[0, 0] += P00
            A[1, 0] += P01
            A[1, 1] += P11
            A[2, 0] += P02
            A[2, 1] += P12
            A[2, 2] += P22
            A[3, 0] += C00
            A[3, 1] += C01
            A[3, 2] += C02
            A[4, 0] += C10
            A[4, 1] += C11
            A[4, 2] += C12
            A[5, 0] += C20
            A[5, 1] += C21
            A[5, 2] += C22
            # (C [r]x^T)[a, b] = C[a, :] . ([r]x)[b, :]... written out:
            # [r]x rows: (0, -rz, ry), (rz, 0, -rx), (-ry, rx, 0)
            A[3, 3] += -rz * C01 + ry * C02
            A[4, 3] += -rz * C11 + ry * C12
            A[4, 4] += rz * C10 - rx * C12
            A[5, 3] += -rz * C21 + ry * C22
            A[5, 4] += rz * C20 - rx * C22
            A[5, 5] += -ry * C20 + rx * C21
        # A is symmetric positive definite (the Hessian of the convex
        # strain energy plus sum tau |w_i|): Cholesky, A = L L^T in place
        for cc in range(6):
            d = A[cc, cc]
            for j2 in range(cc):
                d -= A[cc, j2] * A[cc, j2]
            d = 1.0 / np.sqrt(d)
            A[cc, cc] = d  # the diagonal holds the reciprocal of L's
            for r in range(cc + 1, 6):
                s2 = A[r, cc]
                for j2 in range(cc):
                    s2 -= A[r, j2] * A[cc, j2]
                A[r, cc] = s2 * d
        _cholesky_solve(A, g)
        step_size = 0.0
        for a in range(6):
            vu[a] -= g[a]
            sc = 1.0 if a < 3 else 1e-3
            if abs(g[a]) * sc > step_size:
                step_size = abs(g[a]) * sc
        if step_size < _CONSTRAINT_TOL:
            break


@njit(cache=True, error_model="numpy")
def integrate_spans(
    y, Y, span_len, span_steps, span_rigid, span_nw, span_row, point_force, kse, kbt, f, l,
    offsets, tensions, dtensions, samples, lengths, dlengths,
):
    """RK4 over consecutive spans in one call (the hot loop; state updated in place).

    Span j has reference length ``span_len[j]``, ``span_steps[j]`` steps, is rigid when
    ``span_rigid[j]`` (:func:`rigid_transfer`, 2 sample rows) and carries the first
    ``span_nw[j]`` tendons. ``point_force[j]`` (N, base frame) acts at the end of span j
    (n drops by it). ``samples`` rows from ``span_row[j]`` get span j's states (or (0, 18)).
    ``lengths``/``dlengths`` are accumulated. All the arithmetic is written out in this one
    function: numba calls with many array arguments cost more than the arithmetic itself.
    """
    nt = offsets.shape[0]
    k = Y.shape[1]
    ntb = max(nt, 1)
    # reciprocals once: divisions are the slowest arithmetic in this loop
    ikse = 1.0 / kse
    ikbt = 1.0 / kbt
    A = np.empty((6, 6))
    g = np.empty(6)
    tw = np.empty((ntb, 4))
    vu = np.empty(6)
    rhs = np.empty(6)
    nb = np.empty(3)
    mb = np.empty(3)
    nb_prev = np.empty(3)
    mb_prev = np.empty(3)
    y0 = np.empty(STATE_SIZE)
    Y0 = np.empty((STATE_SIZE, k))
    yt = np.empty(STATE_SIZE)
    Yt = np.empty((STATE_SIZE, k))
    kc = np.empty(STATE_SIZE)
    Kc = np.empty((STATE_SIZE, k))
    acc = np.empty(STATE_SIZE)
    Acc = np.empty((STATE_SIZE, k))
    lrate = np.empty(ntb)
    Lrate = np.empty((ntb, k))
    lacc = np.empty(ntb)
    Lacc = np.empty((ntb, k))
    record = samples.shape[0] > 0
    # rows are copied element by element below: a numba slice assignment (``a[i, :] = y``)
    # compiles a broadcasting routine with a formatted error message, ~3 s of first-call
    # compile time here; so check the width once instead
    if record and samples.shape[1] != STATE_SIZE:
        raise ValueError("integrate_spans: samples must have STATE_SIZE columns")
    stage_c = (0.0, 0.5, 0.5, 1.0)
    stage_b = (1.0, 2.0, 2.0, 1.0)
    # first guess of the strains: the constitutive law with every tendon along the tangent
    first = True
    for sp in range(span_len.shape[0]):
        h_span = span_len[sp]
        na = span_nw[sp]
        if span_rigid[sp]:
            if record:
                for a in range(STATE_SIZE):
                    samples[span_row[sp], a] = y[a]
            yr, Yr = rigid_transfer(y, Y, h_span, f)
            for a in range(STATE_SIZE):
                y[a] = yr[a]
                for j in range(k):
                    Y[a, j] = Yr[a, j]
            for i in range(na):
                lengths[i] += h_span
            if record:
                for a in range(STATE_SIZE):
                    samples[span_row[sp] + 1, a] = y[a]
            first = True
        else:
            tendons = False
            for i in range(na):
                if tensions[i] != 0.0:
                    tendons = True
                for j in range(k):
                    if dtensions[i, j] != 0.0:
                        tendons = True
            steps = span_steps[sp]
            h = h_span / steps
            have_factor = False
            if record:
                for a in range(STATE_SIZE):
                    samples[span_row[sp], a] = y[a]
            if first:
                for a in range(3):
                    sn = 0.0
                    sm = 0.0
                    for i in range(3):
                        sn += y[3 + 3 * i + a] * y[12 + i]
                        sm += y[3 + 3 * i + a] * y[15 + i]
                    vu[a] = sn
                    vu[3 + a] = sm
                for i in range(na):
                    tau = tensions[i]
                    vu[2] -= tau
                    vu[3] -= tau * offsets[i, 1]
                    vu[4] += tau * offsets[i, 0]
                for a in range(3):
                    vu[a] *= ikse[a]
                    vu[3 + a] *= ikbt[a]
                vu[2] += 1.0
                first = False
            for step in range(steps):
                for a in range(STATE_SIZE):
                    y0[a] = y[a]
                    acc[a] = 0.0
                    for j in range(k):
                        Y0[a, j] = Y[a, j]
                        Acc[a, j] = 0.0
                for i in range(na):
                    lacc[i] = 0.0
                    for j in range(k):
                        Lacc[i, j] = 0.0
                for stage in range(4):
                    c = stage_c[stage] * h
                    for a in range(STATE_SIZE):
                        yt[a] = y0[a] + c * kc[a] if stage > 0 else y0[a]
                        for j in range(k):
                            Yt[a, j] = Y0[a, j] + c * Kc[a, j] if stage > 0 else Y0[a, j]
                    # ---- right-hand side at yt -------------------------------------------
                    for a in range(3):
                        sn = 0.0
                        sm = 0.0
                        for i in range(3):
                            sn += yt[3 + 3 * i + a] * yt[12 + i]
                            sm += yt[3 + 3 * i + a] * yt[15 + i]
                        nb[a] = sn
                        mb[a] = sm
                    if tendons:
                        # Newton on the tendon constitutive system (see module docstring).
                        # Predictor: one chord step with the previous evaluation's factor,
                        # whose system was solved for (nb_prev, mb_prev); then Newton.
                        if have_factor:
                            for a in range(3):
                                g[a] = nb[a] - nb_prev[a]
                                g[3 + a] = mb[a] - mb_prev[a]
                            _cholesky_solve(A, g)
                            for a in range(6):
                                vu[a] += g[a]
                        tendon_constitutive_newton(nb, mb, na, tensions, offsets, kse, kbt, vu, A, g)
                        have_factor = True
                        for a in range(3):
                            nb_prev[a] = nb[a]
                            mb_prev[a] = mb[a]
                    else:
                        for a in range(3):
                            vu[a] = nb[a] * ikse[a]
                            vu[3 + a] = mb[a] * ikbt[a]
                        vu[2] += 1.0
                    v0 = vu[0]
                    v1 = vu[1]
                    v2 = vu[2]
                    u0 = vu[3]
                    u1 = vu[4]
                    u2 = vu[5]
                    for i in range(na):
                        rx = offsets[i, 0]
                        ry = offsets[i, 1]
                        rz = offsets[i, 2]
                        wx = v0 + u1 * rz - u2 * ry
                        wy = v1 + u2 * rx - u0 * rz
                        wz = v2 + u0 * ry - u1 * rx
                        nw = np.sqrt(wx * wx + wy * wy + wz * wz)
                        inv = 1.0 / nw
                        tw[i, 0] = wx * inv
                        tw[i, 1] = wy * inv
                        tw[i, 2] = wz * inv
                        tw[i, 3] = nw
                        lrate[i] = nw
                    for i in range(3):
                        r0 = yt[3 + 3 * i]
                        r1 = yt[4 + 3 * i]
                        r2 = yt[5 + 3 * i]
                        kc[i] = r0 * v0 + r1 * v1 + r2 * v2
                        kc[3 + 3 * i] = r1 * u2 - r2 * u1
                        kc[4 + 3 * i] = r2 * u0 - r0 * u2
                        kc[5 + 3 * i] = r0 * u1 - r1 * u0
                        kc[12 + i] = -f[i]
                    px = kc[0]
                    py = kc[1]
                    pz = kc[2]
                    nx = yt[12]
                    ny = yt[13]
                    nz = yt[14]
                    kc[15] = -(py * nz - pz * ny) - l[0]
                    kc[16] = -(pz * nx - px * nz) - l[1]
                    kc[17] = -(px * ny - py * nx) - l[2]
                    # ---- directional derivatives (forward mode) ---------------------------
                    for j in range(k):
                        for a in range(3):
                            sn = 0.0
                            sm = 0.0
                            for i in range(3):
                                sn += Yt[3 + 3 * i + a, j] * yt[12 + i] + yt[3 + 3 * i + a] * Yt[12 + i, j]
                                sm += Yt[3 + 3 * i + a, j] * yt[15 + i] + yt[3 + 3 * i + a] * Yt[15 + i, j]
                            rhs[a] = sn
                            rhs[3 + a] = sm
                        if tendons:
                            for i in range(na):
                                dt = dtensions[i, j]
                                if dt != 0.0:
                                    tx = tw[i, 0]
                                    ty = tw[i, 1]
                                    tz = tw[i, 2]
                                    rx = offsets[i, 0]
                                    ry = offsets[i, 1]
                                    rz = offsets[i, 2]
                                    rhs[0] -= dt * tx
                                    rhs[1] -= dt * ty
                                    rhs[2] -= dt * tz
                                    rhs[3] -= dt * (ry * tz - rz * ty)
                                    rhs[4] -= dt * (rz * tx - rx * tz)
                                    rhs[5] -= dt * (rx * ty - ry * tx)
                            _cholesky_solve(A, rhs)
                        else:
                            for a in range(3):
                                rhs[a] *= ikse[a]
                                rhs[3 + a] *= ikbt[a]
                        dv0 = rhs[0]
                        dv1 = rhs[1]
                        dv2 = rhs[2]
                        du0 = rhs[3]
                        du1 = rhs[4]
                        du2 = rhs[5]
                        for i in range(3):
                            r0 = yt[3 + 3 * i]
                            r1 = yt[4 + 3 * i]
                            r2 = yt[5 + 3 * i]
                            q0 = Yt[3 + 3 * i, j]
                            q1 = Yt[4 + 3 * i, j]
                            q2 = Yt[5 + 3 * i, j]
                            Kc[i, j] = q0 * v0 + q1 * v1 + q2 * v2 + r0 * dv0 + r1 * dv1 + r2 * dv2
                            Kc[3 + 3 * i, j] = q1 * u2 - q2 * u1 + r1 * du2 - r2 * du1
                            Kc[4 + 3 * i, j] = q2 * u0 - q0 * u2 + r2 * du0 - r0 * du2
                            Kc[5 + 3 * i, j] = q0 * u1 - q1 * u0 + r0 * du1 - r1 * du0
                            Kc[12 + i, j] = 0.0
                        qx = Kc[0, j]
                        qy = Kc[1, j]
                        qz = Kc[2, j]
                        mx = Yt[12, j]
                        my = Yt[13, j]
                        mz = Yt[14, j]
                        Kc[15, j] = -(qy * nz - qz * ny) - (py * mz - pz * my)
                        Kc[16, j] = -(qz * nx - qx * nz) - (pz * mx - px * mz)
                        Kc[17, j] = -(qx * ny - qy * nx) - (px * my - py * mx)
                        for i in range(na):
                            rx = offsets[i, 0]
                            ry = offsets[i, 1]
                            rz = offsets[i, 2]
                            dwx = dv0 + du1 * rz - du2 * ry
                            dwy = dv1 + du2 * rx - du0 * rz
                            dwz = dv2 + du0 * ry - du1 * rx
                            Lrate[i, j] = tw[i, 0] * dwx + tw[i, 1] * dwy + tw[i, 2] * dwz
                    # ---- accumulate the RK4 weights ---------------------------------------
                    bw = stage_b[stage]
                    for a in range(STATE_SIZE):
                        acc[a] += bw * kc[a]
                        for j in range(k):
                            Acc[a, j] += bw * Kc[a, j]
                    for i in range(na):
                        lacc[i] += bw * lrate[i]
                        for j in range(k):
                            Lacc[i, j] += bw * Lrate[i, j]
                c6 = h / 6.0
                for a in range(STATE_SIZE):
                    y[a] = y0[a] + c6 * acc[a]
                    for j in range(k):
                        Y[a, j] = Y0[a, j] + c6 * Acc[a, j]
                for i in range(na):
                    lengths[i] += c6 * lacc[i]
                    for j in range(k):
                        dlengths[i, j] += c6 * Lacc[i, j]
                if record:
                    for a in range(STATE_SIZE):
                        samples[span_row[sp] + step + 1, a] = y[a]
        for a in range(3):
            y[12 + a] -= point_force[sp, a]


@njit(cache=True, error_model="numpy")
def rod_integrate_sens(
    y0, Y0, length, steps, kse, kbt, f, l, offsets, tensions, dtensions, samples, wire_lengths,
    dwire_lengths,
):
    """RK4 over one segment with forward sensitivities.

    Parameters
    ----------
    y0 : ndarray (18,)
        State at the segment start (layout in the module docstring).
    Y0 : ndarray (18, k)
        dy0/dx for k parameters.
    length : float
        Segment reference length, m (>= 0).
    steps : int
        Number of equal RK4 steps (>= 1).
    kse, kbt : ndarray (3,)
        (GA, GA, EA) N and (EI, EI, GJ) N·m^2.
    f, l : ndarray (3,)
        Distributed external force (N/m) and moment (N) per reference length, base frame.
    offsets : ndarray (n_t, 3)
        Tendon offsets in the cross-section frame, m; ``np.zeros((0, 3))`` for none.
    tensions : ndarray (n_t,)
        N.
    dtensions : ndarray (n_t, k)
        d tension / dx.
    samples : ndarray (steps + 1, 18) or (0, 18)
        Filled with the state at every step (row 0 = y0).
    wire_lengths, dwire_lengths : ndarray (n_t,), (n_t, k)
        Accumulated in place: each tendon's path length over the segment and its derivative.

    Returns
    -------
    y_end : ndarray (18,)
    Y_end : ndarray (18, k)
    """
    y = y0.copy()
    Y = Y0.copy()
    integrate_spans(
        y, Y, np.array([length]), np.array([steps], dtype=np.int64), np.zeros(1, dtype=np.bool_),
        np.array([offsets.shape[0]], dtype=np.int64), np.zeros(1, dtype=np.int64),
        np.zeros((1, 3)), kse, kbt, f, l, offsets, tensions, dtensions, samples, wire_lengths,
        dwire_lengths,
    )
    return y, Y


@njit(cache=True, error_model="numpy")
def rod_integrate(y0, length, steps, kse, kbt, f, l, offsets, tensions, samples, wire_lengths):
    """RK4 over one segment without sensitivities; arguments as :func:`rod_integrate_sens`.

    Returns ``y_end`` (18,); ``samples`` and ``wire_lengths`` as there.
    """
    nt = offsets.shape[0]
    Y0 = np.zeros((STATE_SIZE, 0))
    y, _ = rod_integrate_sens(
        y0, Y0, length, steps, kse, kbt, f, l, offsets, tensions, np.zeros((nt, 0)), samples,
        wire_lengths, np.zeros((nt, 0)),
    )
    return y


@njit(cache=True, error_model="numpy")
def rigid_transfer(y0, Y0, length, f):
    """Carry the state over a rigid straight piece of reference length ``length`` (a disk).

    The frame is constant, p advances along the tangent, n decreases by ``f * length`` and
    m obeys m' = -p' x n exactly (n linear in s). Returns (y_end, Y_end).
    """
    y = y0.copy()
    Y = Y0.copy()
    k = Y0.shape[1]
    t0, t1, t2 = y0[5], y0[8], y0[11]  # tangent = third column of R
    h = length
    # integral of n over the piece: n0 h - f h^2 / 2
    i0 = y0[12] * h - 0.5 * f[0] * h * h
    i1 = y0[13] * h - 0.5 * f[1] * h * h
    i2 = y0[14] * h - 0.5 * f[2] * h * h
    y[0] += h * t0
    y[1] += h * t1
    y[2] += h * t2
    y[12] -= f[0] * h
    y[13] -= f[1] * h
    y[14] -= f[2] * h
    y[15] -= t1 * i2 - t2 * i1
    y[16] -= t2 * i0 - t0 * i2
    y[17] -= t0 * i1 - t1 * i0
    for j in range(k):
        d0, d1, d2 = Y0[5, j], Y0[8, j], Y0[11, j]
        e0, e1, e2 = Y0[12, j] * h, Y0[13, j] * h, Y0[14, j] * h
        Y[0, j] += h * d0
        Y[1, j] += h * d1
        Y[2, j] += h * d2
        Y[15, j] -= (d1 * i2 - d2 * i1) + (t1 * e2 - t2 * e1)
        Y[16, j] -= (d2 * i0 - d0 * i2) + (t2 * e0 - t0 * e2)
        Y[17, j] -= (d0 * i1 - d1 * i0) + (t0 * e1 - t1 * e0)
    return y, Y
