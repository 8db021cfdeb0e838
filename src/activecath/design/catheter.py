"""The catheter as frozen SI dataclasses, with the derived quantities every model needs.

Frames and layout (the contract every model follows)
----------------------------------------------------
- The base frame has z along the straight backbone and x toward wire angle 0. The fixed base
  plate's lower face sits at arc length ``s = 0``.
- Sections run base to tip. Section ``k`` spans ``[section_starts[k], section_ends[k]]``.
- Every disk is rigid over its thickness along the backbone. The base plate is a disk of the
  first section's thickness spanning ``[0, t]``; it is fixed. Each section then has
  ``disk_count`` disks, evenly spaced, the last one ending exactly at the section end. Between
  consecutive disks the backbone is free (a *gap*).
- Wire ``i`` enters the base plate at ``(r cos a, r sin a, 0)`` and ends at the upper face of the
  last disk of its section. Routing is straight (constant angle and radius along the catheter).
- Pulling a wire (positive displacement) bends the catheter toward it.

For the paper's Table I catheter (Liu, Xu, Qi) this gives five plates of 1 mm and four gaps of
5 mm in 25 mm, the layout the errata note derives (flexible length 20 mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

__all__ = ["Backbone", "Catheter", "Material", "Section", "Tracker", "Wire", "replace"]


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def _finite_positive(name: str, value: float) -> None:
    _require(math.isfinite(value) and value > 0, f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Material:
    """Isotropic linear-elastic material.

    Parameters
    ----------
    youngs_modulus : float
        E in Pa.
    poisson_ratio : float
        nu, in (-1, 0.5]. Used for the shear modulus when ``shear_modulus`` is not given.
    shear_modulus : float or None
        G in Pa; default E / (2 (1 + nu)).
    density : float or None
        kg/m^3, needed only for gravity and dynamics.
    elastic_strain_limit : float or None
        Largest strain (a fraction, not %) the material takes elastically; a solve that
        strains the backbone beyond it is possible but unwise and carries a warning.
    """

    youngs_modulus: float
    poisson_ratio: float = 0.3
    shear_modulus: float | None = None
    density: float | None = None
    elastic_strain_limit: float | None = None

    def __post_init__(self) -> None:
        _finite_positive("youngs_modulus", self.youngs_modulus)
        _require(
            -1.0 < self.poisson_ratio <= 0.5,
            f"poisson_ratio must be in (-1, 0.5], got {self.poisson_ratio!r}",
        )
        if self.shear_modulus is not None:
            _finite_positive("shear_modulus", self.shear_modulus)
        if self.density is not None:
            _finite_positive("density", self.density)
        if self.elastic_strain_limit is not None:
            _finite_positive("elastic_strain_limit", self.elastic_strain_limit)

    @property
    def shear(self) -> float:
        """G in Pa: the given shear modulus, or E / (2 (1 + nu))."""
        if self.shear_modulus is not None:
            return self.shear_modulus
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True, slots=True, kw_only=True)
class Backbone:
    """The elastic backbone: a round rod or tube.

    Parameters
    ----------
    outer_diameter, inner_diameter : float
        m; ``inner_diameter = 0`` for a solid rod.
    material : Material
    """

    outer_diameter: float
    inner_diameter: float = 0.0
    material: Material

    def __post_init__(self) -> None:
        _finite_positive("outer_diameter", self.outer_diameter)
        _require(
            0.0 <= self.inner_diameter < self.outer_diameter,
            f"inner_diameter must be >= 0 and < outer_diameter {self.outer_diameter!r}, "
            f"got {self.inner_diameter!r}",
        )

    @property
    def area(self) -> float:
        """Cross-section area A in m^2."""
        return math.pi / 4.0 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def second_moment(self) -> float:
        """Area moment of inertia I about a diameter, m^4."""
        return math.pi / 64.0 * (self.outer_diameter**4 - self.inner_diameter**4)

    @property
    def polar_moment(self) -> float:
        """Polar moment J = 2 I, m^4 (exact torsion constant of a round rod or tube)."""
        return 2.0 * self.second_moment

    @property
    def bending_stiffness(self) -> float:
        """EI in N·m^2."""
        return self.material.youngs_modulus * self.second_moment

    @property
    def torsional_stiffness(self) -> float:
        """GJ in N·m^2."""
        return self.material.shear * self.polar_moment

    @property
    def axial_stiffness(self) -> float:
        """EA in N."""
        return self.material.youngs_modulus * self.area

    @property
    def shear_stiffness(self) -> float:
        """kGA in N with Timoshenko's shear coefficient for a round section.

        k = 6(1+nu)/(7+6nu) for a solid circle (Cowper 1966); the same value is used for tubes,
        whose shear deformation is negligible at catheter slenderness anyway.
        """
        nu = self.material.poisson_ratio
        k = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
        return k * self.material.shear * self.area

    @property
    def mass_per_length(self) -> float | None:
        """kg/m, or None when the design gives no density."""
        if self.material.density is None:
            return None
        return self.material.density * self.area

    @property
    def outer_radius(self) -> float:
        return 0.5 * self.outer_diameter


@dataclass(frozen=True, slots=True, kw_only=True)
class Section:
    """One bending section (base to tip order).

    Parameters
    ----------
    length : float
        Backbone arc length of the section, m (for the first section it includes the base plate).
    disk_count : int
        Disks after the base plate, evenly spaced, the last at the section end.
    disk_thickness : float
        Rigid length of each disk along the backbone, m.
    disk_diameter : float
        m; wires must be routed inside it.
    disk_density : float or None
        kg/m^3 for the disks (multibody and gravity); None = the backbone's density.
    """

    length: float
    disk_count: int
    disk_thickness: float = 0.0
    disk_diameter: float
    disk_density: float | None = None

    def __post_init__(self) -> None:
        _finite_positive("length", self.length)
        _require(
            isinstance(self.disk_count, int) and self.disk_count >= 1,
            f"disk_count must be an integer >= 1, got {self.disk_count!r}",
        )
        _require(
            math.isfinite(self.disk_thickness) and self.disk_thickness >= 0,
            f"disk_thickness must be >= 0, got {self.disk_thickness!r}",
        )
        _finite_positive("disk_diameter", self.disk_diameter)


@dataclass(frozen=True, slots=True, kw_only=True)
class Wire:
    """A wire (tendon), straight-routed.

    Parameters
    ----------
    section : int
        0-based index of the section whose last disk the wire ends at.
    angle : float
        Position around the backbone, rad, from +x toward +y.
    routing_radius : float
        Distance from the backbone axis, m.
    diameter : float or None
        m.
    youngs_modulus : float or None
        Pa; None = inextensible.
    free_length : float
        Wire length from the base plate to the puller, m.
    guided : bool
        Threaded through every disk (True) or held only by the base plate and its end disk.
    friction_coefficient : float
        Coulomb coefficient against the disk holes.
    max_tension : float or None
        N, the most the wire can carry (its breaking load); a solve that needs more is not a
        physically possible answer and is flagged not converged.
    elastic_strain_limit : float or None
        Largest elastic strain of the wire (a fraction); beyond it a solve carries a warning.
    series_compliance : float
        m/N, compliance in series with the wire (the puller's drive train, a sheath, a lumped
        stretch a calibration found); added to the wire's own ``length / EA``.
    zero_offset : float
        m, the recorded pull at which the wire is just straight at its design length: a replay
        of a recording (:mod:`activecath.studies.calibration`) gives the models ``pull - zero_offset``.
    """

    section: int
    angle: float
    routing_radius: float
    diameter: float | None = None
    youngs_modulus: float | None = None
    free_length: float = 0.0
    guided: bool = True
    friction_coefficient: float = 0.0
    max_tension: float | None = None
    elastic_strain_limit: float | None = None
    series_compliance: float = 0.0
    zero_offset: float = 0.0

    def __post_init__(self) -> None:
        _require(
            math.isfinite(self.series_compliance) and self.series_compliance >= 0,
            f"series_compliance must be >= 0, got {self.series_compliance!r}",
        )
        _require(math.isfinite(self.zero_offset), f"zero_offset must be finite, got {self.zero_offset!r}")
        _require(self.section >= 0, f"section must be >= 0, got {self.section!r}")
        _require(math.isfinite(self.angle), f"angle must be finite, got {self.angle!r}")
        _finite_positive("routing_radius", self.routing_radius)
        if self.diameter is not None:
            _finite_positive("diameter", self.diameter)
        if self.youngs_modulus is not None:
            _finite_positive("youngs_modulus", self.youngs_modulus)
            _require(self.diameter is not None, "youngs_modulus needs the wire diameter")
        _require(
            math.isfinite(self.free_length) and self.free_length >= 0,
            f"free_length must be >= 0, got {self.free_length!r}",
        )
        _require(
            math.isfinite(self.friction_coefficient) and self.friction_coefficient >= 0,
            f"friction_coefficient must be >= 0, got {self.friction_coefficient!r}",
        )
        if self.max_tension is not None:
            _finite_positive("max_tension", self.max_tension)
        if self.elastic_strain_limit is not None:
            _finite_positive("elastic_strain_limit", self.elastic_strain_limit)

    @property
    def axial_stiffness(self) -> float:
        """EA in N; ``inf`` for an inextensible wire."""
        if self.youngs_modulus is None or self.diameter is None:
            return math.inf
        return self.youngs_modulus * math.pi / 4.0 * self.diameter**2

    @property
    def direction(self) -> NDArray[np.float64]:
        """Unit vector (cos a, sin a, 0) toward the wire in the cross-section frame."""
        return np.array([math.cos(self.angle), math.sin(self.angle), 0.0])

    @property
    def offset(self) -> NDArray[np.float64]:
        """Routing offset r (cos a, sin a, 0) in the cross-section frame, m."""
        return self.routing_radius * self.direction


@dataclass(frozen=True, slots=True, kw_only=True)
class Tracker:
    """Where a position tracker sees the catheter: the registration and the marker.

    A point ``p`` of the base frame is at ``rotation @ p + translation`` in the tracker's
    frame; the tracked marker sits ``marker_offset`` beyond the tip along the tip tangent (the
    tip frame's z axis). Used by replays of recordings (:mod:`activecath.studies.calibration`), not by
    the models.

    Parameters
    ----------
    rotation : ndarray, shape (3, 3)
        Base-to-tracker rotation (orthonormal, det +1).
    translation : ndarray, shape (3,)
        Base origin in the tracker's frame, m.
    marker_offset : float
        m, along the tip tangent (negative: inside the tip).
    latency : float
        s, the temporal registration of a recording: a row measured at time ``t`` is the
        robot's response to the commands the recording holds at ``t + latency`` (positive: the
        recorded commands lag the measured tip, i.e. the value written with a row is stale).
    gravity : ndarray, shape (3,), or None
        Gravitational acceleration in the tracker's frame, m/s^2 (None: the recording's robot
        is replayed without gravity). A replay gives the models ``rotation.T @ gravity`` (the base
        frame's); it needs the backbone's density (and the disks' for their weight).
    """

    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    translation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    marker_offset: float = 0.0
    latency: float = 0.0
    gravity: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        R = np.array(self.rotation, dtype=np.float64)
        t = np.array(self.translation, dtype=np.float64)
        _require(R.shape == (3, 3) and np.all(np.isfinite(R)), "tracker rotation must be a finite 3x3 matrix")
        _require(np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0,
                 "tracker rotation must be a proper rotation (orthonormal, det +1)")
        _require(t.shape == (3,) and np.all(np.isfinite(t)), "tracker translation must be 3 finite numbers")
        _require(math.isfinite(self.marker_offset), f"marker_offset must be finite, got {self.marker_offset!r}")
        _require(math.isfinite(self.latency), f"tracker latency must be finite, got {self.latency!r}")
        if self.gravity is not None:
            g = np.array(self.gravity, dtype=np.float64)
            _require(g.shape == (3,) and np.all(np.isfinite(g)), "tracker gravity must be 3 finite numbers (m/s^2)")
            g.setflags(write=False)
            object.__setattr__(self, "gravity", g)
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", t)

    @property
    def base_gravity(self) -> NDArray[np.float64] | None:
        """Gravity in the base frame, m/s^2 (``rotation.T @ gravity``), or None."""
        return None if self.gravity is None else self.rotation.T @ self.gravity

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Tracker) and np.array_equal(self.rotation, other.rotation)
                and np.array_equal(self.translation, other.translation)
                and self.marker_offset == other.marker_offset and self.latency == other.latency
                and (self.gravity is None) == (other.gravity is None)
                and (self.gravity is None or np.array_equal(self.gravity, other.gravity)))

    def __hash__(self) -> int:
        return hash((self.rotation.tobytes(), self.translation.tobytes(), self.marker_offset, self.latency,
                     None if self.gravity is None else self.gravity.tobytes()))

    def markers_from_tips(self, positions: NDArray[np.float64], rotations: NDArray[np.float64]) -> NDArray[np.float64]:
        """Marker positions in the tracker's frame, m, shape (n, 3), from tip poses in the base
        frame (positions (n, 3), rotations (n, 3, 3))."""
        marker = positions + self.marker_offset * rotations[:, :, 2]
        return marker @ self.rotation.T + self.translation


@dataclass(frozen=True, slots=True, kw_only=True)
class Catheter:
    """A whole catheter: backbone, sections and wires, in SI units.

    Raises
    ------
    ValueError
        For a design that cannot be built: disks that do not fit their section, a wire outside
        its disks, a wire pointing at a section that does not exist.
    """

    name: str
    description: str = ""
    backbone: Backbone
    sections: tuple[Section, ...]
    wires: tuple[Wire, ...]
    tracker: Tracker | None = None
    source: str = field(default="", compare=False)
    # derived layout arrays, computed once (the catheter is immutable); see _cached
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def _cached(self, key: str, compute) -> NDArray:
        """A copy of a derived array, computed on first use (callers may modify the copy)."""
        value = self._cache.get(key)
        if value is None:
            value = self._cache.setdefault(key, compute())
        return value.copy()

    def __post_init__(self) -> None:
        object.__setattr__(self, "sections", tuple(self.sections))
        object.__setattr__(self, "wires", tuple(self.wires))
        _require(len(self.sections) >= 1, "sections: a catheter needs at least one section")
        _require(len(self.wires) >= 1, "wires: a catheter needs at least one wire")
        for k, sec in enumerate(self.sections):
            rigid = (sec.disk_count + (1 if k == 0 else 0)) * sec.disk_thickness
            _require(
                rigid < sec.length,
                f"sections[{k + 1}]: {sec.disk_count} disks of thickness "
                f"{sec.disk_thickness * 1e3:g} mm"
                f"{' plus the base plate' if k == 0 else ''} need {rigid * 1e3:g} mm "
                f"but length is {sec.length * 1e3:g} mm",
            )
        for i, w in enumerate(self.wires):
            _require(
                w.section < len(self.sections),
                f"wires[{i + 1}].section = {w.section + 1}: no such section "
                f"(the design has {len(self.sections)})",
            )
            smallest = min(s.disk_diameter for s in self.sections[: w.section + 1])
            margin = 0.5 * (w.diameter or 0.0)
            _require(
                w.routing_radius + margin <= 0.5 * smallest,
                f"wires[{i + 1}].routing_radius_mm = {w.routing_radius * 1e3:g}: the wire must lie "
                f"inside its disks (radius {0.5 * smallest * 1e3:g} mm"
                f"{', less half the wire diameter' if margin else ''})",
            )
            _require(
                w.routing_radius > self.backbone.outer_radius,
                f"wires[{i + 1}].routing_radius_mm = {w.routing_radius * 1e3:g}: must exceed the "
                f"backbone radius {self.backbone.outer_radius * 1e3:g} mm",
            )
        _require(self.tracker is None or self.tracker.gravity is None or self.backbone.material.density is not None,
                 "tracker.gravity_m_per_s2 needs backbone.density_kg_m3 (the weight it acts on)")

    # --- layout -------------------------------------------------------------------------
    @property
    def length(self) -> float:
        """Total backbone arc length, m."""
        return float(sum(s.length for s in self.sections))

    @property
    def section_ends(self) -> NDArray[np.float64]:
        """Arc length at the end of each section, m, shape (n_sections,)."""
        return self._cached("section_ends", lambda: np.cumsum([s.length for s in self.sections]))

    @property
    def section_starts(self) -> NDArray[np.float64]:
        return self._cached("section_starts", lambda: self.section_ends - np.array([s.length for s in self.sections]))

    @property
    def disk_spans(self) -> NDArray[np.float64]:
        """``[s_lower_face, s_upper_face]`` of every disk, base plate first, shape (n_disks, 2)."""
        return self._cached("disk_spans", self._disk_spans)

    def _disk_spans(self) -> NDArray[np.float64]:
        spans = []
        for k, sec in enumerate(self.sections):
            start = float(self.section_starts[k])
            t = sec.disk_thickness
            lead = t if k == 0 else 0.0
            if k == 0:
                spans.append((0.0, t))
            gap = (sec.length - lead - sec.disk_count * t) / sec.disk_count
            for j in range(1, sec.disk_count + 1):
                upper = start + lead + j * (gap + t)
                spans.append((upper - t, upper))
            spans[-1] = (spans[-1][0], float(self.section_ends[k]))
        return np.array(spans, dtype=np.float64)

    @property
    def disk_centers(self) -> NDArray[np.float64]:
        """Arc length of the middle of every disk, base plate first, shape (n_disks,)."""
        return self._cached("disk_centers", lambda: self.disk_spans.mean(axis=1))

    @property
    def disk_sections(self) -> NDArray[np.int64]:
        """Section index of each disk (the base plate belongs to section 0)."""
        return self._cached("disk_sections", lambda: np.searchsorted(
            self.section_ends, self.disk_spans[:, 1] - 1e-12).astype(np.int64))

    @property
    def gap_spans(self) -> NDArray[np.float64]:
        """``[s_start, s_end]`` of every flexible gap between consecutive disks, (n_gaps, 2)."""
        spans = self.disk_spans
        return np.column_stack([spans[:-1, 1], spans[1:, 0]])

    @property
    def flexible_lengths(self) -> NDArray[np.float64]:
        """Free backbone length per section (section length less its rigid disks), m."""
        def compute():
            gaps = self.gap_spans
            # A gap belongs to the section of the disk that closes it.
            return np.bincount(self.disk_sections[1:], weights=gaps[:, 1] - gaps[:, 0],
                               minlength=len(self.sections))

        return self._cached("flexible_lengths", compute)

    @property
    def flexible_length(self) -> float:
        return float(self.flexible_lengths.sum())

    # --- wires --------------------------------------------------------------------------
    @property
    def wire_count(self) -> int:
        return len(self.wires)

    @property
    def wire_angles(self) -> NDArray[np.float64]:
        return np.array([w.angle for w in self.wires])

    @property
    def wire_radii(self) -> NDArray[np.float64]:
        return np.array([w.routing_radius for w in self.wires])

    @property
    def wire_sections(self) -> NDArray[np.int64]:
        return np.array([w.section for w in self.wires], dtype=np.int64)

    @property
    def wire_offsets(self) -> NDArray[np.float64]:
        """Routing offsets in the cross-section frame, m, shape (n_wires, 3)."""
        return np.array([w.offset for w in self.wires])

    @property
    def wire_inside_lengths(self) -> NDArray[np.float64]:
        """Straight-catheter wire length from the base plate to the wire's end disk, m."""
        return self.section_ends[self.wire_sections]

    @property
    def wire_total_lengths(self) -> NDArray[np.float64]:
        """Inside length plus the free length to the puller, m."""
        return self.wire_inside_lengths + np.array([w.free_length for w in self.wires])

    @property
    def wire_compliances(self) -> NDArray[np.float64]:
        """Stretch per newton of each whole wire (inside and free length) plus its series
        compliance, m/N; 0 = inextensible."""
        ea = np.array([w.axial_stiffness for w in self.wires])
        series = np.array([w.series_compliance for w in self.wires])
        return np.where(np.isinf(ea), 0.0, self.wire_total_lengths / np.where(np.isinf(ea), 1.0, ea)) + series

    @property
    def wire_pull_stiffness(self) -> NDArray[np.float64]:
        """Stiffness each wire sees when it alone bends the catheter, N/m, shape (n_wires,).

        Linear beam law: pulling wire i by d bends the flexible length L_i up to its end disk
        by theta = d / r_i, which takes the moment EI theta / L_i = tau r_i, so
        ``k_i = EI / (r_i^2 L_i)``. The models use it to express a pull error as a tension.
        """
        flex_upto = np.cumsum(self.flexible_lengths)[self.wire_sections]
        return self.backbone.bending_stiffness / (self.wire_radii**2 * flex_upto)

    @property
    def tension_per_degree(self) -> NDArray[np.float64]:
        """Tension on each wire alone for one degree of bend at its end disk, N/deg.

        Linear beam law (constant moment tau r): the bend angle accumulated over the flexible
        length up to the wire's end disk is tau r L_flex / EI.
        """
        flex_upto = np.cumsum(self.flexible_lengths)[self.wire_sections]
        per_rad = self.backbone.bending_stiffness / (self.wire_radii * flex_upto)
        return per_rad * math.pi / 180.0

    def wires_through(self, section: int) -> NDArray[np.int64]:
        """Indices of the wires that pass through (or end in) ``section``."""
        return np.flatnonzero(self.wire_sections >= section)
