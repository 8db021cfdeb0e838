"""What is done to the catheter: :class:`Actuation` (wire pulls or tensions, loads), the
per-wire control it implies, the wire friction along the routing, and a bend target.

----------------
Each wire is either displacement-controlled (a finite entry in ``Actuation.displacements``),
tension-controlled (a finite entry in ``Actuation.tensions``) or free (NaN or absent in both:
the puller lets the wire out, its tension is zero). A displacement is the pull at the puller,
positive when the wire is drawn out of the catheter, and includes the wire's own stretch.
A wire cannot push: a displacement-controlled wire whose pull would need compression goes
slack (zero tension) and ``Shape.wire_slack`` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.units import DEG
from .errors import ModelInputError

__all__ = ["DISPLACEMENT", "FREE", "TENSION", "Actuation", "BendTarget", "WireControl", "WireFriction",
           "vector3"]

FREE, DISPLACEMENT, TENSION = 0, 1, 2


def vector3(name: str, value: ArrayLike | None) -> NDArray[np.float64]:
    arr = np.zeros(3) if value is None else np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ModelInputError(f"actuation.{name} must be 3 finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True, slots=True, kw_only=True)
class WireControl:
    """How each wire is driven: ``mode`` 0 free, 1 displacement, 2 tension, and the value."""

    mode: NDArray[np.int64]
    value: NDArray[np.float64]

    @property
    def displaced(self) -> NDArray[np.bool_]:
        return self.mode == DISPLACEMENT

    @property
    def tensioned(self) -> NDArray[np.bool_]:
        return self.mode == TENSION


@dataclass(frozen=True, slots=True, kw_only=True)
class WireFriction:
    """How tension varies along each wire's routing when it slides (sliding friction).

    The tension of wire i at arc length s is ``tau_i exp(-sliding_i mu_i wrap(s))``, ``tau_i``
    at the puller: distributed Coulomb friction ``d tau / ds = -sliding mu tau |kappa|`` along
    the routing (Till, Aloi & Rucker, IJRR 38(7) 2019, Sec. 5.2.1, normal load per length
    ``tau |kappa|``; the capstan law integrated along the wrap), ``wrap(s)`` the total turning
    of the routing's tangent from the base to s. The history-aware replay
    (:mod:`activecath.models.history`) gives it from the previous row's shape.

    Parameters
    ----------
    sliding : ndarray (n_wires,)
        +1 sliding toward the puller (being pulled: tension falls toward the tip), -1 away.
    coefficients : ndarray (n_wires,)
        Friction coefficients mu, >= 0.
    s : ndarray (m,)
        Arc lengths, m, increasing, of the tabulated ``wrap``.
    wrap : ndarray (m,) or (m, n_wires)
        Turning of the routing's tangent from the base, rad, non-decreasing: one table for
        every wire, or one per wire (a wire that sticks keeps the profile it stuck with).
    """

    sliding: NDArray[np.float64]
    coefficients: NDArray[np.float64]
    s: NDArray[np.float64]
    wrap: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("sliding", "coefficients", "s", "wrap"):
            arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=np.float64))
            if arr.ndim != (2 if name == "wrap" and arr.ndim == 2 else 1) or not np.all(np.isfinite(arr)):
                raise ModelInputError(f"wire friction: {name} must be a list of finite numbers")
            object.__setattr__(self, name, arr)
        if self.wrap.ndim == 2 and self.wrap.shape[1] != self.sliding.shape[0]:
            raise ModelInputError("wire friction: wrap needs one column per wire")
        if self.sliding.shape != self.coefficients.shape or not np.all(np.isin(self.sliding, (-1.0, 1.0))):
            raise ModelInputError("wire friction: sliding must be +1 or -1 per wire, one per coefficient")
        if np.any(self.coefficients < 0):
            raise ModelInputError("wire friction: coefficients must be >= 0")
        if self.s.shape[0] != self.wrap.shape[0] or self.s.size < 1:
            raise ModelInputError("wire friction: s and wrap must have the same length (>= 1)")

    def factors(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tension over puller tension at arc lengths ``s``, shape (len(s), n_wires)."""
        mu = self.sliding * self.coefficients
        if self.wrap.ndim == 1:
            return np.exp(-np.outer(np.interp(s, self.s, self.wrap), mu))
        # linear interpolation of every column at once (np.interp's rule, clamped at the ends)
        x = np.clip(np.asarray(s, dtype=np.float64), self.s[0], self.s[-1])
        hi = np.clip(np.searchsorted(self.s, x, side="right"), 1, len(self.s) - 1)
        lo = hi - 1
        span = self.s[hi] - self.s[lo]
        w = np.where(span > 0, (x - self.s[lo]) / np.where(span > 0, span, 1.0), 0.0)[:, None]
        theta = self.wrap[lo] * (1.0 - w) + self.wrap[hi] * w
        return np.exp(-theta * mu[None, :])


