"""Many solves at once: :class:`BatchResult`, the checked batch inputs, and :class:`LazyRows`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.catheter import Catheter
from .actuation import Actuation, vector3
from .errors import ModelInputError
from .shape import Shape

__all__ = ["BatchResult", "LazyRows", "batch_actuations", "batch_arrays"]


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
    g = None if gravity is None else vector3("gravity", gravity)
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
