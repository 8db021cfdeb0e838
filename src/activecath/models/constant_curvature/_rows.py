"""The constant-curvature batch driver: every row of a batch solved (arc closed form or chord
Newton, :mod:`._kernels`) and finished (pose, strain, the plausibility checks), a cache-sized block
at a time, large batches on a thread pool.

The kernels take two layout structs (named tuples, which numba passes as one argument):
:class:`Tables`, the design's tables (``_layout.py``), and :class:`RowsOut`, the output arrays.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .._linalg import solve_small as _solve_small
from .._threads import in_parallel
from ._kernels import (
    _ANGLE_SAFE,
    _CLASH_SAFE,
    _FOLD_SAFE,
    _IDENTITY,
    _LIMIT_RTOL,
    _RIM,
    _RIM_COS,
    _RIM_SIN,
    _TURN_PER_SAMPLE,
    BAD_PULL,
    BAD_TENSION,
    BOTH_CONTROLS,
    CHORD_TERMS,
    FOLDED,
    INFEASIBLE,
    ITERATION_LIMIT,
    NEGATIVE_TENSION,
    NON_FINITE,
    OK,
    _arc_pose,
    _arc_pose_phi,
    _lcp,
    _lcp_scratch,
    _then,
    chord_shortening,
)

__all__ = ["ChordScratch", "RowsOut", "Tables", "solve_rows"]

#: The design's tables as the kernels read them (built once per model, ``_model.py``):
#: ``A`` (n_w, 2 n_sec) shortening per bend, ``G0`` = A K^-1 A^T, ``kinv`` 1 / K per bend
#: component, ``sec`` (n_sec, 4) [kinv, geometric rate, sample step, 1 / flexible length],
#: ``wires`` (n_w, 8) [section, compliance, inside length, offset x, offset y, max tension, EA,
#: strain limit], ``types``/``pieces``/``unguided`` the chord and arc pieces, ``pair_pieces``/
#: ``pair_info`` the disk pairs the rim check visits, ``r_out`` the backbone's outer radius,
#: ``bb_limit`` its strain limit.
Tables = namedtuple("Tables", "A G0 kinv sec wires types pieces unguided pair_pieces pair_info r_out bb_limit")

#: The output arrays of a batch of B rows (``_model._Rows`` allocates them).
RowsOut = namedtuple("RowsOut", "b tip_p tip_R angles directions tensions displacements lengths slack strain "
                                "residual iterations status clean plausible")

#: Scratch of the chord Newton: wire Jacobian, its geometric stiffness, the tangent, the
#: right-hand sides, the chord terms per piece type.
ChordScratch = namedtuple("ChordScratch", "Jd H Kt X terms")


@njit(cache=True, nogil=True, error_model="numpy")
def _arc_rows(lo, hi, D, T, tab, max_iter, out_b, out_t, out_delta, out_status, out_it):
    """Bend ``out_b``, tensions ``out_t`` and shortening ``out_delta`` of rows lo..hi-1, arc
    routing: closed form, the held wires' tensions from their LCP.

    Tension-controlled wires load the sections directly; the held wires' tensions solve the
    LCP of the module docstring, in closed form for one or two held wires (the unique solution
    of a positive definite 2x2 LCP is the first of the sets {0, 1}, {0}, {1}, {} whose tensions
    and slacks are non-negative), by principal pivoting otherwise.
    """
    A, G0, kinv, wires = tab.A, tab.G0, tab.kinv, tab.wires
    n_w = wires.shape[0]
    n_b = A.shape[1]
    held, M, q, lam, wv, inS, idx, L, x = _lcp_scratch(n_w)
    max_pivots = max_iter * (n_w + 1)
    one_d, one_t = D.shape[0] == 1, T.shape[0] == 1
    for r in range(lo, hi):
        rd = 0 if one_d else r
        rt = 0 if one_t else r
        n_h = np.int64(0)  # not a literal (see _lcp)
        status = OK
        for i in range(n_w):
            d, t = D[rd, i], T[rt, i]
            out_t[r, i] = 0.0
            if d == d:
                held[n_h] = i
                n_h += 1
                if not abs(d) < math.inf:
                    status = BAD_PULL
                if t == t:
                    status = BOTH_CONTROLS
            elif t == t:
                out_t[r, i] = t
                if not t < math.inf:
                    status = BAD_TENSION
                elif t < 0.0:
                    status = NEGATIVE_TENSION
        pivots = 0
        if status != OK:
            n_h = 0
            for i in range(n_w):
                out_t[r, i] = 0.0
        if n_h > 0:
            for a in range(n_h):
                i = held[a]
                s = D[rd, i]
                for j in range(n_w):
                    s -= G0[i, j] * out_t[r, j]
                q[a] = s
                for c in range(n_h):
                    M[a, c] = G0[i, held[c]]
                M[a, a] += wires[i, 1]
            done = False
            if n_h == 1:
                out_t[r, held[0]] = q[0] / M[0, 0] if q[0] > 0.0 else 0.0
                done = True
            elif n_h == 2:
                m00, m01, m11, q0, q1 = M[0, 0], M[0, 1], M[1, 1], q[0], q[1]
                det = m00 * m11 - m01 * m01
                if det > 1e-10 * m00 * m11:
                    tol = 1e-13 * max(abs(q0), abs(q1))
                    l0, l1 = (m11 * q0 - m01 * q1) / det, (m00 * q1 - m01 * q0) / det
                    if not (l0 >= -tol / m00 and l1 >= -tol / m11):
                        l0, l1 = max(q0, 0.0) / m00, 0.0
                        if m01 * l0 - q1 < -tol:
                            l0, l1 = 0.0, max(q1, 0.0) / m11
                            if m01 * l1 - q0 < -tol:
                                l0, l1 = 0.0, 0.0
                    out_t[r, held[0]] = max(l0, 0.0)
                    out_t[r, held[1]] = max(l1, 0.0)
                    done = True
            if not done:
                pivots = _lcp(M, q, n_h, lam, wv, inS, idx, L, x, max_pivots)
                for a in range(n_h):
                    out_t[r, held[a]] = lam[a]
                if pivots < 0:
                    status = ITERATION_LIMIT
                    pivots = max_pivots
        # b = K^-1 A^T w, Delta = A b
        for g in range(n_b):
            s = 0.0
            for i in range(n_w):
                s += A[i, g] * out_t[r, i]
            out_b[r, g] = kinv[g] * s
        for i in range(n_w):
            s = 0.0
            for g in range(n_b):
                s += A[i, g] * out_b[r, g]
            out_delta[r, i] = s
        out_status[r] = status
        out_it[r] = pivots


@njit(cache=True, error_model="numpy")
def _chord_newton(D, rd, tab, w, b, delta, lcp, chord, tol, max_iter, max_pivots):
    """Newton for chord routing of row r from the arc solution in b, w; returns (iterations, ok)."""
    wires, kinv, types, pieces, unguided = tab.wires, tab.kinv, tab.types, tab.pieces, tab.unguided
    held, M, q, lam, wv, inS, idx, L, x = lcp
    Jd, H, Kt, X, terms = chord.Jd, chord.H, chord.Kt, chord.X, chord.terms
    n_w = wires.shape[0]
    n_b = b.shape[0]
    n_h = np.int64(0)  # not a literal (see _lcp)
    for i in range(n_w):
        if D[rd, i] == D[rd, i]:
            held[n_h] = i
            n_h += 1
    taut_before = np.empty(n_w, dtype=np.bool_)
    for a in range(n_h):
        taut_before[a] = w[held[a]] > 0.0
    for it in range(1, max_iter + 1):
        chord_shortening(b, w, wires, types, pieces, unguided, delta, Jd, H, terms)
        for g in range(n_b):
            for h in range(n_b):
                Kt[g, h] = -H[g, h]
            Kt[g, g] += 1.0 / kinv[g]
        # right-hand sides: tension-controlled load (less the tangent's b part) and held wires
        for g in range(n_b):
            s = 0.0
            for i in range(n_w):
                if D[rd, i] != D[rd, i]:
                    s += Jd[i, g] * w[i]
            for h in range(n_b):
                s -= H[g, h] * b[h]
            X[g, 0] = s
            for a in range(n_h):
                X[g, 1 + a] = Jd[held[a], g]
        Y = _solve_small(Kt, X[:, : 1 + n_h])  # the shared small Gaussian elimination (models/_linalg.py)
        for g in range(n_b):
            for c in range(1 + n_h):
                if not abs(Y[g, c]) < math.inf:
                    return it, False  # a singular tangent: no Newton step
                X[g, c] = Y[g, c]
        for a in range(n_h):
            i = held[a]
            s = D[rd, i] - delta[i]
            for g in range(n_b):
                s -= Jd[i, g] * (X[g, 0] - b[g])
            q[a] = s
            for c in range(n_h):
                t = 0.0
                for g in range(n_b):
                    t += Jd[i, g] * X[g, 1 + c]
                M[a, c] = t
            M[a, a] += wires[i, 1]
        if n_h > 0 and _lcp(M, q, n_h, lam, wv, inS, idx, L, x, max_pivots) < 0:
            return it, False
        step = 0.0
        for g in range(n_b):
            s = X[g, 0]
            for a in range(n_h):
                s += X[g, 1 + a] * lam[a]
            step = max(step, abs(s - b[g]))
            b[g] = s
        changed = False
        for a in range(n_h):
            w[held[a]] = lam[a]
            taut = lam[a] > 0.0
            if taut != taut_before[a]:
                changed = True
            taut_before[a] = taut
        if step <= tol and not changed:
            return it, True
        if not step < math.inf:
            return it, False
    return max_iter, False


@njit(cache=True, nogil=True, error_model="numpy")
def _chord_rows(lo, hi, D, T, tab, tol, max_iter, out_b, out_t, out_delta, out_status, out_it):
    """As :func:`_arc_rows` for chord routing: Newton on each row from its arc solution."""
    _arc_rows(lo, hi, D, T, tab, max_iter, out_b, out_t, out_delta, out_status, out_it)
    wires, types, pieces, unguided = tab.wires, tab.types, tab.pieces, tab.unguided
    n_w = wires.shape[0]
    n_b = tab.A.shape[1]
    lcp = _lcp_scratch(n_w)
    chord = ChordScratch(np.empty((n_w, n_b)), np.empty((n_b, n_b)), np.empty((n_b, n_b)), np.empty((n_b, n_w + 1)),
                         np.empty((max(types.shape[0], 1), CHORD_TERMS)))
    max_pivots = max_iter * (n_w + 1)
    for r in range(lo, hi):
        if out_status[r] > NON_FINITE:
            continue
        b, w, delta = out_b[r], out_t[r], out_delta[r]
        rd = 0 if D.shape[0] == 1 else r
        iterations, converged = _chord_newton(D, rd, tab, w, b, delta, lcp, chord, tol, max_iter, max_pivots)
        chord_shortening(b, w, wires, types, pieces, unguided, delta, chord.Jd, chord.H, chord.terms)
        if out_status[r] == OK and not converged:
            out_status[r] = ITERATION_LIMIT
        out_it[r] = iterations


@njit(cache=True, error_model="numpy")
def _rim_height(b, pair):
    """Pose of the upper disk's centre in the lower one's frame (12-tuple) and the lowest
    rim term ``min_m (R e_m)_z`` over the 16 rim directions.

    ``pair`` (3, 3) sub-arcs ``[section, length, rate]`` between the centres (``_layout``).
    """
    E = _IDENTITY
    for j in range(3):
        length = pair[j, 1]
        if length > 0.0:
            k = int(pair[j, 0])
            f = pair[j, 2] * length
            E = _then(E, _arc_pose(f * b[2 * k], f * b[2 * k + 1], length))
    lowest = math.inf
    for m in range(_RIM):
        lowest = min(lowest, E[9] * _RIM_COS[m] + E[10] * _RIM_SIN[m])
    return E, lowest


@njit(cache=True, nogil=True, error_model="numpy")
def _finish_rows(lo, hi, D, tab, chord, out):
    """Everything else of rows lo..hi-1 from their bend, tensions and shortening (in out_l on
    entry, the wire lengths on exit), and the checks.

    ``clean`` says that every check of the plausibility gate (:mod:`.._gate`) passes with a
    margin and none of its warnings can apply: finite, no fold (``1 - rate_k r_i.b_k`` above
    1e-6, which also keeps every arc wire length positive and no shorter than its chord), less
    than 1 rad of turn between samples (the gate's discrete turning is then exact), less than
    180 deg in all, strains and tensions below the design's limits, disk rims apart. A row that
    is not clean is re-checked on its full Shape by the gate itself (the model does that).

    ``plausible`` is the part of ``clean`` that decides the gate's verdict (the checks, not the
    warnings): a row past 180 deg in all or with disk rims close is plausible when the rest
    holds; only its warnings need the Shape (the model spells them out when they are read).
    """
    sec, wires, pieces, r_out = tab.sec, tab.wires, tab.pieces, tab.r_out
    pair_pieces, pair_info = tab.pair_pieces, tab.pair_info
    out_b, out_p, out_R, out_ang, out_dir = out.b, out.tip_p, out.tip_R, out.angles, out.directions
    out_t, out_d, out_l = out.tensions, out.displacements, out.lengths
    out_slack, out_strain, out_res, out_status = out.slack, out.strain, out.residual, out.status
    out_clean, out_plausible = out.clean, out.plausible
    n_w = wires.shape[0]
    n_sec = out_b.shape[1] // 2
    one_d = D.shape[0] == 1
    th = np.empty(n_sec)
    for r in range(lo, hi):
        status = out_status[r]
        if status > NON_FINITE:
            out_clean[r] = False
            out_plausible[r] = False
            continue
        rd = 0 if one_d else r
        # wires: pulls, slack, KKT residual, lengths
        dmax = 0.0
        residual = 0.0
        finite = True
        for i in range(n_w):
            d = D[rd, i]
            wi = out_t[r, i]
            delta = out_l[r, i]
            if d == d:
                out_d[r, i] = d
                out_slack[r, i] = wi <= 0.0
                dmax = max(dmax, abs(d), abs(delta), wires[i, 1] * wi)
                gap = delta + wires[i, 1] * wi - d
                residual = max(residual, abs(gap) if wi > 0.0 else max(-gap, 0.0))
            else:
                out_d[r, i] = delta + wires[i, 1] * wi
                out_slack[r, i] = False
            out_l[r, i] = wires[i, 2] - delta
            if not (abs(wi) < math.inf and abs(delta) < math.inf):
                finite = False
        if status == OK and not residual <= 1e-9 + 1e-9 * dmax:
            status = INFEASIBLE
        out_res[r] = residual
        # sections: angle between end tangents (the turn itself below pi), strain
        total = 0.0
        strain = 0.0
        wrap = 0.0
        for k in range(n_sec):
            bx, by = out_b[r, 2 * k], out_b[r, 2 * k + 1]
            theta = math.hypot(bx, by)
            th[k] = theta
            total += theta
            strain = max(strain, theta * sec[k, 3])
            wrap = max(wrap, theta * sec[k, 1] * sec[k, 2])
            if theta <= math.pi:
                out_ang[r, k] = theta
                out_dir[r, k] = math.atan2(by, bx) if theta > 1e-15 else 0.0
            elif theta < math.inf:
                st = math.sin(theta) / theta
                tx, ty = st * bx, st * by
                lateral = math.hypot(tx, ty)
                out_ang[r, k] = math.atan2(lateral, math.cos(theta))
                out_dir[r, k] = math.atan2(ty, tx) if lateral > 1e-15 else 0.0
            else:
                out_ang[r, k] = theta
                out_dir[r, k] = 0.0
                finite = False
        out_strain[r] = strain * r_out
        # tip pose: every piece in full
        k = int(pieces[0, 0])
        f = pieces[0, 2] * pieces[0, 1]
        E = _arc_pose_phi(f * out_b[r, 2 * k], f * out_b[r, 2 * k + 1], pieces[0, 1], f * th[k])
        for j in range(1, pieces.shape[0]):
            k = int(pieces[j, 0])
            f = pieces[j, 2] * pieces[j, 1]
            E = _then(E, _arc_pose_phi(f * out_b[r, 2 * k], f * out_b[r, 2 * k + 1], pieces[j, 1], f * th[k]))
        for i in range(3):
            out_p[r, i] = E[i]
            for m in range(3):
                out_R[r, i, m] = E[3 + 3 * i + m]
        if not (abs(E[0]) < math.inf and abs(E[1]) < math.inf and abs(E[2]) < math.inf):
            finite = False
        # the fold test: 1 - rate_k (r_i . b_k) over the sections each wire passes
        fold = math.inf
        for i in range(n_w):
            for k in range(int(wires[i, 0]) + 1):
                fold = min(fold, 1.0 - sec[k, 1] * (wires[i, 3] * out_b[r, 2 * k] + wires[i, 4] * out_b[r, 2 * k + 1]))
        if not finite:
            status = NON_FINITE
        elif chord and fold <= 1e-9:
            status = FOLDED  # the chord formula itself fails there: say why, not how Newton ended
        out_status[r] = status
        # strain limits are not a reason to re-solve: the batch writes those warnings itself
        # (activecath.models._gate.strain_warnings), the same words the gate would
        plausible = status == OK and fold > _FOLD_SAFE and wrap < _TURN_PER_SAMPLE
        if plausible:
            for i in range(n_w):
                if out_t[r, i] > wires[i, 5] * (1.0 - _LIMIT_RTOL):
                    plausible = False
        out_plausible[r] = plausible
        # past 180 deg in all: a section may read past 180 deg, the backbone may touch itself
        clean = plausible and total < math.pi - _ANGLE_SAFE
        if clean:
            for t in range(pair_pieces.shape[0]):
                turn = 0.0
                for j in range(3):
                    turn += pair_pieces[t, j, 2] * pair_pieces[t, j, 1] * th[int(pair_pieces[t, j, 0])]
                if turn >= pair_info[t, 3]:
                    E, lowest = _rim_height(out_b[r], pair_pieces[t])
                    if E[2] - pair_info[t, 0] - pair_info[t, 1] * E[11] + pair_info[t, 2] * lowest < _CLASH_SAFE:
                        clean = False
                        break
        out_clean[r] = clean


_BLOCK = 256  # rows per solve-then-finish step: the first pass's output is still in cache


@njit(cache=True, nogil=True, error_model="numpy")
def _arc_block(lo, hi, D, T, tab, max_iter, out):
    """Rows lo..hi-1, arc routing: both passes, a cache-sized block at a time."""
    for start in range(lo, hi, _BLOCK):
        stop = min(start + _BLOCK, hi)
        _arc_rows(start, stop, D, T, tab, max_iter, out.b, out.tensions, out.lengths, out.status, out.iterations)
        _finish_rows(start, stop, D, tab, False, out)


@njit(cache=True, nogil=True, error_model="numpy")
def _chord_block(lo, hi, D, T, tab, tol, max_iter, out):
    """Rows lo..hi-1, chord routing: both passes, a block at a time."""
    for start in range(lo, hi, _BLOCK):
        stop = min(start + _BLOCK, hi)
        _chord_rows(start, stop, D, T, tab, tol, max_iter, out.b, out.tensions, out.lengths, out.status,
                    out.iterations)
        _finish_rows(start, stop, D, tab, True, out)


def _solve_chunk(lo, hi, D, T, tables, chord, tol, max_iter, out):
    if chord:
        _chord_block(lo, hi, D, T, tables, tol, max_iter, out)
    else:
        _arc_block(lo, hi, D, T, tables, max_iter, out)


_PARALLEL_FROM = 4096  # rows; below this a thread pool costs more than it saves


def solve_rows(D, T, tables, chord, tol, max_iter, out):
    """Solve every row of ``D``, ``T`` (B or 1, n_w; NaN = not controlled that way) into ``out``.

    ``tables``: the layout's :class:`Tables`; ``out``: the output arrays, a :class:`RowsOut`;
    D and T may have one row for all. Large batches run in
    chunks on a thread pool.
    """
    B = out.b.shape[0]
    if B < _PARALLEL_FROM:
        if B:
            _solve_chunk(0, B, D, T, tables, chord, tol, max_iter, out)
        return
    in_parallel(lambda lo, hi: _solve_chunk(lo, hi, D, T, tables, chord, tol, max_iter, out), B, min_chunk=1)
