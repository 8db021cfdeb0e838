"""The plausibility gate every solve passes through, and the warnings for unwise answers.

A model's own convergence test says that its equations are met to a tolerance; it does not
say that the answer is a shape a real catheter could take. A spurious root of a coarse
discretization (a tip 10^22 m away), a rotation that is no longer a rotation or a wire bent
tighter than its routing radius all satisfy some residual. :func:`check` is the one place that
refuses them, for every model: a shape that fails it is *not converged*, and the reason names
the check. :func:`warnings_for` names what is possible but unwise.

The checks (each a necessary condition of any physical answer, whatever the model):

1. every number is finite;
2. every frame (backbone samples and disks) is a rotation: ``|R^T R - I| <= 1e-6``, det > 0;
3. the backbone is no longer than it can stretch: the polyline through the samples (never
   longer than the curve) is at most ``L (1 + e_max)``, with ``e_max`` the largest strain the
   loads can cause, ``(sum of tensions + |tip force| + weight) / min(EA, kGA)`` (the backbone's
   force is the external force minus the wire pulls, so no larger); the tip is then no
   farther from the base than the stretched backbone either;
4. every wire path has a possible length: positive and no shorter than the straight line
   between its ends; where the wires follow the backbone at their offset (the constant
   curvature arc and the Cosserat routing) the offset curve must not fold back on itself:
   ``1 + (u x r)_z > 0`` along the wire (a bend tighter than the routing radius would pass the
   wire through the backbone's axis);
5. no wire carries more than its ``max_tension`` (its breaking load) where the design says.

Warnings (:func:`warnings_for`): backbone or wire strain above the material's elastic limit
(design keys ``elastic_strain_limit_percent``), a section turned by more than 180 deg (its
``bending_angles`` entry, the angle between end tangents, then reads as less), consecutive
disks whose rims pass through each other, and the backbone passing through itself.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..design.geometry import rotation_vectors_between

__all__ = ["check", "discrete_turning", "non_finite_fields", "strain_warnings", "warnings_for"]

_ORTHONORMAL_TOL = 1e-6
NON_FINITE = "non-finite values in"  #: how the reason of a non-finite result starts
_LENGTH_RTOL = 1e-6


def _rotation_error(R: NDArray[np.float64]) -> tuple[float, float]:
    """Largest |R^T R - I| entry and smallest determinant over a stack (n, 3, 3)."""
    if R.size == 0:
        return 0.0, 1.0
    gram = np.einsum("nji,njk->nik", R, R)
    gram[:, 0, 0] -= 1.0
    gram[:, 1, 1] -= 1.0
    gram[:, 2, 2] -= 1.0
    # det = (c0 x c1) . c2 for the columns
    c0, c1, c2 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    det = (c0[:, 1] * c1[:, 2] - c0[:, 2] * c1[:, 1]) * c2[:, 0] + \
        (c0[:, 2] * c1[:, 0] - c0[:, 0] * c1[:, 2]) * c2[:, 1] + \
        (c0[:, 0] * c1[:, 1] - c0[:, 1] * c1[:, 0]) * c2[:, 2]
    return float(np.max(np.abs(gram))), float(np.min(det))


def discrete_turning(rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors (base of each interval's start frame) between consecutive frames.

    ``rotvec(R_k^T R_{k+1})`` for k = 0 .. n-2, shape (n-1, 3): the curvature vector times the
    interval's length, exact for any angle below pi (the rotation log map,
    :func:`..design.geometry.rotation_vectors_between`).
    """
    return rotation_vectors_between(rotations)


def _load_strain_bound(shape) -> float:
    """Largest backbone strain the loads of this shape can cause (see the module docstring)."""
    cat = shape.catheter
    bb = cat.backbone
    force = 0.0
    for t in shape.wire_tensions.tolist():
        if t == t:  # NaN-safe (the kernel reports non-finite values itself)
            force += abs(t)
    act = shape.actuation
    if act is not None:
        f = act.tip_force
        force += math.sqrt(float(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]))
        if act.gravity is not None and bb.mass_per_length is not None:
            mass = bb.mass_per_length * cat.length
            for sec in cat.sections:
                rho = sec.disk_density if sec.disk_density is not None else bb.material.density
                if rho is not None:
                    mass += rho * math.pi / 4 * sec.disk_diameter**2 * sec.disk_thickness * (sec.disk_count + 1)
            force += mass * float(np.linalg.norm(act.gravity))
    return force / min(bb.axial_stiffness, bb.shear_stiffness)


