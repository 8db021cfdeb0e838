"""What :func:`~.navigate.navigate` takes and gives: its options and its result (apart from the
run itself so that the run and the command can both use them; see :mod:`.navigate` for the
physics and the sources)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.units import MM
from ...models.base import Shape
from ._insertion_path import InsertionPath
from ._vessel import Vessel, VesselError

__all__ = ["DEFAULT_FRICTION", "STEERING_MODELS", "NavigationOptions", "NavigationResult"]

STEERING_MODELS = ("cosserat", "constant_curvature", "none")
DEFAULT_FRICTION = 0.1  #: Coulomb coefficient catheter-wall (see the module docstring)


def _is_positive(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and value > 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class NavigationOptions:
    """Settings of :func:`navigate` (SI).

    Parameters
    ----------
    step : float
        Insertion per step, m (0.05..5 mm).
    steering : {"cosserat", "constant_curvature", "none"}
        Model whose inverse turns each step's bends into tensions; ``none``: a passive catheter.
    reach_tolerance : float
        m: reached when the tip is this close (along the path) to the target.
    overshoot : float
        m of insertion allowed past the target before the run gives up.
    max_wall_force : float or None
        N: stop when the wall's total normal force exceeds it (None: no limit).
    max_insertion_force : float or None
        N: stop (blocked) when the push at the hub exceeds it (None: no limit).
    friction : float
        Coulomb coefficient between the catheter and the wall (default :data:`DEFAULT_FRICTION`).
    links_per_gap : int
        The multibody chain's links per disk gap (2: within 1 % of the continuum, see
        :class:`~activecath.models.multibody.MultibodyOptions`).
    wall_thickness : float
        m, of the wall tiles (at most: thinner where the vessel bends so tightly that tiles this
        thick would fold over on the inside of the bend).
    wall_segments : int
        Tiles around the lumen.
    timestep : float
        s, MuJoCo's.
    damping_time : float or None
        Joint damping time, s; None = ``2 / omega_1`` (critical for the first mode).
    """

    step: float = 0.5 * MM
    steering: Literal["cosserat", "constant_curvature", "none"] = "cosserat"
    reach_tolerance: float = 0.25 * MM
    overshoot: float = 3.0 * MM
    max_wall_force: float | None = None
    max_insertion_force: float | None = None
    friction: float = DEFAULT_FRICTION
    links_per_gap: int = 2
    wall_thickness: float = 1.0 * MM
    wall_segments: int = 32
    timestep: float = 1e-4
    damping_time: float | None = None

    def __post_init__(self) -> None:
        if not (_is_positive(self.step) and 0.05 * MM <= self.step <= 5 * MM):
            raise VesselError(f"step must be 0.05..5 mm, got {_mm(self.step)}")
        if self.steering not in STEERING_MODELS:
            raise VesselError(f"steering must be one of {', '.join(STEERING_MODELS)}, got {self.steering!r}")
        for name in ("reach_tolerance", "overshoot", "wall_thickness", "timestep"):
            if not _is_positive(getattr(self, name)):
                raise VesselError(f"{name} must be a finite number > 0, got {getattr(self, name)!r}")
        if not (isinstance(self.friction, (int, float)) and not isinstance(self.friction, bool)
                and math.isfinite(self.friction) and 0 <= self.friction <= 2):
            raise VesselError(f"friction must be a number in 0..2, got {self.friction!r}")
        if not (0.01 * MM <= self.wall_thickness <= 5 * MM):
            raise VesselError(f"wall_thickness must be 0.01..5 mm, got {_mm(self.wall_thickness)}")
        for name in ("max_wall_force", "max_insertion_force", "damping_time"):
            value = getattr(self, name)
            if value is not None and not _is_positive(value):
                raise VesselError(f"{name} must be a finite number > 0 or None, got {value!r}")
        if not (isinstance(self.links_per_gap, int) and 1 <= self.links_per_gap <= 8):
            raise VesselError(f"links_per_gap must be an integer in 1..8, got {self.links_per_gap!r}")
        if not (isinstance(self.wall_segments, int) and 12 <= self.wall_segments <= 96):
            raise VesselError(f"wall_segments must be an integer in 12..96, got {self.wall_segments!r}")


def _mm(value: object) -> str:
    return f"{value * 1e3:g} mm" if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)


@dataclass(frozen=True, kw_only=True, eq=False)
class NavigationResult:
    """A navigation run, one entry per step (SI; vessel frame unless said otherwise).

    Attributes
    ----------
    reached : bool
    reason : str
        Why the run ended.
    insertion : ndarray (n,)
        Insertion depth, m.
    tensions : ndarray (n, n_wires)
        N, commanded (= applied: tension control).
    tip_position : ndarray (n, 3)
    tip_rotation : ndarray (n, 3, 3)
    tip_s, tip_offset : ndarray (n,)
        Arc length of the tip's nearest path point (m, negative in the guide) and its distance
        from the centreline (m).
    wall_force, max_contact_force : ndarray (n,)
        Wall's total normal force on the catheter and the largest single contact force, N.
    insertion_force : ndarray (n,)
        Push at the hub along the base axis while sliding, N (see the module docstring).
    contact_s, contact_force : tuple of ndarray
        Per step: where along the path each wall contact is (m) and its normal force (N).
    contacts : ndarray of int (n,)
    penetration : ndarray (n,)
        Deepest excursion of a disk rim or the backbone surface beyond the true lumen, m (0 when
        inside).
    contact_penetration : ndarray (n,)
        MuJoCo's deepest contact, m.
    max_strain : ndarray (n,)
    required_bends, achieved_bends : ndarray (n, n_sections)
        rad: what steering asked of each section, and what the chain made (in contact).
    out_of_balance : ndarray (n,)
        Largest out-of-balance joint torque at the recorded state, N·m.
    quasi_static : ndarray of bool (n,)
        The state was at rest (see the module docstring).
    base_position, base_rotation : ndarray (n, 3), (n, 3, 3)
        The catheter's base frame in the vessel's frame.
    shapes : tuple of Shape
        The multibody shape at every step, in the catheter's base frame.
    """

    reached: bool
    reason: str
    catheter: Catheter
    vessel: Vessel
    path: InsertionPath
    target: str
    target_s: float
    options: NavigationOptions
    insertion: NDArray[np.float64]
    tensions: NDArray[np.float64]
    tip_position: NDArray[np.float64]
    tip_rotation: NDArray[np.float64]
    tip_s: NDArray[np.float64]
    tip_offset: NDArray[np.float64]
    wall_force: NDArray[np.float64]
    max_contact_force: NDArray[np.float64]
    insertion_force: NDArray[np.float64]
    contact_s: tuple[NDArray[np.float64], ...]
    contact_force: tuple[NDArray[np.float64], ...]
    contacts: NDArray[np.int64]
    penetration: NDArray[np.float64]
    contact_penetration: NDArray[np.float64]
    max_strain: NDArray[np.float64]
    required_bends: NDArray[np.float64]
    achieved_bends: NDArray[np.float64]
    out_of_balance: NDArray[np.float64]
    quasi_static: NDArray[np.bool_]
    base_position: NDArray[np.float64]
    base_rotation: NDArray[np.float64]
    shapes: tuple[Shape, ...] = field(repr=False)
    damping_time: float
    wall_thickness: float
    redone_steps: int
    run_time: float
    notes: tuple[str, ...] = ()

    @property
    def steps(self) -> int:
        return len(self.insertion)

    def to_vessel(self, k: int, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points (..., 3) of step ``k``'s base frame in the vessel's frame."""
        return self.base_position[k] + np.asarray(points) @ self.base_rotation[k].T

    def as_dict(self) -> dict[str, Any]:
        """The JSON of ``activecath navigate`` (mm, N, deg at the edge)."""
        last = self.steps - 1

        def mm(x: float) -> float:
            return round(float(x) / MM, 9)

        return {
            "reached": bool(self.reached),
            "insertion_depth_mm": mm(self.insertion[last]),
            "max_wall_force_n": float(np.max(self.wall_force)),
            "max_insertion_force_n": float(np.max(self.insertion_force)),
            "final_insertion_force_n": float(self.insertion_force[last]),
            "friction": self.options.friction,
            "max_penetration_mm": mm(np.max(self.penetration)),
            "max_strain": float(np.max(self.max_strain)),
            "steps": int(self.steps),
            "reason": self.reason,
            "design": self.catheter.name,
            "vessel": self.vessel.name,
            "target": self.target,
            "target_s_mm": mm(self.target_s),
            "tip_s_mm": mm(self.tip_s[last]),
            "tip_offset_mm": mm(self.tip_offset[last]),
            "max_tip_offset_mm": mm(np.max(self.tip_offset)),
            "max_contact_force_n": float(np.max(self.max_contact_force)),
            "max_contact_penetration_mm": mm(np.max(self.contact_penetration)),
            "final_tensions_n": self.tensions[last].tolist(),
            "insertion_force_n": self.insertion_force.tolist(),
            "wall_contacts": [{"s_mm": np.round(s / MM, 4).tolist(), "force_n": f.tolist()}
                              for s, f in zip(self.contact_s, self.contact_force, strict=True)],
            "quasi_static_steps": int(np.sum(self.quasi_static)),
            "model": "multibody",
            "steering": self.options.steering,
            "step_mm": mm(self.options.step),
            "links_per_gap": self.options.links_per_gap,
            "wall_thickness_mm": mm(self.wall_thickness),
            "damping_time_s": self.damping_time,
            "redone_steps": int(self.redone_steps),
            "run_time_s": self.run_time,
            "notes": list(self.notes),
        }


# --- the run ----------------------------------------------------------------------------------
