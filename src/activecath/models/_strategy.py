"""The one solve strategy: Newton, slack wires, load continuation, warm starts, error control.

A model says what its equations are (a :class:`Problem`); how to solve them is written here
once, for every iterative model:

- :func:`newton`: the damped Newton of :mod:`._newton` driven from Python;
- :func:`active_set`: which pull-controlled wires are taut (a wire cannot push);
- :func:`complementarity`: the same, every held wire at once (:mod:`._complementarity`);
- :func:`continuation`: the loads ramped from the unloaded catheter when a direct solve fails;
- :func:`run`: warm start, then cold start, then continuation — a warm start never does worse
  than a cold one;
- :func:`solve_controlled`: error control over the problem's resolution ladder (Richardson
  extrapolation of the tip pose between consecutive levels), refining only where the estimate
  asks for it, within a work :class:`Budget`;
- :func:`predict`: the sweep predictor (extrapolation through the last solves of a chain of
  warm starts).

Everything a solve touches lives in the objects it creates (a :class:`Problem` per solve, a
:class:`Budget`, the Newton workspace), never on the model, so one model serves many threads.

The problem's vectors
---------------------
A problem describes its state by one flat float vector ``g`` (a *guess*: e.g. the base moment,
every wire's tension, any local warm-start data). ``pack(g, taut)`` picks the Newton unknowns
for a set of taut pull-controlled wires; ``unpack(x, taut, aux)`` puts a solution back into a
guess. Because guesses are plain vectors, warm starts across resolution levels, taut sets and
load steps are vector arithmetic here, not model code.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _complementarity
from . import _newton as NK

__all__ = [
    "Budget",
    "NewtonResult",
    "Outcome",
    "Problem",
    "WarmState",
    "active_set",
    "complementarity",
    "continuation",
    "newton",
    "predict",
    "run",
    "solve_controlled",
]

_NO_J = np.zeros((0, 0))


class BudgetSpent(Exception):
    """Raised inside a solve when its work budget is used up."""


@dataclass(slots=True)
class Budget:
    """Work allowed for one solve, in the problem's units (about one residual evaluation each).

    :meth:`share` gives an attempt a part of what is left, so that a failing first attempt
    (a warm start) cannot spend what the next one (a cold start) needs.
    """

    limit: float
    spent: float = 0.0
    parent: Budget | None = None

    def charge(self, units: float) -> None:
        self.spent += units
        if self.parent is not None:
            self.parent.charge(units)
        if self.spent > self.limit:
            raise BudgetSpent

    def share(self, fraction: float) -> Budget:
        return Budget(limit=fraction * max(self.limit - self.spent, 0.0), parent=self)

    @property
    def exhausted(self) -> bool:
        return self.spent >= self.limit or (self.parent is not None and self.parent.exhausted)


class Problem(ABC):
    """What a model supplies to the strategy: one load case at one resolution level.

    Attributes
    ----------
    tolerance : float
        Newton tolerance on the residual max-norm (the model's documented units, N).
    held : ndarray of bool, shape (n_wires,)
        Pull-controlled wires (the ones whose slack/taut state the active set decides).
    pull_scale : ndarray, shape (n_wires,)
        N per m: converts a pull error of a held wire into the residual's units.
    free_jacobian : bool
        The Jacobian comes with every evaluation at no extra cost (plain Newton, no Broyden).
    level : int
        Resolution level (0 = coarsest); :meth:`at_level` gives the same case at another.
    """

    tolerance: float
    held: NDArray[np.bool_]
    pull_scale: NDArray[np.float64]
    level: int = 0
    max_level: int = 0
    free_jacobian: bool = False
    #: the Jacobian costs many residuals: Broyden's update from the first step (:mod:`._newton`)
    costly_jacobian: bool = False
    #: Newton iterations per solve of one taut set
    max_iterations: int = 30
    #: ``"active_set"`` (taut/slack rounds) or ``"complementarity"`` (every held wire at once,
    #: where a taut set can cycle: antagonistic wires pulled together)
    slack_rule: str = "active_set"

    @abstractmethod
    def cold_guess(self, scale: float) -> NDArray[np.float64]:
        """A first guess without history for the loads times ``scale``."""

    @abstractmethod
    def pack(self, g: NDArray[np.float64], taut: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Newton unknowns from a guess, for this set of taut held wires."""

    @abstractmethod
    def unpack(self, x: NDArray[np.float64], taut: NDArray[np.bool_], g: NDArray[np.float64],
               aux: Any) -> NDArray[np.float64]:
        """The guess that a solution ``x`` (evaluated with ``aux``) stands for; ``g`` its start."""

    @abstractmethod
    def evaluate(self, x: NDArray[np.float64], g: NDArray[np.float64], taut: NDArray[np.bool_],
                 scale: float, want_jacobian: bool) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, Any]:
        """Residual, its Jacobian (if asked) and whatever the model keeps of this evaluation."""

    @abstractmethod
    def tensions(self, g: NDArray[np.float64], taut: NDArray[np.bool_], scale: float) -> NDArray[np.float64]:
        """Every wire's tension (N) in a guess (held slack wires: 0)."""

    @abstractmethod
    def pull_miss(self, aux: Any, g: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
        """Commanded pull minus what the wire's path and stretch give, m, per wire (held only)."""

    def cost(self, want_jacobian: bool, unknowns: int) -> float:
        """Work of one evaluation in budget units (default 1; with a Jacobian, more)."""
        return 1.0 + (0.25 * unknowns if want_jacobian else 0.0)

    def at_level(self, level: int) -> Problem:
        """This load case at another resolution level (models without levels: itself)."""
        return self

    def tip_pose(self, aux: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tip position (3,) and rotation (3, 3) of an evaluation (for error control)."""
        raise NotImplementedError
    def begin(self, g: NDArray[np.float64]) -> None:
        """A Newton solve starts from the guess ``g`` (default: nothing kept between solves)."""
        return None

    def accept(self, aux: Any) -> None:
        """An evaluation became Newton's current iterate (default: nothing kept)."""
        return None

    def jacobian_at(self, x, g, taut, scale: float, aux: Any) -> NDArray[np.float64] | None:
        """The Jacobian at a point already evaluated (``aux``); default: evaluate it again."""
        return self.evaluate(x, g, taut, scale, True)[1]

    def set_tensions(self, g: NDArray[np.float64], wires: NDArray[np.bool_],
                     values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The guess ``g`` with the tensions of ``wires`` set to ``values`` (default: unchanged)."""
        return g

    def tension_slots(self, taut: NDArray[np.bool_]) -> NDArray[np.int64]:
        """Indices in the unknowns (and residual rows) of the taut held wires' tensions; that row
        is ``pull_scale * (achieved - commanded pull)`` (for ``slack_rule = "complementarity"``)."""
        raise NotImplementedError

    def retension_guess(self, miss: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tension to start a slack wire that must become taut again: the linear-beam tension
        for the missing pull (starting from zero, Newton can land on a pushing root)."""
        return self.pull_scale * np.maximum(miss, 0.0)


# --- Newton ----------------------------------------------------------------------------------
@dataclass(slots=True)
class NewtonResult:
    x: NDArray[np.float64]
    converged: bool
    iterations: int
    residual: float
    jacobian: NDArray[np.float64]
    aux: Any
    evaluations: int
    jacobians: int


def newton(
    evaluate: Callable[[NDArray[np.float64], bool], tuple[NDArray[np.float64], Any, Any]],
    x0: NDArray[np.float64],
    *,
    tolerance: float,
    max_iterations: int,
    J0: NDArray[np.float64] | None = None,
    near: bool = False,
    budget: Budget | None = None,
    cost: Callable[[bool], float] | None = None,
    on_accept: Callable[[Any], None] | None = None,
    free_jacobian: bool = False,
    costly_jacobian: bool = False,
) -> NewtonResult:
    """Damped Newton on ``evaluate(x, want_jacobian) -> (r, J or None, aux)`` (:mod:`._newton`).

    ``aux`` of the accepted iterate comes back with the result. ``J0`` with ``near``: start from
    a neighbouring Jacobian (a warm start). The budget is charged ``cost(want_jacobian)`` per
    evaluation and may raise :class:`BudgetSpent`. ``on_accept(aux)`` is told of every
    evaluation that becomes the current iterate.
    """
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    n = x0.shape[0]
    x, xt, dx, r, J, fs, ist = NK.new_workspace(n)
    J0a = _NO_J if J0 is None or J0.shape != (n, n) else np.ascontiguousarray(J0)
    want = NK.begin(x0, J0a, near, tolerance, max_iterations, x, xt, dx, r, J, fs, ist, free_jacobian,
                    costly_jacobian)
    aux = None
    dummy = np.zeros((n, n))
    while True:
        if budget is not None:
            budget.charge(cost(want) if cost is not None else 1.0)
        rt, Jt, at = evaluate(xt.copy(), want)
        code = NK.feed(np.ascontiguousarray(rt, dtype=np.float64), dummy if Jt is None else Jt,
                       x, xt, dx, r, J, fs, ist)
        if ist[NK.I_ACCEPTED]:
            aux = at
            if on_accept is not None:
                on_accept(at)
        if code != NK.EVALUATE:
            break
        want = bool(ist[NK.I_SENS])
    return NewtonResult(x=x.copy(), converged=code == NK.CONVERGED, iterations=int(ist[NK.I_ITERATIONS]),
                        residual=float(fs[NK.F_NORM]), jacobian=J.copy(), aux=aux,
                        evaluations=int(ist[NK.I_EVALUATIONS]), jacobians=int(ist[NK.I_JACOBIANS]))


# --- one load case --------------------------------------------------------------------------
@dataclass(slots=True)
class Outcome:
    """Where a solve of one problem ended (converged or not) and what it took."""

    ok: bool
    reason: str
    problem: Problem
    g: NDArray[np.float64]
    taut: NDArray[np.bool_]
    x: NDArray[np.float64]
    aux: Any
    jacobian: NDArray[np.float64]
    residual: float
    iterations: int = 0
    evaluations: int = 0
    continuation_steps: int = 0
    active_rounds: int = 0
    tried: list[str] = field(default_factory=list)
    jacobians: int = 0


def _solve_set(problem: Problem, g, taut, scale, J0, near, budget) -> tuple[NewtonResult, NDArray[np.float64]]:
    x0 = problem.pack(g, taut)
    problem.begin(g)
    result = newton(
        lambda x, want: problem.evaluate(x, g, taut, scale, want), x0,
        tolerance=problem.tolerance, max_iterations=problem.max_iterations, J0=J0, near=near,
        budget=budget, cost=lambda want: problem.cost(want, len(x0)),
        on_accept=problem.accept, free_jacobian=problem.free_jacobian,
        costly_jacobian=problem.costly_jacobian,
    )
    g_out = problem.unpack(result.x, taut, g, result.aux) if result.aux is not None else g
    return result, g_out


def active_set(problem: Problem, g, taut, *, scale: float = 1.0, J0=None, near: bool = False,
               budget: Budget | None = None) -> Outcome:
    """Newton with the set of taut pull-controlled wires decided on the way.

    Rules (one set of them for every model): a taut held wire whose tension comes out below
    ``-tolerance`` goes slack, the most negative first; a slack held wire whose path leaves
    more than ``tolerance / pull_scale`` of its pull unmet is taut again, restarted at the
    linear-beam tension for the missing pull. A set seen before means it cycles (several
    equilibria): reported as a failure, for :func:`continuation` to follow the loading path.
    """
    if problem.slack_rule == "complementarity":
        return complementarity(problem, g, scale=scale, J0=J0, near=near, budget=budget)
    held = problem.held
    taut = np.array(taut, dtype=bool) & held
    seen: set[bytes] = set()
    iterations = evaluations = rounds = jacobians = 0
    last: NewtonResult | None = None
    while True:
        key = taut.tobytes()
        if key in seen:
            return Outcome(False, "the set of slack wires cycles (several equilibria)", problem, g, taut,
                           last.x, last.aux, last.jacobian, last.residual, iterations, evaluations, 0, rounds,
                           jacobians=jacobians)
        seen.add(key)
        rounds += 1
        result, g_new = _solve_set(problem, g, taut, scale, J0, near, budget)
        iterations += result.iterations
        evaluations += result.evaluations
        jacobians += result.jacobians
        last = result
        if not result.converged:
            if np.count_nonzero(taut) >= 2:
                # several held wires whose pulls cannot all be met (an inconsistent set makes the
                # system singular): the least tensioned one goes slack, and the set is tried again
                tau = problem.tensions(g_new, taut, scale)
                tau = np.where(np.isfinite(tau), tau, np.inf)
                worst = int(np.argmin(np.where(taut, tau, np.inf)))
                taut = taut.copy()
                taut[worst] = False
                J0, near = None, False
                continue
            why = "Newton did not meet the tolerance" if math.isfinite(result.residual) else \
                "the residual became non-finite (the iteration diverged)"
            return Outcome(False, why, problem, g_new, taut, result.x, result.aux, result.jacobian,
                           result.residual, iterations, evaluations, 0, rounds, jacobians=jacobians)
        g = g_new
        if not np.any(held):
            break
        tau = problem.tensions(g, taut, scale)
        negative = taut & (tau < -problem.tolerance)
        if np.any(negative):
            worst = int(np.argmin(np.where(negative, tau, np.inf)))
            taut = taut.copy()
            taut[worst] = False
            J0, near = None, False
            continue
        miss = problem.pull_miss(result.aux, g, scale)
        needs = held & ~taut & (miss > problem.tolerance / problem.pull_scale)
        if np.any(needs):
            taut = taut | needs
            g = problem.set_tensions(g, needs, problem.retension_guess(miss))
            J0, near = None, False
            continue
        break
    return Outcome(True, "converged", problem, g, taut, last.x, last.aux, last.jacobian, last.residual,
                   iterations, evaluations, 0, rounds, jacobians=jacobians)


def complementarity(problem: Problem, g, *, scale: float = 1.0, J0=None, near: bool = False,
                    budget: Budget | None = None) -> Outcome:
    """Every held wire taut or slack at once (:func:`._complementarity.solve`; no ``J0``/``near``)."""
    r = _complementarity.solve(problem, g, scale, budget)
    return Outcome(r.ok, "converged" if r.ok else r.reason, problem, r.g, r.taut, r.x, r.aux,
                   _NO_J if r.jacobian is None else r.jacobian, r.residual, r.iterations, r.evaluations, 0, 1,
                   jacobians=r.jacobians)


def continuation(problem: Problem, *, budget: Budget | None = None, max_steps: int = 64,
                 start_taut: NDArray[np.bool_] | None = None) -> Outcome:
    """Ramp every load (tensions, pulls, tip loads, gravity) from zero, the slack set decided
    at every step: the equilibrium the loading path reaches (adaptive steps, doubled after a
    success, halved after a failure)."""
    lam, step, steps = 0.0, 0.25, 0
    taut = problem.held.copy() if start_taut is None else start_taut.copy()
    g = problem.cold_guess(0.0)
    base = active_set(problem, g, taut, scale=0.0, budget=budget)
    if not base.ok:
        base.reason = f"load ramp could not start: {base.reason}"
        return base
    good = base
    last = base
    evaluations, iterations, jacobians = base.evaluations, base.iterations, base.jacobians
    while lam < 1.0 and steps < max_steps:
        target = min(1.0, lam + step)
        trial = active_set(problem, good.g, good.taut, scale=target, J0=good.jacobian, near=True, budget=budget)
        steps += 1
        evaluations += trial.evaluations
        iterations += trial.iterations
        jacobians += trial.jacobians
        last = trial
        if trial.ok:
            lam, good = target, trial
            step = min(2.0 * step, 1.0)
        else:
            step *= 0.5
            if step < 1e-4:
                break
    out = good if lam >= 1.0 else last
    out.continuation_steps = steps
    out.evaluations, out.iterations, out.jacobians = evaluations, iterations, jacobians
    if lam < 1.0:
        out.ok = False
        out.reason = f"load ramp stalled at {lam:.3g} of the load after {steps} steps ({last.reason})"
    return out


def _cold(problem: Problem, budget: Budget) -> Outcome:
    """A cold start: the problem's first guess, its held wires taut where the guess pulls them
    (all of them when it pulls none)."""
    g = problem.cold_guess(1.0)
    taut = problem.held & (problem.tensions(g, problem.held, 1.0) > 0)
    if np.any(problem.held) and not np.any(taut):
        taut = problem.held.copy()
    return active_set(problem, g, taut, budget=budget)


def run(problem: Problem, *, warm: tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64] | None] | None,
        budget: Budget, max_continuation_steps: int = 64, continuation_allowed: bool = True,
        warm_label: str = "warm start") -> Outcome:
    """Solve one problem: from the warm start (if any), else — or if it fails — cold, then by
    continuation. The reason of a failure lists every attempt."""
    tried: list[str] = []
    total_eval = total_it = total_jac = total_cont = 0
    best: Outcome | None = None
    attempts: list[tuple[str, Callable[[], Outcome]]] = []
    if warm is not None:
        g0, taut0, J0 = warm
        attempts.append((warm_label, lambda: active_set(problem, g0, taut0, J0=J0, near=J0 is not None,
                                                        budget=budget.share(0.25))))
    attempts.append(("cold start", lambda: _cold(problem, budget.share(0.4))))
    if continuation_allowed:
        attempts.append(("load ramp", lambda: continuation(problem, budget=budget, max_steps=max_continuation_steps)))
    for label, attempt in attempts:
        try:
            out = attempt()
        except BudgetSpent:
            tried.append(f"{label}: work budget spent")
            if budget.exhausted:
                break
            continue
        total_eval += out.evaluations
        total_it += out.iterations
        total_jac += out.jacobians
        total_cont += out.continuation_steps
        if out.ok:
            out.tried = tried + [label]
            out.evaluations, out.iterations, out.jacobians = total_eval, total_it, total_jac
            out.continuation_steps = total_cont
            return out
        tried.append(f"{label}: {out.reason}")
        # report the attempt that got closest (a finite iterate over a diverged one)
        if best is None or (math.isfinite(out.residual) and not out.residual >= best.residual):
            best = out
    if best is None:
        g = problem.cold_guess(1.0)
        best = Outcome(False, "", problem, g, problem.held.copy(), problem.pack(g, problem.held),
                       None, _NO_J, math.inf)
    best.ok = False
    best.reason = "; ".join(tried)
    best.tried = tried
    best.evaluations, best.iterations, best.jacobians = total_eval, total_it, total_jac
    best.continuation_steps = total_cont
    return best


# --- error control -------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class WarmState:
    """What one solve leaves for the next (``Shape.state`` of the iterative models).

    ``levels[k] = (g, taut, J)`` per resolution level solved; ``history`` up to three
    ``(loads, g_fine)`` pairs along a chain of warm starts (the sweep predictor's points);
    ``fine`` the level the reported shape comes from.
    """

    levels: dict[int, tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]]
    fine: int
    loads: NDArray[np.float64]
    history: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def fine_guess(self) -> NDArray[np.float64]:
        """The guess vector of the level the reported result comes from."""
        return self.levels[self.fine][0]


