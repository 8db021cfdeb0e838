"""The vessels' one error type (apart so that every module can raise it without importing the
:class:`~._vessel.Vessel` class)."""

from __future__ import annotations

__all__ = ["VesselError"]


class VesselError(ValueError):
    """A vessel that cannot be built or read; the message names the row, field or value."""
