"""The cosserat model's task-space derivatives: exact Jacobians and compliance from forward
sensitivities (the implicit function theorem on the shooting residual), and :meth:`solve_tip`.
A part of :class:`~.model.CosseratModel` (a mixin: the methods read the model's layout)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .. import _rod_kernels as RK
from .. import _strategy as S
from ..base import (
    Actuation,
    ConvergenceError,
    ModelInputError,
    Shape,
)
from ._state import CosseratState

__all__ = ["Sensitivities"]


class Sensitivities:
    """:meth:`jacobian`, :meth:`compliance` and :meth:`solve_tip` of :class:`~.model.CosseratModel`."""

    # --- task space: exact derivatives from forward sensitivities ---------------------------------
    def _pose_sensitivity(self, actuation: Actuation, state: S.WarmState, wrt: str, at: float | None,
                          compliance: bool = False):
        """d(pose)/d(parameters) by the implicit function theorem on the shooting problem.

        One RK4 pass with forward sensitivities at the reported (finest) level's solution, with
        columns for the unknowns and for the parameters (every wire's tension, or the taut
        wires' pulls; the tip force); the tip moment enters only the residual. With the
        residual r(x, p) = 0, ``dx/dp = -r_x^-1 r_p`` and ``d pose/dp = Y_x dx/dp + Y_p``.
        Rows: position (3) and the base-frame rotation vector (3).
        """
        if actuation.wire_friction is not None:
            raise ModelInputError("model 'cosserat': sensitivities with wire friction are not available "
                                  "(the tension profile is taken from a previous shape); solve without it")
        cat = self.catheter
        lay = self.layout
        plan = self.plan(state.fine)
        g, taut, _ = state.levels[state.fine]
        n = cat.wire_count
        L = cat.length
        tensions = np.asarray(g[3:], dtype=float).copy()
        taut = np.asarray(taut, dtype=bool)
        if wrt == "tensions" or compliance:
            taut = np.zeros(n, dtype=bool)  # the same equilibrium, every wire at its tension
        unknown = np.flatnonzero(taut)
        nu = len(unknown)
        params_tau = np.flatnonzero(~taut) if (wrt == "tensions" and not compliance) else np.zeros(0, np.int64)
        # parameter columns: the tensions (a Jacobian) or the tip force (a compliance; the tip
        # moment enters the residual only)
        n_par = 3 if compliance else len(params_tau)
        k = 3 + nu + n_par
        col_F = 3 + nu if compliance else -1
        f, point, y0 = self._loads(actuation)
        y = y0.copy()
        y[15:18] = g[:3]
        Y = np.zeros((RK.STATE_SIZE, k))
        for a in range(3):
            Y[15 + a, a] = 1.0
            if compliance:
                Y[12 + a, col_F + a] = 1.0
        dtau = np.zeros((n, k))
        pos = lay.position
        for q, i in enumerate(unknown):
            dtau[pos[i], 3 + q] = 1.0
        if not compliance:
            for j, i in enumerate(params_tau):
                dtau[pos[i], 3 + nu + j] = 1.0
        tau_sorted = np.ascontiguousarray(tensions[lay.order])
        lengths, dlengths = np.zeros(n), np.zeros((n, k))
        no_samples = np.zeros((0, RK.STATE_SIZE))
        yt, Yt = y.copy(), Y.copy()
        RK.integrate_spans(yt, Yt, lay.span_len, plan.span_steps, lay.span_rigid, lay.span_nw, plan.span_row,
                           point, self._kse, self._kbt, f, np.zeros(3), lay.offsets, tau_sorted, dtau,
                           no_samples, lengths, dlengths)
        # residual derivatives: moment rows (m(L) - M) / L, pull rows k (straight - path + c tau - d)
        rx = np.zeros((3 + nu, 3 + nu))
        n_m = 3 if compliance else 0
        rp = np.zeros((3 + nu, n_par + n_m))  # parameters, then (compliance) the tip moment
        rx[:3] = Yt[15:18, :3 + nu] / L
        rp[:3, :n_par] = Yt[15:18, 3 + nu:] / L
        if compliance:
            rp[:3, n_par:] = -np.eye(3) / L
        ks = self._pull_scale
        comp = self._compliance if actuation.wire_compliances is None else actuation.wire_compliances
        for q, i in enumerate(unknown):
            rx[3 + q] = -ks[i] * dlengths[pos[i], :3 + nu]
            rx[3 + q, 3 + q] += ks[i] * comp[i]
            rp[3 + q, :n_par] = -ks[i] * dlengths[pos[i], 3 + nu:]
        if at is not None:
            yt, Yt = self._state_at(at, y, Y, f, point, tau_sorted, dtau, plan)
        dx = -np.linalg.solve(rx, rp)  # (3 + nu, n_par + n_m)
        dstate = Yt[:, :3 + nu] @ dx
        dstate[:, :n_par] += Yt[:, 3 + nu:]
        R = yt[3:12].reshape(3, 3)
        out = np.zeros((6, dstate.shape[1]))
        out[:3] = dstate[0:3]
        for j in range(dstate.shape[1]):
            W = dstate[3:12, j].reshape(3, 3) @ R.T  # skew for an exact rotation derivative
            out[3:, j] = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
        if compliance:
            return out  # columns: tip force (3), tip moment (3)
        if wrt == "tensions":
            J = np.zeros((6, n))
            J[:, params_tau] = out[:, :len(params_tau)]
            return J
        # pulls: dr/dd_q = -k_q on its own row
        rd = np.zeros((3 + nu, nu))
        for q, i in enumerate(unknown):
            rd[3 + q, q] = -ks[i]
        dxd = -np.linalg.solve(rx, rd)
        dsd = Yt[:, :3 + nu] @ dxd
        J = np.zeros((6, n))
        for q, i in enumerate(unknown):
            J[:3, i] = dsd[0:3, q]
            W = dsd[3:12, q].reshape(3, 3) @ R.T
            J[3:, i] = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
        return J

    def _state_at(self, at, y, Y, f, point, tau_sorted, dtau, plan):
        """State and sensitivities at arc length ``at`` (the spans up to it, the last one cut)."""
        lay = self.layout
        if not (math.isfinite(at) and 0.0 <= at <= self.catheter.length):
            raise ModelInputError(f"model 'cosserat': at = {at!r} m must be an arc length in [0, "
                                  f"{self.catheter.length:g}] m")
        if at <= lay.s0:
            # inside the fixed base plate: straight, at rest
            out = RK.initial_state(np.array([0.0, 0.0, at]), np.eye(3))
            return out, np.zeros_like(Y)
        ends = lay.span_start + lay.span_len
        last = int(min(np.searchsorted(ends, at - 1e-15), len(ends) - 1))
        span_len = lay.span_len[:last + 1].copy()
        steps = plan.span_steps[:last + 1].copy()
        cut = at - lay.span_start[last]
        if not lay.span_rigid[last]:
            steps[last] = max(1, int(math.ceil(steps[last] * cut / max(lay.span_len[last], 1e-300))))
        span_len[last] = cut
        pf = point[:last + 1].copy()
        pf[last] = 0.0  # a point load at the span's end lies beyond the cut
        n, k = dtau.shape
        lengths, dlengths = np.zeros(n), np.zeros((n, k))
        yt, Yt = y.copy(), Y.copy()
        RK.integrate_spans(yt, Yt, span_len, steps, lay.span_rigid[:last + 1].copy(), lay.span_nw[:last + 1].copy(),
                           np.zeros(last + 1, dtype=np.int64), pf, self._kse, self._kbt, f, np.zeros(3),
                           lay.offsets, tau_sorted, dtau, np.zeros((0, RK.STATE_SIZE)), lengths, dlengths)
        return yt, Yt

    def _solved_state(self, actuation: Actuation, shape: Shape | None) -> S.WarmState:
        if shape is None:
            shape = self.solve(actuation)
        if not shape.info.converged or not isinstance(shape.state, CosseratState):
            raise ConvergenceError(f"model 'cosserat': no derivative at a point that did not converge: "
                                   f"{shape.info.message}", shape)
        return shape.state.warm

    def jacobian(self, actuation: Actuation, wrt: str = "tensions", *, at: float | None = None,
                 shape: Shape | None = None) -> NDArray[np.float64]:
        """Exact derivative of the tip pose (or the pose at ``at``) w.r.t. the wires, (6, n_wires).

        From the forward sensitivities of the RK4 map at the reported solution and the
        implicit function theorem (:meth:`_pose_sensitivity`): the exact derivative of the
        discrete model, no differences. Rows and slack-wire conventions as
        :meth:`Model.jacobian` (a wire at zero tension: the derivative as it starts to pull).
        """
        if wrt not in ("tensions", "displacements"):
            raise ModelInputError(f"model 'cosserat': wrt must be 'tensions' or 'displacements', got {wrt!r}")
        self.check_actuation(actuation)
        state = self._solved_state(actuation, shape)
        return self._pose_sensitivity(actuation, state, wrt, at)

    def compliance(self, actuation: Actuation, *, at: float | None = None,
                   shape: Shape | None = None) -> NDArray[np.float64]:
        """Exact tip pose per tip force and moment, (6, 6) (forward sensitivities, as
        :meth:`jacobian`), with every wire held at its tension."""
        self.check_actuation(actuation)
        state = self._solved_state(actuation, shape)
        return self._pose_sensitivity(actuation, state, "tensions", at, compliance=True)

    def solve_tip(self, actuation: Actuation, *, initial_guess=None):
        """Tip pose and exact Jacobian w.r.t. the tensions without building a Shape (the same
        strategy and error control as :meth:`solve`; plausibility is not gated here)."""
        from ..base import TipSolution

        control = self.check_actuation(actuation)
        n = self.catheter.wire_count
        try:
            self._check_routing(control)
            warm = self._warm_state(self.resolve_guess(initial_guess), actuation, control)
            comp = self._compliance if actuation.wire_compliances is None else actuation.wire_compliances
            factor = self.span_factors(actuation)  # (the sensitivities refuse wire friction)
            fast = self._fast_lane(actuation, control, warm, comp, factor)
            if fast is None and warm is not None:
                fast = self._fast_lane(actuation, control, None, comp, factor)
            if fast is not None:
                state, tip = fast["state"], fast["samples"][-1]
                p, R, tau = tip[0:3].copy(), tip[3:12].reshape(3, 3).copy(), fast["tau"]
            else:
                result, state = self._controlled(actuation, control, warm)
                out = result.outcome
                if not out.ok or state is None:
                    return TipSolution(position=np.full(3, np.nan), rotation=np.full((3, 3), np.nan),
                                       jacobian=np.full((6, n), np.nan), tensions=np.full(n, np.nan),
                                       converged=False, reason=out.reason or "did not converge", state=None)
                p, R = out.problem.tip_pose(out.aux)
                tau = out.problem.tensions(out.g, out.taut, 1.0)
            J = self._pose_sensitivity(actuation, state, "tensions", None)
        except ModelInputError:
            raise
        except Exception as exc:  # numerical failures are reported, never raised here
            from ..base import numerical_failure

            return TipSolution(position=np.full(3, np.nan), rotation=np.full((3, 3), np.nan),
                               jacobian=np.full((6, n), np.nan), tensions=np.full(n, np.nan),
                               converged=False, reason=str(numerical_failure(self.name, "solve_tip", exc)))
        return TipSolution(position=p, rotation=R, jacobian=J, tensions=tau, converged=True,
                           state=CosseratState(state))
