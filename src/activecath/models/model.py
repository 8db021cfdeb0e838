"""The one interface every model answers through: :class:`Model` (Actuation in, Shape out).

The paper's Fig. 2 split: actuator space (wire displacements or tensions) -> configuration space
(bending angle and direction per section) -> task space (backbone curve, tip pose). Every model
(constant curvature, Cosserat rod, disk-resolved, large deflection, multibody) takes the same
:class:`Actuation` on the same :class:`~activecath.design.Catheter` and returns the same
:class:`Shape`, so a user and the comparison study can swap them by name.

How each wire is driven (pull, tension, free) is :mod:`.actuation`'s; what a solve leaves for
the next, and how ``initial_guess`` is resolved, :mod:`.state`'s.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.catheter import Catheter
from . import _gate
from ._derivatives import finite_difference_compliance, finite_difference_jacobian
from ._threads import in_parallel
from .actuation import Actuation, BendTarget, WireControl
from .batch import BatchResult, batch_actuations
from .errors import ConvergenceError, ModelInputError, numerical_failure
from .shape import Shape
from .solutions import InverseSolution, TipSolution
from .state import ModelState

__all__ = ["Capabilities", "Guess", "Model", "OnFailure"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Capabilities:
    """What a model accepts; anything else is refused with a clear error."""

    displacement_control: bool = True
    tension_control: bool = True
    mixed_control: bool = True
    tip_force: bool = False
    tip_moment: bool = False
    gravity: bool = False
    #: accepts ``Actuation.wire_compliances`` (a per-solve wire compliance)
    wire_compliances: bool = False
    #: accepts ``Actuation.wire_friction`` (tension varying along the routing)
    wire_friction: bool = False


OnFailure = Literal["raise", "flag"]


@dataclass(frozen=True, slots=True)
class Guess:
    """An ``initial_guess`` resolved once by :meth:`Model.resolve_guess` (rules in :mod:`.state`).

    Attributes
    ----------
    state : ModelState or None
        This model's own state, checked to fit: the warm start.
    shape : Shape or None
        The Shape given, of this model or another one of the same design (a model may seed its
        start from its geometry and tensions); None for another design.
    note : str
        Why the guess gives no warm state ('' when it does, or when none was given); the solve
        reports it as ``info.extra["initial_guess"]``.
    """

    state: ModelState | None = None
    shape: Shape | None = None
    note: str = ""


class Model(ABC):
    """Base of every model: validates input, times the solve, enforces honesty.

    Subclasses set ``name``, ``capabilities``, ``Options`` (a frozen dataclass of numerical
    settings), ``assumptions`` and ``references``, and implement :meth:`_solve`.
    """

    name: ClassVar[str]
    capabilities: ClassVar[Capabilities] = Capabilities()
    Options: ClassVar[type] = type(None)
    assumptions: ClassVar[tuple[str, ...]] = ()
    references: ClassVar[tuple[str, ...]] = ()
    #: The class of this model's ``Shape.state`` (None: the model keeps no state).
    State: ClassVar[type[ModelState] | None] = None

    def __init__(self, catheter: Catheter, options: Any = None, **option_values: Any) -> None:
        self.catheter = catheter
        if options is not None and option_values:
            raise ModelInputError(f"model {self.name!r}: give an options object or keywords, not both")
        if options is None:
            allowed = [f.name for f in fields(self.Options)] if self.Options is not type(None) else []
            unknown = sorted(set(option_values) - set(allowed))
            if unknown:
                raise ModelInputError(
                    f"model {self.name!r}: unknown option {', '.join(unknown)} "
                    f"(options: {', '.join(allowed) or 'none'})"
                )
            try:
                options = self.Options(**option_values) if allowed else None
            except (TypeError, ValueError) as exc:
                raise ModelInputError(f"model {self.name!r}: {exc}") from None
        self.options = options

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.catheter.name!r}, {self.options!r})"

    # --- the interface ----------------------------------------------------------------------
    def solve(
        self,
        actuation: Actuation,
        *,
        initial_guess: Shape | ModelState | None = None,
        on_failure: OnFailure = "raise",
    ) -> Shape:
        """Equilibrium shape for ``actuation``.

        Parameters
        ----------
        actuation : Actuation
        initial_guess : Shape or ModelState, optional
            A previous solution (or its ``state``) of this model to warm-start from; the rules,
            and what another model's Shape gives, in :mod:`activecath.models.state`.
        on_failure : {"raise", "flag"}
            A solve that misses its tolerance raises :class:`ConvergenceError` (default) or is
            returned with ``info.converged = False``.

        Raises
        ------
        ModelInputError
            An actuation this model cannot honour, or an ``initial_guess`` state of another
            model (or the wrong size for this one).
        ConvergenceError
            Not converged (with ``on_failure="raise"``), or a non-finite result (always).
        """
        control = self.check_actuation(actuation)
        if on_failure not in ("raise", "flag"):
            raise ModelInputError(f"model {self.name!r}: on_failure must be 'raise' or 'flag', got {on_failure!r}")
        guess = self.resolve_guess(initial_guess)
        from .compile_clock import compile_seconds  # here: it loads numba (2 s), which a model may not need

        compiled = compile_seconds()
        start = time.perf_counter()
        try:
            shape = self._solve(actuation, control, guess)
        except (ModelInputError, ConvergenceError):
            raise
        except Exception as exc:  # a numerical failure is never bad input (see numerical_failure)
            raise numerical_failure(self.name, "solve", exc) from exc
        elapsed = time.perf_counter() - start
        in_solve = compile_seconds() - compiled  # the first call's kernel compilation is not the solve's
        info = replace(shape.info, solve_time=max(elapsed - in_solve, 0.0))
        if guess.note:
            info = replace(info, extra={**info.extra, "initial_guess": guess.note})
        shape = shape.replace(actuation=actuation, info=info)
        shape = self.gate(shape)
        shape = shape.with_info(compile_time=compile_seconds() - compiled)  # the gate's kernels too
        if not shape.info.converged and on_failure == "raise":
            raise ConvergenceError(
                f"model {self.name!r} did not converge: {shape.info.message}"
                + (f" (residual {shape.info.residual:.3g}, tolerance {shape.info.tolerance:.3g})"
                   if shape.info.residual > shape.info.tolerance else ""),
                shape,
            )
        return shape

    #: The solve spends its time in numba kernels that release the GIL, so :meth:`solve_batch`
    #: runs chunks of rows in threads (in parallel on several cores).
    parallel_batch: ClassVar[bool] = False
    #: :meth:`solve_batch` warm-starts each row from the previous one; a model whose answer
    #: depends on its start beyond 1e-9 m within its own tolerance solves every row cold, so
    #: that a batch row is the single solve.
    batch_warm_start: ClassVar[bool] = True

    #: The model's wires follow the backbone at their routing offset (the plausibility gate then
    #: also checks that no wire folds back on itself); False for chord-routed models.
    offset_routing: ClassVar[bool] = False

    def gate(self, shape: Shape) -> Shape:
        """The plausibility gate and the warnings (:mod:`._gate`), applied to every solve.

        A non-finite result raises :class:`ConvergenceError` (there is no usable shape); an
        implausible one comes back with ``info.converged = False`` and the failed check as its
        message; a converged one gets its ``info.warnings``.
        """

        reason = _gate.check(shape, offset_routing=self.offset_routing)
        if reason is not None and reason.startswith(_gate.NON_FINITE):
            flagged = shape.with_info(converged=False, message=reason)
            raise ConvergenceError(f"model {self.name!r}: {reason}", flagged)
        if reason is not None:
            if shape.info.converged:
                return shape.with_info(converged=False, message=f"implausible result: {reason}")
            return shape.with_info(message=f"{shape.info.message}; implausible result: {reason}")
        warnings = _gate.warnings_for(shape)
        if warnings:
            shape = shape.with_info(warnings=tuple(shape.info.warnings) + warnings)
        return shape

    def solve_path(
        self, actuations: Sequence[Actuation], *, on_failure: OnFailure = "raise"
    ) -> list[Shape]:
        """Quasi-static path: solve in order, each step warm-started from the previous state.

        For models with history (friction) this is where loading and unloading differ.
        """
        shapes: list[Shape] = []
        previous: Shape | None = None
        for actuation in actuations:
            previous = self.solve(actuation, initial_guess=previous, on_failure=on_failure)
            shapes.append(previous)
        return shapes

    def solve_batch(
        self,
        displacements: ArrayLike | None = None,
        tensions: ArrayLike | None = None,
        *,
        tip_forces: ArrayLike | None = None,
        tip_moments: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
    ) -> BatchResult:
        """Solve many actuations; row b of every array is one :class:`Actuation`.

        Parameters
        ----------
        displacements, tensions : array_like, shape (B, n_wires) or (n_wires,)
            As in :class:`Actuation` (NaN = not controlled that way).
        tip_forces, tip_moments : array_like, shape (B, 3) or (3,), optional
            Base frame, N and N·m.
        gravity : array_like, shape (3,), optional

        Returns
        -------
        BatchResult
            Rows that fail are flagged (``converged``, ``reasons``), never raised: a batch
            always comes back whole. Bad input (shapes, negative tensions) raises
            :class:`ModelInputError`.

        Notes
        -----
        This generic version solves the rows in order, each warm-started from the last
        converged row (neighbours in a sweep are close); models with a vectorized or parallel
        path override it with the same results.
        """
        rows = batch_actuations(self.catheter.wire_count, displacements, tensions, tip_forces,
                                tip_moments, gravity)
        shapes: list[Shape | None] = [None] * len(rows)
        reasons: list[str] = [""] * len(rows)

        def run(first: int, last: int) -> None:
            previous: Shape | None = None
            for b in range(first, last):
                try:
                    shape = self.solve(rows[b], initial_guess=previous, on_failure="flag")
                except ConvergenceError as exc:
                    shapes[b], reasons[b] = exc.shape, str(exc)
                    continue
                shapes[b] = shape
                if shape.info.converged and self.batch_warm_start:
                    previous = shape

        in_parallel(run, len(rows), threads=self.parallel_batch)
        return BatchResult.from_shapes(self.name, shapes, self.catheter, reasons)

    # --- task space -------------------------------------------------------------------------
    def jacobian(self, actuation: Actuation, wrt: str = "tensions", *, at: float | None = None,
                 shape: Shape | None = None) -> NDArray[np.float64]:
        """Derivative of the tip pose (or the pose at arc length ``at``) w.r.t. the wires, (6, n_wires).

        Rows 0-2: tip position, m per N (``wrt="tensions"``) or m per m (``"displacements"``);
        rows 3-5: tip rotation as a base-frame rotation vector, ``R(x + dx) ~= exp([J dx]x) R(x)``.
        ``shape``: this actuation's solution, if already solved (saves a solve).

        This generic version differences warm-started solves (:mod:`._derivatives`); models
        with exact derivatives override it and say so. Slack wires: see that module.

        Raises
        ------
        ModelInputError
            Bad ``wrt`` or ``at``.
        ConvergenceError
            The actuation itself does not solve.
        """
        self.check_actuation(actuation)
        return finite_difference_jacobian(self, actuation, wrt, at=at, shape=shape)

    def solve_tip(self, actuation: Actuation, *, initial_guess: Shape | ModelState | None = None) -> TipSolution:
        """Solve and differentiate in one go, for inverse-kinematics and control loops.

        The tip pose and its Jacobian w.r.t. the tensions (:meth:`jacobian`), without a Shape
        where the model has a leaner path; never raises for non-convergence (``converged``
        and ``reason`` say). ``initial_guess``: the ``state`` of a previous TipSolution (or a
        Shape). Check the final answer with :meth:`solve`, which applies the plausibility gate.
        """
        try:
            shape = self.solve(actuation, initial_guess=initial_guess, on_failure="flag")
        except ConvergenceError as exc:
            n = self.catheter.wire_count
            return TipSolution(position=np.full(3, np.nan), rotation=np.full((3, 3), np.nan),
                               jacobian=np.full((6, n), np.nan), tensions=np.full(n, np.nan),
                               converged=False, reason=str(exc))
        if not shape.info.converged:
            return TipSolution(position=shape.tip_position, rotation=shape.tip_rotation,
                               jacobian=np.full((6, self.catheter.wire_count), np.nan),
                               tensions=shape.wire_tensions, converged=False, reason=shape.info.message,
                               state=shape)
        J = self.jacobian(actuation, "tensions", shape=shape)
        return TipSolution(position=shape.tip_position, rotation=shape.tip_rotation, jacobian=J,
                           tensions=shape.wire_tensions, converged=True, state=shape)

    def compliance(self, actuation: Actuation, *, at: float | None = None,
                   shape: Shape | None = None) -> NDArray[np.float64]:
        """Tip pose per tip force and tip moment (base frame), (6, 6): columns force (N), moment (N·m).

        Rows as :meth:`jacobian`. Only for models that take tip loads.
        """
        caps = self.capabilities
        if not (caps.tip_force and caps.tip_moment):
            raise ModelInputError(
                f"model {self.name!r} takes no tip loads, so it has no compliance; use e.g. 'cosserat'"
            )
        self.check_actuation(actuation)
        return finite_difference_compliance(self, actuation, at=at, shape=shape)

    def inverse_bend(self, targets: Sequence[BendTarget], **kwargs: Any) -> InverseSolution:
        """Actuation that reaches per-section targets; closed form where the model has one.

        The generic numerical inverse for any model is :func:`activecath.kinematics.inverse.inverse`.
        """
        raise NotImplementedError(f"model {self.name!r} has no closed-form inverse")

    @abstractmethod
    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        """Model-specific solve; ``control`` is the checked per-wire control, ``guess`` the
        resolved ``initial_guess`` (:meth:`resolve_guess`)."""

    def resolve_guess(self, initial_guess: Shape | ModelState | None) -> Guess:
        """``initial_guess`` as this model's warm start, by the rules of :mod:`.state`.

        Raises
        ------
        ModelInputError
            A state of another model or one that does not fit this model, or neither a Shape
            nor a state.
        """
        if initial_guess is None:
            return Guess()
        if isinstance(initial_guess, ModelState):
            reason = self._state_mismatch(initial_guess)
            if reason is not None:
                raise ModelInputError(f"model {self.name!r}: initial_guess cannot start this model: {reason}")
            return Guess(state=initial_guess)
        if not isinstance(initial_guess, Shape):
            raise ModelInputError(
                f"model {self.name!r}: initial_guess must be a Shape, a "
                f"{'ModelState' if self.State is None else self.State.__name__} or None, "
                f"got {type(initial_guess).__name__}"
            )
        shape = initial_guess
        if shape.catheter is not self.catheter and shape.catheter != self.catheter:
            return Guess(note=f"cold start: initial_guess is a Shape of design {shape.catheter.name!r}, "
                              f"not of this model's {self.catheter.name!r}")
        if shape.model != self.name:
            return Guess(shape=shape, note=f"no warm state: initial_guess is a {shape.model!r} Shape, "
                                           f"not a {self.name!r} one")
        if shape.state is None:
            return Guess(shape=shape, note="" if self.State is None else "no warm state: initial_guess has none")
        reason = self._state_mismatch(shape.state)
        if reason is not None:
            return Guess(shape=shape, note=f"cold start: initial_guess's state cannot start this model: {reason}")
        return Guess(state=shape.state, shape=shape)

    def _state_mismatch(self, state: ModelState) -> str | None:
        if self.State is None:
            return f"model {self.name!r} keeps no state (got a {type(state).__name__})"
        if not isinstance(state, self.State):
            return f"it is a {type(state).__name__}, not a {self.State.__name__}"
        return state.mismatch(self)

    # --- checks -------------------------------------------------------------------------------
    def check_actuation(self, actuation: Actuation) -> WireControl:
        """Refuse, with a clear error, anything this model cannot honour."""
        if not isinstance(actuation, Actuation):
            raise ModelInputError(f"model {self.name!r}: expected an Actuation, got {type(actuation).__name__}")
        control = actuation.control(self.catheter.wire_count)
        caps = self.capabilities
        checks = (
            (actuation.has_tip_force and not caps.tip_force, "tip_force", "tip forces"),
            (actuation.has_tip_moment and not caps.tip_moment, "tip_moment", "tip moments"),
            (actuation.gravity is not None and not caps.gravity, "gravity", "gravity"),
            (np.any(control.displaced) and not caps.displacement_control, "displacements",
             "displacement (pull) control"),
            (np.any(control.tensioned) and not caps.tension_control, "tensions", "tension control"),
            (actuation.wire_compliances is not None and not caps.wire_compliances, "wire_compliances",
             "a per-solve wire compliance"),
            (actuation.wire_friction is not None and not caps.wire_friction, "wire_friction",
             "wire friction along the routing"),
            (np.any(control.displaced) and np.any(control.tensioned) and not caps.mixed_control,
             "displacements", "mixed pull and tension control"),
        )
        for refused, field_name, what in checks:
            if refused:
                raise ModelInputError(
                    f"model {self.name!r} does not support {what} (actuation.{field_name}); "
                    f"use a model that does, e.g. 'cosserat'"
                )
        if actuation.wire_compliances is not None and actuation.wire_compliances.shape != (self.catheter.wire_count,):
            raise ModelInputError(
                f"actuation.wire_compliances has {actuation.wire_compliances.size} entries but the catheter has "
                f"{self.catheter.wire_count} wires"
            )
        if actuation.wire_friction is not None and actuation.wire_friction.sliding.shape != (self.catheter.wire_count,):
            raise ModelInputError(
                f"actuation.wire_friction has {actuation.wire_friction.sliding.size} wires but the catheter has "
                f"{self.catheter.wire_count}"
            )
        if actuation.gravity is not None and self.catheter.backbone.mass_per_length is None:
            raise ModelInputError(
                f"model {self.name!r}: actuation.gravity needs backbone.density_kg_m3 in the design"
            )
        return control
