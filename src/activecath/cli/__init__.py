"""The command line, ``activecath``: one module per command, shared argument helpers in
:mod:`.args`, the parser and the dispatch in :mod:`.app`.

Only what a command needs is imported when it runs (see :mod:`.app`'s docstring); importing
this package imports nothing but the standard library.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """The ``activecath`` console script: parse ``argv``, run the command, return its exit status."""
    from .app import main as run

    return run(argv)
