"""Inverse kinematics that works on any model: what must be pulled to reach a target.

Three questions, each answered by forward solves of the given model (so the answer is that
model's, not the constant-curvature approximation's), warm-started from one another:

- :func:`inverse` — per-section bends (configuration space, :class:`BendTarget`). Uses the
  model's closed-form ``inverse_bend`` where it has one, otherwise a bounded least-squares
  solve on the tensions of the wires the constant-curvature inverse selects (one wire, or the
  two that span the target direction, per section).
- :func:`tension_for_tip_angle` — the paper's procedure: one wire, the tip bending angle
  (tip relative to base) as target; the wire's tension walked up its path by continuation
  (:func:`walk_to_tip_angle`, shared with ``activecath compare``), so that a coiled shape whose
  tip merely reads the target angle is never taken for the answer.
- :func:`inverse_tip_position` — a tip position (task space): :func:`activecath.kinematics.ik.solve`
  (least tension within the bounds) as an :class:`InverseSolution`.

Every result is an :class:`~activecath.models.base.InverseSolution` whose ``success`` comes from
the forward check, never from the optimizer's own say-so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, least_squares

from ..design.geometry import bend_from_rotation, bend_vector
from ..design.units import DEG
from ..models.base import (
    Actuation,
    BendTarget,
    ConvergenceError,
    InverseSolution,
    Model,
    ModelInputError,
    Shape,
)

__all__ = [
    "CONTINUATION_STEP",
    "PathPoint",
    "TipAngleWalk",
    "inverse",
    "inverse_tip_position",
    "path_start",
    "tension_for_tip_angle",
    "walk_to_tip_angle",
]


def _cc_model(model: Model) -> Model:
    from ..models.constant_curvature import ConstantCurvatureModel

    if isinstance(model, ConstantCurvatureModel):
        return model
    return ConstantCurvatureModel(model.catheter)


def _tensions(n_wires: int, wires: NDArray[np.int64], values: NDArray[np.float64]) -> NDArray[np.float64]:
    tau = np.zeros(n_wires)
    tau[wires] = np.maximum(values, 0.0)
    return tau


class _Forward:
    """Forward solves with warm start and a memory of the last good shape."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.last: Shape | None = None
        self.calls = 0

    def __call__(self, tensions: NDArray[np.float64]) -> Shape:
        self.calls += 1
        shape = self.model.solve(
            Actuation(tensions=tensions), initial_guess=self.last, on_failure="flag"
        )
        if shape.info.converged:
            self.last = shape
        return shape


def _target_error(shape: Shape, targets: Sequence[BendTarget]) -> NDArray[np.float64]:
    """Bend-vector error per target, rad (section None = tip relative to base)."""
    errors = []
    for t in targets:
        if t.section is None:
            theta, beta = bend_from_rotation(shape.tip_rotation)
        else:
            theta, beta = shape.bending_angles[t.section], shape.bending_directions[t.section]
        errors.append(bend_vector(theta, beta) - bend_vector(t.angle, t.direction))
    return np.concatenate(errors)


def inverse(
    model: Model,
    targets: BendTarget | Sequence[BendTarget],
    *,
    tolerance: float = 1e-7,
    numeric: bool = False,
    max_evaluations: int = 200,
) -> InverseSolution:
    """Actuation that bends each targeted section to its angle and direction.

    Parameters
    ----------
    model : Model
        Any registered model.
    targets : BendTarget or sequence of BendTarget
        ``section=None`` targets the tip bend relative to the base.
    tolerance : float
        Largest accepted bend-vector error, rad. The default (1e-7 rad, 0.04 um of tip motion
        on a 400 mm robot) sits above the forward solvers' own convergence noise, so that a
        model solved to its tolerance can pass.
    numeric : bool
        Use the numerical inverse even where the model has a closed form.
    max_evaluations : int
        Forward solves allowed to the numerical inverse.

    Returns
    -------
    InverseSolution
        ``success`` is the forward check of the result against ``tolerance``.
    """
    targets = [targets] if isinstance(targets, BendTarget) else list(targets)
    if not targets:
        raise ModelInputError("inverse: give at least one BendTarget")
    if not numeric:
        try:
            return model.inverse_bend(targets)
        except NotImplementedError:
            pass
    cc = _cc_model(model)
    guess = cc.inverse_bend(targets)
    wires = np.flatnonzero(guess.tensions > 0)  # empty for a straight target: nothing to pull
    forward = _Forward(model)
    n_w = model.catheter.wire_count
    scale = float(np.max(model.catheter.tension_per_degree)) / DEG  # N per rad

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        shape = forward(_tensions(n_w, wires, x * scale))
        if not shape.info.converged:
            return np.full(2 * len(targets), 10.0)
        return _target_error(shape, targets)

    x0 = guess.tensions[wires] / scale
    iterations = 0
    if wires.size:
        fit = least_squares(
            residual, x0, bounds=(0.0, np.inf), xtol=1e-14, ftol=1e-14, gtol=1e-14,
            max_nfev=max_evaluations, diff_step=1e-7,
        )
        tau = _tensions(n_w, wires, fit.x * scale)
        iterations = int(fit.nfev)
    else:
        tau = np.zeros(n_w)
    return _checked(model, tau, targets, tolerance, iterations, forward.last)


