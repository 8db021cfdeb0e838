"""The one interface every model answers through: Actuation in, Shape out.

The paper's Fig. 2 split: actuator space (wire displacements or tensions) -> configuration space
(bending angle and direction per section) -> task space (backbone curve, tip pose). Every model
(constant curvature, Cosserat rod, disk-resolved, large deflection, multibody) takes the same
:class:`Actuation` on the same :class:`~activecath.design.Catheter` and returns the same
:class:`Shape`, so a user and the comparison study can swap them by name.

Per-wire control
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
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace  # noqa: F401
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.catheter import Catheter
from ..design.geometry import bend_from_rotation
from ..design.units import DEG, MM, MS
from ._threads import in_parallel

__all__ = [
    "DERIVED_FIELDS",
    "Actuation",
    "BatchResult",
    "BendTarget",
    "Capabilities",
    "ConvergenceError",
    "InverseSolution",
    "Model",
    "ModelInputError",
    "ModelUnavailableError",
    "Shape",
    "SolverInfo",
    "TipSolution",
    "WireControl",
    "section_bends",
]

FREE, DISPLACEMENT, TENSION = 0, 1, 2


class ModelInputError(ValueError):
    """An actuation or option a model cannot honour; the message names model and field."""


class ModelUnavailableError(RuntimeError):
    """A registered model that cannot be used here (module or dependency missing)."""


class ConvergenceError(RuntimeError):
    """A solve that did not meet its tolerance; ``shape`` holds the flagged last iterate."""

    def __init__(self, message: str, shape: Shape | None = None) -> None:
        super().__init__(message)
        self.shape = shape


def _vector3(name: str, value: ArrayLike | None) -> NDArray[np.float64]:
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
    (:mod:`activecath.models._history`) gives it from the previous row's shape.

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
        (:mod:`activecath.models._history`) gives a sliding wire the compliance its capstan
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
        object.__setattr__(self, "tip_force", _vector3("tip_force", self.tip_force))
        object.__setattr__(self, "tip_moment", _vector3("tip_moment", self.tip_moment))
        if self.gravity is not None:
            object.__setattr__(self, "gravity", _vector3("gravity", self.gravity))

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


@dataclass(frozen=True, slots=True, kw_only=True)
class InverseSolution:
    """What must be pulled to reach a target, and the forward check of it.

    Attributes
    ----------
    success : bool
        The forward solve of the found actuation meets the target within ``tolerance``.
    tensions, displacements : ndarray, shape (n_wires,)
        N and m (pull at the puller, stretch included); slack wires have zero tension.
    shape : Shape or None
        Forward solution at the found actuation.
    residual : float
        Target error in the target's units (rad for bends, m for tip positions).
    """

    success: bool
    tensions: NDArray[np.float64]
    displacements: NDArray[np.float64]
    shape: Shape | None = None
    iterations: int = 0
    residual: float = 0.0
    tolerance: float = 0.0
    reason: str = ""

    def __repr__(self) -> str:
        # One line: the verdict and the actuation, not the forward shape's hundreds of samples
        # (that is ``self.shape``, printed on its own if wanted).
        shape = "None" if self.shape is None else f"<Shape of {self.shape.model}>"
        return (f"InverseSolution(success={self.success}, tensions_n={np.round(self.tensions, 6).tolist()}, "
                f"displacements_mm={np.round(self.displacements / MM, 6).tolist()}, "
                f"residual={self.residual:.3g}, tolerance={self.tolerance:.3g}, iterations={self.iterations}, "
                f"reason={self.reason!r}, shape={shape})")

    __str__ = __repr__

    def pull_actuation(self) -> Actuation:
        """Displacement control of the taut wires, the slack ones left free."""
        d = np.where(self.tensions > 0, self.displacements, np.nan)
        return Actuation(displacements=d)

    def tension_actuation(self) -> Actuation:
        return Actuation(tensions=self.tensions)


@dataclass(frozen=True, slots=True, kw_only=True)
class TipSolution:
    """A lean solve for task-space loops: the tip pose and its Jacobian, no :class:`Shape`.

    Attributes
    ----------
    position : ndarray (3,)
        Tip position, m, base frame.
    rotation : ndarray (3, 3)
    jacobian : ndarray (6, n_wires)
        As :meth:`Model.jacobian` with respect to the tensions at this solution.
    tensions : ndarray (n_wires,)
        N (the actuation's, or the solved ones under pull control).
    converged : bool
    reason : str
        Why not, when not converged.
    state : object
        Pass as ``initial_guess`` to the next :meth:`Model.solve_tip` (or :meth:`Model.solve`).
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    tensions: NDArray[np.float64]
    converged: bool
    reason: str = ""
    state: Any = field(default=None, repr=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class Capabilities:
    """What a model accepts; anything else is refused with a clear error."""

    displacement_control: bool = True
    tension_control: bool = True
    mixed_control: bool = True
    tip_force: bool = False
    tip_moment: bool = False
    gravity: bool = False
    #: accepts ``Actuation.wire_compliances`` (a per-solve wire compliance)
    wire_compliances: bool = False
    #: accepts ``Actuation.wire_friction`` (tension varying along the routing)
    wire_friction: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class SolverInfo:
    """How a solve went.

    ``residual`` and ``tolerance`` are in the units the model documents (for the rod models
    the scaled boundary-condition residual). ``message`` says what happened; when
    ``converged`` is False it is the reason (which check failed, what was tried).
    ``warnings`` name what is physically possible but unwise (a strain above the material's
    limit, a section bent past 180 deg, disks passing through each other). ``extra`` carries
    model-specific counters (continuation steps, settle steps ...).
    """

    converged: bool
    iterations: int = 0
    residual: float = 0.0
    tolerance: float = 0.0
    message: str = ""
    solve_time: float = 0.0
    warnings: tuple[str, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    #: s spent compiling numba kernels during the solve (the first call after an install;
    #: 0 once they are cached), not included in ``solve_time``
    compile_time: float = 0.0

    @property
    def reason(self) -> str:
        """Why the solve is not converged ('' when it is)."""
        return "" if self.converged else self.message


class LazyRows(Sequence):
    """A read-only sequence whose items are made on first access (``make(index)``), for batch
    fields that are costly to spell out for every row (warning texts of a million rows)."""

    __slots__ = ("_cache", "_make", "_n")

    def __init__(self, n: int, make: Any) -> None:
        self._n, self._make, self._cache = int(n), make, {}

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(self._n)))
        i = int(index)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(index)
        if i not in self._cache:
            self._cache[i] = self._make(i)
        return self._cache[i]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or len(other) != self._n:
            return False
        return all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"LazyRows({self._n} rows)"


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchResult:
    """Many solves of one model at once; leading axis = batch (B), SI units.

    Attributes
    ----------
    model : str
    tip_positions : ndarray, shape (B, 3)
        m, base frame.
    tip_rotations : ndarray, shape (B, 3, 3)
        Tip frames (columns local x, y, tangent) in the base frame.
    bending_angles, bending_directions : ndarray, shape (B, n_sections)
        rad, as :attr:`Shape.bending_angles`.
    tensions, displacements : ndarray, shape (B, n_wires)
        N and m (pull at the puller, stretch included), as in :class:`Shape`.
    slack : ndarray of bool, shape (B, n_wires)
    converged : ndarray of bool, shape (B,)
        As ``Shape.info.converged``: the row passed the tolerance and the plausibility gate.
    reasons : tuple of str, length B
        '' for converged rows, else why not (as ``SolverInfo.message``).
    warnings : sequence of tuple of str, length B
        As ``SolverInfo.warnings`` (a lazy sequence where spelling them out is costly)
    max_strain : ndarray, shape (B,)
        Largest backbone bending strain (a fraction).
    solve_time : ndarray, shape (B,)
        s per row (the batch's time shared out where rows are solved together).
    wire_lengths : ndarray, shape (B, n_wires)
        Geometric wire length inside the catheter, m.

    Rows that did not converge keep the last iterate where it is finite and NaN elsewhere;
    ``converged`` and ``reasons`` announce them.
    """

    model: str
    tip_positions: NDArray[np.float64]
    tip_rotations: NDArray[np.float64]
    bending_angles: NDArray[np.float64]
    bending_directions: NDArray[np.float64]
    tensions: NDArray[np.float64]
    displacements: NDArray[np.float64]
    slack: NDArray[np.bool_]
    converged: NDArray[np.bool_]
    reasons: tuple[str, ...]
    warnings: Sequence[tuple[str, ...]]
    max_strain: NDArray[np.float64]
    solve_time: NDArray[np.float64]
    wire_lengths: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.converged.shape[0])

    @classmethod
    def from_shapes(cls, model: str, shapes: Sequence[Shape | None], catheter: Catheter,
                    reasons: Sequence[str] | None = None) -> BatchResult:
        """Stack single solves (``None`` = no shape at all: NaN row, reason from ``reasons``)."""
        B = len(shapes)
        n_w, n_s = catheter.wire_count, len(catheter.sections)
        out = {
            "tip_positions": np.full((B, 3), np.nan),
            "tip_rotations": np.full((B, 3, 3), np.nan),
            "bending_angles": np.full((B, n_s), np.nan),
            "bending_directions": np.full((B, n_s), np.nan),
            "tensions": np.full((B, n_w), np.nan),
            "displacements": np.full((B, n_w), np.nan),
            "wire_lengths": np.full((B, n_w), np.nan),
            "max_strain": np.full(B, np.nan),
            "solve_time": np.zeros(B),
        }
        slack = np.zeros((B, n_w), dtype=bool)
        converged = np.zeros(B, dtype=bool)
        why = list(reasons) if reasons is not None else [""] * B
        warn: list[tuple[str, ...]] = [()] * B
        for b, shape in enumerate(shapes):
            if shape is None:
                why[b] = why[b] or "no solution"
                continue
            out["tip_positions"][b] = shape.tip_position
            out["tip_rotations"][b] = shape.tip_rotation
            out["bending_angles"][b] = shape.bending_angles
            out["bending_directions"][b] = shape.bending_directions
            out["tensions"][b] = shape.wire_tensions
            out["displacements"][b] = shape.wire_displacements
            out["wire_lengths"][b] = shape.wire_lengths
            out["max_strain"][b] = shape.max_strain
            out["solve_time"][b] = shape.info.solve_time
            slack[b] = shape.wire_slack
            converged[b] = shape.info.converged
            why[b] = "" if shape.info.converged else shape.info.message
            warn[b] = tuple(shape.info.warnings)
        return cls(model=model, slack=slack, converged=converged, reasons=tuple(why),
                   warnings=tuple(warn), **out)


