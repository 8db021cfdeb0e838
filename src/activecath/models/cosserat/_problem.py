"""The Cosserat shooting problem in the shared strategy's terms (:class:`.._strategy.Problem`).

One load case (an :class:`~..base.Actuation` and its per-wire control) at one resolution level.

Guess vector ``g`` (design wire order): ``g[0:3]`` the total moment m(s0) at the base plate's
upper face (N·m), ``g[3:]`` every wire's tension (N). The Newton unknowns for a set of taut
pull-controlled wires are ``(m(s0), tau of those wires)``; tension-controlled wires keep their
commanded tension times the load scale, slack held wires carry none.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .. import _rod_kernels as RK
from .._strategy import Problem
from . import _kernels as K

if TYPE_CHECKING:  # pragma: no cover
    from ._constants import CosseratConstants

__all__ = ["CosseratProblem", "Evaluation"]


@dataclass(slots=True)
class Evaluation:
    """What one shooting pass leaves: end state, wire path lengths (design order), samples."""

    y: NDArray[np.float64]
    lengths: NDArray[np.float64]
    samples: NDArray[np.float64]


class CosseratProblem(Problem):
    """One load case at one level; it reads the model's frozen :class:`CosseratConstants`."""

    def __init__(self, constants: CosseratConstants, actuation, control, level: int, max_level: int,
                 nominal_steps: int, span_factor=None) -> None:
        self.c = constants
        self.actuation = actuation
        self.control = control
        self.level = level
        self.max_level = max_level
        self.nominal_steps = nominal_steps
        self.tolerance = constants.tolerance
        self.max_iterations = constants.max_iterations
        self.held = control.displaced.copy()
        self.pull_scale = constants.pull_scale
        # the design's wire compliances, or this solve's (Actuation.wire_compliances)
        self.compliance = constants.compliance if actuation.wire_compliances is None else actuation.wire_compliances
        self.span_factor = constants.span_factors(actuation) if span_factor is None else span_factor
        self.plan = constants.plan(level)
        self._args_key = None
        self._args = None
        self._cold_tau = None

    # --- levels ------------------------------------------------------------------------------
    def at_level(self, level: int) -> CosseratProblem:
        if level == self.level:
            return self
        other = CosseratProblem(self.c, self.actuation, self.control, level, self.max_level, self.nominal_steps,
                                span_factor=self.span_factor)
        other._cold_tau = self._cold_tau
        return other

    def cost(self, want_jacobian: bool, unknowns: int) -> float:
        # one unit = one pass at the nominal level; each sensitivity column costs ~1/3 pass
        ratio = self.plan.steps_total / max(self.nominal_steps, 1)
        return ratio * (1.0 + (unknowns / 3.0 if want_jacobian else 0.0))

    # --- vectors ------------------------------------------------------------------------------
    def cold_guess(self, scale: float) -> NDArray[np.float64]:
        g = np.empty(3 + self.c.catheter.wire_count)
        g[:3] = self.c.straight_moment(self.actuation, scale)
        if self._cold_tau is None:
            self._cold_tau = self.c.cold_tensions(self.control)
        g[3:] = self._cold_tau * scale
        held_taut = self.held & ~(g[3:] > 0)
        g[3:][held_taut] = 1e-3 * max(scale, 1e-3)
        return g

    def pack(self, g, taut):
        return np.concatenate([g[:3], g[3:][taut]])

    def unpack(self, x, taut, g, aux):
        out = g.copy()
        out[:3] = x[:3]
        out[3:][taut] = x[3:]
        out[3:][self.held & ~taut] = 0.0
        return out

    def set_tensions(self, g, wires, values):
        out = g.copy()
        out[3:][wires] = values[wires]
        return out

    def tensions(self, g, taut, scale):
        c = self.control
        tau = np.where(c.tensioned, c.value * scale, 0.0)
        tau[taut] = g[3:][taut]
        return tau

    # --- physics --------------------------------------------------------------------------------
    def _arguments(self, taut, scale):
        key = (taut.tobytes(), scale)
        if key != self._args_key:
            m = self.c
            lay = m.layout
            c = self.control
            unknown_design = np.flatnonzero(taut)
            f, point, y0 = m.loads(self.actuation, scale)
            tensions = np.where(c.tensioned, c.value * scale, 0.0)
            self._args = (
                np.ascontiguousarray(tensions[lay.order]),
                lay.position[unknown_design].astype(np.int64), y0, point, f,
                self.actuation.tip_moment * scale,
                c.value[unknown_design] * scale,
                self.compliance[unknown_design],
                m.straight[unknown_design] - lay.s0,
                m.pull_scale[unknown_design],
            )
            self._args_key = key
        return self._args

    def evaluate(self, x, g, taut, scale, want_jacobian):
        m = self.c
        lay, plan = m.layout, self.plan
        tensions, unknown, y0, point, f, m_tip, target, comp, straight, ks = self._arguments(taut, scale)
        samples = np.empty((plan.rows, RK.STATE_SIZE))
        r, J, y, lengths_sorted = K.residual(
            x, tensions, unknown, y0, (lay.span_len, lay.span_rigid, lay.span_nw, m.kse, m.kbt, lay.offsets),
            (plan.span_steps, plan.span_row), (point, f), want_jacobian, samples, m_tip, m.catheter.length,
            (target, comp, straight, ks), self.span_factor,
        )
        lengths = lengths_sorted[lay.position]
        return r, (J if want_jacobian else None), Evaluation(y=y, lengths=lengths, samples=samples)

    def path_lengths(self, aux: Evaluation) -> NDArray[np.float64]:
        """Wire path lengths inside the catheter, m (the base plate piece included)."""
        return aux.lengths + self.c.layout.s0

    def pull_miss(self, aux, g, scale):
        m = self.c
        shortening = m.straight - self.path_lengths(aux)
        tau = np.where(self.held, g[3:], 0.0)
        return np.where(self.held, self.control.value * scale - (shortening + self.compliance * tau), 0.0)

    def tip_pose(self, aux):
        return aux.y[0:3].copy(), aux.y[3:12].reshape(3, 3).copy()
