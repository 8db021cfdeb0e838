"""Multibody simulation on MuJoCo: the paper's Adams model, generated from any design file.

Liu, Xu and Qi (Sec. IV, Figs. 6 and 8) validate their kinematics with an Adams multibody model:
the bottom plate is fixed, the wires are fixed to the top plate and touch the middle plates,
and one wire is pulled until the catheter bends to 0, 5, 15, 30, 45 and 60 deg. This module
builds the same simulation on MuJoCo (Apache-2.0) from a :class:`~activecath.design.Catheter`:

- rigid disks with mass and inertia from their geometry and density (the backbone's when the
  section gives no ``disk_density``), the fixed base plate welded to the world;
- the backbone between disks as a chain of rigid links (``links_per_gap`` per gap), each joint
  with the beam's stiffness: EI/h in bending about both axes, GJ/h in torsion (h = link
  length). The default joint is a ball joint (isotropic bending) in series with a torsion
  hinge that brings the twist stiffness to GJ/h; ``joint="hinges"`` gives the three hinges of
  the engine notes (x, y, z), whose Cardan coupling makes the bend slightly anisotropic (see
  :mod:`._layout` for both);
- every wire a spatial tendon through sites at its hole points on every disk face (guided) or
  only on the base plate and its end disk (unguided). Adams' wire-to-plate contact is this
  tendon-through-holes constraint; the holes are frictionless points (MuJoCo has no tendon
  friction: use the ``disk`` model for friction along the wire);
- optional rigid obstacles (:class:`PlaneObstacle`, :class:`TubeObstacle`, :class:`LumenObstacle`)
  with Coulomb friction through MuJoCo's soft contacts.

The MuJoCo model is built in code (``mujoco.MjSpec``, :mod:`._spec`) once per model object and
never written to afterwards; every solve works in its own workspace (:mod:`._statics`), so one
model can serve many threads. A design whose chain would be too big to build is refused up
front with the estimate and the option to change (:func:`._layout.chain_size`,
``max_dof``); masses and inertias too small for MuJoCo are floored (:mod:`._layout`; statics do
not depend on them).

Actuation and statics
---------------------
*Tension control* sets a wire's tension; a free wire has none. *Pull control* sets the pull at
the puller, which is the geometric shortening of the wire's path plus its own stretch
(compliance L_wire/EA); a wire cannot push: where the pull leaves it slack its tension is zero.

The quasi-static solve (:mod:`._statics`) is a damped Newton root find of the generalized force
balance at rest ``qfrc_passive - J_L^T tau + J_tip^T (f, m) + M J_com^T g = 0`` (``J_L`` the
tendon Jacobians) together with the stroke of every taut pulled wire,
``(L0 - L) + tau L_wire/EA = pull``, whose tension is an unknown. It is solved by the
shared strategy (:mod:`.._strategy`, the problem in :mod:`._problem`): the Jacobian is finite
differences in the joint coordinates (positions updated with ``mj_integratePos``; carried by
Broyden's update while the steps contract, since each one costs a force evaluation per degree
of freedom) and exact in the tensions. Which pulled wires are taut comes from the linearized
chain (a cold start) or the warm start, then the strategy's active set; a failed Newton falls
back on a cold start and load continuation, all within a work budget (``max_jacobians``). The
force tolerance ``force_tolerance`` is in N·m (every degree of freedom is rotational, so the
residual is a joint torque). With obstacles (contacts), the solve instead settles the damped
dynamics (``integrator``, default ``implicitfast``) with MuJoCo's actuators on a private copy
of the model: a pull is then a tendon length servo of stiffness ``servo_stiffness`` in series
with the wire's stretch, ``tension = kp (ctrl - (L0 - L))`` with
``kp = 1 / (L_wire/EA + 1/servo_stiffness)``, whose set point is corrected for the stroke the
servo absorbs. The same servo drives the time history and the exported MJCF;
``info.extra["servo_absorbed_stroke"]`` reports what it would swallow at the solved tension.
``info.converged`` is true only when the force tolerance, the stroke tolerance, the force limit
and the taut/slack set are all met. The statics apply no tension limit while solving and check
the result against ``force_limit``.

Assumptions: rigid disks; an elastic, shear-rigid, inextensible backbone lumped into joints;
frictionless wire holes; the wire straight between holes; linear-elastic wire stretch.

Symbols
-------
=======  ==================================  =====================================
code     meaning                             paper / source
=======  ==================================  =====================================
q        joint coordinates: torsion hinge    Adams' flexible skeleton (Sec. IV)
         and ball quaternion (or 3 hinges)
kp       pull servo gain (wire in series)    -
L0, L    straight / current tendon length    l, l_i in eqs. (5)-(7)
tau      wire tension                        P in (A.16)
=======  ==================================  =====================================

References
----------
Liu, Xu, Qi, "Simulation and Kinematic Modelling of a Wire-driven Active Interventional
Catheter for PCI", Sec. IV, Table I, Figs. 6, 8.
Todorov, Erez, Tassa, "MuJoCo: A physics engine for model-based control", IROS 2012,
doi:10.1109/IROS.2012.6386109.
Howell, "Compliant Mechanisms" (Wiley 2001): pseudo-rigid-body models.
"""

