"""The navigation's simulation: the MuJoCo scene, the insertion steps, steering and the record.

:func:`activecath.studies.vessels.navigate.navigate` runs one :class:`Run`; the physics and its
assumptions are described there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.units import MM
from ...models.base import BendTarget, ConvergenceError, Shape, SolverInfo, numerical_failure
from ._design_for import WIRE_SAFETY_FACTOR
from ._insertion_path import InsertionPath
from ._pathfit import bends_from_tangents, roll_about_tangent
from ._vessel import Vessel, VesselError

if TYPE_CHECKING:
    from ._navigation_types import NavigationOptions, NavigationResult

__all__ = ["Run", "disk_rim_points", "first_mode_damping_time"]

RIM_POINTS = 32  #: points on each face of a disk where its clearance is measured
STALL_STEPS = 5  #: steps without tip progress before the run stops
WALL_MARGIN = 2e-3  #: m of wall past the farthest the tip may go
MOVE_TIMES = 5.0  #: an insertion step takes this many damping times
HOLD_TIMES = 10.0  #: then the chain may take this many more to come to rest
SLOWER = 4  #: a suspect step is redone this many times slower
REDO_PENETRATION = 0.02e-3  #: m: a contact sunk deeper than this makes a step suspect
FRICTION_CONE = "elliptic"  #: MuJoCo's friction cone when the wall has friction
FRICTION_IMPRATIO = 100.0  #: frictional-to-normal impedance ratio when the wall has friction
PENETRATION_NOTE = 0.05e-3  #: m: a deeper penetration is said in the notes
PUSH_SHARE = 4  #: the insertion force is the mean over the last 1/PUSH_SHARE of a step's motion
#: Largest wall thickness as a share of (bend radius - lumen radius) where the path bends.
WALL_FOLD_SHARE = 0.8
MIN_WALL_THICKNESS = 0.05e-3  #: m: thinner tiles let a disk pass through in one time step


def wall_thickness_for(path: InsertionPath, rings: NDArray[np.float64], wanted: float) -> float:
    """The wall tiles' thickness, m: ``wanted``, or thinner where the path bends so tightly that
    tiles that thick would fold over on the inside of the bend (at most :data:`WALL_FOLD_SHARE` of
    bend radius less lumen radius, the fold check of
    :class:`~activecath.models.multibody.LumenObstacle` on the same ring polyline).

    Raises
    ------
    VesselError
        The path bends tighter than its lumen (never for a :class:`Vessel`, which refuses that).
    """
    pts = path.position(rings)
    radii = path.radius(rings)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    chord = np.diff(pts, axis=0) / steps[:, None]
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", chord[1:], chord[:-1]), -1.0, 1.0))
    bend_radius = 0.5 * (steps[1:] + steps[:-1]) / np.maximum(turn, 1e-300)
    room = float(np.min(bend_radius - radii[1:-1], initial=math.inf))
    thickness = min(wanted, WALL_FOLD_SHARE * room)
    if thickness < MIN_WALL_THICKNESS:
        i = int(np.argmin(bend_radius - radii[1:-1])) + 1
        raise VesselError(f"the path bends with radius {bend_radius[i - 1] / MM:.3g} mm at "
                          f"{rings[i] / MM:.1f} mm, too close to its lumen radius {radii[i] / MM:.3g} mm for a wall")
    return thickness


def disk_rim_points(catheter: Catheter, shape: Shape, n: int = RIM_POINTS) -> NDArray[np.float64]:
    """Points on the rims of both faces of every disk (its true cylinder), base frame, (k, 3)."""
    phi = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    rims = []
    for c, R, sec, (lo, hi) in zip(shape.disk_positions, shape.disk_rotations, catheter.disk_sections,
                                   catheter.disk_spans, strict=True):
        radius = 0.5 * catheter.sections[int(sec)].disk_diameter
        ring = radius * (np.cos(phi)[:, None] * R[:, 0] + np.sin(phi)[:, None] * R[:, 1])
        half = 0.5 * (hi - lo) * R[:, 2]
        rims.append(np.concatenate([c + ring + half, c + ring - half]))
    return np.concatenate(rims)


def first_mode_damping_time(catheter: Catheter, mass: float) -> float:
    """``2 / omega_1`` (s): the damping time that damps the first cantilever mode critically.

    ``omega_1 = 1.875^2 sqrt(EI / (mu L^4))`` (Euler-Bernoulli cantilever, uniform mass per
    length ``mu = mass / L``; the disks are lumped into ``mu``).
    """
    L = catheter.length
    EI = catheter.backbone.bending_stiffness
    omega = 1.875**2 * math.sqrt(EI / (mass / L * L**4))
    return 2.0 / omega


class Run:
    """One navigation: the MuJoCo scene, the steering and the record."""

    def __init__(self, catheter: Catheter, vessel: Vessel, target_s: float, options: NavigationOptions) -> None:
        from ...models.multibody import LumenObstacle, MultibodyModel

        self.catheter, self.vessel, self.options = catheter, vessel, options
        self.target_s = target_s
        L = catheter.length
        self.length = L
        self.path = InsertionPath(vessel, L + WALL_MARGIN)
        self.max_depth = min(target_s + options.overshoot, vessel.length)
        wall_end = min(self.max_depth + WALL_MARGIN, vessel.length)
        rings = self.path.ring_positions(self.path.start, wall_end)
        self.wall_thickness = wall_thickness_for(self.path, rings, options.wall_thickness)
        if self.wall_thickness < options.wall_thickness:
            self.notes_init = [f"wall tiles {self.wall_thickness / MM:.3g} mm thick (option "
                               f"{options.wall_thickness / MM:g} "
                               "mm): thinner where the vessel bends, so that they do not fold over on the inside of "
                               "the bend"]
        else:
            self.notes_init = []
        try:
            lumen = LumenObstacle(points=self.path.position(rings), radii=self.path.radius(rings),
                                  wall_thickness=self.wall_thickness, segments=options.wall_segments,
                                  friction=options.friction, driven=True)
        except ValueError as exc:
            raise VesselError(f"vessel {vessel.name!r}: {exc}") from None
        probe = MultibodyModel.spec_only(catheter, links_per_gap=options.links_per_gap)
        mass = float(np.sum(probe.layout.mass[1:]))
        self.damping_time = options.damping_time or first_mode_damping_time(catheter, mass)
        self.model = MultibodyModel(catheter, links_per_gap=options.links_per_gap, timestep=options.timestep,
                                    damping_time=self.damping_time, obstacles=(lumen,))
        try:
            self.m, self.d = self.model.dynamics()
        except Exception as exc:  # MuJoCo's own failure: plain words only
            raise numerical_failure("multibody", "navigation set-up", exc) from exc
        import mujoco

        self.mujoco = mujoco
        if options.friction > 0:
            # MuJoCo's friction is a soft velocity constraint: at the default impedance ratio it
            # trades slip for force, and a slowly sliding contact carries far less than mu N (a
            # capstan test gave exp(0.3 * 28 deg) for a 90 deg bend). Elliptic cones with
            # friction stiffer than the normal constraint (impratio, MuJoCo's documented remedy)
            # make sliding contacts carry mu N; the model is this run's private copy.
            cones = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
            self.m.opt.cone = cones[FRICTION_CONE]
            self.m.opt.impratio = FRICTION_IMPRATIO
        joint = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, "obstacle1")
        self.wall_q = int(self.m.jnt_qposadr[joint])  # free joint: position (3), quaternion (4)
        self.wall_v = int(self.m.jnt_dofadr[joint])  # linear (3, world), angular (3, local) velocity
        self.chain_dofs = np.r_[0:self.wall_v, self.wall_v + 6:self.m.nv]
        self.wall_pose = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        self.roll = self._roll()
        self.ends = np.concatenate([[0.0], catheter.section_ends])
        self.steer_model = None
        if options.steering != "none":
            from ...models import get_model

            self.steer_model = get_model(options.steering, catheter)
        allowed = [w.max_tension / WIRE_SAFETY_FACTOR if w.max_tension is not None else math.inf
                   for w in catheter.wires]
        self.tension_cap = np.minimum(np.array(allowed), self.model.options.force_limit)
        self.k_min = float(min(self.model.layout.bending_stiffness.min(), self.model.layout.torsional_stiffness.min()))
        self.records: list[dict[str, Any]] = []
        self.notes: list[str] = list(self.notes_init)
        self.push: list[float] = []  # insertion force during the sliding part of the current step
        self.steer_failed = self.steer_missed = 0
        self.steer_worst = 0.0

    # --- geometry of the insertion ------------------------------------------------------------
    def _roll(self) -> NDArray[np.float64]:
        """Roll of the base about its axis: the largest bend to the target points at a wire."""
        S_ends = self.target_s - self.length + np.concatenate([[0.0], self.catheter.section_ends])
        S_ends = np.maximum(S_ends, self.path.start)
        F0 = self.path.frames(S_ends[0])
        angles, directions = bends_from_tangents(self.path.tangent(S_ends), F0)
        k = int(np.argmax(angles))
        if angles[k] < 1e-9:
            return np.eye(3)
        wires = [w.angle for w in self.catheter.wires if w.section == k] or [w.angle for w in self.catheter.wires]
        gap = [(directions[k] - a + math.pi) % (2 * math.pi) - math.pi for a in wires]
        return roll_about_tangent(min(gap, key=abs))

    def base_pose(self, depth: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Base positions (k, 3) and frames (k, 3, 3) in the vessel's frame at insertion depths."""
        S = np.asarray(depth) - self.length
        return self.path.position(S), self.path.frames(S) @ self.roll

    def bend_targets(self, depth: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bend angle and direction of every section at ``depth`` (configuration from the path)."""
        S = depth - self.length + self.ends
        _, R = self.base_pose(np.array([depth]))
        return bends_from_tangents(self.path.tangent(S), R[0])

    def _wall_pose(self, position: NDArray[np.float64],
                   rotation: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The wall's pose in the base frame (position, quaternion): the inverse of the base's pose
        in the vessel."""
        Rt = rotation.T
        quat = np.empty(4)
        self.mujoco.mju_mat2Quat(quat, np.ascontiguousarray(Rt).ravel())
        return -Rt @ position, quat

    def _set_wall(self, pose: tuple[NDArray[np.float64], NDArray[np.float64]],
                  toward: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> None:
        """Put the wall at ``pose``, moving so as to be at ``toward`` one time step later (at rest
        without it): the contacts see this sliding velocity, which friction acts on."""
        d = self.d
        q, v = self.wall_q, self.wall_v
        d.qpos[q:q + 3], d.qpos[q + 3:q + 7] = pose
        if toward is None:
            d.qvel[v:v + 6] = 0.0
        else:
            dt = self.m.opt.timestep
            d.qvel[v:v + 3] = (toward[0] - pose[0]) / dt
            omega = np.empty(3)
            self.mujoco.mju_subQuat(omega, toward[1], pose[1])  # local frame, as the free joint's
            d.qvel[v + 3:v + 6] = omega / dt
        self.wall_pose = pose

    def insertion_force(self) -> float:
        """The push at the hub along the catheter's base axis, N: the wall's contact forces on the
        catheter along it, reversed (the wall's generalized constraint force along base z)."""
        return float(self.d.qfrc_constraint[self.wall_v + 2])

    # --- steering -----------------------------------------------------------------------------
    def tensions_for(self, angles: NDArray[np.float64], directions: NDArray[np.float64],
                     previous: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.steer_model is None or not np.any(angles > 1e-9):
            return np.zeros(self.catheter.wire_count)
        from ...kinematics.inverse import inverse

        targets = [BendTarget(angle=float(min(a, math.pi - 1e-6)), direction=float(b), section=k)
                   for k, (a, b) in enumerate(zip(angles, directions, strict=True))]
        try:
            sol = inverse(self.steer_model, targets)
        except (ConvergenceError, ValueError):
            self.steer_failed += 1
            return previous
        tau = np.nan_to_num(np.asarray(sol.tensions, dtype=np.float64))
        if not sol.success:
            self.steer_missed += 1
            if math.isfinite(sol.residual):
                self.steer_worst = max(self.steer_worst, float(sol.residual))
        if np.any(tau > self.tension_cap):
            self._note("steering asked for more than a wire's allowed tension (breaking load / "
                       f"{WIRE_SAFETY_FACTOR:g}); capped")
        return np.clip(tau, 0.0, self.tension_cap)

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    # --- the dynamics ---------------------------------------------------------------------------
    def start(self) -> None:
        """The catheter in the guide, tip at the ostium, at rest (insertion depth 0)."""
        mujoco, m, d = self.mujoco, self.m, self.d
        dt = m.opt.timestep
        self.n_move = max(int(math.ceil(MOVE_TIMES * self.damping_time / dt)), 10)
        self.max_settle = max(int(math.ceil(HOLD_TIMES * self.damping_time / dt)), 20)
        self.redone = 0
        p, R = self.base_pose(np.array([0.0]))
        self._set_wall(self._wall_pose(p[0], R[0]))
        try:
            mujoco.mj_forward(m, d)
            self._settle(self.max_settle)
        except Exception as exc:  # noqa: BLE001 (MuJoCo's text stays on the chain)
            raise numerical_failure("multibody", "navigation start", exc) from exc

    def insert(self, progress: Any) -> tuple[str, bool]:
        """Step the insertion until reached or stopped; returns (reason, reached)."""
        opts = self.options
        self.start()
        depth = 0.0
        tensions = np.zeros(self.catheter.wire_count)
        self._record(depth, tensions, np.zeros(len(self.catheter.sections)))
        best_tip, since = self.records[-1]["tip_s"], 0
        while True:
            if self._reached():
                return (f"the tip reached the target ({self.records[-1]['tip_s'] / MM:.2f} mm along the path, "
                        f"target {self.target_s / MM:.2f} mm)"), True
            if depth >= self.max_depth - 1e-12:
                return (f"not reached: after inserting {depth / MM:.2f} mm the tip is at "
                        f"{self.records[-1]['tip_s'] / MM:.2f} mm along the path (target {self.target_s / MM:.2f} mm)"
                        ), False
            new_depth = min(depth + opts.step, self.max_depth)
            angles, directions = self.bend_targets(new_depth)
            new_tensions = self.tensions_for(angles, directions, tensions)
            try:
                stable = self.advance(depth, new_depth, tensions, new_tensions)
            except Exception as exc:  # noqa: BLE001 (a MuJoCo error is a numerical failure)
                error = numerical_failure("multibody", "navigation", exc)
                return f"stopped at {new_depth / MM:.2f} mm: {error}", False
            if not stable:
                return (f"stopped at {new_depth / MM:.2f} mm: the simulation became numerically unstable (try a "
                        "smaller step or timestep)"), False
            depth, tensions = new_depth, new_tensions
            try:
                self._record(depth, tensions, angles)
            except ConvergenceError as exc:
                return f"stopped at {depth / MM:.2f} mm: {' '.join(str(exc).split())}", False
            rec = self.records[-1]
            if progress is not None:
                progress(len(self.records) - 1, depth, rec["tip_s"])
            if opts.max_insertion_force is not None and rec["insertion_force"] > opts.max_insertion_force:
                return (f"not reached, blocked at {depth / MM:.2f} mm: the push at the hub "
                        f"{rec['insertion_force']:.3g} N "
                        f"exceeds max_insertion_force = {opts.max_insertion_force:g} N; {self._where_stuck()}"), False
            if opts.max_wall_force is not None and rec["wall_force"] > opts.max_wall_force:
                return (f"stopped at {depth / MM:.2f} mm: the wall force {rec['wall_force']:.3g} N exceeds "
                        f"max_wall_force = {opts.max_wall_force:g} N"), False
            if rec["tip_s"] > best_tip + 0.1 * opts.step:
                best_tip, since = rec["tip_s"], 0
            else:
                since += 1
                if since >= STALL_STEPS:
                    return (f"not reached, blocked at {depth / MM:.2f} mm: the tip has not advanced for {STALL_STEPS} "
                            f"steps (at {rec['tip_s'] / MM:.2f} mm along the path, target "
                            f"{self.target_s / MM:.2f} mm); "
                            f"{self._where_stuck()}"), False

    def advance(self, depth: float, new_depth: float, tensions: NDArray[np.float64],
                 new_tensions: NDArray[np.float64]) -> bool:
        """One insertion step: move and hold; a step that ends off balance, unstable or with a
        contact sunk deeper than :data:`REDO_PENETRATION` is redone from its start
        :data:`SLOWER` times slower (the wall slides as a mocap body, so a contact sees its
        motion only as penetration, which a slower motion keeps small). Returns False when the
        dynamics became unstable even so."""
        mujoco, m, d = self.mujoco, self.m, self.d
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        saved = np.empty(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, saved, kind)
        for attempt in range(2):
            slow = SLOWER if attempt else 1
            n_move = self.n_move * slow
            lam = np.arange(1, n_move + 1) / n_move
            positions, rotations = self.base_pose(depth + np.concatenate([[0.0], lam]) * (new_depth - depth))
            poses = [self._wall_pose(pk, Rk) for pk, Rk in zip(positions, rotations, strict=True)]
            self.push = []
            for k in range(n_move):
                self._set_wall(poses[k], poses[k + 1])
                d.ctrl[:] = tensions + lam[k] * (new_tensions - tensions)
                mujoco.mj_step(m, d)
                if k >= n_move - max(n_move // PUSH_SHARE, 1):
                    self.push.append(self.insertion_force())
                if k % 50 == 0 and self._unstable():
                    break
            self._set_wall(poses[-1])
            if not self._unstable():
                self._settle(self.max_settle * slow)
            if attempt or not self._suspect():
                return not self._unstable()
            mujoco.mj_setState(m, d, saved, kind)
            d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 0
            self.redone += 1
        return not self._unstable()

    def _suspect(self) -> bool:
        if self._unstable():
            return True
        oob, drive = self._out_of_balance()
        deepest = -float(np.min(self.d.contact.dist[: self.d.ncon], initial=0.0))
        return oob > self._balance_tolerance(drive) or deepest > REDO_PENETRATION

    def _unstable(self) -> bool:
        d = self.d
        return bool(d.warning[int(self.mujoco.mjtWarning.mjWARN_BADQACC)].number > 0
                    or not np.all(np.isfinite(d.qpos)))

    def _out_of_balance(self) -> tuple[float, float]:
        """(largest out-of-balance joint torque at rest, the largest driving torque), N·m."""
        mujoco, m, d = self.mujoco, self.m, self.d
        qvel = d.qvel.copy()
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        chain = self.chain_dofs  # the wall's own balance is prescribed, not computed
        oob = float(np.max(np.abs(d.qfrc_smooth[chain] + d.qfrc_constraint[chain]), initial=0.0))
        drive = float(max(np.max(np.abs(d.qfrc_actuator[chain]), initial=0.0),
                          np.max(np.abs(d.qfrc_constraint[chain]), initial=0.0)))
        d.qvel[:] = qvel
        return oob, drive

    def _balance_tolerance(self, drive: float) -> float:
        # 1 % of the driving torque; the floor is the torque of a 1e-4 rad joint error.
        return max(1e-2 * drive, 1e-4 * self.k_min)

    def _settle(self, max_steps: int) -> None:
        mujoco, m, d = self.mujoco, self.m, self.d
        done = 0
        while done < max_steps:
            for _ in range(10):
                self._set_wall(self.wall_pose)  # held: the contact forces must not push it away
                mujoco.mj_step(m, d)
            done += 10
            if self._unstable():
                return
            oob, drive = self._out_of_balance()
            if oob <= self._balance_tolerance(drive):
                return

    def _record(self, depth: float, tensions: NDArray[np.float64], angles: NDArray[np.float64]) -> None:
        mujoco, m, d = self.mujoco, self.m, self.d
        oob, drive = self._out_of_balance()  # leaves the data at the state, forward-computed
        quasi = oob <= self._balance_tolerance(drive)
        forces = np.zeros(d.ncon)
        wrench = np.zeros(6)
        for c in range(d.ncon):
            mujoco.mj_contactForce(m, d, c, wrench)
            forces[c] = abs(wrench[0])
        push = float(np.mean(self.push)) if self.push else 0.0
        contact_pen = float(max(0.0, -float(np.min(d.contact.dist[: d.ncon], initial=0.0))))
        info = SolverInfo(converged=bool(quasi), residual=oob, tolerance=self._balance_tolerance(drive),
                          message=("at rest" if quasi else
                                   f"not at rest: out-of-balance joint torque {oob:.3g} N·m"),
                          extra={"insertion": depth, "contacts": int(d.ncon)})
        shape = self.model.shape_from_data(d, info)
        p, R = self.base_pose(np.array([depth]))
        p, R = p[0], R[0]
        cat = self.catheter
        rims = p + disk_rim_points(cat, shape) @ R.T
        backbone = p + shape.positions @ R.T
        clearance = min(float(np.min(self.path.wall_clearance(rims))),
                        float(np.min(self.path.wall_clearance(backbone, cat.backbone.outer_radius))))
        tip = p + R @ shape.tip_position
        tip_s, tip_offset = self.path.nearest(tip)
        where = self.path.nearest(p + d.contact.pos[: d.ncon] @ R.T)[0] if d.ncon else np.zeros(0)
        self.records.append({
            "insertion_force": push, "contact_s": np.asarray(where, dtype=np.float64), "contact_force": forces,
            "insertion": depth, "tensions": np.array(tensions, dtype=np.float64), "tip_position": tip,
            "tip_rotation": R @ shape.tip_rotation, "tip_s": float(tip_s), "tip_offset": float(tip_offset),
            "tip_clearance": float(self.path.wall_clearance(tip)),
            "wall_force": float(forces.sum()), "max_contact_force": float(forces.max(initial=0.0)),
            "contacts": int(d.ncon), "penetration": max(0.0, -clearance), "contact_penetration": contact_pen,
            "max_strain": float(shape.max_strain), "required_bends": np.array(angles, dtype=np.float64),
            "achieved_bends": np.asarray(shape.bending_angles, dtype=np.float64), "out_of_balance": oob,
            "quasi_static": bool(quasi), "base_position": p, "base_rotation": R, "shape": shape,
        })

    def _where_stuck(self) -> str:
        """Where and why, in numbers: the push at the hub and the wall's hardest contact."""
        rec = self.records[-1]
        text = f"the hub pushes {rec['insertion_force']:.3g} N (friction {self.options.friction:g})"
        if rec["contact_force"].size:
            k = int(np.argmax(rec["contact_force"]))
            s = float(rec["contact_s"][k])
            bend = math.degrees(float(np.max(rec["required_bends"], initial=0.0)))
            text += (f", the wall presses hardest ({rec['contact_force'][k]:.3g} N) at {s / MM:.1f} mm along the path; "
                     f"the largest bend asked is {bend:.0f} deg")
        return text

    def _reached(self) -> bool:
        rec = self.records[-1]
        return bool(rec["tip_s"] >= self.target_s - self.options.reach_tolerance and rec["tip_clearance"] >= 0)

    def result(self, reached: bool, reason: str, target_name: str, target_s: float,
               run_time: float) -> NavigationResult:
        from ._navigation_types import NavigationResult

        recs = self.records
        name = self.options.steering
        if self.steer_missed:
            self._note(f"steering ({name}): the inverse missed the bends at {self.steer_missed} step(s), by up to "
                       f"{math.degrees(self.steer_worst):.3g} deg (bend-vector error); its best tensions were used")
        deepest = int(np.argmax([r["penetration"] for r in recs]))
        if recs[deepest]["penetration"] > PENETRATION_NOTE:
            rec = recs[deepest]
            self._note(f"the catheter sank up to {rec['penetration'] / MM:.2g} mm into the wall (at "
                       f"{rec['insertion'] / MM:.1f} mm inserted, wall force {rec['wall_force']:.3g} N): MuJoCo's soft "
                       f"contacts give under large forces; beyond {PENETRATION_NOTE / MM:g} mm read the forces as "
                       "a jam")
        if self.steer_failed:
            self._note(f"steering ({name}): the inverse failed at {self.steer_failed} step(s); the previous "
                       "tensions were kept there")

        def col(key: str, dtype: Any = np.float64) -> NDArray:
            return np.array([r[key] for r in recs], dtype=dtype)

        return NavigationResult(
            reached=reached, reason=reason, catheter=self.catheter, vessel=self.vessel, path=self.path,
            target=target_name, target_s=target_s, options=self.options, insertion=col("insertion"),
            tensions=np.stack([r["tensions"] for r in recs]), tip_position=np.stack([r["tip_position"] for r in recs]),
            tip_rotation=np.stack([r["tip_rotation"] for r in recs]), tip_s=col("tip_s"),
            tip_offset=col("tip_offset"), wall_force=col("wall_force"), max_contact_force=col("max_contact_force"),
            insertion_force=col("insertion_force"), contact_s=tuple(r["contact_s"] for r in recs),
            contact_force=tuple(r["contact_force"] for r in recs), wall_thickness=self.wall_thickness,
            contacts=col("contacts", np.int64), penetration=col("penetration"),
            contact_penetration=col("contact_penetration"), max_strain=col("max_strain"),
            required_bends=np.stack([r["required_bends"] for r in recs]),
            achieved_bends=np.stack([r["achieved_bends"] for r in recs]), out_of_balance=col("out_of_balance"),
            quasi_static=col("quasi_static", bool), base_position=np.stack([r["base_position"] for r in recs]),
            base_rotation=np.stack([r["base_rotation"] for r in recs]), shapes=tuple(r["shape"] for r in recs),
            damping_time=self.damping_time, redone_steps=self.redone, run_time=run_time, notes=tuple(self.notes),
        )
