"""Slider ranges from closed forms, and the readout's numbers."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import activecath
from activecath import Actuation
from activecath.design.units import MM
from activecath.viewer.controls import control_ranges, nice_ceiling, readout_markdown


@pytest.mark.parametrize(("x", "expected"), [(0.7, 1.0), (1.0, 1.0), (1.01, 2.0), (15.99, 20.0),
                                             (3.1e-3, 5e-3), (50.0, 50.0), (51.0, 100.0)])
def test_nice_ceiling(x, expected):
    assert nice_ceiling(x) == pytest.approx(expected)


def test_nice_ceiling_refuses_non_positive():
    with pytest.raises(ValueError, match="> 0"):
        nice_ceiling(0.0)


def test_liu2020_ranges_from_the_beam_law():
    cat = activecath.load_design("liu2020")
    r = control_ranges(cat)
    # Linear beam law: tension for a bend theta with one wire, T = EI theta / (r L_flex).
    # Table I: E = 80 GPa, d = 0.6 mm (I = pi d^4 / 64), r = 2.5 mm, L_flex = 20 mm.
    EI = 80e9 * math.pi * 0.6e-3**4 / 64
    t90 = EI * (math.pi / 2) / (2.5e-3 * 20e-3)
    assert t90 == pytest.approx(15.99, abs=0.01)
    np.testing.assert_allclose(r.tension, 32.0)  # the 180 deg tension 31.98 N (ik's default maximum), to 0.1 N
    # Pull: r theta plus the wire's stretch at 32 N (30 mm of 0.3 mm wire at 800 MPa).
    stretch = 32.0 * 30e-3 / (800e6 * math.pi * 0.3e-3**2 / 4)
    assert 2.5e-3 * math.pi / 2 + stretch == pytest.approx(20.90e-3, abs=0.01e-3)
    np.testing.assert_allclose(r.pull, 50e-3)  # next of 1, 2, 5 x 10^k above 20.9 mm
    # Loads: EI theta / L^2 = 2.0 N and EI theta / L = 40 N mm, rounded up to 2 N and 50 N mm.
    assert r.tip_force == pytest.approx(2.0)
    assert r.tip_moment == pytest.approx(50e-3)


def test_readout_numbers_are_the_shapes():
    shape = activecath.get_model("constant_curvature", "liu2020").solve(Actuation(tensions=[3.0, 0.0, 0.0]))
    text = readout_markdown(shape)
    tip = [float(v) for v in re.search(r"tip \(mm\): ([^\n]+)", text).group(1).split(",")]
    np.testing.assert_allclose(tip, shape.tip_position / MM, atol=5e-4)
    tensions = [float(v) for v in re.search(r"tensions \(N\): ([^\n]+)", text).group(1).split(",")]
    np.testing.assert_allclose(tensions, shape.wire_tensions, atol=5e-4)
    assert "last solve failed" not in text
    assert "last solve failed: because" in readout_markdown(shape, "because").replace("**", "")


# --- issue 22 item 11: the tension range covers the default maximum; strain in % ---------------
def test_tension_slider_reaches_the_default_maximum():
    from activecath.kinematics.ik import default_max_tensions

    cat = activecath.load_design("liu2020")
    r = control_ranges(cat)
    # 180 deg with one wire, T = EI pi / (r L_flex) = 31.98 N (Table I numbers as above)
    EI = 80e9 * math.pi * 0.6e-3**4 / 64
    top = default_max_tensions(cat)
    np.testing.assert_allclose(top, EI * math.pi / (2.5e-3 * 20e-3), rtol=1e-3)
    assert np.all(r.tension >= top) and np.all(r.tension - top < 0.1)  # up to the 0.1 N step
    np.testing.assert_allclose(control_ranges(activecath.load_design("two_section")).tension, 125.0)


def test_readout_strain_in_percent_and_the_note():
    shape = activecath.get_model("constant_curvature", "liu2020").solve(Actuation(tensions=[5.0, 0.0, 0.0]))
    text = readout_markdown(shape, note="typed 40 brought to 32")
    percent = float(re.search(r"max strain: ([0-9.]+) %", text).group(1))
    assert percent == pytest.approx(100 * shape.max_strain, abs=1e-4)
    # closed form: strain = T r_w (d/2) / EI = 5 * 2.5e-3 * 0.3e-3 / (80e9 pi 0.6e-3^4 / 64) (Table I)
    assert percent == pytest.approx(0.7368, abs=1e-4)
    assert "**note**: typed 40 brought to 32" in text


def test_a_design_max_tension_is_the_slider_end_exactly():
    from dataclasses import replace

    cat = activecath.load_design("liu2020")
    odd = replace(cat, wires=tuple(replace(w, max_tension=34.4975) for w in cat.wires))  # as design-for writes
    np.testing.assert_allclose(control_ranges(odd).tension, 34.4975)  # not 34.5: above the design's limit
