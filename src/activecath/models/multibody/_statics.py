"""One solve's state of the multibody model: its MuJoCo data, the force balance at rest and the
damped dynamics that settle it.

MuJoCo's split (STYLE.md): the compiled ``MjModel`` is built once and shared; everything one
computation touches lives in an ``MjData`` and, here, in a :class:`Workspace` made per solve.
No solve writes to the shared model, so one :class:`~._model.MultibodyModel` can serve many
threads. A workspace reads the chain's constants from a :class:`Chain` (MuJoCo ids, wire
lengths and compliances, tolerances), not from the model.

Two kinds of workspace:

- *statics* (``contacts=False``): the shared model and a pooled ``MjData``. The force balance
  at rest is assembled from MuJoCo's pieces (kinematics, tendons, joint springs), the wire
  tensions (not MuJoCo's actuators) and gravity as ``M J_com^T g`` of the whole chain. The
  unknowns are the joint coordinates and the tension of every taut pulled wire, whose stroke
  is a constraint (:meth:`Workspace.balance`); the shared strategy solves it (the slack-wire
  active set, load continuation and work budget: :mod:`._problem`).
- *dynamics* (``contacts=True``): a private copy of the model whose actuators, gravity and
  time step are configured for this run (:meth:`~._model.MultibodyModel._configured_copy`),
  stepped by MuJoCo; the balance at rest is MuJoCo's ``qfrc_smooth + qfrc_constraint``
  (contacts included) and the tensions are its actuator forces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import cho_factor, solve_triangular
from scipy.optimize import nnls

from ..base import TENSION, Actuation, WireControl

__all__ = ["Chain", "Workspace"]

_NONE = np.zeros(0)


@dataclass(frozen=True, slots=True)
class Chain:
    """Constants of a compiled chain that a solve reads (built once by the model)."""

    tip_body: int
    tip_site: int
    base_body: int
    #: MuJoCo's sparse tendon Jacobian rows: entry e is row tendon_row[e], column tendon_col[e]
    tendon_entry: NDArray[np.int64]
    tendon_row: NDArray[np.int64]
    tendon_col: NDArray[np.int64]
    rest_lengths: NDArray[np.float64]  # L0 of every wire inside the catheter, m
    compliance: NDArray[np.float64]  # c = L/EA, m/N
    force_tolerance: float  # N·m
    stroke_tolerance: float  # m
    force_limit: float  # N


class Workspace:
    """Everything one solve touches: MuJoCo data, loads, the taut set, counters.

    Parameters
    ----------
    chain : Chain
        Constants of the chain (read only).
    m : mujoco.MjModel
        The shared model (statics) or a configured private copy (dynamics).
    d : mujoco.MjData
        Data of ``m``, owned by this workspace for the solve.
    control : WireControl
    actuation : Actuation
    contacts : bool
        Dynamics mode (see the module docstring).
    max_jacobians : int
        Work budget: finite-difference Jacobians this solve may compute (each costs one
        force evaluation per degree of freedom).
    """

    def __init__(self, chain: Chain, m: mujoco.MjModel, d: mujoco.MjData, control: WireControl,
                 actuation: Actuation, *, contacts: bool, max_jacobians: int = 40) -> None:
        self.chain = chain
        self.m, self.d = m, d
        self.control = control
        self.contacts = contacts
        self.held = control.displaced
        #: Actuator controls of the dynamics: the servo set point of a pulled wire (m), the
        #: tension of a tension-controlled one (N), 0 for a free wire.
        self.ctrl = np.where(control.mode != 0, control.value, 0.0)
        self.tip_force = np.array(actuation.tip_force, dtype=np.float64)
        self.tip_moment = np.array(actuation.tip_moment, dtype=np.float64)
        self.has_tip_load = bool(actuation.has_tip_force or actuation.has_tip_moment)
        self.gravity = None if actuation.gravity is None else np.array(actuation.gravity, dtype=np.float64)
        self.scale = 1.0  # load scale of the continuation: every load and pull times this
        self.given = np.where(control.mode == TENSION, control.value, 0.0)  # tension control, N
        self.taut = np.zeros(len(control.mode), dtype=bool)  # pulled wires with tension unknowns
        self.tensions = np.zeros(len(control.mode))
        self.max_jacobians = max_jacobians
        self.jacobians = 0
        self.evaluations = 0
        self.ramp_from: NDArray[np.float64] | None = None
        self.unstable = False  # MuJoCo flagged non-finite accelerations while stepping
        self.linear_peak = 0.0  # largest tension of the linearized chain's cold guess, N
        self._jac_com = np.zeros((3, m.nv))
        self._external_buf = np.zeros(m.nv)

    @property
    def compliance(self) -> NDArray[np.float64]:
        return self.chain.compliance

    @property
    def force_limit(self) -> float:
        return self.chain.force_limit

    def shortening(self, ten_length: NDArray[np.float64]) -> NDArray[np.float64]:
        """Geometric shortening of every wire's path, ``L0 - L``, m."""
        return self.chain.rest_lengths - ten_length

    @property
    def budget_left(self) -> bool:
        return self.jacobians < self.max_jacobians

    # --- forces -----------------------------------------------------------------------------
    def external(self) -> NDArray[np.float64]:
        """Generalized force of the tip force (at the tip point) and moment, current kinematics."""
        out = self._external_buf
        out[:] = 0.0
        if self.has_tip_load:
            chain, d = self.chain, self.d
            point = d.site_xpos[chain.tip_site].copy()
            mujoco.mj_applyFT(self.m, d, self.tip_force, self.tip_moment, point, chain.tip_body, out)
        return out

    def balance(self, q: NDArray[np.float64], tau_taut: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Force balance at rest and stroke constraints at ``q`` and the taut wires' tensions.

        Returns ``F`` (N·m per degree of freedom) and ``G`` (m per taut pulled wire):

        - statics: ``F = qfrc_passive - J_L^T tau + lam (J_tip^T (f, m) + M J_com^T g)`` with
          ``tau`` the given tensions (tension control, times ``lam``), the unknowns
          ``tau_taut`` of the taut pulled wires and zero for the others; ``G = L0 - L + c tau
          - lam pull``: the pull at the puller (geometric shortening plus the wire's stretch
          ``c = L/EA``) meets the command. Only the force pipeline runs (kinematics, tendons,
          springs): the full ``mj_forward`` also factors the dense mass matrix, ~40x dearer at
          200 degrees of freedom.
        - dynamics: MuJoCo's ``qfrc_smooth + qfrc_constraint`` (servo actuators, gravity and
          contacts of the configured copy) plus the tip load; no stroke constraints.
        """
        m, d = self.m, self.d
        chain = self.chain
        self.evaluations += 1
        d.qpos[:] = q
        d.qvel[:] = 0.0
        if self.contacts:
            mujoco.mj_forward(m, d)
            self.tensions = np.maximum(-d.actuator_force, 0.0)
            return d.qfrc_smooth + d.qfrc_constraint + self.external(), _NONE
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_passive(m, d)
        lam = self.scale
        tau = self.given * lam
        if len(tau_taut):
            tau[self.taut] = tau_taut
        self.tensions = tau
        # A wire pulls its tendon shorter: generalized force -J_L^T tau (J_L in MuJoCo's sparse
        # row storage: entry e is row tendon_row[e], column tendon_col[e]).
        pull = np.bincount(chain.tendon_col, weights=d.ten_J[chain.tendon_entry] * tau[chain.tendon_row],
                           minlength=m.nv)
        F = d.qfrc_passive - pull
        if self.has_tip_load:
            F += lam * self.external()
        if self.gravity is not None:
            # sum over bodies of m_b J_b^T g = M J_com^T g (the whole chain's centre of mass)
            base = chain.base_body
            mujoco.mj_jacSubtreeCom(m, d, self._jac_com, base)
            F += lam * m.body_subtreemass[base] * (self._jac_com.T @ self.gravity)
        if not len(tau_taut):
            return F, _NONE
        t = self.taut
        G = (chain.rest_lengths[t] - d.ten_length[t]) + chain.compliance[t] * tau_taut - lam * self.control.value[t]
        return F, G

    def tendon_jacobian(self) -> NDArray[np.float64]:
        """Dense ``J_L`` (n_tendon, nv) of the current kinematics, from MuJoCo's sparse rows."""
        chain = self.chain
        JL = np.zeros((self.m.ntendon, self.m.nv))
        JL[chain.tendon_row, chain.tendon_col] = self.d.ten_J[chain.tendon_entry]
        return JL

    def tension_columns(self, J: NDArray[np.float64], row_scale: NDArray[np.float64]) -> None:
        """The exact tension columns of the Jacobian of ``(F, row_scale * G)`` at the current
        kinematics: ``dF/dtau = -J_L^T``, ``dG/dtau = c`` (diagonal), for the taut wires."""
        nv = self.m.nv
        nt = int(np.count_nonzero(self.taut))
        if nt == 0:
            return
        J[:nv, nv:] = -self.tendon_jacobian()[self.taut].T
        J[nv:, nv:] = np.diag(row_scale * self.chain.compliance[self.taut])

    def linear_tensions(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tensions of the pulled wires in the linearized chain about the straight pose (a cold
        guess of which wires are taut), and each one's linear stiffness ``1 / (A + C)_ii`` (N/m).

        About the straight, unloaded pose the stiffness is the joint springs' ``K`` (diagonal)
        and a wire's shortening is ``-J_L dq``: the held wires' tensions solve the linear
        complementarity problem ``w = (A + C) tau - (pull - s_0) >= 0``, ``tau >= 0``,
        ``w tau = 0`` with ``A = J_L K^-1 J_L^T``, ``C = diag(L/EA)`` and ``s_0`` the shortening
        the other loads cause; ``A + C`` is positive semi-definite, so this is the bound-
        constrained least-squares problem ``min |R tau - R^-T b|``, ``R^T R = A + C``, ``tau >= 0``
        (scipy's ``nnls``).
        """
        m, chain = self.m, self.chain
        held = self.held
        out = np.where(self.control.mode == TENSION, self.control.value, 0.0)
        stiffness = np.zeros(len(held))
        if not np.any(held):
            return out, stiffness
        saved, saved_scale = self.taut, self.scale
        self.taut = np.zeros_like(held)
        self.scale = 1.0
        F0, _ = self.balance(m.qpos0, np.zeros(0))
        self.taut, self.scale = saved, saved_scale
        JL = self.tendon_jacobian()
        k = m.jnt_stiffness[m.dof_jntid]
        Kinv_JLt = JL.T / k[:, None]
        s0 = -(JL @ (F0 / k))
        A = (JL @ Kinv_JLt)[np.ix_(held, held)] + np.diag(chain.compliance[held])
        stiffness[held] = 1.0 / np.maximum(np.diag(A), 1e-300)
        b = self.control.value[held] - s0[held]
        A = A + 1e-12 * (np.trace(A) / len(A) + 1e-300) * np.eye(len(A))  # PSD -> PD
        R, _ = cho_factor(A, lower=False)
        R = np.triu(R)
        tau, _ = nnls(R, solve_triangular(R, b, trans="T", lower=False))
        out[held] = tau
        return out, stiffness

    # --- settling the damped dynamics -------------------------------------------------------
    def settle(self, q: NDArray[np.float64], tol: float, max_steps: int, ramp: int) -> tuple[NDArray, float, int]:
        """Step the damped dynamics until the out-of-balance force at rest is below ``tol``,
        or stops improving (no halving in 5000 steps): the caller then polishes it."""
        m, d = self.m, self.d
        d.qpos[:] = q
        d.qvel[:] = 0.0
        d.time = 0.0
        res = best = math.inf
        best_q = q.copy()
        since = 0
        steps = 0
        check = 20
        # Ramp the actuation and loads in from the start state, so light disks are not thrown
        # through a wall in one step.
        ctrl_end = self.ctrl.copy()
        ctrl_start = self.ramp_from if self.ramp_from is not None else np.zeros_like(ctrl_end)
        g_end = m.opt.gravity.copy()
        f_end, t_end = self.tip_force.copy(), self.tip_moment.copy()
        while steps < max_steps:
            for _ in range(check):
                lam = min(1.0, (steps + 1) / ramp)
                d.ctrl[:] = ctrl_start + lam * (ctrl_end - ctrl_start)
                m.opt.gravity[:] = lam * g_end
                if self.has_tip_load:
                    self.tip_force[:], self.tip_moment[:] = lam * f_end, lam * t_end
                    mujoco.mj_forward(m, d)
                    d.qfrc_applied[:] = self.external()
                mujoco.mj_step(m, d)
                steps += 1
            if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))) or self.blew_up():
                self.unstable = True
                break  # hand back the best state seen, flagged by its residual
            if steps < ramp:
                continue
            # The balance at rest (qvel = 0): damping must not hide an unbalanced force.
            qv = d.qvel.copy()
            d.qvel[:] = 0.0
            mujoco.mj_forward(m, d)
            r = d.qfrc_smooth + d.qfrc_constraint + self.external()
            res = float(np.max(np.abs(r)))
            d.qvel[:] = qv
            if res < best:
                if res < 0.5 * best:
                    since = 0
                best, best_q = res, d.qpos.copy()
            since += check
            if res <= tol or since >= 5000:
                break
        d.qfrc_applied[:] = 0.0
        d.qvel[:] = 0.0
        d.ctrl[:] = ctrl_end
        m.opt.gravity[:] = g_end
        self.tip_force[:], self.tip_moment[:] = f_end, t_end
        return best_q, best, steps

    def blew_up(self) -> bool:
        """MuJoCo's own instability flag (non-finite or huge accelerations) since the start."""
        return bool(self.d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number > 0)
