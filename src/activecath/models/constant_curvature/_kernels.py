"""Numba kernels of the constant-curvature model: arcs, the wire LCP, chords, the checks.

Pure functions on float64 arrays (``@njit(cache=True)``), one row of a batch at a time, and
the row driver in :mod:`._rows` runs the rows of a batch. The model (``_model.py``) owns the tables they read
(``_layout.py``) and turns their output into :class:`~activecath.models.base.Shape` or
:class:`~activecath.models.base.BatchResult`.

Symbols
-------
======  ================================================  ==========================
code    meaning                                           paper / source
======  ================================================  ==========================
b       bend vectors, ``b[2k:2k+2] = theta_k (cos beta_k,  configuration space
        sin beta_k)``
w       wire tensions (tension-controlled ones given,      -
        held ones the multipliers lambda)
Delta   wire shortening ``l - l_i`` (arc: ``A b``)         eqs. (5)-(7)
K       ``EI / L_flex`` per section (``kinv`` = 1 / K)     linear beam law
G0      ``A K^-1 A^T``: shortening per newton              -
c       wire compliance (inside + free length) / EA        -
u       curvature vector of an arc piece, ``rate * b_k``   -
a, g    ``(1 - cos phi) / phi^2``, ``sin(phi) / phi``      arc of bend angle phi
======  ================================================  ==========================

Equations
---------
An arc with bend vector ``v`` (angle ``phi = |v|``, toward ``atan2(v_y, v_x)``) over length
``x`` has the twist-free pose (the paper's (A.11), ``Rz(beta) Ry(phi) Rz(-beta)``)::

    p = x (a v_x, a v_y, g),
    R = I + g [v_x; v_y; 0] e_z^T - g e_z [v_x, v_y, 0] - a (v v^T + phi^2 e_z e_z^T)

(written without trigonometry of beta, exact as phi -> 0). Equilibrium (arc routing) is the
linear complementarity problem of the held wires::

    (G0_HH + C_H) lambda - (d_H - G0_H: w_T) >= 0,   lambda >= 0,   complementary,

then ``b = K^-1 A^T w``; solved in closed form for one or two held wires and by Murty's
least-index principal pivoting otherwise (finite for the positive definite matrix of
extensible wires). Chord routing replaces ``Delta`` by the sum of
hole-to-hole chords ``2 (1 - u.r) sin(q l / 2) / q`` (``q = |u|``) and is solved by Newton on
``K b = J(b)^T w`` with the chords' geometric stiffness ``sum w_i d2 Delta_i / db2`` in the
tangent, one LCP per iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "OK",
    "FOLDED",
    "INFEASIBLE",
    "ITERATION_LIMIT",
    "NON_FINITE",
    "chord_shortening",
    "pose_jacobian",
    "walk",
]

OK, INFEASIBLE, ITERATION_LIMIT, FOLDED, NON_FINITE = 0, 1, 2, 3, 4
# input errors found while reading a row (the model raises ModelInputError for them)
BAD_PULL, BAD_TENSION, NEGATIVE_TENSION, BOTH_CONTROLS = 5, 6, 7, 8

_RIM = 16  # rim points per disk face, as the plausibility gate samples them
_RIM_COS = np.cos(np.linspace(0.0, 2.0 * np.pi, _RIM, endpoint=False))
_RIM_SIN = np.sin(np.linspace(0.0, 2.0 * np.pi, _RIM, endpoint=False))

# Margins of the "clean" test (a row whose every check is this far inside the plausibility
# gate's thresholds needs no Shape to know the gate passes it with no warning).
_FOLD_SAFE = 1e-6       # gate: 1 + (u x r)_z <= 1e-9 folds
_TURN_PER_SAMPLE = 1.0  # rad; the gate's discrete turning is exact below pi per interval
_ANGLE_SAFE = 1e-6      # rad below pi (a section past 180 deg, self-contact possible)
_CLASH_SAFE = -1e-9 + 1e-10  # m; gate: rims overlapping by more than 1e-9 m
_LIMIT_RTOL = 1e-9


# --- scalar helpers ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _arc_ag(phi):
    """``a = (1 - cos phi) / phi^2`` and ``g = sin(phi) / phi``, exact as phi -> 0."""
    if phi < 1e-8:
        return 0.5 - phi * phi / 24.0, 1.0 - phi * phi / 6.0
    h = 0.5 * phi
    sh = math.sin(h) / h
    return 0.5 * sh * sh, math.sin(phi) / phi


@njit(cache=True, error_model="numpy")
def _f3(x):
    """``(x cos x - sin x) / x^3`` (= g'(x) / x), series below 0.5."""
    if x < 0.5:
        x2 = x * x
        return (-1.0 / 3.0 + x2 * (1.0 / 30.0 + x2 * (-1.0 / 840.0 + x2 * (1.0 / 45360.0 + x2 * (
            -1.0 / 3991680.0 + x2 * (1.0 / 518918400.0 + x2 * (-1.0 / 93405312000.0)))))))
    return (x * math.cos(x) - math.sin(x)) / (x * x * x)


@njit(cache=True, error_model="numpy")
def _f5(x):
    """``(3 sin x - 3 x cos x - x^2 sin x) / x^5`` (= f3'(x) / x), series below 0.5."""
    if x < 0.5:
        x2 = x * x
        return (1.0 / 15.0 + x2 * (-1.0 / 210.0 + x2 * (1.0 / 7560.0 + x2 * (-1.0 / 498960.0 + x2 * (
            1.0 / 51891840.0 + x2 * (-1.0 / 7783776000.0))))))
    s, c = math.sin(x), math.cos(x)
    return (3.0 * s - 3.0 * x * c - x * x * s) / x**5


@njit(cache=True, error_model="numpy")
def _a1(phi):
    """``a'(phi) / phi = (phi sin phi - 2 (1 - cos phi)) / phi^4``, series below 0.5."""
    if phi < 0.5:
        x2 = phi * phi
        return (-1.0 / 12.0 + x2 * (1.0 / 180.0 + x2 * (-1.0 / 6720.0 + x2 * (1.0 / 453600.0 + x2 * (
            -1.0 / 47900160.0 + x2 * (1.0 / 7264857600.0))))))
    return (phi * math.sin(phi) - 2.0 + 2.0 * math.cos(phi)) / phi**4


@njit(cache=True, error_model="numpy")
def _c3(phi):
    """``(phi - sin phi) / phi^3``, series below 0.5."""
    if phi < 0.5:
        x2 = phi * phi
        return (1.0 / 6.0 + x2 * (-1.0 / 120.0 + x2 * (1.0 / 5040.0 + x2 * (-1.0 / 362880.0 + x2 * (
            1.0 / 39916800.0 + x2 * (-1.0 / 6227020800.0))))))
    return (phi - math.sin(phi)) / phi**3


_IDENTITY = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@njit(cache=True, error_model="numpy")
def _arc_pose(vx, vy, x):
    """Pose ``(p, R row-major)`` of an arc of bend vector (vx, vy) over length x, a 12-tuple.

    Scalars in, a tuple out: the hot loops pass no arrays between functions (numba passes an
    array as a dozen words per call, which cost more than the arithmetic here).
    """
    return _arc_pose_phi(vx, vy, x, math.hypot(vx, vy))


@njit(cache=True, error_model="numpy")
def _arc_pose_phi(vx, vy, x, phi):
    """:func:`_arc_pose` with the bend angle ``phi = |(vx, vy)|`` already known."""
    a, g = _arc_ag(phi)
    return (x * a * vx, x * a * vy, x * g,
            1.0 - a * vx * vx, -a * vx * vy, g * vx,
            -a * vx * vy, 1.0 - a * vy * vy, g * vy,
            -g * vx, -g * vy, 1.0 - a * phi * phi)


@njit(cache=True, error_model="numpy")
def _then(T, L):
    """Pose T followed by the local pose L (both 12-tuples): ``(p_T + R_T p_L, R_T R_L)``."""
    return (T[0] + T[3] * L[0] + T[4] * L[1] + T[5] * L[2],
            T[1] + T[6] * L[0] + T[7] * L[1] + T[8] * L[2],
            T[2] + T[9] * L[0] + T[10] * L[1] + T[11] * L[2],
            T[3] * L[3] + T[4] * L[6] + T[5] * L[9],
            T[3] * L[4] + T[4] * L[7] + T[5] * L[10],
            T[3] * L[5] + T[4] * L[8] + T[5] * L[11],
            T[6] * L[3] + T[7] * L[6] + T[8] * L[9],
            T[6] * L[4] + T[7] * L[7] + T[8] * L[10],
            T[6] * L[5] + T[7] * L[8] + T[8] * L[11],
            T[9] * L[3] + T[10] * L[6] + T[11] * L[9],
            T[9] * L[4] + T[10] * L[7] + T[11] * L[10],
            T[9] * L[5] + T[10] * L[8] + T[11] * L[11])


@njit(cache=True, error_model="numpy")
def _piece(b, pieces, j, x):
    """Local pose of piece j over its first x metres."""
    k = int(pieces[j, 0])
    f = pieces[j, 2] * x
    return _arc_pose(f * b[2 * k], f * b[2 * k + 1], x)


# --- backbone poses ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def walk(b, pieces, query, P_out, R_out):
    """Backbone poses at sorted arc lengths ``query`` (n,), into P_out (n, 3), R_out (n, 3, 3).

    ``pieces`` (n_p, 4): ``[section, length, rate, start]`` in order (``_layout``).
    """
    T = _IDENTITY
    n_p = pieces.shape[0]
    j = 0
    for q in range(query.shape[0]):
        s = query[q]
        while j < n_p - 1 and s > pieces[j, 3] + pieces[j, 1] + 1e-15:
            T = _then(T, _piece(b, pieces, j, pieces[j, 1]))
            j += 1
        E = _then(T, _piece(b, pieces, j, min(max(s - pieces[j, 3], 0.0), pieces[j, 1])))
        for i in range(3):
            P_out[q, i] = E[i]
            for m in range(3):
                R_out[q, i, m] = E[3 + 3 * i + m]


@njit(cache=True, error_model="numpy")
def _pose_at(b, pieces, s):
    """Pose at arc length s (12-tuple)."""
    T = _IDENTITY
    for j in range(pieces.shape[0]):
        start, length = pieces[j, 3], pieces[j, 1]
        if s <= start and j > 0:
            break
        x = min(max(s - start, 0.0), length)
        T = _then(T, _piece(b, pieces, j, x))
        if x < length:
            break
    return T


@njit(cache=True, error_model="numpy")
def pose_jacobian(b, pieces, s, J):
    """Pose at arc length s (12-tuple) and its derivative w.r.t. the bend vectors, closed form.

    Fills J (6, n_b): rows 0-2 dp/db, rows 3-5 the base-frame rotation vector dphi/db
    (``R(b + db) = exp([dphi]x) R(b)``).

    Notes
    -----
    With the arcs ``T = T_1 ... T_m`` (the last one cut at s), a change ``dv_j`` of piece j's
    bend vector turns everything beyond it about its start: ``dphi = R_<j J_l(w_j) E dv_j``
    (``w_j = (-v_y, v_x, 0)`` its rotation vector, ``J_l = I + a [w]x + c [w]x^2`` the SO(3)
    left Jacobian) and ``dp = R_<j dp_j/dv dv_j + dphi x (p(s) - p_j,end)``, where
    ``p_j = x (a v_x, a v_y, g)``. ``dv_j / db_k = rate_j x_j`` for the pieces of section k.
    """
    E = _pose_at(b, pieces, s)
    J[:, :] = 0.0
    T = _IDENTITY
    for j in range(pieces.shape[0]):
        start, length = pieces[j, 3], pieces[j, 1]
        if s <= start and j > 0:
            break
        x = min(max(s - start, 0.0), length)
        k = int(pieces[j, 0])
        scale = pieces[j, 2] * x
        vx, vy = scale * b[2 * k], scale * b[2 * k + 1]
        phi = math.hypot(vx, vy)
        a, g = _arc_ag(phi)
        a1, g1, c = _a1(phi), _f3(phi), _c3(phi)
        # local position derivative (columns dv_x, dv_y)
        px = (x * (a + a1 * vx * vx), x * a1 * vx * vy, x * g1 * vx)
        py = (x * a1 * vx * vy, x * (a + a1 * vy * vy), x * g1 * vy)
        # local rotation derivative J_l(w) d for d = (0, 1, 0) (dv_x) and (-1, 0, 0) (dv_y)
        wx, wy = -vy, vx
        fx = (c * wx * wy, 1.0 - c * wx * wx, a * wx)
        fy = (-1.0 + c * wy * wy, -c * wx * wy, a * wy)
        L = _arc_pose(vx, vy, x)
        N = _then(T, L)
        r0, r1, r2 = E[0] - N[0], E[1] - N[1], E[2] - N[2]
        for col in range(2):
            dp = px if col == 0 else py
            df = fx if col == 0 else fy
            f0 = T[3] * df[0] + T[4] * df[1] + T[5] * df[2]
            f1 = T[6] * df[0] + T[7] * df[1] + T[8] * df[2]
            f2 = T[9] * df[0] + T[10] * df[1] + T[11] * df[2]
            q0 = T[3] * dp[0] + T[4] * dp[1] + T[5] * dp[2]
            q1 = T[6] * dp[0] + T[7] * dp[1] + T[8] * dp[2]
            q2 = T[9] * dp[0] + T[10] * dp[1] + T[11] * dp[2]
            m = 2 * k + col
            J[0, m] += scale * (q0 + f1 * r2 - f2 * r1)
            J[1, m] += scale * (q1 + f2 * r0 - f0 * r2)
            J[2, m] += scale * (q2 + f0 * r1 - f1 * r0)
            J[3, m] += scale * f0
            J[4, m] += scale * f1
            J[5, m] += scale * f2
        T = N
        if x < length:
            break
    return E


# --- chords ------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _chord_terms(ux, uy, length):
    """``S = sin(q l/2)/q``, ``T = S'(q)/q``, ``Tp = T'(q)/q`` of a span, ``q = |u|``."""
    q = math.hypot(ux, uy)
    h = 0.5 * length
    x = q * h
    S = h if x < 1e-8 else math.sin(x) / q
    return S, h**3 * _f3(x), h**5 * _f5(x)


@njit(cache=True, error_model="numpy")
def _unguided_shortening(b, i, pieces, wires, unguided, grad, J):
    """Shortening of unguided wire i (chord routing); its gradient into grad (n_b,)."""
    n_b = b.shape[0]
    ox, oy = wires[i, 3], wires[i, 4]
    total = 0.0
    for g in range(n_b):
        grad[g] = 0.0
    # straight inside the base plate and the end disk: chords of their spans
    for part in range(2):
        k = int(unguided[i, 3 + 3 * part])
        length, rate = unguided[i, 4 + 3 * part], unguided[i, 5 + 3 * part]
        if length <= 0.0:
            continue
        ux, uy = rate * b[2 * k], rate * b[2 * k + 1]
        S, Tq, _ = _chord_terms(ux, uy, length)
        m = 1.0 - (ux * ox + uy * oy)
        total += 2.0 * m * S
        grad[2 * k] += rate * 2.0 * (-ox * S + m * Tq * ux)
        grad[2 * k + 1] += rate * 2.0 * (-oy * S + m * Tq * uy)
    # one straight segment between the holes at s_a and s_b: d|h_b - h_a|; a hole moves by
    # dp + dphi x (R r)
    E = pose_jacobian(b, pieces, unguided[i, 1], J)
    ha = np.empty(3)
    dh = np.empty((3, n_b))
    for end in range(2):
        if end == 1:
            E = pose_jacobian(b, pieces, unguided[i, 2], J)
        rr0 = E[3] * ox + E[4] * oy
        rr1 = E[6] * ox + E[7] * oy
        rr2 = E[9] * ox + E[10] * oy
        sign = -1.0 if end == 0 else 1.0
        for g in range(n_b):
            d0 = J[0, g] + J[4, g] * rr2 - J[5, g] * rr1
            d1 = J[1, g] + J[5, g] * rr0 - J[3, g] * rr2
            d2 = J[2, g] + J[3, g] * rr1 - J[4, g] * rr0
            if end == 0:
                dh[0, g], dh[1, g], dh[2, g] = sign * d0, sign * d1, sign * d2
            else:
                dh[0, g] += d0
                dh[1, g] += d1
                dh[2, g] += d2
        if end == 0:
            ha[0], ha[1], ha[2] = E[0] + rr0, E[1] + rr1, E[2] + rr2
        else:
            v0, v1, v2 = E[0] + rr0 - ha[0], E[1] + rr1 - ha[1], E[2] + rr2 - ha[2]
            dist = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            total += dist
            if dist > 0.0:
                for g in range(n_b):
                    grad[g] += (v0 * dh[0, g] + v1 * dh[1, g] + v2 * dh[2, g]) / dist
    for g in range(n_b):
        grad[g] = -grad[g]
    return wires[i, 2] - total


#: the per-span-type scratch of :func:`chord_shortening`: (S, T, T') of :func:`_chord_terms`
CHORD_TERMS = 3


def chord_scratch(type_count: int) -> np.ndarray:
    """The ``terms`` scratch array of :func:`chord_shortening`, sized here (never by a caller)."""
    return np.empty((max(type_count, 1), CHORD_TERMS))


@njit(cache=True, error_model="numpy")
def chord_shortening(b, w, wires, types, pieces, unguided, delta, Jd, H, terms):
    """Chord-routed shortening ``delta`` (n_w,), its Jacobian ``Jd`` (n_w, n_b) and the
    geometric stiffness ``H = sum_i w_i d2 Delta_i / db2`` (n_b, n_b), closed form for guided
    wires (unguided: the Hessian by central differences of the exact gradient).

    ``types`` (n_t, 4): ``[section, length, rate, count]``; ``terms`` (n_t, 3) is scratch.

    Notes
    -----
    A guided wire's chord across a span of curvature vector u is ``c = 2 m S(q)``,
    ``m = 1 - u.r``, so ``dc/du = 2 (-S r + m T u)`` and
    ``d2c/du2 = 2 (-T (r u^T + u r^T) + m (T I + Tp u u^T))`` with the span terms of
    :func:`_chord_terms`; ``u = rate b_k``.
    """
    n_w = wires.shape[0]
    n_b = b.shape[0]
    n_t = types.shape[0]
    for t in range(n_t):
        k = int(types[t, 0])
        S, Tq, Tp = _chord_terms(types[t, 2] * b[2 * k], types[t, 2] * b[2 * k + 1], types[t, 1])
        terms[t, 0], terms[t, 1], terms[t, 2] = S, Tq, Tp
    Jd[:, :] = 0.0
    H[:, :] = 0.0
    for i in range(n_w):
        delta[i] = wires[i, 2]
        if unguided[i, 0] > 0.0:
            continue
        ox, oy = wires[i, 3], wires[i, 4]
        sec_i = int(wires[i, 0])
        for t in range(n_t):
            k = int(types[t, 0])
            if k > sec_i:
                continue
            rate, count = types[t, 2], types[t, 3]
            ux, uy = rate * b[2 * k], rate * b[2 * k + 1]
            S, Tq, Tp = terms[t, 0], terms[t, 1], terms[t, 2]
            m = 1.0 - (ux * ox + uy * oy)
            delta[i] -= count * 2.0 * m * S
            Jd[i, 2 * k] -= count * rate * 2.0 * (-ox * S + m * Tq * ux)
            Jd[i, 2 * k + 1] -= count * rate * 2.0 * (-oy * S + m * Tq * uy)
            if w[i] != 0.0:
                f = -w[i] * count * rate * rate * 2.0
                hxy = f * (-Tq * (ox * uy + ux * oy) + m * Tp * ux * uy)
                H[2 * k, 2 * k] += f * (-Tq * 2.0 * ox * ux + m * (Tq + Tp * ux * ux))
                H[2 * k, 2 * k + 1] += hxy
                H[2 * k + 1, 2 * k] += hxy
                H[2 * k + 1, 2 * k + 1] += f * (-Tq * 2.0 * oy * uy + m * (Tq + Tp * uy * uy))
    has_unguided = False
    for i in range(n_w):
        if unguided[i, 0] > 0.0:
            has_unguided = True
    if not has_unguided:
        return
    Jp = np.empty((6, n_b))
    gp = np.empty(n_b)
    gm = np.empty(n_b)
    bb = b.copy()
    for i in range(n_w):
        if unguided[i, 0] <= 0.0:
            continue
        delta[i] = _unguided_shortening(b, i, pieces, wires, unguided, Jd[i], Jp)
        if w[i] == 0.0:
            continue
        for h in range(n_b):
            step = 1e-6 * (1.0 + abs(b[h]))
            bb[h] = b[h] + step
            _unguided_shortening(bb, i, pieces, wires, unguided, gp, Jp)
            bb[h] = b[h] - step
            _unguided_shortening(bb, i, pieces, wires, unguided, gm, Jp)
            bb[h] = b[h]
            for g in range(n_b):
                H[g, h] += 0.5 * w[i] * (gp[g] - gm[g]) / (2.0 * step)
                H[h, g] += 0.5 * w[i] * (gp[g] - gm[g]) / (2.0 * step)


# --- small dense linear algebra ---------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _chol_solve(M, idx, m, rhs, L, x):
    """Solve ``M[idx, idx] x = rhs`` (m unknowns) by Cholesky; a pivot below 1e-10 of its
    diagonal marks a dependent unknown, set to 0 (inextensible wires that over-determine a bend)."""
    for j in range(m):
        s = M[idx[j], idx[j]]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 1e-10 * M[idx[j], idx[j]]:
            L[j, j] = 0.0
            for i in range(j + 1, m):
                L[i, j] = 0.0
            continue
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, m):
            t = M[idx[i], idx[j]]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
    for j in range(m):
        if L[j, j] == 0.0:
            x[j] = 0.0
            continue
        t = rhs[j]
        for k in range(j):
            t -= L[j, k] * x[k]
        x[j] = t / L[j, j]
    for j in range(m - 1, -1, -1):
        if L[j, j] == 0.0:
            x[j] = 0.0
            continue
        t = x[j]
        for k in range(j + 1, m):
            t -= L[k, j] * x[k]
        x[j] = t / L[j, j]