def _constants(cat) -> dict:
    """Per-design arrays the checks need (computed once per catheter)."""
    found = cat._cache.get("gate")
    if found is None:
        spans = cat.disk_spans
        phi = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        found = cat._cache.setdefault("gate", {
            "offsets": np.ascontiguousarray(cat.wire_offsets),
            "wire_end_s": np.ascontiguousarray(cat.section_ends[cat.wire_sections]),
            "limits": np.array([np.inf if w.max_tension is None else w.max_tension for w in cat.wires]),
            "starts": np.ascontiguousarray(cat.section_starts), "ends": np.ascontiguousarray(cat.section_ends),
            "half": np.ascontiguousarray(0.5 * (spans[:, 1] - spans[:, 0])),
            "radius": np.array([0.5 * cat.sections[k].disk_diameter for k in cat.disk_sections]),
            "rim": np.ascontiguousarray(np.column_stack([np.cos(phi), np.sin(phi)])),
        })
    return found


def check(shape, *, offset_routing: bool) -> str | None:
    """The first failed plausibility check of ``shape`` as a reason, or None if it passes.

    ``offset_routing``: the model's wires follow the backbone at their routing offset (check 4's
    fold test applies); False for chord-routed models.
    """
    from . import _gate_kernels as GK

    cat = shape.catheter
    c = _constants(cat)
    L = cat.length
    strain = _load_strain_bound(shape)
    allowed = L * (1.0 + strain) * (1.0 + _LENGTH_RTOL) + 1e-12
    code, i, va, vb = GK.plausibility(
        np.ascontiguousarray(shape.s, dtype=float), np.ascontiguousarray(shape.positions, dtype=float),
        np.ascontiguousarray(shape.rotations, dtype=float), np.ascontiguousarray(shape.wire_lengths, dtype=float),
        np.ascontiguousarray(shape.wire_displacements, dtype=float),
        np.ascontiguousarray(shape.wire_tensions, dtype=float), c["offsets"], c["wire_end_s"], allowed,
        bool(offset_routing), _ORTHONORMAL_TOL, _LENGTH_RTOL)
    if code == GK.CHECK_NONFINITE:
        return f"{NON_FINITE} {', '.join(non_finite_fields(shape)) or 'the backbone'}"
    if code == 0:
        given = shape._lazy.get("disk_rotations")
        if isinstance(given, np.ndarray):  # disk frames the model reports (not interpolated samples)
            err, det = _rotation_error(given)
            if not np.all(np.isfinite(given)):
                return f"{NON_FINITE} disk_rotations"
            if err > _ORTHONORMAL_TOL or det <= 0.0:
                code, va, vb = GK.CHECK_ROTATION, err, det
    if code == GK.CHECK_ROTATION:
        return f"frames are not rotations (|R^T R - I| = {va:.2g} > {_ORTHONORMAL_TOL:g}, smallest det {vb:.3g})"
    if code == GK.CHECK_LENGTH:
        return (f"backbone {va * 1e3:.6g} mm long, more than it can stretch "
                f"({vb * 1e3:.6g} mm at strain {strain:.3g}): a spurious root")
    if code == GK.CHECK_WIRE_LENGTH:
        return f"wire {i + 1} path length {va * 1e3:.4g} mm is not positive"
    if code == GK.CHECK_SHORT_WIRE:
        return (f"wire {i + 1} path {va * 1e3:.6g} mm is shorter than the straight "
                f"line between its ends ({vb * 1e3:.6g} mm)")
    if code == GK.CHECK_FOLD:
        return (f"wire {i + 1} would fold back on itself: curvature {va:.4g} 1/m at "
                f"s = {vb * 1e3:.4g} mm is tighter than its routing radius "
                f"{cat.wires[i].routing_radius * 1e3:g} mm allows")
    over = np.flatnonzero(shape.wire_tensions > c["limits"] * (1.0 + 1e-9))
    if over.size:
        i = int(over[0])
        return (f"wire {i + 1} tension {shape.wire_tensions[i]:.4g} N exceeds its "
                f"max_tension_n {c['limits'][i]:.4g} N (it would break)")
    return None


