"""The iteration behind :mod:`activecath.kinematics.ik`: scales, forward evaluations, the two phases of one
target, and starting points. See :mod:`activecath.kinematics.ik` for the method.

Units: tensions in natural tensions ``EI / (r L)`` (``Task.tension_scale``), tip errors in
catheter lengths (the tangent's in rad, weighed by ``direction_weight``). Evaluators give the tip
and its Jacobian for rows of tensions: :class:`TipEvaluator` through ``Model.solve_tip`` (or a
plain, gated ``Model.solve`` where only a check is needed), :class:`BatchEvaluator` through
forward differences of one ``Model.solve_batch`` call.

One target (:func:`solve_target`)
---------------------------------
1. :func:`reach`: Levenberg-Marquardt with no least-tension term (the damping anchors the open
   directions), in a trust region on the tensions (gain ratio of actual to predicted decrease);
   every iteration first looks at the full step with the least-tension term (no damping), and
   where it is short and predicted to land within the tolerance it is the last step.
2. :func:`polish`, when the tip is within the tolerance but tension is left along the open
   directions: :func:`_linear_polish` (full least-tension steps, their open-direction move in a
   trust region, a filter on tension and tip error), then SLSQP on the independent task rows
   where the solution set curves.

The one-step linear algebra is :func:`activecath.kinematics._ik_step.bounded_steps`; the batched reach for
many targets side by side is :mod:`activecath.kinematics._ik_batch`; the forward evaluations
(evaluators of the model's tip and Jacobian) are :mod:`activecath.kinematics._ik_evaluate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..models.base import Model
from ._ik_evaluate import BATCH_DIFFERENCE_STEP, BatchEvaluator, Evaluation, TipEvaluator, batch_tips, checked_solve
from ._ik_seeds import bend_per_tension, seed_table
from ._ik_step import bounded_steps

__all__ = ["BATCH_DIFFERENCE_STEP", "BATCH_MODELS", "BatchEvaluator", "Evaluation", "Outcome", "PathPredictor",
           "Point", "Settings", "Task", "TipEvaluator", "batch_tips", "bend_per_tension", "checked_solve",
           "cold_starts", "solve_target"]

#: Weight of the least-tension term (tensions in natural units, tip error in catheter lengths).
LEAST_TENSION_WEIGHT = 1e-6
#: A row is done when no tension would move by more than this (natural tension units).
TENSION_STEP_TOLERANCE = 1e-3
#: Least damping of the reach phase, relative to the Jacobian's scale (it only makes the step
#: unique: the directions the task leaves open stay where they are).
REACH_DAMPING = 1e-9
#: A full least-tension step no longer than this (natural units) that lands within the
#: tolerance ends the iteration (the least-tension optimum to first order in the step: along a
#: path, the previous target's optimum moved by the path step); a longer one leaves the
#: least-tension search to :func:`polish`.
CHECK_STEP = 0.05
#: Largest tip error (catheter lengths) a least-tension step may leave for the next to correct.
POLISH_ERROR = 1e-2
#: Least-tension steps of the bounded step before SLSQP takes over.
POLISH_STEPS = 8
#: Models whose :meth:`~Model.solve_batch` is closed form and vectorized, so that a batch of
#: forward differences costs less than one Python-level solve.
BATCH_MODELS = frozenset({"constant_curvature"})

SUCCESS, POLISH, STATIONARY, STALLED, LIMIT, FAILED = range(6)


@dataclass(frozen=True, slots=True)
class Settings:
    tolerance: float            # m
    direction_tolerance: float  # rad
    direction_weight: float     # one rad of tangent error weighs as one catheter length
    max_iterations: int


class Task:
    """Scales, bounds and targets of one call; tensions in natural units ``EI / (r L)``."""

    def __init__(self, model: Model, upper: NDArray[np.float64], targets: NDArray[np.float64],
                 directions: NDArray[np.float64] | None, settings: Settings) -> None:
        cat = model.catheter
        self.model = model
        self.n = cat.wire_count
        self.length = cat.length
        self.tension_scale = cat.backbone.bending_stiffness / (float(np.mean(cat.wire_radii)) * cat.length)
        self.upper = upper / self.tension_scale
        self.targets = targets
        self.directions = directions
        self.settings = settings

    def errors(self, positions, directions, idx) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position error (m) and tangent error (rad) of rows ``idx``."""
        pos = np.linalg.norm(self.targets[idx] - positions, axis=1)
        if self.directions is None:
            return pos, np.zeros(len(idx))
        return pos, angle_between(self.directions[idx], directions)

    def rows(self, ev: Evaluation, idx: NDArray[np.int64]):
        """Scaled residual (k, m), Jacobian (k, m, n) and the errors of rows ``idx``; rows that
        did not evaluate get zeros and infinite errors."""
        L, T0 = self.length, self.tension_scale
        k = len(idx)
        r = [(self.targets[idx] - ev.positions) / L]
        A = [ev.position_jacobians * (T0 / L)] if ev.position_jacobians is not None else None
        pos_error, dir_error = self.errors(ev.positions, ev.directions, idx)
        if self.directions is not None:
            d, z = self.directions[idx], _unit(ev.directions)
            tangent = d - np.einsum("ki,ki->k", d, z)[:, None] * z
            norm = np.linalg.norm(tangent, axis=1)
            other = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
            fallback = np.cross(z, other)  # exactly opposite: any perpendicular will do
            fallback /= np.maximum(np.linalg.norm(fallback, axis=1), 1e-300)[:, None]
            tangent = np.where(norm[:, None] > 1e-300, tangent / np.maximum(norm, 1e-300)[:, None], fallback)
            w = self.settings.direction_weight
            r.append(w * dir_error[:, None] * tangent)
            if A is not None:
                A.append(w * T0 * ev.direction_jacobians)
        residual = np.nan_to_num(np.concatenate(r, axis=1))
        jac = np.ascontiguousarray(np.nan_to_num(np.concatenate(A, axis=1))) if A is not None else \
            np.zeros((k, residual.shape[1], self.n))  # C order: one compiled step kernel (see _ik_step)
        bad = ~ev.ok
        pos_error = np.where(bad | ~np.isfinite(pos_error), np.inf, pos_error)
        dir_error = np.where(bad | ~np.isfinite(dir_error), np.inf, dir_error)
        return residual, jac, pos_error, dir_error

    def met(self, pos_error, dir_error) -> NDArray[np.bool_]:
        s = self.settings
        return (pos_error <= s.tolerance) & (dir_error <= s.direction_tolerance)


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows of ``v`` scaled to unit length (rows of zeros or NaN stay as they are)."""
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, norm, out=np.array(v, dtype=float), where=norm > 0)


def angle_between(d: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle (rad) between the rows of ``d`` and ``z``, accurate near 0.

    ``atan2(|d x z|, d . z)`` of the normalized rows, not ``arccos(d . z)``: a tip tangent
    whose length is off by 3e-8 (an integrated rotation is orthonormal only to its
    integration's accuracy) puts ``arccos`` 2.5e-4 rad off at zero angle, far above a
    1e-5 rad tolerance, and the iteration would chase an error that is not there.
    """
    d, z = _unit(d), _unit(z)
    return np.arctan2(np.linalg.norm(np.cross(d, z), axis=1), np.einsum("ki,ki->k", d, z))


