"""Large deflection theory: the paper's eccentrically loaded equivalent bar (Sec. III.A, Appendix).

The backbone between two wire guides is a planar elastica loaded at its ends by the wire
forces. Cut the bar anywhere: the wires crossing the cut run straight (the paper's (A.30)), so
the backbone carries the compressive resultant ``P`` of their tensions along a fixed line, offset
``e`` from the chord that joins the bar's ends. The bending moment at a point is ``P (y + e)``
with ``y`` the point's distance from the chord, eq. (1)/(A.1):

.. math::  EI\\,\\frac{d\\theta}{ds} + P\\,y + M = 0, \\qquad M = P e,

which, with :math:`k^2 = P/EI` (A.3) and :math:`dy/ds = \\sin\\theta` (A.17), is the elastica
(A.4) :math:`\\theta'' + k^2 \\sin\\theta = 0` with first integral (A.5)
:math:`\\theta'^2 = k^2(\\lambda^2 - 4\\sin^2(\\theta/2))`. Here ``theta`` is the tangent angle to
the chord. The solution is symmetric about the bar's middle (Fig. 4c): the half bar of length
``L/2`` runs from ``theta = theta0/2`` at the loaded end to ``theta = 0`` at the middle (A.2),
and the other half is its mirror image, so the end tangents differ by ``theta0``, the bar's bend.

Boundary conditions of the half bar (Fig. 4c), in the chord frame ``(x, y)`` of the paper
---------------------------------------------------------------------------------------
- end ``A`` (the bar's base, ``s = 0``): ``x = y = 0`` (the end lies on the chord), tangent at
  ``theta0/2`` to the chord, bending moment ``EI theta' = -M`` (only the eccentric couple acts
  there, because ``y = 0``);
- middle (``s = L/2``): ``theta = 0`` (tangent parallel to the chord, by symmetry),
  ``y = delta_y`` (largest deflection, A.18), ``x = delta_x`` (A.19).
- The clamped base fixes the base tangent along ``z``; the chord therefore leans by ``theta0/2``
  toward the bending direction (A.14, corrected) and the tip tangent by ``theta0`` (A.11).

Symbols
-------
=============  ===========================================  =========================
code           meaning                                      paper
=============  ===========================================  =========================
theta (bar)    bend of one equivalent bar, rad              theta_0
beta           bending direction, rad, from +x toward +y    beta_0
k              sqrt(P / EI), 1/m                            k, (A.3)
e              moment arm M / P of the wire resultant, m    M / P, (A.16)
lam            sqrt(4 sin^2(theta0/4) + k^2 e^2)            lambda, (A.8)
p, m           modulus lam/2 and parameter p^2              lambda/2 in (A.10)
phi            amplitude, sin(theta/2) = p sin(phi)         phi, (A.6), (A.9)
phi0           amplitude at the loaded end                  phi_0, (A.7)
delta_x/y      half-chord and largest deflection, m         delta_x, delta_y (A.18-19)
F, E           incomplete elliptic integrals, 1st/2nd kind  "K", E in (A.10), (A.19-21)
=============  ===========================================  =========================

The two readings of the equivalent bar
--------------------------------------
``equivalent_bar="per_unit"`` (default): a *unit* is one flexible gap between two disks
(``n = disk_count`` per section, the 5 mm "flexible backbone" L3 of the paper's Table I). Every
gap of a section carries the same wires with the same tensions, so every gap is the same
equivalent bar of length ``g`` (the gap length) with the bend ``theta_section / n`` (A.33); the
disks are rigid and straight. For guided, frictionless wires this is not an approximation: a
guided wire does run straight from hole to hole across each gap, so each gap *is* the
eccentric column of Fig. 4. (A.33)'s ``h_n ~ n |L - l_i|`` then holds exactly.

``equivalent_bar="whole"``: each section is one bar of length equal to the section length
(the paper's "L is length of the catheter", (A.10); 25 mm for Table I), the wire straight from
the hole at the section's start to the hole at its end ((A.26)-(A.30) with base holes
``b_i = r d_i'`` and tip holes ``a_i = O' + r R d_i'``). The rigid disks (the fixed base plate
included) are idealised as part of the bar and a guided wire is treated as if it touched only
the section's end disks. It is the literal reading of the text and exact for an unguided wire
in a catheter without rigid plates; for the Table I device it overstates the flexible length
(25 mm against 20 mm) and ignores the intermediate guides.

Multi-section catheters: every section (whole) or every gap (per unit) is its own bar, loaded
by all wires that pass through it, bent in its own start frame; sections compose by rotation.

Wire forces and the moment (A.16)
---------------------------------
Because the bar is symmetric, reflecting through the plane that bisects the chord maps every
base hole onto its tip hole; every straight wire in a bar is therefore parallel to the chord,
whatever its angle. Their resultant ``P = sum P_i`` acts along the chord direction through the
point ``X = sum P_i r_i d_i' / P`` of the end plate. The bend lies in the plane of ``X`` (a
resultant outside that plane would twist the bar, assumption (2)), so
``beta0 = atan2(X)``, and the exact moment arm is ``e = |X| cos(theta0/2)``
(``moment="exact"``; for one wire it is the paper's ``M = P r cos(theta0/2)``).

``moment="paper"`` (default) uses (A.16): the resultant of two adjacent wires ``i, j`` acts on
the segment between their holes; the sine rule in that triangle, with each hole's lever arm
taken as its full distance ``r sin(phi_i)`` from the chord line (A.15), gives
``M = P sin(D) rho_i rho_j / (rho_j sin(D - g) + rho_i sin(g))`` with ``D`` the angle between the
two wires, ``g = beta0 - alpha_i`` and ``rho_i = r_i sin(phi_i)``. Generalised to any wire
angles and radii (the printed form has ``D = 2 pi / 3`` and equal radii) and, so that it is
defined for any tension set, applied as a projection factor: ``e = |X| f`` with
``f = rho_A16(theta0, beta0) / rho_planar(beta0)``, the ratio of (A.16)'s polar distance of
the edge at ``beta0`` to the same distance with the true radii. When only one wire or two
adjacent wires pull (the paper's domain) this is (A.16) exactly. Between two wires it differs
from the exact resultant by a few per cent at 0.6-1 rad (the errata note).

Departures from the printed formulas
------------------------------------
- (A.5): the leading minus sign only gives the direction of ``s``; ``s`` runs here from the
  loaded end (``theta = theta0/2``) to the middle with ``ds = -dtheta / (k sqrt(...))``.
- (A.10), (A.21): the integral is the incomplete elliptic integral of the **first** kind
  ``F(phi0 | p)`` with modulus ``p = lam/2`` (the paper writes K); scipy's ``ellipkinc`` and
  ``ellipeinc`` take the parameter ``m = p^2``. ``m > 1`` (``k e`` near 2, far beyond the
  designs' loads) is handled by the reciprocal-modulus transformation, which scipy does not do.
- (A.7): ``phi0 = atan2(2 sin(theta0/4), k e)``, the same angle as the printed arcsin but
  accurate for every ``theta0``.
- (A.12): ``d2' = (-1/2, +sqrt(3)/2, 0)``, ``d3' = (-1/2, -sqrt(3)/2, 0)`` (printing typo); in
  general ``d_i' = (cos alpha_i, sin alpha_i, 0)`` for the design's wire angles.
- (A.14): ``c = (sin(theta0/2) cos beta0, sin(theta0/2) sin beta0, cos(theta0/2))``, the
  signs agreeing with (A.20).
- (A.16): generalised as described above; the exact resultant is ``moment="exact"``.
- (A.18): ``delta_y = 2 lam sin^2(phi0/2) / k`` (= ``lam (1 - cos phi0) / k``, without the
  cancellation at small angles).
- (A.23): the order is ``T = Trans(O') Rot(theta0)``, i.e. ``p = O' + R p'``.
- (A.26)-(A.31): hole coordinates are ``r d_i'`` (base) and ``O' + r R d_i'`` (tip).
  The wire length (A.30) of a bar is then, in closed form,
  ``l_i = 2 delta_x - 2 r_i sin(theta0/2) cos(alpha_i - beta0)``.
- (A.32): the shortening is kept signed, ``L - l_i`` (the absolute value would turn a wire
  that must be let out into one that is pulled); for the pulled wire it is the same number.
- (A.33): with ``per_unit`` the factor ``n`` is exact, not approximate (identical units).
- The "dichotomy" for ``k`` is :func:`scipy.optimize.brentq` on a verified bracket.

References
----------
- Liu, Xu, Qi, "Simulation and Kinematic Modelling of a Wire-driven Active Interventional
  Catheter for PCI", Sec. III.A and Appendix, eqs. (1)-(4), (A.1)-(A.33).
- Frisch-Fay, *Flexible Bars*, Butterworths, 1962 (the eccentrically loaded elastica).
- Timoshenko & Gere, *Theory of Elastic Stability*, 2nd ed., 1961, sec. 1.11 (eccentric column,
  the small-deflection limit used in the tests).
"""

from ._elastica import (
    EquivalentBar,
    bar_length_residual,
    bend_from_load,
    exact_moment_arm,
    load_from_bend,
    paper_moment_arm,
)
from ._model import LargeDeflectionModel, LargeDeflectionOptions
from ._state import LargeDeflectionState

__all__ = [
    "EquivalentBar",
    "LargeDeflectionModel",
    "LargeDeflectionOptions",
    "LargeDeflectionState",
    "bar_length_residual",
    "bend_from_load",
    "exact_moment_arm",
    "load_from_bend",
    "paper_moment_arm",
]
