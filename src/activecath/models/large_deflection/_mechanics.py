"""The forward map of the large-deflection model: wire tensions -> one equivalent bar per section
(eq. 1 / A.1-A.16 through :func:`._elastica.bend_from_load`) and each wire's path shortening
(A.30-A.33). The model (shapes, inverse) and the pull-control problem both use it; neither
reaches into the other."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._elastica import EquivalentBar, _max_load_k, _paper_factor, _Unbracketable, bend_from_load

__all__ = ["Mechanics", "Section"]


@dataclass(frozen=True, slots=True)
class Section:
    """Static data of one section: its bar length, unit count, wires through it."""

    bar_length: float
    units: int
    wires: NDArray[np.int64]  # wires passing through (or ending in) the section
    own: NDArray[np.int64]  # wires ending in the section
    angles: NDArray[np.float64]  # of ``wires``
    radii: NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Mechanics:
    """Sections, bending stiffness and the moment-arm reading: everything the forward map needs."""

    sections: tuple[Section, ...]
    bending_stiffness: float  # EI, N m^2
    moment: str  # "paper" (A.16) or "exact"
    scan_points: int
    wire_count: int

    def bar(self, k: int, tensions: NDArray[np.float64]) -> EquivalentBar:
        """Forward: the bar of section ``k`` under the tensions of the wires through it."""
        sec = self.sections[k]
        EI = self.bending_stiffness
        t = tensions[sec.wires]
        P = float(np.sum(t))
        if P <= 0.0:
            return EquivalentBar(length=sec.bar_length)
        X = np.array([np.sum(t * sec.radii * np.cos(sec.angles)), np.sum(t * sec.radii * np.sin(sec.angles))])
        rho = float(np.hypot(*X)) / P
        kk = math.sqrt(P / EI)
        if rho <= 1e-14 * float(np.max(sec.radii)):
            # Pure compression: straight, unless beyond the Euler load of the bar.
            if kk * sec.bar_length >= math.pi:
                raise _Unbracketable(
                    f"sections[{k + 1}]: the wire resultant has no moment arm and P = {P:.4g} N "
                    f"exceeds the Euler load pi^2 EI / L^2 = "
                    f"{math.pi**2 * EI / sec.bar_length**2:.4g} N: the straight state is unstable"
                )
            return EquivalentBar(length=sec.bar_length, load=P, k=kk)
        beta = float(math.atan2(X[1], X[0]))
        if self.moment == "exact":
            def arm(th):
                return rho * np.cos(th / 2.0)
        else:
            factor = _paper_factor(beta, sec.angles, sec.radii)

            def arm(th):
                return rho * factor(th)
        try:
            theta, its = bend_from_load(kk, arm, sec.bar_length, scan_points=self.scan_points)
        except _Unbracketable as exc:
            kmax = _max_load_k(math.pi, sec.bar_length)
            raise _Unbracketable(
                f"sections[{k + 1}]: {exc} (P = {P:.4g} N; every bend below 180 deg needs "
                f"P < {kmax**2 * EI:.4g} N per bar)"
            ) from None
        return EquivalentBar(length=sec.bar_length, theta=theta, beta=beta, k=kk,
                             moment_arm=float(arm(np.asarray(theta))), load=P, iterations=its)

    def forward(self, tensions: NDArray[np.float64]) -> tuple[EquivalentBar, ...]:
        """Every section's bar; raises ``_Unbracketable`` where a bar has no bend below 180 deg."""
        return tuple(self.bar(k, tensions) for k in range(len(self.sections)))

    def shortening(self, bars: Sequence[EquivalentBar]) -> NDArray[np.float64]:
        """Geometric wire shortening L - l_i summed over the bars each wire passes (A.30-A.33)."""
        out = np.zeros(self.wire_count)
        for sec, bar in zip(self.sections, bars, strict=True):
            l = bar.wire_lengths(sec.angles, sec.radii)
            out[sec.wires] += sec.units * (sec.bar_length - l)
        return out