# --- the iteration -----------------------------------------------------------------------------
@dataclass(slots=True)
class Point:
    """One evaluated point of one target: tensions (natural units), the evaluation (one row),
    scaled residual (m,) and Jacobian (m, n), the tip's errors (m, rad)."""

    x: NDArray[np.float64]
    ev: Evaluation
    r: NDArray[np.float64]
    A: NDArray[np.float64]
    pe: float
    de: float

    @property
    def ok(self) -> bool:
        return bool(self.ev.ok[0])

    @property
    def has_jacobian(self) -> bool:
        return self.ev.position_jacobians is not None

    @property
    def state(self) -> Any:
        return self.ev.states[0]

    @property
    def norm2(self) -> float:
        return float(self.x @ self.x)


@dataclass(slots=True)
class Outcome:
    """Where the iteration of one target ended."""

    point: Point
    status: int
    iterations: int
    reason: str = ""
    #: the first full step's (d, miss): its tension step and how far the checked tip landed
    #: from the linearization's prediction (scaled residual), for :class:`PathPredictor`
    first_miss: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None


class PathPredictor:
    """The second-order term of a path step, taken from the previous target of the path.

    Each target of :func:`activecath.kinematics.ik.track` starts at the previous result, and its first
    full step crosses one path step; where the linearization misses it is by the step's
    second-order term ``1/2 H[d, d]`` (a 0.5 mm step of two_section misses by a few um, more
    than the tolerance, and costs a second Jacobian and check). Along a smooth path that term
    changes little from one target to the next, so the miss seen at the previous target,
    scaled by ``(|d| / |d_prev|)^2``, is added to the residual the first full step aims at
    (:func:`reach`): a secant-like predictor that leaves the linearization (the Jacobian at the
    start, exact) and the least-tension rule of the step alone. It is used only where the new
    step points within :data:`PREDICTOR_COSINE` of the previous one; the step is then checked
    like any other (a forward solve, landed within a tenth of the tolerance as predicted),
    and where it misses the iteration goes on as without it.
    """

    __slots__ = ("step", "miss")

    def __init__(self) -> None:
        self.step: NDArray[np.float64] | None = None
        self.miss: NDArray[np.float64] | None = None

    def bias(self, d: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The predicted miss of full step ``d`` (scaled residual), or None."""
        if self.step is None or self.miss is None:
            return None
        a, b = float(d @ d), float(self.step @ self.step)
        if a <= 0.0 or b <= 0.0 or float(d @ self.step) < PREDICTOR_COSINE * math.sqrt(a * b):
            return None
        return self.miss * (a / b)

    def learn(self, out: Outcome) -> None:
        if out.first_miss is None:
            self.step = self.miss = None
        else:
            self.step, self.miss = out.first_miss


#: The path predictor is used where the new full step is this close in direction to the last.
PREDICTOR_COSINE = 0.98


def evaluate_point(task: Task, evaluator, row: int, x, state, jacobian: bool = True) -> Point:
    x = np.clip(np.asarray(x, dtype=float), 0.0, task.upper)
    ev = evaluator.evaluate(x[None] * task.tension_scale, [state], jacobian)
    if task.directions is None:
        point = _position_point(task, row, x, ev)
        if point is not None:
            return point
    r, A, pe, de = task.rows(ev, np.array([row]))
    return Point(x, ev, r[0], A[0], float(pe[0]), float(de[0]))


def _position_point(task: Task, row: int, x, ev: Evaluation) -> Point | None:
    """:meth:`Task.rows` of one evaluated, finite row of a position-only task, without its
    batch machinery (most of a path step's own time); None where the general rule is needed."""
    if not ev.ok[0]:
        return None
    L = task.length
    diff = task.targets[row] - ev.positions[0]
    d0, d1, d2 = float(diff[0]), float(diff[1]), float(diff[2])
    pe = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if not math.isfinite(pe):
        return None
    if ev.position_jacobians is None:
        A = np.zeros((3, task.n))
    else:
        A = ev.position_jacobians[0] * (task.tension_scale / L)
        if not np.isfinite(A).all():
            return None
    return Point(x, ev, diff / L, A, pe, 0.0)


def _met(task: Task, p: Point) -> bool:
    return p.ok and p.pe <= task.settings.tolerance and p.de <= task.settings.direction_tolerance


def _scale(A: NDArray[np.float64]) -> float:
    return math.sqrt(max(float(np.einsum("mn,mn->", A, A)) / A.shape[1], 1e-30))


def _step(task: Task, p: Point, lam: float, mu: float, active: NDArray[np.int8],
          r: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The bounded step from p at damping ``lam`` and least-tension weight ``mu`` (towards
    residual ``r``, default p's): new tensions."""
    y = np.empty((1, task.n))
    bounded_steps(p.A[None], (p.r if r is None else r)[None], p.x[None], task.upper, np.array([lam]), mu,
                  active[None], y, np.zeros(1, dtype=np.int64))
    return y[0]


def _open_part(A: NDArray[np.float64], d: NDArray[np.float64]) -> float:
    """Largest entry of the part of step ``d`` that the task does not see, ``d - A^+ A d``:
    directions whose singular value is below 100 mu count as unseen, as the step's
    least-tension term treats them (and as differenced Jacobians leave exact null spaces)."""
    # one SVD: the projection of d on the kept right singular vectors is what least squares
    # with that cut-off (singular values at most rcond * the largest count as zero) gives
    _, sv, vt = np.linalg.svd(A, full_matrices=False)
    top = float(sv[0]) if sv.size else 0.0
    if top == 0.0:
        return float(np.max(np.abs(d), initial=0.0))
    v = vt[sv > min(100.0 * LEAST_TENSION_WEIGHT / top, 0.5) * top]
    return float(np.max(np.abs(d - v.T @ (v @ d)), initial=0.0))


def _landed_as_predicted(task: Task, q: Point) -> bool:
    """The check of a full step that :func:`_lands` predicted within a tenth of the tolerances
    is within a tenth of them indeed (else the linearization it came from was not accurate)."""
    s = task.settings
    return q.pe <= 0.1 * s.tolerance and (task.directions is None or q.de <= 0.1 * s.direction_tolerance)


def _least_tension_here(p: Point, full: NDArray[np.float64], open_size: float | None = None) -> bool:
    """At a point within the tolerance: is it the least-tension point, to first order?

    Two ways the full least-tension step ``full`` can say no. It moves along directions the
    task does not see (the co-contraction of a section's wires in the constant-curvature
    model): :func:`_open_part`. Or it lowers the tension along a direction the task sees only
    weakly: in a rod model equal tension on a section's wires shortens the backbone, by about
    2.5 um per N on liu2020, so a tip 0.6 um inside the 1 um tolerance still carries a
    co-contraction of 0.22 N that the step (which also closes the remaining tip error) removes.
    Stopping at the first point within the tolerance returned 3.22/1.22/0.22 N there, where
    3/1/0 N reaches the same tip (issue 22 item 4).
    """
    if open_size is None:
        open_size = _open_part(p.A, full - p.x)
    if open_size > TENSION_STEP_TOLERANCE:
        return False
    return float(np.linalg.norm(full)) >= math.sqrt(p.norm2) - TENSION_STEP_TOLERANCE


def _lands(task: Task, p: Point, y: NDArray[np.float64], r: NDArray[np.float64] | None = None) -> bool:
    """The linearization puts the tip from p within a tenth of the tolerances at y (the
    residual ``r`` given: that residual's prediction)."""
    s = task.settings
    predicted = (p.r if r is None else r) - p.A @ (y - p.x)
    if np.linalg.norm(predicted[:3]) * task.length > 0.1 * s.tolerance:
        return False
    return task.directions is None or bool(
        np.linalg.norm(predicted[3:]) <= 0.1 * s.direction_tolerance * s.direction_weight)


def reach(task: Task, evaluator, row: int, p: Point, *, max_iterations: int,
          predictor: PathPredictor | None = None) -> Outcome:
    """Phase 1 (module docstring): Levenberg-Marquardt to the target, ending with a full
    least-tension step where it lands. Status SUCCESS (least tension to first order), POLISH
    (within the tolerance; least tension still to be found), or why it stopped short.

    ``predictor`` (along a path): the first full step aims at the residual plus the
    predicted second-order miss (:class:`PathPredictor`); the outcome reports that step's miss."""
    n = task.n
    active = np.zeros(n, dtype=np.int8)
    radius = 1.0 + 0.5 * float(np.max(p.x, initial=0.0))
    floor = REACH_DAMPING * _scale(p.A)
    iterations = 0
    first_miss = None
    while iterations < max_iterations:
        full = _step(task, p, 0.0, LEAST_TENSION_WEIGHT, active)
        full_size = float(np.max(np.abs(full - p.x), initial=0.0))
        if _met(task, p):
            if _least_tension_here(p, full):
                return Outcome(p, SUCCESS, iterations, first_miss=first_miss)
            if full_size > CHECK_STEP:
                return Outcome(p, POLISH, iterations, first_miss=first_miss)
        aim = None
        if iterations == 0 and predictor is not None and full_size <= CHECK_STEP:
            bias = predictor.bias(full - p.x)
            if bias is not None:
                aim = p.r + bias
                full = _step(task, p, 0.0, LEAST_TENSION_WEIGHT, active, aim)
                full_size = float(np.max(np.abs(full - p.x), initial=0.0))
        if full_size <= CHECK_STEP and _lands(task, p, full, aim):
            # the last step: a plain forward solve checks it (no Jacobian) where the evaluator can
            first = iterations == 0
            iterations += 1
            q = evaluate_point(task, evaluator, row, full, p.state, jacobian=evaluator.batched)
            if first and q.ok:
                d = q.x - p.x
                first_miss = (d, q.r - (p.r - p.A @ d))
            if _met(task, q):
                if _landed_as_predicted(task, q):
                    return Outcome(q, SUCCESS, iterations, first_miss=first_miss)
                # within the tolerance, but the linearization was off by more than it promised:
                # the tension along directions the task sees only weakly may be off too (item 4
                # of issue 22), so look again from q, with its Jacobian
                q = q if q.has_jacobian else evaluate_point(task, evaluator, row, q.x, q.state)
                if not q.ok:
                    return Outcome(p, SUCCESS, iterations, first_miss=first_miss)
                p = q
                continue
            if _met(task, p):
                return Outcome(p, POLISH, iterations, first_miss=first_miss)
            if q.ok and q.pe < p.pe:  # closer, if not there: go on from it, with its Jacobian
                q = q if q.has_jacobian else evaluate_point(task, evaluator, row, q.x, q.state)
                if q.ok:
                    p = q
                    continue
            radius = 0.5 * max(full_size, TENSION_STEP_TOLERANCE)
        y = _reach_step(task, p, radius, floor, active)
        size = float(np.max(np.abs(y - p.x), initial=0.0))
        predicted = p.r - p.A @ (y - p.x)
        if size <= 1e-12 or float(predicted @ predicted) >= (1.0 - 1e-6) * float(p.r @ p.r):
            # the bounded Gauss-Newton step gains nothing
            return Outcome(p, STATIONARY, iterations, first_miss=first_miss)
        iterations += 1
        q = evaluate_point(task, evaluator, row, y, p.state)
        phi = float(p.r @ p.r)
        expected = max(phi - float(predicted @ predicted), 1e-300)
        gain = (phi - float(q.r @ q.r)) / expected if q.ok else -math.inf
        if q.ok and (gain > 1e-4 or _met(task, q)):
            p = q
            if gain > 0.75:
                radius = max(radius, 2.0 * size)
        else:
            radius = 0.25 * size
            if radius <= 1e-3 * TENSION_STEP_TOLERANCE:
                why = "no step reduces the tip error any further" if q.ok else \
                    "the forward solves around this point fail: " + q.ev.reasons[0]
                return Outcome(p, STALLED, iterations, why, first_miss)
    return Outcome(p, POLISH if _met(task, p) else LIMIT, iterations, first_miss=first_miss)


def _reach_step(task: Task, p: Point, radius: float, floor: float, active) -> NDArray[np.float64]:
    """Levenberg-Marquardt step within the trust radius (damping raised until it fits). No
    least-tension term: the damping anchors the open directions at the current tensions."""
    lam = floor
    scale = _scale(p.A)
    y = _step(task, p, lam, 0.0, active)
    for _ in range(30):
        if np.max(np.abs(y - p.x), initial=0.0) <= radius:
            break
        lam = max(4.0 * lam, 1e-3 * scale)
        y = _step(task, p, lam, 0.0, active)
    return y


class _Abort(Exception):
    """A forward solve inside the least-tension search failed: keep the last good point."""


def _linear_polish(task: Task, evaluator, row: int, p: Point, steps: int) -> tuple[Point, int, bool]:
    """Least-tension steps with this module's bounded step (no damping; its move along the open
    directions held to a trust radius by a damping of the order of mu, which leaves the task's
    correction whole), judged by a filter on (tension, tip error) so that the phase can trade
    one for the other but never cycles (Fletcher & Leyffer, Math. Program. 91, 2002), the tip
    error kept below :data:`POLISH_ERROR` catheter lengths. Exact in one step where the solution
    set is flat along the open directions (the co-contraction of a section's wires in the
    constant-curvature model). Returns the best point within the tolerance, the evaluations
    used and whether it is a least-tension point to :data:`TENSION_STEP_TOLERANCE`."""
    active = np.zeros(task.n, dtype=np.int8)
    budget = max(task.settings.tolerance, POLISH_ERROR * task.length)
    radius = 1.0 + 0.1 * float(np.max(p.x, initial=0.0))
    best, history, used = p, [(p.norm2, p.pe)], 0
    for _ in range(steps):
        full = _step(task, p, 0.0, LEAST_TENSION_WEIGHT, active)
        open_size = _open_part(p.A, full - p.x)
        if _met(task, p) and _least_tension_here(p, full, open_size):
            return p, used, True
        y = full if open_size <= radius else _step(
            task, p, LEAST_TENSION_WEIGHT * math.sqrt(open_size / radius - 1.0), LEAST_TENSION_WEIGHT, active)
        size = float(np.max(np.abs(y - p.x), initial=0.0))
        used += 1
        q = evaluate_point(task, evaluator, row, y, p.state)
        norm2 = float(y @ y)
        if q.ok and q.pe <= budget and all(norm2 < n2 * (1 - 1e-9) - 1e-12 or q.pe < 0.9 * e for n2, e in history):
            history = [(n2, e) for n2, e in history if n2 < norm2 or e < q.pe] + [(norm2, q.pe)]
            p = q
            if _met(task, q) and q.norm2 < best.norm2:
                best = q
            radius = max(radius, 1.5 * size)
        else:
            radius = 0.5 * min(size, radius)
            if radius <= TENSION_STEP_TOLERANCE:
                break
    return best, used, False


def polish(task: Task, evaluator, row: int, p: Point, *, max_iterations: int) -> Outcome:
    """Phase 2: least ``||tau||_2`` subject to the tip on the target and the bounds, from a
    point within the tolerance. First :func:`_linear_polish`; where that does not settle (a
    solution set that curves), sequential least-squares quadratic programming (scipy's SLSQP,
    quasi-Newton on the Lagrangian) on the independent rows of the task (those whose singular
    value the step does not count as open), with the model's Jacobian. A result is taken only
    where it is within the tolerance (after a clean-up by :func:`reach`) and of less tension."""
    from scipy.optimize import minimize

    p, used0, settled = _linear_polish(task, evaluator, row, p, POLISH_STEPS)
    if settled:
        return Outcome(p, SUCCESS, used0)
    points: dict[bytes, Point] = {p.x.tobytes(): p}
    basis = _tangent_basis(task.directions[row]) if task.directions is not None else None
    used = [used0]
    rows = _task_rows(p, basis, task)
    U, sv, _ = np.linalg.svd(rows, full_matrices=False)
    U = U[:, sv > 100.0 * LEAST_TENSION_WEIGHT]  # the independent combinations of the task's rows

    def at(x) -> Point:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in points:
            used[0] += 1
            q = evaluate_point(task, evaluator, row, x, p.state)
            if not q.ok or not q.has_jacobian:
                raise _Abort
            points[key] = q
        return points[key]

    def constraint(x):
        q = at(x)
        c = -q.r[:3]  # tip minus target, catheter lengths
        if basis is not None:
            c = np.concatenate([c, -task.settings.direction_weight * (basis @ q.ev.directions[0])])
        return U.T @ c

    try:
        fit = minimize(lambda x: 0.5 * float(x @ x), p.x, jac=lambda x: x, method="SLSQP",
                       bounds=list(zip(np.zeros(task.n), task.upper, strict=True)),
                       constraints=[{"type": "eq", "fun": constraint,
                                     "jac": lambda x: U.T @ _task_rows(at(x), basis, task)}],
                       options={"maxiter": max_iterations, "ftol": 1e-12})
        candidate = at(fit.x)
    except _Abort:
        return Outcome(p, SUCCESS, used[0])
    if not _met(task, candidate):
        cleaned = reach(task, evaluator, row, candidate, max_iterations=5)
        used[0] += cleaned.iterations
        candidate = cleaned.point
    if _met(task, candidate) and candidate.norm2 < p.norm2:
        return Outcome(candidate, SUCCESS, used[0])
    return Outcome(p, SUCCESS, used[0])


def _task_rows(q: Point, basis, task: Task) -> NDArray[np.float64]:
    """Jacobian of the constraints of :func:`polish` (tip position; tangent components across the
    target direction) with respect to the natural tensions."""
    J = q.A[:3]
    if basis is not None:
        JZ = q.ev.direction_jacobians[0] * task.tension_scale
        J = np.vstack([J, -task.settings.direction_weight * (basis @ JZ)])
    return J


def _tangent_basis(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Two unit vectors perpendicular to ``d`` (rows): the tip tangent lies along d exactly
    when both its components on them vanish (and it points the same way)."""
    other = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, other)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(d, u)])


def solve_target(task: Task, evaluator, row: int, x0, state, predictor: PathPredictor | None = None) -> Outcome:
    """Both phases for target ``row`` from tensions ``x0`` (natural units); ``predictor``
    along a path (:class:`PathPredictor`, given the new first step's miss)."""
    p = evaluate_point(task, evaluator, row, x0, state)
    if not p.ok:
        return Outcome(p, FAILED, 0, "the forward solve at the starting tensions failed: " + p.ev.reasons[0])
    s = task.settings
    out = reach(task, evaluator, row, p, max_iterations=s.max_iterations, predictor=predictor)
    if predictor is not None:
        predictor.learn(out)
    if out.status != POLISH:
        return out
    polished = polish(task, evaluator, row, out.point, max_iterations=s.max_iterations)
    return Outcome(polished.point, SUCCESS, out.iterations + polished.iterations)


# --- starting points ---------------------------------------------------------------------------
def arc_guess(task: Task, targets: NDArray[np.float64]) -> NDArray[np.float64]:
    """Tensions (natural units, (k, n)) bending each section toward the target by its share of
    the one arc from the base through the target (least tension within the bounds)."""
    cat = task.model.catheter
    k, n = len(targets), task.n
    lateral = np.hypot(targets[:, 0], targets[:, 1])
    theta = np.minimum(2.0 * np.arctan2(lateral, targets[:, 2]), 0.95 * math.pi)  # chord at half the turn
    beta = np.arctan2(targets[:, 1], targets[:, 0])
    share = np.asarray(cat.flexible_lengths) / cat.flexible_length
    b = (theta[:, None, None] * share[None, :, None]
         * np.stack([np.cos(beta), np.sin(beta)], axis=1)[:, None, :]).reshape(k, -1)
    M = bend_per_tension(cat) * task.tension_scale
    A = np.ascontiguousarray(np.broadcast_to(M, (k,) + M.shape))
    y = np.zeros((k, n))
    bounded_steps(A, np.ascontiguousarray(b), np.zeros((k, n)), task.upper, np.zeros(k), LEAST_TENSION_WEIGHT,
                  np.zeros((k, n), dtype=np.int8), y, np.arange(k))
    return y


#: Nearest table samples considered for a cold start.
COLD_NEIGHBOURS = 32


def cold_starts(task: Task, row: int, count: int) -> list[NDArray[np.float64]]:
    """Up to ``count`` starting tensions (natural units) for target ``row``.

    Among the :data:`COLD_NEIGHBOURS` table samples (:func:`._ik_seeds.seed_table`) whose tips are
    nearest the target, those within twice the nearest distance (plus 1 % of the length),
    least tension first, with the arc guess second. Where the solution set has several pieces (a C
    and an S shape reaching the same tip), this is what finds the least-tension piece.
    """
    cat = task.model.catheter
    T0 = task.tension_scale
    table = seed_table(cat, tuple(float(u) for u in task.upper * T0))
    tensions, norms = table.tensions, table.norms
    target = task.targets[row]
    distance, nearest = table.nearest(target, COLD_NEIGHBOURS)
    close = distance <= 2.0 * distance[0] + 0.01 * task.length
    chosen = nearest[close][np.argsort(norms[nearest[close]], kind="stable")]
    starts = [tensions[i] / T0 for i in chosen[:max(count, 1)]]
    starts.insert(1, arc_guess(task, target[None])[0])  # second: a different, low-tension guess
    return starts[:max(count, 1)]


#: A cold start "covers" a target tangent when its constant-curvature tip tangent is this close.
COVERED_ANGLE = math.radians(5.0)


def uncovered_direction(task: Task, row: int) -> float | None:
    """For a target with a direction: the smallest angle (rad) between the target tangent and
    the constant-curvature tip tangents of the cold starts (:func:`cold_starts`, up to
    :data:`COLD_NEIGHBOURS`), when it exceeds :data:`COVERED_ANGLE` (no cold start is near the
    pose), else None.

    The starts come from a table of section turns up to 180 deg; a pose whose shape turns a
    section further (a valid shape, with a warning) has, in general, no start near it, and its
    position and tangent together admit few other shapes: the iteration from the starts then
    ends elsewhere. This says so instead of leaving "no step reduces the error". (It reads the
    starts through :func:`cold_starts` only, not the table's construction.)
    """
    if task.directions is None:
        return None
    from ..models import get_model

    starts = np.array(cold_starts(task, row, COLD_NEIGHBOURS)) * task.tension_scale
    cc = get_model("constant_curvature", task.model.catheter)
    tangents = batch_tips(cc, cc.solve_batch(tensions=starts))[:, :, 2]
    target = np.broadcast_to(task.directions[row], tangents.shape)
    angles = angle_between(target, tangents)
    best = float(np.min(angles[np.isfinite(angles)], initial=math.pi))
    return best if best > COVERED_ANGLE else None
