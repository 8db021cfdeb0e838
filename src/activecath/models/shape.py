"""The answer of every model: :class:`Shape` (backbone, wires, derived fields) and :class:`SolverInfo`.

A Shape is frozen: a model builds it once, through :func:`._assemble.assemble`, which also
gives it the rules for its derived fields (computed on first read, then kept).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.catheter import Catheter
from ..design.geometry import bend_from_rotation
from ..design.units import DEG, MM, MS
from .actuation import Actuation
from .state import ModelState

__all__ = ["DERIVED_FIELDS", "Shape", "SolverInfo"]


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
    samples (by the rules :mod:`._assemble` gives every Shape it builds), unless the model
    passed them (as values, or as callables of the shape that compute them), and then kept:
    building a Shape costs only what is read. Build a Shape with
    :func:`activecath.models.assemble`, not with ``Shape(...)`` (which has no rules).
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
    state: ModelState | None = field(default=None, repr=False)
    wire_routing: str = field(default="chord", repr=False)
    _lazy: dict = field(default_factory=dict, repr=False)
    #: field name -> the rule computing its default from the shape (given by ``_assemble``)
    _rules: Mapping[str, Callable[[Shape], Any]] = field(default_factory=dict, repr=False)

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
        state: ModelState | None = None,
        wire_routing: str = "chord",
        _lazy: Mapping[str, Any] | None = None,
        _rules: Mapping[str, Callable[[Shape], Any]] | None = None,
        **derived: Any,
    ) -> None:
        unknown = set(derived) - set(DERIVED_FIELDS)
        if unknown:
            raise TypeError(f"Shape: unknown field(s) {', '.join(sorted(unknown))}")
        if wire_routing not in ("offset", "chord"):
            raise ValueError(f"Shape: wire_routing must be 'offset' or 'chord', got {wire_routing!r}")
        if state is not None and not isinstance(state, ModelState):
            raise TypeError(f"Shape: state must be a ModelState or None, got {type(state).__name__}")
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
        setter(self, "_rules", _rules or {})

    def _derived(self, name: str) -> Any:
        # the cache of derived values is the one thing a Shape fills in after it is built
        lazy = self._lazy
        value = lazy.get(name)
        if value is None or callable(value):
            if callable(value):
                value = value(self)
            elif name in self._rules:
                value = self._rules[name](self)
            else:
                raise AttributeError(f"Shape.{name}: not given, and this Shape has no rules to derive it "
                                     "(build Shapes with activecath.models.assemble)")
            lazy[name] = value
        return value

    def _keep(self, name: str, value: Any) -> None:
        """Cache derived field ``name`` (for a rule that computes two fields at once)."""
        self._lazy[name] = value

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
        if changes.keys() <= _PLAIN_CHANGES:
            # what every solve does (its actuation, its info, twice): copy the fields, keep the
            # derived values, skip the checks of __init__ (nothing they check changes)
            new = object.__new__(Shape)
            setter = object.__setattr__
            for name in _FIELD_NAMES:
                setter(new, name, changes[name] if name in changes else getattr(self, name))
            setter(new, "_lazy", dict(self._lazy))
            return new
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "_lazy"}
        core = {"s", "positions", "rotations", "catheter"}
        lazy = {} if core & set(changes) else dict(self._lazy)  # a new backbone: the rules again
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


#: The fields of a Shape but its cache of derived values, in order.
_FIELD_NAMES = tuple(f.name for f in fields(Shape) if f.name != "_lazy")
#: Changes :meth:`Shape.replace` makes without rebuilding (they touch no rule and no check).
_PLAIN_CHANGES = frozenset({"info", "actuation"})


def _shape_from_state(values: dict, lazy: dict) -> Shape:
    return Shape(_lazy=lazy, **values)