from __future__ import annotations

import contextlib
import copy
import os
import threading
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import fields
from typing import Any, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ...design.catheter import Catheter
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
    section_bends,
)
from ..model import Guess
from ._history import PullHistory, run_pull_history
from ._layout import ChainLayout, ChainSize, chain_layout, chain_size, dof_for_memory
from ._options import MultibodyOptions
from ._problem import polish, solve_statics
from ._quiet import quiet_mujoco
from ._spec import MjcfExport, MjcfReloadWarning, chain_spec, mjcf_text
from ._state import MultibodyState
from ._statics import Chain, Workspace

__all__ = [
    "MjcfExport",
    "MjcfReloadWarning",
    "MultibodyModel",
    "MultibodyOptions",
    "export_mjcf",
    "mjcf_from_catheter",
    "simulate_pull",
]


def wire_servo_gain(catheter: Catheter, servo_stiffness: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gain of each wire's pull servo: the wire (compliance ``c = L/EA``) in series with the
    servo (``1 / servo_stiffness``), N/m."""
    return 1.0 / (catheter.wire_compliances + 1.0 / np.asarray(servo_stiffness, float))


def _physical_memory() -> float | None:
    """Bytes of RAM on this machine (None where the OS does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


class MultibodyModel(Model):
    """Disk-and-joint chain on MuJoCo (see the module docstring).

    Accepts pull, tension and mixed control, tip force and moment, gravity.

    Attributes
    ----------
    layout : ChainLayout
        Where every body, joint, mass and wire site sits.
    size : ChainSize
        The chain's size and the estimates it was admitted with.
    spec : mujoco.MjSpec
        The model as built (export it with :meth:`mjcf`).
    mj_model : mujoco.MjModel
        The compiled model, shared by every solve and never written to.

    Examples
    --------
    >>> import numpy as np
    >>> from activecath import Actuation, get_model
    >>> model = get_model("multibody", "liu2020")
    >>> shape = model.solve(Actuation(tensions=[5.0, 0.0, 0.0]))
    >>> shape.info.converged
    True
    >>> round(float(np.degrees(shape.tip_bend[0])), 1)
    28.8
    """

    name = "multibody"
    capabilities = Capabilities(tip_force=True, tip_moment=True, gravity=True)
    State = MultibodyState
    Options = MultibodyOptions
    assumptions = (
        "rigid disks; the fixed base plate is welded to the world (paper Sec. IV, Fig. 6)",
        "backbone gaps as rigid links joined by joints of stiffness EI/h (bending), GJ/h (torsion)",
        "wires are frictionless spatial tendons, straight between their hole points",
        "pull = tendon length servo in series with the wire stretch L/EA; a wire cannot push",
    )
    references = (
        "Liu, Xu, Qi, wire-driven active interventional catheter for PCI, Sec. IV, Figs. 6, 8",
        "Todorov, Erez, Tassa, MuJoCo, IROS 2012, doi:10.1109/IROS.2012.6386109",
    )
    #: Tendons run as chords between their hole sites, not along the backbone at their offset.
    offset_routing = False
    batch_warm_start = False  # its settle tolerance lets a warm start land a few nm away
    options: MultibodyOptions

    def __init__(self, catheter: Catheter, options: MultibodyOptions | None = None, **kw: Any) -> None:
        super().__init__(catheter, options, **kw)
        self._prepare()
        self._build()

    @classmethod
    def spec_only(cls, catheter: Catheter, **options: Any) -> MultibodyModel:
        """The model's chain and ``MjSpec`` without compiling it: enough to export MJCF (fast
        for long chains, whose compile time grows with the cube of their size), not to solve."""
        self = cls.__new__(cls)
        Model.__init__(self, catheter, None, **options)
        self._prepare()
        return self

    def _prepare(self) -> None:
        """Check the options against the design, estimate the size, lay out the chain and
        build its ``MjSpec`` (nothing compiled yet)."""
        cat = self.catheter
        opts = self.options
        bb = cat.backbone
        if opts.joint == "ball" and not bb.torsional_stiffness < bb.bending_stiffness:
            raise ModelInputError(
                "model 'multibody': options.joint = 'ball' needs GJ < EI (Poisson ratio > 0); "
                "use joint='hinges'"
            )
        self._solver = opts.solver if opts.solver != "auto" else ("settle" if opts.obstacles else "newton")
        if opts.obstacles and self._solver == "newton":
            raise ModelInputError(
                "model 'multibody': options.solver = 'newton' cannot handle obstacles (contacts); "
                "use 'settle' or 'auto'"
            )
        self.size: ChainSize = chain_size(cat, opts.links_per_gap, opts.joint)
        self._refuse_oversized(self.size)
        self.layout: ChainLayout = chain_layout(cat, opts.links_per_gap)
        flex = np.cumsum(cat.flexible_lengths)[cat.wire_sections]
        seen = bb.bending_stiffness / (cat.wire_radii**2 * flex)
        self.servo_stiffness = (
            np.full(cat.wire_count, opts.servo_stiffness) if opts.servo_stiffness is not None else 1e4 * seen
        )
        self.catheter_stiffness_seen_by_wire = seen
        self._kp = wire_servo_gain(cat, self.servo_stiffness)
        self.spec = chain_spec(
            self.layout,
            servo_gain=self._kp,
            force_limit=opts.force_limit,
            damping_time=opts.damping_time,
            timestep=opts.timestep,
            integrator=opts.integrator,
            joint=opts.joint,
            obstacles=opts.obstacles,
        )

    def _build(self) -> None:
        """Compile the spec once and index what the results are read from."""
        cat, opts, lay = self.catheter, self.options, self.layout
        self.mj_model = self._compile()
        m = self.mj_model
        self._force_tol = (
            opts.force_tolerance
            if opts.force_tolerance is not None
            else 1e-9 * float(min(lay.bending_stiffness.min(), lay.torsional_stiffness.min()))
        )
        self._L0 = cat.wire_inside_lengths
        self._c = cat.wire_compliances
        self._index(m)
        self._chain = Chain(
            tip_body=self._tip_body, tip_site=self._tip_site, base_body=int(self._body_ids[0]),
            tendon_entry=self._tendon_entry, tendon_row=self._tendon_row, tendon_col=self._tendon_col,
            rest_lengths=self._L0, compliance=self._c, force_tolerance=self._force_tol,
            stroke_tolerance=opts.stroke_tolerance, force_limit=opts.force_limit,
        )
        # MjData for the statics, one per concurrent solve, reused (an MjData costs ~1 ms).
        self._data_pool: list[mujoco.MjData] = []
        self._pool_lock = threading.Lock()

    # --- building ---------------------------------------------------------------------------
    def _refuse_oversized(self, size: ChainSize) -> None:
        """A chain too big to build here is refused with the estimate and what to change."""
        opts = self.options
        per_joint = 4 if opts.joint == "ball" else 3
        gaps = size.joints // opts.links_per_gap
        memory = _physical_memory()
        too_big = size.dof > opts.max_dof
        no_room = memory is not None and size.memory > 0.8 * memory
        if not (too_big or no_room):
            return
        budget = opts.max_dof
        if no_room:
            # the largest chain whose estimate fits in 80 % of this machine's memory
            budget = min(budget, dof_for_memory(0.8 * memory))
        fit = budget // max(gaps * per_joint, 1)
        if fit >= 1:
            hint = f"lower options.links_per_gap to {fit} or less"
        else:
            hint = (f"even links_per_gap = 1 gives {gaps * per_joint:,} degrees of freedom for its {gaps:,} "
                    f"disk gaps: use the 'disk' or 'cosserat' model for this design")
        if too_big:
            why = f"above options.max_dof = {opts.max_dof:,}"
            hint += " (or raise options.max_dof)"
        else:
            why = f"more than this machine's memory allows ({memory / 1e9:.3g} GB)"
        raise ModelInputError(f"model 'multibody': the chain of this design would have {size.describe()}, "
                              f"{why}; {hint}")

    def _compile(self) -> mujoco.MjModel:
        """Compile the spec; MuJoCo's refusal becomes a plain-words :class:`ModelInputError`."""
        try:
            with quiet_mujoco():
                return self.spec.compile()
        except MemoryError as exc:
            raise ModelInputError(
                f"model 'multibody': out of memory building the chain ({self.size.describe()}); "
                "lower options.links_per_gap or options.max_dof") from exc
        except Exception as exc:  # MuJoCo's compiler text is not for users (it stays on __cause__)
            raise ModelInputError(
                f"model 'multibody': MuJoCo cannot build the chain of this design ({self.size.bodies:,} "
                f"bodies); try options.joint = 'hinges' or another options.links_per_gap, or the "
                f"'disk' model") from exc

    def _index(self, m: mujoco.MjModel) -> None:
        """MuJoCo ids of the bodies, sites and samples the results are read from."""
        lay = self.layout
        cat = self.catheter
        body_id = mujoco.mjtObj.mjOBJ_BODY
        site_id = mujoco.mjtObj.mjOBJ_SITE
        ids = np.array([mujoco.mj_name2id(m, body_id, "base" if b == 0 else f"link{b}")
                        for b in range(lay.body_count)])
        self._body_ids = ids  # obstacle bodies come first, so ids are looked up by name
        self._s = lay.sample_s
        body = lay.body_of(self._s, distal=True)
        self._sample_body = ids[body]
        self._sample_dz = self._s - lay.body_origin_s[body]
        self._sample_joint = np.full(len(self._s), -1)
        nearest = np.clip(np.searchsorted(self._s, lay.joint_s - 1e-12), 0, len(self._s) - 1)
        self._sample_joint[nearest] = np.arange(lay.joint_count)
        self._joint_parent = ids[:-1]
        self._joint_child = ids[1:]
        self._disk_body = ids[lay.disk_body]
        self._disk_dz = cat.disk_centers - lay.body_origin_s[lay.disk_body]
        self._site_ids = tuple(
            np.array([mujoco.mj_name2id(m, site_id, f"w{i + 1}_{k}") for k in range(len(faces))])
            for i, (_, faces) in enumerate(lay.wire_sites)
        )
        self._tip_body = int(ids[-1])
        self._tip_site = mujoco.mj_name2id(m, site_id, "tip")
        # MuJoCo keeps the tendon Jacobians in sparse rows; where each entry sits.
        entries = [np.arange(a, a + n) for a, n in zip(m.ten_J_rowadr, m.ten_J_rownnz, strict=True)]
        self._tendon_entry = np.concatenate(entries).astype(np.int64)
        self._tendon_row = np.repeat(np.arange(m.ntendon), m.ten_J_rownnz)
        self._tendon_col = m.ten_J_colind[self._tendon_entry].astype(np.int64)

    def _configured_copy(self, control: WireControl, actuation: Actuation, *, statics: bool) -> mujoco.MjModel:
        """A private copy of the model with its actuators set for ``control`` and its gravity,
        for the dynamics (settle solver, pull history); the shared model is never written."""
        m = copy.copy(self.mj_model)
        limit = self.options.force_limit
        m.actuator_ctrllimited[:] = 0  # the file's control range is for the viewer's sliders
        # The settle statics lift the tension limit (a clamped servo has no stiffness; the
        # result is checked against it afterwards); the time history keeps it.
        m.actuator_forcerange[:, 0] = -1e300 if statics else -limit
        for i, mode in enumerate(control.mode):
            if mode == TENSION:
                m.actuator_gainprm[i, 0] = -1.0  # force = -ctrl: ctrl is the tension
                m.actuator_biasprm[i, :3] = 0.0
            elif mode != DISPLACEMENT:
                m.actuator_gainprm[i, 0] = 0.0  # a free wire
                m.actuator_biasprm[i, :3] = 0.0
        m.opt.gravity[:] = 0.0 if actuation.gravity is None else actuation.gravity
        return m

    @contextlib.contextmanager
    def _workspace(self, control: WireControl, actuation: Actuation) -> Iterator[Workspace]:
        """A workspace for one solve: pooled data of the shared model (statics), or a
        configured private copy and its data (settle)."""
        if self._solver == "settle":
            m = self._configured_copy(control, actuation, statics=True)
            yield Workspace(self._chain, m, mujoco.MjData(m), control, actuation, contacts=True,
                            max_jacobians=self.options.max_jacobians)
            return
        with self._pool_lock:
            d = self._data_pool.pop() if self._data_pool else None
        if d is None:
            d = mujoco.MjData(self.mj_model)
        try:
            yield Workspace(self._chain, self.mj_model, d, control, actuation, contacts=False,
                            max_jacobians=self.options.max_jacobians)
        finally:
            with self._pool_lock:
                self._data_pool.append(d)

    # --- solving ----------------------------------------------------------------------------
    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        opts = self.options
        limit = opts.force_limit
        if np.any(np.where(control.tensioned, control.value, 0.0) > limit):
            raise ModelInputError(f"model 'multibody': actuation.tensions exceed options.force_limit = {limit:g} N")
        with quiet_mujoco():
            with self._workspace(control, actuation) as ws:
                shape = self._solve_in(ws, control, guess.state)
            if guess.state is None or shape.info.converged or self._solver == "newton":
                return shape  # (the strategy has tried a cold start itself)
            # A warm start never does worse than a cold one: retry from the straight catheter.
            with self._workspace(control, actuation) as ws:
                cold = self._solve_in(ws, control, None)
            if cold.info.converged or cold.info.residual < shape.info.residual:
                shape = cold
            extra = dict(shape.info.extra, warm_start="failed; retried from the straight catheter")
            return shape.with_info(extra=extra)

    def _solve_in(self, ws: Workspace, control: WireControl, state: MultibodyState | None) -> Shape:
        opts = self.options
        m, d = ws.m, ws.d
        q = m.qpos0.copy()  # the straight catheter (unit quaternions for ball joints)
        tensions_guess = None  # cold: the linearized chain's taut set
        if state is not None:  # checked to fit this chain by Model.resolve_guess
            q = np.array(state.qpos, dtype=np.float64)
            mujoco.mj_normalizeQuat(m, q)
            same = state.mode is not None and np.array_equal(state.mode, control.mode)
            ws.ramp_from = np.array(state.ctrl) if same and state.ctrl is not None else None
            if same:
                tensions_guess = np.maximum(np.nan_to_num(state.tensions), 0.0)
        held = control.displaced
        target = np.where(held, control.value, 0.0)
        settled = True
        corrections = 0
        continuation_steps = active_rounds = 0
        if self._solver == "newton":
            q, iterations, settled, continuation_steps, active_rounds = solve_statics(
                ws, q, tensions_guess, state is not None, force_tolerance=self._force_tol,
                stroke_tolerance=opts.stroke_tolerance, max_iterations=opts.max_iterations,
                max_jacobians=opts.max_jacobians)
        else:
            q, iterations, corrections = self._settle_with_servo(ws, q)
        F, _ = ws.balance(q, ws.tensions[ws.taut])
        res = float(np.max(np.abs(F), initial=0.0))
        tau = ws.tensions.copy()
        shortening = self._L0 - d.ten_length
        # A taut pulled wire meets its pull; a slack one has slack to spare (shortening >= pull).
        err = np.where(tau > 0, np.abs(shortening + self._c * tau - target), np.maximum(target - shortening, 0.0))
        stroke_error = float(np.max(np.where(held, err, 0.0), initial=0.0))
        absorbed = np.where(held, tau / self.servo_stiffness, 0.0)
        ok_force = res <= self._force_tol
        ok_stroke = stroke_error <= opts.stroke_tolerance
        ok_limit = bool(np.all(tau <= opts.force_limit))
        converged = ok_force and ok_stroke and ok_limit and settled
        budget = "" if ws.budget_left else f" (work budget options.max_jacobians = {opts.max_jacobians} used up)"
        if ws.linear_peak > opts.force_limit:
            budget += (f"; about the straight pose these pulls need {ws.linear_peak:.3g} N, above options.force_limit"
                       f" = {opts.force_limit:g} N: pulls that shorten every wire of a section would have to "
                       "compress the backbone, which this model keeps inextensible")
        if converged:
            message = "converged"
        elif ws.unstable:
            message = (f"the damped dynamics became unstable while settling (residual {res:.3g} N·m); "
                       "try a smaller options.timestep or a larger options.damping_time")
        elif not ok_force:
            tried = (f"{iterations} Newton iterations, {continuation_steps} load continuation steps"
                     if self._solver == "newton" else f"{iterations} settle steps and Newton iterations")
            message = f"force balance not met after {tried}{budget} (residual {res:.3g} N·m)"
            if np.any(held) and tau.max() > opts.force_limit:
                message += (f"; the pulled wires' tension ran up to {tau.max():.3g} N: the pull may be "
                            "more than the chain can shorten the wire")
        elif not ok_limit:
            message = (f"a pulled wire needs {tau.max():.4g} N, above options.force_limit = "
                       f"{opts.force_limit:g} N")
        elif not settled:
            message = "the set of taut and slack wires did not settle"
        else:
            message = f"pulled wire stroke off by {stroke_error:.3g} m{budget}"
        penetration = float(max(0.0, -float(np.min(d.contact.dist[: d.ncon], initial=0.0)))) if ws.contacts else 0.0
        info = SolverInfo(
            converged=bool(converged),
            iterations=iterations,
            residual=res,
            tolerance=self._force_tol,
            message=message,
            extra={
                "solver": self._solver,
                "residual_units": "N·m (largest out-of-balance joint torque)",
                "jacobians": ws.jacobians,
                "force_evaluations": ws.evaluations,
                "continuation_steps": continuation_steps,
                "active_set_rounds": active_rounds,
                "servo_corrections": corrections,
                "servo_stiffness": self.servo_stiffness.copy(),
                "servo_absorbed_stroke": absorbed,
                "stroke_error": stroke_error,
                "stroke_tolerance": opts.stroke_tolerance,
                "nominal_density": self.layout.nominal_density,
                "floored_bodies": int(self.layout.floored.sum()),
                "max_penetration": penetration,
            },
        )
        return self._shape_from_state(d, tau, info, pulls=np.where(held, target, np.nan), ctrl=ws.ctrl.copy(),
                                      mode=control.mode.copy())

    def _settle_with_servo(self, ws: Workspace, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], int, int]:
        """The settle solver (obstacles): damped dynamics with the pull servos, polished by
        Newton on the balance at rest; the servo set points are corrected for the stroke the
        servos absorb (a fixed point contracting by the servo-to-catheter compliance ratio)."""
        opts = self.options
        d = ws.d
        held = ws.held
        target = np.where(held, ws.control.value, 0.0)
        iterations = corrections = 0
        for corrections in range(1, 8):  # noqa: B007 (reported)
            d.ctrl[:] = ws.ctrl
            q, res, it = ws.settle(q, self._force_tol, opts.max_settle_steps, opts.ramp_steps)
            if res > self._force_tol and not ws.unstable:
                # Contacts that chatter or creep (frictionless ones especially) settle slowly:
                # finish with Newton on the balance at rest, contacts included.
                q_polish, it_polish = polish(ws, q, force_tolerance=self._force_tol,
                                             stroke_tolerance=opts.stroke_tolerance,
                                             max_iterations=opts.max_iterations)
                it += it_polish
                F_polish, _ = ws.balance(q_polish, np.zeros(0))
                if float(np.max(np.abs(F_polish))) < res:
                    q = q_polish
            ws.ramp_from = ws.ctrl.copy()
            iterations += it
            ws.balance(q, np.zeros(0))
            tau = ws.tensions
            err = np.abs(self._L0 - d.ten_length + self._c * tau - target)
            stroke_error = float(np.max(np.where(held & (tau > 0), err, 0.0), initial=0.0))
            if ws.unstable or stroke_error <= opts.stroke_tolerance or not np.any(held):
                break
            # Correct the servo set point for the stroke the servo itself absorbs.
            ws.ctrl = np.where(held, target + tau / self.servo_stiffness, ws.ctrl)
        return q, iterations, corrections

    # --- results ----------------------------------------------------------------------------
    def _shape_from_state(self, d: mujoco.MjData, tensions: NDArray[np.float64], info: SolverInfo,
                          pulls: NDArray[np.float64], ctrl: NDArray[np.float64] | None = None,
                          mode: NDArray[np.int64] | None = None) -> Shape:
        """The one place this model builds a :class:`Shape` (through :func:`.._assemble.assemble`):
        from MuJoCo data whose kinematics and tendons are current, the wire tensions, the
        commanded pulls (NaN = not held), and for a static solve the servo set points and the
        control modes (its :class:`MultibodyState`)."""
        cat = self.catheter
        xpos, xmat = d.xpos, d.xmat.reshape(-1, 3, 3)
        b = self._sample_body
        rotations = xmat[b].copy()
        positions = xpos[b] + rotations[:, :, 2] * self._sample_dz[:, None]
        db = self._disk_body
        disk_R = xmat[db].copy()
        disk_p = xpos[db] + disk_R[:, :, 2] * self._disk_dz[:, None]
        paths = tuple(d.site_xpos[ids].copy() for ids in self._site_ids)
        lengths = d.ten_length.copy()
        tau = np.array(tensions, dtype=np.float64)
        held = np.isfinite(pulls)
        displacements = wire_displacements(held, np.nan_to_num(pulls), self._L0 - lengths, self._c * tau)
        slack = held & (tau <= 0.0)
        theta, beta = section_bends(cat, self._s, rotations)
        curv = np.zeros((len(self._s), 3))
        has = self._sample_joint >= 0
        if np.any(has):
            # The joint's relative rotation spread over its link: u = rotvec / h (the rotation
            # vector is the same in the parent and the child frame).
            j = self._sample_joint[has]
            rel = np.einsum("nji,njk->nik", xmat[self._joint_parent[j]], xmat[self._joint_child[j]])
            curv[has] = Rotation.from_matrix(rel).as_rotvec() / self.layout.link_length[j, None]
        return assemble(
            model=self.name,
            catheter=cat,
            s=self._s.copy(),
            positions=positions,
            rotations=rotations,
            disk_positions=disk_p,
            disk_rotations=disk_R,
            wire_paths=paths,
            wire_lengths=lengths,
            wire_displacements=displacements,
            wire_tensions=tau,
            wire_slack=slack,
            bending_angles=theta,
            bending_directions=beta,
            curvatures=curv,
            info=info,
            state=MultibodyState(qpos=d.qpos.copy(), tensions=tau.copy(), ctrl=ctrl, mode=mode),
        )

    # --- the paper's procedure --------------------------------------------------------------
    def pull_history(
        self,
        wire: int,
        speed: float,
        *,
        angles: Sequence[float] = (),
        times: Sequence[float] = (),
        max_pull: float | None = None,
        others: Literal["free", "hold"] = "free",
        quasi_static_tolerance: float = 1e-2,
    ) -> PullHistory:
        """Pull ``wire`` at constant ``speed`` from the straight catheter and record shapes.

        The paper's Adams run (Sec. IV, Fig. 8): the puller of one wire moves at constant speed
        through its servo while MuJoCo integrates the damped dynamics; shapes are recorded when
        the tip bend first reaches each of ``angles`` and at each of ``times`` (the step that
        crosses a target is redone with the fraction of the time step that lands on it, from
        a linear estimate).

        Parameters
        ----------
        wire : int
            0-based wire index.
        speed : float
            Puller speed, m/s, > 0.
        angles : sequence of float
            Tip bending angles to record, rad.
        times : sequence of float
            Times to record, s.
        max_pull : float, optional
            Stop when the puller has moved this far, m; default: 1.5 x the pull the
            constant-curvature model needs for the largest angle (stretch included), or the
            pull at the last requested time, or a quarter of the wire's inside length.
        others : {"free", "hold"}
            The other wires are let out (free) or held at zero pull by their servos.
        quasi_static_tolerance : float
            A recorded shape counts as converged (quasi-static) when its out-of-balance
            generalized force is below this fraction of the largest tendon generalized force.

        Returns
        -------
        PullHistory
            Recorded shapes carry ``info.residual`` = the out-of-balance joint torque (N·m,
            inertia plus damping) and ``info.tolerance`` = quasi_static_tolerance x the largest
            tendon joint torque; the servo is not corrected for its own absorbed stroke here
            (``servo_absorbed_stroke`` reports it). Every recorded shape has passed the
            plausibility gate.

        Raises
        ------
        ModelInputError
            Bad wire index, speed or targets.
        ConvergenceError
            The dynamics became unstable, or another numerical failure (plain words).
        """
        from ..base import ConvergenceError, numerical_failure

        try:
            with quiet_mujoco():
                return run_pull_history(self, wire, speed, angles=angles, times=times, max_pull=max_pull,
                                        others=others, quasi_static_tolerance=quasi_static_tolerance)
        except (ModelInputError, ConvergenceError):
            raise
        except Exception as exc:  # a numerical failure is never bad input
            raise numerical_failure(self.name, "pull history", exc) from exc

    def dynamics(self, actuation: Actuation | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """A private copy of the compiled model set up for ``actuation``'s control, and its data,
        to run MuJoCo's dynamics yourself (a navigation, a custom time history).

        Per wire as in :meth:`solve`: the actuator of a tension-controlled wire takes its tension
        (N) as ``ctrl``, that of a pulled wire the pull at the puller (m, through the servo), a
        free wire has none; ``ctrl`` starts at zero (set ``d.ctrl``). The actuators keep
        ``options.force_limit``; gravity is the actuation's. The shared model is never written,
        so this runs beside solves on other threads. Read results with :meth:`shape_from_data`.

        Parameters
        ----------
        actuation : Actuation, optional
            Only which wires are tension-, pull-controlled or free matters (default: every wire
            under tension control).
        """
        if actuation is None:
            actuation = Actuation(tensions=np.zeros(self.catheter.wire_count))
        control = self.check_actuation(actuation)
        m = self._configured_copy(control, actuation, statics=False)
        return m, mujoco.MjData(m)

    def shape_from_data(self, d: mujoco.MjData, info: SolverInfo) -> Shape:
        """The :class:`Shape` in data ``d`` of a :meth:`dynamics` copy, through the plausibility gate.

        Call ``mujoco.mj_forward`` first (positions, tendons and actuator forces current). The
        tensions are the actuators' forces; no pull is held (``wire_displacements`` are the
        actual pulls).
        """
        tau = np.maximum(-np.asarray(d.actuator_force), 0.0)
        shape = self._shape_from_state(d, tau, info, pulls=np.full(self.catheter.wire_count, np.nan))
        return self.gate(shape)

    def mjcf(self) -> str:
        """The model as MJCF text (MuJoCo's own writer; open it in MuJoCo's viewer)."""
        return self.export().xml

    def export(self) -> MjcfExport:
        """The model as MJCF text and the warnings that go with it (see :func:`export_mjcf`)."""
        xml, notes = mjcf_text(self.spec, self.layout.body_count, self.options.links_per_gap)
        return MjcfExport(xml=xml, warnings=notes)


# --- export -------------------------------------------------------------------------------------
def export_mjcf(catheter: Catheter, **options: Any) -> MjcfExport:
    """The multibody model of ``catheter`` as MJCF, with the warnings that go with it.

    Parameters
    ----------
    catheter : Catheter
    **options
        Any :class:`MultibodyOptions` field (``links_per_gap``, ``obstacles`` ...).

    Returns
    -------
    MjcfExport
        Actuator ``pull<i>`` takes the pull of wire i at its puller in metres (0 = straight
        catheter) and can only pull. ``warnings`` is not empty when MuJoCo's XML parser could
        not read the file back (a chain nested deeper than its limit): the message says
        which option to change.
    """
    return MultibodyModel.spec_only(catheter, **options).export()


def mjcf_from_catheter(catheter: Catheter, **options: Any) -> str:
    """MJCF text of the multibody model of ``catheter``, for MuJoCo's own viewer or scripts.

    Parameters
    ----------
    catheter : Catheter
    **options
        Any :class:`MultibodyOptions` field (``links_per_gap``, ``obstacles`` ...).

    Returns
    -------
    str
        A complete ``<mujoco>`` document in SI units; actuator ``pull<i>`` takes the pull of
        wire i at its puller in metres (0 = straight catheter), and can only pull.

    Warns
    -----
    MjcfReloadWarning
        MuJoCo's own XML parser could not load the text back (see :func:`export_mjcf`).

    Examples
    --------
    >>> import mujoco
    >>> from activecath import load_design
    >>> xml = mjcf_from_catheter(load_design("liu2020"), links_per_gap=2)
    >>> mujoco.MjModel.from_xml_string(xml).njnt   # a torsion hinge and a ball per joint
    16
    """
    result = export_mjcf(catheter, **options)
    for note in result.warnings:
        warnings.warn(note, MjcfReloadWarning, stacklevel=2)
    return result.xml


def simulate_pull(catheter: Catheter, wire: int, speed: float, **kwargs: Any) -> PullHistory:
    """The paper's procedure in one call: :meth:`MultibodyModel.pull_history` on a new model.

    Keyword arguments that are :class:`MultibodyOptions` fields configure the model; the rest
    go to :meth:`MultibodyModel.pull_history` (``angles``, ``times``, ``max_pull``, ``others``).
    """
    names = {f.name for f in fields(MultibodyOptions)}
    opts = {k: v for k, v in kwargs.items() if k in names}
    rest = {k: v for k, v in kwargs.items() if k not in names}
    return MultibodyModel(catheter, **opts).pull_history(wire, speed, **rest)