#: Shape fields computed on first access unless the model gives them (see :class:`Shape`).
DERIVED_FIELDS = ("disk_positions", "disk_rotations", "wire_paths", "bending_angles",
                  "bending_directions", "curvatures", "internal_forces", "internal_moments",
                  "wire_endpoints", "max_strain")


@dataclass(frozen=True, init=False, eq=False)
class Shape:
    """The catheter's equilibrium shape and the wire state, SI units, arrays index-first.

    Attributes
    ----------
    model : str
        Registry name of the model that produced it.
    s : ndarray, shape (n,)
        Arc length of the backbone samples, m; includes 0, every disk face and section end.
    positions : ndarray, shape (n, 3)
        Backbone points in the base frame, m.
    rotations : ndarray, shape (n, 3, 3)
        Backbone frames (columns: local x, y, tangent) in the base frame.
    disk_positions, disk_rotations : ndarray, shapes (n_disks, 3), (n_disks, 3, 3)
        Disk centres and frames, base plate first.
    wire_paths : tuple of ndarray, each (k, 3)
        Each wire's path from its base-plate hole to its termination, m.
    wire_endpoints : ndarray, shape (n_wires, 2, 3)
        First and last point of each wire path, m.
    wire_lengths : ndarray, shape (n_wires,)
        Geometric wire length inside the catheter (unstretched path), m.
    wire_displacements : ndarray, shape (n_wires,)
        Pull at each puller, m, including stretch.
    wire_tensions : ndarray, shape (n_wires,)
        N (tension at the puller where friction makes it vary along the wire).
    wire_slack : ndarray of bool, shape (n_wires,)
    bending_angles, bending_directions : ndarray, shape (n_sections,)
        Per-section bend (rad), each in the frame at the section's start. The angle is that
        between the two tangents, so it lies in [0, pi]: a section curled past 180 deg reads
        as less (``info.warnings`` then says so).
    curvatures : ndarray, shape (n, 3)
        Local curvature/twist vector u (1/m) in the backbone frame (the model's constitutive
        value where it has one, else from consecutive frames).
    internal_forces, internal_moments : ndarray, shape (n, 3) or None
        Backbone stress resultants in the base frame, N and N·m, where the model gives them.
    max_strain : float
        Largest bending strain at the backbone surface, ``|u_bend| * outer radius`` (a fraction).
    info : SolverInfo

    Notes
    -----
    The derived fields (:data:`DERIVED_FIELDS`) are computed on first access from the backbone
    samples (:mod:`._assemble`), unless the model passed them (as values, or as callables of
    the shape that compute them), and then kept: building a Shape costs only what is read.
    """

    model: str
    catheter: Catheter = field(repr=False)
    s: NDArray[np.float64]
    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    wire_lengths: NDArray[np.float64]
    wire_displacements: NDArray[np.float64]
    wire_tensions: NDArray[np.float64]
    wire_slack: NDArray[np.bool_]
    info: SolverInfo
    actuation: Actuation | None = field(default=None, repr=False)
    state: Any = field(default=None, repr=False)
    wire_routing: str = field(default="chord", repr=False)
    _lazy: dict = field(default_factory=dict, repr=False)

    def __init__(
        self,
        *,
        model: str,
        catheter: Catheter,
        s: NDArray[np.float64],
        positions: NDArray[np.float64],
        rotations: NDArray[np.float64],
        wire_lengths: NDArray[np.float64],
        wire_displacements: NDArray[np.float64],
        wire_tensions: NDArray[np.float64],
        wire_slack: NDArray[np.bool_],
        info: SolverInfo,
        actuation: Actuation | None = None,
        state: Any = None,
        wire_routing: str = "chord",
        _lazy: Mapping[str, Any] | None = None,
        **derived: Any,
    ) -> None:
        unknown = set(derived) - set(DERIVED_FIELDS)
        if unknown:
            raise TypeError(f"Shape: unknown field(s) {', '.join(sorted(unknown))}")
        if wire_routing not in ("offset", "chord"):
            raise ValueError(f"Shape: wire_routing must be 'offset' or 'chord', got {wire_routing!r}")
        setter = object.__setattr__
        setter(self, "model", model)
        setter(self, "catheter", catheter)
        setter(self, "s", s)
        setter(self, "positions", positions)
        setter(self, "rotations", rotations)
        setter(self, "wire_lengths", wire_lengths)
        setter(self, "wire_displacements", wire_displacements)
        setter(self, "wire_tensions", wire_tensions)
        setter(self, "wire_slack", wire_slack)
        setter(self, "info", info)
        setter(self, "actuation", actuation)
        setter(self, "state", state)
        setter(self, "wire_routing", wire_routing)
        lazy = dict(_lazy or {})
        lazy.update({k: v for k, v in derived.items() if v is not None})
        setter(self, "_lazy", lazy)

    def _derived(self, name: str) -> Any:
        lazy = self._lazy
        value = lazy.get(name)
        if value is None or callable(value):
            from . import _assemble

            value = value(self) if callable(value) else _assemble.default(self, name)
            lazy[name] = value
        return value

    disk_positions = property(lambda self: self._derived("disk_positions"))
    disk_rotations = property(lambda self: self._derived("disk_rotations"))
    wire_paths = property(lambda self: self._derived("wire_paths"))
    wire_endpoints = property(lambda self: self._derived("wire_endpoints"))
    bending_angles = property(lambda self: self._derived("bending_angles"))
    bending_directions = property(lambda self: self._derived("bending_directions"))
    curvatures = property(lambda self: self._derived("curvatures"))
    internal_forces = property(lambda self: self._lazy_optional("internal_forces"))
    internal_moments = property(lambda self: self._lazy_optional("internal_moments"))

    def __reduce__(self):
        # lazy providers may be closures over a model's internals: compute them (a pickled
        # shape, e.g. sent to another process, carries values only)
        lazy = {}
        for name, value in self._lazy.items():
            if callable(value):
                value = getattr(self, name) if name in DERIVED_FIELDS else None
            if value is not None:
                lazy[name] = value
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "_lazy"}
        return (_shape_from_state, (values, lazy))

    def _lazy_optional(self, name: str) -> Any:
        value = self._lazy.get(name)
        if callable(value):
            value = value(self)
            self._lazy[name] = value
        return value

    # --- derived ----------------------------------------------------------------------------
    @property
    def tip_position(self) -> NDArray[np.float64]:
        return self.positions[-1]

    @property
    def tip_rotation(self) -> NDArray[np.float64]:
        return self.rotations[-1]

    @property
    def tip(self) -> NDArray[np.float64]:
        """Tip pose as a 4x4 homogeneous transform (tip2base)."""
        T = np.eye(4)
        T[:3, :3] = self.tip_rotation
        T[:3, 3] = self.tip_position
        return T

    @property
    def frames(self) -> NDArray[np.float64]:
        return self.rotations

    @property
    def tip_bend(self) -> tuple[float, float]:
        """Bending angle and direction of the tip relative to the base, rad."""
        theta, beta = bend_from_rotation(self.tip_rotation)
        return float(theta), float(beta)

    @property
    def max_strain(self) -> float:
        """Largest bending strain at the backbone surface, ``|u_bend| * outer radius``."""
        return float(self._derived("max_strain"))

    def replace(self, **changes: Any) -> Shape:
        """A copy with ``changes``; derived fields already computed carry over unless the
        backbone changes."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "_lazy"}
        core = {"s", "positions", "rotations", "catheter"}
        lazy = {} if core & set(changes) else dict(self._lazy)
        for name in DERIVED_FIELDS:
            if name in changes:
                lazy[name] = changes.pop(name)
        values.update(changes)
        return Shape(_lazy=lazy, **values)

    def with_info(self, **changes: Any) -> Shape:
        return self.replace(info=replace(self.info, **changes))

    def as_dict(self) -> dict[str, Any]:
        """The JSON contract of ``activecath solve --json`` (edge units in the keys)."""
        theta, beta = self.tip_bend
        return {
            "model": self.model,
            "design": self.catheter.name,
            "converged": bool(self.info.converged),
            "iterations": int(self.info.iterations),
            "residual": float(self.info.residual),
            "message": self.info.message,
            "reason": self.info.reason,
            "warnings": list(self.info.warnings),
            "solve_time_ms": self.info.solve_time / MS,
            "compile_time_ms": self.info.compile_time / MS,
            "tip_position_mm": (self.tip_position / MM).tolist(),
            "tip_rotation": self.tip_rotation.tolist(),
            "tip_bending_angle_deg": theta / DEG,
            "tip_bending_direction_deg": beta / DEG,
            "bending_angle_deg": (self.bending_angles / DEG).tolist(),
            "bending_direction_deg": (self.bending_directions / DEG).tolist(),
            "wire_displacements_mm": (self.wire_displacements / MM).tolist(),
            "wire_tensions_n": self.wire_tensions.tolist(),
            "wire_lengths_mm": (self.wire_lengths / MM).tolist(),
            "wire_slack": [bool(x) for x in self.wire_slack],
            "max_strain": self.max_strain,
            "s_mm": (self.s / MM).tolist(),
            "backbone_mm": (self.positions / MM).tolist(),
            "disks_mm": (self.disk_positions / MM).tolist(),
            "wire_paths_mm": [(p / MM).tolist() for p in self.wire_paths],
        }


def _shape_from_state(values: dict, lazy: dict) -> Shape:
    return Shape(_lazy=lazy, **values)


def discrete_curvatures(s: NDArray[np.float64], rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Curvature vectors from consecutive frames (rotation-vector difference / ds), (n, 3)."""
    from ._assemble import curvatures_from_frames

    return curvatures_from_frames(s, rotations)


