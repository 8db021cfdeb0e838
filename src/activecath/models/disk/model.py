"""Disk-resolved statics: rigid disks, Cosserat rod gaps, wires as straight chords, capstan friction.

A real catheter is not a continuous rod with continuously routed wires: its wires run straight
between the holes of discrete disks, which changes both the bending (the lever arm of a chord
grows toward mid-gap, and a chord pulls the disk sideways) and the wire displacement, and the
wires rub on every hole. This model resolves exactly that.

Assumptions
-----------
- Every disk (``Catheter.disk_spans``) is a rigid straight piece of backbone of its thickness;
  the base plate is fixed. Between consecutive disks the backbone is a load-free Cosserat rod
  (bending, torsion, shear and extension from ``Backbone.bending_stiffness``,
  ``torsional_stiffness``, ``shear_stiffness``, ``axial_stiffness``; linear elastic, straight
  and untwisted when unloaded), integrated by the shared segment kernel
  (:mod:`._rod_kernels`, RK4, ``gap_steps`` steps per gap).
- A guided wire is a sequence of straight chords between the holes of consecutive disks (the
  faces of :func:`activecath.design.routing.wire_face_arc_lengths`), straight along the disk normal
  inside a thick disk's hole, ending at the upper face of its section's last disk. An
  unguided wire (``guided = false``) is one straight chord from the base plate's hole to its
  end disk's lower-face hole; it does not touch the disks in between. Below the base plate
  the wire runs straight down the axis to the puller (no wrap there).
- Wire tension acts on a disk where the wire changes direction and where it ends: force =
  tension_out x outgoing unit chord - tension_in x incoming unit chord at the hole, moment =
  hole offset x force about the backbone point.
- Friction (``Wire.friction_coefficient`` mu): at every hole the tension changes by the
  capstan law, ``tau_out = tau_in exp(-sigma mu phi)``, phi the wrap angle between the
  incoming and outgoing directions at that contact (for a thick disk: at its lower and at its
  upper face, with the hole's axis between them), sigma = +1 while the wire is being pulled
  (the wire slides toward the puller, so tension falls from the puller toward the tip) and -1
  while it is released. Between holes the tension is constant. ``Shape.wire_tensions`` is the
  tension at the puller.
- ``Actuation.wire_friction`` (the history-aware replay, :mod:`..history`) sets the sliding
  directions and coefficients instead (its wrap profile is not used: this model has the wrap at
  each hole from its own chords).
- Static friction (stick): a wire's sliding direction is set by how its command changed from
  the previous state of a quasi-static path (``initial_guess``, e.g. :meth:`Model.solve_path`):
  a larger tension or pull than before means pulling, a smaller one releasing, and an
  unchanged command keeps the previous direction (the wire stays on the branch it was on).
  Without a previous state every wire is taken as being pulled (loading from rest; option
  ``initial_sliding``). This is the boundary of the friction cone, not the stuck interior: a
  wire that is held while others move is assumed to stay at its last limit state.
- Wire stretch: the pull at the puller is the straight inside length minus the chord path
  length plus the stretch, ``integral tau ds / EA`` over the whole wire (free length at the
  puller's tension, every chord at its own tension; reference lengths), plus the wire's
  ``series_compliance`` times the puller's tension. Without friction this is ``tension x
  Catheter.wire_compliances``. A wire cannot push: a pull-controlled wire whose
  pull would need compression goes slack (zero tension), ``Shape.wire_slack``.
- Loads: tip force and moment (base frame) on the last disk; no gravity (refused).

Formulation and solver
----------------------
The total wrench of any cut through the backbone and the wire chords it crosses equals the tip
load (see :mod:`._kernels`), so the disk jump conditions need not be written out: in each
gap the backbone's force and moment at the gap start are found by a local Newton solve
(exact Jacobian from the segment sensitivities chained through the chord geometry and the
capstan law) given the chords' incoming directions and tensions, and the march goes on to the
next disk. This is shooting across the disks in which the base force n(0) is known in closed
form; the global unknowns are the total moment of a cut about the base origin (3; it is
``M_tip + p_tip x F_tip``, so it needs iterating only with a tip force), the tension of every
taut pull-controlled wire, and the end-hole position of every unguided wire. Their Jacobian is
exact too: forward tangents are carried through every local solve (implicit function theorem);
nothing is finite-differenced.

Residuals are in N, as in the ``cosserat`` model: the moment residual divided by the catheter
length, pull errors times ``EI / (r_i^2 L_i)``, unguided end-hole errors times ``EI / L_i^3``,
local force residuals as they are and local moment residuals over the catheter length.
``info.residual`` is the largest of them (global and local), ``info.tolerance`` the option
``tolerance`` (N).

The global problem is solved by the shared strategy (:mod:`.._strategy`): the one damped
Newton, the slack-wire active set (a taut wire with negative tension goes slack, a slack wire
whose path no longer fits its pull is taut again; a cycling slack set means several
equilibria), warm starts from ``initial_guess`` (``Shape.state``), and where a direct solve
fails, load continuation from the unloaded catheter with the slack set updated at every step
(``info.extra["continuation_steps"]``), which selects the equilibrium the loading path
reaches. The local first guesses of a trial point are predicted from the tangents of the last
accepted one.

Error control
-------------
As in the ``cosserat`` model: every solve is made at two resolution levels (each gap's RK4
steps halved for level 0, :attr:`DiskModel.gap_steps` at level 1, doubled at each further
level) and the Richardson estimate of the tip pose's discretization error,
``(|p_1 - p_0| + L |R_1 - R_0|_F / sqrt(2)) / 15``, must be within ``pose_tolerance * L``;
otherwise the next level is solved, up to ``max_steps_per_gap`` and the ``max_evaluations``
budget, after which the result is not converged and the reason says what was tried.

References
----------
D. C. Rucker and R. J. Webster III, "Statics and Dynamics of Continuum Robots With General
Tendon Routing and External Loading", IEEE T-RO 27(6):1033-1044, 2011,
doi:10.1109/TRO.2011.2160469 (the rod and its load-free segments).
P. Rao, Q. Peyron, S. Lilge, J. Burgner-Kahrs, "How to Model Tendon-Driven Continuum Robots
and Benchmark Modelling Performance", Front. Robot. AI 7:630245, 2021,
doi:10.3389/frobt.2020.630245 (disk-resolved tendon models with straight tendon segments).
The wire-hole friction is the capstan (Euler-Eytelwein) equation of textbook mechanics,
``T_out = T_in exp(mu phi)``, applied at every hole.
The paper this project starts from (Liu, Xu, Qi) does not model the disks or friction; it is
cited for the catheter it describes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...design.catheter import Catheter
from ...design.geometry import nearest_rotations
from ...design.routing import wire_face_arc_lengths
from .. import _strategy as S
from .._assemble import assemble, wire_displacements
from ..base import (
    DISPLACEMENT,
    TENSION,
    Actuation,
    Capabilities,
    Model,
    ModelInputError,
    Shape,
    SolverInfo,
    WireControl,
)
from ..model import Guess
from ..state import ModelState
from . import _kernels as K
from ._problem import DiskConstants, DiskProblem

__all__ = ["DiskModel", "DiskOptions", "DiskState", "HysteresisLoop"]


@dataclass(frozen=True, slots=True, kw_only=True)
class DiskOptions:
    """Numerical settings of the disk model.

    Parameters
    ----------
    max_step : float
        Largest RK4 step inside a gap, m.
    min_steps_per_gap : int
        RK4 steps per gap at least (each gap gets ``max(min, ceil(length / max_step))``).
    tolerance : float
        Newton tolerance on every residual, N (see the module's solver section).
    max_iterations : int
        Global Newton iterations per solve (per continuation step).
    local_max_iterations : int
        Newton iterations of each gap's local solve.
    max_continuation_steps : int
        Load steps allowed when a solve has to be ramped from zero.
    max_evaluations : int
        Work allowed per solve, continuation and error control included, in marches at the
        nominal resolution: bounds the cost of a case without a reachable equilibrium
        (reported as not converged).
    pose_tolerance : float
        Allowed discretization error of the tip pose, as a fraction of the catheter length
        (Richardson estimate; see the module's error control).
    max_steps_per_gap : int
        Most RK4 steps per gap the error control may refine to.
    error_control : bool
        Estimate the discretization error and refine (default). False solves at the nominal
        resolution only (no estimate; the plausibility gate still applies).
    initial_sliding : {"pull", "release"}
        Sliding direction of every wire when there is no previous state.
    friction : bool
        Apply the wires' ``friction_coefficient`` (False: frictionless whatever the design says).
    """

    max_step: float = 5e-3
    min_steps_per_gap: int = 2
    tolerance: float = 1e-10
    max_iterations: int = 40
    local_max_iterations: int = 30
    max_continuation_steps: int = 64
    max_evaluations: int = 4000
    initial_sliding: Literal["pull", "release"] = "pull"
    friction: bool = True
    pose_tolerance: float = 1e-6
    max_steps_per_gap: int = 1024
    error_control: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"max_step must be a finite number > 0 m, got {self.max_step!r}")
        if not (isinstance(self.min_steps_per_gap, int) and 1 <= self.min_steps_per_gap <= 10_000):
            raise ValueError(f"min_steps_per_gap must be an integer in 1..10000, got {self.min_steps_per_gap!r}")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"tolerance must be a finite number > 0 N, got {self.tolerance!r}")
        for name in ("max_iterations", "local_max_iterations", "max_continuation_steps", "max_evaluations"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not (math.isfinite(self.pose_tolerance) and self.pose_tolerance > 0):
            raise ValueError(f"pose_tolerance must be a finite number > 0, got {self.pose_tolerance!r}")
        if not (isinstance(self.max_steps_per_gap, int) and self.max_steps_per_gap >= 2):
            raise ValueError(f"max_steps_per_gap must be an integer >= 2, got {self.max_steps_per_gap!r}")
        if self.initial_sliding not in ("pull", "release"):
            raise ValueError(f"initial_sliding must be 'pull' or 'release', got {self.initial_sliding!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class DiskState(ModelState):
    """What a solve leaves for the next one on a path (``Shape.state``).

    Attributes
    ----------
    sliding : ndarray (n_wires,)
        +1 pulling, -1 releasing: the branch each wire is on.
    chord_tensions : ndarray (n_gaps, n_wires)
        Tension of each wire's chord across each gap, N (0 where the wire does not cross);
        with friction it varies along the wire.
    warm : WarmState
        The strategy's per-level solutions (unknowns, local gap solutions, Jacobians) for the
        next solve's warm start.
    wire_tensions, wire_displacements : ndarray (n_wires,)
        The solve's puller tensions (N) and pulls (m): the command the next solve's sliding
        directions are measured from (:meth:`DiskModel.sliding_directions`).
    """

    model: ClassVar[str] = "disk"
    sliding: NDArray[np.float64]
    chord_tensions: NDArray[np.float64]
    warm: S.WarmState | None = None
    wire_tensions: NDArray[np.float64] | None = None
    wire_displacements: NDArray[np.float64] | None = None

    def mismatch(self, model: Model) -> str | None:
        n = model.catheter.wire_count
        return (self.wrong_size("sliding", self.sliding, (n,))
                or (None if self.wire_tensions is None else self.wrong_size("wire_tensions", self.wire_tensions, (n,)))
                or (None if self.wire_displacements is None
                    else self.wrong_size("wire_displacements", self.wire_displacements, (n,))))


@dataclass(frozen=True, slots=True, kw_only=True)
class HysteresisLoop:
    """Loading and unloading branches of one wire's quasi-static actuation path.

    ``values`` are the commanded tensions (N) or pulls (m) in loading order; ``loading[k]``
    and ``unloading[k]`` are the shapes at ``values[k]`` on each branch.
    """

    wire: int
    mode: Literal["tension", "displacement"]
    values: NDArray[np.float64]
    loading: tuple[Shape, ...]
    unloading: tuple[Shape, ...]

    @property
    def loading_angles(self) -> NDArray[np.float64]:
        """Tip bending angle relative to the base on the loading branch, rad."""
        return np.array([s.tip_bend[0] for s in self.loading])

    @property
    def unloading_angles(self) -> NDArray[np.float64]:
        return np.array([s.tip_bend[0] for s in self.unloading])


class DiskModel(Model):
    """Disk-resolved statics with wire chords and capstan friction (see the module docstring).

    Examples
    --------
    >>> from activecath import Actuation, get_model
    >>> model = get_model("disk", "liu2020")
    >>> shape = model.solve(Actuation(tensions=[2.0, 0.0, 0.0]))
    >>> bool(shape.info.converged), shape.tip_position[0] > 0
    (True, np.True_)
    """

    name = "disk"
    capabilities = Capabilities(tip_force=True, tip_moment=True, gravity=False, wire_friction=True)
    State = DiskState
    Options = DiskOptions
    assumptions = (
        "rigid disks of the design's thickness; load-free Cosserat rod between disks",
        "wires are straight chords between the holes of consecutive disks (unguided: one chord)",
        "capstan friction at every hole, direction from the quasi-static history",
        "wire stretch integrates the tension along the wire; wires cannot push",
        "tip force and moment; no gravity",
    )
    references = (
        "Rucker & Webster, IEEE T-RO 27(6), 2011, doi:10.1109/TRO.2011.2160469",
        "Rao, Peyron, Lilge, Burgner-Kahrs, Front. Robot. AI 7, 2021, doi:10.3389/frobt.2020.630245",
    )
    options: DiskOptions
    parallel_batch = True  # the march over the disks releases the GIL

    def __init__(self, catheter: Catheter, options: DiskOptions | None = None, **kw):
        super().__init__(catheter, options, **kw)
        cat = self.catheter
        opts = self.options
        spans = cat.disk_spans
        self._spans = spans
        self._disk_t = spans[:, 1] - spans[:, 0]
        gaps = cat.gap_spans
        self._gaps = gaps
        self._gap_len = gaps[:, 1] - gaps[:, 0]
        if np.any(self._gap_len <= 0):
            raise ModelInputError(f"model {self.name!r}: every gap between disks must have a length > 0")
        nominal = np.maximum(opts.min_steps_per_gap, np.ceil(self._gap_len / opts.max_step - 1e-9))
        # level 0 halves every gap's steps (at least 1); level k has 2**k times as many
        self._coarse_steps = np.maximum(1, np.ceil(nominal / 2.0)).astype(np.int64)
        self.max_level = max(1, int(math.floor(math.log2(max(
            opts.max_steps_per_gap / float(self._coarse_steps.max()), 2.0)))))
        self._gap_steps = self.steps_at(1)
        self._levels: dict[int, dict] = {}
        bb = cat.backbone
        self._kse = np.array([bb.shear_stiffness, bb.shear_stiffness, bb.axial_stiffness])
        self._kbt = np.array([bb.bending_stiffness, bb.bending_stiffness, bb.torsional_stiffness])
        self._offsets = np.ascontiguousarray(cat.wire_offsets)
        ends = cat.section_ends[cat.wire_sections]
        self._end_disk = np.array(
            [int(np.flatnonzero(np.abs(spans[:, 1] - e) < 1e-12)[0]) for e in ends], dtype=np.int64
        )
        self._guided = np.array([w.guided for w in cat.wires], dtype=np.bool_)
        self._mu = np.array([w.friction_coefficient for w in cat.wires]) if opts.friction else np.zeros(cat.wire_count)
        self._free = np.array([w.free_length for w in cat.wires])
        ea = np.array([w.axial_stiffness for w in cat.wires])
        self._inv_ea = np.where(np.isinf(ea), 0.0, 1.0 / ea)
        self._series = np.array([w.series_compliance for w in cat.wires])
        self._straight = cat.wire_inside_lengths
        self._lever = cat.length
        EI = bb.bending_stiffness
        self._pull_scale = cat.wire_pull_stiffness
        self._hole_scale = EI / self._straight**3
        self._straight_holes = np.column_stack(
            [self._offsets[:, 0], self._offsets[:, 1], spans[self._end_disk, 0]]
        )
        self._faces = [wire_face_arc_lengths(cat, i) for i in range(cat.wire_count)]
        self._constants = DiskConstants(
            catheter=cat, gap_len=self._gap_len, disk_t=self._disk_t, coarse_steps=self._coarse_steps,
            max_level=self.max_level, offsets=self._offsets, end_disk=self._end_disk, guided=self._guided,
            free=self._free, kse=self._kse, kbt=self._kbt, inv_ea=self._inv_ea, series=self._series,
            straight=self._straight, lever=self._lever, pull_scale=self._pull_scale,
            hole_scale=self._hole_scale, straight_holes=self._straight_holes, tolerance=opts.tolerance,
            max_iterations=opts.max_iterations, local_max_iterations=opts.local_max_iterations,
        )

    # --- layout ----------------------------------------------------------------------------
    def steps_at(self, level: int) -> NDArray[np.int64]:
        """RK4 steps of every gap at resolution ``level`` (1 = nominal)."""
        return self._coarse_steps * (2**level)  # = DiskConstants.steps_at

    def _level(self, level: int) -> dict:
        """Sample arc lengths, sample map and wire rows at ``level`` (built once, then shared)."""
        found = self._levels.get(level)
        if found is None:
            steps = self.steps_at(level)
            s = self._sample_s(steps)
            found = self._levels.setdefault(level, {
                "s": s, "map": self._build_sample_map(steps),
                "wire_rows": [np.searchsorted(s, f - 1e-13) for f in self._faces]})
        return found

    def _sample_s(self, gap_steps) -> NDArray[np.float64]:
        s = []
        spans, gaps = self._spans, self._gaps
        for k in range(len(spans)):
            s.append(spans[k, 0])
            if self._disk_t[k] > 0:
                s.append(spans[k, 1])
            if k < len(gaps):
                n = int(gap_steps[k])
                a, e = gaps[k]
                s.extend(a + (e - a) * np.arange(1, n) / n)
        return np.array(s)

    def _build_sample_map(self, gap_steps) -> dict:
        """Where each output sample comes from (same order as :meth:`_sample_s`).

        ``row``: the row of :func:`._kernels.sample_gaps` whose wrench (and, off the
        disks, pose) it takes; ``face``/``disk``/``drop``: disk faces take the disk's pose,
        ``drop`` = distance below the upper face; ``rigid``: points of a rigid piece only (no
        rod curvature); the base plate's lower face and a thick tip's upper face are special.
        """
        start = np.concatenate([[0], np.cumsum(gap_steps + 1)[:-1]])
        row, face, disk, drop, rigid = [], [], [], [], []
        base_lower = tip_upper = -1
        n_disks = len(self._spans)
        last = n_disks - 1

        def add(r, is_face, k, d, is_rigid):
            row.append(r)
            face.append(is_face)
            disk.append(k)
            drop.append(d)
            rigid.append(is_rigid)

        for k in range(n_disks):
            t = self._disk_t[k]
            end_row = start[k - 1] + gap_steps[k - 1] if k > 0 else 0
            if t > 0:
                if k == 0:
                    base_lower = len(row)
                add(start[0] if k == 0 else end_row, True, k, t, k == 0)
                if k == last:
                    tip_upper = len(row)
                add(start[k] if k < last else end_row, True, k, 0.0, k == last)
            else:
                add(start[k] if k < last else end_row, True, k, 0.0, False)
            if k < last:
                for r in range(start[k] + 1, start[k] + gap_steps[k]):
                    add(r, False, k, 0.0, False)
        return {
            "row": np.array(row, dtype=np.int64), "face": np.array(face), "disk": np.array(disk, dtype=np.int64),
            "drop": np.array(drop), "rigid": np.array(rigid), "base_lower": base_lower, "tip_upper": tip_upper,
        }

    @property
    def gap_steps(self) -> NDArray[np.int64]:
        """RK4 steps of every gap at the nominal resolution (level 1; from ``max_step`` and
        ``min_steps_per_gap``, rounded up to an even number: level 0 has half)."""
        return self._gap_steps.copy()

    # --- history -----------------------------------------------------------------------------
    def _previous(self, previous: Guess | Shape | DiskState | None) -> DiskState | None:
        if isinstance(previous, Guess):
            return previous.state
        if isinstance(previous, Shape):
            return self.resolve_guess(previous).state
        return previous

    def sliding_directions(self, control: WireControl, previous: Guess | Shape | DiskState | None
                           ) -> NDArray[np.float64]:
        """+1 (pulling) or -1 (releasing) per wire, from the change of its command.

        Compared with the previous state's puller tension (tension control) or pull
        (displacement control); an unchanged command (within 1e-12 relative) or a free wire
        keeps the previous direction. Without a previous state: ``initial_sliding``.
        """
        state = self._previous(previous)
        n = self.catheter.wire_count
        start = 1.0 if self.options.initial_sliding == "pull" else -1.0
        if state is None:
            return np.full(n, start)
        sigma = state.sliding.copy()
        for i in range(n):
            if control.mode[i] == TENSION and state.wire_tensions is not None:
                before = state.wire_tensions[i]
            elif control.mode[i] == DISPLACEMENT and state.wire_displacements is not None:
                before = state.wire_displacements[i]
            else:
                continue
            change = control.value[i] - before
            scale = max(abs(control.value[i]), abs(before))
            if abs(change) > 1e-12 * scale + 1e-300:
                sigma[i] = 1.0 if change > 0 else -1.0
        return sigma

    # --- the solve -----------------------------------------------------------------------------
    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        opts = self.options
        state = guess.state
        if actuation.wire_friction is not None:
            # the history-aware loop's state (activecath.models.history): its sliding
            # directions and coefficients drive this model's own capstan law at every hole
            sigma = actuation.wire_friction.sliding.copy()
            mu = actuation.wire_friction.coefficients if self.options.friction else np.zeros_like(self._mu)
        else:
            sigma = self.sliding_directions(control, guess)
            mu = self._mu
        sm = sigma * mu
        held = control.displaced
        tau_fixed = np.where(control.tensioned, control.value, 0.0)
        pulls = np.where(held, control.value, 0.0)
        F = actuation.tip_force.astype(float)
        M = actuation.tip_moment.astype(float)
        problem = DiskProblem(self._constants, F, M, tau_fixed, pulls, held, sm, 0)
        loads = np.concatenate([control.value * (control.mode != 0), control.mode.astype(float), F, M, sm])
        result, warm = S.solve_controlled(
            problem, warm=None if state is None else state.warm, loads=loads,
            budget=S.Budget(float(opts.max_evaluations)),
            pose_tolerance=opts.pose_tolerance * self.catheter.length, length=self.catheter.length,
            max_continuation_steps=opts.max_continuation_steps, error_control=opts.error_control,
        )
        out = result.outcome
        aux = out.aux
        if aux is None:  # nothing was evaluated (no budget): the guess, marched once
            aux = out.problem.evaluate(out.problem.pack(out.g, out.taut), out.g, out.taut, 1.0, False)[2]
        tensions = np.where(held & ~out.taut, 0.0, aux.tau)
        slack = held & (~out.taut | (tensions <= 0.0))
        new_state = DiskState(sliding=sigma.copy(), chord_tensions=np.where(slack[None, :], 0.0, aux.tau_gap),
                              warm=warm)
        info = SolverInfo(
            converged=bool(out.ok),
            iterations=int(result.iterations),
            residual=float(max(out.residual, aux.local_res)),
            tolerance=opts.tolerance,
            message="converged" if out.ok else (out.reason or "did not converge"),
            extra={
                "continuation_steps": int(result.continuation_steps),
                "local_iterations": int(aux.local_it),
                "local_residual": float(aux.local_res),
                "sliding": sigma.tolist(),
                "tip_tensions": aux.tau_end.tolist(),
                "marches": int(result.evaluations),
                "level": int(out.problem.level),
                "gap_steps": out.problem.gap_steps.tolist(),
                "error_estimate": float(result.error_estimate),
                "attempts": list(out.tried),
                "level_iterations": [it for _, it, _ in result.per_level],
            },
        )
        return self._shape(aux, out.problem.level, tensions, slack, pulls, held, F, M, info, new_state)

    # --- output ------------------------------------------------------------------------------
    def _shape(self, mo, level, tensions, slack, pulls, held, F, M, info, state) -> Shape:
        cat = self.catheter
        p_disk, R_disk = mo.p_disk, mo.R_disk
        lv = self._level(level)
        rows = K.sample_gaps(mo.y_gaps, self._gap_len, self.steps_at(level), self._kse, self._kbt, p_disk,
                             R_disk, self._disk_t)
        mp = lv["map"]
        positions = rows[mp["row"], 0:3].copy()
        rotations = rows[mp["row"], 3:12].reshape(-1, 3, 3).copy()
        n_b = rows[mp["row"], 12:15].copy()
        m_b = rows[mp["row"], 15:18].copy()
        # RK4 samples inside a gap are orthonormal only to the scheme's order; report the
        # nearest rotations (two Newton-Schulz steps; the disk frames are already projected)
        rotations = nearest_rotations(rotations, steps=2)
        # disk faces: the disk's own (projected) frame, lower faces one thickness down the axis
        face, k = mp["face"], mp["disk"][mp["face"]]
        rotations[face] = R_disk[k]
        positions[face] = p_disk[k] - R_disk[k][:, :, 2] * mp["drop"][face, None]
        # base plate's lower face: the first gap's wrench carried over the rigid plate
        # (m' = -p' x n); the tip's upper face of a thick last disk carries the tip load
        if mp["base_lower"] >= 0:
            b = mp["base_lower"]
            m_b[b] += np.cross(p_disk[0] - positions[b], n_b[b])
        if mp["tip_upper"] >= 0:
            n_b[mp["tip_upper"]] = F
            m_b[mp["tip_upper"]] = M
        local_m = np.einsum("nji,nj->ni", rotations, m_b)
        curv = local_m / self._kbt
        curv[mp["rigid"]] = 0.0
        s = lv["s"]
        centers = p_disk - R_disk[:, :, 2] * (0.5 * self._disk_t)[:, None]
        stretch = mo.TL * self._inv_ea + self._series * mo.tau
        geometric = self._straight - mo.path
        displacements = wire_displacements(held, pulls, geometric, stretch)
        state = replace(state, wire_tensions=tensions.copy(), wire_displacements=displacements.copy())
        wire_rows = lv["wire_rows"]

        def paths(shape: Shape):
            return tuple(positions[idx] + rotations[idx] @ w.offset
                         for idx, w in zip(wire_rows, cat.wires, strict=True))

        return assemble(
            model=self.name, catheter=cat, s=s.copy(), positions=positions, rotations=rotations,
            wire_lengths=mo.path.copy(), wire_displacements=displacements, wire_tensions=tensions,
            wire_slack=slack, info=info, state=state, wire_routing="chord",
            disk_positions=centers, disk_rotations=R_disk.copy(), wire_paths=paths,
            curvatures=curv, internal_forces=n_b, internal_moments=m_b,
        )

    # --- friction path -----------------------------------------------------------------------
    def hysteresis_loop(
        self,
        wire: int,
        values: ArrayLike,
        *,
        mode: Literal["tension", "displacement"] = "tension",
        actuation: Actuation | None = None,
        on_failure: Literal["raise", "flag"] = "raise",
    ) -> HysteresisLoop:
        """Load one wire through ``values`` and back: the two branches of its friction loop.

        Parameters
        ----------
        wire : int
            0-based wire index.
        values : array_like
            Increasing commanded tensions (N) or pulls (m), starting where the loop starts.
        mode : {"tension", "displacement"}
        actuation : Actuation, optional
            The other wires' control and the tip loads (held fixed); default: others free.

        Returns
        -------
        HysteresisLoop
            ``loading[k]`` and ``unloading[k]`` at ``values[k]``. The unloading branch starts
            from the last loading state (its first step has an unchanged command, so it is
            that state: the loop closes at the top) and ends at ``values[0]``.
        """
        nw = self.catheter.wire_count
        if not (isinstance(wire, (int, np.integer)) and 0 <= wire < nw):
            raise ModelInputError(f"model {self.name!r}: wire must be an index in 0..{nw - 1}, got {wire!r}")
        if mode not in ("tension", "displacement"):
            raise ModelInputError(f"model {self.name!r}: mode must be 'tension' or 'displacement', got {mode!r}")
        vals = np.asarray(values, dtype=float).ravel()
        if vals.size < 2 or not np.all(np.isfinite(vals)) or np.any(np.diff(vals) <= 0):
            raise ModelInputError(
                f"model {self.name!r}: values must be at least two finite, strictly increasing numbers"
            )
        if mode == "tension" and vals[0] < 0:
            raise ModelInputError(f"model {self.name!r}: values (tensions) must be >= 0 N")
        base = actuation or Actuation()
        disp = np.full(nw, np.nan) if base.displacements is None else base.displacements.copy()
        tens = np.full(nw, np.nan) if base.tensions is None else base.tensions.copy()
        if base.displacements is None and base.tensions is None:
            tens = np.zeros(nw)
        disp[wire] = np.nan
        tens[wire] = np.nan

        def act(v: float) -> Actuation:
            d, t = disp.copy(), tens.copy()
            (t if mode == "tension" else d)[wire] = v
            return Actuation(displacements=d, tensions=t, tip_force=base.tip_force, tip_moment=base.tip_moment)

        loading = self.solve_path([act(v) for v in vals], on_failure=on_failure)
        unloading: list[Shape] = []
        previous = loading[-1]
        for v in vals[::-1]:
            previous = self.solve(act(v), initial_guess=previous, on_failure=on_failure)
            unloading.append(previous)
        return HysteresisLoop(wire=int(wire), mode=mode, values=vals, loading=tuple(loading),
                              unloading=tuple(unloading[::-1]))
