"""The multibody model's numerical settings: :class:`MultibodyOptions`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._obstacles import LumenObstacle, PlaneObstacle, TubeObstacle
from ._obstacles import is_number as _is_real

__all__ = ["MultibodyOptions"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MultibodyOptions:
    """Numerical settings of the multibody model (SI).

    Parameters
    ----------
    links_per_gap : int
        Rigid links (joints) per backbone gap between two disks. The default 4 puts the tip
        within 0.3 % of the deflection of the continuum limit (the ``disk`` model) at 30 deg on
        Table I; 1 is the classic pseudo-rigid-body chain (4 % off there), 2 is within 1 %.
    joint : {"ball", "hinges"}
        ``"ball"``: ball joint (isotropic bending, EI/h) in series with a torsion hinge (total
        twist stiffness GJ/h). ``"hinges"``: three hinges x, y, z (EI/h, EI/h, GJ/h).
    solver : {"auto", "newton", "settle"}
        Static solver: Newton on the force balance, or settling the damped dynamics. "auto"
        settles when there are obstacles (contacts) and uses Newton otherwise.
    force_tolerance : float or None
        Largest out-of-balance joint torque accepted, N·m; None = 1e-9 rad times the smallest
        joint stiffness (an angle error of about 1e-9 rad).
    stroke_tolerance : float
        Largest accepted error of a pulled wire's stroke, m.
    max_iterations : int
        Newton iterations per Newton solve (per load continuation step, per servo correction).
    max_jacobians : int
        Work budget of one solve: finite-difference Jacobians (each one force evaluation per
        degree of freedom). Past it the solve stops, flagged not converged with what it tried.
    servo_stiffness : float or None
        Stiffness of the pull servo alone (settle solver, time history, exported MJCF), N/m;
        None = 1e4 times the catheter's stiffness seen by the wire, EI / (r^2 L_flex).
    force_limit : float
        Largest wire tension the actuators may apply, N.
    damping_time : float
        Joint damping as a time constant, s (damping = stiffness x damping_time); dynamics and
        the settle solver only.
    timestep : float
        s, dynamics and the settle solver.
    integrator : {"discrete", "implicitfast", "implicit"}
        MuJoCo integrator for dynamics and the settle solver. Default "implicitfast": with a
        tendon pull servo, MuJoCo 4.0.1's "discrete" integrator never comes to rest (joint
        velocities ~1e-4 rad/s persist and the force balance stalls at ~1e-8 N·m for Table I),
        while "implicitfast" settles to 1e-11 N·m in ~2700 steps; with tension control both
        settle alike.
    max_settle_steps : int
        Step budget of the settle solver.
    ramp_steps : int
        The settle solver ramps the actuation and loads in over this many steps, from the
        warm start's actuation (or none).
    obstacles : tuple of PlaneObstacle, TubeObstacle or LumenObstacle
        Rigid walls in the scene (base frame).
    max_dof : int
        Largest chain (degrees of freedom) the model builds. Memory grows with its square and
        MuJoCo's compile time roughly with its cube: the default 2400 needs about 0.7 GB and
        20 s to build on a 2-core machine. A bigger chain is refused before anything is built,
        with the estimate (:func:`activecath.models.multibody.chain_size`).
    """

    links_per_gap: int = 4
    joint: Literal["ball", "hinges"] = "ball"
    solver: Literal["auto", "newton", "settle"] = "auto"
    force_tolerance: float | None = None
    stroke_tolerance: float = 1e-10
    max_iterations: int = 50
    max_jacobians: int = 40
    servo_stiffness: float | None = None
    force_limit: float = 1e3
    damping_time: float = 1e-3
    timestep: float = 1e-4
    integrator: Literal["discrete", "implicitfast", "implicit"] = "implicitfast"
    max_settle_steps: int = 50_000
    ramp_steps: int = 1000
    obstacles: tuple[PlaneObstacle | TubeObstacle | LumenObstacle, ...] = ()
    max_dof: int = 2400

    def __post_init__(self) -> None:
        if not (_is_int(self.links_per_gap) and 1 <= self.links_per_gap <= 200):
            raise ValueError(f"links_per_gap must be an integer in 1..200, got {self.links_per_gap!r}")
        if self.joint not in ("ball", "hinges"):
            raise ValueError(f"joint must be 'ball' or 'hinges', got {self.joint!r}")
        if self.solver not in ("auto", "newton", "settle"):
            raise ValueError(f"solver must be 'auto', 'newton' or 'settle', got {self.solver!r}")
        if self.integrator not in ("discrete", "implicitfast", "implicit"):
            raise ValueError(
                f"integrator must be 'discrete', 'implicitfast' or 'implicit', got {self.integrator!r}"
            )
        for name in ("stroke_tolerance", "force_limit", "damping_time", "timestep"):
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("force_tolerance", "servo_stiffness"):
            value = getattr(self, name)
            if value is not None and not (_is_real(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0 or None, got {value!r}")
        for name in ("max_iterations", "max_jacobians", "max_settle_steps", "ramp_steps", "max_dof"):
            value = getattr(self, name)
            if not (_is_int(value) and value >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        try:
            obstacles = tuple(self.obstacles)
        except TypeError:
            raise ValueError(
                f"obstacles must be a tuple of PlaneObstacle, TubeObstacle or LumenObstacle, got {self.obstacles!r}"
            ) from None
        for k, ob in enumerate(obstacles):
            if not isinstance(ob, (PlaneObstacle, TubeObstacle, LumenObstacle)):
                raise ValueError(
                    f"obstacles[{k}] must be a PlaneObstacle, TubeObstacle or LumenObstacle, got {type(ob).__name__}"
                )
        object.__setattr__(self, "obstacles", obstacles)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)
