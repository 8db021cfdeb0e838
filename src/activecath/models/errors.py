"""The errors every model raises: bad input, no solution, a model that cannot run here.

A model never lets an engine's own exception reach a user: :func:`numerical_failure` turns
a numerical failure inside a solve into a :class:`ConvergenceError` naming the model and the
stage, the engine's text kept on the exception chain only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .extras import ModelUnavailableError

if TYPE_CHECKING:  # pragma: no cover
    from .shape import Shape

__all__ = ["ConvergenceError", "ModelInputError", "ModelUnavailableError", "numerical_failure"]


class ModelInputError(ValueError):
    """An actuation or option a model cannot honour; the message names model and field."""


class ConvergenceError(RuntimeError):
    """A solve that did not meet its tolerance; ``shape`` holds the flagged last iterate."""

    def __init__(self, message: str, shape: Shape | None = None) -> None:
        super().__init__(message)
        self.shape = shape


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
