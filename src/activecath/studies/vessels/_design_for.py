"""A catheter design for a vessel: fits the lumen on the way to a target and makes its bends.

The procedure (:func:`design_for`)
----------------------------------
1. **Path and lumen.** The path runs from the ostium (s = 0) to the target (default: the end of
   the ``proximal`` segment). The disks get the narrowest lumen diameter on the path less
   :data:`CLEARANCE_PER_SIDE` (0.25 mm) on each side.
2. **Proportions** come from a base design (default the paper's Table I catheter ``liu2020``),
   scaled by disk diameter / base disk diameter: disk thickness, unit length (disk pitch),
   routing radius, backbone and wire diameter. Whether the base *as built* fits is said.
3. **Sections.** N constant-curvature sections whose ends leave each span along the vessel; the
   boundaries are chosen to keep the catheter inside the lumen (:mod:`._pathfit`), starting from
   equal shares of the total turning (so that sections crowd where the bends do). Without
   ``sections`` the smallest N whose verified shape stays inside is taken, up to 12 or as many
   as the wires allow (three per section, their holes two wire diameters apart on the routing
   circle). A design that does not fit names the section and its bend that cannot be made,
   and why: the lumen (where the catheter leaves it), the strain or the tension. Each section
   needs the centreline's turning angle over its span (``required_bends``), in the direction
   given by the vessel, its frames carried without twist; the catheter is rolled at the ostium
   so that its largest bend points straight at one of that section's wires.
4. **Limits.** The backbone is thinned, if needed, until the bending strain at the required
   bends (``theta / flexible length * backbone radius``) is within the material's elastic
   strain limit (default :data:`NITI_STRAIN_LIMIT`) and the constant-curvature estimate of the
   tension within the wire's allowed tension (breaking load / :data:`WIRE_SAFETY_FACTOR`).
   Wires whose breaking load the base design does not give become 304 stainless pull wires
   (:data:`STAINLESS_304`).
5. **Verification by the Cosserat rod model** through the public API: the tensions that make the
   required bends come from :func:`activecath.kinematics.inverse.inverse` on ``cosserat``; a fresh model
   then solves those tensions again (independent forward solve, plausibility gate included) and
   the result is checked: converged, every bend within 0.05 deg, strain and tensions within the
   limits, and every disk rim and the backbone inside the lumen when the catheter's base sits at
   the ostium along the vessel.

Defaults and their sources
--------------------------
- :data:`NITI_STRAIN_LIMIT` = 4 %: superelastic NiTi recovers about 8 % strain (Duerig, Pelton &
  Stöckel 1999); half of it keeps cyclic use and the linear-elastic rod models on the safe side.
- :data:`STAINLESS_304`: ASTM A313 (stainless steel spring wire), types 302/304, diameter up to
  0.009 in: minimum tensile strength 325 ksi = 2241 MPa; E = 193 GPa (austenitic stainless).

References
----------
Duerig, T., Pelton, A., Stöckel, D. (1999). An overview of nitinol medical applications. Mater. Sci.
Eng. A 273-275, 149-160. doi:10.1016/S0921-5093(99)00294-4
ASTM A313/A313M, Standard Specification for Stainless Steel Spring Wire (Table of tensile
requirements, types 302 and 304).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Backbone, Catheter, Section, Wire
from ...design.files import DEFAULT_DESIGN, load_design
from ...design.units import DEG, GPA, MM, MPA
from ...models.base import Actuation, BendTarget, ConvergenceError, Shape
from ._io import load_vessel
from ._pathfit import fit_sections, section_targets
from ._vessel import Vessel, VesselError, resolve_target

__all__ = ["CLEARANCE_PER_SIDE", "NITI_STRAIN_LIMIT", "STAINLESS_304", "WIRE_SAFETY_FACTOR", "DesignForResult",
           "design_for"]

CLEARANCE_PER_SIDE = 0.25 * MM  #: m between a disk rim and the narrowest lumen wall, each side
NITI_STRAIN_LIMIT = 0.04  #: elastic strain limit of a NiTi backbone when the base gives none
WIRE_SAFETY_FACTOR = 2.0  #: the design tension is at most the breaking load / this
STAINLESS_304 = {"youngs_modulus": 193 * GPA, "tensile_strength": 2241 * MPA}  #: ASTM A313 type 304
MAX_AUTO_SECTIONS = 12  #: most sections tried without ``sections`` (fewer if the wires do not fit)
WIRE_HOLE_PITCH = 2.0  #: wire holes on the routing circle at least this many wire diameters apart
BEND_TOLERANCE = 0.05 * DEG  #: rad, independent forward solve against the required bends
WIRES_PER_SECTION = 3


@dataclass(frozen=True, kw_only=True, eq=False)
class DesignForResult:
    """What :func:`design_for` found (SI units); :meth:`as_dict` is the CLI's JSON.

    ``base_frame`` (3, 3): columns (x, y, tangent) of the catheter's base frame in the vessel's
    frame, its base plate at ``vessel.position(0)``: a point ``p`` of the catheter's shape lies at
    ``vessel.position(0) + base_frame @ p`` in the vessel.
    """

    feasible: bool
    catheter: Catheter
    vessel: Vessel
    target: str
    target_s: float
    section_breaks: NDArray[np.float64]
    required_bends: NDArray[np.float64]
    bend_directions: NDArray[np.float64]
    wire_tensions: NDArray[np.float64]
    narrowest_lumen_diameter: float
    narrowest_at: float
    max_strain: float
    strain_limit: float
    wire_tension_limit: float
    min_wall_clearance: float
    achieved_bends: NDArray[np.float64]
    tangent_errors: NDArray[np.float64]
    base_frame: NDArray[np.float64]
    converged: bool
    base_name: str
    base_fits: bool
    base_fit_reason: str
    reasons: tuple[str, ...]
    notes: tuple[str, ...] = ()
    shape: Shape | None = field(default=None, repr=False)

    def backbone_in_vessel(self) -> NDArray[np.float64] | None:
        """The verified backbone in the vessel's frame, m, (n, 3) (None without a shape)."""
        if self.shape is None:
            return None
        return self.vessel.position(0.0) + self.shape.positions @ self.base_frame.T

    def as_dict(self, design_path: str | None = None) -> dict[str, Any]:
        cat = self.catheter

        def mm(x: float) -> float:
            return round(x / MM, 9)

        return {
            "feasible": bool(self.feasible),
            "design": {
                "path": design_path,
                "name": cat.name,
                "sections": [
                    {"length_mm": mm(s.length), "unit_count": s.disk_count,
                     "unit_length_mm": mm((s.length - (s.disk_thickness if k == 0 else 0.0)) / s.disk_count),
                     "disk_diameter_mm": mm(s.disk_diameter), "disk_thickness_mm": mm(s.disk_thickness)}
                    for k, s in enumerate(cat.sections)],
                "backbone_diameter_mm": mm(cat.backbone.outer_diameter),
                "routing_radius_mm": mm(cat.wires[0].routing_radius),
                "wire_diameter_mm": None if cat.wires[0].diameter is None else mm(cat.wires[0].diameter),
                "wire_angles_deg": [round(w.angle / DEG, 9) for w in cat.wires],
                "wire_sections": [w.section + 1 for w in cat.wires],
                "wire_count": cat.wire_count,
                "length_mm": mm(cat.length),
            },
            "vessel": self.vessel.name,
            "target": self.target,
            "target_s_mm": self.target_s / MM,
            "section_spans_mm": [[mm(a), mm(b)] for a, b in zip(self.section_breaks[:-1], self.section_breaks[1:],
                                                                 strict=True)],
            "required_bend_deg": (self.required_bends / DEG).tolist(),
            "bend_direction_deg": (self.bend_directions / DEG).tolist(),
            "achieved_bend_deg": (self.achieved_bends / DEG).tolist(),
            "wire_tensions_n": self.wire_tensions.tolist(),
            "wire_tension_limit_n": self.wire_tension_limit,
            "narrowest_lumen_diameter_mm": self.narrowest_lumen_diameter / MM,
            "narrowest_at_mm": self.narrowest_at / MM,
            "max_strain": self.max_strain,
            "strain_limit": self.strain_limit,
            "min_wall_clearance_mm": self.min_wall_clearance / MM,
            "tangent_error_deg": (self.tangent_errors / DEG).tolist(),
            "base_frame": self.base_frame.tolist(),
            "model": "cosserat",
            "converged": bool(self.converged),
            "base": {"name": self.base_name, "fits": bool(self.base_fits), "why": self.base_fit_reason},
            "reasons": list(self.reasons),
            "notes": list(self.notes),
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class _Proportions:
    disk_diameter: float
    disk_thickness: float
    pitch: float
    routing_radius: float
    backbone_diameter: float
    wire: Wire  # section and angle are set per wire


def _proportions(base: Catheter, disk_diameter: float, notes: list[str]) -> _Proportions:
    sec = base.sections[0]
    k = disk_diameter / sec.disk_diameter
    w = base.wires[0]
    pitch = (sec.length - sec.disk_thickness) / sec.disk_count
    wire_d = (w.diameter if w.diameter is not None else 0.05 * sec.disk_diameter) * k
    wire_d = max(_round_down(wire_d), 0.05 * MM)
    if w.max_tension is not None:
        wire = replace(w, diameter=wire_d, max_tension=w.max_tension * k * k)
        notes.append(f"wires: the base's material, breaking load scaled with the wire's area to "
                     f"{wire.max_tension:.3g} N")
    else:
        area = math.pi / 4 * wire_d**2
        wire = replace(w, diameter=wire_d, youngs_modulus=STAINLESS_304["youngs_modulus"],
                       max_tension=STAINLESS_304["tensile_strength"] * area, elastic_strain_limit=None)
        notes.append(f"wires: the base gives no breaking load; 304 stainless pull wires (ASTM A313, 2241 MPa, "
                     f"E 193 GPa) of {wire_d / MM:.2f} mm, breaking load {wire.max_tension:.3g} N")
    notes.append(f"proportions of {base.name!r} scaled by {k:.4g} (disk diameter {sec.disk_diameter / MM:g} -> "
                 f"{disk_diameter / MM:.3g} mm)")
    return _Proportions(
        disk_diameter=disk_diameter, disk_thickness=_round_down(sec.disk_thickness * k), pitch=pitch * k,
        routing_radius=_round_down(w.routing_radius * k), backbone_diameter=base.backbone.outer_diameter * k,
        wire=wire,
    )


def _round_down(length: float, step: float = 0.01 * MM) -> float:
    """Down to a whole number of ``step`` (0.01 mm): a drawing's numbers, never larger than computed."""
    return math.floor(length / step + 1e-9) * step


def _sections_the_wires_allow(p: _Proportions) -> int:
    """Sections whose wires (three each) fit on the routing circle, holes :data:`WIRE_HOLE_PITCH`
    wire diameters apart (at least 1)."""
    assert p.wire.diameter is not None
    holes = int(2 * math.pi * p.routing_radius / (WIRE_HOLE_PITCH * p.wire.diameter))
    return max(1, holes // WIRES_PER_SECTION)


def _unit_counts(lengths: NDArray[np.float64], p: _Proportions) -> list[int]:
    counts = []
    for k, length in enumerate(lengths):
        lead = p.disk_thickness if k == 0 else 0.0
        n = max(1, int(round((length - lead) / p.pitch)))
        while n > 1 and (length - lead) <= n * p.disk_thickness * 1.5:
            n -= 1
        counts.append(n)
    return counts


def _flexible(lengths: NDArray[np.float64], counts: list[int], thickness: float) -> NDArray[np.float64]:
    return np.array([length - (thickness if k == 0 else 0.0) - n * thickness
                     for k, (length, n) in enumerate(zip(lengths, counts, strict=True))])


def _size_backbone(p: _Proportions, bends, flexible, strain_limit, tension_limit, E, notes) -> float:
    """Backbone diameter within the strain and tension limits (m, 0.01 mm steps, rounded down)."""
    d = p.backbone_diameter
    curvature = float(np.max(bends / flexible))
    if curvature > 0:
        d_strain = 0.9 * 2 * strain_limit / curvature  # 10 % margin: the rod's curvature is not uniform
        if d_strain < d:
            notes.append(f"backbone thinned from {d / MM:.3g} to {d_strain / MM:.3g} mm for the strain limit "
                         f"{100 * strain_limit:g} % at {curvature * MM:.3g} 1/mm")
            d = d_strain
        # Linear beam law: tension = EI theta / (r L_flex) for a section bent by one wire.
        worst = float(np.max(bends / flexible)) / p.routing_radius
        ei_allowed = 0.8 * tension_limit / worst
        d_tension = (64 * ei_allowed / (math.pi * E)) ** 0.25
        if d_tension < d:
            notes.append(f"backbone thinned from {d / MM:.3g} to {d_tension / MM:.3g} mm for the wire tension limit "
                         f"{tension_limit:.3g} N")
            d = d_tension
    return max(_round_down(d), 0.05 * MM)


def _build(base: Catheter, vessel: Vessel, p: _Proportions, lengths, counts, backbone_d, strain_limit,
           n_sections: int, description: str) -> Catheter:
    material = replace(base.backbone.material, elastic_strain_limit=strain_limit)
    sections = tuple(Section(length=float(L), disk_count=n, disk_thickness=p.disk_thickness,
                             disk_diameter=p.disk_diameter, disk_density=base.sections[0].disk_density)
                     for L, n in zip(lengths, counts, strict=True))
    wires = tuple(
        replace(p.wire, section=k, angle=_wire_angle(k, j, n_sections), routing_radius=p.routing_radius)
        for k in range(n_sections) for j in range(WIRES_PER_SECTION)
    )
    return Catheter(
        name=f"{base.name}_for_{vessel.name}", description=description,
        backbone=Backbone(outer_diameter=backbone_d, inner_diameter=0.0, material=material),
        sections=sections, wires=wires, source="activecath design-for",
    )


def _wire_angle(section: int, j: int, n_sections: int) -> float:
    """Three wires per section at 120 deg, each section's set turned by 120 deg / N from the last."""
    return (j * 120.0 + section * 120.0 / n_sections) * DEG


def design_for(
    vessel: Vessel | str | os.PathLike[str],
    *,
    target: str | None = None,
    target_s: float | None = None,
    base: Catheter | str | None = None,
    sections: int | None = None,
) -> DesignForResult:
    """A catheter design that reaches ``target`` in ``vessel``, fitting the lumen (see the module).

    Parameters
    ----------
    vessel : Vessel, phantom name or vessel file
    target : str, optional
        Segment name; the path ends at its distal end. Default ``proximal`` (or the whole
        vessel when it has no segments).
    target_s : float, optional
        m from the ostium along the centreline, instead of ``target``.
    base : Catheter or design name/path, optional
        Proportions and materials to scale (default ``liu2020``).
    sections : int, optional
        Number of sections (1..12); default the smallest that fits, up to 12 or what the wires
        allow.

    Returns
    -------
    DesignForResult
        ``feasible`` with the checks of the independent Cosserat solve; ``reasons`` says why
        not, or which limit binds.
    """
    vessel = load_vessel(vessel)
    base_cat = load_design(DEFAULT_DESIGN if base is None else base)
    if sections is not None and (isinstance(sections, bool) or not isinstance(sections, int)
                                 or not 1 <= sections <= 12):
        raise ValueError(f"sections must be an integer in 1..12, got {sections!r}")
    target_name, target_s = resolve_target(vessel, target, target_s)
    narrow_s, narrow_d = vessel.narrowest(0.0, target_s)
    disk_d = _round_down(narrow_d - 2 * CLEARANCE_PER_SIDE)
    base_disk = base_cat.sections[0].disk_diameter
    base_fits = base_disk + 2 * CLEARANCE_PER_SIDE <= narrow_d
    base_reason = (
        f"{base_cat.name!r} as built has {base_disk / MM:g} mm disks; the narrowest lumen on the path is "
        f"{narrow_d / MM:.2f} mm at {narrow_s / MM:.1f} mm, so disks may be at most {disk_d / MM:.2f} mm "
        f"({CLEARANCE_PER_SIDE / MM:g} mm clearance per side): it "
        + ("fits" if base_fits else "does not fit")
    )
    notes: list[str] = [base_reason]
    if disk_d <= 0.3 * MM:
        raise VesselError(f"vessel {vessel.name!r}: the lumen on the path ({narrow_d / MM:.2f} mm) leaves no room for "
                          f"disks after {CLEARANCE_PER_SIDE / MM:g} mm clearance per side")
    p = _proportions(base_cat, disk_d, notes)
    mat = base_cat.backbone.material
    strain_limit = mat.elastic_strain_limit if mat.elastic_strain_limit is not None else NITI_STRAIN_LIMIT
    if mat.elastic_strain_limit is None:
        notes.append(f"backbone strain limit: the base gives none; {100 * NITI_STRAIN_LIMIT:g} % for NiTi "
                     "(half the ~8 % recoverable strain, Duerig et al. 1999)")
    tension_limit = p.wire.max_tension / WIRE_SAFETY_FACTOR
    most = _sections_the_wires_allow(p)
    counts_to_try = [sections] if sections is not None else list(range(1, min(MAX_AUTO_SECTIONS, most) + 1))
    result: DesignForResult | None = None
    for n in counts_to_try:
        min_length = p.pitch + p.disk_thickness
        if n * min_length > target_s:
            break
        fit = fit_sections(vessel, target_s, n, 0.5 * disk_d, min_length)
        if sections is None and fit.clearance < 0 and n < counts_to_try[-1]:
            continue  # the piecewise-arc path already leaves the lumen: more sections
        result = _design_and_verify(vessel, base_cat, p, fit.breaks, strain_limit, tension_limit, target_name,
                                    target_s, narrow_s, narrow_d, base_fits, base_reason, notes)
        if result.feasible or sections is not None:
            break
    if result is not None and not result.feasible and sections is None:
        n = len(result.catheter.sections)
        limit = ("the most that fit: " if n == most else "") + (
            f"{n * WIRES_PER_SECTION} wires of {p.wire.diameter / MM:.2g} mm on a routing circle of radius "
            f"{p.routing_radius / MM:.2g} mm hold {most} section(s) at most")
        result = replace(result, reasons=(f"no design with 1..{n} sections fits ({limit}); with {n}:",
                                          *result.reasons))
    if result is None:
        raise VesselError(f"target {target_name!r} at {target_s / MM:.3g} mm is shorter than one section "
                          f"({(p.pitch + p.disk_thickness) / MM:.3g} mm)")
    return result


def _design_and_verify(vessel, base_cat, p, breaks, strain_limit, tension_limit, target_name, target_s,
                       narrow_s, narrow_d, base_fits, base_reason, notes) -> DesignForResult:
    from ...kinematics.inverse import inverse  # scipy.optimize only when designing
    from ...models import get_model

    n = len(breaks) - 1
    lengths = np.diff(breaks)
    notes = list(notes)
    angles0, _, _ = section_targets(vessel, breaks)
    largest = int(np.argmax(angles0))
    angles, directions, base_frame = section_targets(vessel, breaks, roll_to=(largest, _wire_angle(largest, 0, n)))
    counts = _unit_counts(lengths, p)
    flexible = _flexible(lengths, counts, p.disk_thickness)
    backbone_d = _size_backbone(p, angles, flexible, strain_limit, tension_limit,
                                base_cat.backbone.material.youngs_modulus, notes)
    description = (f"designed by activecath design-for for vessel {vessel.name!r} from the ostium to the end of "
                   f"{target_name!r} ({target_s / MM:.1f} mm): {n} section(s), disks {p.disk_diameter / MM:.2f} mm "
                   f"for a "
                   f"narrowest lumen of {narrow_d / MM:.2f} mm; proportions of {base_cat.name!r}")
    cat = _build(base_cat, vessel, p, lengths, counts, backbone_d, strain_limit, n, description)
    reasons: list[str] = []
    targets = [BendTarget(angle=float(a), direction=float(b), section=k)
               for k, (a, b) in enumerate(zip(angles, directions, strict=True))]
    sol = inverse(get_model("cosserat", cat), targets)
    tensions = np.asarray(sol.tensions, dtype=np.float64)
    if not sol.success:
        reasons.append(f"cosserat inverse did not reach the bends: {sol.reason}")
    # Independent check: a fresh model, a cold forward solve of the reported tensions.
    shape: Shape | None
    try:
        shape = get_model("cosserat", cat).solve(Actuation(tensions=tensions), on_failure="flag")
    except ConvergenceError as exc:
        shape = exc.shape
    converged = bool(shape is not None and shape.info.converged)
    if shape is None:
        reasons.append("the forward solve of the tensions failed")
        achieved = np.full(n, np.nan)
        tangent_err = np.full(n, np.nan)
        clearance, worst_s = -math.inf, 0.0
        strain = math.inf
    else:
        if not converged:
            reasons.append(f"the forward solve of the tensions is not converged: {shape.info.message}")
        achieved = np.asarray(shape.bending_angles)
        bend_err = float(np.max(np.abs(achieved - angles)))
        if bend_err > BEND_TOLERANCE:
            reasons.append(f"the bends are missed by up to {bend_err / DEG:.3g} deg "
                           f"(tolerance {BEND_TOLERANCE / DEG:g} deg)")
        clearance, tangent_err, worst_s = _in_vessel(vessel, cat, shape, base_frame, breaks)
        strain = float(shape.max_strain)
    margins = []

    def bend(k: int) -> str:
        return (f"section {k + 1} ({breaks[k] / MM:.1f}-{breaks[k + 1] / MM:.1f} mm from the ostium, a "
                f"{angles[k] / DEG:.0f} deg bend)")

    if clearance < 0:
        k = int(np.clip(np.searchsorted(breaks, worst_s, side="right") - 1, 0, n - 1))
        reasons.append(f"{bend(k)} cannot be made in the lumen: the catheter leaves it by {-clearance / MM:.3g} mm at "
                       f"{worst_s / MM:.1f} mm from the ostium (disk rims against the wall)")
    margins.append((clearance / CLEARANCE_PER_SIDE,
                    f"lumen: the disk rims stay {clearance / MM:.3g} mm inside the wall"))
    if strain > strain_limit:
        k = int(np.argmax(angles / flexible))
        reasons.append(f"{bend(k)} needs a backbone strain of {100 * strain:.3g} %, above the limit "
                       f"{100 * strain_limit:g} %")
    margins.append((1 - strain / strain_limit, f"strain: {100 * strain:.3g} % of {100 * strain_limit:g} %"))
    t_max = float(np.max(tensions)) if tensions.size else 0.0
    if t_max > tension_limit:
        k = int(cat.wires[int(np.argmax(tensions))].section)
        reasons.append(f"{bend(k)} needs a wire tension of {t_max:.3g} N, above the allowed {tension_limit:.3g} N "
                       f"(breaking load / {WIRE_SAFETY_FACTOR:g})")
    margins.append((1 - t_max / tension_limit, f"tension: {t_max:.3g} N of {tension_limit:.3g} N allowed"))
    wire = cat.wires[0]
    if wire.elastic_strain_limit is not None and math.isfinite(wire.axial_stiffness):
        wire_strain = t_max / wire.axial_stiffness
        if wire_strain > wire.elastic_strain_limit:
            reasons.append(f"wire strain {100 * wire_strain:.3g} % exceeds its limit "
                           f"{100 * wire.elastic_strain_limit:g} %")
    feasible = not reasons
    if feasible:
        margins.sort(key=lambda m: m[0])
        reasons = [f"binding: {margins[0][1]}"] + [m[1] for m in margins[1:]]
    return DesignForResult(
        feasible=feasible, catheter=cat, vessel=vessel, target=target_name, target_s=target_s,
        section_breaks=breaks, required_bends=angles, bend_directions=directions, wire_tensions=tensions,
        narrowest_lumen_diameter=narrow_d, narrowest_at=narrow_s, max_strain=strain, strain_limit=strain_limit,
        wire_tension_limit=tension_limit, min_wall_clearance=clearance, achieved_bends=achieved,
        tangent_errors=tangent_err, base_frame=base_frame, converged=converged, base_name=base_cat.name,
        base_fits=base_fits, base_fit_reason=base_reason, reasons=tuple(reasons), notes=tuple(notes), shape=shape,
    )


def _in_vessel(vessel: Vessel, cat: Catheter, shape: Shape, base_frame,
               breaks) -> tuple[float, NDArray[np.float64], float]:
    """Smallest wall clearance of the disk rims and the backbone, the tangent errors at section
    ends, and where along the vessel the clearance is smallest (m)."""
    origin = vessel.position(0.0)
    phi = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
    rims = []
    for c, R, sec_index, (lo, hi) in zip(shape.disk_positions, shape.disk_rotations, cat.disk_sections,
                                         cat.disk_spans, strict=True):
        radius = 0.5 * cat.sections[sec_index].disk_diameter
        ring = radius * (np.cos(phi)[:, None] * R[:, 0] + np.sin(phi)[:, None] * R[:, 1])
        half = 0.5 * (hi - lo) * R[:, 2]
        rims.append(np.concatenate([c + ring + half, c + ring - half]))
    rim_world = origin + np.concatenate(rims) @ base_frame.T
    backbone_world = origin + shape.positions @ base_frame.T
    rim_c = vessel.wall_clearance(rim_world)
    back_c = vessel.wall_clearance(backbone_world, 0.5 * cat.backbone.outer_diameter)
    worst = rim_world[int(np.argmin(rim_c))] if np.min(rim_c) <= np.min(back_c) else \
        backbone_world[int(np.argmin(back_c))]
    clearance = min(float(np.min(rim_c)), float(np.min(back_c)))
    worst_s = float(vessel.nearest(worst)[0])
    ends = np.searchsorted(shape.s, cat.section_ends - 1e-12)
    t_cat = shape.rotations[ends][:, :, 2] @ base_frame.T
    t_ves = vessel.tangent(breaks[1:])
    errors = np.arctan2(np.linalg.norm(np.cross(t_cat, t_ves), axis=1), np.sum(t_cat * t_ves, axis=1))
    return clearance, errors, worst_s
