"""The eccentrically loaded equivalent bar: the elastica of (A.1)-(A.22) and the moment arm (A.16).

The derivation, the symbols and the departures from the printed formulas are in the package
docstring (:mod:`activecath.models.large_deflection`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq
from scipy.special import ellipeinc, ellipj, ellipk, ellipkinc

from ...design.geometry import rotation_from_bend

__all__ = [
    "EquivalentBar",
    "bar_length_residual",
    "bend_from_load",
    "exact_moment_arm",
    "load_from_bend",
    "paper_moment_arm",
]

_EPS = np.finfo(float).eps


class _Unbracketable(RuntimeError):
    """No sign change of the length condition (A.10) on the admissible interval."""


# --- elliptic integrals for any parameter --------------------------------------------------
def _ellip_f(phi: ArrayLike, m: ArrayLike) -> NDArray[np.float64]:
    """F(phi | m); m > 1 through the reciprocal-modulus transformation (needs m sin^2 phi <= 1)."""
    if np.ndim(m) == 0 and m <= 1.0:  # the common case, without the masking overhead
        return ellipkinc(phi, m)
    phi, m = np.broadcast_arrays(np.asarray(phi, float), np.asarray(m, float))
    out = np.empty(phi.shape)
    low = m <= 1.0
    out[low] = ellipkinc(phi[low], m[low])
    if np.any(~low):
        q = np.sqrt(m[~low])
        b = np.arcsin(np.minimum(q * np.sin(phi[~low]), 1.0))
        out[~low] = ellipkinc(b, 1.0 / m[~low]) / q
    return out


def _ellip_e(phi: ArrayLike, m: ArrayLike) -> NDArray[np.float64]:
    """E(phi | m); for m > 1, E(phi|m) = sqrt(m) E(b|1/m) + (1 - m)/sqrt(m) F(b|1/m)."""
    if np.ndim(m) == 0 and m <= 1.0:
        return ellipeinc(phi, m)
    phi, m = np.broadcast_arrays(np.asarray(phi, float), np.asarray(m, float))
    out = np.empty(phi.shape)
    low = m <= 1.0
    out[low] = ellipeinc(phi[low], m[low])
    if np.any(~low):
        mm = m[~low]
        q = np.sqrt(mm)
        b = np.arcsin(np.minimum(q * np.sin(phi[~low]), 1.0))
        out[~low] = q * ellipeinc(b, 1.0 / mm) + (1.0 - mm) / q * ellipkinc(b, 1.0 / mm)
    return out


def _amplitude(u: NDArray[np.float64], m: float) -> NDArray[np.float64]:
    """Jacobi amplitude phi with F(phi | m) = u, for phi in [0, pi/2]."""
    if m <= 1.0:
        return ellipj(u, m)[3]
    q = math.sqrt(m)
    sn, _, dn, _ = ellipj(u * q, 1.0 / m)
    # sn(u|m) = sn(u q | 1/m) / q and cn(u|m) = dn(u q | 1/m).
    return np.arctan2(sn / q, dn)


# --- the half bar ------------------------------------------------------------------------
def _half_bar(theta: ArrayLike, k: ArrayLike, e: ArrayLike):
    """lam, m, phi0 of (A.6)-(A.8) for bar bend ``theta``, ``k`` and moment arm ``e``."""
    s4 = np.sin(np.asarray(theta, float) / 4.0)
    ke = np.asarray(k, float) * np.asarray(e, float)
    lam = np.hypot(2.0 * s4, ke)
    phi0 = np.arctan2(2.0 * s4, ke)
    return lam, 0.25 * lam**2, phi0


def bar_length_residual(theta: ArrayLike, k: ArrayLike, e: ArrayLike, length: float) -> NDArray:
    """(A.10) as a residual, dimensionless: ``F(phi0 | p) - k L / 2``.

    Zero when a bar of length ``length`` (m) under ``k = sqrt(P/EI)`` (1/m) with moment arm
    ``e = M/P`` (m) bends by ``theta`` (rad). Vectorized over broadcastable inputs.
    """
    lam, m, phi0 = _half_bar(theta, k, e)
    return _ellip_f(phi0, m) - np.asarray(k, float) * length / 2.0


def bend_from_load(
    k: float,
    moment_arm: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    length: float,
    *,
    scan_points: int = 48,
) -> tuple[float, int]:
    """Forward (A.10): the bend ``theta0`` of a bar under ``k`` with arm ``e = moment_arm(theta0)``.

    The root is bracketed by a scan of ``(0, pi)`` (the first sign change; a second one is
    reported as an error, the equilibrium would not be unique) and polished by ``brentq``.

    Returns
    -------
    theta0 : float
        rad.
    iterations : int
        brentq iterations.

    Raises
    ------
    _Unbracketable
        The load is too large for any bend below 180 deg, or the root is not unique.
    """
    if k == 0.0:
        return 0.0, 0

    def g(t):
        return bar_length_residual(t, k, moment_arm(np.asarray(t, float)), length)

    grid = np.linspace(0.0, math.pi * (1.0 - 1e-9), scan_points + 1)
    values = g(grid)
    values[0] = -k * length / 2.0  # theta0 = 0 with e > 0 gives phi0 = 0 exactly
    change = np.flatnonzero((values[:-1] < 0.0) & (values[1:] >= 0.0))
    if change.size == 0:
        raise _Unbracketable(
            "the load is beyond the largest the equivalent bar carries below a 180 deg bend"
        )
    if np.count_nonzero(np.diff(np.sign(values)) != 0) > 1:
        raise _Unbracketable("the length condition (A.10) has several roots: equilibrium not unique")
    j = int(change[0])
    if values[j + 1] == 0.0:
        return float(grid[j + 1]), 0
    root, res = brentq(lambda t: float(g(t)), grid[j], grid[j + 1], xtol=1e-300,
                       rtol=4 * _EPS, maxiter=200, full_output=True)
    return float(root), int(res.iterations)


def load_from_bend(theta: float, moment_arm: float, length: float) -> tuple[float, int]:
    """Inverse (A.10), the paper's "dichotomy": ``k`` for a bar bend ``theta`` and arm ``e``.

    ``F(phi0|p) - kL/2`` is ``K(sin^2(theta/4)) > 0`` at ``k = 0`` and tends to ``-inf``; the
    upper end of the bracket is doubled until the sign changes, then ``brentq``.

    Returns
    -------
    k : float
        1/m (``P = k^2 EI``).
    iterations : int
    """
    if theta == 0.0:
        return 0.0, 0
    if moment_arm <= 0.0:
        raise _Unbracketable("zero moment arm: the bend cannot be produced by this wire set")

    def h(k):
        return float(bar_length_residual(theta, k, moment_arm, length))

    hi = min(math.sqrt(theta / (moment_arm * length)), math.pi / length)
    for _ in range(200):
        if h(hi) < 0.0:
            break
        hi *= 2.0
    else:  # pragma: no cover - h -> -inf, so this needs a pathological input
        raise _Unbracketable("no upper bracket for k")
    root, res = brentq(h, 0.0, hi, xtol=1e-300, rtol=4 * _EPS, maxiter=200, full_output=True)
    return float(root), int(res.iterations)


def _arm_for_load(theta: float, k: float, length: float) -> float:
    """The moment arm ``e`` with which ``k`` bends a bar by ``theta`` (A.10 solved for e)."""
    if theta == 0.0:
        return 0.0

    def h(e):
        return float(bar_length_residual(theta, k, e, length))

    if h(0.0) <= 0.0:
        raise _Unbracketable("the load alone already bends the bar beyond the target")
    hi = theta / (k * k * length)
    for _ in range(200):
        if h(hi) < 0.0:
            break
        hi *= 2.0
    return float(brentq(h, 0.0, hi, xtol=1e-300, rtol=4 * _EPS, maxiter=200))


def _max_load_k(theta: float, length: float) -> float:
    """The largest k that bends a bar by ``theta`` (moment arm -> 0): 2 K(sin^2(theta/4)) / L."""
    return 2.0 * float(ellipk(math.sin(theta / 4.0) ** 2)) / length


# --- moment arms (A.15)-(A.16) ------------------------------------------------------------
def _edge(angles: NDArray, beta: float) -> tuple[int, int, float, float]:
    """Adjacent pair (i, j) of ``angles`` around ``beta``: indices, angle D between them, and
    g = beta - alpha_i in [0, D]."""
    a = np.mod(angles, 2 * math.pi)
    order = np.argsort(a)
    a_sorted = a[order]
    b = beta % (2 * math.pi)
    pos = int(np.searchsorted(a_sorted, b, side="right")) - 1
    i = order[pos % len(a)]
    j = order[(pos + 1) % len(a)]
    gap = (a[j] - a[i]) % (2 * math.pi) or 2 * math.pi
    g = (b - a[i]) % (2 * math.pi)
    if g > gap:  # numerical wrap at 2 pi
        g = 0.0
    return int(i), int(j), float(gap), float(g)


def _polar_distance(rho_i, rho_j, gap: float, g: float, tol: float = 1e-12):
    """Polar distance at angle g of the line through rho_i (angle 0) and rho_j (angle gap)."""
    if g <= tol:
        return rho_i
    if gap - g <= tol:
        return rho_j
    if gap >= math.pi - 1e-12:
        raise _Unbracketable(
            "the bend direction lies between two wires 180 deg or more apart: no pair of "
            "wires with non-negative tensions spans it"
        )
    s = math.sin(gap)
    return s * rho_i * rho_j / (rho_j * math.sin(gap - g) + rho_i * math.sin(g))


def paper_moment_arm(
    theta: ArrayLike, beta: float, wire_angles: ArrayLike, wire_radii: ArrayLike
) -> NDArray[np.float64]:
    """M / P by (A.16) for a bend between the two adjacent wires around ``beta``, m.

    ``sin(phi_i) = sqrt(1 - sin^2(theta/2) cos^2(alpha_i - beta))`` is (A.15) with the corrected
    ``c`` of (A.14) and ``d_i = R d_i'`` of (A.11), (A.13). Vectorized over ``theta``.

    Examples
    --------
    >>> a = np.radians([0.0, 120.0, 240.0])
    >>> round(float(paper_moment_arm(np.pi / 3, 0.0, a, [2.5e-3] * 3)) / 2.5e-3, 6)  # cos(30 deg)
    0.866025
    """
    theta = np.asarray(theta, float)
    angles = np.asarray(wire_angles, float)
    radii = np.asarray(wire_radii, float)
    i, j, gap, g = _edge(angles, beta)
    s2 = np.sin(theta / 2.0) ** 2
    rho_i = radii[i] * np.sqrt(1.0 - s2 * math.cos(angles[i] - beta) ** 2)
    rho_j = radii[j] * np.sqrt(1.0 - s2 * math.cos(angles[j] - beta) ** 2)
    return np.asarray(_polar_distance(rho_i, rho_j, gap, g), float)


def _paper_factor(beta: float, angles: NDArray, radii: NDArray) -> Callable[[ArrayLike], NDArray]:
    """f(theta) = rho_A16(theta, beta) / rho_planar(beta): (A.16) as a projection factor.

    The wire pair and the planar distance depend on ``beta`` only, so they are found once and
    the returned function of ``theta`` is cheap (it is evaluated inside the root searches).
    """
    i, j, gap, g = _edge(angles, beta)
    planar = _polar_distance(radii[i], radii[j], gap, g)
    ci2 = math.cos(angles[i] - beta) ** 2
    cj2 = math.cos(angles[j] - beta) ** 2

    def factor(theta):
        s2 = np.sin(np.asarray(theta, float) / 2.0) ** 2
        rho_i = radii[i] * np.sqrt(1.0 - s2 * ci2)
        rho_j = radii[j] * np.sqrt(1.0 - s2 * cj2)
        return np.asarray(_polar_distance(rho_i, rho_j, gap, g), float) / planar

    return factor


def exact_moment_arm(theta: ArrayLike, tensions: ArrayLike, wire_angles: ArrayLike,
                     wire_radii: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Exact M / P of the resultant of parallel wire forces, and the bend direction beta0.

    ``e = |sum P_i r_i d_i'| / sum P_i * cos(theta/2)``, ``beta0 = atan2(sum P_i r_i d_i')``.
    """
    t = np.asarray(tensions, float)
    a = np.asarray(wire_angles, float)
    r = np.asarray(wire_radii, float)
    X = np.array([np.sum(t * r * np.cos(a)), np.sum(t * r * np.sin(a))])
    P = float(np.sum(t))
    rho = float(np.hypot(*X)) / P if P > 0 else 0.0
    return rho * np.cos(np.asarray(theta, float) / 2.0), float(math.atan2(X[1], X[0]))


