"""The inner step of :mod:`activecath.kinematics.ik`: a box-constrained, least-tension linear least squares.

Each inverse-kinematics iteration linearizes the tip about the current tensions ``x`` (scaled,
dimensionless) and asks for the new tensions ``y``:

.. math::

    \\min_{0 \\le y \\le h}\\; \\lVert A (y - x) - r \\rVert^2 + \\lambda^2 \\lVert y - x \\rVert^2
    + \\mu^2 \\lVert y \\rVert^2

- ``A`` (m, n): the task Jacobian (tip position per tension, and the tip tangent's change when
  a direction is targeted), ``r`` (m): the task error, both scaled;
- ``lambda``: Levenberg-Marquardt damping (0 for a full Gauss-Newton step);
- ``mu``: a small weight on the tensions themselves. It decides only what the task leaves
  open: directions of tension space that move the tip by less than ``mu`` per unit (the
  co-contraction of opposing wires) go to the smallest Euclidean norm of the tensions, while
  every direction that moves the tip noticeably is fixed by the task. With ``mu`` far below
  the task's singular values the bias it puts on the tip is ``O(mu^2)`` (1e-12 for the 1e-6
  used), so the solution is the task's least-squares solution of least ``||tau||_2``.

The problem is strictly convex (``mu > 0``), so it has one solution, which a primal active-set
method finds exactly in finitely many steps (Lawson & Hanson, *Solving Least Squares Problems*,
1974, ch. 23, extended to upper bounds as in Stark & Parker's BVLS, Comput. Stat. 10, 1995): the
wires at a bound are held there, the free ones solve the stacked least-squares problem
``[A; lambda I; mu I] y = [A x + r; lambda x; 0]`` (SVD-based, so the conditioning is that of
the stacked matrix, not of its normal equations), and a wire is released when its multiplier
says that moving it off the bound lowers the objective. The active set of the previous
iteration is the starting guess, so that along a path most steps need one pass.

Why not ``scipy.optimize.lsq_linear(method="bvls")``: the same algorithm, but written in Python
and about 250 us per call on this machine for a 9 x 6 problem against a few microseconds here,
and it is called every iteration of a loop that must run at a kilohertz. ``scipy.optimize.nnls``
is fast but has no upper bound (the wires' maximum tensions).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["FREE", "LOWER", "UPPER", "bounded_steps", "bounded_step"]

FREE, LOWER, UPPER = 0, 1, 2


@njit(cache=True, error_model="numpy")
def bounded_step(A, r, x, hi, lam, mu, state, y):
    """One row: solve the problem of the module docstring; ``y`` (n,) gets the new tensions.

    ``state`` (n,) int8 is the active set: in, the previous one (a guess); out, the solution's
    (FREE, LOWER at 0, UPPER at ``hi``). Returns the number of active-set passes.
    """
    m, n = A.shape
    rows = m + 2 * n
    M = np.zeros((rows, n))
    c = np.zeros(rows)
    for i in range(m):
        acc = r[i]
        for j in range(n):
            M[i, j] = A[i, j]
            acc += A[i, j] * x[j]
        c[i] = acc
    for j in range(n):
        M[m + j, j] = lam
        c[m + j] = lam * x[j]
        M[m + n + j, j] = mu
    # feasible start consistent with the guessed active set
    for j in range(n):
        if state[j] == LOWER:
            y[j] = 0.0
        elif state[j] == UPPER:
            y[j] = hi[j]
        else:
            y[j] = min(max(x[j], 0.0), hi[j])
    scale = 0.0
    for i in range(rows):
        scale = max(scale, abs(c[i]))
    # below the least-tension term (mu^2 |y|, 1e-12 for mu = 1e-6), above the rounding of res
    tol = 1e-15 * (1.0 + scale)
    passes = 0
    for passes in range(1, 4 * n + 8):  # noqa: B007 (returned)
        free = np.zeros(n, dtype=np.int64)
        nf = 0
        for j in range(n):
            if state[j] == FREE:
                free[nf] = j
                nf += 1
        if nf > 0:
            Mf = np.empty((rows, nf))
            rhs = c.copy()
            for i in range(rows):
                for j in range(n):
                    if state[j] != FREE:
                        rhs[i] -= M[i, j] * y[j]
                for k in range(nf):
                    Mf[i, k] = M[i, free[k]]
            z = np.linalg.lstsq(Mf, rhs)[0]
            # move toward z as far as the bounds allow
            alpha = 1.0
            block = -1
            block_state = FREE
            for k in range(nf):
                j = free[k]
                if z[k] < 0.0:
                    a = y[j] / (y[j] - z[k]) if y[j] > z[k] else 0.0
                    if a < alpha:
                        alpha, block, block_state = a, j, LOWER
                elif z[k] > hi[j]:
                    a = (hi[j] - y[j]) / (z[k] - y[j]) if z[k] > y[j] else 0.0
                    if a < alpha:
                        alpha, block, block_state = a, j, UPPER
            for k in range(nf):
                j = free[k]
                y[j] = y[j] + alpha * (z[k] - y[j])
            if block >= 0:
                state[block] = block_state
                y[block] = 0.0 if block_state == LOWER else hi[block]
                continue
        # the free problem is solved: release the bound wire whose multiplier is most wrong
        res = c.copy()
        for i in range(rows):
            for j in range(n):
                res[i] -= M[i, j] * y[j]
        worst = -1
        worst_value = tol
        for j in range(n):
            if state[j] == FREE:
                continue
            g = 0.0  # -(1/2) d objective / d y_j
            for i in range(rows):
                g += M[i, j] * res[i]
            want = g if state[j] == LOWER else -g  # > 0: leaving the bound lowers the objective
            if want > worst_value:
                worst, worst_value = j, want
        if worst < 0:
            return passes
        state[worst] = FREE
    return passes


@njit(cache=True, error_model="numpy")
def bounded_steps(A, r, x, hi, lam, mu, state, y, rows):
    """:func:`bounded_step` for each batch row listed in ``rows`` (A (B, m, n), r (B, m),
    x (B, n), hi (n,), lam (B,), state (B, n), y (B, n) out)."""
    for k in range(rows.shape[0]):
        b = rows[k]
        bounded_step(A[b], r[b], x[b], hi, lam[b], mu, state[b], y[b])
