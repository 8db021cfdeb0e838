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

import os
import time
import warnings
from typing import Any

from ...design.catheter import Catheter
from ...design.files import load_design
from ...design.units import MM
from ._io import load_vessel
from ._navigation_types import DEFAULT_FRICTION, STEERING_MODELS, NavigationOptions, NavigationResult
from ._vessel import Vessel, VesselError, resolve_target

__all__ = ["DEFAULT_FRICTION", "STEERING_MODELS", "NavigationOptions", "NavigationResult", "navigate"]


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
