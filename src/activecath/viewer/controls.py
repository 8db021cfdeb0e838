"""Slider ranges from a design, and the text of the live readout.

Kept apart from the server so that both are plain functions that tests can check by number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..design.catheter import Catheter
from ..design.units import DEG, MM, MS, NMM
from ..models.base import Shape

__all__ = ["ControlRanges", "control_ranges", "nice_ceiling", "readout_markdown", "tension_step"]

#: Bend the tension and pull sliders reach at their top for a wire pulled alone (linear beam law).
FULL_SCALE_BEND = 90.0 * DEG


def nice_ceiling(x: float) -> float:
    """The smallest of 1, 2, 5 x 10^k that is >= ``x`` (slider ends people can read).

    Examples
    --------
    >>> nice_ceiling(15.99), nice_ceiling(3.1e-3), nice_ceiling(50.0)
    (20.0, 0.005, 50.0)
    """
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"slider range must be a finite number > 0, got {x!r}")
    exponent = math.floor(math.log10(x))
    for step in (1.0, 2.0, 5.0, 10.0):
        value = step * 10.0**exponent
        if value >= x * (1 - 1e-12):
            return value
    return 10.0 ** (exponent + 1)  # pragma: no cover (the loop ends at 10)


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlRanges:
    """Upper ends of the sliders, SI (lower ends: 0 for tensions, minus the upper end otherwise).

    A negative pull lets the wire out: the wires on the outside of a bend need that to stay
    at zero tension.

    Attributes
    ----------
    tension : ndarray, shape (n_wires,)
        N: the default maximum tension of :func:`activecath.kinematics.ik.default_max_tensions` (the
        wire's ``max_tension`` where the design gives one, else the tension that alone bends
        the catheter by 180 deg), up to the next multiple of :func:`tension_step`, so that the
        slider reaches every tension ``ik`` may use.
    pull : ndarray, shape (n_wires,)
        m: the geometric pull of that bend (routing radius x angle) plus the wire's stretch at
        the top tension.
    tip_force : float
        N: the force at the tip whose moment at the base bends a cantilever of the flexible
        length by :data:`FULL_SCALE_BEND` (EI theta / L^2).
    tip_moment : float
        N·m: EI theta / L for the same bend.
    """

    tension: NDArray[np.float64]
    pull: NDArray[np.float64]
    tip_force: float
    tip_moment: float


def control_ranges(catheter: Catheter) -> ControlRanges:
    """Slider ranges for ``catheter`` (see :class:`ControlRanges`)."""
    from ..kinematics.ik import default_max_tensions

    top = default_max_tensions(catheter)  # the one definition of a wire's default maximum
    step = np.array([tension_step(t) for t in top])
    given = np.array([w.max_tension is not None for w in catheter.wires])
    # the 180 deg tension up to the next step; a design's max_tension_n exactly (never above it:
    # ik refuses a bound above it, and the viewer's tip gizmo passes this one)
    tension = np.where(given, top, step * np.ceil(top / step * (1 - 1e-12)))
    pull_raw = catheter.wire_radii * FULL_SCALE_BEND + catheter.wire_compliances * tension
    pull = np.array([nice_ceiling(p / MM) * MM for p in pull_raw])
    ei = catheter.backbone.bending_stiffness
    length = catheter.flexible_length
    moment = nice_ceiling(ei * FULL_SCALE_BEND / length / NMM) * NMM
    force = nice_ceiling(ei * FULL_SCALE_BEND / length**2)
    return ControlRanges(tension=tension, pull=pull, tip_force=force, tip_moment=moment)


def tension_step(top: float) -> float:
    """The tension slider's step for a slider up to ``top``: a power of ten, 100 to 1000 steps.

    Examples
    --------
    >>> tension_step(31.98), tension_step(125.0)
    (0.1, 1.0)
    """
    return 10.0 ** math.floor(math.log10(top / 100.0))


def _vec(values, scale: float, digits: int = 3) -> str:
    return ", ".join(f"{v / scale:.{digits}f}" for v in np.asarray(values, dtype=np.float64))


def readout_markdown(shape: Shape, status: str = "", note: str = "") -> str:
    """The live readout: tip pose, bend per section, tensions, pulls, solve time, warnings.

    Parameters
    ----------
    shape : Shape
        The shape on screen.
    status : str
        Why the shape on screen is not the one asked for (a failed solve's reason), or ''.
    note : str
        What was changed in what was asked for (a typed value brought into a slider's range), or ''.
    """
    info = shape.info
    theta, beta = shape.tip_bend
    state = "converged" if info.converged else "NOT converged"
    lines = [
        f"**{shape.model}**: {state}, {info.solve_time / MS:.2f} ms",
        "",
        f"tip (mm): {_vec(shape.tip_position, MM)}",
        "",
        f"tip bend: {theta / DEG:.2f} deg toward {beta / DEG:.1f} deg",
        "",
        "bend per section (deg): " + ", ".join(
            f"{a / DEG:.2f}@{b / DEG:.0f}"
            for a, b in zip(shape.bending_angles, shape.bending_directions, strict=True)),
        "",
        f"tensions (N): {_vec(shape.wire_tensions, 1.0)}",
        "",
        f"pulls (mm): {_vec(shape.wire_displacements, MM)}",
        "",
        f"max strain: {100 * shape.max_strain:.4f} %",  # as the CLI prints it (the value is a fraction)
    ]
    if info.warnings:
        lines += ["", "warnings: " + "; ".join(info.warnings)]
    if note:
        lines += ["", f"**note**: {note}"]
    if status:
        lines += ["", f"**last solve failed**: {status} (showing the last good shape)"]
    return "\n".join(lines)
