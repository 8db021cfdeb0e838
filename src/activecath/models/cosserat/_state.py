"""What a Cosserat solve leaves for the next: :class:`CosseratState`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from .._strategy import WarmState
from ..state import ModelState

if TYPE_CHECKING:  # pragma: no cover
    from ..model import Model

__all__ = ["CosseratState"]


@dataclass(frozen=True, slots=True)
class CosseratState(ModelState):
    """The shared strategy's warm start of a Cosserat solve: every resolution level's unknowns
    (base moment, N·m, and the wire tensions, N), taut set and Jacobian, and the sweep
    predictor's history (:class:`~activecath.models._strategy.WarmState`)."""

    model: ClassVar[str] = "cosserat"
    warm: WarmState

    @property
    def fine_guess(self) -> NDArray[np.float64]:
        """The unknowns of the level the reported result comes from (base moment, tensions)."""
        return self.warm.fine_guess

    def mismatch(self, model: Model) -> str | None:
        return self.wrong_size("unknowns", self.fine_guess, (3 + model.catheter.wire_count,))