def _checked(
    model: Model,
    tau: NDArray[np.float64],
    targets: Sequence[BendTarget],
    tolerance: float,
    iterations: int,
    guess: Shape | None,
) -> InverseSolution:
    try:
        shape = model.solve(Actuation(tensions=tau), initial_guess=guess, on_failure="flag")
    except ConvergenceError as exc:
        return InverseSolution(
            success=False, tensions=tau, displacements=np.full_like(tau, np.nan), shape=exc.shape,
            iterations=iterations, residual=math.inf, tolerance=tolerance, reason=str(exc),
        )
    err = float(np.max(np.abs(_target_error(shape, targets)), initial=0.0))
    ok = shape.info.converged and err <= tolerance
    reason = "converged" if ok else (
        f"forward check misses the target by {err:.3g} rad (tolerance {tolerance:.3g})"
        if shape.info.converged else f"forward solve did not converge: {shape.info.message}"
    )
    return InverseSolution(
        success=ok, tensions=tau, displacements=shape.wire_displacements, shape=shape,
        iterations=iterations, residual=err, tolerance=tolerance, reason=reason,
    )


# --- one wire, one tip angle: the continuation path (the paper's procedure) -----------------
#: Largest tip turn one continuation step may aim for, rad. Small enough that a warm start
#: stays on the solution branch of the previous step; the paper's angles (5, 15, 30, ... deg)
#: then cost one or two steps each.
CONTINUATION_STEP = 15.0 * DEG

#: How often a continuation step is halved before the walk gives up.
MAX_HALVINGS = 10

#: Forward solves one walk may spend (continuation steps and the final root find).
MAX_FORWARD_SOLVES = 200

#: Default upper end of the walk: this many times the linear-beam-law tension of the target.
MAX_TENSION_FACTOR = 50.0


@dataclass(frozen=True, slots=True)
class PathPoint:
    """One verified point of the tension path of one pulled wire.

    Attributes
    ----------
    tension : float
        Tension of the pulled wire, N (the other wires at zero tension).
    angle : float
        Tip bending angle relative to the base, rad.
    shape : Shape or None
        The converged forward solution there (None for the unloaded, straight catheter).
    """

    tension: float
    angle: float
    shape: Shape | None


def path_start(wire: int, initial_guess: Shape | None, angle: float) -> PathPoint:
    """Where a walk toward ``angle`` starts: ``initial_guess`` if it converged, pulls only
    ``wire`` and lies below the target (e.g. the previous, smaller angle's answer), else the
    straight catheter at zero tension."""
    if initial_guess is not None and initial_guess.info.converged:
        tensions = np.nan_to_num(initial_guess.wire_tensions)
        theta = initial_guess.tip_bend[0]
        if np.all(np.delete(tensions, wire) == 0.0) and theta <= angle:
            return PathPoint(float(tensions[wire]), float(theta), initial_guess)
    return PathPoint(0.0, 0.0, None)


@dataclass(frozen=True, slots=True, kw_only=True)
class TipAngleWalk:
    """A wire's tension walked up to a tip angle: the shape found and how.

    Attributes
    ----------
    shape : Shape
        Forward solution at the found tension (a real solve at exactly that tension).
    tension : float
        N.
    residual : float
        ``|tip angle - target|``, rad.
    converged : bool
        The shape converged (plausibility gate included) and ``residual <= tolerance``.
    forward_solves : int
    note : str
        Why it is not converged (empty when it is).
    """

    shape: Shape
    tension: float
    residual: float
    converged: bool
    forward_solves: int
    note: str = ""