@dataclass(slots=True)
class Controlled:
    """A solve with error control: the reported (finest) outcome and the estimate."""

    outcome: Outcome
    error_estimate: float  # m (tip position) + L * rad (tip rotation), Richardson
    levels_solved: int
    reason: str
    evaluations: int
    iterations: int
    continuation_steps: int
    warm_used: bool
    jacobians: int = 0
    per_level: list[tuple[int, int, int]] = field(default_factory=list)  # (level, iterations, evaluations)


def _pose_difference(pa, Ra, pb, Rb, length: float) -> float:
    """|pa - pb| + length * |Ra - Rb|_F / sqrt(2): the second term is the rotation angle between
    the frames for small angles, computed without an arccos (which loses half the digits near
    zero angle) and counting any departure from orthonormality of the integrated frames too."""
    return float(np.linalg.norm(pa - pb)) + length * float(np.linalg.norm(Ra - Rb)) / math.sqrt(2.0)


def solve_controlled(coarse: Problem, *, warm: WarmState | None, budget: Budget, error_control: bool = True,
                     **kw) -> tuple[Controlled, WarmState | None]:
    """Error-controlled solve (:func:`_solve_levels`).

    A warm-started solve gets 40 % of the budget; if it fails, the solve is done again from a
    cold start with a whole budget of its own, so a warm start never does worse than a cold one
    (at most 1.4 budgets of work in all), and the reason then names both.
    """
    if not error_control:
        return _solve_fixed_level(coarse.at_level(1), warm=warm, budget=budget, **kw)
    if warm is None:
        return _solve_levels(coarse, warm=None, budget=budget, **kw)
    first, state = _solve_levels(coarse, warm=warm, budget=Budget(0.4 * budget.limit), **kw)
    if first.outcome.ok:
        return first, state
    second, state2 = _solve_levels(coarse, warm=None, budget=Budget(budget.limit), **kw)
    second.evaluations += first.evaluations
    second.iterations += first.iterations
    second.jacobians += first.jacobians
    second.warm_used = True
    if not second.outcome.ok:
        second.outcome.reason = f"from the warm start: {first.outcome.reason}; cold: {second.outcome.reason}"
        second.reason = second.outcome.reason
    return second, state2


