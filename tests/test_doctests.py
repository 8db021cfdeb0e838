"""The examples in the docstrings run (STYLE.md: doctested examples)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "activecath.design.units",
    "activecath.design.geometry",
    "activecath.models.actuation",
    "activecath.models.constant_curvature",
    "activecath.kinematics.ik",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