# --- one equivalent bar ---------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class EquivalentBar:
    """One solved equivalent bar: its bend, load and closed-form shape.

    Attributes
    ----------
    length : float
        L, m.
    theta : float
        Bend theta0 of the bar (angle between its end tangents), rad.
    beta : float
        Bending direction in the bar's start frame, rad.
    k : float
        sqrt(P / EI), 1/m.
    moment_arm : float
        e = M / P, m.
    load : float
        P, N.
    """

    length: float
    theta: float = 0.0
    beta: float = 0.0
    k: float = 0.0
    moment_arm: float = 0.0
    load: float = 0.0
    iterations: int = 0
    lam: float = field(init=False, default=0.0)
    m: float = field(init=False, default=0.0)
    phi0: float = field(init=False, default=0.0)
    delta_x: float = field(init=False, default=0.0)
    delta_y: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if self.straight:
            object.__setattr__(self, "delta_x", self.length / 2.0)
            return
        lam, m, phi0 = (float(v) for v in _half_bar(self.theta, self.k, self.moment_arm))
        F0 = float(_ellip_f(phi0, m))
        E0 = float(_ellip_e(phi0, m))
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "phi0", phi0)
        object.__setattr__(self, "delta_x", (2.0 * E0 - F0) / self.k)  # (A.19)
        object.__setattr__(self, "delta_y", 2.0 * lam * math.sin(phi0 / 2.0) ** 2 / self.k)

    @property
    def straight(self) -> bool:
        return self.theta == 0.0 or self.k == 0.0

    @property
    def residual(self) -> float:
        """|F(phi0|p) - kL/2| / (kL/2), the relative miss of (A.10)."""
        if self.straight:
            return 0.0
        half = self.k * self.length / 2.0
        return abs(float(bar_length_residual(self.theta, self.k, self.moment_arm, self.length))) / half

    @property
    def chord(self) -> float:
        """|OO'| = 2 delta_x, m (A.20)."""
        return 2.0 * self.delta_x

    def tip(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """O' of (A.20) with the corrected c of (A.14), and R of (A.11)."""
        h = self.theta / 2.0
        c = np.array([math.sin(h) * math.cos(self.beta), math.sin(h) * math.sin(self.beta), math.cos(h)])
        return self.chord * c, rotation_from_bend(self.theta, self.beta)

    def wire_lengths(self, angles: ArrayLike, radii: ArrayLike) -> NDArray[np.float64]:
        """(A.30) in closed form: ``2 delta_x - 2 r sin(theta0/2) cos(alpha - beta0)``, m."""
        a = np.asarray(angles, float)
        r = np.asarray(radii, float)
        return self.chord - 2.0 * r * math.sin(self.theta / 2.0) * np.cos(a - self.beta)

    def poses(self, sigma: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Positions (n, 3), frames (n, 3, 3) and curvature magnitude (n,) at arc lengths
        ``sigma`` in [0, L] from the bar's start (start pose = identity).

        The half bar is (A.21)-(A.22) parametrized by the amplitude phi: ``F(phi|p) = k (L/2 - q)``
        with ``q`` the distance to the nearer end, ``x = delta_x - (2E(phi) - F(phi))/k``,
        ``y = delta_y - 2 lam sin^2(phi/2)/k``, ``theta = 2 asin(p sin phi)``, curvature
        ``k lam cos(phi)``; the far half is the mirror image.
        """
        sigma = np.clip(np.asarray(sigma, float), 0.0, self.length)
        n = sigma.size
        if self.straight:
            pos = np.zeros((n, 3))
            pos[:, 2] = sigma
            return pos, np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), np.zeros(n)
        L, k, lam = self.length, self.k, self.lam
        q = np.minimum(sigma, L - sigma)
        u = k * (L / 2.0 - q)
        phi = _amplitude(u, self.m)
        E = _ellip_e(phi, self.m)
        x = self.delta_x - (2.0 * E - u) / k
        y = self.delta_y - 2.0 * lam * np.sin(phi / 2.0) ** 2 / k
        th = 2.0 * np.arcsin(np.minimum(0.5 * lam * np.sin(phi), 1.0))
        far = sigma > L / 2.0
        X = np.where(far, 2.0 * self.delta_x - x, x)
        psi = np.where(far, self.theta / 2.0 + th, self.theta / 2.0 - th)
        h = self.theta / 2.0
        # In the bending plane (lateral U toward beta, axial W): chord c = (sin h, cos h),
        # the bulge side n_y = (-cos h, sin h) (away from the centre of curvature).
        U = X * math.sin(h) - y * math.cos(h)
        W = X * math.cos(h) + y * math.sin(h)
        pos = np.column_stack([U * math.cos(self.beta), U * math.sin(self.beta), W])
        R = rotation_from_bend(psi, np.full(n, self.beta))
        kappa = k * lam * np.cos(phi)
        return pos, R, kappa


# --- options and model ----------------------------------------------------------------------
