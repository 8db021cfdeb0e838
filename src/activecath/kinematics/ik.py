r"""Task-space inverse kinematics on any model: the wire tensions that put the tip *there*.

:func:`solve` finds tensions ``0 <= tau <= tau_max`` whose equilibrium, by the given model,
puts the tip at a position (and, optionally, its tangent along a direction); :func:`track`
follows a path of such targets, each started from the last. Both return :class:`IKResult`
(robotics-toolbox's ``IKSolution`` is the template), whose ``success`` comes from a forward
solve of the returned tensions through :meth:`Model.solve <activecath.models.base.Model.solve>`
and its plausibility gate, never from the iteration's own say-so.

Method
------
Tensions in units of the catheter's natural tension ``EI / (r L)``, tip errors in catheter
lengths (and rad for the tangent); the model's own Jacobian through :meth:`Model.solve_tip
<activecath.models.base.Model.solve_tip>` (the tip pose and its derivative in one call: exact
where the model has forward sensitivities or a closed form, differences otherwise, as each
model says). Every step solves a linearized problem exactly under the tension bounds
(:mod:`activecath.kinematics._ik_step`, a bounded least-squares active set in numba):

.. math::

    \min_{0 \le \tau \le \tau_{max}} \lVert J (\tau - \tau_k) - e \rVert^2
    + \lambda^2 \lVert \tau - \tau_k \rVert^2 + \mu^2 \lVert \tau \rVert^2

1. *Reach* (:func:`activecath.kinematics._ik_engine.reach`): Levenberg-Marquardt with ``mu = 0`` in a trust
   region on the tensions, until the tip is within ``tolerance``.
2. *Least tension*: the full step with ``lambda = 0`` and ``mu = 1e-6`` moves the tensions
   along the directions the task leaves open (singular values below ``100 mu``: the
   co-contraction of opposing wires, the redundancy of several sections) to the
   linearization's least-tension point, while its task part keeps the tip on the target. Where
   that move is short it is taken and checked; otherwise steps of that kind (trust region,
   a filter on tension and tip error) and then scipy's SLSQP (quasi-Newton on the Lagrangian,
   for solution sets that curve) finish it.

Redundant wires are therefore resolved by **least tension: the smallest Euclidean norm
``||tau||_2`` (N) of the tensions that reach the target**, to ``1e-3`` natural tensions and
locally: where the tensions that reach a tip form several pieces (a C and an S shape of two
sections), the piece is the one the start leads to. Cold starts come from a table of
least-tension constant-curvature samples near the target and the single-arc guess, so the
least-tension piece is usually the one found; along a path, each target continues from the
previous one (no jumps between pieces).

A target the design cannot reach (outside the workspace, beyond the tension bounds, or a tip
direction the wires cannot set together with the position) ends at the closest point found,
position and tangent errors weighed as above: ``success = False``, the achieved tip, its error
and the reason (wires at their maximum named). :func:`track` starts each target from the
previous result and tries cold starts only where that falls short.

For the models of :data:`BATCH_MODELS` (closed form, vectorized batch) the Jacobian is taken by
forward differences of :meth:`Model.solve_batch`, and :func:`track` solves long paths in
chunks side by side (see its Notes).

Examples
--------
>>> import numpy as np
>>> from activecath import Actuation, get_model, ik
>>> model = get_model("constant_curvature", "liu2020")
>>> target = model.solve(Actuation(tensions=[3.0, 1.0, 0.0])).tip_position
>>> result = ik.solve(model, position=target)
>>> result.success, bool(result.position_error < 1e-6)
(True, True)
>>> np.round(result.tensions, 2).tolist()   # the least-tension pair: 3 N and 1 N
[3.0, 1.0, 0.0]
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.catheter import Catheter
from ..design.units import DEG, MM
from ..models.base import Actuation, Model, ModelInputError, Shape
from . import _ik_engine as E
from ._ik_engine import BATCH_MODELS

__all__ = ["BATCH_MODELS", "IKResult", "default_max_tensions", "solve", "track"]


# --- the result --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class IKResult:
    """The tensions that reach a tip target, and the forward check of them.

    Attributes
    ----------
    success : bool
        The forward solve of ``tensions`` (through the plausibility gate) converged and puts the
        tip within ``tolerance`` of the target (and its tangent within ``direction_tolerance``).
    tensions : ndarray, shape (n_wires,)
        N, each in [0, max tension].
    displacements : ndarray, shape (n_wires,)
        Pull at each puller for these tensions, m (stretch included), from the forward solve.
    position : ndarray, shape (3,)
        Tip position the forward solve gives, m, base frame.
    direction : ndarray, shape (3,)
        Tip tangent (unit vector) the forward solve gives.
    position_error : float
        Distance from the target, m.
    direction_error : float
        Angle between the tip tangent and the target direction, rad (0 when no direction was
        asked for).
    iterations : int
        Levenberg-Marquardt iterations (steps tried), over all starts.
    evaluations : int
        Forward solves, the final check included.
    searches : int
        Starting points tried (1 unless the first ended short of the target).
    reason : str
        'converged', or why not (the closest reachable tip for an unreachable target).
    solve_time : float
        s.
    tolerance, direction_tolerance : float
        m and rad, as asked.
    shape : Shape or None
        The forward solution at ``tensions`` (computed on first access where the solve did not
        need it; None when that solve raised).
    """

    success: bool
    tensions: NDArray[np.float64]
    displacements: NDArray[np.float64]
    position: NDArray[np.float64]
    direction: NDArray[np.float64]
    position_error: float
    direction_error: float
    iterations: int
    evaluations: int
    searches: int
    reason: str
    solve_time: float
    tolerance: float
    direction_tolerance: float
    _shape: Any = field(default=None, repr=False)
    _state: Any = field(default=None, repr=False)

    @property
    def shape(self) -> Shape | None:
        value = self._shape
        if callable(value):
            value = value()
            object.__setattr__(self, "_shape", value)
        return value

    def __repr__(self) -> str:
        return (f"IKResult(success={self.success}, tensions_n={np.round(self.tensions, 6).tolist()}, "
                f"position_error_mm={self.position_error / MM:.3g}, "
                f"direction_error_deg={self.direction_error / DEG:.3g}, iterations={self.iterations}, "
                f"evaluations={self.evaluations}, reason={self.reason!r})")

    __str__ = __repr__

    def as_dict(self) -> dict[str, Any]:
        """The JSON contract of ``activecath ik --json`` (edge units in the keys; a value that
        does not exist, such as the error of a failed forward check, is None)."""
        return {
            "success": bool(self.success),
            "wire_tensions_n": _listed(self.tensions),
            "wire_displacements_mm": _listed(self.displacements / MM),
            "tip_position_mm": _listed(self.position / MM),
            "tip_direction": _listed(self.direction),
            "position_error_mm": _number(self.position_error / MM),
            "direction_error_deg": _number(self.direction_error / DEG),
            "iterations": int(self.iterations),
            "evaluations": int(self.evaluations),
            "searches": int(self.searches),
            "solve_time_ms": self.solve_time * 1e3,
            "reason": self.reason,
        }


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _listed(values: NDArray[np.float64]) -> list[float | None]:
    return [_number(float(v)) for v in values]


# --- inputs ------------------------------------------------------------------------------------
def default_max_tensions(catheter: Catheter) -> NDArray[np.float64]:
    """Upper tension bound of each wire when none is given, N.

    The design's ``max_tension_n`` where it sets one; otherwise the tension that alone bends
    the catheter up to the wire's end disk by 180 deg under the linear beam law
    (``180 * catheter.tension_per_degree``), a bend past which every model warns.
    """
    limits = 180.0 * np.asarray(catheter.tension_per_degree, dtype=float)
    for i, wire in enumerate(catheter.wires):
        if wire.max_tension is not None:
            limits[i] = wire.max_tension
    return limits


def _upper_bounds(catheter: Catheter, max_tension: ArrayLike | None) -> NDArray[np.float64]:
    n = catheter.wire_count
    if max_tension is None:
        return default_max_tensions(catheter)
    arr = np.asarray(max_tension, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ModelInputError(f"ik: max_tension must be one number or {n} numbers, each finite and > 0 N, "
                              f"got {max_tension!r}")
    design = np.array([np.inf if w.max_tension is None else w.max_tension for w in catheter.wires])
    over = np.flatnonzero(arr > design * (1 + 1e-12))
    if over.size:  # a request above the design's own limit is refused, never quietly lowered
        i = int(over[0])
        raise ModelInputError(
            f"max_tension {arr[i]:g} N for wire {i + 1} is above its max_tension_n {design[i]:g} N in design "
            f"{catheter.name!r}; give at most {design[i]:g} N (or raise max_tension_n in the design file)")
    return arr


def _unit_directions(value: ArrayLike, count: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (3,):
        arr = np.broadcast_to(arr, (count, 3))
    if arr.shape != (count, 3) or not np.all(np.isfinite(arr)):
        raise ModelInputError(f"ik: direction must be 3 finite numbers per target, got shape {np.shape(value)}")
    norm = np.linalg.norm(arr, axis=1)
    if np.any(norm <= 0):
        raise ModelInputError("ik: direction must not be the zero vector")
    return arr / norm[:, None]


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ModelInputError(f"ik: {name} must be a finite number > 0, got {value!r}")
    return float(value)


# --- results -----------------------------------------------------------------------------------
def _lazy_shape(model: Model, tensions: NDArray[np.float64]) -> Callable[[], Shape | None]:
    def make() -> Shape | None:
        return E.checked_solve(model, Actuation(tensions=tensions), None)[0]

    return make


_WHY = {
    E.STATIONARY: "target not reachable: the iteration stopped at the closest tip it found",
    E.STALLED: "target not reached",
    E.LIMIT: "iteration limit reached",
    E.FAILED: "target not reached",
}


def _result(task: E.Task, evaluator, out: E.Outcome, row: int, searches: int, iterations: int,
            start: float) -> IKResult:
    """IKResult of an outcome for target ``row``, judged by the forward check."""
    model, n = task.model, task.n
    p = out.point
    tau = np.clip(p.x * task.tension_scale, 0.0, task.upper * task.tension_scale)
    check = p.ev.checks[0]
    common = {"tensions": tau, "iterations": iterations, "searches": searches, "tolerance": task.settings.tolerance,
              "direction_tolerance": task.settings.direction_tolerance}
    if evaluator.batched:
        displacements, converged, why = check
        position, z = p.ev.positions[0], p.ev.directions[0]
        shape: Any = _lazy_shape(model, tau)
        state = None
        forward_ok = bool(converged) and not why
    else:
        if check is None:
            check = E.checked_solve(model, Actuation(tensions=tau), p.state)
            evaluator.count += 1
        shape, why = check
        state = shape if shape is not None else p.state
        if shape is None:
            return IKResult(success=False, displacements=np.full(n, np.nan), position=np.full(3, np.nan),
                            direction=np.full(3, np.nan), position_error=math.inf, direction_error=math.inf,
                            evaluations=evaluator.count, reason=f"the forward check failed: {why}",
                            solve_time=time.perf_counter() - start, _shape=None, _state=state, **common)
        displacements = shape.wire_displacements
        position, z = shape.tip_position, shape.tip_rotation[:, 2]
        forward_ok = not why
    pos_error, dir_error = (float(v[0]) for v in task.errors(position[None], z[None], np.array([row])))
    reached = bool(task.met(np.array([pos_error]), np.array([dir_error]))[0])
    if forward_ok and reached:
        reason = "converged"
    elif not forward_ok:
        reason = f"the forward solve of the result is not converged: {why}"
    else:
        reason = _miss_reason(task, out, tau, pos_error, dir_error)
    return IKResult(success=forward_ok and reached, displacements=np.asarray(displacements, float),
                    position=np.asarray(position, float), direction=np.asarray(z, float),
                    position_error=pos_error, direction_error=dir_error, evaluations=evaluator.count,
                    reason=reason, solve_time=time.perf_counter() - start, _shape=shape, _state=state, **common)


def _miss_reason(task: E.Task, out: E.Outcome, tau, pos_error: float, dir_error: float) -> str:
    text = f"{out.reason or _WHY.get(out.status, 'target not reached')}; the tip is {pos_error / MM:.4g} mm " \
           "from the target"
    if task.directions is not None:
        text += f" and its tangent {dir_error / DEG:.4g} deg off"
    upper = task.upper * task.tension_scale
    at_max = np.flatnonzero(tau >= upper * (1 - 1e-9))
    if at_max.size:
        text += ("; wire " + ", ".join(str(i + 1) for i in at_max) + " at its maximum tension ("
                 + ", ".join(f"{upper[i]:.4g} N" for i in at_max) + ")")
    if out.status == E.LIMIT:
        text += f"; after {task.settings.max_iterations} iterations"
    return text


# --- public API --------------------------------------------------------------------------------
def _prepare(model: Model, positions, directions, max_tension, tolerance, direction_tolerance,
             direction_weight, max_iterations, many: bool) -> E.Task:
    if not isinstance(model, Model):
        raise ModelInputError(f"ik: expected a model (activecath.get_model(...)), got {type(model).__name__}")
    if not model.capabilities.tension_control:
        raise ModelInputError(f"ik: model {model.name!r} does not take tension control, which ik needs")
    targets = _targets(positions, many)
    dirs = None if directions is None else _unit_directions(directions, len(targets))
    if not (isinstance(max_iterations, int) and not isinstance(max_iterations, bool) and max_iterations >= 1):
        raise ModelInputError(f"ik: max_iterations must be an integer >= 1, got {max_iterations!r}")
    settings = E.Settings(_positive("tolerance", tolerance), _positive("direction_tolerance", direction_tolerance),
                          _positive("direction_weight", direction_weight), max_iterations)
    return E.Task(model, _upper_bounds(model.catheter, max_tension), targets, dirs, settings)


def _initial(task: E.Task, initial: Any) -> tuple[NDArray[np.float64] | None, Any]:
    """Starting tensions (natural units) and warm-start state from ``initial``."""
    if initial is None:
        return None, None
    if isinstance(initial, IKResult):
        return initial.tensions / task.tension_scale, initial._state
    if isinstance(initial, Shape):
        return np.asarray(initial.wire_tensions, float) / task.tension_scale, initial
    arr = np.asarray(initial, dtype=float)
    if arr.shape != (task.n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ModelInputError(f"ik: initial must be an IKResult, a Shape or {task.n} tensions >= 0 N, "
                              f"got {initial!r}")
    return arr / task.tension_scale, None


def _evaluator(task: E.Task, method: str):
    if method not in ("auto", "sequential", "batch"):
        raise ModelInputError(f"ik: method must be 'auto', 'sequential' or 'batch', got {method!r}")
    if method == "batch" or (method == "auto" and task.model.name in BATCH_MODELS):
        return E.BatchEvaluator(task.model, task.tension_scale, task.upper * task.tension_scale)
    return E.TipEvaluator(task.model)


def _solve_row(task: E.Task, evaluator, row: int, x0, state, restarts: int, start: float,
               predictor: E.PathPredictor | None = None) -> IKResult:
    """One target: from ``x0`` (a warm start) if given; else, or where that falls short, from
    the cold starts (:func:`._ik_engine.cold_starts`) in turn until one succeeds; the best
    result is kept. ``predictor``: the path's (:class:`._ik_engine.PathPredictor`), for the
    warm start."""
    plan: list[tuple[Any, Any]] = [] if x0 is None else [(x0, state)]
    best: IKResult | None = None
    iterations = searches = 0
    cold: list[NDArray[np.float64]] | None = None
    while True:
        if searches < len(plan):
            x_start, st = plan[searches]
        else:
            if cold is None:
                cold = E.cold_starts(task, row, restarts + 1)
            k = searches - len(plan)
            if k >= len(cold):
                break
            x_start, st = cold[k], None
        searches += 1
        out = E.solve_target(task, evaluator, row, x_start, st, predictor if searches == 1 and plan else None)
        iterations += out.iterations
        result = _result(task, evaluator, out, row, searches, iterations, start)
        if best is None or result.success or result.position_error < best.position_error:
            best = result
        if best.success:
            break
    assert best is not None
    if not best.success and cold is not None:
        off = E.uncovered_direction(task, row)
        if off is not None:
            best = replace(best, reason=best.reason + (
                f"; the target lies beyond what the cold starts cover: none has its tip tangent within "
                f"{math.degrees(E.COVERED_ANGLE):.0f} deg of the target's (the "
                f"closest is {off / DEG:.1f} deg off; they cover section turns up to 180 deg): start from a "
                "shape near the target (initial=, or a path of targets leading there)"))
    return _finish(best, searches, iterations, evaluator.count, start)


def _finish(result: IKResult, searches: int, iterations: int, evaluations: int, start: float) -> IKResult:
    return replace(result, searches=searches, iterations=iterations, evaluations=evaluations,
                   solve_time=time.perf_counter() - start)


def solve(
    model: Model,
    position: ArrayLike,
    direction: ArrayLike | None = None,
    initial: Any = None,
    max_tension: ArrayLike | None = None,
    tolerance: float = 1e-6,
    *,
    direction_tolerance: float = 1e-5,
    direction_weight: float = 1.0,
    max_iterations: int = 50,
    restarts: int = 3,
    method: str = "auto",
) -> IKResult:
    """Tensions that put the tip of ``model`` at ``position`` (and its tangent along ``direction``).

    Parameters
    ----------
    model : Model
        Any registered model (``activecath.get_model(name, design)``).
    position : array_like, shape (3,)
        Target tip position, m, base frame.
    direction : array_like, shape (3,), optional
        Target tip tangent (any length; normalized).
    initial : IKResult, Shape or array_like (n_wires,), optional
        Start (and warm start) from a previous result, a shape or tensions (N); default a cold
        start.
    max_tension : float or array_like (n_wires,), optional
        Upper bound per wire, N; default :func:`default_max_tensions`. A bound above a wire's
        ``max_tension_n`` in the design is refused (ModelInputError), not lowered to it.
    tolerance : float
        Tip position tolerance, m (default 1 um).
    direction_tolerance : float
        Tip tangent tolerance, rad (when ``direction`` is given).
    direction_weight : float
        Weight of one radian of tangent error against one catheter length of position error,
        where both cannot be met.
    max_iterations : int
        Per start.
    restarts : int
        Extra cold starts tried while the previous ones end short of the target.
    method : {"auto", "sequential", "batch"}
        Jacobian path: ``model.solve_tip`` per iteration (sequential) or forward differences of
        ``model.solve_batch`` (batch); auto picks batch for :data:`BATCH_MODELS`.

    Returns
    -------
    IKResult

    Raises
    ------
    ModelInputError
        Bad input (named). A target that cannot be reached is not an error: ``success=False``.
    """
    start = time.perf_counter()
    task = _prepare(model, position, direction, max_tension, tolerance, direction_tolerance, direction_weight,
                    max_iterations, many=False)
    x0, state = _initial(task, initial)
    return _solve_row(task, _evaluator(task, method), 0, x0, state, _count("restarts", restarts), start)


def track(
    model: Model,
    positions: ArrayLike,
    directions: ArrayLike | None = None,
    *,
    initial: Any = None,
    max_tension: ArrayLike | None = None,
    tolerance: float = 1e-6,
    direction_tolerance: float = 1e-5,
    direction_weight: float = 1.0,
    max_iterations: int = 50,
    restarts: int = 3,
    method: str = "auto",
) -> list[IKResult]:
    """Follow a path of tip targets, each solve started from the previous result.

    Parameters
    ----------
    model : Model
    positions : array_like, shape (k, 3)
        Tip targets in order, m.
    directions : array_like, shape (k, 3) or (3,), optional
        Tip tangents per target (or one for all).
    initial : IKResult, Shape or array_like, optional
        Start of the first target (default cold).
    max_tension, tolerance, direction_tolerance, direction_weight, max_iterations, restarts, method
        As :func:`solve`; ``restarts`` applies where a warm start falls short and cold starts
        are tried.

    Returns
    -------
    list of IKResult
        One per target, in order; ``solve_time`` of each is its own.

    Notes
    -----
    A target whose warm start ends short of it is solved again from the cold starts, and the
    better result kept (so one unreachable target does not derail the rest of the path).

    Each target starts from the previous result's own forward solve and Jacobian (no solve is
    repeated), and its first step aims past the second-order miss the previous target's first
    step showed (:class:`._ik_engine.PathPredictor`): along a smooth path it then lands within
    the tolerance at once. That step is checked like any other; the least-tension rule and
    the tolerances are those of :func:`solve`.

    For the models of :data:`BATCH_MODELS` a path of at least ``2 * CHUNK`` targets is cut into
    chunks of consecutive targets (:data:`CHUNK` or more, at most :data:`MAX_CHUNKS` chunks)
    that are solved side by side, round by round
    (one vectorized batch of forward solves per iteration for all chunks): each target is
    warm-started from the previous one of its chunk, and the first of each chunk from the cold
    start; a target that this does not finish is solved on its own as above.
    """
    task = _prepare(model, positions, directions, max_tension, tolerance, direction_tolerance, direction_weight,
                    max_iterations, many=True)
    restarts = _count("restarts", restarts)
    evaluator = _evaluator(task, method)
    previous_x, previous_state = _initial(task, initial)
    if evaluator.batched and len(task.targets) >= 2 * CHUNK:
        return _track_chunks(task, evaluator, restarts, previous_x)
    results: list[IKResult] = []
    predictor = E.PathPredictor()
    for row in range(len(task.targets)):
        start = time.perf_counter()
        evaluator.count = 0
        result = _solve_row(task, evaluator, row, previous_x, previous_state, restarts, start, predictor)
        results.append(result)
        if np.all(np.isfinite(result.position)):  # the closest point found starts the next target
            previous_x, previous_state = result.tensions / task.tension_scale, result._state
    return results


#: Targets per chunk of a path solved side by side (models of :data:`BATCH_MODELS`): at
#: least CHUNK, and few enough chunks that at most MAX_CHUNKS targets start cold.
CHUNK = 32
MAX_CHUNKS = 128


def _track_chunks(task: E.Task, evaluator, restarts: int, x_first) -> list[IKResult]:
    """:func:`track` for a batch model: chunks in lockstep (see its Notes)."""
    from ._ik_batch import reach_rows

    K, T0 = len(task.targets), task.tension_scale
    chunk = max(CHUNK, -(-K // MAX_CHUNKS))
    heads = np.arange(0, K, chunk)
    lengths = np.minimum(chunk, K - heads)
    x_prev = np.array([E.cold_starts(task, int(h), 1)[0] for h in heads])
    if x_first is not None:
        x_prev[0] = x_first
    results: list[IKResult | None] = [None] * K
    upper = task.upper * T0
    s = task.settings
    for j in range(int(lengths.max())):
        t0 = time.perf_counter()
        alive = np.flatnonzero(lengths > j)
        rows = heads[alive] + j
        x, ev, done, its = reach_rows(task, evaluator, rows, x_prev[alive], s.max_iterations)
        tau = np.clip(x * T0, 0.0, upper)
        pos_error, dir_error = task.errors(ev.positions, ev.directions, rows)
        checked = [c if c is not None else (None, False, "x") for c in ev.checks]
        good = done & task.met(pos_error, dir_error) & np.array([c[1] and not c[2] for c in checked], dtype=bool)
        share = (time.perf_counter() - t0) / len(rows)
        positions, directions = ev.positions.copy(), ev.directions.copy()
        pe, de, its_list = pos_error.tolist(), dir_error.tolist(), its.tolist()
        for i, row in enumerate(rows.tolist()):
            if good[i]:
                results[row] = IKResult(
                    success=True, tensions=tau[i], displacements=np.asarray(checked[i][0], float),
                    position=positions[i], direction=directions[i], position_error=pe[i], direction_error=de[i],
                    iterations=its_list[i], evaluations=its_list[i] + 1, searches=1, reason="converged",
                    solve_time=share, tolerance=s.tolerance, direction_tolerance=s.direction_tolerance,
                    _shape=_lazy_shape(task.model, tau[i]), _state=None)
            else:  # the one-target iteration, warm from where the row got to
                start = time.perf_counter()
                evaluator.count = 0
                results[row] = _solve_row(task, evaluator, int(row), x[i], None, restarts, start)
        x_prev = x_prev.copy()
        x_prev[alive] = np.array([results[row].tensions for row in rows]) / T0
    return results  # type: ignore[return-value]


def _targets(positions: ArrayLike, many: bool) -> NDArray[np.float64]:
    arr = np.asarray(positions, dtype=float)
    want = "(k, 3)" if many else "(3,)"
    if (arr.ndim != 2 or arr.shape[1] != 3) if many else arr.shape != (3,):
        raise ModelInputError(f"ik: {'positions' if many else 'position'} must have shape {want} (m), "
                              f"got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelInputError(f"ik: {'positions' if many else 'position'} must be finite (m)")
    return arr if many else arr[None]


def _count(name: str, value: int) -> int:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        raise ModelInputError(f"ik: {name} must be an integer >= 0, got {value!r}")
    return value
