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

The lumen's own checks (a lumen that overlaps itself) are :mod:`._lumen`'s.

References
----------
Dierckx, P. (1993). *Curve and Surface Fitting with Splines*. Oxford University Press.
Gasser, T., Sroka, L., Jennen-Steinmetz, C. (1986). Residual variance and residual pattern in
nonlinear regression. Biometrika 73(3), 625-633. doi:10.1093/biomet/73.3.625
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ._vessel import Vessel

__all__ = ["RESIDUAL_FRACTION", "estimate_noise", "measured_vessel"]

#: Largest fit residual of a point, as a fraction of its lumen radius.
RESIDUAL_FRACTION = 0.5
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
    from ._errors import VesselError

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
