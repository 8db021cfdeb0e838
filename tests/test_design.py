"""Design dataclasses: derived quantities and the layout contract."""

from __future__ import annotations

import math

import numpy as np
import pytest

from activecath import Backbone, Catheter, Material, Section, Wire
from activecath.design.units import MM


def test_liu2020_stiffnesses_match_errata(liu2020):
    # shared/notes/paper-errata.md: EI = 80 GPa * pi (0.6 mm)^4 / 64 = 5.09e-4 N m^2,
    # wire EA = 800 MPa * pi (0.3 mm)^2 / 4 = 56.5 N.
    assert liu2020.backbone.bending_stiffness == pytest.approx(80e9 * math.pi * 0.6e-3**4 / 64, rel=1e-12)
    assert liu2020.backbone.bending_stiffness == pytest.approx(5.09e-4, rel=1e-3)
    assert liu2020.wires[0].axial_stiffness == pytest.approx(56.5, rel=1e-3)
    # G = E / 2(1 + nu) with nu = 0.33; GJ = G * 2I.
    g = 80e9 / (2 * 1.33)
    assert liu2020.backbone.torsional_stiffness == pytest.approx(g * 2 * math.pi * 0.6e-3**4 / 64, rel=1e-12)


def test_liu2020_layout_is_five_plates_four_gaps(liu2020):
    # Errata: 5 plates of 1 mm (base included) and 4 gaps of 5 mm in 25 mm; flexible 20 mm.
    spans = liu2020.disk_spans / MM
    np.testing.assert_allclose(spans, [[0, 1], [6, 7], [12, 13], [18, 19], [24, 25]], atol=1e-12)
    assert liu2020.flexible_length == pytest.approx(20 * MM)
    np.testing.assert_allclose(liu2020.gap_spans[:, 1] - liu2020.gap_spans[:, 0], 5 * MM)


def test_wire_totals_and_compliance(liu2020):
    # Table I: wire 30 mm long = 25 mm inside + 5 mm free.
    np.testing.assert_allclose(liu2020.wire_total_lengths, 30 * MM)
    np.testing.assert_allclose(liu2020.wire_compliances, 30 * MM / liu2020.wires[0].axial_stiffness)


def test_tension_per_degree_is_linear_beam_law(liu2020):
    # theta = tau r L_flex / EI  ->  tau per degree = EI / (r L_flex) * pi / 180.
    ei = liu2020.backbone.bending_stiffness
    expected = ei / (2.5e-3 * 20e-3) * math.pi / 180
    np.testing.assert_allclose(liu2020.tension_per_degree, expected, rtol=1e-12)


def test_multi_section_layout(two_section):
    assert two_section.length == pytest.approx(0.4)
    assert len(two_section.disk_spans) == 21
    np.testing.assert_allclose(two_section.flexible_lengths, [0.2, 0.2])
    assert two_section.wires_through(1).tolist() == [3, 4, 5]
    assert two_section.wires_through(0).tolist() == [0, 1, 2, 3, 4, 5]
    assert two_section.disk_sections.tolist() == [0] * 11 + [1] * 10


def _catheter(**wire):
    bb = Backbone(outer_diameter=0.6e-3, material=Material(youngs_modulus=80e9))
    sec = Section(length=25e-3, disk_count=4, disk_thickness=1e-3, disk_diameter=6e-3)
    args = {"section": 0, "angle": 0.0, "routing_radius": 2.5e-3} | wire
    return Catheter(name="t", backbone=bb, sections=(sec,), wires=(Wire(**args),))


def test_wire_outside_disk_is_refused():
    with pytest.raises(ValueError, match=r"wires\[1\].routing_radius"):
        _catheter(routing_radius=3.5e-3)


def test_wire_to_missing_section_is_refused():
    with pytest.raises(ValueError, match=r"wires\[1\].section = 2"):
        _catheter(section=1)


def test_disks_that_do_not_fit_are_refused():
    bb = Backbone(outer_diameter=0.6e-3, material=Material(youngs_modulus=80e9))
    sec = Section(length=4e-3, disk_count=4, disk_thickness=1e-3, disk_diameter=6e-3)
    with pytest.raises(ValueError, match=r"sections\[1\]"):
        Catheter(name="t", backbone=bb, sections=(sec,), wires=(Wire(section=0, angle=0.0, routing_radius=2e-3),))


def test_non_positive_stiffness_is_refused():
    with pytest.raises(ValueError, match="youngs_modulus"):
        Material(youngs_modulus=0.0)


def test_wire_inside_the_backbone_is_refused():
    with pytest.raises(ValueError, match=r"wires\[1\].routing_radius_mm = 0.2: must exceed the backbone radius"):
        _catheter(routing_radius=0.2e-3)


def test_wire_modulus_needs_diameter():
    with pytest.raises(ValueError, match="youngs_modulus needs the wire diameter"):
        Wire(section=0, angle=0.0, routing_radius=2e-3, youngs_modulus=800e6)
