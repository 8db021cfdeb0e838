"""The paper's procedure as a time history: one wire pulled at constant speed (Sec. IV, Fig. 8).

The run steps MuJoCo's damped dynamics on a private, configured copy of the model (the
shared ``MjModel`` is never written), so it can run beside static solves on other threads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray

from .._assemble import wire_displacements
from ..base import DISPLACEMENT, Actuation, ConvergenceError, ModelInputError, Shape, SolverInfo, WireControl

if TYPE_CHECKING:
    from ._model import MultibodyModel

__all__ = ["PullHistory", "run_pull_history"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PullHistory:
    """A time-history run of the paper's procedure: one wire pulled at constant speed.

    Attributes
    ----------
    wire : int
        0-based index of the pulled wire.
    speed : float
        Puller speed, m/s.
    times : ndarray, shape (n,)
        s.
    commanded_pull : ndarray, shape (n,)
        Servo command of the pulled wire (puller position), m.
    wire_displacements : ndarray, shape (n, n_wires)
        Actual pull of every wire at its puller, stretch included (``L0 - L + tension L/EA``), m.
    wire_tensions, wire_lengths : ndarray, shape (n, n_wires)
        N; geometric tendon length inside the catheter, m.
    servo_absorbed_stroke : ndarray, shape (n,)
        Commanded minus actual pull of the pulled wire, m: what the servo swallowed.
    tip_bending_angles : ndarray, shape (n,)
        Tip bend relative to the base, rad.
    out_of_balance : ndarray, shape (n,)
        Largest out-of-balance joint torque (inertia and damping), N·m.
    shapes : tuple of Shape
        Recorded shapes, in the order of ``record_angles`` then ``record_times``; a target the
        run did not reach has no shape (see ``reached``).
    record_angles, record_times : ndarray
        The requested targets (rad, s).
    reached : ndarray of bool
        Per target (angles, then times): recorded or not.
    """

    wire: int
    speed: float
    times: NDArray[np.float64]
    commanded_pull: NDArray[np.float64]
    wire_displacements: NDArray[np.float64]
    wire_tensions: NDArray[np.float64]
    wire_lengths: NDArray[np.float64]
    servo_absorbed_stroke: NDArray[np.float64]
    tip_bending_angles: NDArray[np.float64]
    out_of_balance: NDArray[np.float64]
    shapes: tuple[Shape, ...]
    record_angles: NDArray[np.float64]
    record_times: NDArray[np.float64]
    reached: NDArray[np.bool_]


def _targets(model: MultibodyModel, wire: int, speed: float, angles: Sequence[float], times: Sequence[float],
             max_pull: float | None, others: str) -> tuple[NDArray, NDArray, float]:
    """Checked, sorted targets and the pull at which the run stops."""
    cat = model.catheter
    if not (isinstance(wire, (int, np.integer)) and 0 <= wire < cat.wire_count):
        raise ModelInputError(f"model 'multibody': pull_history wire must be 0..{cat.wire_count - 1}, got {wire!r}")
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise ModelInputError(f"model 'multibody': pull_history speed must be > 0 m/s, got {speed!r}")
    if others not in ("free", "hold"):
        raise ModelInputError(f"model 'multibody': pull_history others must be 'free' or 'hold', got {others!r}")
    try:
        angles_arr = np.sort(np.asarray(angles, dtype=np.float64).ravel())
        times_arr = np.sort(np.asarray(times, dtype=np.float64).ravel())
    except (TypeError, ValueError):
        raise ModelInputError("model 'multibody': pull_history angles and times must be numbers") from None
    if np.any(~np.isfinite(angles_arr)) or np.any((angles_arr < 0) | (angles_arr >= math.pi)):
        raise ModelInputError("model 'multibody': pull_history angles must be in [0, pi) rad")
    if np.any(~np.isfinite(times_arr)) or np.any(times_arr < 0):
        raise ModelInputError("model 'multibody': pull_history times must be >= 0 s")
    if max_pull is None:
        candidates = [0.25 * float(model._L0[wire])]
        if angles_arr.size:
            w = cat.wires[wire]
            flex = float(np.cumsum(cat.flexible_lengths)[w.section])
            theta = float(angles_arr[-1])
            tau = cat.backbone.bending_stiffness * theta / (w.routing_radius * flex)
            candidates = [1.5 * (w.routing_radius * theta + model._c[wire] * tau) + 1e-6]
        if times_arr.size:
            candidates.append(float(times_arr[-1]) * speed * (1 + 1e-9))
        max_pull = max(candidates)
    if not (math.isfinite(max_pull) and max_pull > 0):
        raise ModelInputError(f"model 'multibody': pull_history max_pull must be > 0 m, got {max_pull!r}")
    return angles_arr, times_arr, float(max_pull)


def run_pull_history(
    model: MultibodyModel,
    wire: int,
    speed: float,
    *,
    angles: Sequence[float] = (),
    times: Sequence[float] = (),
    max_pull: float | None = None,
    others: Literal["free", "hold"] = "free",
    quasi_static_tolerance: float = 1e-2,
) -> PullHistory:
    """:meth:`MultibodyModel.pull_history` (see there)."""
    angles_arr, times_arr, max_pull = _targets(model, wire, speed, angles, times, max_pull, others)
    cat = model.catheter
    n_w = cat.wire_count
    modes = np.zeros(n_w, dtype=np.int64)
    modes[wire] = DISPLACEMENT
    if others == "hold":
        modes[:] = DISPLACEMENT
    control = WireControl(mode=modes, value=np.zeros(n_w))
    m = model._configured_copy(control, Actuation(), statics=False)
    d = mujoco.MjData(m)
    tip_body = model._tip_body
    dt = m.opt.timestep
    n_steps = int(math.ceil(max_pull / speed / dt))
    rec_t = np.empty(n_steps + 1)
    rec_cmd = np.empty(n_steps + 1)
    rec_disp = np.empty((n_steps + 1, n_w))
    rec_tau = np.empty((n_steps + 1, n_w))
    rec_len = np.empty((n_steps + 1, n_w))
    rec_theta = np.empty(n_steps + 1)
    rec_oob = np.empty(n_steps + 1)
    shapes_by_angle: dict[int, Shape] = {}
    shapes_by_time: dict[int, Shape] = {}
    bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)

    def measure() -> tuple[float, float]:
        mujoco.mj_forward(m, d)
        theta = float(np.arccos(np.clip(d.xmat[tip_body].reshape(3, 3)[2, 2], -1.0, 1.0)))
        return theta, float(np.max(np.abs(d.qfrc_smooth + d.qfrc_constraint), initial=0.0))

    def snapshot(t: float) -> Shape:
        _, oob = measure()
        drive = float(np.max(np.abs(d.qfrc_actuator), initial=0.0))
        tol = quasi_static_tolerance * drive
        info = SolverInfo(
            converged=bool(oob <= tol),
            iterations=0,
            residual=oob,
            tolerance=tol,
            message=(f"dynamic snapshot at t = {t:.6g} s; out-of-balance joint torque "
                     f"{oob:.3g} N·m (inertia + damping) vs driving {drive:.3g} N·m"),
            extra={"time": t, "dynamic": True, "commanded_pull": float(d.ctrl[wire])},
        )
        pulls = np.full(n_w, np.nan)
        pulls[modes == DISPLACEMENT] = d.ctrl[modes == DISPLACEMENT]
        # Every shape this model hands out passes the plausibility gate (as Model.solve's do).
        return model.gate(model._shape_from_state(d, np.maximum(-d.actuator_force, 0.0), info, pulls))

    def store(k: int, theta: float, oob: float) -> None:
        tau = np.maximum(-d.actuator_force, 0.0)
        rec_t[k] = d.time
        rec_cmd[k] = d.ctrl[wire]
        rec_tau[k] = tau
        rec_len[k] = d.ten_length
        rec_disp[k] = wire_displacements(False, np.nan, model._L0 - d.ten_length, model._c * tau)  # none held
        rec_theta[k] = theta
        rec_oob[k] = oob

    theta, oob = measure()
    store(0, theta, oob)
    ai = ti = 0
    for a in angles_arr:  # targets reached at the start (e.g. 0 deg)
        if theta >= a:
            shapes_by_angle[ai] = snapshot(0.0)
            ai += 1
    while ti < len(times_arr) and times_arr[ti] <= 0.0:
        shapes_by_time[ti] = snapshot(0.0)
        ti += 1
    k = 0
    for k in range(1, n_steps + 1):
        t0, theta0 = d.time, theta
        saved = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time)
        d.ctrl[wire] = speed * (t0 + dt)
        mujoco.mj_step(m, d)
        theta, oob = measure()
        store(k, theta, oob)
        if d.warning[bad_qacc].number > 0 or not math.isfinite(theta):
            raise ConvergenceError(
                f"model 'multibody': pull history: the damped dynamics became unstable at t = {d.time:.4g} s "
                "(try a smaller options.timestep or a larger options.damping_time)")
        hit_angle = ai < len(angles_arr) and theta >= angles_arr[ai]
        hit_time = ti < len(times_arr) and d.time >= times_arr[ti] - 1e-12
        if not (hit_angle or hit_time):
            continue
        after = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time)
        while True:
            hit_angle = ai < len(angles_arr) and theta >= angles_arr[ai]
            hit_time = ti < len(times_arr) and after[3] >= times_arr[ti] - 1e-12
            if not (hit_angle or hit_time):
                break
            if hit_angle:
                frac = (angles_arr[ai] - theta0) / max(theta - theta0, 1e-300)
            else:
                frac = (times_arr[ti] - t0) / dt
            frac = float(np.clip(frac, 0.0, 1.0))
            d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = saved
            if frac > 0:
                m.opt.timestep = frac * dt
                d.ctrl[wire] = speed * (t0 + frac * dt)
                mujoco.mj_step(m, d)
                m.opt.timestep = dt
            shape = snapshot(float(d.time))
            if hit_angle:
                shapes_by_angle[ai] = shape
                ai += 1
            else:
                shapes_by_time[ti] = shape
                ti += 1
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = after
        d.ctrl[wire] = speed * after[3]
        theta, _ = measure()
        if ai >= len(angles_arr) and ti >= len(times_arr) and (angles_arr.size or times_arr.size):
            break
    n = k + 1
    reached = np.concatenate([
        [i in shapes_by_angle for i in range(len(angles_arr))],
        [i in shapes_by_time for i in range(len(times_arr))],
    ]).astype(bool)
    shapes = tuple(shapes_by_angle[i] for i in sorted(shapes_by_angle)) + tuple(
        shapes_by_time[i] for i in sorted(shapes_by_time)
    )
    return PullHistory(
        wire=int(wire),
        speed=float(speed),
        times=rec_t[:n].copy(),
        commanded_pull=rec_cmd[:n].copy(),
        wire_displacements=rec_disp[:n].copy(),
        wire_tensions=rec_tau[:n].copy(),
        wire_lengths=rec_len[:n].copy(),
        servo_absorbed_stroke=rec_cmd[:n] - rec_disp[:n, wire],
        tip_bending_angles=rec_theta[:n].copy(),
        out_of_balance=rec_oob[:n].copy(),
        shapes=shapes,
        record_angles=angles_arr,
        record_times=times_arr,
        reached=reached,
    )
