"""Task-space derivatives of any model: the tip pose's Jacobian and compliance.

``jacobian`` (6, n_wires): rows 0-2 the derivative of the tip position (m per N with respect
to tensions, m per m with respect to pulls), rows 3-5 the derivative of the tip rotation as a
base-frame rotation vector: ``R(x + dx) ~= exp([J_rot dx]x) R(x)``. ``compliance`` (6, 6):
the same rows with respect to a tip force (N, base frame, columns 0-2) and a tip moment (N·m,
columns 3-5). ``at = s`` replaces the tip by the backbone pose at arc length s.

This module is the generic fallback: central differences of warm-started solves (each
neighbour solved from the solution itself, so the difference quotient carries the solver's
tolerance, not its path). Models with an exact derivative (the shooting models' forward
sensitivities, the closed form of the constant-curvature model) override
``Model.jacobian``/``Model.compliance``; each model's docstring says which it uses.

Conventions at the edge of the actuator space
---------------------------------------------
- With respect to tensions: a wire at zero tension is differenced one-sidedly (pulling), since
  a wire cannot push.
- With respect to pulls: every taut wire is held at its current pull; a slack wire's column is
  zero (pulling it a little does not move the tip until it is taut).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ._gate import discrete_turning
from .errors import ConvergenceError, ModelInputError

if TYPE_CHECKING:  # pragma: no cover
    from .actuation import Actuation
    from .model import Model
    from .shape import Shape

__all__ = ["finite_difference_compliance", "finite_difference_jacobian", "pose_at", "rotation_delta"]


def rotation_delta(Ra: NDArray[np.float64], Rb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Base-frame rotation vector phi with ``Rb = exp([phi]x) Ra`` (exact for any angle < pi)."""
    # discrete_turning gives rotvec(A^T B) for frames A, B; A = Rb^T, B = Ra^T gives rotvec(Rb Ra^T)
    return discrete_turning(np.stack([Rb.T, Ra.T]))[0]


def pose_at(shape: Shape, at: float | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The tip pose, or the backbone pose at arc length ``at`` (m)."""
    if at is None:
        return shape.tip_position, shape.tip_rotation
    from ..design.routing import poses_at

    L = shape.catheter.length
    if not (math.isfinite(at) and 0.0 <= at <= L):
        raise ModelInputError(f"at = {at!r} m must be an arc length in [0, {L:g}] m")
    p, R = poses_at(np.array([at]), shape.s, shape.positions, shape.rotations)
    return p[0], R[0]


def _scales(model: Model) -> tuple[float, float, float]:
    """Natural tension, force and moment scales of the catheter: EI/(r L), EI/L^2, EI/L."""
    cat = model.catheter
    EI, L = cat.backbone.bending_stiffness, cat.length
    r = float(np.mean(cat.wire_radii))
    return EI / (r * L), EI / L**2, EI / L


def _solved(model: Model, actuation: Actuation, shape: Shape | None) -> Shape:
    if shape is None:
        shape = model.solve(actuation)
    if not shape.info.converged:
        raise ConvergenceError(f"model {model.name!r}: no derivative at a point that did not converge: "
                               f"{shape.info.message}", shape)
    return shape


def _difference(model, shape, base_act, make, h, one_sided, at) -> NDArray[np.float64]:
    """Column of d(pose)/d(parameter): central (or forward) difference of two warm solves."""
    p0, R0 = pose_at(shape, at)
    if one_sided:
        plus = model.solve(make(+h), initial_guess=shape)
        pp, Rp = pose_at(plus, at)
        return np.concatenate([(pp - p0) / h, rotation_delta(R0, Rp) / h])
    plus = model.solve(make(+h), initial_guess=shape)
    minus = model.solve(make(-h), initial_guess=shape)
    pp, Rp = pose_at(plus, at)
    pm, Rm = pose_at(minus, at)
    return np.concatenate([(pp - pm) / (2 * h), rotation_delta(Rm, Rp) / (2 * h)])


def finite_difference_jacobian(model: Model, actuation: Actuation, wrt: str = "tensions", *,
                               at: float | None = None, shape: Shape | None = None,
                               relative_step: float = 1e-4) -> NDArray[np.float64]:
    """(6, n_wires) Jacobian by differences of warm-started solves (see the module docstring)."""
    from dataclasses import replace

    if wrt not in ("tensions", "displacements"):
        raise ModelInputError(f"model {model.name!r}: wrt must be 'tensions' or 'displacements', got {wrt!r}")
    shape = _solved(model, actuation, shape)
    cat = model.catheter
    n = cat.wire_count
    J = np.zeros((6, n))
    tension_scale, _, _ = _scales(model)
    if wrt == "tensions":
        base = np.asarray(shape.wire_tensions, dtype=float).copy()
        act = replace(actuation, tensions=base, displacements=None)
        for i in range(n):
            h = relative_step * max(tension_scale, abs(base[i]))

            def make(d, i=i):
                t = base.copy()
                t[i] = max(t[i] + d, 0.0)
                return replace(act, tensions=t)

            J[:, i] = _difference(model, shape, act, make, h, base[i] < h, at)
        return J
    taut = ~np.asarray(shape.wire_slack) & (np.asarray(shape.wire_tensions) > 0)
    pulls = np.where(taut, shape.wire_displacements, np.nan)
    act = replace(actuation, displacements=pulls, tensions=np.where(taut, np.nan, 0.0))
    length_scale = relative_step * cat.length * 1e-2
    for i in np.flatnonzero(taut):
        def make(d, i=i):
            p = pulls.copy()
            p[i] += d
            return replace(act, displacements=p)

        J[:, i] = _difference(model, shape, act, make, length_scale, False, at)
    return J


def finite_difference_compliance(model: Model, actuation: Actuation, *, at: float | None = None,
                                 shape: Shape | None = None, relative_step: float = 1e-4) -> NDArray[np.float64]:
    """(6, 6) compliance by differences of warm-started solves (see the module docstring)."""
    from dataclasses import replace

    shape = _solved(model, actuation, shape)
    _, force_scale, moment_scale = _scales(model)
    C = np.zeros((6, 6))
    for j in range(6):
        h = relative_step * (force_scale if j < 3 else moment_scale)

        def make(d, j=j):
            F = actuation.tip_force.copy()
            M = actuation.tip_moment.copy()
            (F if j < 3 else M)[j % 3] += d
            return replace(actuation, tip_force=F, tip_moment=M)

        C[:, j] = _difference(model, shape, actuation, make, h, False, at)
    return C
