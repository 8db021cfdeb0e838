"""Cosserat rod statics with straight tendon routing (Rucker & Webster 2011): the reference model.

The backbone is a Cosserat rod that bends, twists, shears and stretches, with stiffnesses from
the design (``Backbone.bending_stiffness``, ``torsional_stiffness``, ``axial_stiffness``,
``shear_stiffness``). Each wire runs at its constant offset ``r_i`` (``Catheter.wire_offsets``)
along the backbone, ``p_i = p + R r_i``, presses on the backbone wherever its path curves
(the distributed tendon load of Rucker & Webster) and ends at the upper face of its section's
last disk (the termination point force and moment). External loads: a tip force and moment in
the base frame and, optionally, gravity on the backbone (``mass_per_length``) and on the disks
(point masses at the disk centres).

Assumptions
-----------
- Linear elastic, initially straight, untwisted rod; arc length s is the reference length.
- Wires are frictionless in a plain solve (``friction_coefficient`` is not used there). With
  ``Actuation.wire_friction`` (given by the history-aware replay, :mod:`.._history`) a wire's
  tension varies along its routing by the capstan law, taken constant over each gap between
  disks at its midpoint value; tensions are then the pullers', and the total wrench is
  unchanged (the friction forces are internal), only its split into backbone and wires.
  Wires follow the offset curve continuously through the gaps (the Rucker-Webster routing:
  as if guided everywhere), and are straight inside rigid disks. An actuated unguided wire
  (``guided = false``: a straight chord) is refused with :class:`ModelInputError`.
- ``disks="rigid"`` (default): each disk clamps the backbone over its thickness (a rigid
  straight piece, exact rigid-body transfer of the wrench), and the fixed base plate clamps
  it over ``[0, t]``. ``disks="ignore"``: the backbone is continuous and flexible over its
  whole length (disks only mark sample points); the base is clamped at ``s = 0``. Neither
  models the wires as chords between disks: that is the ``disk`` model.
- Disk masses (with gravity) are solid cylinders of the disk diameter and thickness (holes
  ignored) with ``disk_density`` or the backbone's density; the base plate is fixed and
  carries none.

Formulation (departure from the printed equations)
--------------------------------------------------
Rucker & Webster (2011, Sec. III) add the tendon loads f_t, l_t to the backbone's equilibrium
and solve a linear system for (u', v') at each point, with point loads at each termination.
We integrate instead the *total* wrench of a cut through backbone and wires,
``n = n_b + sum tau_i t_i``, ``m = m_b + sum (R r_i) x tau_i t_i``: the tendon-backbone
contact forces are internal to it, so ``n' = -f``, ``m' = -p' x n - l`` with external loads
only, n and m are continuous at terminations (the Rucker-Webster point loads are the jumps of
the backbone's n_b, m_b), and the constitutive law becomes a small nonlinear system for the
strains (see :mod:`._rod_kernels`). The two are the same equilibrium; the reported
``internal_forces``/``internal_moments`` are the backbone's own (n_b, m_b). One detail comes
for free: where a section ends the strains jump, so each *continuing* wire's path kinks and
pushes on that disk with tau_j (t_j- - t_j+); the total wrench includes that point force,
which a strain ODE with only the terminating wires' loads leaves out (the test that
transcribes Rucker & Webster's equations adds it explicitly).

Because n' = -f with known loads, n(s) is known in closed form (tip force plus the weight
beyond s); the shooting unknowns are the base moment m(s0) (3) and the tension of every
taut pull-controlled wire.

Solver
------
Shooting on the unknowns above (:mod:`._kernels`), solved by the shared strategy
(:mod:`.._strategy`): the one damped Newton (exact Jacobian of the RK4 map from forward
sensitivities, Broyden updates near the solution), the slack-wire active set, load
continuation, warm starts. Residual (all entries in N):

- tip moment error ``(m(L) - M_tip) / L``;
- for each pull-controlled taut wire, the pull error converted to an equivalent tension,
  ``k_i (straight - path + c_i tau_i - d_i)`` with ``k_i = EI / (r_i^2 L_i)`` (the stiffness
  the wire sees when it bends the catheter alone).

The tip force error is zero by construction. ``info.residual`` is the max-norm of that vector
and ``info.tolerance`` the option ``tolerance`` (N).

Error control
-------------
Every solve estimates its own discretization error: the problem is solved at two resolution
levels (``steps / 2`` and ``steps`` RK4 steps, each span's steps doubled from one to the next,
:mod:`._plan`), the finer from the coarser, and the Richardson estimate of the finer tip
pose's error is ``(|p_1 - p_0| + L |R_1 - R_0|_F / sqrt(2)) / 15`` (RK4 is fourth order;
the second term is the angle between the frames for small angles). While it
exceeds ``pose_tolerance * L`` the next level is solved (twice the steps), up to
``max_steps`` steps and the ``max_work`` budget; past them the result is not converged and
the reason says what was tried. The reported shape comes from the finest level solved. A warm
start (``initial_guess``, ``Shape.state``) starts every level from the previous solve's state
at that level moved by this solve's change one level down (or by the sweep predictor along a
straight line of loads); where it fails the strategy retries cold, then by continuation.

References
----------
D. C. Rucker and R. J. Webster III, "Statics and Dynamics of Continuum Robots With General
Tendon Routing and External Loading", IEEE T-RO 27(6):1033-1044, 2011,
doi:10.1109/TRO.2011.2160469.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.geometry import nearest_rotations
from .. import _rod_kernels as RK
from .. import _strategy as S
from .._assemble import assemble, wire_displacements
from .._rod_strains import backbone_strains
from ..base import (
    DISPLACEMENT,
    TENSION,
    Actuation,
    Capabilities,
    ConvergenceError,
    Model,
    ModelInputError,
    Shape,
    SolverInfo,
    WireControl,
)
from ..model import Guess
from . import _kernels as K
from ._batch import BatchSolves
from ._constants import CosseratConstants
from ._plan import Layout, Plan, make_layout
from ._problem import CosseratProblem
from ._sensitivity import Sensitivities
from ._state import CosseratState

# the batch kernel's control codes are the Actuation's (control.mode goes to it unchanged)
assert (K.PULL_CONTROL, K.TENSION_CONTROL) == (DISPLACEMENT, TENSION)

__all__ = ["CosseratModel", "CosseratOptions", "FastResult"]


@dataclass(frozen=True, slots=True, kw_only=True)
class CosseratOptions:
    """Numerical settings of the Cosserat model.

    Parameters
    ----------
    steps : int
        Nominal RK4 steps over the flexible backbone (resolution level 1), distributed over
        the spans between disk faces in proportion to their length; level 0 has half as many
        (at least ``min_steps_per_span`` per span), level k ``2**k`` times level 0's.
    min_steps_per_span : int
    disks : {"rigid", "ignore"}
        Rigid disks clamp the backbone over their thickness, or are ignored (see module).
    disk_mass : bool
        Include the disks as point masses when gravity is given.
    tolerance : float
        Newton tolerance on the residual max-norm, N (see the module's Solver section).
    pose_tolerance : float
        Allowed discretization error of the tip pose, as a fraction of the catheter length
        (position error plus length times rotation error, Richardson estimate).
    error_control : bool
        Estimate the discretization error and refine (default). False solves at the nominal
        resolution only: faster, without the estimate (``info.extra["error_estimate"]`` is
        NaN); the plausibility gate still applies.
    max_steps : int
        Most RK4 steps the error control may refine to.
    max_work : float
        Work budget per solve, in shooting passes at the nominal resolution (a pass with
        sensitivities counts more); past it the solve is not converged.
    max_iterations : int
        Newton iterations per solve (per continuation step).
    continuation : bool
        Ramp the loads from zero when a cold (or warm) solve fails.
    max_continuation_steps : int
    """

    steps: int = 32
    min_steps_per_span: int = 1
    disks: Literal["rigid", "ignore"] = "rigid"
    disk_mass: bool = True
    tolerance: float = 1e-10
    pose_tolerance: float = 1e-6
    error_control: bool = True
    max_steps: int = 8192
    max_work: float = 4000.0
    max_iterations: int = 30
    continuation: bool = True
    max_continuation_steps: int = 64

    def __post_init__(self) -> None:
        if not (isinstance(self.steps, int) and 2 <= self.steps <= 100_000):
            raise ValueError(f"steps must be an integer in 2..100000, got {self.steps!r}")
        if not (isinstance(self.min_steps_per_span, int) and 1 <= self.min_steps_per_span <= 1000):
            raise ValueError(f"min_steps_per_span must be an integer in 1..1000, got {self.min_steps_per_span!r}")
        if self.disks not in ("rigid", "ignore"):
            raise ValueError(f"disks must be 'rigid' or 'ignore', got {self.disks!r}")
        for name in ("tolerance", "pose_tolerance", "max_work"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= self.steps):
            raise ValueError(f"max_steps must be an integer >= steps ({self.steps}), got {self.max_steps!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        if not (isinstance(self.max_continuation_steps, int) and self.max_continuation_steps >= 1):
            raise ValueError(
                f"max_continuation_steps must be an integer >= 1, got {self.max_continuation_steps!r}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class FastResult:
    """Lean result of :meth:`CosseratModel.solve_tensions` (no Shape built).

    ``state`` warm-starts a neighbouring solve (``initial_guess=`` this result); along a chain
    of such calls with the loads on a line, the sweep predictor extrapolates the start.
    """

    tip_position: NDArray[np.float64]
    tip_rotation: NDArray[np.float64]
    base_moment: NDArray[np.float64]
    converged: bool
    iterations: int
    residual: float
    error_estimate: float = math.inf
    reason: str = ""
    state: CosseratState | None = field(default=None, repr=False)


class CosseratModel(BatchSolves, Sensitivities, Model):
    """Cosserat rod with Rucker-Webster tendon routing (see the module docstring).

    Accepts pull, tension and mixed control, tip force and moment (base frame) and gravity.

    Examples
    --------
    >>> from activecath import Actuation, get_model
    >>> model = get_model("cosserat", "liu2020")
    >>> shape = model.solve(Actuation(tensions=[1.0, 0.0, 0.0]))
    >>> shape.info.converged
    True
    """

    name = "cosserat"
    capabilities = Capabilities(tip_force=True, tip_moment=True, gravity=True, wire_compliances=True,
                                wire_friction=True)
    Options = CosseratOptions
    State = CosseratState
    assumptions = (
        "Cosserat rod: bending, torsion, shear and extension, linear elastic, straight at rest",
        "wires frictionless (or, given Actuation.wire_friction, capstan tension along the routing), routed at "
        "constant offset along the backbone (Rucker & Webster 2011)",
        "rigid disks clamp the backbone over their thickness (option disks='ignore': continuous)",
        "wire stretch = tension * whole wire length / EA",
    )
    references = (
        "Rucker & Webster, IEEE T-RO 27(6):1033-1044, 2011, doi:10.1109/TRO.2011.2160469",
        "Antman, Nonlinear Problems of Elasticity, 2nd ed., Springer 2005, Ch. 8",
    )
    options: CosseratOptions
    offset_routing = True
    parallel_batch = True

    def __init__(self, catheter: Catheter, options: CosseratOptions | None = None, **kw):
        super().__init__(catheter, options, **kw)
        cat = self.catheter
        bb = cat.backbone
        opts = self.options
        self._kse = np.array([bb.shear_stiffness, bb.shear_stiffness, bb.axial_stiffness])
        self._kbt = np.array([bb.bending_stiffness, bb.bending_stiffness, bb.torsional_stiffness])
        self.layout: Layout = make_layout(cat, steps=opts.steps, min_steps_per_span=opts.min_steps_per_span,
                                          rigid=opts.disks == "rigid", disk_mass=opts.disk_mass)
        self._levels: tuple[K.Level, K.Level, K.Detail] | None = None  # the two kernel levels
        self._fast_structs: tuple | None = None  # the fast lane's fixed kernel arguments
        self._straight = cat.wire_inside_lengths
        self._compliance = cat.wire_compliances
        self._pull_scale = cat.wire_pull_stiffness
        self._unguided = np.array([not w.guided for w in cat.wires])
        self._y_base = RK.initial_state(np.array([0.0, 0.0, self.layout.s0]), np.eye(3))
        self._eye3 = np.eye(3)
        self._zero3 = np.zeros(3)
        self._zero_points = np.zeros((len(self.layout.span_len), 3))
        #: what a solve reads (the problem takes this, not the model)
        self.constants = CosseratConstants(
            catheter=cat, layout=self.layout, kse=self._kse, kbt=self._kbt, straight=self._straight,
            compliance=self._compliance, pull_scale=self._pull_scale, y_base=self._y_base, zero3=self._zero3,
            zero_points=self._zero_points, tolerance=opts.tolerance, max_iterations=opts.max_iterations)
        self.nominal_steps = self.plan(1).steps_total
        coarse_total = self.plan(0).steps_total
        self.max_level = max(1, int(math.floor(math.log2(max(opts.max_steps / max(coarse_total, 1), 2.0)))))

    # --- layout ----------------------------------------------------------------------------
    def span_factors(self, actuation: Actuation) -> NDArray[np.float64]:
        """Per-span tension factors of the wires for the actuation's wire friction
        (:meth:`._constants.CosseratConstants.span_factors`)."""
        return self.constants.span_factors(actuation)

    def plan(self, level: int) -> Plan:
        """The integration plan at resolution ``level`` (built once, then shared)."""
        return self.constants.plan(level)

    # --- the batch kernel's structs (:func:`._kernels.solve_rows`) --------------------------------
    def _kernel_rod(self, f, point, compliance=None) -> K.Rod:
        lay = self.layout
        cat = self.catheter
        comp = self._compliance if compliance is None else np.ascontiguousarray(compliance, dtype=np.float64)
        return K.Rod(lay.span_len, lay.span_rigid, lay.span_nw, np.ascontiguousarray(point, dtype=np.float64),
                     self._kse, self._kbt, np.ascontiguousarray(f, dtype=np.float64), lay.offsets, lay.position,
                     self._straight - lay.s0, comp, self._pull_scale, float(cat.backbone.outer_radius),
                     float(cat.length))

    def _kernel_levels(self) -> tuple[K.Level, K.Level, K.Detail]:
        levels = self._levels
        if levels is None:
            plan_c, plan_f = self.plan(0), self.plan(1)
            levels = (K.Level(plan_c.span_steps, plan_c.span_row), K.Level(plan_f.span_steps, plan_f.span_row),
                      K.Detail(plan_f.rows, plan_f.section_rows, plan_f.row_tendons, plan_f.row_skip))
            self._levels = levels
        return levels

    def _kernel_settings(self, with_strain: bool) -> K.Settings:
        opts = self.options
        return K.Settings(float(opts.tolerance), int(opts.max_iterations),
                          float(opts.pose_tolerance * self.catheter.length), bool(with_strain))

    # --- loads ------------------------------------------------------------------------------
    def _loads(self, actuation: Actuation, scale: float = 1.0):
        return self.constants.loads(actuation, scale)

    def _straight_moment(self, actuation: Actuation, scale: float) -> NDArray[np.float64]:
        return self.constants.straight_moment(actuation, scale)

    def _moment_balance(self, actuation: Actuation, s, positions) -> NDArray[np.float64]:
        """Base moment m(s0) that balances the external loads on a given backbone geometry.

        With the total wrench, the wires are internal: m(s0) = M_tip + (p_L - p0) x F_tip
        + integral (p - p0) x f ds + sum (p_j - p0) x F_j (disk weights).
        """
        lay = self.layout
        f, point, _ = self._loads(actuation)
        keep = s >= lay.s0 - 1e-15
        s, positions = s[keep], positions[keep]
        lever = positions - positions[0]
        m = actuation.tip_moment + np.cross(lever[-1], actuation.tip_force)
        if np.any(f != 0):
            arm = np.cross(lever, f)
            m = m + 0.5 * ((arm[1:] + arm[:-1]) * np.diff(s)[:, None]).sum(axis=0)
        if np.any(point != 0):
            ends = lay.span_start + lay.span_len
            at = np.column_stack([np.interp(ends, s, lever[:, k]) for k in range(3)])
            m = m + np.cross(at, point).sum(axis=0)
        return m

    def _cold_tensions(self, control: WireControl) -> NDArray[np.float64]:
        return self.constants.cold_tensions(control)

    def _check_routing(self, control: WireControl) -> None:
        """Refuse actuated unguided wires: this model routes every wire along the backbone."""
        for i, w in enumerate(self.catheter.wires):
            actuated = control.mode[i] == DISPLACEMENT or (control.mode[i] == TENSION and control.value[i] > 0)
            if not w.guided and actuated:
                raise ModelInputError(
                    f"model 'cosserat': wires[{i + 1}].guided = false (a straight chord from the base "
                    f"plate to its end disk) cannot be routed along the backbone; use model 'disk'"
                )

    @staticmethod
    def _load_vector(actuation: Actuation, control: WireControl) -> NDArray[np.float64]:
        g = np.zeros(3) if actuation.gravity is None else actuation.gravity
        return np.concatenate([control.value * (control.mode != 0), control.mode.astype(float),
                               actuation.tip_force, actuation.tip_moment, g])

    # --- the solve ---------------------------------------------------------------------------
    def _warm_state(self, guess: Guess, actuation: Actuation, control: WireControl) -> S.WarmState | None:
        if guess.state is not None:
            return guess.state.warm
        initial_guess = guess.shape
        if initial_guess is None:
            return None
        # a shape without a warm state (another model's): its tensions, and the base moment its
        # geometry implies
        g = np.empty(3 + self.catheter.wire_count)
        g[:3] = self._moment_balance(actuation, initial_guess.s, initial_guess.positions)
        g[3:] = np.where(control.tensioned, control.value,
                         np.maximum(np.nan_to_num(initial_guess.wire_tensions), 0.0))
        held = control.displaced
        taut = held & (g[3:] > 0)
        if np.any(held) and not np.any(taut):
            taut = held.copy()
        g[3:][held & ~(g[3:] > 0)] = 1e-3
        return S.WarmState(levels={1: (g, taut, None)}, fine=1, loads=self._load_vector(actuation, control))

    def _fast_lane(self, actuation, control, warm, comp, span_factor):
        """The two nominal levels in one numba call: the strategy's row driver with one row
        (:func:`._kernels.solve_rows`), every control (tension, pull, mixed), gravity and wire
        friction (``span_factor``, :meth:`span_factors`). None where the full strategy must take
        over (a failed row, an estimate above the tolerance, a start it cannot take)."""
        opts = self.options
        if not opts.error_control or not opts.continuation:
            return None
        n = self.catheter.wire_count
        g_c = g_f = J_c = J_f = None
        taut = np.zeros(n, dtype=bool)
        if warm is not None:
            lv = warm.levels
            if 0 not in lv or 1 not in lv or lv[0][2] is None or lv[1][2] is None \
                    or not np.array_equal(lv[0][1], lv[1][1]):
                return None
            (g_c, taut, J_c), (g_f, _, J_f) = lv[0], lv[1]
            size = 3 + int(np.count_nonzero(taut))
            if J_c.shape != (size, size) or J_f.shape != (size, size):
                return None
            loads = self._load_vector(actuation, control)
            pred = S.predict(warm, loads) if warm.history else None
            if pred is not None:
                g_c, g_f = g_c + (pred - g_f), pred
        lay = self.layout
        held = control.displaced
        f, point, y0 = self._loads(actuation)
        # what does not change from solve to solve is built once (a call's Python work is a
        # good part of a 0.3 ms solve): the rod without gravity, the levels, the settings
        fixed = self._fast_structs
        if fixed is None:
            fixed = (self._kernel_rod(self._zero3, self._zero_points), *self._kernel_levels(),
                     self._kernel_settings(False), K.no_warm(n), np.zeros((1, n)), np.zeros((1, 0)))
            self._fast_structs = fixed
        rod, coarse, fine, detail, settings, no_warm, no_cold, no_loads = fixed
        if actuation.gravity is not None or comp is not self._compliance:
            rod = self._kernel_rod(f, point, comp)
        cold = no_cold
        if warm is None and np.any(held):
            cold = self._cold_tensions(control)[None, :]  # the cold start's tensions, as the strategy's
        # control.mode is FREE, DISPLACEMENT (= K.PULL_CONTROL) or TENSION (= K.TENSION_CONTROL)
        command = np.where(control.mode == 0, 0.0, control.value)
        rows = K.Rows(self._straight_moment(actuation, 1.0)[None, :], control.mode.astype(np.int64)[None, :],
                      command[None, :], cold, y0[None, :], actuation.tip_moment[None, :], no_loads,
                      span_factor[None] if len(span_factor) else K.NO_FRICTION)
        out = K.row_outputs(1, n, len(self.catheter.sections))
        samples, J_out = K.last_row_outputs(self.plan(1).rows, n)
        warm_row = no_warm
        if g_c is not None:
            warm_row = K.WarmRow(True, np.ascontiguousarray(g_c, dtype=np.float64),
                                 np.ascontiguousarray(g_f, dtype=np.float64), np.ascontiguousarray(J_c),
                                 np.ascontiguousarray(J_f), np.ascontiguousarray(taut, dtype=np.bool_))
        K.solve_rows(rows, rod, coarse, fine, detail, settings, 0, 1, warm_row, out, samples, J_out)
        if out.status[0] != 2:
            return None
        taut_out = out.taut[0].copy()
        size = 3 + int(np.count_nonzero(taut_out))
        J2 = J_out[:, :size, :size]
        gc = out.xc[0].copy()
        gf = out.xf[0].copy()
        loads = self._load_vector(actuation, control)
        hist = ((loads, gf),)
        if warm is not None and warm.fine == 1 and warm.history:
            hist += warm.history[:2]
        state = S.WarmState(levels={0: (gc, taut_out, J2[0].copy()), 1: (gf, taut_out.copy(), J2[1].copy())},
                            fine=1, loads=loads, history=hist)
        tau = np.where(np.isfinite(out.tensions[0]), out.tensions[0], 0.0)
        return dict(samples=samples, lengths=out.lengths[0][lay.position], tau=tau, slack=held & ~taut_out,
                    state=state, iterations=int(out.iterations[0]), rounds=int(out.rounds[0]),
                    evaluations=int(out.evaluations[0] % 1000000),
                    jacobians=int(out.evaluations[0] // 1000000), estimate=float(out.estimate[0]),
                    warm=warm is not None)

    def _controlled(self, actuation, control, warm, span_factor=None):
        opts = self.options
        problem = CosseratProblem(self.constants, actuation, control, 0, self.max_level, self.nominal_steps,
                                  span_factor=span_factor)
        budget = S.Budget(opts.max_work)
        return S.solve_controlled(
            problem, warm=warm, loads=self._load_vector(actuation, control), budget=budget,
            pose_tolerance=opts.pose_tolerance * self.catheter.length, length=self.catheter.length,
            max_continuation_steps=opts.max_continuation_steps if opts.continuation else 0,
            continuation_allowed=opts.continuation, error_control=opts.error_control,
        )

    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        self._check_routing(control)
        warm = self._warm_state(guess, actuation, control)
        comp = self._compliance if actuation.wire_compliances is None else actuation.wire_compliances
        # the friction factors depend on the actuation only: once per solve, for every level
        factor = self.span_factors(actuation)
        fast = self._fast_lane(actuation, control, warm, comp, factor)
        if fast is None and warm is not None:
            fast = self._fast_lane(actuation, control, None, comp, factor)  # the cold row before the full strategy
        if fast is not None:
            return self._fast_shape(control, fast, comp, factor)
        result, state = self._controlled(actuation, control, warm, factor)
        return self._shape(control, result, state, comp, factor)

    # --- the Shape -----------------------------------------------------------------------------
    def _shape(self, control: WireControl, result: S.Controlled, state, comp, span_factor=None) -> Shape:
        out = result.outcome
        problem: CosseratProblem = out.problem
        aux = out.aux
        if aux is None:  # nothing was ever evaluated (budget spent at once): a straight guess
            aux = problem.evaluate(out.x, out.g, out.taut, 1.0, False)[2]
        tau = problem.tensions(out.g, out.taut, 1.0)
        ok = bool(out.ok)
        extra = {"continuation_steps": int(result.continuation_steps), "active_set_rounds": int(out.active_rounds),
                 "rk4_steps": int(problem.plan.steps_total), "level": int(problem.plan.level),
                 "rk4_passes": int(result.evaluations), "sensitivity_passes": int(result.jacobians),
                 "error_estimate": float(result.error_estimate), "warm_start": bool(result.warm_used),
                 "attempts": list(out.tried), "level_iterations": [it for _, it, _ in result.per_level]}
        info = dict(converged=ok, iterations=int(result.iterations), residual=float(out.residual),
                    message="converged" if ok else (out.reason or "did not converge"))
        return self._assemble_shape(control, comp, problem.plan, aux.samples, problem.path_lengths(aux), tau,
                                    control.displaced & ~out.taut, info, extra, state, span_factor)

    def _fast_shape(self, control: WireControl, fast: dict, comp, span_factor=None) -> Shape:
        plan = self.plan(1)
        info = dict(converged=True, iterations=fast["iterations"], residual=0.0, message="converged")
        extra = {"continuation_steps": 0, "active_set_rounds": fast["rounds"], "rk4_steps": int(plan.steps_total),
                 "level": 1,
                 "rk4_passes": fast["evaluations"], "sensitivity_passes": fast["jacobians"],
                 "error_estimate": fast["estimate"],
                 "warm_start": fast["warm"], "attempts": ["two levels in one kernel call"], "level_iterations": []}
        return self._assemble_shape(control, comp, plan, fast["samples"], fast["lengths"] + self.layout.s0, fast["tau"],
                                    fast["slack"], info, extra, fast["state"], span_factor)

    def _assemble_shape(self, control, comp, plan, samples, wire_lengths, tau, slack, info, extra, state,
                        span_factor=None) -> Shape:
        cat = self.catheter
        lay = self.layout
        states = samples[plan.keep]
        if lay.s0 > 0:
            # inside the fixed base plate: straight, at rest, carrying the base wrench
            pre = np.tile(RK.initial_state(np.zeros(3), np.eye(3)), (2, 1))
            pre[:, 2] = plan.sample_s[:2]
            pre[:, 12:] = states[0, 12:]
            states = np.vstack([pre, states])
        positions = np.ascontiguousarray(states[:, 0:3])
        raw = states[:, 3:12].reshape(-1, 3, 3)
        # RK4 keeps R orthonormal only to its truncation error (error-controlled, so small):
        # report the nearest rotation, one Newton-Schulz step R (3 I - R^T R) / 2 (the error
        # squares: 1e-7 -> 1e-14)
        rotations = nearest_rotations(raw, steps=1)
        held = control.displaced
        tau = np.where(slack, 0.0, tau)
        displacements = wire_displacements(held, control.value, self._straight - wire_lengths, comp * tau)
        message = info["message"]
        if info["converged"] and np.any(slack):
            message += f"; wire {', '.join(str(i + 1) for i in np.flatnonzero(slack))} slack"
        tau_sorted = np.ascontiguousarray(tau[lay.order])
        if span_factor is not None and len(span_factor):
            # wire friction: each sample's tensions are its span's (tau is at the puller)
            span = np.clip(np.searchsorted(lay.span_start, plan.sample_s, side="right") - 1, 0,
                           len(lay.span_start) - 1)
            tau_sorted = tau_sorted[None, :] * span_factor[span]
        kse, kbt = self._kse, self._kbt

        def strains(shape: Shape):
            n_b, m_b, _, curv = backbone_strains(states, plan.sample_tendons, kse, kbt, lay.offsets, tau_sorted)
            curv[plan.sample_rigid] = 0.0
            shape._keep("internal_forces", n_b)
            shape._keep("internal_moments", m_b)
            return curv

        def forces(name):
            def get(shape: Shape):
                shape.curvatures  # noqa: B018 (computes and stores the resultants too)
                return shape._lazy[name]
            return get

        return assemble(
            model=self.name, catheter=cat, s=plan.sample_s, positions=positions, rotations=rotations,
            wire_lengths=wire_lengths, wire_displacements=displacements, wire_tensions=tau,
            wire_slack=slack, wire_routing="offset", state=None if state is None else CosseratState(state),
            curvatures=strains, internal_forces=forces("internal_forces"),
            internal_moments=forces("internal_moments"),
            info=SolverInfo(converged=info["converged"], iterations=info["iterations"], residual=info["residual"],
                            tolerance=self.options.tolerance, message=message, extra=extra),
        )

    # --- fast path ------------------------------------------------------------------------------
    def solve_tensions(
        self,
        tensions,
        tip_force=None,
        tip_moment=None,
        gravity=None,
        initial_base_moment=None,
        initial_guess: FastResult | Shape | CosseratState | None = None,
        on_failure: str = "raise",
    ) -> FastResult:
        """Tension-controlled solve returning the tip pose only (no :class:`Shape`).

        The same strategy as :meth:`solve` (error control, warm starts, the plausibility of
        the tip is not gated: use :meth:`solve` for a checked shape). ``initial_guess``: a
        previous :class:`FastResult` (or Shape, or state) of this model; ``initial_base_moment`` (3,) N·m
        starts the base moment when there is none.

        Raises
        ------
        ModelInputError
            Bad tensions or loads, or gravity without a backbone density.
        ConvergenceError
            Not converged (with ``on_failure="raise"``).
        """
        cat = self.catheter
        if on_failure not in ("raise", "flag"):
            raise ModelInputError(f"model 'cosserat': on_failure must be 'raise' or 'flag', got {on_failure!r}")
        tau = np.asarray(tensions, dtype=np.float64)
        if tau.shape != (cat.wire_count,) or (tau.size and not (tau.min() >= 0.0 and math.isfinite(tau.max()))):
            raise ModelInputError(
                f"model 'cosserat': tensions must be {cat.wire_count} finite numbers >= 0 N, got {tensions!r}"
            )
        actuation = Actuation(tensions=tau, tip_force=np.zeros(3) if tip_force is None else tip_force,
                              tip_moment=np.zeros(3) if tip_moment is None else tip_moment, gravity=gravity)
        control = self.check_actuation(actuation)
        self._check_routing(control)
        if isinstance(initial_guess, FastResult):
            initial_guess = initial_guess.state
        warm = self._warm_state(self.resolve_guess(initial_guess), actuation, control)
        if warm is None and initial_base_moment is not None:
            g = np.concatenate([np.asarray(initial_base_moment, dtype=float).reshape(3), tau])
            warm = S.WarmState(levels={1: (g, np.zeros(cat.wire_count, bool), None)}, fine=1,
                               loads=self._load_vector(actuation, control))
        try:
            result, state = self._controlled(actuation, control, warm)
        except (ModelInputError, ConvergenceError):
            raise
        except Exception as exc:
            from ..base import numerical_failure

            raise numerical_failure(self.name, "solve_tensions", exc) from exc
        out = result.outcome
        aux = out.aux if out.aux is not None else out.problem.evaluate(out.x, out.g, out.taut, 1.0, False)[2]
        p, R = out.problem.tip_pose(aux)
        fast = FastResult(tip_position=p, tip_rotation=R, base_moment=out.g[:3].copy(), converged=bool(out.ok),
                          iterations=int(result.iterations), residual=float(out.residual),
                          error_estimate=float(result.error_estimate), reason=out.reason if not out.ok else "",
                          state=None if state is None else CosseratState(state))
        if not fast.converged and on_failure == "raise":
            raise ConvergenceError(f"model 'cosserat' (solve_tensions) did not converge: {out.reason}")
        return fast
