"""The :class:`Vessel` value: a centreline with a lumen radius along it, in SI units.

Geometry (the definitions every number of this package uses)
------------------------------------------------------------
- **Centreline.** A quintic B-spline through (``smoothing = 0``) or near (``smoothing > 0``: the
  RMS distance of the points from the curve, FITPACK's smoothing condition
  ``sum |p_i - r(u_i)|^2 <= n * smoothing**2``) the given points, parametrised by
  chord length and re-parametrised by arc length ``s`` (m, 0 at the first point, the ostium).
  Quintic so that the third derivative, which torsion needs, is continuous.
- **Curvature and torsion** are the Frenet-Serret ones of that spline (do Carmo 1976, sec. 1-5):
  ``kappa = |r' x r''| / |r'|^3`` and ``tau = (r' x r'') . r''' / |r' x r''|^2`` (1/m). Where the
  curve is locally straight (``kappa < 1`` 1/m, a bend radius above 1 m) the Frenet frame and the
  torsion are undefined (noise); torsion is reported as 0 there.
- **Frames** are rotation-minimizing (parallel-transport, "Bishop") frames, columns
  ``(x, y, tangent)``, computed by the double-reflection method of Wang et al. (2008) on a grid
  of at most 0.05 mm and carried to any ``s`` by the minimal rotation between tangents. They
  never flip at inflection points (the Frenet frame does), so a catheter's twist-free frame can
  be compared with them directly.
- **Turning angle** over a span: the angle between the tangents at its ends (what one
  constant-curvature section must bend by to leave the span along the vessel). **Total
  turning**: ``integral of kappa ds`` over the span (the sum-of-angles measure of Bullitt et al.
  2003, not normalised). **Tortuosity**: arc length / chord over a span (their distance metric).
- **Radius** along ``s``: linear interpolation of the given radii at the points' arc lengths
  (``radius_smoothing = 0``), or a cubic smoothing spline of them over ``s`` whose RMS residual
  is ``radius_smoothing`` (measured radii are noisy too, and the narrowest lumen of noisy radii
  is biased low by the noise).
- **Fit residual** of a point: its distance from the centreline spline at its own parameter
  (FITPACK's residual, :attr:`Vessel.fit_residuals`); 0 when interpolating.
- **Geometry checks** (:func:`._fitting.check_lumen_geometry`, on every vessel): the lumen, a
  tube of the local radius around the centreline, must not overlap itself: nowhere may the
  centreline bend tighter than its lumen radius (``kappa r < 1``: a cusp, a reversal, or noise
  left in), and no two places farther apart along it than ``pi r`` may come closer than the sum
  of their radii (a loop or a self-crossing).

References
----------
do Carmo, M. P. (1976). *Differential Geometry of Curves and Surfaces*. Prentice-Hall.
Wang, W., Jüttler, B., Zheng, D., Liu, Y. (2008). Computation of rotation minimizing frames.
ACM Trans. Graphics 27(1), 2. doi:10.1145/1330511.1330513
Bullitt, E., Gerig, G., Pizer, S. M., Lin, W., Aylward, S. R. (2003). Measuring tortuosity of the
intracerebral vasculature from MRA images. IEEE Trans. Med. Imaging 22(9), 1163-1171.
doi:10.1109/TMI.2003.816964
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline, splprep
from scipy.spatial import cKDTree

from ...design.geometry import rotation_minimizing_frames
from ._errors import VesselError

__all__ = ["Branch", "Segment", "Vessel", "VesselError", "resolve_target"]

_STRAIGHT_CURVATURE = 1.0  # 1/m (radius 1 m): below it the Frenet frame, and torsion, is noise
_GRID_STEP = 5e-5  # m: the dense grid for frames and nearest-point queries (0.05 mm)
_MIN_POINTS = 6  # a quintic spline needs six points
PROXIMAL_SPAN = 5e-3  #: m from the ostium over which an unlabelled vessel's proximal diameter is taken


@dataclass(frozen=True, slots=True)
class Segment:
    """A named span of the centreline, ``start <= s <= end`` (m)."""

    name: str
    start: float
    end: float

    @property
    def length(self) -> float:
        return self.end - self.start


@dataclass(frozen=True, slots=True)
class Branch:
    """A side branch leaving the vessel at arc length ``s`` (m).

    ``direction`` is the branch's unit tangent once it has left (base frame of the vessel's
    points); ``diameter`` its proximal lumen diameter (m).
    """

    name: str
    s: float
    direction: tuple[float, float, float]
    diameter: float


def _as_points(points: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise VesselError(f"points must have shape (n, 3), got {arr.shape}")
    if arr.shape[0] < _MIN_POINTS:
        raise VesselError(
            f"a centreline needs at least {_MIN_POINTS} points (a quintic spline through them), "
            f"got {arr.shape[0]}"
        )
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        raise VesselError(f"point {bad[0] + 1}: coordinates must be finite, got {arr[bad[0]].tolist()}")
    steps = np.linalg.norm(np.diff(arr, axis=0), axis=1)
    same = np.flatnonzero(steps <= 1e-12)
    if same.size:
        i = int(same[0])
        raise VesselError(f"points {i + 1} and {i + 2}: the same point twice (a centreline must advance)")
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class Vessel:
    """A vessel centreline with its lumen radius, SI units (m), arrays index-first.

    Parameters
    ----------
    name : str
    points : array_like, shape (n, 3)
        Centreline points from the ostium (first) to the distal end, m; n >= 6.
    radii : array_like, shape (n,)
        Lumen radius at each point, m, > 0.
    segments : sequence of Segment
        Named spans (arc length, m), in order, not overlapping, within ``[0, length]``.
    branches : sequence of Branch
        Side branches (informative; navigation stays in this vessel).
    smoothing : float
        Position noise of the points (RMS distance from the true centreline), m: 0 interpolates
        them, > 0 fits a smoothing spline (``load_vessel`` chooses it for measured files).
    radius_smoothing : float
        RMS noise of the radii, m: 0 interpolates them linearly, > 0 fits a smoothing spline.
    description, source : str

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0.0, 0.05, 11)
    >>> v = Vessel(name="tube", points=np.c_[0 * s, 0 * s, s], radii=np.full(11, 1.5e-3))
    >>> round(v.length * 1e3, 6), round(float(v.curvature(0.02)), 9)
    (50.0, 0.0)
    """

    name: str
    points: NDArray[np.float64]
    radii: NDArray[np.float64]
    segments: tuple[Segment, ...] = ()
    branches: tuple[Branch, ...] = ()
    smoothing: float = 0.0
    radius_smoothing: float = 0.0
    description: str = ""
    source: str = field(default="")

    def __post_init__(self) -> None:
        points = _as_points(self.points)
        radii = np.asarray(self.radii, dtype=np.float64).reshape(-1)
        if radii.shape != (points.shape[0],):
            raise VesselError(f"radii: {radii.size} values for {points.shape[0]} points")
        bad = np.flatnonzero(~(np.isfinite(radii) & (radii > 0)))
        if bad.size:
            raise VesselError(f"point {bad[0] + 1}: radius must be a finite number > 0, got {radii[bad[0]]!r}")
        for name in ("smoothing", "radius_smoothing"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise VesselError(f"{name} must be >= 0 m, got {value!r}")
        points.setflags(write=False)
        radii.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "branches", tuple(self.branches))
        self._check_segments()
        from ._lumen import check_lumen_geometry

        check_lumen_geometry(self)

    def _check_segments(self) -> None:
        L = self.length
        tol = 1e-9 + 1e-5 * L  # the spline's arc length may differ from the points' own by a chord sag
        previous_end = 0.0
        seen: set[str] = set()
        for seg in self.segments:
            if not seg.name:
                raise VesselError("segments: a segment needs a name")
            if seg.name in seen:
                raise VesselError(f"segment {seg.name!r}: given twice")
            seen.add(seg.name)
            if not (math.isfinite(seg.start) and math.isfinite(seg.end) and seg.start < seg.end):
                raise VesselError(f"segment {seg.name!r}: start must be < end, got {seg.start!r}..{seg.end!r}")
            if seg.start < previous_end - tol or seg.end > L + tol:
                raise VesselError(
                    f"segment {seg.name!r} ({seg.start * 1e3:.4g}..{seg.end * 1e3:.4g} mm) overlaps the "
                    f"previous one or runs past the vessel's end ({L * 1e3:.4g} mm)"
                )
            previous_end = seg.end
        clamped = tuple(Segment(seg.name, max(seg.start, 0.0), min(seg.end, L)) for seg in self.segments)
        object.__setattr__(self, "segments", clamped)
        for br in self.branches:
            d = np.asarray(br.direction, dtype=np.float64)
            if not (0.0 <= br.s <= L + tol) or d.shape != (3,) or not abs(np.linalg.norm(d) - 1.0) < 1e-6:
                raise VesselError(f"branch {br.name!r}: needs 0 <= s <= length and a unit direction")
            if not (math.isfinite(br.diameter) and br.diameter > 0):
                raise VesselError(f"branch {br.name!r}: diameter must be > 0, got {br.diameter!r}")

    # --- the spline --------------------------------------------------------------------------
    @cached_property
    def _spline(self) -> tuple[BSpline, NDArray[np.float64], NDArray[np.float64]]:
        """(B-spline in chord parameter u, dense u grid, arc length at that grid)."""
        pts = self.points
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        u = chord / chord[-1]
        n = len(pts)
        smooth = n * self.smoothing**2
        try:
            with warnings.catch_warnings():  # FITPACK's iteration notes are not for users
                warnings.simplefilter("ignore", RuntimeWarning)
                tck, _ = splprep(pts.T, u=u, k=5, s=smooth)
        except (ValueError, TypeError) as exc:  # FITPACK's own words never reach the user
            raise VesselError(f"vessel {self.name!r}: cannot fit a centreline spline to the points") from exc
        t, c, k = tck
        spline = BSpline(np.asarray(t), np.asarray(c).T, k)
        # Arc length by the trapezoid rule on a grid far finer than the points.
        ug = np.linspace(0.0, 1.0, max(20 * n, 4000))
        speed = np.linalg.norm(spline.derivative(1)(ug), axis=1)
        sg = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(ug))])
        return spline, ug, sg

    @cached_property
    def length(self) -> float:
        """Arc length of the centreline, m."""
        return float(self._spline[2][-1])

    @cached_property
    def s(self) -> NDArray[np.float64]:
        """Arc length of each given point, m, shape (n,)."""
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])
        return self._s_from_u(chord / chord[-1])

    def _s_from_u(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        _, ug, sg = self._spline
        return np.interp(u, ug, sg)

    def _u_from_s(self, s: ArrayLike) -> NDArray[np.float64]:
        s_arr = np.asarray(s, dtype=np.float64)
        L = self.length
        outside = ~np.isfinite(s_arr) | (s_arr < -1e-12) | (s_arr > L * (1 + 1e-12) + 1e-12)
        if np.any(outside):
            bad = float(np.atleast_1d(s_arr)[np.atleast_1d(outside)][0])
            raise VesselError(
                f"vessel {self.name!r}: arc length must be in [0, {L * 1e3:.6g}] mm, got {bad * 1e3:.6g} mm"
            )
        _, ug, sg = self._spline
        return np.interp(np.clip(s_arr, 0.0, L), sg, ug)

    @cached_property
    def _spline_derivatives(self) -> tuple[BSpline, BSpline, BSpline, BSpline]:
        spline = self._spline[0]
        return spline, spline.derivative(1), spline.derivative(2), spline.derivative(3)

    def _derivatives(self, s: ArrayLike, order: int) -> list[NDArray[np.float64]]:
        u = self._u_from_s(s)
        return [d(u) for d in self._spline_derivatives[: order + 1]]

    # --- geometry at arc length --------------------------------------------------------------
    def position(self, s: ArrayLike) -> NDArray[np.float64]:
        """Centreline point(s) at arc length ``s`` (m), shape ``s.shape + (3,)``."""
        return self._derivatives(s, 0)[0]

    def tangent(self, s: ArrayLike) -> NDArray[np.float64]:
        """Unit tangent(s), pointing distally, shape ``s.shape + (3,)``."""
        d1 = self._derivatives(s, 1)[1]
        return d1 / np.linalg.norm(d1, axis=-1, keepdims=True)

    def radius(self, s: ArrayLike) -> NDArray[np.float64]:
        """Lumen radius at arc length ``s`` (m): linear between the given points, or their
        smoothing spline (``radius_smoothing > 0``)."""
        s_arr = np.asarray(s, dtype=np.float64)
        self._u_from_s(s_arr)  # range check
        if self._radius_spline is None:
            return np.interp(s_arr, self.s, self.radii)
        return self._radius_spline(np.clip(s_arr, 0.0, self.length))

    @cached_property
    def _radius_spline(self) -> BSpline | None:
        if self.radius_smoothing == 0:
            return None
        from ._lumen import radius_spline

        return radius_spline(self)

    @cached_property
    def fit_residuals(self) -> NDArray[np.float64]:
        """Distance of each given point from the centreline at its own parameter, m, (n,)."""
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])
        return np.linalg.norm(self.points - self._spline[0](chord / chord[-1]), axis=1)

    @cached_property
    def radius_residuals(self) -> NDArray[np.float64]:
        """Given radius less the lumen radius at each point, m, (n,) (0 when interpolating)."""
        return self.radii - self.radius(self.s)

    def curvature(self, s: ArrayLike) -> NDArray[np.float64]:
        """Frenet curvature (1/m) at ``s``: ``|r' x r''| / |r'|^3``."""
        _, d1, d2 = self._derivatives(s, 2)
        return np.linalg.norm(np.cross(d1, d2), axis=-1) / np.linalg.norm(d1, axis=-1) ** 3

    def torsion(self, s: ArrayLike) -> NDArray[np.float64]:
        """Frenet torsion (1/m) at ``s``: ``(r' x r'') . r''' / |r' x r''|^2``; 0 where straight."""
        _, d1, d2, d3 = self._derivatives(s, 3)
        cross = np.cross(d1, d2)
        norm2 = np.sum(cross * cross, axis=-1)
        kappa = np.sqrt(norm2) / np.linalg.norm(d1, axis=-1) ** 3
        tau = np.sum(cross * d3, axis=-1) / np.where(norm2 > 0, norm2, 1.0)
        return np.where(kappa >= _STRAIGHT_CURVATURE, tau, 0.0)

    # --- the dense grid: frames and nearest points -------------------------------------------
    @cached_property
    def _grid_s(self) -> NDArray[np.float64]:
        """Arc lengths of the dense grid (at most 0.05 mm apart, at least 201 points)."""
        return np.linspace(0.0, self.length, max(int(math.ceil(self.length / _GRID_STEP)), 200) + 1)

    @cached_property
    def _grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], cKDTree]:
        """(s grid, points, rotation-minimizing frames (m, 3, 3), k-d tree of the points)."""
        sg = self._grid_s
        p = self.position(sg)
        t = self.tangent(sg)
        frames = _rotation_minimizing_frames(p, t)
        return sg, p, frames, cKDTree(p)

    def frames(self, s: ArrayLike) -> NDArray[np.float64]:
        """Rotation-minimizing frames at ``s``, columns (x, y, tangent), shape ``s.shape + (3, 3)``.

        The frame at ``s = 0`` has its x axis as close to the base frame's +x as the tangent
        allows (+y if the tangent is along x).
        """
        s_arr = np.asarray(s, dtype=np.float64)
        self._u_from_s(s_arr)
        sg, _, frames, _ = self._grid
        idx = np.clip(np.searchsorted(sg, s_arr, side="right") - 1, 0, len(sg) - 1)
        base = frames[idx]
        t = self.tangent(s_arr)
        return _carry_frames(base, t)

    def nearest(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arc length of the nearest centreline point and the distance to it, for each point.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            m, in the vessel's frame.

        Returns
        -------
        s, distance : ndarray, shape (...)
            m. The nearest point of a 0.05 mm grid, refined on its chords and then by two
            Gauss-Newton steps on the spline (a local minimum of the distance; the global one
            unless the vessel comes back within the query's distance of itself).
        """
        q = np.asarray(points, dtype=np.float64)
        if q.shape[-1:] != (3,) or not np.all(np.isfinite(q)):
            raise VesselError(f"nearest: points must be finite (..., 3) m, got shape {q.shape}")
        flat = q.reshape(-1, 3)
        sg, p, _, tree = self._grid
        _, idx = tree.query(flat)
        # Refine on the two grid chords around the nearest grid point.
        best_s = sg[idx].copy()
        best_d = np.linalg.norm(flat - p[idx], axis=1)
        for lo in (idx - 1, idx):
            lo = np.clip(lo, 0, len(sg) - 2)
            a, b = p[lo], p[lo + 1]
            ab = b - a
            w = np.clip(np.einsum("ij,ij->i", flat - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            foot = a + w[:, None] * ab
            d = np.linalg.norm(flat - foot, axis=1)
            better = d < best_d
            best_d = np.where(better, d, best_d)
            best_s = np.where(better, sg[lo] + w * (sg[lo + 1] - sg[lo]), best_s)
        # Two Gauss-Newton steps on |q - r(s)|^2 along the spline itself (the chord's sag is gone).
        for _ in range(2):
            r, d1, d2 = self._derivatives(best_s, 2)
            e = flat - r
            grad = np.einsum("ij,ij->i", e, d1)
            curv = np.einsum("ij,ij->i", d1, d1) - np.einsum("ij,ij->i", e, d2)
            step = np.where(curv > 0, grad / np.where(curv > 0, curv, 1.0), 0.0) * self._ds_du(best_s)
            best_s = np.clip(best_s + step, 0.0, self.length)
        best_d = np.linalg.norm(flat - self.position(best_s), axis=1)
        return best_s.reshape(q.shape[:-1]), best_d.reshape(q.shape[:-1])

    def _ds_du(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Arc length per unit spline parameter at ``s`` (|dr/du|)."""
        return np.linalg.norm(self._derivatives(s, 1)[1], axis=-1)

    def wall_clearance(self, points: ArrayLike, radius: ArrayLike = 0.0) -> NDArray[np.float64]:
        """How far balls of ``radius`` (m) at ``points`` stay inside the lumen (m; < 0 = through the wall).

        ``lumen radius at the nearest centreline point - distance to it - radius``: the lumen is
        the tube swept by a circle of the local radius normal to the centreline.
        """
        s, d = self.nearest(points)
        return self.radius(s) - d - np.asarray(radius, dtype=np.float64)

    def tube(self, n_around: int = 24, spacing: float = 2.5e-4) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The lumen wall as a triangle mesh: vertices (m, 3) in m and faces (k, 3), open ends.

        Circles of the local radius in the planes of the rotation-minimizing frames, every
        ``spacing`` m along the centreline and ``n_around`` vertices each; faces wind outward.
        """
        if not (isinstance(n_around, int) and n_around >= 3):
            raise VesselError(f"tube: n_around must be an integer >= 3, got {n_around!r}")
        if not (math.isfinite(spacing) and spacing > 0):
            raise VesselError(f"tube: spacing must be > 0 m, got {spacing!r}")
        n_rings = max(int(math.ceil(self.length / spacing)), 1) + 1
        s = np.linspace(0.0, self.length, n_rings)
        F = self.frames(s)
        phi = np.linspace(0.0, 2 * math.pi, n_around, endpoint=False)
        ring = np.cos(phi)[None, :, None] * F[:, None, :, 0] + np.sin(phi)[None, :, None] * F[:, None, :, 1]
        vertices = self.position(s)[:, None, :] + self.radius(s)[:, None, None] * ring
        i = np.arange(n_rings - 1)[:, None] * n_around
        j = np.arange(n_around)[None, :]
        a, b = i + j, i + (j + 1) % n_around
        c, d = a + n_around, b + n_around
        faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
        return vertices.reshape(-1, 3), faces.astype(np.int64)

    # --- measures over spans -----------------------------------------------------------------
    def turning_angle(self, start: float, end: float) -> float:
        """Angle between the tangents at ``start`` and ``end`` (rad, 0..pi)."""
        t0, t1 = self.tangent(np.array([start, end]))
        return float(np.arctan2(np.linalg.norm(np.cross(t0, t1)), np.dot(t0, t1)))

    def total_turning(self, start: float, end: float) -> float:
        """``integral of kappa ds`` over the span (rad): every bend counted, S-bends too."""
        s = self._span_grid(start, end)
        k = self.curvature(s)
        return float(np.sum(0.5 * (k[1:] + k[:-1]) * np.diff(s)))

    def tortuosity(self, start: float | None = None, end: float | None = None) -> float:
        """Arc length over chord of the span (1 for a straight vessel); default the whole vessel."""
        a = 0.0 if start is None else start
        b = self.length if end is None else end
        chord = float(np.linalg.norm(np.diff(self.position(np.array([a, b])), axis=0)))
        return (b - a) / chord if chord > 0 else math.inf

    def _span_grid(self, start: float, end: float) -> NDArray[np.float64]:
        if not end > start:
            raise VesselError(f"span must have end > start, got {start!r}..{end!r} m")
        n = max(int(math.ceil((end - start) / _GRID_STEP)), 8) + 1
        return np.linspace(start, end, n)

    def narrowest(self, start: float = 0.0, end: float | None = None) -> tuple[float, float]:
        """Arc length and lumen diameter (m, m) of the narrowest place in the span."""
        b = self.length if end is None else end
        s = np.unique(np.concatenate([self._span_grid(start, b), self.s[(self.s >= start) & (self.s <= b)]]))
        r = self.radius(s)
        i = int(np.argmin(r))
        return float(s[i]), float(2 * r[i])

    # --- named segments ----------------------------------------------------------------------
    def segment(self, name: str) -> Segment:
        """The segment called ``name``; the error lists the vessel's segments."""
        for seg in self.segments:
            if seg.name == name:
                return seg
        names = ", ".join(seg.name for seg in self.segments) or "none"
        raise VesselError(f"vessel {self.name!r} has no segment {name!r} (segments: {names})")

    def has_segment(self, name: str) -> bool:
        return any(seg.name == name for seg in self.segments)

    @property
    def left_main_length(self) -> float | None:
        """Length of the ``left_main`` segment, m; None for a vessel without one (the RCA)."""
        return self.segment("left_main").length if self.has_segment("left_main") else None

    @property
    def proximal_diameter(self) -> float:
        """Lumen diameter at the start of the ``proximal`` segment, m; without that segment, the
        mean lumen diameter over the first :data:`PROXIMAL_SPAN` (5 mm) from the ostium, where
        a guiding catheter hands over (a measured centreline has no labels)."""
        if self.has_segment("proximal"):
            return float(2 * self.radius(self.segment("proximal").start))
        s = np.linspace(0.0, min(PROXIMAL_SPAN, self.length), 101)
        return float(2 * np.mean(self.radius(s)))

    @property
    def bifurcation_angle(self) -> float | None:
        """Angle between this vessel and its first branch once both have left the bifurcation, rad.

        The tangent at the end of the ``bifurcation`` segment against the branch's direction:
        for a left anterior descending or circumflex artery, the left main bifurcation angle
        (angle B of Medrano-Gracia et al. 2016). None when the vessel has no branch or no
        ``bifurcation`` segment.
        """
        if not self.branches or not self.has_segment("bifurcation"):
            return None
        t = self.tangent(self.segment("bifurcation").end)
        d = np.asarray(self.branches[0].direction)
        return float(np.arctan2(np.linalg.norm(np.cross(t, d)), np.dot(t, d)))

    @property
    def max_curvature(self) -> float:
        """Largest curvature along the vessel, 1/m (on the 0.05 mm grid)."""
        return float(np.max(self.curvature(self._grid_s)))

    def resample(self, spacing: float) -> Vessel:
        """The same vessel with points every ``spacing`` m of arc length (ends kept)."""
        if not (math.isfinite(spacing) and 0 < spacing < self.length):
            raise VesselError(f"resample: spacing must be > 0 and < the length, got {spacing!r} m")
        n = max(int(round(self.length / spacing)), _MIN_POINTS - 1) + 1
        s = np.linspace(0.0, self.length, n)
        return Vessel(
            name=self.name, points=self.position(s), radii=self.radius(s), segments=self.segments,
            branches=self.branches, description=self.description, source=self.source,
        )

    def with_smoothing(self, smoothing: float, radius_smoothing: float | None = None) -> Vessel:
        """The same points refitted with another ``smoothing`` (m); the segments and branches keep
        their places among the points (carried by each point's parameter, not by arc length,
        which smoothing shortens)."""
        new = Vessel(name=self.name, points=self.points, radii=self.radii, smoothing=smoothing,
                     radius_smoothing=self.radius_smoothing if radius_smoothing is None else radius_smoothing,
                     description=self.description, source=self.source)
        old_s, new_s = self.s, new.s

        def carry(x: float) -> float:
            return float(np.interp(x, old_s, new_s))

        segments = tuple(Segment(g.name, carry(g.start), carry(g.end)) for g in self.segments)
        branches = tuple(Branch(name=b.name, s=carry(b.s), direction=b.direction, diameter=b.diameter)
                         for b in self.branches)
        return Vessel(name=self.name, points=self.points, radii=self.radii, segments=segments, branches=branches,
                      smoothing=new.smoothing, radius_smoothing=new.radius_smoothing,
                      description=self.description, source=self.source)

    def __repr__(self) -> str:
        return (f"Vessel({self.name!r}, {len(self.points)} points, {self.length * 1e3:.4g} mm, "
                f"segments {[seg.name for seg in self.segments]})")


def _rotation_minimizing_frames(p: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Double-reflection rotation-minimizing frames (:func:`...design.geometry.rotation_minimizing_frames`),
    the first normal the world x axis (y where the tangent is near x) made orthogonal."""
    x = np.array([1.0, 0.0, 0.0]) if abs(t[0, 0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = x - np.dot(x, t[0]) * t[0]
    x /= np.linalg.norm(x)
    return rotation_minimizing_frames(p, t, x)


def _carry_frames(base: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotate each frame by the minimal rotation taking its tangent to ``t`` (Rodrigues)."""
    t0 = base[..., :, 2]
    axis = np.cross(t0, t)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.sum(t0 * t, axis=-1)
    k = axis / np.where(sin > 0, sin, 1.0)[..., None]

    def rotate(v: NDArray[np.float64]) -> NDArray[np.float64]:
        kv = np.sum(k * v, axis=-1)[..., None]
        return v * cos[..., None] + np.cross(k, v) * sin[..., None] + k * kv * (1 - cos)[..., None]

    out = np.empty_like(base)
    out[..., :, 0] = rotate(base[..., :, 0])
    out[..., :, 1] = rotate(base[..., :, 1])
    out[..., :, 2] = t
    return out


def resolve_target(vessel: Vessel, target: str | None = None, target_s: float | None = None) -> tuple[str, float]:
    """The target of ``design-for`` and ``navigate``: (its name, its arc length from the ostium, m).

    ``target_s`` (m from the ostium, ``--target-mm``) or a segment name (its distal end); not
    both. Default: the end of ``proximal``, else the whole vessel.
    """
    if target is not None and target_s is not None:
        raise VesselError("target: give a segment or a distance from the ostium, not both")
    if target_s is not None:
        L = vessel.length
        if isinstance(target_s, bool) or not isinstance(target_s, (int, float, np.floating)) \
                or not (math.isfinite(target_s) and 0 < target_s <= L):
            shown = f"{target_s * 1e3:g} mm" if isinstance(target_s, (int, float)) else repr(target_s)
            raise VesselError(f"target_mm must be > 0 and at most the vessel's length {L * 1e3:.4g} mm, got {shown}")
        return f"{target_s * 1e3:.4g} mm", float(target_s)
    if target is not None:
        return target, vessel.segment(target).end
    if vessel.has_segment("proximal"):
        return "proximal", vessel.segment("proximal").end
    return "(whole vessel)", vessel.length