def non_finite_fields(shape) -> list[str]:
    """Names of the arrays of ``shape`` that hold NaN or inf (what the model gave; the derived
    fields are computed from these)."""
    bad = []
    for name in ("s", "positions", "rotations", "wire_lengths", "wire_displacements", "wire_tensions"):
        value = getattr(shape, name)
        if not np.all(np.isfinite(value)):
            bad.append(name)
    for name in ("disk_positions", "disk_rotations", "bending_angles", "bending_directions", "curvatures"):
        value = shape._lazy.get(name)
        if isinstance(value, np.ndarray) and not np.all(np.isfinite(value)):
            bad.append(name)
    paths = shape._lazy.get("wire_paths")
    if isinstance(paths, tuple) and any(not np.all(np.isfinite(p)) for p in paths):
        bad.append("wire_paths")
    return bad


def warnings_for(shape) -> tuple[str, ...]:
    """What is possible but unwise about a (plausible) shape; see the module docstring."""
    from . import _gate_kernels as GK

    cat = shape.catheter
    c = _constants(cat)
    out: list[str] = []
    s = shape.s
    per, total_turn, kmax = GK.turning_summary(np.ascontiguousarray(s, dtype=float),
                                                np.ascontiguousarray(shape.rotations, dtype=float),
                                                c["starts"], c["ends"])
    limit = cat.backbone.material.elastic_strain_limit
    # cheap bound first: the largest bend per interval; the model's own strain only near it
    strain = shape.max_strain if limit is not None and kmax * cat.backbone.outer_radius > 0.5 * limit else 0.0
    out.extend(strain_warnings(cat, strain, shape.wire_tensions))
    for k in range(len(cat.sections)):
        if per[k] > math.pi + 1e-9:
            out.append(f"section {k + 1} turns by {math.degrees(per[k]):.4g} deg, past 180 deg: its "
                       f"bending angle (between end tangents) reads "
                       f"{math.degrees(float(shape.bending_angles[k])):.4g} deg")
    # consecutive disks can touch only where the bend per gap closes a gap at the rim
    if kmax * float(c["radius"].max()) > 0.1 and len(c["half"]) > 1:
        overlap, k = GK.clash(np.ascontiguousarray(shape.disk_positions), np.ascontiguousarray(shape.disk_rotations),
                              c["half"], c["radius"], c["rim"])
        if overlap > 1e-9:
            out.append(f"disks {k + 1} and {k + 2} pass through each other (rims overlap by "
                       f"{overlap * 1e3:.3g} mm): the bend per gap is too sharp for this layout")
    if total_turn > math.pi:
        touch = _self_contact(shape)
        if touch:
            out.append(touch)
    return tuple(out)


def strain_warnings(cat, max_strain: float, wire_tensions) -> list[str]:
    """The strain-limit warnings for a backbone strain (a fraction) and the wire tensions (N)."""
    out = []
    limit = cat.backbone.material.elastic_strain_limit
    if limit is not None and max_strain > limit:
        out.append(f"backbone strain {100 * max_strain:.3g} % exceeds its elastic limit {100 * limit:.3g} %")
    for i, w in enumerate(cat.wires):
        if w.elastic_strain_limit is not None and math.isfinite(w.axial_stiffness):
            strain = float(wire_tensions[i]) / w.axial_stiffness
            if strain > w.elastic_strain_limit:
                out.append(f"wire {i + 1} strain {100 * strain:.3g} % exceeds its elastic limit "
                           f"{100 * w.elastic_strain_limit:.3g} %")
    return out


def _self_contact(shape) -> str | None:
    """The backbone passing within its own diameter of a part more than a diameter away along it."""
    p, s = shape.positions, shape.s
    d = shape.catheter.backbone.outer_diameter
    if len(s) > 2000:
        pick = np.linspace(0, len(s) - 1, 2000).astype(int)
        p, s = p[pick], s[pick]
    dist = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    along = np.abs(s[:, None] - s[None, :])
    close = (dist < d) & (along > max(3.0 * d, 2.0 * float(np.max(np.diff(s), initial=0.0))))
    if np.any(close):
        i, j = np.unravel_index(int(np.argmax(close)), close.shape)
        return (f"the backbone passes through itself near s = {s[i] * 1e3:.4g} mm and "
                f"{s[j] * 1e3:.4g} mm")
    return None