@dataclass(frozen=True, slots=True, kw_only=True)
class Actuation:
    """What is done to the catheter: wire pulls or tensions, and external loads.

    Parameters
    ----------
    displacements : array_like, shape (n_wires,), optional
        Pull at each puller, m (NaN = this wire is not displacement-controlled).
    tensions : array_like, shape (n_wires,), optional
        Tension of each wire, N, >= 0 (NaN = not tension-controlled).
    tip_force : array_like, shape (3,)
        Force on the tip, base frame, N.
    tip_moment : array_like, shape (3,)
        Moment on the tip, base frame, N·m.
    gravity : array_like, shape (3,), optional
        Gravitational acceleration in the base frame, m/s^2 (None = no gravity).
    wire_compliances : array_like, shape (n_wires,), optional
        Stretch per newton of each whole wire for this solve, m/N, >= 0, in place of the
        design's ``Catheter.wire_compliances`` (None = the design's). The history-aware replay
        (:mod:`activecath.models.history`) gives a sliding wire the compliance its capstan
        friction makes it look like, and a stuck one zero; only models whose capabilities say
        ``wire_compliances`` accept it.

    Examples
    --------
    >>> a = Actuation(tensions=[4.0, 0.0, 0.0])
    >>> a.control(3).mode.tolist()
    [2, 2, 2]
    """

    displacements: NDArray[np.float64] | None = None
    tensions: NDArray[np.float64] | None = None
    tip_force: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    tip_moment: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    gravity: NDArray[np.float64] | None = None
    wire_compliances: NDArray[np.float64] | None = None
    wire_friction: WireFriction | None = None

    def __post_init__(self) -> None:
        if self.wire_compliances is not None:
            comp = np.atleast_1d(np.asarray(self.wire_compliances, dtype=np.float64))
            if comp.ndim != 1 or not np.all(np.isfinite(comp)) or np.any(comp < 0):
                raise ModelInputError(
                    f"actuation.wire_compliances must be a 1-D list of finite numbers >= 0 (m/N), "
                    f"got {self.wire_compliances!r}"
                )
            object.__setattr__(self, "wire_compliances", comp)
        for name in ("displacements", "tensions"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
            if arr.ndim != 1 or np.any(np.isinf(arr)):
                raise ModelInputError(
                    f"actuation.{name} must be a 1-D list of finite numbers (NaN = not "
                    f"controlled this way), got {value!r}"
                )
            object.__setattr__(self, name, arr)
        if self.tensions is not None and np.any(self.tensions[np.isfinite(self.tensions)] < 0):
            raise ModelInputError(
                f"actuation.tensions must be >= 0 N (a wire cannot push), got {self.tensions.tolist()}"
            )
        object.__setattr__(self, "tip_force", vector3("tip_force", self.tip_force))
        object.__setattr__(self, "tip_moment", vector3("tip_moment", self.tip_moment))
        if self.gravity is not None:
            object.__setattr__(self, "gravity", vector3("gravity", self.gravity))

    def control(self, wire_count: int) -> WireControl:
        """Per-wire control modes and values, checked against the catheter's wire count."""
        mode = np.zeros(wire_count, dtype=np.int64)
        value = np.zeros(wire_count)
        for name, code in (("displacements", DISPLACEMENT), ("tensions", TENSION)):
            arr = getattr(self, name)
            if arr is None:
                continue
            if arr.shape != (wire_count,):
                raise ModelInputError(
                    f"actuation.{name} has {arr.size} entries but the catheter has "
                    f"{wire_count} wires"
                )
            given = np.isfinite(arr)
            clash = given & (mode != FREE)
            if np.any(clash):
                wires = ", ".join(str(i + 1) for i in np.flatnonzero(clash))
                raise ModelInputError(
                    f"actuation: wire {wires} has both a displacement and a tension; give one"
                )
            mode[given] = code
            value[given] = arr[given]
        return WireControl(mode=mode, value=value)

    @property
    def has_tip_force(self) -> bool:
        return bool(np.any(self.tip_force != 0))

    @property
    def has_tip_moment(self) -> bool:
        return bool(np.any(self.tip_moment != 0))


@dataclass(frozen=True, slots=True, kw_only=True)
class BendTarget:
    """A target bend in configuration space.

    Parameters
    ----------
    angle : float
        Bending angle, rad, >= 0.
    direction : float
        Bending direction, rad, measured in the section's base frame from +x toward +y.
    section : int or None
        0-based section; None = the whole catheter (base to tip).
    """

    angle: float
    direction: float = 0.0
    section: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.angle) and 0.0 <= self.angle < math.pi):
            raise ModelInputError(
                f"target angle must be >= 0 and < 180 deg, got {self.angle / DEG:g} deg"
            )
        if not math.isfinite(self.direction):
            raise ModelInputError(f"target direction must be finite, got {self.direction!r}")
