"""The one damped Newton method of activecath, written once as a reverse-communication kernel.

Every iterative model (``cosserat``, ``disk``, ``multibody``) solves its equilibrium as a small nonlinear
system r(x) = 0 whose residual and Jacobian come from a numba kernel of its own. The Newton
*logic* — damping, Broyden updates near the solution, when to pay for an exact Jacobian, when
to give up — is written here once, in the reverse-communication style of MINPACK/ARPACK: the
solver never calls the residual itself. It says which point to evaluate next (``xt``) and
whether it needs the Jacobian there; the caller evaluates and feeds the result back. So the
same code serves a Python driver (:func:`activecath.models._strategy.newton`) and a numba
loop over a batch (``prange``), with no function passed as an argument (numba cannot cache
functions that take functions).

Algorithm (unchanged from the ``cosserat`` model's earlier in-kernel Newton)
-----------------------------------------------------------------------------
Far from the solution every trial point is evaluated with its Jacobian. Once a step has cut
the residual 100-fold (or from the start when the caller says ``near``, e.g. a warm start with
a neighbour's Jacobian), trial points go without it and the Jacobian is carried by Broyden's
rank-one update; it is recomputed exactly when a step disappoints (residual cut less than
10-fold) or the line search fails with a stale Jacobian. The backtracking line search halves
the step until the residual max-norm decreases (12 halvings at most). Convergence: max-norm
of r <= tolerance. A non-finite residual or a singular Jacobian ends the iteration unconverged.

The workspace
-------------
``x`` (n) accepted point, ``xt`` (n) point to evaluate, ``dx`` (n) step, ``r`` (n) residual at x,
``J`` (n, n) Jacobian at x, ``fs`` (float64[FLOAT_SLOTS]) and ``ist`` (int64[INT_SLOTS]) scalars,
indexed by the ``F_*`` and ``I_*`` constants. Only :func:`new_workspace` allocates them: it is
jitted, so a numba caller takes its arrays from it too, and the slot counts live next to the
slots they count (a caller that sized ``ist`` by hand once wrote one int64 past its end; numba
does not check bounds). :func:`begin` refuses a workspace of the wrong size.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import solve_small

__all__ = [
    "CONVERGED",
    "EVALUATE",
    "FAILED",
    "I_ACCEPTED",
    "I_EVALUATIONS",
    "I_ITERATIONS",
    "I_JACOBIANS",
    "I_SENS",
    "FLOAT_SLOTS",
    "INT_SLOTS",
    "begin",
    "feed",
    "new_workspace",
]

EVALUATE, CONVERGED, FAILED = 0, 1, 2

#: the float slots of ``fs`` and their count
F_NORM, F_ALPHA, F_RATIO, F_TOL = range(4)
FLOAT_SLOTS = 4
#: the integer slots of ``ist`` and their count
(I_PHASE, I_ITERATIONS, I_MAX_IT, I_BACKTRACKS, I_EXACT, I_FAST, I_SENS, I_FAILED, I_REUSE,
 I_ACCEPTED, I_EVALUATIONS, I_JACOBIANS, I_FREE, I_COSTLY) = range(14)
INT_SLOTS = 14

_MAX_BACKTRACKS = 12


@njit(cache=True)
def new_workspace(n):
    """Arrays of a Newton solve of n unknowns: (x, xt, dx, r, J, fs, ist), sized here.

    Jitted so that numba kernels allocate through it as well as Python drivers: the one
    place that knows how many slots ``fs`` and ``ist`` have.
    """
    return (np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n)),
            np.zeros(FLOAT_SLOTS), np.zeros(INT_SLOTS, dtype=np.int64))


@njit(cache=True, error_model="numpy")
def _step_into(J, r, dx):
    """dx = -J^-1 r (:func:`._linalg.solve_small`); returns False when J is singular."""
    n = r.shape[0]
    rhs = np.empty((n, 1))
    for i in range(n):
        rhs[i, 0] = -r[i]
    sol = solve_small(J, rhs)
    for i in range(n):
        if not np.isfinite(sol[i, 0]):
            return False
        dx[i] = sol[i, 0]
    return True


@njit(cache=True, error_model="numpy")
def begin(x0, J0, near, tolerance, max_iterations, x, xt, dx, r, J, fs, ist, free=False, costly=False):
    """Start a solve at ``x0``; the caller then evaluates ``xt`` (= x0).

    ``J0`` (n, n) with ``near``: a neighbouring solve's Jacobian to start from (pass (0, 0)
    for none). ``free``: the problem's Jacobian costs (almost) nothing beyond the residual, so
    every evaluation brings it (plain Newton, no Broyden). ``costly``: the Jacobian costs many
    residuals (finite differences over many unknowns), so trial points always go without it,
    carried by Broyden's update from the start, and it is recomputed only when a step
    disappoints (the rule of the near phase below). Returns whether that first evaluation
    needs the Jacobian.
    """
    n = x0.shape[0]
    # a workspace not made by new_workspace(n) would be written out of bounds: refuse it
    # (numba checks no bounds; this costs a few comparisons per solve)
    if (fs.shape[0] != FLOAT_SLOTS or ist.shape[0] != INT_SLOTS or x.shape[0] != n or xt.shape[0] != n
            or dx.shape[0] != n or r.shape[0] != n or J.shape[0] != n or J.shape[1] != n):
        raise ValueError("_newton.begin: workspace arrays do not match new_workspace(n)")
    reuse = near and J0.shape[0] == n and J0.shape[1] == n
    for a in range(n):
        x[a] = x0[a]
        xt[a] = x0[a]
        dx[a] = 0.0
        r[a] = 0.0
        for b in range(n):
            J[a, b] = J0[a, b] if reuse else 0.0
    fs[F_NORM] = np.inf
    fs[F_ALPHA] = 1.0
    fs[F_RATIO] = 1.0
    fs[F_TOL] = tolerance
    for k in range(ist.shape[0]):
        ist[k] = 0
    ist[I_MAX_IT] = max_iterations
    ist[I_FAST] = 1 if (near or costly) else 0
    ist[I_REUSE] = 1 if reuse else 0
    ist[I_FREE] = 1 if free else 0
    ist[I_COSTLY] = 1 if costly else 0
    ist[I_SENS] = 1 if (free or (max_iterations > 0 and not reuse)) else 0
    return ist[I_SENS] == 1


@njit(cache=True, error_model="numpy")
def _request(xt, x, ist, sens):
    for a in range(x.shape[0]):
        xt[a] = x[a]
    ist[I_PHASE] = 2
    ist[I_SENS] = 1 if sens else 0


@njit(cache=True, error_model="numpy")
def feed(rt, Jt, x, xt, dx, r, J, fs, ist):
    """Take the evaluation at ``xt`` (``Jt`` is read only if it was asked for).

    Returns EVALUATE (evaluate the new ``xt``; ``ist[I_SENS]`` says whether with the Jacobian),
    CONVERGED or FAILED. ``ist[I_ACCEPTED]`` is 1 when this evaluation became the current point
    ``x`` (the caller keeps what it computed there: the backbone, the end state ...).
    """
    n = x.shape[0]
    tol = fs[F_TOL]
    sens = ist[I_SENS] == 1
    phase = ist[I_PHASE]
    ist[I_EVALUATIONS] += 1
    if sens:
        ist[I_JACOBIANS] += 1
    ist[I_ACCEPTED] = 0
    nt = 0.0
    for a in range(n):
        v = abs(rt[a])
        if not v <= nt:  # NaN-propagating max
            nt = v
    norm = fs[F_NORM]
    if phase == 1 and not (np.isfinite(nt) and (nt < norm or nt <= tol)):
        ist[I_BACKTRACKS] += 1
        if ist[I_BACKTRACKS] >= _MAX_BACKTRACKS:
            if ist[I_EXACT] == 1:
                ist[I_FAILED] = 1
                return FAILED
            _request(xt, x, ist, True)  # the stale Jacobian misled the step: get the exact one
            return EVALUATE
        fs[F_ALPHA] *= 0.5
        alpha = fs[F_ALPHA]
        for a in range(n):
            xt[a] = x[a] + alpha * dx[a]
        return EVALUATE
    if phase == 2:
        for a in range(n):
            for b in range(n):
                J[a, b] = Jt[a, b]
        ist[I_EXACT] = 1
        ist[I_ACCEPTED] = 1  # the same point as x: its evaluation may replace x's
    else:
        ratio = 1.0
        if phase == 1:
            ratio = nt / norm
            fs[F_RATIO] = ratio
            if sens:
                for a in range(n):
                    for b in range(n):
                        J[a, b] = Jt[a, b]
            else:
                # Broyden: J += ((r_new - r) - J s) s^T / (s . s), s = the step taken
                alpha = fs[F_ALPHA]
                ss = 0.0
                for a in range(n):
                    dx[a] *= alpha
                    ss += dx[a] * dx[a]
                if ss > 0.0:
                    for a in range(n):
                        q = rt[a] - r[a]
                        for b in range(n):
                            q -= J[a, b] * dx[b]
                        q /= ss
                        for b in range(n):
                            J[a, b] += q * dx[b]
            ist[I_FAST] = 1 if (ratio < 1e-2 or ist[I_COSTLY] == 1) else 0
            ist[I_EXACT] = 1 if sens else 0
        else:
            if ist[I_REUSE] == 0:
                for a in range(n):
                    for b in range(n):
                        J[a, b] = Jt[a, b]
            ist[I_EXACT] = 1 if sens else 0
        for a in range(n):
            x[a] = xt[a]
            r[a] = rt[a]
        fs[F_NORM] = nt
        norm = nt
        ist[I_ACCEPTED] = 1
        if phase == 1 and ist[I_EXACT] == 0 and nt > tol and ratio > 0.1:
            if ist[I_ITERATIONS] < ist[I_MAX_IT]:
                _request(xt, x, ist, True)
                return EVALUATE
    if norm <= tol:
        return CONVERGED
    if not np.isfinite(norm) or ist[I_ITERATIONS] >= ist[I_MAX_IT]:
        return FAILED
    if ist[I_EXACT] == 0 and phase == 0 and ist[I_REUSE] == 0:
        _request(xt, x, ist, True)
        return EVALUATE
    ist[I_ITERATIONS] += 1
    if not _step_into(J, r, dx):
        if ist[I_EXACT] == 0:
            _request(xt, x, ist, True)  # a Broyden-updated J went singular: try the exact one
            return EVALUATE
        ist[I_FAILED] = 1
        return FAILED
    fs[F_ALPHA] = 1.0
    ist[I_BACKTRACKS] = 0
    for a in range(n):
        xt[a] = x[a] + dx[a]
    ist[I_SENS] = 1 if (ist[I_FREE] == 1 or (ist[I_FAST] == 0 and norm > 1e3 * tol)) else 0
    ist[I_PHASE] = 1
    return EVALUATE
