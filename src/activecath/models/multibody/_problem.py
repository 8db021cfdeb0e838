"""The multibody statics in the shared strategy's terms (:class:`.._strategy.Problem`).

Guess vector ``g``: ``[qpos (nq), tension of every wire (n_w)]``. The Newton unknowns for a set
of taut pulled wires are ``(v, tau of those wires)``: ``v`` (nv) a displacement in MuJoCo's
tangent space from the guess's coordinates, ``q = q_g (+) v`` (``mj_integratePos``: ball joints
are quaternions, so a flat vector of coordinates would leave the unit sphere). The residual is
the force balance at rest ``F`` (N·m per degree of freedom) and, per taut pulled wire, its
stroke mismatch ``G = L0 - L + c tau - pull`` (m) times ``pull_scale`` (= force tolerance over
stroke tolerance, so that one max-norm tolerance asks both of :meth:`Workspace.balance`).
The strategy's active set decides which pulled wires are taut, its load continuation ramps
the loads, its budget counts Jacobians (each one force evaluation per degree of freedom).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from .._strategy import Budget, BudgetSpent, Outcome, Problem, active_set, run
from ._statics import Workspace

__all__ = ["Evaluation", "StaticsProblem", "polish", "solve_statics"]


@dataclass(frozen=True, slots=True)
class Evaluation:
    """What one evaluation leaves: coordinates, tensions and the wires' path lengths there."""

    q: NDArray[np.float64]
    tensions: NDArray[np.float64]
    ten_length: NDArray[np.float64]


class StaticsProblem(Problem):
    """The balance at rest of one workspace (statics, or the contacts' balance of the settle
    solver's polish with ``held`` all False).

    Parameters
    ----------
    ws : Workspace
        MuJoCo data and loads of this solve (the problem evaluates through it).
    held : ndarray of bool (n_w,)
        Pulled wires whose taut/slack state the strategy decides (none for the polish).
    force_tolerance, stroke_tolerance : float
        N·m and m.
    max_iterations : int
        Newton iterations per taut set.
    """

    costly_jacobian = True

    def __init__(self, ws: Workspace, held: NDArray[np.bool_], force_tolerance: float, stroke_tolerance: float,
                 max_iterations: int) -> None:
        self.ws = ws
        self.held = np.asarray(held, dtype=bool)
        self.tolerance = float(force_tolerance)
        self.pull_scale = np.full(len(self.held), force_tolerance / stroke_tolerance)
        self.max_iterations = int(max_iterations)
        self._nq, self._nv = ws.m.nq, ws.m.nv
        self._pulls = np.where(self.held, ws.control.value, 0.0)
        self._linear: NDArray[np.float64] | None = None
        self._stiffness: NDArray[np.float64] | None = None

    # --- vectors ------------------------------------------------------------------------------
    def guess(self, q, tensions) -> NDArray[np.float64]:
        return np.concatenate([np.asarray(q, dtype=np.float64), np.asarray(tensions, dtype=np.float64)])

    def linear_guess(self) -> NDArray[np.float64]:
        """The linearized chain's tensions about the straight pose (computed once), capped at
        the force limit."""
        if self._linear is None:
            tau, self._stiffness = self.ws.linear_tensions()
            self.ws.linear_peak = float(np.max(np.where(self.held, tau, 0.0), initial=0.0))
            self._linear = np.minimum(tau, self.ws.force_limit)
        return self._linear

    def cold_guess(self, scale: float) -> NDArray[np.float64]:
        q0 = self.ws.m.qpos0
        if scale == 0.0 or not np.any(self.held):
            return self.guess(q0, self.ws.given * scale)
        return self.guess(q0, self.linear_guess() * np.where(self.held, 1.0, scale))

    def pack(self, g, taut):
        return np.concatenate([np.zeros(self._nv), g[self._nq:][taut]])

    def unpack(self, x, taut, g, aux):
        tau = self.tensions(g, taut, 1.0) if aux is None else aux.tensions.copy()
        tau[self.held & ~taut] = 0.0
        return self.guess(aux.q if aux is not None else g[:self._nq], tau)

    def set_tensions(self, g, wires, values):
        out = g.copy()
        out[self._nq:][wires] = values[wires]
        return out

    def tensions(self, g, taut, scale):
        tau = np.where(self.held, 0.0, self.ws.given * scale)
        tau[taut] = g[self._nq:][taut]
        return tau

    def retension_guess(self, miss):
        """The linearized chain's tension for the missing stroke, ``miss / (A + C)_ii``."""
        if self._stiffness is None:
            _, self._stiffness = self.ws.linear_tensions()
        return self._stiffness * np.maximum(miss, 0.0)

    # --- physics --------------------------------------------------------------------------------
    def _q(self, g, v):
        q = np.array(g[:self._nq], dtype=np.float64)
        mujoco.mj_integratePos(self.ws.m, q, v, 1.0)
        return q

    def evaluate(self, x, g, taut, scale, want_jacobian):
        ws = self.ws
        nv = self._nv
        ws.taut = taut
        ws.scale = scale
        v, tau_taut = x[:nv], x[nv:]
        q = self._q(g, v)
        F, G = ws.balance(q, tau_taut)
        ks = self.pull_scale[taut]
        r = np.concatenate([F, ks * G])
        aux = Evaluation(q, ws.tensions.copy(), ws.d.ten_length.copy())
        J = None
        if want_jacobian:
            # forward differences in v (one force evaluation per degree of freedom), exact in
            # the tensions: dF/dtau = -J_L^T, dG/dtau = c (Workspace.tension_columns)
            J = np.empty((len(x), len(x)))
            ws.tension_columns(J, ks)
            h = 1e-7
            vp = v.copy()
            for k in range(nv):
                vp[k] = v[k] + h
                Fp, Gp = ws.balance(self._q(g, vp), tau_taut)
                vp[k] = v[k]
                J[:nv, k] = (Fp - F) / h
                J[nv:, k] = ks * (Gp - G) / h
            ws.jacobians += 1
        return r, J, aux

    def cost(self, want_jacobian: bool, unknowns: int) -> float:
        """In Jacobians (the budget's unit): one, or one force evaluation of the nv + 1 it costs."""
        return 1.0 if want_jacobian else 1.0 / (self._nv + 1.0)

    def pull_miss(self, aux: Evaluation, g, scale):
        achieved = self.ws.shortening(aux.ten_length) + self.ws.compliance * aux.tensions
        return np.where(self.held, self._pulls * scale - achieved, 0.0)