def _solve_fixed_level(problem: Problem, *, warm: WarmState | None, budget: Budget, loads, pose_tolerance,
                       length, order=4, max_continuation_steps=64,
                       continuation_allowed=True) -> tuple[Controlled, WarmState | None]:
    """One resolution level, no error estimate (``error_control=False``: the nominal
    discretization is trusted; the plausibility gate still applies)."""
    level = problem.level
    start = None
    if warm is not None and warm.levels:
        nearest = min(warm.levels, key=lambda k: abs(k - level))
        g, taut, J = warm.levels[nearest]
        start = (g, taut, J if nearest == level else None)
    out = run(problem, warm=start, budget=budget, max_continuation_steps=max_continuation_steps,
              continuation_allowed=continuation_allowed)
    state = None
    if out.ok:
        state = WarmState(levels={level: (out.g, out.taut, out.jacobian)}, fine=level,
                          loads=np.array(loads, dtype=np.float64))
    return Controlled(out, math.nan, 1, "" if out.ok else out.reason, out.evaluations, out.iterations,
                      out.continuation_steps, warm is not None, out.jacobians,
                      [(level, out.iterations, out.evaluations)]), state


def _solve_levels(
    coarse: Problem,
    *,
    warm: WarmState | None,
    loads: NDArray[np.float64],
    budget: Budget,
    pose_tolerance: float,
    length: float,
    order: int = 4,
    max_continuation_steps: int = 64,
    continuation_allowed: bool = True,
) -> tuple[Controlled, WarmState | None]:
    """Error-controlled solve over the problem's resolution levels (``coarse`` is level 0).

    The lowest level that solves (level 0, or 1 if 0 does not: a coarse level may be unstable
    where a finer one is not) is solved first — warm from the previous state if there is one,
    else cold, else by continuation — then the next level from it (its Jacobian, and warm, the
    previous solve's offset between the two levels). The tip poses of consecutive levels give
    the Richardson estimate of the finer one's discretization error,
    ``(|p_k - p_(k-1)| + L |R_k - R_(k-1)|_F / sqrt(2)) / (2^order - 1)``. While it exceeds
    ``pose_tolerance`` the next level is solved, up to ``max_level`` and the budget. The
    reported result is the finest level solved; it is converged only when the estimate is
    within the tolerance, and the reason says otherwise what was tried.
    """
    total = {"eval": 0, "it": 0, "cont": 0, "jac": 0}
    per_level: list[tuple[int, int, int]] = []
    g_pred = predict(warm, loads) if warm is not None and warm.history else None

    def start_for(level: int, below: Outcome | None):
        if warm is not None and level not in warm.levels and below is None and warm.levels:
            # a state from another resolution (or another model): its vector, no Jacobian
            nearest = min(warm.levels, key=lambda k: abs(k - level))
            g, taut, _ = warm.levels[nearest]
            if g_pred is not None and nearest == warm.fine:
                g = g_pred
            return (g, taut, None)
        if warm is not None and level in warm.levels:
            g_old, taut, J = warm.levels[level]
            if below is not None and (level - 1) in warm.levels:
                g = g_old + (below.g - warm.levels[level - 1][0])  # this solve's move one level down
            elif g_pred is not None and warm.fine in warm.levels:
                g = g_old + (g_pred - warm.levels[warm.fine][0])  # the sweep predictor's move
            else:
                g = g_old
            return (g, taut, J)
        if below is not None:
            return (below.g, below.taut, below.jacobian)
        return None

    def solve_level(level: int, below: Outcome | None) -> Outcome:
        label = "warm start" if warm is not None else f"start from level {level - 1}"
        out = run(coarse.at_level(level), warm=start_for(level, below), budget=budget,
                  max_continuation_steps=max_continuation_steps, continuation_allowed=continuation_allowed,
                  warm_label=label)
        total["eval"] += out.evaluations
        total["it"] += out.iterations
        total["cont"] += out.continuation_steps
        total["jac"] += out.jacobians
        per_level.append((level, out.iterations, out.evaluations))
        return out

    def result(out: Outcome, estimate: float, levels: dict, fine: int, reason: str):
        converged = out.ok and estimate <= pose_tolerance
        if not converged:
            out.ok = False
            out.reason = reason
        here, hist = np.array(loads, dtype=np.float64), ()
        if converged:
            hist = ((here, levels[fine][0]),)
            if warm is not None and warm.fine == fine:
                hist += warm.history[:2] if warm.history else ((warm.loads, warm.levels[fine][0]),)
        state = WarmState(levels=levels, fine=fine, loads=here, history=hist)
        return Controlled(out, estimate, len(levels), "" if converged else reason, total["eval"], total["it"],
                          total["cont"], warm is not None, total["jac"], per_level), (state if levels else None)

    base = 0
    try:
        prev = solve_level(0, None)
        if not prev.ok and coarse.max_level >= 2:
            first_reason = prev.reason
            base = 1
            prev = solve_level(1, None)
            if not prev.ok:
                prev.reason = f"level 0: {first_reason}; level 1: {prev.reason}"
    except BudgetSpent:
        g = coarse.cold_guess(1.0)
        out = Outcome(False, "work budget spent", coarse, g, coarse.held.copy(), coarse.pack(g, coarse.held),
                      None, _NO_J, math.inf)
        return result(out, math.inf, {}, 0, "work budget spent before any level solved")
    if not prev.ok:
        return result(prev, math.inf, {}, base, prev.reason)
    levels = {base: (prev.g, prev.taut, prev.jacobian)}
    level, estimate, why = base, math.inf, ""
    while level < coarse.max_level:
        try:
            out = solve_level(level + 1, prev)
        except BudgetSpent:
            why = f"work budget spent refining to level {level + 1}"
            break
        if not out.ok:
            why = f"level {level + 1}: {out.reason}"
            break
        if not np.array_equal(out.taut, prev.taut):
            # the two levels found different slack sets (a marginal wire): compare like with
            # like, the coarser level again from the finer solution and its set
            try:
                again = run(coarse.at_level(level), warm=(out.g, out.taut, None), budget=budget,
                            max_continuation_steps=0, continuation_allowed=False,
                            warm_label=f"start from level {level + 1}")
            except BudgetSpent:
                again = None
            if again is not None and again.ok and np.array_equal(again.taut, out.taut):
                prev = again
                levels[level] = (again.g, again.taut, again.jacobian)
        level += 1
        levels[level] = (out.g, out.taut, out.jacobian)
        pa, Ra = coarse.at_level(level - 1).tip_pose(prev.aux)
        pb, Rb = coarse.at_level(level).tip_pose(out.aux)
        estimate = _pose_difference(pa, Ra, pb, Rb, length) / (2.0**order - 1.0)
        prev = out
        if estimate <= pose_tolerance:
            break
    if estimate > pose_tolerance:
        why = why or f"the finest level ({level}) was reached"
        reason = (f"discretization error estimate {estimate:.3g} m exceeds the tolerance "
                  f"{pose_tolerance:.3g} m ({why})")
    else:
        reason = ""
    return result(prev, estimate, levels, level, reason)