def section_bends(
    catheter: Catheter, s: NDArray[np.float64], rotations: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-section bending angle and direction from sampled frames (rad, rad).

    Each section's bend is the relative rotation between the frames at its start and end
    (samples must contain the section ends); the direction is measured in the start frame.
    """
    ends = catheter.section_ends
    idx_end = np.searchsorted(s, ends - 1e-12)
    idx_end = np.clip(idx_end, 0, len(s) - 1)
    if np.any(np.abs(s[idx_end] - ends) > 1e-9):
        raise ValueError("shape samples must include every section end")
    idx_start = np.concatenate([[0], idx_end[:-1]])
    rel = np.einsum("nji,njk->nik", rotations[idx_start], rotations[idx_end])
    return bend_from_rotation(rel)


OnFailure = Literal["raise", "flag"]


class Model(ABC):
    """Base of every model: validates input, times the solve, enforces honesty.

    Subclasses set ``name``, ``capabilities``, ``Options`` (a frozen dataclass of numerical
    settings), ``assumptions`` and ``references``, and implement :meth:`_solve`.
    """

    name: ClassVar[str]
    capabilities: ClassVar[Capabilities] = Capabilities()
    Options: ClassVar[type] = type(None)
    assumptions: ClassVar[tuple[str, ...]] = ()
    references: ClassVar[tuple[str, ...]] = ()

    def __init__(self, catheter: Catheter, options: Any = None, **option_values: Any) -> None:
        self.catheter = catheter
        if options is not None and option_values:
            raise ModelInputError(f"model {self.name!r}: give an options object or keywords, not both")
        if options is None:
            allowed = [f.name for f in fields(self.Options)] if self.Options is not type(None) else []
            unknown = sorted(set(option_values) - set(allowed))
            if unknown:
                raise ModelInputError(
                    f"model {self.name!r}: unknown option {', '.join(unknown)} "
                    f"(options: {', '.join(allowed) or 'none'})"
                )
            try:
                options = self.Options(**option_values) if allowed else None
            except (TypeError, ValueError) as exc:
                raise ModelInputError(f"model {self.name!r}: {exc}") from None
        self.options = options

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.catheter.name!r}, {self.options!r})"

    # --- the interface ----------------------------------------------------------------------
    def solve(
        self,
        actuation: Actuation,
        *,
        initial_guess: Shape | None = None,
        on_failure: OnFailure = "raise",
    ) -> Shape:
        """Equilibrium shape for ``actuation``.

        Parameters
        ----------
        actuation : Actuation
        initial_guess : Shape, optional
            A previous solution of this model to warm-start from.
        on_failure : {"raise", "flag"}
            A solve that misses its tolerance raises :class:`ConvergenceError` (default) or is
            returned with ``info.converged = False``.

        Raises
        ------
        ModelInputError
            An actuation this model cannot honour.
        ConvergenceError
            Not converged (with ``on_failure="raise"``), or a non-finite result (always).
        """
        control = self.check_actuation(actuation)
        if on_failure not in ("raise", "flag"):
            raise ModelInputError(f"model {self.name!r}: on_failure must be 'raise' or 'flag', got {on_failure!r}")
        from .compile_clock import compile_seconds

        compiled = compile_seconds()
        start = time.perf_counter()
        try:
            shape = self._solve(actuation, control, initial_guess)
        except (ModelInputError, ConvergenceError):
            raise
        except Exception as exc:  # a numerical failure is never bad input (see numerical_failure)
            raise numerical_failure(self.name, "solve", exc) from exc
        elapsed = time.perf_counter() - start
        in_solve = compile_seconds() - compiled  # the first call's kernel compilation is not the solve's
        shape = shape.replace(actuation=actuation, info=replace(
            shape.info, solve_time=max(elapsed - in_solve, 0.0)))
        shape = self.gate(shape)
        shape = shape.with_info(compile_time=compile_seconds() - compiled)  # the gate's kernels too
        if not shape.info.converged and on_failure == "raise":
            raise ConvergenceError(
                f"model {self.name!r} did not converge: {shape.info.message}"
                + (f" (residual {shape.info.residual:.3g}, tolerance {shape.info.tolerance:.3g})"
                   if shape.info.residual > shape.info.tolerance else ""),
                shape,
            )
        return shape

    #: The solve spends its time in numba kernels that release the GIL, so :meth:`solve_batch`
    #: runs chunks of rows in threads (in parallel on several cores).
    parallel_batch: ClassVar[bool] = False
    #: :meth:`solve_batch` warm-starts each row from the previous one; a model whose answer
    #: depends on its start beyond 1e-9 m within its own tolerance solves every row cold, so
    #: that a batch row is the single solve.
    batch_warm_start: ClassVar[bool] = True

    #: The model's wires follow the backbone at their routing offset (the plausibility gate then
    #: also checks that no wire folds back on itself); False for chord-routed models.
    offset_routing: ClassVar[bool] = False

    def gate(self, shape: Shape) -> Shape:
        """The plausibility gate and the warnings (:mod:`._gate`), applied to every solve.

        A non-finite result raises :class:`ConvergenceError` (there is no usable shape); an
        implausible one comes back with ``info.converged = False`` and the failed check as its
        message; a converged one gets its ``info.warnings``.
        """
        from . import _gate

        reason = _gate.check(shape, offset_routing=self.offset_routing)
        if reason is not None and reason.startswith(_gate.NON_FINITE):
            flagged = shape.with_info(converged=False, message=reason)
            raise ConvergenceError(f"model {self.name!r}: {reason}", flagged)
        if reason is not None:
            if shape.info.converged:
                return shape.with_info(converged=False, message=f"implausible result: {reason}")
            return shape.with_info(message=f"{shape.info.message}; implausible result: {reason}")
        warnings = _gate.warnings_for(shape)
        if warnings:
            shape = shape.with_info(warnings=tuple(shape.info.warnings) + warnings)
        return shape

    def solve_path(
        self, actuations: Sequence[Actuation], *, on_failure: OnFailure = "raise"
    ) -> list[Shape]:
        """Quasi-static path: solve in order, each step warm-started from the previous state.

        For models with history (friction) this is where loading and unloading differ.
        """
        shapes: list[Shape] = []
        previous: Shape | None = None
        for actuation in actuations:
            previous = self.solve(actuation, initial_guess=previous, on_failure=on_failure)
            shapes.append(previous)
        return shapes

    def solve_batch(
        self,
        displacements: ArrayLike | None = None,
        tensions: ArrayLike | None = None,
        *,
        tip_forces: ArrayLike | None = None,
        tip_moments: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
    ) -> BatchResult:
        """Solve many actuations; row b of every array is one :class:`Actuation`.

        Parameters
        ----------
        displacements, tensions : array_like, shape (B, n_wires) or (n_wires,)
            As in :class:`Actuation` (NaN = not controlled that way).
        tip_forces, tip_moments : array_like, shape (B, 3) or (3,), optional
            Base frame, N and N·m.
        gravity : array_like, shape (3,), optional

        Returns
        -------
        BatchResult
            Rows that fail are flagged (``converged``, ``reasons``), never raised: a batch
            always comes back whole. Bad input (shapes, negative tensions) raises
            :class:`ModelInputError`.

        Notes
        -----
        This generic version solves the rows in order, each warm-started from the last
        converged row (neighbours in a sweep are close); models with a vectorized or parallel
        path override it with the same results.
        """
        rows = batch_actuations(self.catheter.wire_count, displacements, tensions, tip_forces,
                                tip_moments, gravity)
        shapes: list[Shape | None] = [None] * len(rows)
        reasons: list[str] = [""] * len(rows)

        def run(first: int, last: int) -> None:
            previous: Shape | None = None
            for b in range(first, last):
                try:
                    shape = self.solve(rows[b], initial_guess=previous, on_failure="flag")
                except ConvergenceError as exc:
                    shapes[b], reasons[b] = exc.shape, str(exc)
                    continue
                shapes[b] = shape
                if shape.info.converged and self.batch_warm_start:
                    previous = shape

        in_parallel(run, len(rows), threads=self.parallel_batch)
        return BatchResult.from_shapes(self.name, shapes, self.catheter, reasons)

    # --- task space -------------------------------------------------------------------------
    def jacobian(self, actuation: Actuation, wrt: str = "tensions", *, at: float | None = None,
                 shape: Shape | None = None) -> NDArray[np.float64]:
        """Derivative of the tip pose (or the pose at arc length ``at``) w.r.t. the wires, (6, n_wires).

        Rows 0-2: tip position, m per N (``wrt="tensions"``) or m per m (``"displacements"``);
        rows 3-5: tip rotation as a base-frame rotation vector, ``R(x + dx) ~= exp([J dx]x) R(x)``.
        ``shape``: this actuation's solution, if already solved (saves a solve).

        This generic version differences warm-started solves (:mod:`._derivatives`); models
        with exact derivatives override it and say so. Slack wires: see that module.

        Raises
        ------
        ModelInputError
            Bad ``wrt`` or ``at``.
        ConvergenceError
            The actuation itself does not solve.
        """
        from ._derivatives import finite_difference_jacobian

        self.check_actuation(actuation)
        return finite_difference_jacobian(self, actuation, wrt, at=at, shape=shape)

    def solve_tip(self, actuation: Actuation, *, initial_guess: Any = None) -> TipSolution:
        """Solve and differentiate in one go, for inverse-kinematics and control loops.

        The tip pose and its Jacobian w.r.t. the tensions (:meth:`jacobian`), without a Shape
        where the model has a leaner path; never raises for non-convergence (``converged``
        and ``reason`` say). ``initial_guess``: the ``state`` of a previous TipSolution (or a
        Shape). Check the final answer with :meth:`solve`, which applies the plausibility gate.
        """
        guess = initial_guess if isinstance(initial_guess, Shape) or initial_guess is None else None
        try:
            shape = self.solve(actuation, initial_guess=guess, on_failure="flag")
        except ConvergenceError as exc:
            n = self.catheter.wire_count
            return TipSolution(position=np.full(3, np.nan), rotation=np.full((3, 3), np.nan),
                               jacobian=np.full((6, n), np.nan), tensions=np.full(n, np.nan),
                               converged=False, reason=str(exc))
        if not shape.info.converged:
            return TipSolution(position=shape.tip_position, rotation=shape.tip_rotation,
                               jacobian=np.full((6, self.catheter.wire_count), np.nan),
                               tensions=shape.wire_tensions, converged=False, reason=shape.info.message,
                               state=shape)
        J = self.jacobian(actuation, "tensions", shape=shape)
        return TipSolution(position=shape.tip_position, rotation=shape.tip_rotation, jacobian=J,
                           tensions=shape.wire_tensions, converged=True, state=shape)

    def compliance(self, actuation: Actuation, *, at: float | None = None,
                   shape: Shape | None = None) -> NDArray[np.float64]:
        """Tip pose per tip force and tip moment (base frame), (6, 6): columns force (N), moment (N·m).

        Rows as :meth:`jacobian`. Only for models that take tip loads.
        """
        caps = self.capabilities
        if not (caps.tip_force and caps.tip_moment):
            raise ModelInputError(
                f"model {self.name!r} takes no tip loads, so it has no compliance; use e.g. 'cosserat'"
            )
        from ._derivatives import finite_difference_compliance

        self.check_actuation(actuation)
        return finite_difference_compliance(self, actuation, at=at, shape=shape)

    def inverse_bend(self, targets: Sequence[BendTarget], **kwargs: Any) -> InverseSolution:
        """Actuation that reaches per-section targets; closed form where the model has one.

        The generic numerical inverse for any model is :func:`activecath.kinematics.inverse.inverse`.
        """
        raise NotImplementedError(f"model {self.name!r} has no closed-form inverse")

    @abstractmethod
    def _solve(self, actuation: Actuation, control: WireControl, initial_guess: Shape | None) -> Shape:
        """Model-specific solve; ``control`` is the checked per-wire control."""

    # --- checks -------------------------------------------------------------------------------
    def check_actuation(self, actuation: Actuation) -> WireControl:
        """Refuse, with a clear error, anything this model cannot honour."""
        if not isinstance(actuation, Actuation):
            raise ModelInputError(f"model {self.name!r}: expected an Actuation, got {type(actuation).__name__}")
        control = actuation.control(self.catheter.wire_count)
        caps = self.capabilities
        checks = (
            (actuation.has_tip_force and not caps.tip_force, "tip_force", "tip forces"),
            (actuation.has_tip_moment and not caps.tip_moment, "tip_moment", "tip moments"),
            (actuation.gravity is not None and not caps.gravity, "gravity", "gravity"),
            (np.any(control.displaced) and not caps.displacement_control, "displacements",
             "displacement (pull) control"),
            (np.any(control.tensioned) and not caps.tension_control, "tensions", "tension control"),
            (actuation.wire_compliances is not None and not caps.wire_compliances, "wire_compliances",
             "a per-solve wire compliance"),
            (actuation.wire_friction is not None and not caps.wire_friction, "wire_friction",
             "wire friction along the routing"),
            (np.any(control.displaced) and np.any(control.tensioned) and not caps.mixed_control,
             "displacements", "mixed pull and tension control"),
        )
        for refused, field_name, what in checks:
            if refused:
                raise ModelInputError(
                    f"model {self.name!r} does not support {what} (actuation.{field_name}); "
                    f"use a model that does, e.g. 'cosserat'"
                )
        if actuation.wire_compliances is not None and actuation.wire_compliances.shape != (self.catheter.wire_count,):
            raise ModelInputError(
                f"actuation.wire_compliances has {actuation.wire_compliances.size} entries but the catheter has "
                f"{self.catheter.wire_count} wires"
            )
        if actuation.wire_friction is not None and actuation.wire_friction.sliding.shape != (self.catheter.wire_count,):
            raise ModelInputError(
                f"actuation.wire_friction has {actuation.wire_friction.sliding.size} wires but the catheter has "
                f"{self.catheter.wire_count}"
            )
        if actuation.gravity is not None and self.catheter.backbone.mass_per_length is None:
            raise ModelInputError(
                f"model {self.name!r}: actuation.gravity needs backbone.density_kg_m3 in the design"
            )
        return control


_FAILURE_WORDS = (
    ("LinAlgError", "a singular or ill-conditioned linear system"),
    ("FloatingPointError", "a floating-point overflow or invalid operation"),
    ("OverflowError", "a numerical overflow"),
    ("ZeroDivisionError", "a division by zero"),
    ("FatalError", "the physics engine refused the state"),
    ("MemoryError", "running out of memory"),
)


def numerical_failure(model: str, stage: str, exc: BaseException) -> ConvergenceError:
    """A numerical exception inside a solve as the project's :class:`ConvergenceError`.

    The message names the model and the stage and says in plain words what failed; the
    engine's own text stays on the exception chain (``__cause__``) for debugging, never in the
    message a user reads.
    """
    kind = type(exc).__name__
    words = next((w for k, w in _FAILURE_WORDS if k == kind), f"an internal numerical error ({kind})")
    return ConvergenceError(f"model {model!r}: numerical failure during {stage}: {words}")


def batch_arrays(
    wire_count: int,
    displacements: ArrayLike | None,
    tensions: ArrayLike | None,
    tip_forces: ArrayLike | None = None,
    tip_moments: ArrayLike | None = None,
    gravity: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
           NDArray[np.float64] | None]:
    """Batch inputs as checked arrays: pulls D and tensions T (B, n_wires; NaN = not controlled
    that way), tip forces and moments (B, 3), gravity (3,) or None — the rules of
    :class:`Actuation`, for every row at once (shared by every solve_batch)."""

    def rows(value: ArrayLike | None, width: int, name: str) -> NDArray[np.float64] | None:
        if value is None:
            return None
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != width:
            raise ModelInputError(f"solve_batch: {name} must have shape (B, {width}), got {np.shape(value)}")
        return arr

    D = rows(displacements, wire_count, "displacements")
    T = rows(tensions, wire_count, "tensions")
    F = rows(tip_forces, 3, "tip_forces")
    M = rows(tip_moments, 3, "tip_moments")
    sizes = {a.shape[0] for a in (D, T, F, M) if a is not None and a.shape[0] != 1}
    if len(sizes) > 1:
        raise ModelInputError(f"solve_batch: the arrays have different batch sizes {sorted(sizes)}")
    B = sizes.pop() if sizes else 1
    D = np.full((B, wire_count), np.nan) if D is None else np.broadcast_to(D, (B, wire_count)).copy()
    T = np.full((B, wire_count), np.nan) if T is None else np.broadcast_to(T, (B, wire_count)).copy()
    F = np.zeros((B, 3)) if F is None else np.broadcast_to(F, (B, 3)).copy()
    M = np.zeros((B, 3)) if M is None else np.broadcast_to(M, (B, 3)).copy()
    for name, arr in (("displacements", D), ("tensions", T)):
        if np.any(np.isinf(arr)):
            raise ModelInputError(f"solve_batch: {name} must be finite numbers (NaN = not controlled this way)")
    if np.any(T[np.isfinite(T)] < 0):
        raise ModelInputError("solve_batch: tensions must be >= 0 N (a wire cannot push)")
    both = np.isfinite(D) & np.isfinite(T)
    if np.any(both):
        b, i = np.argwhere(both)[0]
        raise ModelInputError(f"solve_batch: row {b}, wire {i + 1} has both a displacement and a tension; give one")
    for name, arr in (("tip_forces", F), ("tip_moments", M)):
        if not np.all(np.isfinite(arr)):
            raise ModelInputError(f"solve_batch: {name} must be finite numbers")
    g = None if gravity is None else _vector3("gravity", gravity)
    return D, T, F, M, g


def batch_actuations(
    wire_count: int,
    displacements: ArrayLike | None,
    tensions: ArrayLike | None,
    tip_forces: ArrayLike | None = None,
    tip_moments: ArrayLike | None = None,
    gravity: ArrayLike | None = None,
) -> list[Actuation]:
    """Rows of batch arrays as :class:`Actuation` objects (checked by :func:`batch_arrays`)."""
    D, T, F, M, g = batch_arrays(wire_count, displacements, tensions, tip_forces, tip_moments, gravity)
    return [Actuation(displacements=D[b], tensions=T[b], tip_force=F[b], tip_moment=M[b], gravity=g)
            for b in range(D.shape[0])]
