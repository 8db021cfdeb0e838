"""The lumen around a centreline: its radius as a smooth function of arc length, and whether it
is a possible lumen.

The lumen as a tube (:func:`check_lumen_geometry`)
--------------------------------------------------
The lumen is the tube of the local radius around the centreline. It is a possible lumen only
if it does not overlap itself: the centreline may nowhere bend tighter than its lumen radius
(``kappa r < 1``; a cusp or reversal bends infinitely tight), and two places farther apart along
it than ``pi r`` (beyond which a bend of radius ``r`` has come back by ``2 r``) may not come
closer than the sum of their radii (a loop or a self-crossing).
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import BSpline, make_splrep
from scipy.spatial import cKDTree

from ._errors import VesselError

if TYPE_CHECKING:
    from ._vessel import Vessel

__all__ = ["check_lumen_geometry", "radius_spline"]

_CHECK_STEP = 1e-4  # m: grid of the geometry checks (0.1 mm)


def radius_spline(vessel: Vessel) -> BSpline:
    """Cubic smoothing spline of the radii over arc length, RMS residual ``radius_smoothing``."""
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
