"""The disk-and-joint chain of a catheter: where every body, joint, mass and wire site sits.

The chain (what :class:`~activecath.models.multibody.MultibodyModel` simulates)
-------------------------------------------------------------------------------
- Every disk is a rigid body (the base plate is fixed to the world).
- Each backbone gap of length ``g`` between two disks is cut into ``m = links_per_gap`` equal
  links of length ``h = g / m``. A joint sits at the middle of every link (the midpoint rule of
  a pseudo-rigid-body rod), so a gap holds ``m`` joints; between joints the backbone is rigid.
  With ``m = 1`` the joint is at the middle of the gap and the two half gaps move with their disks.
- A joint (option ``joint``) is either

  * ``"ball"`` (default): a torsion hinge about the local z axis followed by a ball joint,
    ``R = R_parent Rz(psi) exp(phi)``, with the ball's (isotropic) stiffness ``EI / h`` and the
    hinge's ``k_h = k_b k_t / (k_b - k_t)``, ``k_b = EI/h``, ``k_t = GJ/h``, so that the two in
    series twist at exactly ``GJ/h``. Potential ``k_h psi^2 / 2 + k_b |phi|^2 / 2``: exactly
    isotropic in the bending direction. (A ball joint alone gives torsion the bending
    stiffness, 33 % too stiff for a round rod with nu = 0.33: engine notes.) The hinge carries
    a small armature: with the ball it spans the twist twice, which would make the mass matrix
    singular in the straight pose. Needs ``GJ < EI`` (Poisson ratio > 0).
  * ``"hinges"``: three hinges applied in the order x, y, z of the proximal body's frame,
    ``R = R_parent Rx(q1) Ry(q2) Rz(q3)`` (MuJoCo composes the joints of one body in this
    order), stiffness ``EI/h, EI/h, GJ/h``. Cardan angles couple x and y bending into a twist
    of order ``q1 q2 / 2``, so this chain is slightly anisotropic in the bending direction
    (6e-4 of the tip deflection between wire 1 and wire 2 at 6 deg for Table I, one link per
    gap); it vanishes as links are added.
- Every body's frame has local x, y along the base frame's x, y and z along the backbone
  tangent in the straight reference configuration; its origin is the joint it hangs on (the
  base plate's: the backbone point at s = 0).
- Wires are spatial tendons through sites at their hole points: on both faces of every disk
  they pass (guided) or of the base plate and the end disk only (unguided), the same hole
  points as :func:`activecath.design.routing.wire_face_arc_lengths`. Between sites a tendon is
  straight and frictionless (MuJoCo has no capstan friction on tendons).

Masses and inertias
-------------------
Disks are solid cylinders of the section's ``disk_density`` (the backbone's when absent) over
their thickness (holes ignored: < 3 % of the mass for Table I); the backbone between disks is a
rod of the backbone's density. Each body's mass, centre of mass and inertia are the exact sums
of its coaxial cylinders (parallel-axis theorem). When the design gives no density at all, a
nominal 1000 kg/m^3 is used (``nominal_density``).

MuJoCo refuses a moving body whose mass or inertia is below ``mjMINVAL`` (1e-15 in SI): a
zero-thickness disk on a body with no rod density, or the short thin links of a dense chain
(a 0.15 mm link of a 0.6 mm rod has an axial inertia of 1e-15 kg m^2). Every body's mass and
each principal inertia is therefore floored at

- ``FLOOR_FRACTION`` (1e-9) of the whole chain's mass ``M`` (kg) and of ``M L^2`` (kg m^2,
  the chain's inertia scale about its base), and at least
- ``ABSOLUTE_FLOOR`` (1e-13 kg, 1e-13 kg m^2: 100 x mjMINVAL),

and ``ChainLayout.floored`` says which bodies were raised. Quasi-statics do not depend on
masses or inertias at all without gravity; with gravity (which needs a backbone density, so
every body carries its rod, far above the floors) the floors add nothing. They change the
dynamics (``pull_history``, the settle solver's path) only, by the floors' share of the
chain's mass and inertia (<= 1e-9 per body).

Size
----
A serial chain's joint-space mass matrix is dense: ``nv (nv + 1) / 2`` entries for ``nv``
degrees of freedom, and the static solver's Jacobian is a dense ``nv x nv`` matrix. Memory
therefore grows with ``nv^2`` and MuJoCo's compile time (its constants: inverse weights,
each a solve with the mass matrix) roughly with ``nv^3``: see :func:`chain_size`, which
estimates both from the design before anything is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...design.catheter import Catheter
from ...design.routing import wire_face_arc_lengths

__all__ = ["ChainLayout", "ChainSize", "chain_layout", "chain_size", "dof_for_memory"]

NOMINAL_DENSITY = 1000.0  #: kg/m^3 when the design gives none (dynamics only)
FLOOR_FRACTION = 1e-9  #: per-body mass / inertia floor as a fraction of M and M L^2
ABSOLUTE_FLOOR = 1e-13  #: kg and kg m^2; MuJoCo's compiler refuses values below mjMINVAL = 1e-15

# Measured on the 2-core development machine (MuJoCo 4.1, chains built by ._spec; see
# docs/multibody.md "Size limits"): bytes of MuJoCo's model, data and arena per entry of the
# dense mass matrix, and compile seconds ~ COMPILE_SECONDS * (nv / 1000)^COMPILE_EXPONENT.
_BYTES_PER_MASS_ENTRY = 200.0
_BYTES_FIXED = 30e6
_COMPILE_SECONDS = 1.65
_COMPILE_EXPONENT = 3.1
# One residual evaluation costs ~ _RESIDUAL_SECONDS * nv * (wire sites) (tendon Jacobians).
_RESIDUAL_SECONDS = 2e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class ChainSize:
    """How big the chain of a design will be, estimated before it is built.

    Attributes
    ----------
    links_per_gap : int
    joint : str
    bodies, joints, dof : int
        Rigid bodies (base plate included), joints and degrees of freedom (``nv``).
    sites : int
        Wire hole sites, all wires.
    memory : float
        Bytes: MuJoCo's compiled model and data (dense serial-chain mass matrix) plus the
        static solver's dense Jacobian and its factors.
    compile_seconds, jacobian_seconds : float
        Rough wall times on the reference machine (2 cores): compiling the model, and one
        finite-difference Jacobian of the static solver (a solve needs one to a few).
    """

    links_per_gap: int
    joint: str
    bodies: int
    joints: int
    dof: int
    sites: int
    memory: float
    compile_seconds: float
    jacobian_seconds: float

    def describe(self) -> str:
        """One line: size and the estimates, for error messages and docs."""
        return (f"{self.bodies:,} bodies, {self.dof:,} degrees of freedom (links_per_gap = "
                f"{self.links_per_gap}, joint = {self.joint!r}): about {_bytes(self.memory)} of memory, "
                f"{_seconds(self.compile_seconds)} to build and {_seconds(self.jacobian_seconds)} "
                f"per Newton Jacobian on a 2-core machine")


def _bytes(value: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if value >= scale:
            return f"{value / scale:.3g} {unit}"
    return f"{value / 1e3:.3g} kB"


def _seconds(value: float) -> str:
    if value >= 86400:
        return f"{value / 86400:.3g} days"
    if value >= 3600:
        return f"{value / 3600:.3g} h"
    if value >= 60:
        return f"{value / 60:.3g} min"
    return f"{value:.2g} s"


def chain_size(catheter: Catheter, links_per_gap: int, joint: str = "ball") -> ChainSize:
    """Estimate the chain's size, memory and build time from the design alone (cheap).

    Parameters
    ----------
    catheter : Catheter
    links_per_gap : int
    joint : {"ball", "hinges"}

    Returns
    -------
    ChainSize

    Examples
    --------
    >>> from activecath import load_design
    >>> size = chain_size(load_design("liu2020"), 4)
    >>> size.bodies, size.dof
    (17, 64)
    """
    gaps = sum(sec.disk_count for sec in catheter.sections)
    joints = gaps * links_per_gap
    dof = joints * (4 if joint == "ball" else 3)
    # zero-thickness disks have one face: the sites at a face are shared
    faces_per_disk = [1 if sec.disk_thickness == 0 else 2 for sec in catheter.sections]
    sites = 0
    for w in catheter.wires:
        if w.guided:
            sites += faces_per_disk[0] + sum(
                faces_per_disk[k] * catheter.sections[k].disk_count for k in range(w.section + 1))
        else:
            sites += faces_per_disk[0] + faces_per_disk[w.section]
    memory = _memory(dof)
    compile_s = _COMPILE_SECONDS * (dof / 1000.0) ** _COMPILE_EXPONENT
    jacobian_s = _RESIDUAL_SECONDS * dof * dof * max(sites, 1)
    return ChainSize(links_per_gap=links_per_gap, joint=joint, bodies=joints + 1, joints=joints, dof=dof,
                     sites=sites, memory=memory, compile_seconds=compile_s, jacobian_seconds=jacobian_s)


@dataclass(frozen=True, slots=True, kw_only=True)
class ChainLayout:
    """Where everything of the disk-and-joint chain sits along the backbone (straight reference).

    Attributes
    ----------
    body_origin_s : ndarray, shape (n_bodies,)
        Arc length of each body's frame origin (body 0 = fixed base plate, s = 0; the others
        their joint), m.
    body_span : ndarray, shape (n_bodies, 2)
        Backbone arc-length interval each body carries, m.
    joint_s : ndarray, shape (n_joints,)
        Arc length of every joint (``joint_s == body_origin_s[1:]``), m.
    link_length : ndarray, shape (n_joints,)
        Length h of the link each joint stands for, m.
    bending_stiffness, torsional_stiffness : ndarray, shape (n_joints,)
        EI/h and GJ/h, N·m/rad.
    disk_body : ndarray of int, shape (n_disks,)
        Body carrying each disk (base plate first).
    wire_sites : tuple of (ndarray of int, ndarray), one per wire
        Site bodies and arc lengths of every hole point the wire passes, base first.
    mass, com_s, inertia : ndarray
        Per body, as MuJoCo gets them (floors applied): kg, arc length of the centre of mass
        (m), diagonal inertia about it in the body frame (kg m^2, shape (n_bodies, 3)).
    design_mass : ndarray, shape (n_bodies,)
        kg, before the floors (zero where the design gives the body no mass).
    floored : ndarray of bool, shape (n_bodies,)
        Bodies whose mass or an inertia was raised to the floor (module docstring).
    nominal_density : bool
        No density in the design: 1000 kg/m^3 assumed for the dynamics.
    """

    catheter: Catheter = field(repr=False, compare=False)
    links_per_gap: int
    body_origin_s: NDArray[np.float64]
    body_span: NDArray[np.float64]
    joint_s: NDArray[np.float64]
    link_length: NDArray[np.float64]
    bending_stiffness: NDArray[np.float64]
    torsional_stiffness: NDArray[np.float64]
    disk_body: NDArray[np.int64]
    wire_sites: tuple[tuple[NDArray[np.int64], NDArray[np.float64]], ...]
    mass: NDArray[np.float64]
    com_s: NDArray[np.float64]
    inertia: NDArray[np.float64]
    design_mass: NDArray[np.float64]
    floored: NDArray[np.bool_]
    nominal_density: bool

    @property
    def body_count(self) -> int:
        return len(self.body_origin_s)

    @property
    def joint_count(self) -> int:
        return len(self.joint_s)

    def body_of(self, s: ArrayLike, *, distal: bool = True) -> NDArray[np.int64]:
        """Body carrying backbone point ``s`` (at a joint: the distal body, or the proximal)."""
        s = np.asarray(s, dtype=np.float64)
        side = "right" if distal else "left"
        idx = np.searchsorted(self.joint_s, s + (1e-12 if distal else -1e-12), side=side)
        return idx.astype(np.int64)

    @property
    def sample_s(self) -> NDArray[np.float64]:
        """Backbone samples: 0, every disk face, every joint and section end (sorted, unique)."""
        cat = self.catheter
        pts = np.concatenate([[0.0], cat.disk_spans.ravel(), self.joint_s, cat.section_ends])
        return _unique_sorted(pts)


def _unique_sorted(values: NDArray[np.float64], tol: float = 1e-12) -> NDArray[np.float64]:
    v = np.sort(values)
    keep = np.concatenate([[True], np.diff(v) > tol])
    return v[keep]


def _cylinder(mass: NDArray[np.float64], radius: NDArray[np.float64], length: NDArray[np.float64]):
    """Transverse and axial inertia of solid cylinders about their own centres."""
    return mass * (3 * radius**2 + length**2) / 12.0, 0.5 * mass * radius**2


def _memory(dof: float) -> float:
    """Bytes of a chain with ``dof`` degrees of freedom (see :class:`ChainSize`)."""
    return _BYTES_FIXED + _BYTES_PER_MASS_ENTRY * dof * (dof + 1) / 2 + 2 * 8.0 * dof**2


def dof_for_memory(memory: float) -> int:
    """The largest chain (degrees of freedom) whose memory estimate fits in ``memory`` bytes."""
    a = 0.5 * _BYTES_PER_MASS_ENTRY + 16.0  # bytes per dof^2
    b = 0.5 * _BYTES_PER_MASS_ENTRY
    c = _BYTES_FIXED - memory
    if c >= 0:
        return 0
    return int((-b + math.sqrt(b * b - 4 * a * c)) / (2 * a))


def chain_layout(catheter: Catheter, links_per_gap: int = 1) -> ChainLayout:
    """Lay out the disk-and-joint chain of ``catheter`` (see the module docstring).

    Parameters
    ----------
    catheter : Catheter
    links_per_gap : int
        Rigid links (and joints) per backbone gap, >= 1.

    Returns
    -------
    ChainLayout

    Examples
    --------
    >>> from activecath import load_design
    >>> lay = chain_layout(load_design("liu2020"), 2)
    >>> lay.body_count, lay.joint_count, bool(lay.floored.any())
    (9, 8, False)
    """
    if not (isinstance(links_per_gap, int) and links_per_gap >= 1):
        raise ValueError(f"links_per_gap must be an integer >= 1, got {links_per_gap!r}")
    cat = catheter
    bb = cat.backbone
    disks = cat.disk_spans
    gaps = cat.gap_spans
    m = links_per_gap
    h_gap = (gaps[:, 1] - gaps[:, 0]) / m
    k = np.arange(m)
    joint_s = (gaps[:, 0, None] + (k[None, :] + 0.5) * h_gap[:, None]).ravel()
    link_h = np.repeat(h_gap, m)
    origin = np.concatenate([[0.0], joint_s])
    span = np.column_stack([origin, np.concatenate([joint_s, [cat.length]])])
    n_bodies = len(origin)

    # Which body carries each disk: the one whose span holds the disk's centre.
    disk_body = np.searchsorted(joint_s, cat.disk_centers, side="right").astype(np.int64)

    # Densities (nominal when the design gives none at all).
    rho_bb = bb.material.density
    disk_rho = [cat.sections[int(j)].disk_density for j in cat.disk_sections]
    disk_rho = [r if r is not None else rho_bb for r in disk_rho]
    nominal = rho_bb is None and all(r is None for r in disk_rho)
    rho_bb_eff = rho_bb if rho_bb is not None else (NOMINAL_DENSITY if nominal else 0.0)
    disk_rho_eff = np.array([r if r is not None else (NOMINAL_DENSITY if nominal else 0.0) for r in disk_rho])

    # Cylinder pieces (mass, centre s, radius, length, body): the rod between disk faces and
    # joints, and the disks themselves.
    cuts = np.unique(np.concatenate([disks.ravel(), joint_s]))
    lo, hi = cuts[:-1], cuts[1:]
    mid = 0.5 * (lo + hi)
    # keep the rod pieces in gaps (not inside a disk)
    in_gap = np.zeros(len(mid), dtype=bool)
    gi = np.searchsorted(gaps[:, 0], mid, side="right") - 1
    ok = gi >= 0
    in_gap[ok] = mid[ok] < gaps[gi[ok], 1]
    rod_len = (hi - lo)[in_gap]
    rod_mid = mid[in_gap]
    rod_mass = rho_bb_eff * bb.area * rod_len
    radius_disk = 0.5 * np.array([cat.sections[int(j)].disk_diameter for j in cat.disk_sections])
    t_disk = disks[:, 1] - disks[:, 0]
    disk_mass = disk_rho_eff * math.pi * radius_disk**2 * t_disk
    piece_mass = np.concatenate([rod_mass, disk_mass])
    piece_s = np.concatenate([rod_mid, cat.disk_centers])
    piece_it, piece_ia = _cylinder(piece_mass, np.concatenate([np.full(len(rod_len), bb.outer_radius), radius_disk]),
                                   np.concatenate([rod_len, t_disk]))
    piece_body = np.concatenate([np.searchsorted(joint_s, rod_mid, side="right"), disk_body])

    mass = np.bincount(piece_body, weights=piece_mass, minlength=n_bodies)
    moment = np.bincount(piece_body, weights=piece_mass * piece_s, minlength=n_bodies)
    com = np.where(mass > 0, moment / np.where(mass > 0, mass, 1.0), origin)
    arm = piece_s - com[piece_body]
    it = np.bincount(piece_body, weights=piece_it + piece_mass * arm**2, minlength=n_bodies)
    ia = np.bincount(piece_body, weights=piece_ia, minlength=n_bodies)
    inertia = np.column_stack([it, it, ia])

    total = float(mass.sum())
    mass_floor = max(FLOOR_FRACTION * total, ABSOLUTE_FLOOR)
    inertia_floor = max(FLOOR_FRACTION * total * cat.length**2, ABSOLUTE_FLOOR)
    floored = (mass < mass_floor) | np.any(inertia < inertia_floor, axis=1)
    floored[0] = False  # the base plate is welded to the world: MuJoCo ignores its inertia
    design_mass = mass.copy()
    mass = np.where(floored, np.maximum(mass, mass_floor), mass)
    inertia = np.where(floored[:, None], np.maximum(inertia, inertia_floor), inertia)

    # The sites of each wire: a face belongs to a disk (faces never coincide with joints).
    sites = []
    for i in range(cat.wire_count):
        faces = wire_face_arc_lengths(cat, i)
        face_disk = np.clip(np.searchsorted(disks[:, 0], faces + 1e-12, side="right") - 1, 0, len(disks) - 1)
        sites.append((disk_body[face_disk], faces))

    return ChainLayout(
        catheter=cat,
        links_per_gap=m,
        body_origin_s=origin,
        body_span=span,
        joint_s=joint_s,
        link_length=link_h,
        bending_stiffness=bb.bending_stiffness / link_h,
        torsional_stiffness=bb.torsional_stiffness / link_h,
        disk_body=disk_body,
        wire_sites=tuple(sites),
        mass=mass,
        com_s=com,
        inertia=inertia,
        design_mass=design_mass,
        floored=floored,
        nominal_density=nominal,
    )
