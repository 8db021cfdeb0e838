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
from .._assemble import assemble, bends_between, wire_displacements
from .._threads import in_parallel
from ..base import (
    DISPLACEMENT,
    TENSION,
    Actuation,
    BatchResult,
    Capabilities,
    ConvergenceError,
    Model,
    ModelInputError,
    Shape,
    SolverInfo,
    WireControl,
    batch_arrays,
)
from ..model import Guess
from . import _kernels as K
from ._plan import Layout, Plan, make_layout, make_plan
from ._problem import CosseratProblem
from ._state import CosseratState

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


class CosseratModel(Model):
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
        self._plans: dict[int, Plan] = {}
        self.nominal_steps = self.plan(1).steps_total
        coarse_total = self.plan(0).steps_total
        self.max_level = max(1, int(math.floor(math.log2(max(opts.max_steps / max(coarse_total, 1), 2.0)))))
        self._straight = cat.wire_inside_lengths
        self._compliance = cat.wire_compliances
        self._pull_scale = cat.wire_pull_stiffness
        self._unguided = np.array([not w.guided for w in cat.wires])
        self._y_base = RK.initial_state(np.array([0.0, 0.0, self.layout.s0]), np.eye(3))
        self._eye3 = np.eye(3)
        self._zero3 = np.zeros(3)
        self._zero_points = np.zeros((len(self.layout.span_len), 3))

    # --- layout ----------------------------------------------------------------------------
    def span_factors(self, actuation: Actuation) -> NDArray[np.float64]:
        """Per-span tension factors of the wires (sorted order, ``Layout.order``) for the
        actuation's wire friction, shape (n_spans, n_wires); (0, n_wires) without friction.
        Each span takes the factor at its midpoint (spans are the gaps between disks)."""
        fr = actuation.wire_friction
        lay = self.layout
        if fr is None:
            return np.zeros((0, self.catheter.wire_count))
        mid = lay.span_start + 0.5 * lay.span_len
        return np.ascontiguousarray(fr.factors(mid)[:, lay.order])

    def plan(self, level: int) -> Plan:
        """The integration plan at resolution ``level`` (built once, then shared)."""
        plan = self._plans.get(level)
        if plan is None:
            plan = self._plans.setdefault(level, make_plan(self.layout, level))
        return plan

    # --- loads ------------------------------------------------------------------------------
    def _loads(self, actuation: Actuation, scale: float = 1.0):
        """(f per length, point forces per span end, y_start) for scaled loads.

        Loads are linear in ``scale``; without gravity the distributed and point loads are the
        model's shared zero arrays (read-only for callers)."""
        lay = self.layout
        g = actuation.gravity
        y = self._y_base.copy()
        F = actuation.tip_force
        if g is None:
            y[12] = F[0] * scale
            y[13] = F[1] * scale
            y[14] = F[2] * scale
            return self._zero3, self._zero_points, y
        f = self.catheter.backbone.mass_per_length * g * scale
        point = lay.disk_mass[:, None] * g[None, :] * scale
        y[12:15] = F * scale + f * (self.catheter.length - lay.s0) + point.sum(axis=0)
        return f, point, y

    def _straight_moment(self, actuation: Actuation, scale: float) -> NDArray[np.float64]:
        """Base moment from the moment balance of the straight catheter (levers along z):
        M + e_z x (L F + L^2 f / 2 + sum lever_j P_j), with e_z x v = (-v_y, v_x, 0)."""
        lay = self.layout
        L = self.catheter.length - lay.s0
        F = actuation.tip_force
        v = L * F
        if actuation.gravity is not None:
            f, point, _ = self._loads(actuation, 1.0)
            v = v + 0.5 * L**2 * f + (lay.disk_lever[:, None] * point).sum(axis=0)
        M = actuation.tip_moment
        return np.array([M[0] - v[1], M[1] + v[0], M[2]]) * scale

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
        """Tensions of the constant-curvature solution (a first guess for pull control)."""
        if not np.any(control.displaced):
            return np.where(control.tensioned, control.value, 0.0)
        from ..constant_curvature import ConstantCurvatureModel

        cc = ConstantCurvatureModel(self.catheter)
        result = cc.solve_batch(displacements=np.where(control.displaced, control.value, np.nan)[None],
                                tensions=np.where(control.tensioned, control.value, np.nan)[None])
        t = np.asarray(result.tensions[0], dtype=float)
        return np.where(np.isfinite(t), t, 0.0)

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

    def _fast_lane(self, actuation, control, warm):
        """Tension control on the two nominal levels in one numba call (the batch kernel with
        one row, :func:`._kernels.solve_rows`); None where the full strategy must take over (pull
        control, gravity, a failed row, an estimate above the tolerance, another start)."""
        opts = self.options
        if (np.any(control.displaced) or actuation.gravity is not None or not opts.error_control
                or not opts.continuation or actuation.wire_friction is not None):
            return None
        g_c = g_f = J_c = J_f = None
        if warm is not None:
            lv = warm.levels
            if 0 not in lv or 1 not in lv or lv[0][2] is None or lv[1][2] is None \
                    or lv[0][2].shape != (3, 3) or lv[1][2].shape != (3, 3) or np.any(lv[1][1]):
                return None
            (g_c, _, J_c), (g_f, _, J_f) = lv[0], lv[1]
            loads = self._load_vector(actuation, control)
            pred = S.predict(warm, loads) if warm.history else None
            if pred is not None:
                g_c, g_f = g_c + (pred - g_f), pred
        cat = self.catheter
        lay = self.layout
        plan_c, plan_f = self.plan(0), self.plan(1)
        tau = np.where(control.tensioned, control.value, 0.0)
        T = np.ascontiguousarray(tau[lay.order])[None, :]
        f, point, y0 = self._loads(actuation)
        X0 = self._straight_moment(actuation, 1.0)[None, :]
        out = K.row_outputs(1, cat.wire_count, len(cat.sections))
        samples, J2 = K.last_row_outputs(plan_f.rows)
        warm_ok = g_c is not None
        K.solve_rows(X0, T, y0[None, :], actuation.tip_moment[None, :], 0, 1, opts.tolerance, opts.max_iterations,
                     opts.pose_tolerance * cat.length, cat.length, lay.span_len, lay.span_rigid, lay.span_nw, point,
                     self._kse, self._kbt, f, lay.offsets, plan_c.span_steps, plan_c.span_row, plan_f.span_steps,
                     plan_f.span_row, plan_f.rows, plan_f.section_rows, plan_f.row_tendons, plan_f.row_skip,
                     cat.backbone.outer_radius, *out, warm_ok,
                     g_c[:3] if warm_ok else self._zero3, g_f[:3] if warm_ok else self._zero3,
                     J_c if warm_ok else self._eye3, J_f if warm_ok else self._eye3, samples, J2, False)
        if out.status[0] != 2:
            return None
        no_taut = np.zeros(cat.wire_count, dtype=bool)
        gc = np.concatenate([out.xc[0], tau])
        gf = np.concatenate([out.xf[0], tau])
        loads = self._load_vector(actuation, control)
        state = S.WarmState(levels={0: (gc, no_taut, J2[0].copy()), 1: (gf, no_taut, J2[1].copy())}, fine=1,
                            loads=loads)
        hist = ((loads, gf),)
        if warm is not None and warm.fine == 1 and warm.history:
            hist += warm.history[:2]
        state.history = hist
        return dict(samples=samples, lengths=out.lengths[0][lay.position], tau=tau, state=state,
                    iterations=int(out.iterations[0]), evaluations=int(out.evaluations[0] % 1000000),
                    jacobians=int(out.evaluations[0] // 1000000), estimate=float(out.estimate[0]),
                    warm=warm is not None)

    def _controlled(self, actuation, control, warm, span_factor=None):
        opts = self.options
        problem = CosseratProblem(self, actuation, control, 0, span_factor=span_factor)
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
        fast = self._fast_lane(actuation, control, warm)
        if fast is None and warm is not None:
            fast = self._fast_lane(actuation, control, None)  # the cold row before the full strategy
        comp = self._compliance if actuation.wire_compliances is None else actuation.wire_compliances
        if fast is not None:
            return self._fast_shape(control, fast, comp)
        # the friction factors depend on the actuation only: once per solve, for every level
        factor = self.span_factors(actuation)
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

    def _fast_shape(self, control: WireControl, fast: dict, comp) -> Shape:
        plan = self.plan(1)
        info = dict(converged=True, iterations=fast["iterations"], residual=0.0, message="converged")
        extra = {"continuation_steps": 0, "active_set_rounds": 1, "rk4_steps": int(plan.steps_total), "level": 1,
                 "rk4_passes": fast["evaluations"], "sensitivity_passes": fast["jacobians"],
                 "error_estimate": fast["estimate"],
                 "warm_start": fast["warm"], "attempts": ["two levels in one kernel call"], "level_iterations": []}
        return self._assemble_shape(control, comp, plan, fast["samples"], fast["lengths"] + self.layout.s0, fast["tau"],
                                    np.zeros(self.catheter.wire_count, dtype=bool), info, extra, fast["state"])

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
            n_b, m_b, _, curv = RK.backbone_strains(states, plan.sample_tendons, kse, kbt, lay.offsets, tau_sorted)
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

    # --- many solves at once ---------------------------------------------------------------------
    def solve_batch(self, displacements=None, tensions=None, *, tip_forces=None, tip_moments=None,
                    gravity=None) -> BatchResult:
        """Many solves at once: tension-controlled rows in numba, in parallel over the batch.

        Rows under pure tension control (tip loads and gravity allowed) are solved by
        :func:`._kernels.solve_rows`: chunks of consecutive rows in parallel, each row
        warm-started from the previous one of its chunk, at the coarse and the nominal level
        with the same error estimate as :meth:`solve`. A row goes through :meth:`solve` instead
        (the full strategy: refinement, continuation, the whole plausibility gate and its
        warnings) when it did not converge there, its error estimate exceeds the tolerance,
        or its largest curvature makes a gate check or a warning possible (a wire folding,
        a section turning past 180 deg, disks touching, a strain limit). Rows with pull
        control use :meth:`solve` one by one, warm-started from the previous row.
        """
        cat = self.catheter
        D, T, F, M, g = batch_arrays(cat.wire_count, displacements, tensions, tip_forces, tip_moments, gravity)
        actuated_unguided = self._unguided[None, :] & (np.isfinite(D) | (np.nan_to_num(T) > 0))
        if np.any(np.isfinite(D)) or np.any(actuated_unguided):
            return super().solve_batch(displacements, tensions, tip_forces=tip_forces, tip_moments=tip_moments,
                                       gravity=gravity)
        if g is not None and cat.backbone.mass_per_length is None:
            raise ModelInputError("model 'cosserat': gravity needs backbone.density_kg_m3 in the design")
        import time

        start = time.perf_counter()
        B = D.shape[0]
        lay = self.layout
        opts = self.options
        T = np.nan_to_num(T)  # free wires carry no tension

        def row(b: int) -> Actuation:
            return Actuation(tensions=T[b], tip_force=F[b], tip_moment=M[b], gravity=g)

        if g is not None:
            f, point, y0 = self._loads(row(0))
        else:
            f, point, y0 = self._zero3, self._zero_points, self._y_base
        y_start = np.tile(y0, (B, 1))
        y_start[:, 12:15] = F + (f * (cat.length - lay.s0) + point.sum(axis=0))[None, :]
        # straight-shape moment balance, as _straight_moment, for every row
        v = (cat.length - lay.s0) * F
        if g is not None:
            v = v + (0.5 * (cat.length - lay.s0) ** 2 * f + (lay.disk_lever[:, None] * point).sum(axis=0))[None, :]
        X0 = np.column_stack([M[:, 0] - v[:, 1], M[:, 1] + v[:, 0], M[:, 2]])
        plan_c, plan_f = self.plan(0), self.plan(1)
        out = K.row_outputs(B, cat.wire_count, len(cat.sections))
        status, tip_p, tip_R, sec_R, strain = out.status, out.tip_position, out.tip_rotation, \
            out.section_rotations, out.strain
        no_samples, no_J2 = K.no_last_row_outputs()
        T_sorted = np.ascontiguousarray(T[:, lay.order])

        def run(first: int, last: int) -> None:
            K.solve_rows(X0, T_sorted, y_start, M, first, last, opts.tolerance, opts.max_iterations,
                         opts.pose_tolerance * cat.length, cat.length, lay.span_len, lay.span_rigid,
                         lay.span_nw, point, self._kse, self._kbt, f, lay.offsets, plan_c.span_steps,
                         plan_c.span_row, plan_f.span_steps, plan_f.span_row, plan_f.rows,
                         plan_f.section_rows, plan_f.row_tendons, plan_f.row_skip,
                         cat.backbone.outer_radius, *out, False, self._zero3, self._zero3, self._eye3,
                         self._eye3, no_samples, no_J2, True)

        in_parallel(run, B)
        elapsed = time.perf_counter() - start
        lengths = out.lengths[:, lay.position] + lay.s0
        redo = (status != 2) | ~np.all(np.isfinite(tip_p), axis=1) | ~np.all(lengths > 0, axis=1)
        redo |= self._batch_needs_full_gate(strain, T, tip_p)
        # per-section bends from the frames at the section ends (base frame = identity)
        prev = np.concatenate([np.broadcast_to(np.eye(3), (B, 1, 3, 3)), sec_R[:, :-1]], axis=1)
        theta, beta = bends_between(prev, sec_R)
        shortening = self._straight[None, :] - lengths
        out = dict(
            tip_positions=tip_p, tip_rotations=tip_R, bending_angles=theta, bending_directions=beta,
            tensions=T.copy(),
            displacements=wire_displacements(False, np.nan, shortening, self._compliance[None, :] * T),
            wire_lengths=lengths, max_strain=strain, solve_time=np.full(B, elapsed / max(B, 1)),
        )
        slack = np.zeros((B, cat.wire_count), dtype=bool)
        converged = np.ones(B, dtype=bool)
        reasons = [""] * B
        warnings: list[tuple[str, ...]] = [()] * B
        again = np.flatnonzero(redo)
        if again.size:
            # these rows go through the full strategy, one by one, warm-started along the way
            shapes, why, previous = [], [], None
            for b in again:
                try:
                    shape = self.solve(row(b), initial_guess=previous, on_failure="flag")
                    why.append("")
                except ConvergenceError as exc:
                    shape = None
                    why.append(str(exc))
                shapes.append(shape)
                if shape is not None and shape.info.converged:
                    previous = shape
            sub = BatchResult.from_shapes(self.name, shapes, cat, why)
            for key in out:
                out[key][again] = getattr(sub, key)
            slack[again] = sub.slack
            converged[again] = sub.converged
            for j, b in enumerate(again):
                reasons[b] = sub.reasons[j]
                warnings[b] = sub.warnings[j]
        return BatchResult(model=self.name, slack=slack, converged=converged, reasons=tuple(reasons),
                           warnings=tuple(warnings), **out)

    def _batch_needs_full_gate(self, strain, T, tip_p) -> NDArray[np.bool_]:
        """Rows whose largest curvature makes a gate check or a warning possible (they are
        solved again by :meth:`solve`); see :meth:`solve_batch`."""
        cat = self.catheter
        kappa = np.nan_to_num(strain, nan=np.inf) / cat.backbone.outer_radius
        limits = [1.0 / cat.wire_radii.max()]  # a wire can fold only where kappa r >= 1
        limits.append(math.pi / max(s.length for s in cat.sections))  # a section may turn past 180 deg
        # consecutive disks touch where the bend per gap closes it at the rim: kappa d / 2 >= 1
        limits.append(2.0 / max(s.disk_diameter for s in cat.sections))
        need = kappa >= 0.5 * min(limits)
        lim = cat.backbone.material.elastic_strain_limit
        if lim is not None:
            need |= strain >= 0.5 * lim
        for i, w in enumerate(cat.wires):
            if w.max_tension is not None:
                need |= T[:, i] > w.max_tension
            if w.elastic_strain_limit is not None and math.isfinite(w.axial_stiffness):
                need |= T[:, i] / w.axial_stiffness > w.elastic_strain_limit
        need |= np.linalg.norm(tip_p, axis=1) > cat.length * (1.0 + 1e-3)
        return need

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
            fast = self._fast_lane(actuation, control, warm)
            if fast is None and warm is not None:
                fast = self._fast_lane(actuation, control, None)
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