def solve_statics(ws: Workspace, q: NDArray[np.float64], tensions_guess: NDArray[np.float64] | None, warm: bool, *,
                  force_tolerance: float, stroke_tolerance: float, max_iterations: int,
                  max_jacobians: int) -> tuple[NDArray[np.float64], int, bool, int, int]:
    """The statics through the shared strategy: from the warm start (its coordinates ``q``, and
    its tensions or the linearized chain's), else cold, else by load continuation; the data is
    left at the result. Returns (q, iterations, settled, continuation steps, active-set rounds);
    ``ws.taut``/``ws.tensions`` hold the result's taut set and tensions."""
    problem = StaticsProblem(ws, ws.held, force_tolerance, stroke_tolerance, max_iterations)
    start = None
    if warm:
        tau0 = tensions_guess if tensions_guess is not None else problem.linear_guess()
        g0 = problem.guess(q, np.where(ws.held, tau0, 0.0))
        start = (g0, ws.held & (tau0 > 0), None)
    # a warm and a cold attempt each get the budget the model had for one solve
    ws.max_jacobians = max_jacobians * (2 if warm else 1)
    out = run(problem, warm=start, budget=Budget(float(ws.max_jacobians)), warm_label="warm start")
    settled = "cycles" not in out.reason
    return _leave(ws, problem, out), out.iterations, settled, out.continuation_steps, out.active_rounds


def _leave(ws: Workspace, problem: StaticsProblem, out: Outcome) -> NDArray[np.float64]:
    """Put the workspace at the outcome (its taut set, tensions and coordinates)."""
    q = out.g[:ws.m.nq].copy() if out.aux is None else out.aux.q.copy()
    ws.taut = out.taut.copy()
    ws.scale = 1.0
    tau = problem.tensions(out.g, out.taut, 1.0)
    ws.balance(q, tau[ws.taut])
    if out.ok:
        ws.tensions = np.where(ws.taut, np.maximum(ws.tensions, 0.0), ws.tensions)
    return q


def polish(ws: Workspace, q: NDArray[np.float64], *, force_tolerance: float, stroke_tolerance: float,
           max_iterations: int) -> tuple[NDArray[np.float64], int]:
    """The strategy's Newton on the balance at rest with contacts (the settle solver's finish),
    from ``q``, within the Jacobians left of the budget; returns (q, iterations)."""
    problem = StaticsProblem(ws, np.zeros_like(ws.held), force_tolerance, stroke_tolerance, max_iterations)
    g = problem.guess(q, np.zeros(len(ws.held)))
    try:
        out = active_set(problem, g, problem.held, budget=Budget(float(ws.max_jacobians - ws.jacobians)))
    except BudgetSpent:
        return q, 0
    return (out.aux.q.copy() if out.aux is not None else q), out.iterations
