"""Forward evaluations for :mod:`activecath.kinematics.ik`: the tip and its Jacobian for rows of
tensions, through the model.

:class:`TipEvaluator` calls ``Model.solve_tip`` (or a plain, gated ``Model.solve`` where only a
check is needed) per row; :class:`BatchEvaluator` takes forward differences of one
``Model.solve_batch`` call (the closed-form models of ``ik.BATCH_MODELS``). Both return an
:class:`Evaluation`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..models.base import Actuation, ConvergenceError, Model, Shape

__all__ = ["BATCH_DIFFERENCE_STEP", "BatchEvaluator", "Evaluation", "TipEvaluator", "batch_tips", "checked_solve"]

#: Forward-difference step of the batch Jacobian, natural tension units.
BATCH_DIFFERENCE_STEP = 1e-7


@dataclass(slots=True)
class Evaluation:
    """Forward solves of k rows: tip positions (k, 3), tangents (k, 3), their Jacobians w.r.t.
    the tensions (k, 3, n) or None, which converged, why not, warm-start states, and per row
    the forward check when the evaluation was one (sequential: (Shape, reason); batch:
    (displacements, converged, reason))."""

    positions: NDArray[np.float64]
    directions: NDArray[np.float64]
    position_jacobians: NDArray[np.float64] | None
    direction_jacobians: NDArray[np.float64] | None
    ok: NDArray[np.bool_]
    reasons: list[str]
    states: list[Any]
    checks: list[Any]

    def store(self, b: int, new: Evaluation, j: int) -> None:
        """Row b becomes row j of ``new``."""
        self.positions[b], self.directions[b] = new.positions[j], new.directions[j]
        if self.position_jacobians is not None and new.position_jacobians is not None:
            self.position_jacobians[b] = new.position_jacobians[j]
            self.direction_jacobians[b] = new.direction_jacobians[j]
        self.ok[b] = new.ok[j]
        self.reasons[b] = new.reasons[j]
        self.states[b] = new.states[j]
        self.checks[b] = new.checks[j]


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def checked_solve(model: Model, actuation: Actuation, guess: Any) -> tuple[Shape | None, str]:
    """(shape, '') for a converged, plausible solve; (shape or None, reason) otherwise."""
    try:
        shape = model.solve(actuation, initial_guess=guess, on_failure="flag")
    except ConvergenceError as exc:
        return exc.shape, " ".join(str(exc).split())
    return shape, "" if shape.info.converged else (shape.info.message or "not converged")


class TipEvaluator:
    """One :meth:`Model.solve_tip` per row (Jacobian wanted) or one :meth:`Model.solve` (a
    check: the gated Shape), each warm-started from the row's previous state.

    A Jacobian wanted at tensions this evaluator has just checked (the check of a full step
    that then needs its own Jacobian; the previous target's result, where a path continues)
    is :meth:`Model.jacobian` at that check's Shape: the same solution, differentiated without
    solving it again, and the row keeps the check (the result needs no second forward solve).
    """

    batched = False
    #: Checked solves remembered for :meth:`_checked_at` (the last few suffice: a target asks
    #: for the Jacobian of the check it has just made, a path for its previous target's).
    REMEMBERED = 4

    def __init__(self, model: Model) -> None:
        self.model = model
        self.count = 0
        self._checks: list[list[Any]] = []  # [tensions, Shape, its Jacobian or None]

    def _remember(self, tensions: NDArray[np.float64], shape: Shape) -> None:
        self._checks.append([tensions.copy(), shape, None])
        del self._checks[:-self.REMEMBERED]

    def _checked_at(self, tensions: NDArray[np.float64]) -> list[Any] | None:
        """[tensions, Shape, Jacobian or None] of a converged, plausible solve this evaluator
        made at these tensions (to a few rounding errors: ``tau / T0 * T0`` need not give
        ``tau`` back bit for bit)."""
        first = float(tensions[0])
        for entry in reversed(self._checks):
            tau = entry[0]
            t0 = float(tau[0])
            if abs(t0 - first) <= 4e-16 * abs(t0) and np.all(np.abs(tau - tensions) <= 4e-16 * np.abs(tau)):
                return entry
        return None

    def evaluate(self, tensions, states, jacobian: bool) -> Evaluation:
        k, n = tensions.shape
        P, Z = np.full((k, 3), np.nan), np.full((k, 3), np.nan)
        JP = np.full((k, 3, n), np.nan) if jacobian else None
        JZ = np.full((k, 3, n), np.nan) if jacobian else None
        ok = np.zeros(k, dtype=bool)
        reasons, new_states, checks = [""] * k, list(states), [None] * k
        for b in range(k):
            self.count += 1
            if not jacobian:
                shape, reason = checked_solve(self.model, Actuation(tensions=tensions[b]), states[b])
                checks[b] = (shape, reason)
                if shape is not None:
                    new_states[b] = shape
                    ok[b] = not reason
                    P[b], Z[b] = shape.tip_position, shape.tip_rotation[:, 2]
                    if not reason:
                        self._remember(tensions[b], shape)
                reasons[b] = reason
                continue
            entry = self._checked_at(tensions[b])
            if entry is not None:
                checked, J = entry[1], entry[2]
                if J is None:
                    try:
                        J = self.model.jacobian(checked.actuation, "tensions", shape=checked)
                    except ConvergenceError as exc:
                        reasons[b] = " ".join(str(exc).split())
                        continue
                    entry[2] = J  # asked again where a path's next target starts from this point
                new_states[b], checks[b] = checked, (checked, "")
                ok[b] = bool(np.all(np.isfinite(J)))
                P[b], Z[b] = checked.tip_position, checked.tip_rotation[:, 2]
                JP[b] = J[:3]
                JZ[b] = -_skew(Z[b]) @ J[3:]
                continue
            try:
                tip = self.model.solve_tip(Actuation(tensions=tensions[b]), initial_guess=states[b])
            except ConvergenceError as exc:  # e.g. a difference step the plausibility gate refuses
                reasons[b] = " ".join(str(exc).split())
                continue
            ok[b] = bool(tip.converged and np.all(np.isfinite(tip.jacobian)))
            reasons[b] = tip.reason if tip.converged else (tip.reason or "not converged")
            if tip.state is not None:
                new_states[b] = tip.state
            if ok[b]:
                P[b], Z[b] = tip.position, tip.rotation[:, 2]
                JP[b] = tip.jacobian[:3]
                JZ[b] = -_skew(Z[b]) @ tip.jacobian[3:]  # the tangent turns with dphi: dz = dphi x z
        return Evaluation(P, Z, JP, JZ, ok, reasons, new_states, checks)


class BatchEvaluator:
    """Forward differences of :meth:`Model.solve_batch`: every row and its n neighbours in one
    vectorized call (for the closed-form models of :data:`BATCH_MODELS`)."""

    batched = True

    def __init__(self, model: Model, tension_scale: float, upper: NDArray[np.float64]) -> None:
        self.model = model
        self.step = BATCH_DIFFERENCE_STEP * tension_scale  # N
        self.upper = upper  # N
        self.count = 0

    def evaluate(self, tensions, states, jacobian: bool = True) -> Evaluation:
        k, n = tensions.shape
        # forward differences, backward where the step would pass the wire's upper bound
        h = np.where(tensions + self.step > self.upper, -self.step, self.step)
        rows = np.repeat(tensions[:, None, :], n + 1, axis=1)
        rows[:, 1:, :] += h[:, :, None] * np.eye(n)[None]
        self.count += k  # forward evaluations (each with its n difference neighbours)
        result = self.model.solve_batch(tensions=rows.reshape(-1, n))
        frames = batch_tips(self.model, result).reshape(k, n + 1, 3, 4)
        positions, tangents = frames[..., 3], frames[..., 2]
        p0, z0 = positions[:, 0], tangents[:, 0]
        # C order, as every Jacobian the iteration sees: the step kernel is compiled (and loaded
        # from numba's cache) once, not once per array layout
        JP = np.ascontiguousarray(np.swapaxes((positions[:, 1:] - p0[:, None]) / h[:, :, None], 1, 2))
        JZ = np.ascontiguousarray(np.swapaxes((tangents[:, 1:] - z0[:, None]) / h[:, :, None], 1, 2))
        converged = np.asarray(result.converged, dtype=bool).reshape(k, n + 1)
        ok = converged.all(axis=1) & np.all(np.isfinite(JP), axis=(1, 2))
        why = getattr(result, "reasons", None)
        reasons = ["" if ok[b] else ((why[b * (n + 1)] if why is not None else "")
                                     or "a forward solve next to these tensions did not converge")
                   for b in range(k)]
        displacements = np.asarray(result.displacements).reshape(k, n + 1, n)[:, 0]
        base_reasons = [("" if converged[b, 0] else reasons[b]) for b in range(k)]
        checks = [(displacements[b], bool(converged[b, 0]), base_reasons[b]) for b in range(k)]
        return Evaluation(p0, z0, JP, JZ, ok, reasons, list(states), checks)


def batch_tips(model: Model, result: Any) -> NDArray[np.float64]:
    """Tip frames of a batch as (B, 3, 4): ``[R | p]``."""
    if hasattr(result, "tip_positions"):
        return np.concatenate([result.tip_rotations, result.tip_positions[:, :, None]], axis=2)
    # Transitional: constant_curvature's batch before it returned the generic BatchResult
    # (it has bend vectors and a vectorized ``poses``); delete once that model's batch is merged.
    b = np.asarray(result.bend_vectors)
    p, R = model.poses(b, np.array([model.catheter.length]))
    return np.concatenate([R[:, 0], p[:, 0, :, None]], axis=2)
