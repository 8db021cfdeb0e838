"""The way in: a straight guide ending at the ostium, then the vessel's centreline (SI).

A catheter is not born at the ostium: before it enters the coronary artery it lies in a guiding
catheter, straight along the vessel's tangent at the ostium. :class:`InsertionPath` joins that
straight guide (length ``guide_length``, lumen radius that of the ostium) to the vessel, with one
arc length ``S`` (m): negative in the guide, the vessel's own ``s`` past the ostium. Everything a
navigation asks of the path is here: positions, tangents and twist-free frames at any ``S``,
the nearest path point and the wall clearance of points in the vessel's frame, and the ring
positions of a wall that follows the curvature closely.

Assumptions: the guide is straight and as wide as the ostium (a guiding catheter seated
coaxially in it); past the ostium the lumen is the vessel's (a circle of the local radius
normal to the centreline, :meth:`Vessel.wall_clearance`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._vessel import Vessel, VesselError

__all__ = ["InsertionPath"]

#: Largest distance (m) by which a straight chord of the wall may fall inside the curved wall
#: between two rings (the sagitta): sets the ring spacing on bends.
WALL_SAGITTA = 2e-6
#: Ring spacing limits, m: tiles shorter than this cost contacts for nothing; longer ones get
#: thin (MuJoCo's convex hull of a sliver is ill-conditioned).
MIN_RING_SPACING = 0.1e-3
MAX_RING_SPACING = 1.0e-3


class InsertionPath:
    """A straight guide of ``guide_length`` (m) ending at the ostium, then ``vessel``.

    Parameters
    ----------
    vessel : Vessel
    guide_length : float
        m, > 0.

    Examples
    --------
    >>> import numpy as np
    >>> from activecath.studies.vessels import Vessel
    >>> s = np.linspace(0.0, 0.02, 11)
    >>> v = Vessel(name="tube", points=np.c_[0 * s, 0 * s, s], radii=np.full(11, 1.5e-3))
    >>> path = InsertionPath(v, 0.01)
    >>> (path.position(np.array([-0.01, 0.0, 0.02])).round(9) + 0.0).tolist()  # + 0.0: no -0.0
    [[0.0, 0.0, -0.01], [0.0, 0.0, 0.0], [0.0, 0.0, 0.02]]
    """

    def __init__(self, vessel: Vessel, guide_length: float) -> None:
        if not (math.isfinite(guide_length) and guide_length > 0):
            raise VesselError(f"guide length must be > 0 m, got {guide_length!r}")
        self.vessel = vessel
        self.guide_length = float(guide_length)
        self.ostium = vessel.position(0.0)
        self.ostium_tangent = vessel.tangent(0.0)
        self.ostium_frame = vessel.frames(0.0)
        self.ostium_radius = float(vessel.radius(0.0))

    @property
    def start(self) -> float:
        """Arc length of the guide's proximal end, m (negative)."""
        return -self.guide_length

    @property
    def end(self) -> float:
        """Arc length of the vessel's distal end, m."""
        return self.vessel.length

    def _split(self, S: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        S_arr = np.asarray(S, dtype=np.float64)
        if np.any(~np.isfinite(S_arr)) or np.any(S_arr < self.start - 1e-12):
            bad = float(np.min(np.where(np.isfinite(S_arr), S_arr, -np.inf)))
            raise VesselError(f"insertion path: arc length must be >= {self.start * 1e3:.6g} mm (the guide's "
                              f"start), got {bad * 1e3:.6g} mm")
        return S_arr, S_arr < 0

    def position(self, S: ArrayLike) -> NDArray[np.float64]:
        """Path points at ``S`` (m), shape ``S.shape + (3,)``, in the vessel's frame."""
        S_arr, guide = self._split(S)
        out = self.ostium + np.minimum(S_arr, 0.0)[..., None] * self.ostium_tangent
        if np.any(~guide):
            out[~guide] = self.vessel.position(S_arr[~guide])
        return out

    def tangent(self, S: ArrayLike) -> NDArray[np.float64]:
        """Unit tangents at ``S``, shape ``S.shape + (3,)``."""
        S_arr, guide = self._split(S)
        out = np.broadcast_to(self.ostium_tangent, S_arr.shape + (3,)).copy()
        if np.any(~guide):
            out[~guide] = self.vessel.tangent(S_arr[~guide])
        return out

    def frames(self, S: ArrayLike) -> NDArray[np.float64]:
        """Twist-free frames at ``S`` (columns x, y, tangent): the ostium's along the guide, the
        vessel's rotation-minimizing frames past it."""
        S_arr, guide = self._split(S)
        out = np.broadcast_to(self.ostium_frame, S_arr.shape + (3, 3)).copy()
        if np.any(~guide):
            out[~guide] = self.vessel.frames(S_arr[~guide])
        return out

    def radius(self, S: ArrayLike) -> NDArray[np.float64]:
        """Lumen radius at ``S``, m (the ostium's along the guide)."""
        S_arr, guide = self._split(S)
        out = np.full(S_arr.shape, self.ostium_radius)
        if np.any(~guide):
            out[~guide] = self.vessel.radius(S_arr[~guide])
        return out

    def nearest(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arc length of the nearest path point and the distance to it, for each point (m)."""
        q = np.asarray(points, dtype=np.float64)
        s, d = self.vessel.nearest(q)
        axial = np.clip(np.einsum("...i,i->...", q - self.ostium, self.ostium_tangent), self.start, 0.0)
        d_guide = np.linalg.norm(q - (self.ostium + axial[..., None] * self.ostium_tangent), axis=-1)
        in_guide = d_guide < d
        return np.where(in_guide, axial, s), np.where(in_guide, d_guide, d)

    def wall_clearance(self, points: ArrayLike, radius: ArrayLike = 0.0) -> NDArray[np.float64]:
        """How far balls of ``radius`` at ``points`` stay inside the lumen, m (< 0: in the wall)."""
        S, d = self.nearest(points)
        return self.radius(S) - d - np.asarray(radius, dtype=np.float64)

    def ring_positions(self, start: float, end: float) -> NDArray[np.float64]:
        """Arc lengths of the wall's rings from ``start`` to ``end`` (m), both included.

        Where the path bends, rings are close enough that the straight wall between two of
        them stays within :data:`WALL_SAGITTA` of the curved wall on the outside of the bend
        (sagitta ``kappa (1 + kappa r) ds^2 / 8``); on straight stretches (and the guide) they are
        :data:`MAX_RING_SPACING` apart.
        """
        if not end > start:
            raise VesselError(f"wall: end must be after start, got {start!r}..{end!r} m")
        rings = [start]
        S = start
        while S < end - 1e-12:
            step = MAX_RING_SPACING
            if S + step > 0:  # some of the next piece lies in the vessel: mind its curvature
                probe = np.clip(np.linspace(max(S, 0.0), min(S + step, self.end), 5), 0.0, self.end)
                kappa = float(np.max(self.vessel.curvature(probe)))
                r = float(np.max(self.vessel.radius(probe)))
                if kappa > 0:
                    step = math.sqrt(8 * WALL_SAGITTA / (kappa * (1 + kappa * r)))
                step = min(max(step, MIN_RING_SPACING), MAX_RING_SPACING)
            S = min(S + step, end)
            if end - S < 0.5 * MIN_RING_SPACING:
                S = end
            rings.append(S)
        return np.array(rings)
