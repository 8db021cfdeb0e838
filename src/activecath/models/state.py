"""What one solve leaves for the next: :class:`ModelState`, one frozen subclass per model.

A model that warm-starts puts its state in ``Shape.state`` (and ``TipSolution.state``); the
next solve takes it back as ``initial_guess`` (the Shape, or the state itself).
:meth:`Model.solve <activecath.models.model.Model.solve>` resolves the guess once, by these
rules:

- ``None``: a cold start.
- a :class:`ModelState`: it must be this model's (its class, ``Model.State``) and fit this
  model (:meth:`ModelState.mismatch`), else :class:`~.errors.ModelInputError` — a state is
  something a program hands on, and a wrong one is a bug to report, not to hide.
- a :class:`~.shape.Shape` of this model and design: its state (checked as above; one that
  does not fit gives a cold start). A Shape of another model or another design gives no warm
  state (a model may still seed from its geometry and tensions, as ``cosserat`` does). Either
  way the solve announces it: ``info.extra["initial_guess"]`` says why the guess gave no
  warm state.

States are frozen: nothing changes a state (or the Shape holding it) after it is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # pragma: no cover
    from .model import Model

__all__ = ["ModelState"]


@dataclass(frozen=True, slots=True)
class ModelState:
    """Base of every model's warm-start state (frozen; see the module docstring).

    Subclasses set ``model`` (the registry name) and override :meth:`mismatch` where a state
    can be the wrong size for a model instance (another design, other options).
    """

    model: ClassVar[str] = ""

    def mismatch(self, model: Model) -> str | None:
        """Why this state cannot start a solve of ``model`` (a sentence), or None when it can."""
        return None

    @staticmethod
    def wrong_size(name: str, value: Any, expected: tuple[int, ...]) -> str | None:
        """The mismatch sentence for an array ``name`` whose shape is not ``expected``."""
        shape = getattr(value, "shape", None)
        return None if shape == expected else f"its {name} has shape {shape}, this model needs {expected}"
