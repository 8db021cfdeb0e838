"""The design keys calibration writes: validated, in SI inside, and written back unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import activecath as ac
from activecath.design.files import DesignError, catheter_from_dict, catheter_to_toml


def _design(**extra):
    wire = {"section": 1, "angle_deg": 0.0, "routing_radius_mm": 2.0}
    wire |= extra.pop("wire", {})
    return {"name": "t", "backbone": {"outer_diameter_mm": 1.0, "youngs_modulus_gpa": 10.0},
            "sections": [{"length_mm": 50.0, "disk_count": 5, "disk_diameter_mm": 6.0}], "wires": [wire]} | extra


def test_keys_in_si_and_round_trip(tmp_path):
    cat = catheter_from_dict(_design(wire={"series_compliance_mm_per_n": 0.5, "zero_offset_mm": -1.25},
                                     tracker={"rotation_vector_deg": [0.0, 0.0, 90.0],
                                              "translation_mm": [1.0, 2.0, 3.0], "marker_offset_mm": 8.0,
                                              "latency_s": 0.25}))
    assert cat.tracker.latency == 0.25
    assert cat.wires[0].series_compliance == pytest.approx(0.5e-3)
    assert cat.wires[0].zero_offset == pytest.approx(-1.25e-3)
    assert cat.wire_compliances[0] == pytest.approx(0.5e-3)  # inextensible wire: the series part alone
    np.testing.assert_allclose(cat.tracker.rotation @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(cat.tracker.translation, [1e-3, 2e-3, 3e-3])
    # marker = tip + offset along the tip tangent, then into the tracker frame
    marker = cat.tracker.markers_from_tips(np.zeros((1, 3)), np.eye(3)[None])
    np.testing.assert_allclose(marker[0], [1e-3, 2e-3, 3e-3 + 8e-3])
    path = tmp_path / "d.toml"
    catheter_to_toml(cat, path)
    assert ac.load_design(path) == cat


@pytest.mark.parametrize(("extra", "match"), [
    ({"wire": {"series_compliance_mm_per_n": -1.0}},
     r"wires\[1\].series_compliance_mm_per_n = -1.0: must be a number in \[0, 1000\]"),
    ({"wire": {"zero_offset_mm": float("nan")}}, r"wires\[1\].zero_offset_mm"),
    ({"tracker": {"translation_mm": [1.0, 2.0]}}, r"tracker.translation_mm"),
    ({"tracker": {"marker_offset_mm": "8"}}, r"tracker.marker_offset_mm"),
    ({"tracker": {"scale": 1.0}}, r"tracker.scale: unknown key"),
    ({"tracker": {"latency_s": float("inf")}}, r"tracker.latency_s"),
    ({"tracker": {"latency_s": 100.0}}, r"tracker.latency_s"),
])
def test_bad_keys_are_one_line_errors(extra, match):
    with pytest.raises(DesignError, match=match) as info:
        catheter_from_dict(_design(**extra))
    assert "\n" not in str(info.value)


def test_gravity_key_in_si_and_round_trip(tmp_path):
    # gravity is given in the tracker's frame; a replay gives the models R^T g (base frame)
    d = _design(tracker={"rotation_vector_deg": [0.0, 0.0, 90.0], "gravity_m_per_s2": [9.0, 0.0, -4.0]})
    d["backbone"]["density_kg_m3"] = 7800.0
    cat = catheter_from_dict(d)
    np.testing.assert_array_equal(cat.tracker.gravity, [9.0, 0.0, -4.0])
    # the rotation takes base -y to tracker x, so 9 along tracker x is -9 along base y
    np.testing.assert_allclose(cat.tracker.base_gravity, [0.0, -9.0, -4.0], atol=1e-14)
    path = tmp_path / "g.toml"
    catheter_to_toml(cat, path)
    again = ac.load_design(path)
    assert again == cat and again.backbone.material.density == 7800.0
    assert "gravity_m_per_s2" not in catheter_to_toml(catheter_from_dict(_design(tracker={})))


@pytest.mark.parametrize(("extra", "match"), [
    ({"tracker": {"gravity_m_per_s2": [0.0, 0.0]}}, r"tracker.gravity_m_per_s2"),
    ({"tracker": {"gravity_m_per_s2": [0.0, 0.0, -200.0]}}, r"tracker.gravity_m_per_s2"),
    ({"tracker": {"gravity_m_per_s2": [0.0, float("nan"), -9.8]}}, r"tracker.gravity_m_per_s2"),
    ({"tracker": {"gravity_m_per_s2": [0.0, 0.0, -9.8]}}, r"gravity_m_per_s2 needs backbone.density_kg_m3"),
])
def test_bad_gravity_is_a_one_line_error(extra, match):
    with pytest.raises(DesignError, match=match) as info:
        catheter_from_dict(_design(**extra))
    assert "\n" not in str(info.value)
