"""Measured centrelines: how much to smooth them, and whether their lumen is a possible one.

Noise and smoothing (:func:`measured_vessel`)
---------------------------------------------
A centreline exported from a segmentation carries the segmentation's noise: 0.1-0.2 mm on the
points and on the radii is usual for coronary CT angiography (voxels of about 0.4 mm). Through
noisy points an interpolating spline bends with the noise: for points 0.5 mm apart and noise of
0.15 mm its curvature reaches tens of 1/mm, a bend radius far below the lumen's. So a measured
centreline is smoothed by default:

1. **The noise is estimated from the data**: the fourth difference of equally spaced samples
   of a smooth curve is ``O(h^4)`` (nothing, at the points' spacing), while independent noise of
   standard deviation ``sigma`` gives it the variance ``70 sigma^2`` (1 + 16 + 36 + 16 + 1). The
   robust standard deviation of the fourth differences (1.4826 times their median absolute
   value, per coordinate) over ``sqrt(70)`` is ``sigma`` (Gasser, Sroka & Jennen-Steinmetz 1986
   use the same idea with second differences).
2. **The smoothing spline** (FITPACK's, :class:`~._vessel.Vessel`) takes the RMS distance
   ``sqrt(3) sigma`` of the points from the true curve: ``sum |p_i - r(u_i)|^2 <= n 3 sigma^2``
   (Dierckx 1993, ch. 5; the smoothing factor that matches the noise).
3. **The residual is bounded**: no point may lie farther from the smoothed centreline than
   :data:`RESIDUAL_FRACTION` of its lumen radius (a smoothing that moves the centreline by more
   than that is no longer the same lumen); the smoothing is lowered until it holds. The radii
   get their own smoothing spline the same way (their noise estimated the same way).

The lumen as a tube (:func:`check_lumen_geometry`)
--------------------------------------------------
The lumen is the tube of the local radius around the centreline. It is a possible lumen only
if it does not overlap itself: the centreline may nowhere bend tighter than its lumen radius
(``kappa r < 1``; a cusp or reversal bends infinitely tight), and two places farther apart along
it than ``pi r`` (beyond which a bend of radius ``r`` has come back by ``2 r``) may not come
closer than the sum of their radii (a loop or a self-crossing).

References
----------
Dierckx, P. (1993). *Curve and Surface Fitting with Splines*. Oxford University Press.
Gasser, T., Sroka, L., Jennen-Steinmetz, C. (1986). Residual variance and residual pattern in
nonlinear regression. Biometrika 73(3), 625-633. doi:10.1093/biomet/73.3.625
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BSpline, make_splrep
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from ._vessel import Vessel

__all__ = ["RESIDUAL_FRACTION", "check_lumen_geometry", "estimate_noise", "measured_vessel", "radius_spline"]

#: Largest fit residual of a point, as a fraction of its lumen radius.
RESIDUAL_FRACTION = 0.5
_CHECK_STEP = 1e-4  # m: grid of the geometry checks (0.1 mm)
_LOWER = 0.7  # each retry lowers the smoothing by this factor
_RETRIES = 30
#: m: noise below this (1 um, far below any imaging's resolution; a file's 0.1 um rounding is
#: below it) is no noise: the points are interpolated.
NOISE_FLOOR = 1e-6


def estimate_noise(values: NDArray[np.float64]) -> float:
    """Standard deviation of the noise on samples of a smooth signal (per column), from their
    fourth differences (see the module); 0 with fewer than 9 samples.

    Parameters
    ----------
    values : ndarray, shape (n,) or (n, k)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = np.linspace(0, 1, 2001)
    >>> round(estimate_noise(np.sin(3 * x) + rng.normal(0, 0.01, x.size)), 3)
    0.01
    """
    v = np.asarray(values, dtype=np.float64)
    v = v.reshape(len(v), -1)
    if len(v) < 9:
        return 0.0
    d4 = np.diff(v, n=4, axis=0)
    mad = np.median(np.abs(d4 - np.median(d4, axis=0)), axis=0)
    return float(np.sqrt(np.mean((1.4826 * mad) ** 2 / 70.0)))


def measured_vessel(
    *, name: str, points: NDArray[np.float64], radii: NDArray[np.float64],
    runs: Sequence[tuple[str, int, int]] = (), source: str = "", description: str = "",
    smoothing: float | None = None,
) -> Vessel:
    """A vessel from measured points and radii, smoothed as its noise calls for (see the module).

    Parameters
    ----------
    name : str
    points : ndarray, shape (n, 3)
        m.
    radii : ndarray, shape (n,)
        m.
    runs : sequence of (name, first, last)
        Segment labels as runs of point indices (a run spans from its first point to the first
        point of the next run, or its own last point): they keep their points whatever the
        smoothing does to the arc length.
    smoothing : float, optional
        m: the points' RMS noise, as :class:`~._vessel.Vessel` takes it (the radii are then
        interpolated); None: estimated, residual bounded.

    Returns
    -------
    Vessel
        Its ``smoothing``, ``radius_smoothing`` and ``fit_residuals`` say what was done.
    """
    from ._vessel import VesselError

    def build(position: float, radius: float) -> Vessel:
        from ._vessel import Segment, Vessel

        plain = Vessel(name=name, points=points, radii=radii, smoothing=position, radius_smoothing=radius,
                       source=source, description=description)
        if not runs:
            return plain
        s = plain.s
        segments = [Segment(label, float(s[a]), float(s[b + 1] if b + 1 < len(s) else s[b]))
                    for label, a, b in runs]
        return Vessel(name=name, points=points, radii=radii, segments=tuple(g for g in segments if g.end > g.start),
                      smoothing=position, radius_smoothing=radius, source=source, description=description)

    if smoothing is not None:
        return build(smoothing, 0.0)
    sigma = estimate_noise(points)
    sigma_r = estimate_noise(radii)
    sigma = sigma if sigma >= NOISE_FLOOR else 0.0
    sigma_r = sigma_r if sigma_r >= NOISE_FLOOR else 0.0
    position = math.sqrt(3.0) * sigma
    error: VesselError | None = None
    for _ in range(_RETRIES):
        try:
            vessel = build(position, sigma_r)
        except VesselError as exc:
            error = exc  # too rough to be a lumen at this smoothing, or a bad fit: try less
        else:
            ratio = vessel.fit_residuals / vessel.radius(vessel.s)
            if float(np.max(ratio)) <= RESIDUAL_FRACTION:
                return vessel
        if position < 1e-7:
            break
        position *= _LOWER
    if error is not None:
        raise error
    return build(0.0, sigma_r)  # interpolating: the residual is nil


def radius_spline(vessel: Vessel) -> BSpline:
    """Cubic smoothing spline of the radii over arc length, RMS residual ``radius_smoothing``."""
    from ._vessel import VesselError

    s, r = vessel.s, vessel.radii
    try:
        with warnings.catch_warnings():  # FITPACK's iteration notes are not for users
            warnings.simplefilter("ignore", RuntimeWarning)
            spline = make_splrep(s, r, k=3, s=len(s) * vessel.radius_smoothing**2)
    except (ValueError, TypeError) as exc:  # FITPACK's own words never reach the user
        raise VesselError(f"vessel {vessel.name!r}: cannot fit a spline to the radii") from exc
    grid = np.linspace(0.0, vessel.length, max(len(s) * 4, 200))
    low = float(np.min(spline(grid)))
    if not low > 0:
        raise VesselError(f"vessel {vessel.name!r}: the smoothed lumen radius falls to {low * 1e3:.3g} mm; "
                          "the radii are too noisy or too small")
    return spline


def check_lumen_geometry(vessel: Vessel) -> None:
    """Refuse a lumen that overlaps itself (see the module); the message says where.

    Raises
    ------
    VesselError
    """
    from ._vessel import VesselError

    L = vessel.length
    n = max(int(math.ceil(L / _CHECK_STEP)), 50) + 1
    s = np.linspace(0.0, L, n)
    r = vessel.radius(s)
    t = vessel.tangent(s)
    # Curvature: the spline's, and the turning between grid tangents (a cusp's spline may
    # have a finite analytic curvature at a point of zero speed, but its tangent flips).
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", t[1:], t[:-1]), -1.0, 1.0)) / np.diff(s)
    kappa = np.maximum(vessel.curvature(s), np.concatenate([turn, turn[-1:]]))
    tight = np.flatnonzero(kappa * r >= 1.0)
    name = vessel.name
    if tight.size:
        i = int(tight[np.argmax(kappa[tight] * r[tight])])
        what = ("reverses on itself (a cusp)" if i < len(turn) and turn[i] * (s[1] - s[0]) > math.pi / 2
                else "bends tighter than its lumen radius")
        raise VesselError(
            f"vessel {name!r}: the centreline {what} at {s[i] * 1e3:.1f} mm from the ostium (bend radius "
            f"{1e3 / kappa[i]:.3g} mm, lumen radius {r[i] * 1e3:.3g} mm): the lumen would overlap itself there")
    p = vessel.position(s)
    pairs = cKDTree(p).query_pairs(2.0 * float(np.max(r)), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        gap = np.linalg.norm(p[i] - p[j], axis=1)
        overlap = (gap < r[i] + r[j]) & (np.abs(s[i] - s[j]) > math.pi * np.maximum(r[i], r[j]))
        if np.any(overlap):
            k = int(np.flatnonzero(overlap)[np.argmin(gap[overlap] - (r[i] + r[j])[overlap])])
            a, b = sorted((int(i[k]), int(j[k])))
            raise VesselError(
                f"vessel {name!r}: the lumen runs into itself: the centreline at {s[a] * 1e3:.1f} mm and at "
                f"{s[b] * 1e3:.1f} mm from the ostium is {gap[k] * 1e3:.3g} mm apart, less than the two lumen "
                f"radii ({(r[a] + r[b]) * 1e3:.3g} mm): a loop or a self-crossing")
