"""The cosserat model's constants as a solve reads them: one frozen object built by the model
(the layout, stiffnesses, wire data, the integration plans) with the functions of it that a
problem needs (loads, the straight catheter's base moment, the cold start's tensions), so that
:class:`._problem.CosseratProblem` reads no private part of the model."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ..actuation import Actuation, WireControl
from ._plan import Layout, Plan, make_plan

__all__ = ["CosseratConstants"]


@dataclass(frozen=True, slots=True, eq=False)
class CosseratConstants:
    """What every cosserat solve of one model reads (SI, read only). ``plans`` caches the
    integration plan of each resolution level as it is first asked for."""

    catheter: Catheter
    layout: Layout
    kse: NDArray[np.float64]  # shear, shear, axial stiffness (N)
    kbt: NDArray[np.float64]  # bending, bending, torsional stiffness (N m^2)
    straight: NDArray[np.float64]  # straight wire lengths inside, m (design order)
    compliance: NDArray[np.float64]  # m/N (design order)
    pull_scale: NDArray[np.float64]  # N/m: the pull residual's scale
    y_base: NDArray[np.float64]  # the state at the base plate's upper face, unloaded
    zero3: NDArray[np.float64]
    zero_points: NDArray[np.float64]
    tolerance: float
    max_iterations: int
    plans: dict[int, Plan] = field(default_factory=dict)

    def span_factors(self, actuation: Actuation) -> NDArray[np.float64]:
        """Per-span tension factors of the wires (sorted order, ``Layout.order``) for the
        actuation's wire friction, shape (n_spans, n_wires); (0, n_wires) without friction.
        Each span takes the factor at its midpoint (spans are the gaps between disks)."""
        fr = actuation.wire_friction
        lay = self.layout
        if fr is None:
            return np.zeros((0, self.catheter.wire_count))
        mid = lay.span_start + 0.5 * lay.span_len
        return np.ascontiguousarray(fr.factors(mid)[:, lay.order])

    def plan(self, level: int) -> Plan:
        """The integration plan at resolution ``level`` (built once, then shared)."""
        plan = self.plans.get(level)
        if plan is None:
            plan = self.plans.setdefault(level, make_plan(self.layout, level))
        return plan

    def loads(self, actuation: Actuation, scale: float = 1.0):
        """(f per length, point forces per span end, y_start) for scaled loads.

        Loads are linear in ``scale``; without gravity the distributed and point loads are the
        model's shared zero arrays (read-only for callers)."""
        lay = self.layout
        g = actuation.gravity
        y = self.y_base.copy()
        F = actuation.tip_force
        if g is None:
            y[12] = F[0] * scale
            y[13] = F[1] * scale
            y[14] = F[2] * scale
            return self.zero3, self.zero_points, y
        f = self.catheter.backbone.mass_per_length * g * scale
        point = lay.disk_mass[:, None] * g[None, :] * scale
        y[12:15] = F * scale + f * (self.catheter.length - lay.s0) + point.sum(axis=0)
        return f, point, y

    def straight_moment(self, actuation: Actuation, scale: float) -> NDArray[np.float64]:
        """Base moment from the moment balance of the straight catheter (levers along z):
        M + e_z x (L F + L^2 f / 2 + sum lever_j P_j), with e_z x v = (-v_y, v_x, 0)."""
        lay = self.layout
        L = self.catheter.length - lay.s0
        F = actuation.tip_force
        v = L * F
        if actuation.gravity is not None:
            f, point, _ = self.loads(actuation, 1.0)
            v = v + 0.5 * L**2 * f + (lay.disk_lever[:, None] * point).sum(axis=0)
        M = actuation.tip_moment
        return np.array([M[0] - v[1], M[1] + v[0], M[2]]) * scale

    def cold_tensions(self, control: WireControl) -> NDArray[np.float64]:
        """Tensions of the constant-curvature solution (a first guess for pull control)."""
        if not np.any(control.displaced):
            return np.where(control.tensioned, control.value, 0.0)
        from ..constant_curvature import ConstantCurvatureModel

        cc = ConstantCurvatureModel(self.catheter)
        result = cc.solve_batch(displacements=np.where(control.displaced, control.value, np.nan)[None],
                                tensions=np.where(control.tensioned, control.value, np.nan)[None])
        t = np.asarray(result.tensions[0], dtype=float)
        return np.where(np.isfinite(t), t, 0.0)
