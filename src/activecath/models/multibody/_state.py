"""What a multibody solve leaves for the next: :class:`MultibodyState`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..state import ModelState

if TYPE_CHECKING:  # pragma: no cover
    from ..model import Model

__all__ = ["MultibodyState"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MultibodyState(ModelState):
    """The chain's joint coordinates and the pull servos' set points of a solve.

    Attributes
    ----------
    qpos : ndarray (nq,)
        MuJoCo joint coordinates (unit quaternions for ball joints): the next solve starts here.
    tensions : ndarray (n_wires,)
        Wire tensions, N: the next static solve's first taut set and tensions, when its
        per-wire control modes are the same as ``mode``.
    ctrl : ndarray or None
        Servo set points the settle solver ramps from (None: not a static solve's state, e.g.
        a pull history's frame).
    mode : ndarray (n_wires,) of int or None
        The per-wire control modes of the solve (:class:`~activecath.models.actuation.WireControl`).
    """

    model: ClassVar[str] = "multibody"
    qpos: NDArray[np.float64]
    tensions: NDArray[np.float64]
    ctrl: NDArray[np.float64] | None = None
    mode: NDArray[np.int64] | None = None

    def mismatch(self, model: Model) -> str | None:
        nq = model.mj_model.nq  # type: ignore[attr-defined]
        reason = self.wrong_size("qpos", self.qpos, (nq,))
        if reason is None and not np.all(np.isfinite(self.qpos)):
            reason = "its qpos is not finite"
        return reason or self.wrong_size("tensions", self.tensions, (model.catheter.wire_count,))