def walk_to_tip_angle(
    model: Model,
    wire: int,
    angle: float,
    *,
    tolerance: float,
    start: PathPoint | None = None,
    max_tension: float | None = None,
) -> TipAngleWalk:
    """Raise one wire's tension along its path until the tip bends by ``angle``.

    The one implementation behind :func:`tension_for_tip_angle` and the comparison study's
    search (:func:`activecath.studies.compare.drive_to_tip_angle`); see the Notes.

    Parameters
    ----------
    model : Model
    wire : int
        0-based index of the pulled wire (the others stay at zero tension). Not checked here.
    angle : float
        Target tip bending angle relative to the base, rad, in [0, pi). Not checked here.
    tolerance : float
        Allowed ``|tip angle - target|``, rad.
    start : PathPoint, optional
        A verified point below the target to walk on from (:func:`path_start`); default the
        straight catheter at zero tension.
    max_tension : float, optional
        Highest tension the walk may try, N; default :data:`MAX_TENSION_FACTOR` times the
        linear-beam-law tension of the target.

    Returns
    -------
    TipAngleWalk
        ``converged`` only for a verified answer; a shape at the target that misses the
        tolerance or the solver's own check comes back flagged, with the reason in ``note``.

    Raises
    ------
    ConvergenceError
        The path cannot be walked to the target (a step that fails however far it is halved,
        the tension cap, the work budget): there is no shape at the target to report. The
        message names the last verified angle and tension.

    Notes
    -----
    For a single pulled wire the tip angle rises continuously and monotonically with the
    tension, until the tip turns past 180 deg, where the reported angle (between the end
    tangents) starts to fall again. A root find from zero tension whose bracket grows by
    doubling can jump past that fold and land on a shape coiled once or several times whose
    tip *reads* the target angle: a false root (``tests/data/three_sections_12_wires.toml``,
    ``cosserat``, wire 9 at 150 deg: 115.6 N and a "shortening" of 102.7 mm of a 150 mm
    catheter, where the first pass through 150 deg needs 7.4 N).

    The walk therefore continues from ``start`` in steps that each turn the tip by at most
    :data:`CONTINUATION_STEP`, predicted from the secant slope of the last step (the first
    from the linear beam law ``Catheter.tension_per_degree``), every forward solve
    warm-started from the previous one. A step is accepted only if its solve converged
    (``Shape.info.converged``, which includes the plausibility gate) and the tip angle rose
    by no more than twice the prediction plus one degree; otherwise it is aimed again once
    with the slope just seen (the beam law may be off on a nonlinear design), then halved, up
    to :data:`MAX_HALVINGS` times. The first accepted step past the target brackets one
    monotonic stretch of the path, and Brent's method finds the tension within it, every
    evaluation warm-started from the nearer end and checked to lie between the bracket's
    angles.
    """
    cat = model.catheter
    if max_tension is None:
        max_tension = MAX_TENSION_FACTOR * max(angle, DEG) / DEG * float(cat.tension_per_degree[wire])
    walk = _Continuation(model, wire, angle, tolerance, max_tension)
    return walk.run(start if start is not None else PathPoint(0.0, 0.0, None))


class _Stop(Exception):
    """The continuation cannot go on; ``point`` is the last verified point of the path."""

    def __init__(self, message: str, point: PathPoint | None = None) -> None:
        super().__init__(message)
        self.point = point


