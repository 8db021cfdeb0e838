"""What the inverse and task-space solves return: :class:`InverseSolution`, :class:`TipSolution`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..design.units import MM
from .actuation import Actuation
from .shape import Shape
from .state import ModelState

__all__ = ["InverseSolution", "TipSolution"]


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
    state : Shape or ModelState or None
        Pass as ``initial_guess`` to the next :meth:`Model.solve_tip` (or :meth:`Model.solve`).
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    tensions: NDArray[np.float64]
    converged: bool
    reason: str = ""
    state: Shape | ModelState | None = field(default=None, repr=False)
