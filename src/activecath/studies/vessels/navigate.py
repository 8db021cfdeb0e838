"""Navigation: a catheter inserted along a vessel in the multibody model, steered to follow it.

The simulation (:func:`navigate`)
---------------------------------
1. **The way in** (:class:`~._insertion_path.InsertionPath`): a straight guide as long as the
   catheter (a guiding catheter seated in the ostium, as wide as the ostium), then the vessel.
   *Insertion depth* ``d`` is how far the tip would be past the ostium if the catheter lay on
   the centreline: the base plate sits on the path at arc length ``d - L`` (``L`` the
   catheter's length), along the path's twist-free frame there, rolled once about the axis as
   ``design-for`` rolls it (the largest bend of the path to the target points straight at a
   wire). Past ``d = L`` the base enters the vessel (a passive shaft that follows the
   centreline).
2. **The wall** is a :class:`~activecath.models.multibody.LumenObstacle`: convex tiles whose
   inner faces have their corners on the lumen circles (32 around, rings spaced so that the
   wall's chords stay within 2 um of the curved wall), from the guide's start to a little past
   the target. Tiles share their faces, so there is no gap to leak through; each is 1 mm thick
   (a disk would have to sink 1 mm into it to come out on the other side; contacts here sink
   micrometres). The catheter collides with it as in the multibody model: disks as oblate
   ellipsoids of their radius and thickness, the backbone as capsules.
3. **Insertion** is MuJoCo's damped dynamics of the multibody chain with its base fixed and the
   wall sliding back over it (a driven free body: its pose and velocity are prescribed at every
   time step, so the contacts see the sliding speed), which is the same as pushing the catheter
   in (the base frame moves slowly and steadily: its inertial forces are nil). Each step
   advances ``step`` (0.5 mm) in ``5 tau`` of simulated time
   with the wire tensions ramped from the last step's to this step's, then holds until the
   chain is at rest (out-of-balance joint torque below 1 % of the largest driving torque) or
   ``10 tau`` have passed. ``tau = 2 / omega_1`` is the joint damping time that damps the
   catheter's first cantilever mode critically (``omega_1 = 1.875^2 sqrt(EI / (mu L^4))``,
   ``mu`` its mass per length); the dynamics are a way to the quasi-static states, not a claim
   about speed (no blood, no inertia of the shaft outside).
4. **Steering** (configuration from the path): at each depth, section ``k`` (catheter arc
   lengths ``a_k .. b_k``, on the path at ``d - L + a_k .. d - L + b_k``) must bend by the
   path's turning angle over that span, toward the path's direction, the frames carried from
   section to section without twist, exactly as ``design-for`` computes the bends (sections
   still in the guide stay straight). The tensions come from the numerical inverse
   (:func:`activecath.kinematics.inverse.inverse`) of the free catheter in the ``steering`` model
   (``cosserat`` by default; ``constant_curvature`` is instant and coarser; ``none`` inserts
   a passive catheter). The wall takes up what the free shape misses. Tensions are capped at
   the wires' allowed tension (breaking load / 2, as ``design-for``).
5. **Measured at every step**: the tip (in the vessel's frame), its arc length on the path and
   distance from the centreline; the wall's normal force on the catheter (sum over contacts,
   MuJoCo's ``mj_contactForce``) and the largest single contact force; the penetration, both as
   MuJoCo's deepest contact and *geometrically*: how far any disk rim (32 points on each face of
   every disk, its true cylinder, not the ellipsoid) or the backbone surface lies outside the
   true circular lumen; backbone strain; the out-of-balance torque.
6. **Reached** when the tip's nearest point on the path is within ``reach_tolerance`` (0.25 mm)
   of the target and the tip is inside the lumen. The run stops there, or when the tip stops
   advancing (5 steps without progress), the wall force exceeds ``max_wall_force``, the
   insertion passes the target by ``overshoot`` (3 mm) or the vessel's end, or the dynamics
   fail (MuJoCo's words never reach the user; :func:`~activecath.models.base.numerical_failure`).

7. **Friction and the push.** The wall's contacts carry Coulomb friction of coefficient
   ``friction`` (MuJoCo's default pyramidal friction cone, condim 3: sliding friction only). The
   *insertion force* is the push the hub must give along the catheter's base axis: the wall's
   contact forces on the catheter (normal and friction) along that axis, reversed, averaged over
   the last quarter of each step's motion (while sliding: kinetic friction). The contacts are
   also recorded where they are along the path (``contact_s``, ``contact_force``). A run whose
   tip stops advancing says how hard the hub pushed and where the wall pressed hardest.

Default friction coefficient: :data:`DEFAULT_FRICTION` = 0.1, the upper end of the 0.01-0.1 that
hydrophilic coatings of medical devices measure in pinch tests (Simon 2011, Biocoat; PTFE 0.2-0.3
there), matching Schröder's (1993) measurement that a hydrophilic coat slides with about one sixth
of the friction of bare steel and PTFE with one half. Studies on vessel tissue (porcine aorta:
Takashima et al. 2007; Lin et al. 2020) find friction rising steeply once the endothelial
glycocalyx is degraded: set ``friction`` for the catheter and the vessel at hand (0 for the
frictionless wall of earlier versions).

The reference for the friction (``tests/vessels/test_navigation_friction.py``): a flexible
catheter pulled back through a circular bend of known angle ``phi`` against a tip load follows the
capstan law ``F_hub = F_tip exp(mu phi)`` (Euler-Eytelwein) within the chain's discretisation.

Assumptions: Coulomb friction with one coefficient (no stick-slip difference, no speed
dependence); a rigid, static vessel (no heartbeat, no wall compliance); no gravity, no blood; the
multibody model's own (rigid disks, jointed backbone, frictionless wire holes).

References
----------
Schröder, J. (1993). The mechanical properties of guidewires, part III: sliding friction.
Cardiovasc. Intervent. Radiol. 16(2), 93-97. doi:10.1007/BF02602986
Simon, J. (2011). A lubricious coating that has dry lubricity. Biocoat, Inc.
http://info.biocoat.com/bid/69020/A-Lubricious-Coating-That-Has-Dry-Lubricity
Takashima, K. et al. (2007). Contact and friction between catheter and blood vessel. Tribol. Int.
40(2), 319-328. doi:10.1016/j.triboint.2005.10.010
Lin, C., Kaper, H. J., Li, W., Splinter, R., Sharma, P. K. (2020). Role of endothelial glycocalyx in
sliding friction at the catheter-blood vessel interface. Sci. Rep. 10, 11855.
doi:10.1038/s41598-020-68870-x
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.files import load_design
from ...design.units import MM
from ...models.base import Shape
from ._insertion_path import InsertionPath
from ._io import load_vessel
from ._vessel import Vessel, VesselError, resolve_target

__all__ = ["NavigationOptions", "NavigationResult", "navigate"]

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
def navigate(
    design: Catheter | str | os.PathLike[str],
    vessel: Vessel | str | os.PathLike[str],
    *,
    target: str | None = None,
    target_s: float | None = None,
    options: NavigationOptions | None = None,
    progress: Any = None,
) -> NavigationResult:
    """Insert ``design`` into ``vessel`` in the multibody model, steering it to follow the path.

    Parameters
    ----------
    design : Catheter, design name or file
    vessel : Vessel, phantom name or vessel file
    target : str, optional
        Segment whose distal end is the target (default: ``proximal``'s, as ``design-for``; the
        vessel's end when it has no segments).
    options : NavigationOptions, optional
    progress : callable, optional
        Called after every step with ``(step, insertion m, tip arc length m)``.

    Returns
    -------
    NavigationResult
        ``reached`` and ``reason``; everything measured at every step.

    Raises
    ------
    VesselError
        Bad input (unknown target, a design that does not fit the lumen, bad options).
    ConvergenceError
        The simulation could not start (plain words).
    """
    start_time = time.perf_counter()
    options = options or NavigationOptions()
    catheter = load_design(design)
    vessel = load_vessel(vessel)
    target_name, target_s = resolve_target(vessel, target, target_s)
    _check_fits(catheter, vessel, target_s)
    from ._navigation_run import Run

    run = Run(catheter, vessel, target_s, options)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="MuJoCo:")  # MuJoCo's words are not for users
        reason, reached = run.insert(progress)
    return run.result(reached, reason, target_name, target_s, time.perf_counter() - start_time)


def _check_fits(catheter: Catheter, vessel: Vessel, target_s: float) -> None:
    disk = max(s.disk_diameter for s in catheter.sections)
    narrow_s, narrow_d = vessel.narrowest(0.0, target_s)
    if disk >= narrow_d:
        raise VesselError(
            f"design {catheter.name!r}: disks of {disk / MM:.3g} mm do not fit the lumen on the way to the target "
            f"(narrowest {narrow_d / MM:.3g} mm at {narrow_s / MM:.3g} mm); try 'activecath design-for "
            f"{vessel.name}'")
