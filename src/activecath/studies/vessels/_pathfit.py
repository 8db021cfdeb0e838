"""Where the sections go: a piecewise-constant-curvature (PCC) fit of a vessel path.

A catheter of N constant-curvature sections, its base at the ostium along the vessel, whose
section ends leave each span along the vessel (section k bends by the centreline's turning angle
over its span, in the plane of the two end tangents) follows the vessel exactly at every section
end in direction, and approximately in position in between. How well depends on where the
section boundaries lie: a section that spans a sharp bend and a straight part cuts the corner.
:func:`fit_sections` chooses the boundaries that keep a ball of the disk radius on the PCC curve
farthest inside the lumen (max-min wall clearance), by coordinate descent over the boundaries on
a 0.25 mm grid from several starts (equal spans, and spans of equal total turning).

:func:`section_targets` turns the spans into per-section bend angles and directions in each
section's own start frame, with the frames carried from section to section without twist
(``rotation_from_bend``, the paper's (A.11)): what :class:`~activecath.models.base.BendTarget`
asks of a model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...design.geometry import rotation_from_bend
from ._vessel import Vessel

__all__ = ["SectionFit", "bends_from_tangents", "fit_sections", "pcc_points", "roll_about_tangent", "section_targets"]

_GRID = 2.5e-4  # m, breakpoint search step
_SWEEPS = 12


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionFit:
    """Section spans along the vessel and how far the PCC curve stays inside the lumen."""

    breaks: NDArray[np.float64]  # (N + 1,) arc lengths, m, 0 .. target
    clearance: float  # m, smallest wall clearance of a ball of the disk radius on the PCC curve

    @property
    def lengths(self) -> NDArray[np.float64]:
        return np.diff(self.breaks)


def pcc_points(vessel: Vessel, breaks: NDArray[np.float64], per_section: int = 24) -> NDArray[np.float64]:
    """Points of the tangent-matched PCC curve over ``breaks`` (vessel frame, m), (k, 3)."""
    T = vessel.tangent(breaks)
    P = vessel.position(breaks[0])
    out = [P[None, :]]
    for k in range(len(breaks) - 1):
        a, c = T[k], T[k + 1]
        length = breaks[k + 1] - breaks[k]
        theta = math.atan2(float(np.linalg.norm(np.cross(a, c))), float(a @ c))
        sigma = np.linspace(0.0, length, per_section + 1)[1:]
        if theta < 1e-9:
            seg = P + sigma[:, None] * a
        else:
            n = c - (a @ c) * a
            n /= np.linalg.norm(n)
            kappa = theta / length
            seg = P + ((1 - np.cos(kappa * sigma)) / kappa)[:, None] * n + (np.sin(kappa * sigma) / kappa)[:, None] * a
        out.append(seg)
        P = seg[-1]
    return np.concatenate(out)


def _clearance(vessel: Vessel, breaks: NDArray[np.float64], disk_radius: float) -> float:
    return float(np.min(vessel.wall_clearance(pcc_points(vessel, breaks), disk_radius)))


def fit_sections(
    vessel: Vessel, target: float, count: int, disk_radius: float, min_length: float
) -> SectionFit:
    """Boundaries of ``count`` sections over ``[0, target]`` that keep the PCC curve in the lumen.

    Parameters
    ----------
    vessel : Vessel
    target : float
        Arc length of the target (the catheter's tip), m.
    count : int
        Number of sections.
    disk_radius : float
        m; the clearance is that of a ball of this radius on the PCC curve.
    min_length : float
        Shortest section allowed, m.
    """
    if count * min_length > target:
        raise ValueError(f"{count} sections of at least {min_length * 1e3:.3g} mm do not fit in "
                         f"{target * 1e3:.4g} mm")
    starts = [np.linspace(0.0, target, count + 1)]
    if count > 1:
        s = np.linspace(0.0, target, 801)
        k = vessel.curvature(s)
        turning = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(s))])
        if turning[-1] > 0:
            starts.append(np.interp(np.linspace(0, turning[-1], count + 1), turning, s))
    best: SectionFit | None = None
    for start in starts:
        fit = _descend(vessel, _feasible(start, min_length, target), disk_radius, min_length)
        if best is None or fit.clearance > best.clearance:
            best = fit
    assert best is not None
    return best


def _feasible(breaks: NDArray[np.float64], min_length: float, target: float) -> NDArray[np.float64]:
    """Interior breaks on the search grid, pushed apart so that every section is at least ``min_length``."""
    b = breaks.copy()
    b[1:-1] = np.round(b[1:-1] / _GRID) * _GRID
    n = len(b) - 1
    for j in range(1, n):
        b[j] = min(max(b[j], math.ceil((b[j - 1] + min_length) / _GRID - 1e-9) * _GRID),
                   math.floor((target - (n - j) * min_length) / _GRID + 1e-9) * _GRID)
    return b


def _descend(vessel: Vessel, breaks: NDArray[np.float64], disk_radius: float, min_length: float) -> SectionFit:
    b = breaks.copy()
    best = _clearance(vessel, b, disk_radius)
    for _ in range(_SWEEPS):
        improved = False
        for j in range(1, len(b) - 1):
            lo, hi = b[j - 1] + min_length, b[j + 1] - min_length
            for x in np.arange(math.ceil(lo / _GRID - 1e-9), math.floor(hi / _GRID + 1e-9) + 1) * _GRID:
                trial = b.copy()
                trial[j] = x
                c = _clearance(vessel, trial, disk_radius)
                if c > best + 1e-12:
                    best, b, improved = c, trial, True
        if not improved:
            break
    return SectionFit(breaks=b, clearance=best)


def section_targets(
    vessel: Vessel, breaks: NDArray[np.float64], roll_to: tuple[int, float] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Bend angles and directions per section, and the catheter's base frame in the vessel.

    Parameters
    ----------
    vessel : Vessel
    breaks : ndarray, shape (N + 1,)
        Section boundaries, m.
    roll_to : (int, float), optional
        ``(k, angle)``: roll the catheter about the vessel's axis at the ostium so that section
        ``k`` bends toward ``angle`` (rad) in its frame, e.g. straight toward one of its wires.

    Returns
    -------
    angles, directions : ndarray, shape (N,)
        rad; directions in each section's start frame (twist-free transport).
    base_frame : ndarray, shape (3, 3)
        Columns (x, y, tangent) of the catheter's base frame in the vessel's frame.
    """
    T = vessel.tangent(breaks)
    F0 = vessel.frames(breaks[0])
    angles, directions = bends_from_tangents(T, F0)
    if roll_to is not None:
        k, angle = roll_to
        F0 = F0 @ roll_about_tangent(directions[k] - angle)
        angles, directions = bends_from_tangents(T, F0)
    return angles, directions, F0


def bends_from_tangents(
    tangents: NDArray[np.float64], base_frame: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bend angle and direction per section so that section ``k`` ends along ``tangents[k + 1]``.

    Parameters
    ----------
    tangents : ndarray, shape (N + 1, 3)
        Unit tangents of the path at the section boundaries (the first one is not used: the
        sections start along the base frame's z axis).
    base_frame : ndarray, shape (3, 3)
        Columns (x, y, tangent) of the first section's start frame.

    Returns
    -------
    angles, directions : ndarray, shape (N,)
        rad; each direction in its section's start frame, carried from section to section
        without twist (``rotation_from_bend``, the paper's (A.11)); directions in (-pi, pi],
        0 where a section is straight.
    """
    F = np.asarray(base_frame, dtype=np.float64)
    angles, directions = [], []
    for t in tangents[1:]:
        local = F.T @ t
        theta = math.atan2(math.hypot(local[0], local[1]), local[2])
        beta = math.atan2(local[1], local[0]) if theta > 1e-12 else 0.0
        angles.append(theta)
        directions.append(beta)
        F = F @ rotation_from_bend(theta, beta)
    a, b = np.array(angles), np.array(directions)
    return a, np.where(a > 1e-12, (b + math.pi) % (2 * math.pi) - math.pi, 0.0)


def roll_about_tangent(angle: float) -> NDArray[np.float64]:
    """``Rz(angle)``: a frame times this is the frame rolled by ``angle`` about its tangent."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
