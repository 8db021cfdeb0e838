"""The examples in the vessels package's docstrings run (STYLE.md: doctested examples)."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["activecath.studies.vessels._fitting", "activecath.studies.vessels._vessel",
                                  "activecath.studies.vessels._insertion_path"])
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
