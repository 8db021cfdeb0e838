"""Driving one wire of a model until the tip has turned by a target angle, along a verified path
(the method of :mod:`.compare`, whose docstring explains why: a root find from zero can land on
a coiled shape whose tip reads the target angle)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..design.units import DEG
from ..kinematics.inverse import PathPoint, path_start, walk_to_tip_angle
from ..models.base import BendTarget, ConvergenceError, Model, Shape

__all__ = ["DriveResult", "Method", "drive_to_tip_angle"]

Method = Literal["auto", "inverse", "search"]


@dataclass(frozen=True, slots=True, kw_only=True)
class DriveResult:
    """A model driven to a tip angle: the final shape and how it was found.

    Attributes
    ----------
    shape : Shape
        Forward solution at the found actuation.
    method : str
        ``"inverse"`` or ``"tension search"``.
    residual : float
        ``|tip angle - target|``, rad.
    converged : bool
        The final forward solve converged and ``residual <= tolerance``.
    forward_solves : int
        Forward solves spent (the inverse's own work not counted).
    note : str
        Why a fallback was taken, or why it did not converge.
    """

    shape: Shape
    method: str
    residual: float
    converged: bool
    forward_solves: int
    note: str = ""


def _has_inverse(model: Model) -> bool:
    return type(model).inverse_bend is not Model.inverse_bend


def drive_to_tip_angle(
    model: Model,
    wire: int,
    angle: float,
    *,
    method: Method = "auto",
    angle_tolerance: float = 1e-5,
    initial_guess: Shape | None = None,
) -> DriveResult:
    """Drive ``model`` so that its tip bends by ``angle`` toward wire ``wire``.

    Parameters
    ----------
    model : Model
    wire : int
        0-based wire index; the bend direction is that wire's angle.
    angle : float
        Target tip bending angle (tip relative to base), rad, >= 0 and < pi.
    method : {"auto", "inverse", "search"}
        See the module docstring. ``"inverse"`` refuses models without one.
    angle_tolerance : float
        Allowed ``|tip angle - target|``, rad.
    initial_guess : Shape, optional
        The previous (smaller) angle's converged solution: the continuation starts there and
        the answer may need no less tension. Default: start from the straight catheter.

    Returns
    -------
    DriveResult
        ``converged`` only for a verified answer (see the module docstring); a shape at the
        target that misses a check comes back flagged, with the reason in ``note``.

    Raises
    ------
    ValueError
        Bad wire index or angle, or ``method="inverse"`` for a model without an inverse.
    ConvergenceError
        The model cannot be walked to the target (the message says how far it got and why):
        there is no shape at the target to report.
    """
    cat = model.catheter
    if not 0 <= wire < cat.wire_count:
        raise ValueError(f"wire must be 1..{cat.wire_count}, got {wire + 1}")
    if not (math.isfinite(angle) and 0.0 <= angle < math.pi):
        raise ValueError(f"angle must be >= 0 and < 180 deg, got {angle / DEG:g} deg")
    if method not in ("auto", "inverse", "search"):
        raise ValueError(f"method must be 'auto', 'inverse' or 'search', got {method!r}")
    start = path_start(wire, initial_guess, angle)
    note = ""
    if method in ("auto", "inverse"):
        if not _has_inverse(model):
            if method == "inverse":
                raise ValueError(f"model {model.name!r} has no inverse; use method='search'")
        else:
            try:
                result = _drive_by_inverse(model, wire, angle, angle_tolerance, start)
            except NotImplementedError as exc:
                if method == "inverse":
                    raise ValueError(f"model {model.name!r}: {exc}") from exc
                note = f"inverse not used ({exc}); searched instead"
            else:
                if result.converged or method == "inverse":
                    return result
                note = f"inverse rejected ({result.note}); searched instead"
    try:
        walk = walk_to_tip_angle(model, wire, angle, tolerance=angle_tolerance, start=start)
    except ConvergenceError as exc:
        if note:
            raise ConvergenceError(f"{note}; {exc}") from None
        raise
    return DriveResult(shape=walk.shape, method="tension search", residual=walk.residual,
                       converged=walk.converged, forward_solves=walk.forward_solves,
                       note="; ".join(n for n in (note, walk.note) if n))


def _drive_by_inverse(model: Model, wire: int, angle: float, tol: float, start: PathPoint) -> DriveResult:
    direction = float(model.catheter.wire_angles[wire])
    solution = model.inverse_bend([BendTarget(angle=angle, direction=direction, section=None)])
    others = np.delete(solution.tensions, wire)
    if np.any(others > 1e-9 * max(float(np.max(solution.tensions)), 1e-300)):
        # E.g. a multi-section design: the inverse bends every section with the distal wires,
        # which is not the study's experiment (only the chosen wire is pulled).
        pulled = ", ".join(str(i + 1) for i in np.flatnonzero(solution.tensions > 0))
        raise NotImplementedError(f"the inverse pulls wire(s) {pulled}, not wire {wire + 1} alone")
    # The inverse's own check may use another control; verify with a tension-driven forward
    # solve, as the search does, so both procedures are checked the same way.
    shape = model.solve(solution.tension_actuation(), initial_guess=start.shape, on_failure="flag")
    residual = abs(shape.tip_bend[0] - angle)
    tension = float(shape.wire_tensions[wire])
    problems = []
    if not solution.success:
        problems.append(f"inverse reports failure: {solution.reason}")
    if not shape.info.converged:
        problems.append(f"forward solve not converged: {shape.info.message}")
    if residual > tol:
        problems.append(f"tip angle off by {residual / DEG:.3g} deg")
    if tension < start.tension * (1.0 - 1e-9):
        problems.append(f"{tension:.4g} N is less than the {start.tension:.4g} N of the smaller angle "
                        f"{start.angle / DEG:.4g} deg (not on the monotonic path)")
    return DriveResult(shape=shape, method="inverse", residual=residual, converged=not problems,
                       forward_solves=1, note="; ".join(problems))