class _Continuation:
    """The walk of :func:`walk_to_tip_angle`, for one model, wire and target."""

    def __init__(self, model: Model, wire: int, angle: float, tol: float, max_tension: float) -> None:
        self.model = model
        self.wire = wire
        self.angle = angle
        self.tol = tol
        self.max_tension = max_tension
        self.solves = 0
        # Linear beam law, rad per N: the first step's slope when there is no previous one.
        self.beam_slope = DEG / float(model.catheter.tension_per_degree[wire])

    def _solve(self, tension: float, guess: Shape | None) -> Shape:
        if self.solves >= MAX_FORWARD_SOLVES:
            raise _Stop(f"gave up after {MAX_FORWARD_SOLVES} forward solves")
        self.solves += 1
        tau = np.zeros(self.model.catheter.wire_count)
        tau[self.wire] = tension
        try:
            return self.model.solve(Actuation(tensions=tau), initial_guess=guess, on_failure="flag")
        except ConvergenceError as exc:  # no usable shape (e.g. non-finite): a failed step
            if exc.shape is not None:
                return exc.shape
            raise _Stop(f"forward solve failed at {tension:.4g} N: {' '.join(str(exc).split())}") from None

    def _point(self, tension: float, guess: Shape | None) -> PathPoint:
        shape = self._solve(tension, guess)
        return PathPoint(tension, float(shape.tip_bend[0]), shape)

    def _result(self, point: PathPoint, converged: bool, note: str) -> TipAngleWalk:
        if point.shape is None:
            raise ConvergenceError(f"model {self.model.name!r}: {note}")
        return TipAngleWalk(shape=point.shape, tension=point.tension, residual=abs(point.angle - self.angle),
                            converged=converged, forward_solves=self.solves, note=note)

    def run(self, start: PathPoint) -> TipAngleWalk:
        here = start
        try:
            if self.angle == 0.0 or (here.shape is not None and abs(here.angle - self.angle) <= self.tol):
                if here.tension == 0.0:
                    here = self._point(0.0, None)
                if here.shape.info.converged and abs(here.angle - self.angle) <= self.tol:
                    return self._result(here, True, "")
                return self._result(here, False, f"unloaded solve not accepted: {here.shape.info.message}")
            below, above = self._bracket(here, self._first_slope(here))
            return self._refine(below, above)
        except _Stop as stop:
            last = stop.point if stop.point is not None else here
            # No shape at the target: the case has no numbers (never another angle's numbers).
            raise ConvergenceError(
                f"model {self.model.name!r} cannot be driven to {self.angle / DEG:.4g} deg: {stop} "
                f"(last verified: {last.angle / DEG:.4g} deg at {last.tension:.4g} N, "
                f"{self.solves} forward solves)"
            ) from None

    def _first_slope(self, here: PathPoint) -> float:
        if here.tension > 0.0 and here.angle > 0.0:
            return here.angle / here.tension
        return self.beam_slope

    def _bracket(self, here: PathPoint, slope: float) -> tuple[PathPoint, PathPoint]:
        """Walk up the path until the tip passes the target; the last two points bracket it."""
        while True:
            if here.tension >= self.max_tension:
                raise _Stop(f"angle not reached below {self.max_tension:.4g} N", here)
            aim = min(self.angle - here.angle + 0.1 * CONTINUATION_STEP, CONTINUATION_STEP)
            step = min(aim / slope, self.max_tension - here.tension)
            rescaled = False
            for _ in range(MAX_HALVINGS + 1):
                new = self._point(here.tension + step, here.shape)
                jumped, problem = self._step_problem(here, new, step * slope)
                if problem is None:
                    break
                if jumped and not rescaled:
                    # Perhaps only the predicted slope was wrong (the beam law on a nonlinear
                    # design): aim again with the slope just seen, once, from the same point.
                    slope = (new.angle - here.angle) / step
                    step = min(aim / slope, self.max_tension - here.tension)
                    rescaled = True
                else:
                    step *= 0.5
            else:
                raise _Stop(f"cannot continue past {here.angle / DEG:.4g} deg at {here.tension:.4g} N "
                            f"(step halved {MAX_HALVINGS} times): {problem}", here)
            if new.angle >= self.angle:
                return here, new
            slope = (new.angle - here.angle) / (new.tension - here.tension)
            here = new

    def _step_problem(self, here: PathPoint, new: PathPoint, predicted: float) -> tuple[bool, str | None]:
        """(jumped, reason) for a step that cannot be accepted, (False, None) for a good one."""
        shape = new.shape
        if not shape.info.converged:
            return False, f"not converged at {new.tension:.4g} N: {shape.info.message}"
        rise = new.angle - here.angle
        if rise <= 0.0:
            return False, (f"the tip angle fell from {here.angle / DEG:.4g} to {new.angle / DEG:.4g} deg at "
                           f"{new.tension:.4g} N (past the 180 deg fold, or another branch)")
        if rise > 2.0 * predicted + DEG:
            return True, (f"the tip angle jumped by {rise / DEG:.4g} deg where {predicted / DEG:.3g} deg was "
                          f"predicted at {new.tension:.4g} N (another solution branch)")
        return False, None

    def _refine(self, below: PathPoint, above: PathPoint) -> TipAngleWalk:
        """Brent on the tension within one accepted (monotonic) step, warm starts from the
        nearer end."""
        points = {below.tension: below, above.tension: above}

        def error(t: float) -> float:
            near = below if t - below.tension <= above.tension - t else above
            p = self._point(t, near.shape)
            if not p.shape.info.converged:
                raise _Stop(f"not converged at {t:.4g} N inside the bracket "
                            f"[{below.tension:.4g}, {above.tension:.4g}] N: {p.shape.info.message}", below)
            if not below.angle - self.tol <= p.angle <= above.angle + self.tol:
                raise _Stop(f"tip angle {p.angle / DEG:.4g} deg at {t:.4g} N lies outside the bracket's "
                            f"[{below.angle / DEG:.4g}, {above.angle / DEG:.4g}] deg (not monotonic)", below)
            points[t] = p
            return p.angle - self.angle

        if abs(above.angle - self.angle) <= 0.5 * self.tol:
            found = above
        else:
            t = brentq(error, below.tension, above.tension, xtol=1e-12, rtol=1e-12, maxiter=200)
            found = points.get(t) or self._point(t, below.shape)
        residual = abs(found.angle - self.angle)
        if not found.shape.info.converged:
            return self._result(found, False, found.shape.info.message)
        if residual > self.tol:
            return self._result(found, False, f"tip angle off by {residual / DEG:.3g} deg")
        return self._result(found, True, "")


