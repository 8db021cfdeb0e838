"""Numba kernels of the constant-curvature model: arcs, the wire LCP, chords, the checks.

Pure functions on float64 arrays (``@njit(cache=True)``), one row of a batch at a time, and
a driver that runs the rows in parallel. The model (``_model.py``) owns the tables they read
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

from .._linalg import solve_small as _solve_small
from .._threads import in_parallel

__all__ = [
    "OK",
    "FOLDED",
    "INFEASIBLE",
    "ITERATION_LIMIT",
    "NON_FINITE",
    "chord_shortening",
    "pose_jacobian",
    "solve_rows",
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
@njit(cache=True, nogil=True, error_model="numpy")
def _arc_rows(lo, hi, D, T, A, G0, kinv, wires, max_iter, out_b, out_t, out_delta, out_status, out_it):
    """Bend ``out_b``, tensions ``out_t`` and shortening ``out_delta`` of rows lo..hi-1, arc
    routing: closed form, the held wires' tensions from their LCP.

    Tension-controlled wires load the sections directly; the held wires' tensions solve the
    LCP of the module docstring, in closed form for one or two held wires (the unique solution
    of a positive definite 2x2 LCP is the first of the sets {0, 1}, {0}, {1}, {} whose tensions
    and slacks are non-negative), by principal pivoting otherwise.
    """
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
def _chord_newton(D, rd, wires, kinv, types, pieces, unguided, w, held, b, delta, Jd, H, Kt, X,
                  M, q, lam, wv, inS, idx, L, x, terms, tol, max_iter, max_pivots):
    """Newton for chord routing of row r from the arc solution in b, w; returns (iterations, ok)."""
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
def _chord_rows(lo, hi, D, T, A, G0, kinv, wires, types, pieces, unguided, tol, max_iter, out_b, out_t,
                out_delta, out_status, out_it):
    """As :func:`_arc_rows` for chord routing: Newton on each row from its arc solution."""
    _arc_rows(lo, hi, D, T, A, G0, kinv, wires, max_iter, out_b, out_t, out_delta, out_status, out_it)
    n_w = wires.shape[0]
    n_b = A.shape[1]
    held, M, q, lam, wv, inS, idx, L, x = _lcp_scratch(n_w)
    Jd = np.empty((n_w, n_b))
    H = np.empty((n_b, n_b))
    Kt = np.empty((n_b, n_b))
    X = np.empty((n_b, n_w + 1))
    terms = np.empty((max(types.shape[0], 1), CHORD_TERMS))
    max_pivots = max_iter * (n_w + 1)
    for r in range(lo, hi):
        if out_status[r] > NON_FINITE:
            continue
        b, w, delta = out_b[r], out_t[r], out_delta[r]
        rd = 0 if D.shape[0] == 1 else r
        iterations, converged = _chord_newton(D, rd, wires, kinv, types, pieces, unguided, w, held, b, delta,
                                              Jd, H, Kt, X, M, q, lam, wv, inS, idx, L, x, terms, tol,
                                              max_iter, max_pivots)
        chord_shortening(b, w, wires, types, pieces, unguided, delta, Jd, H, terms)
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
def _finish_rows(lo, hi, D, sec, wires, pieces, pair_pieces, pair_info, r_out, bb_limit, chord, out_b,
                 out_p, out_R, out_ang, out_dir, out_t, out_d, out_l, out_slack, out_strain, out_res,
                 out_status, out_clean, out_plausible):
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
def _arc_block(lo, hi, D, T, A, G0, kinv, sec, wires, pieces, pair_pieces, pair_info, r_out, bb_limit, max_iter,
               b, tip_p, tip_R, angles, directions, tensions, displacements, lengths, slack, strain, residual,
               iterations, status, clean, plausible):
    """Rows lo..hi-1, arc routing: both passes, a cache-sized block at a time."""
    for start in range(lo, hi, _BLOCK):
        stop = min(start + _BLOCK, hi)
        _arc_rows(start, stop, D, T, A, G0, kinv, wires, max_iter, b, tensions, lengths, status, iterations)
        _finish_rows(start, stop, D, sec, wires, pieces, pair_pieces, pair_info, r_out, bb_limit, False, b,
                     tip_p, tip_R, angles, directions, tensions, displacements, lengths, slack, strain, residual,
                     status, clean, plausible)


@njit(cache=True, nogil=True, error_model="numpy")
def _chord_block(lo, hi, D, T, A, G0, kinv, sec, wires, types, pieces, unguided, pair_pieces, pair_info, r_out,
                 bb_limit, tol, max_iter, b, tip_p, tip_R, angles, directions, tensions, displacements, lengths,
                 slack, strain, residual, iterations, status, clean, plausible):
    """Rows lo..hi-1, chord routing: both passes, a block at a time."""
    for start in range(lo, hi, _BLOCK):
        stop = min(start + _BLOCK, hi)
        _chord_rows(start, stop, D, T, A, G0, kinv, wires, types, pieces, unguided, tol, max_iter, b, tensions,
                    lengths, status, iterations)
        _finish_rows(start, stop, D, sec, wires, pieces, pair_pieces, pair_info, r_out, bb_limit, True, b,
                     tip_p, tip_R, angles, directions, tensions, displacements, lengths, slack, strain, residual,
                     status, clean, plausible)


def _solve_chunk(lo, hi, D, T, tables, chord, tol, max_iter, out):
    A, G0, kinv, sec, wires, types, pieces, unguided, pair_pieces, pair_info, r_out, bb_limit = tables
    if chord:
        _chord_block(lo, hi, D, T, A, G0, kinv, sec, wires, types, pieces, unguided, pair_pieces, pair_info,
                     r_out, bb_limit, tol, max_iter, *out)
    else:
        _arc_block(lo, hi, D, T, A, G0, kinv, sec, wires, pieces, pair_pieces, pair_info, r_out, bb_limit,
                   max_iter, *out)


_PARALLEL_FROM = 4096  # rows; below this a thread pool costs more than it saves


def solve_rows(D, T, tables, chord, tol, max_iter, out):
    """Solve every row of ``D``, ``T`` (B or 1, n_w; NaN = not controlled that way) into ``out``.

    ``tables``: the layout arrays ``(A, G0, kinv, sec, wires, types, pieces, unguided,
    pair_pieces, pair_info, r_out, bb_limit)``; ``out``: the output arrays ``(b, tip_p, tip_R,
    angles, directions, tensions, displacements, wire_lengths, slack, strain, residual,
    iterations, status, clean, plausible)``; D and T may have one row for all. Large batches run in
    chunks on a thread pool.
    """
    B = out[0].shape[0]
    if B < _PARALLEL_FROM:
        if B:
            _solve_chunk(0, B, D, T, tables, chord, tol, max_iter, out)
        return
    in_parallel(lambda lo, hi: _solve_chunk(lo, hi, D, T, tables, chord, tol, max_iter, out), B, min_chunk=1)
