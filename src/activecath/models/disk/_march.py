"""The disk model's march: base plate to tip, every gap solved locally (Newton on the gap's
load-free rod, the disks' wire forces and the capstan law at each hole), with the tangents the
global Newton needs. The small kernels it calls are :mod:`._kernels`'.

The catheter enters as one layout struct (:class:`MarchLayout`, a named tuple numba passes as
one argument) and the tangent columns as another (:class:`TangentColumns`).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .._linalg import solve_small as _solve_small
from .._rod_kernels import STATE_SIZE, integrate_spans
from ._kernels import (
    _cross,
    _gap_residual,
    _gap_start,
    _mm,
    _mtv,
    _mv,
    _skew_mat,
    _wrap,
)

__all__ = ["MarchLayout", "TangentColumns", "march"]

#: The catheter as the march reads it (SI): gaps, disks, wires, stiffnesses, the moment lever.
MarchLayout = namedtuple("MarchLayout", "gap_len disk_t offsets end_disk guided free_len kse kbt lever")

#: Which tangent column each unknown owns (see :func:`march`).
TangentColumns = namedtuple("TangentColumns", "col_tau col_q col_f ncol")


@njit(cache=True, error_model="numpy", nogil=True)
def march(zeta, force, tau_p, q_end, gap_steps, sm, lay, cols, y_gaps, has_guess, tol, max_it):
    """March from the base plate to the tip, solving every gap locally.

    Parameters
    ----------
    zeta : (3,)
        Total moment of a cut about the base origin, N m (global unknown).
    force : (3,)
        Tip force, base frame, N (= total force of every cut).
    tau_p : (nw,)
        Tension at each puller, N.
    q_end : (nw, 3)
        Unguided wires: assumed end-hole position (lower face of the end disk), base frame.
    gap_steps : (ng,)
        RK4 steps of each gap (the resolution level's).
    sm : (nw,)
        sigma mu of each wire (sliding direction times friction coefficient).
    lay : MarchLayout
        The catheter: ``gap_len`` (ng,) reference length of each gap; ``disk_t`` (ng + 1,)
        thickness of every disk, base plate first; ``offsets`` (nw, 3); ``end_disk`` (nw,) int;
        ``guided`` (nw,) bool; ``free_len`` (nw,); ``kse``, ``kbt`` (3,); ``lever``.
    cols : TangentColumns
        ``col_tau``, ``col_q`` (nw,) int: column of each wire's puller tension / first column
        of its end hole among the ``ncol`` tangent columns (-1: none), columns 0..2 being zeta
        (``ncol = 0``: no tangents); ``col_f``: first of three columns for the tip force (-1: none).
    y_gaps : (ng, 6)
        Local unknowns: guesses in, solutions out (each gap's backbone n, m in its frame).
    has_guess : bool
        Use ``y_gaps`` as the first guesses (else the incoming chords' directions).
    tol, max_it
        Local residual: max(|E_f|, |E_m| / lever) <= tol (N), at most ``max_it`` iterations.

    Returns
    -------
    ok, local_res, local_it, p_disk (nd, 3) upper-face points, R_disk (nd, 3, 3),
    dp_tip (3, k), h_end (nw, 3), dh_end (nw, 3, k), path (nw,), dpath (nw, k), TL (nw,),
    dTL (nw, k), tau_gap (ng, nw), tau_end (nw,), dy_gaps (ng, 6, k) tangents of the local
    solutions (for predicting them at the next global iterate)
    """
    gap_len, disk_t, offsets, end_disk, guided, free_len, kse, kbt, lever = lay
    col_tau, col_q, col_f, ncol = cols
    ng = gap_len.shape[0]
    nd = ng + 1
    nw = offsets.shape[0]
    k = ncol
    # tangent columns must fit the k columns (numba does not check bounds)
    for i in range(nw):
        if k > 0 and (col_tau[i] >= k or (col_q[i] >= 0 and col_q[i] + 3 > k) or col_f + 3 > k):
            raise ValueError("march: tangent column out of range")
    p_disk = np.zeros((nd, 3))
    R_disk = np.zeros((nd, 3, 3))
    tau_gap = np.zeros((ng, nw))
    tau_end = np.zeros(nw)
    h_end = np.zeros((nw, 3))
    dh_end = np.zeros((nw, 3, k))
    path = np.zeros(nw)
    dpath = np.zeros((nw, k))
    TL = np.zeros(nw)
    dTL = np.zeros((nw, k))
    dy_gaps = np.zeros((ng, 6, k))
    # integrate_spans arguments of a load-free gap: no distributed load, no tendons, no samples
    zero3 = np.zeros(3)
    none3 = np.zeros((0, 3))
    none = np.zeros(0)
    none6 = np.zeros((0, 6))
    no_samples = np.empty((0, STATE_SIZE))
    span_len = np.empty(1)  # one flexible span, no tendons, no point force
    span_steps = np.empty(1, dtype=np.int64)
    span_rigid = np.zeros(1, dtype=np.bool_)
    span_nw = np.zeros(1, dtype=np.int64)
    span_row = np.zeros(1, dtype=np.int64)
    span_pf = np.zeros((1, 3))
    t0 = disk_t[0]
    # --- base plate (fixed): frame F_0 at its upper face -----------------------------------
    p = np.zeros(3)
    p[2] = t0
    R = np.eye(3)
    dp = np.zeros((3, k))
    dR = np.zeros((3, 3, k))
    for r in range(3):
        p_disk[0, r] = p[r]
        for c in range(3):
            R_disk[0, r, c] = R[r, c]
    # wrench of every unguided wire's chord about the base origin, and its tangents
    fu = np.zeros((nw, 3))
    Mu = np.zeros((nw, 3))
    dfu = np.zeros((nw, 3, k))
    dMu = np.zeros((nw, 3, k))
    tau_c = np.zeros(nw)
    dtau_c = np.zeros((nw, k))
    for i in range(nw):
        TL[i] = tau_p[i] * (free_len[i] + t0)
        path[i] = t0
        if k > 0 and col_tau[i] >= 0:
            dTL[i, col_tau[i]] += free_len[i] + t0
        if guided[i]:
            continue
        c = np.array([offsets[i, 0], offsets[i, 1], t0])
        a_vec = np.empty(3)
        for r in range(3):
            a_vec[r] = q_end[i, r] - c[r]
        L = math.sqrt(a_vec[0] ** 2 + a_vec[1] ** 2 + a_vec[2] ** 2)
        du = np.empty(3)
        for r in range(3):
            du[r] = a_vec[r] / L
        ez = np.array([0.0, 0.0, 1.0])
        ph, g_d, _ = _wrap(ez, du)
        g = math.exp(-sm[i] * ph)
        tc = tau_p[i] * g
        tau_c[i] = tc
        for j in range(end_disk[i]):
            tau_gap[j, i] = tc
        for r in range(3):
            fu[i, r] = tc * du[r]
        mu_c = _cross(c, fu[i])
        for r in range(3):
            Mu[i, r] = mu_c[r]
        if k > 0:
            # d du / dq = P, P = (I - du du^T) / L
            Pm = np.empty((3, 3))
            for r in range(3):
                for cc in range(3):
                    Pm[r, cc] = ((1.0 if r == cc else 0.0) - du[r] * du[cc]) / L
            dtc = np.zeros(k)
            ddu = np.zeros((3, k))
            if col_tau[i] >= 0:
                dtc[col_tau[i]] += g
            if col_q[i] >= 0:
                for cc in range(3):
                    for r in range(3):
                        ddu[r, col_q[i] + cc] = Pm[r, cc]
            for j in range(k):
                dph = g_d[0] * ddu[0, j] + g_d[1] * ddu[1, j] + g_d[2] * ddu[2, j]
                dtc[j] += -sm[i] * tc * dph
                dtau_c[i, j] = dtc[j]
            for r in range(3):
                for j in range(k):
                    dfu[i, r, j] = du[r] * dtc[j] + tc * ddu[r, j]
            dmu_c = _skew_mat(c, dfu[i])
            for r in range(3):
                for j in range(k):
                    dMu[i, r, j] = dmu_c[r, j]
    # total wrench less the unguided chords, in F_0 (moment about p)
    W = np.zeros(6)
    dW = np.zeros((6, k))
    for r in range(3):
        W[r] = force[r]
        W[3 + r] = zeta[r]
    if k > 0:
        for r in range(3):
            dW[3 + r, r] = 1.0
            if col_f >= 0:
                dW[r, col_f + r] = 1.0
    for i in range(nw):
        if not guided[i]:
            for r in range(3):
                W[r] -= fu[i, r]
                W[3 + r] -= Mu[i, r]
                for j in range(k):
                    dW[r, j] -= dfu[i, r, j]
                    dW[3 + r, j] -= dMu[i, r, j]
    pxf = _cross(p, W[:3])
    for r in range(3):
        W[3 + r] -= pxf[r]
    if k > 0:
        dpxf = _skew_mat(p, dW[:3])
        for r in range(3):
            for j in range(k):
                dW[3 + r, j] -= dpxf[r, j]
    # incoming state of guided wires
    tin = np.zeros(nw)
    dtin = np.zeros((nw, k))
    din = np.zeros((nw, 3))
    ddin = np.zeros((nw, 3, k))
    for i in range(nw):
        tin[i] = tau_p[i]
        din[i, 2] = 1.0
        if k > 0 and col_tau[i] >= 0:
            dtin[i, col_tau[i]] = 1.0
    dloc = np.zeros((nw, 3))
    for i in range(nw):
        dloc[i, 2] = 1.0
    ok = True
    worst = 0.0
    iters = 0
    for j in range(ng):
        # wires whose chord crosses gap j (guided ones; unguided are in the wrench)
        na = 0
        for i in range(nw):
            if guided[i] and end_disk[i] > j:
                na += 1
        act = np.empty(na, dtype=np.int64)
        na = 0
        for i in range(nw):
            if guided[i] and end_disk[i] > j:
                act[na] = i
                na += 1
        t_in = np.empty(na)
        d_in = np.empty((na, 3))
        smq = np.empty(na)
        for q in range(na):
            t_in[q] = tin[act[q]]
            for r in range(3):
                d_in[q, r] = din[act[q], r]
            smq[q] = sm[act[q]]
        y = y_gaps[j].copy()
        if not has_guess:
            # each chord repeats, in this disk's frame, the previous gap's chord in that gap's
            # frame (exact for a uniformly bent section; the axis for the first gap)
            for r in range(6):
                y[r] = W[r]
            for q in range(na):
                o = offsets[act[q]]
                dg = dloc[act[q]]
                ox = _cross(o, dg)
                for r in range(3):
                    y[r] -= t_in[q] * dg[r]
                    y[3 + r] -= t_in[q] * ox[r]
        # damped Newton for the gap's backbone wrench y, written around a single evaluation
        # (first evaluation, Newton steps and step halvings all pass through it)
        span_len[0] = gap_len[j]
        span_steps[0] = gap_steps[j]
        it = 0
        res = np.inf
        yt = y.copy()
        dy6 = np.zeros(6)
        rhs6 = np.empty((6, 1))
        alpha = 1.0
        halvings = 0
        first = True
        while True:
            ye = _gap_start(yt)
            Ye = np.zeros((STATE_SIZE, 6))  # d state / d y
            for a in range(6):
                Ye[12 + a, a] = 1.0
            integrate_spans(ye, Ye, span_len, span_steps, span_rigid, span_nw, span_row, span_pf,
                            kse, kbt, zero3, zero3, none3, none, none6, no_samples, none, none6)
            trial = _gap_residual(yt, ye, Ye, W, act, offsets, t_in, d_in, smq, lever)
            if first:
                first = False
                out = trial
                res = trial[2]
            elif np.isfinite(trial[2]) and (trial[2] < res or trial[2] <= tol):
                for a in range(6):
                    y[a] = yt[a]
                out = trial
                res = trial[2]
            else:
                halvings += 1
                if halvings == 20:
                    break  # no acceptable step
                alpha *= 0.5
                for a in range(6):
                    yt[a] = y[a] + alpha * dy6[a]
                continue
            if not (res > tol and it < max_it and np.isfinite(res)):
                break
            it += 1
            for a in range(6):
                rhs6[a, 0] = out[0][a]
            step = _solve_small(out[1], rhs6)
            for a in range(6):
                dy6[a] = -step[a, 0]
            alpha = 1.0
            halvings = 0
            for a in range(6):
                yt[a] = y[a] + alpha * dy6[a]
        conv = res <= tol
        iters += it
        if res > worst or not np.isfinite(res):
            worst = res if np.isfinite(res) else np.inf
        if not conv:
            ok = False
        for a in range(6):
            y_gaps[j, a] = y[a]
        E, J, _, ye, Ye, d, ell, tau, gg, S, phi, gd, gin = out
        dpl = ye[0:3].copy()
        dRl = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                dRl[r, c] = ye[3 + 3 * r + c]
        # --- tangents of the local solution --------------------------------------------
        if k > 0:
            rhs = np.empty((6, k))
            for r in range(6):
                for jj in range(k):
                    rhs[r, jj] = -dW[r, jj]
            for q in range(na):
                i = act[q]
                o = offsets[i]
                ox = _cross(o, d[q])
                for jj in range(k):
                    dd_in_dot = gin[q, 0] * ddin[i, 0, jj] + gin[q, 1] * ddin[i, 1, jj] + gin[q, 2] * ddin[i, 2, jj]
                    coef = gg[q] * dtin[i, jj] - smq[q] * tau[q] * dd_in_dot
                    for r in range(3):
                        rhs[r, jj] += coef * d[q, r]
                        rhs[3 + r, jj] += coef * ox[r]
            dy = _solve_small(J, rhs)
            for r in range(6):
                for jj in range(k):
                    dy[r, jj] = -dy[r, jj]
                    dy_gaps[j, r, jj] = dy[r, jj]
            ddp = _mm(Ye[0:3, :], dy)
            ddR = np.empty((3, 3, k))
            Yd = _mm(Ye[3:12, :], dy)
            for r in range(3):
                for c in range(3):
                    for jj in range(k):
                        ddR[r, c, jj] = Yd[3 * r + c, jj]
        # --- wire bookkeeping in the gap -------------------------------------------------
        for q in range(na):
            i = act[q]
            for r in range(3):
                dloc[i, r] = d[q, r]
            tau_gap[j, i] = tau[q]
            path[i] += ell[q]
            TL[i] += tau[q] * gap_len[j]
        new_tin = tin.copy()
        new_dtin = dtin.copy()
        dd_out = np.zeros((na, 3, k))
        if k > 0:
            for q in range(na):
                i = act[q]
                da = _mm(S[q], dy)
                for r in range(3):
                    for jj in range(k):
                        acc = 0.0
                        for c in range(3):
                            acc += (((1.0 if r == c else 0.0) - d[q, r] * d[q, c]) / ell[q]) * da[c, jj]
                        dd_out[q, r, jj] = acc
                for jj in range(k):
                    dpath[i, jj] += d[q, 0] * da[0, jj] + d[q, 1] * da[1, jj] + d[q, 2] * da[2, jj]
                    dphi = 0.0
                    for c in range(3):
                        dphi += gd[q, c] * dd_out[q, c, jj] + gin[q, c] * ddin[i, c, jj]
                    dt = gg[q] * dtin[i, jj] - smq[q] * tau[q] * dphi
                    new_dtin[i, jj] = dt
                    dTL[i, jj] += dt * gap_len[j]
        for q in range(na):
            new_tin[act[q]] = tau[q]
        # --- transport to disk j + 1 (its upper face) ---------------------------------------
        t = disk_t[j + 1]
        dph = dpl.copy()
        for r in range(3):
            dph[r] += dRl[r, 2] * t
        Wf = W[:3].copy()
        Wm = W[3:].copy()
        cx = _cross(dph, Wf)
        lev = np.empty(3)
        for r in range(3):
            lev[r] = Wm[r] - cx[r]
        W2 = np.empty(6)
        w2f = _mtv(dRl, Wf)
        w2m = _mtv(dRl, lev)
        for r in range(3):
            W2[r] = w2f[r]
            W2[3 + r] = w2m[r]
        if k > 0:
            ddph = ddp.copy()
            for r in range(3):
                for jj in range(k):
                    ddph[r, jj] += ddR[r, 2, jj] * t
            dWf = dW[:3]
            dWm = dW[3:]
            s1 = _skew_mat(dph, dWf)
            # - d(dph) x Wf = Wf x d(dph)
            s2 = _skew_mat(Wf, ddph)
            dlev = np.empty((3, k))
            for r in range(3):
                for jj in range(k):
                    dlev[r, jj] = dWm[r, jj] - s1[r, jj]
                    dlev[r, jj] += s2[r, jj]
            dW2 = np.empty((6, k))
            for jj in range(k):
                for r in range(3):
                    a1 = 0.0
                    a2 = 0.0
                    for c in range(3):
                        a1 += ddR[c, r, jj] * Wf[c] + dRl[c, r] * dWf[c, jj]
                        a2 += ddR[c, r, jj] * lev[c] + dRl[c, r] * dlev[c, jj]
                    dW2[r, jj] = a1
                    dW2[3 + r, jj] = a2
            # global pose tangents
            dR_new = np.empty((3, 3, k))
            dp_new = dp.copy()
            for jj in range(k):
                dRj = dR[:, :, jj].copy()
                ddRj = ddR[:, :, jj].copy()
                m1 = _mm(dRj, dRl)
                m2 = _mm(R, ddRj)
                v1 = _mv(dRj, dph)
                v2 = _mv(R, ddph[:, jj].copy())
                for r in range(3):
                    for c in range(3):
                        dR_new[r, c, jj] = m1[r, c] + m2[r, c]
                    dp_new[r, jj] += v1[r] + v2[r]
            dR = dR_new
            dp = dp_new
            dW = dW2
        mvp = _mv(R, dph)
        p_new = np.empty(3)
        for r in range(3):
            p_new[r] = p[r] + mvp[r]
        p = p_new
        R = _mm(R, dRl)
        W = W2
        for r in range(3):
            p_disk[j + 1, r] = p[r]
            for c in range(3):
                R_disk[j + 1, r, c] = R[r, c]
        # incoming directions in the new frame; lower-face kink into a thick disk's channel
        for q in range(na):
            i = act[q]
            dn = _mtv(dRl, d[q])
            if k > 0:
                for jj in range(k):
                    for r in range(3):
                        acc = 0.0
                        for c in range(3):
                            acc += ddR[c, r, jj] * d[q, c] + dRl[c, r] * dd_out[q, c, jj]
                        ddin[i, r, jj] = acc
            for r in range(3):
                din[i, r] = dn[r]
            if t > 0.0:
                ez = np.array([0.0, 0.0, 1.0])
                ph, _, g_in2 = _wrap(dn, ez)  # gradient w.r.t. the incoming direction dn
                g = math.exp(-sm[i] * ph)
                tch = new_tin[i] * g
                if k > 0:
                    for jj in range(k):
                        dph_ = g_in2[0] * ddin[i, 0, jj] + g_in2[1] * ddin[i, 1, jj] + g_in2[2] * ddin[i, 2, jj]
                        new_dtin[i, jj] = g * new_dtin[i, jj] - sm[i] * tch * dph_
                        ddin[i, 0, jj] = 0.0
                        ddin[i, 1, jj] = 0.0
                        ddin[i, 2, jj] = 0.0
                new_tin[i] = tch
                din[i, 0] = 0.0
                din[i, 1] = 0.0
                din[i, 2] = 1.0
                path[i] += t
                TL[i] += tch * t
                if k > 0:
                    for jj in range(k):
                        dTL[i, jj] += new_dtin[i, jj] * t
            if end_disk[i] == j + 1:
                tau_end[i] = new_tin[i]
        tin = new_tin
        dtin = new_dtin
        # unguided wires ending at disk j + 1: their hole, path, and their chord back in W
        for i in range(nw):
            if guided[i] or end_disk[i] != j + 1:
                continue
            off = offsets[i].copy()
            off[2] -= t
            mvo = _mv(R, off)
            h = np.empty(3)
            for r in range(3):
                h[r] = p[r] + mvo[r]
                h_end[i, r] = h[r]
            c = np.array([offsets[i, 0], offsets[i, 1], t0])
            a_vec = np.empty(3)
            for r in range(3):
                a_vec[r] = h[r] - c[r]
            L = math.sqrt(a_vec[0] ** 2 + a_vec[1] ** 2 + a_vec[2] ** 2)
            path[i] += L + t
            # reference length of the chord plus the end disk's channel (the channel's own
            # kink friction is left out of the stretch: it does not change the disk's load)
            chord0 = gap_len[:j + 1].sum() + disk_t[1:j + 1].sum() + t
            TL[i] += tau_c[i] * chord0
            tau_end[i] = tau_c[i]
            fl = _mtv(R, fu[i])
            cpf = _cross(p, fu[i])
            lev_u = np.empty(3)
            for r in range(3):
                lev_u[r] = Mu[i, r] - cpf[r]
            ml = _mtv(R, lev_u)
            if k > 0:
                for jj in range(k):
                    mvd = _mv(dR[:, :, jj].copy(), off)
                    dh = np.empty(3)
                    for r in range(3):
                        dh[r] = dp[r, jj] + mvd[r]
                        dh_end[i, r, jj] = dh[r]
                    dpath[i, jj] += (a_vec[0] * dh[0] + a_vec[1] * dh[1] + a_vec[2] * dh[2]) / L
                    dTL[i, jj] += dtau_c[i, jj] * chord0
                    c1 = _cross(dp[:, jj].copy(), fu[i])
                    c2 = _cross(p, dfu[i, :, jj].copy())
                    dlev_u = np.empty(3)
                    for r in range(3):
                        dlev_u[r] = dMu[i, r, jj] - c1[r] - c2[r]
                    for r in range(3):
                        a1 = 0.0
                        a2 = 0.0
                        for c2 in range(3):
                            a1 += dR[c2, r, jj] * fu[i, c2] + R[c2, r] * dfu[i, c2, jj]
                            a2 += dR[c2, r, jj] * lev_u[c2] + R[c2, r] * dlev_u[c2]
                        dW[r, jj] += a1
                        dW[3 + r, jj] += a2
            for r in range(3):
                W[r] += fl[r]
                W[3 + r] += ml[r]
    return (ok, worst, iters, p_disk, R_disk, dp, h_end, dh_end, path, dpath, TL, dTL,
            tau_gap, tau_end, dy_gaps)