def tension_for_tip_angle(
    model: Model,
    wire: int,
    angle: float,
    *,
    tolerance: float = 1e-9,
    max_tension: float | None = None,
    initial_guess: Shape | None = None,
) -> InverseSolution:
    """Tension of one wire (the others free) that bends the tip to ``angle`` (the paper's
    procedure: pull one wire until the catheter reaches 5, 15, ... degrees).

    Parameters
    ----------
    model : Model
    wire : int
        0-based wire index.
    angle : float
        Tip bending angle relative to the base, rad, in [0, pi).
    tolerance : float
        On the angle, rad.
    max_tension : float, optional
        Upper end of the search, N; default :data:`MAX_TENSION_FACTOR` (50) times the
        linear-beam-law estimate.
    initial_guess : Shape, optional
        A converged solution of a smaller angle pulling this wire alone (e.g. the previous
        angle's in a sweep): the walk continues from it. Any other shape is ignored and the
        walk starts from the straight catheter.

    Returns
    -------
    InverseSolution
        ``success`` when the tip angle is met within ``tolerance`` on the first pass of the
        path (never a coiled shape that reads the same angle); otherwise the reason says how
        far the walk got, ``shape`` is None and the tensions are NaN when no shape at the
        target was found.

    Raises
    ------
    ModelInputError
        Bad wire index or angle.

    Notes
    -----
    The continuation of :func:`walk_to_tip_angle` (shared with ``activecath compare``): the
    tension is raised in verified steps of at most :data:`CONTINUATION_STEP` of tip turn, each
    forward solve warm-started from the previous one, and the last step is refined by Brent's
    method.

    Examples
    --------
    >>> import activecath as ac
    >>> cc = ac.get_model("constant_curvature", ac.load_design("liu2020"))
    >>> sol = tension_for_tip_angle(cc, 0, 45 * DEG)
    >>> sol.success, round(float(sol.tensions[0]), 4)   # theta EI / (r L_flex)
    (True, 7.9944)
    """
    cat = model.catheter
    if not (isinstance(wire, int | np.integer) and 0 <= wire < cat.wire_count):
        raise ModelInputError(f"wire {wire + 1} does not exist (the design has {cat.wire_count})")
    if not (math.isfinite(angle) and 0.0 <= angle < math.pi):
        raise ModelInputError(f"target angle must be in [0, 180) deg, got {angle / DEG:g}")
    if max_tension is not None and not (math.isfinite(max_tension) and max_tension > 0):
        raise ModelInputError(f"max_tension must be a finite number > 0 N, got {max_tension!r}")
    n_w = cat.wire_count
    try:
        walk = walk_to_tip_angle(model, wire, angle, tolerance=tolerance, max_tension=max_tension,
                                 start=path_start(wire, initial_guess, angle))
    except ConvergenceError as exc:
        tau = np.zeros(n_w)
        tau[wire] = math.nan
        return InverseSolution(
            success=False, tensions=tau, displacements=np.full(n_w, np.nan), shape=None,
            iterations=0, residual=math.inf, tolerance=tolerance, reason=" ".join(str(exc).split()),
        )
    shape = walk.shape
    return InverseSolution(
        success=walk.converged, tensions=np.array(shape.wire_tensions, dtype=np.float64),
        displacements=shape.wire_displacements, shape=shape, iterations=walk.forward_solves,
        residual=walk.residual, tolerance=tolerance, reason="converged" if walk.converged else walk.note,
    )


def inverse_tip_position(
    model: Model,
    position: ArrayLike,
    *,
    tolerance: float = 1e-6,
    max_tension: ArrayLike | None = None,
) -> InverseSolution:
    """Tensions (>= 0) that put the tip at ``position`` (base frame, m): :func:`activecath.kinematics.ik.solve`
    (the one implementation: least tension, bounds, the forward check), as an
    :class:`InverseSolution` whose ``residual`` is the tip error (m). ``success`` means a tip
    error below ``tolerance`` (m)."""
    from .ik import solve

    result = solve(model, position=position, max_tension=max_tension, tolerance=tolerance)
    return InverseSolution(
        success=result.success, tensions=result.tensions, displacements=result.displacements,
        shape=result.shape, iterations=result.iterations, residual=result.position_error,
        tolerance=tolerance, reason=result.reason,
    )