def predict(warm: WarmState, loads: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Extrapolated fine-level guess for ``loads`` from a chain of warm starts (sweep predictor).

    The points are the history: the previous solve (loads p1) and at most two earlier ones of
    the same chain. When they and the new loads lie on one line in load space (a sweep), each
    gets a coordinate ``t = (p_i - p1).d / |d|^2`` along ``d = p1 - p2``, and the guess is
    extrapolated to the new ``t`` by the Lagrange polynomial through them (quadratic with three
    points, linear with two). Otherwise, or when the new point is farther than two spacings, it
    returns None (the caller starts from the previous solution). Only the starting point
    changes: Newton still runs to the same tolerance.
    """
    hist = warm.history
    if len(hist) < 2:
        return None
    (p1, g1), (p2, g2) = hist[0], hist[1]
    if p1.shape != loads.shape or p2.shape != loads.shape or g1.shape != g2.shape:
        return None
    d = p1 - p2
    dd = float(d @ d)
    if dd == 0.0:
        return None
    e = loads - p1
    ee = float(e @ e)
    t = float(d @ e) / dd
    if ee - t * t * dd > 1e-10 * ee or abs(t) > 2.0:
        return None
    if len(hist) > 2 and hist[2][0].shape == loads.shape and hist[2][1].shape == g1.shape:
        p3, g3 = hist[2]
        e3 = p3 - p1
        tc = float(d @ e3) / dd
        off = float(e3 @ e3) - tc * tc * dd
        if off <= 1e-10 * tc * tc * dd and -4.0 <= tc <= -1.5:
            w1 = (t + 1.0) * (t - tc) / (-tc)
            w2 = t * (t - tc) / (1.0 + tc)
            w3 = t * (t + 1.0) / (tc * (tc + 1.0))
            return w1 * g1 + w2 * g2 + w3 * g3
    return g1 + t * (g1 - g2)
