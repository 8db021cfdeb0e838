"""What a large-deflection solve leaves for the next: :class:`LargeDeflectionState`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..state import ModelState
from ._elastica import EquivalentBar

if TYPE_CHECKING:  # pragma: no cover
    from ..model import Model

__all__ = ["LargeDeflectionState"]


@dataclass(frozen=True, slots=True)
class LargeDeflectionState(ModelState):
    """The solved equivalent bars (one per section or unit) and the wire tensions, N.

    The next solve starts its pull-control Newton from ``tensions``.
    """

    model: ClassVar[str] = "large_deflection"
    bars: tuple[EquivalentBar, ...]
    tensions: NDArray[np.float64]

    def mismatch(self, model: Model) -> str | None:
        return self.wrong_size("tensions", self.tensions, (model.catheter.wire_count,))
