"""Pull control of the large-deflection model in the shared strategy's terms
(:class:`.._strategy.Problem`).

Guess vector ``g``: every wire's tension (N). The Newton unknowns are the held (pull-controlled)
wires' tensions; each one's residual is its pull mismatch ``shortening + c t - D`` (A.30-A.33
plus the wire's stretch) times ``pull_scale``, N. The slack wires are decided by the
strategy's complementarity Newton (``slack_rule = "complementarity"``): the forward map is a
brentq per bar, its Jacobian forward differences, and an active set of taut wires can cycle
when antagonistic wires are pulled together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._strategy import Problem
from ._elastica import EquivalentBar, _Unbracketable
from ._mechanics import Mechanics

__all__ = ["Evaluation", "PullProblem"]


@dataclass(frozen=True, slots=True)
class Evaluation:
    """One forward map: the bars and every wire's shortening, or why there are none."""

    bars: tuple[EquivalentBar, ...] | None
    shortening: NDArray[np.float64] | None
    tensions: NDArray[np.float64]
    message: str = ""


class PullProblem(Problem):
    """The pulls ``D`` of the held wires met by their tensions (the rest given).

    Parameters
    ----------
    mechanics : Mechanics
        The forward map.
    tensions : ndarray (n_w,)
        Given tensions of the tension-controlled wires (N), 0 elsewhere.
    held : ndarray of bool (n_w,)
        Pull-controlled wires.
    pulls : ndarray (n_w,)
        Commanded pull of each held wire (m).
    compliance : ndarray (n_w,)
        Wire stretch per tension (m/N).
    length_per_stiffness : ndarray (n_w,)
        ``r^2 L / EI + c`` (m/N): a wire's linear-beam pull per tension, whose inverse is
        ``pull_scale``.
    tolerance : float
        Pull tolerance (m); the residual's is this times the smallest ``pull_scale``.
    max_iterations : int
    """

    slack_rule = "complementarity"

    def __init__(self, mechanics: Mechanics, tensions, held, pulls, compliance, length_per_stiffness,
                 tolerance: float, max_iterations: int) -> None:
        self.mechanics = mechanics
        self.given = np.asarray(tensions, dtype=np.float64)
        self.held = np.asarray(held, dtype=bool)
        self.pulls = np.where(self.held, pulls, 0.0)
        self.compliance = np.asarray(compliance, dtype=np.float64)
        self.pull_scale = 1.0 / np.asarray(length_per_stiffness, dtype=np.float64)
        self.tolerance = float(tolerance * np.min(self.pull_scale[self.held]))
        self.max_iterations = int(max_iterations)

    # --- vectors ---------------------------------------------------------------------------
    def cold_guess(self, scale: float) -> NDArray[np.float64]:
        return np.where(self.held, 0.0, self.given * scale)

    def pack(self, g, taut):
        return np.array(g[taut], dtype=np.float64)

    def unpack(self, x, taut, g, aux):
        out = np.array(g, dtype=np.float64)
        out[self.held & ~taut] = 0.0
        out[taut] = x
        return out

    def tension_slots(self, taut):
        return np.arange(int(np.count_nonzero(taut)))

    def set_tensions(self, g, wires, values):
        out = np.array(g, dtype=np.float64)
        out[wires] = values[wires]
        return out

    def tensions(self, g, taut, scale):
        t = np.where(self.held, 0.0, self.given * scale)
        t[taut] = g[taut]
        return t

    # --- physics ------------------------------------------------------------------------------
    def _map(self, x, taut, scale) -> Evaluation:
        t = np.where(self.held, 0.0, self.given * scale)
        t[taut] = x
        try:
            bars = self.mechanics.forward(t)
        except _Unbracketable as exc:
            return Evaluation(None, None, t, str(exc))
        return Evaluation(bars, self.mechanics.shortening(bars), t)

    def _gap(self, ev: Evaluation, taut, scale):
        """Excess length ``shortening + c t - D`` of the taut wires, m."""
        return ev.shortening[taut] + self.compliance[taut] * ev.tensions[taut] - self.pulls[taut] * scale

    def evaluate(self, x, g, taut, scale, want_jacobian):
        ev = self._map(x, taut, scale)
        if ev.bars is None:
            return np.full(len(x), np.nan), None, ev
        r = self.pull_scale[taut] * self._gap(ev, taut, scale)
        return r, (self.jacobian_at(x, g, taut, scale, ev) if want_jacobian else None), ev

    def jacobian_at(self, x, g, taut, scale, aux):
        """Forward differences of the forward map about the evaluated point (one brentq per bar
        and column), backward where a forward step passes the load limit."""
        if aux.bars is None:
            return None
        n = len(x)
        gap = self._gap(aux, taut, scale)
        ks = self.pull_scale[taut]
        J = np.empty((n, n))
        for j in range(n):
            h = 1e-7 * max(float(x[j]), 1e-2)
            xp = x.copy()
            xp[j] += h
            evp = self._map(xp, taut, scale)
            if evp.bars is None:  # at the load limit: difference backward instead
                xp[j] = max(x[j] - h, 0.0)
                h = xp[j] - x[j]
                if h == 0.0:
                    return None
                evp = self._map(xp, taut, scale)
                if evp.bars is None:
                    return None
            J[:, j] = ks * (self._gap(evp, taut, scale) - gap) / h
        return J

    def cost(self, want_jacobian: bool, unknowns: int) -> float:
        return 1.0 + (unknowns if want_jacobian else 0.0)

    def pull_miss(self, aux: Evaluation, g, scale):
        if aux.bars is None:
            return np.zeros_like(self.pulls)
        achieved = aux.shortening + self.compliance * aux.tensions
        return np.where(self.held, self.pulls * scale - achieved, 0.0)
