"""Slack wires decided all at once: the complementarity of every held wire as one semismooth
system (used by :func:`._strategy.complementarity` for problems with
``slack_rule = "complementarity"``).

For each held wire, its tension ``tau >= 0``, its excess length (the problem's residual row,
in residual units) ``r >= 0`` and ``tau r = 0``; the Fischer–Burmeister function turns the
three into one equation per wire. This module imports nothing of the strategy: it takes any
object with the :class:`._strategy.Problem` methods and returns a plain :class:`Result`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Result", "fischer_burmeister", "solve"]


@dataclass(slots=True)
class Result:
    """Where the complementarity Newton ended."""

    ok: bool
    reason: str
    g: NDArray[np.float64]
    taut: NDArray[np.bool_]
    x: NDArray[np.float64]
    aux: Any
    jacobian: NDArray[np.float64] | None
    residual: float
    iterations: int
    evaluations: int
    jacobians: int


def fischer_burmeister(a: NDArray[np.float64], b: NDArray[np.float64]):
    """phi(a, b) = a + b - sqrt(a^2 + b^2) and its partial derivatives (Fischer 1992, eq. 2.1):
    phi = 0 exactly when a >= 0, b >= 0 and a b = 0 (the slack-wire complementarity)."""
    root = np.hypot(a, b) + 1e-300
    return a + b - root, 1.0 - a / root, 1.0 - b / root


def solve(problem: Any, g: NDArray[np.float64], scale: float, budget: Any) -> Result:
    """Every held wire taut or slack at once: semismooth Newton on the Fischer–Burmeister
    reformulation of the complementarity of each held wire,

    ``tau_i >= 0``, ``r_i >= 0`` (excess length, in residual units), ``tau_i r_i = 0``
    -> ``phi(tau_i, r_i) = tau_i + r_i - sqrt(tau_i^2 + r_i^2) = 0``

    (Fischer 1992, eq. 2.1; De Luca, Facchinei and Kanzow 1996), the other unknowns keeping
    the problem's own residual rows. No set of taut wires is guessed, so nothing can cycle
    between sets (antagonistic wires pulled together).

    The iteration is a projected Newton method: the step solves ``J_phi dx = -phi`` in the
    least-squares sense (where two wires pull against each other the system is near singular and
    the minimum-norm step is the useful one); the trial point ``P(x + alpha dx)`` is projected
    onto ``tau >= 0`` (a wire cannot push, and the roots are unchanged since ``phi = 0`` forces
    ``tau >= 0``), so the model never sees a negative tension; ``alpha`` halves until the Armijo
    condition ``|phi_new|^2 <= (1 - 1e-4 alpha) |phi|^2`` holds. The Jacobian is the problem's
    at every iterate not yet converged (:meth:`._strategy.Problem.jacobian_at`). At the solution
    a tension within ``tolerance`` of zero is a slack wire, exactly zero. ``budget`` (a
    :class:`._strategy.Budget` or None) is charged ``problem.cost`` per evaluation.
    """
    held = problem.held
    taut = held.copy()
    slots = problem.tension_slots(taut)
    n_eval = n_jac = 0

    def evaluate(x):
        nonlocal n_eval
        if budget is not None:
            budget.charge(problem.cost(False, len(x)))
        n_eval += 1
        r, _, aux = problem.evaluate(x, g, taut, scale, False)
        r = np.array(r, dtype=np.float64)
        phi = r.copy()
        phi[slots] = fischer_burmeister(x[slots], r[slots])[0]
        return phi, r, aux

    def jacobian(x, r, aux):
        """d phi / d x at an evaluated point: the problem's Jacobian, its tension rows mixed by
        the Fischer–Burmeister derivatives."""
        nonlocal n_jac
        if budget is not None:
            budget.charge(problem.cost(True, len(x)) - problem.cost(False, len(x)))
        n_jac += 1
        J = problem.jacobian_at(x, g, taut, scale, aux)
        if J is None:
            return None
        J = np.array(J, dtype=np.float64)
        _, da, db = fischer_burmeister(x[slots], r[slots])
        J[slots] *= db[:, None]
        J[slots, slots] += da
        return J

    x = problem.pack(g, taut)
    x[slots] = np.maximum(x[slots], 0.0)
    problem.begin(g)
    phi, r, aux = evaluate(x)
    problem.accept(aux)
    J = None
    iterations = 0
    ok = False
    why = ""
    while True:
        norm = float(np.max(np.abs(phi), initial=0.0))
        if not math.isfinite(norm):
            why = "the residual became non-finite (the iteration diverged)"
            break
        if norm <= problem.tolerance:
            ok = True
            break
        if iterations == problem.max_iterations:
            why = f"no convergence in {problem.max_iterations} Newton iterations"
            break
        J = jacobian(x, r, aux)
        if J is None or not np.all(np.isfinite(J)):
            why = "the Jacobian could not be evaluated"
            break
        iterations += 1
        step = np.linalg.lstsq(J, -phi, rcond=None)[0]
        merit = float(phi @ phi)
        alpha, accepted = 1.0, False
        while alpha > 1e-10:
            xn = x + alpha * step
            xn[slots] = np.maximum(xn[slots], 0.0)
            phin, rn, auxn = evaluate(xn)
            mn = float(phin @ phin)
            if mn <= (1.0 - 1e-4 * alpha) * merit or mn < 1e-40:  # NaN compares False: halve
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            why = "the line search failed (the pulls cannot be met)"
            break
        x, phi, r, aux = xn, phin, rn, auxn
        problem.accept(aux)
    residual = float(np.max(np.abs(phi), initial=0.0))
    if ok:
        zero = x[slots] <= problem.tolerance  # slack: a round-off tension is exactly 0
        if np.any(zero & (x[slots] != 0.0)):
            x = x.copy()
            x[slots] = np.where(zero, 0.0, x[slots])
            _, _, aux = evaluate(x)
    g_out = problem.unpack(x, taut, g, aux) if aux is not None else g
    out_taut = held & (problem.tensions(g_out, taut, scale) > 0.0)
    return Result(ok, "converged" if ok else why, g_out, out_taut, x, aux, J, residual, iterations, n_eval, n_jac)