@njit(cache=True, error_model="numpy")
def _lcp(M, q, n, lam, wv, inS, idx, L, x, max_pivots):
    """``M lam - q >= 0, lam >= 0``, complementary: Murty's least-index principal pivoting.

    Starts from the wires whose pull is not met already (q > 0). Returns the pivot count, or
    -1 if ``max_pivots`` was reached.
    """
    scale = 0.0
    for a in range(n):
        scale = max(scale, abs(q[a]))
        inS[a] = q[a] > 0.0
    tol_w = 1e-13 * scale + 1e-300
    for it in range(max_pivots):
        m = np.int64(0)  # not a literal: keeps numba from compiling _chol_solve for m = 0
        for a in range(n):
            if inS[a]:
                idx[m] = a
                m += 1
        for j in range(m):
            x[j] = q[idx[j]]
        _chol_solve(M, idx, m, x, L, x)
        for a in range(n):
            lam[a] = 0.0
        big = 0.0
        for j in range(m):
            lam[idx[j]] = x[j]
            big = max(big, abs(x[j]))
        tol_l = 1e-12 * big + 1e-300
        flip = -1
        for a in range(n):
            s = -q[a]
            for c in range(n):
                s += M[a, c] * lam[c]
            wv[a] = s
            if flip < 0 and ((inS[a] and lam[a] < -tol_l) or (not inS[a] and s < -tol_w)):
                flip = a
        if flip < 0:
            for a in range(n):
                if lam[a] < 0.0:
                    lam[a] = 0.0
            return it
        inS[flip] = not inS[flip]
    return -1


@njit(cache=True, error_model="numpy")
def _lcp_scratch(n):
    """Work arrays of :func:`_lcp` for n wires: held, M, q, lam, wv, inS, idx, L, x."""
    return (np.empty(n, dtype=np.int64), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.int64), np.empty((n, n)), np.empty(n))


# --- the rows ----------------------------------------------------------------------------------
# The hot loops are written out in full: a numba call that passes arrays costs about ten
# nanoseconds per array here, more than the arithmetic of a row, so the per-row code calls
# only functions of scalars (returning tuples) and, on rare paths, the array helpers above.
