"""Design files: the TOML contract, its validation messages, and the round trip."""

from __future__ import annotations

import copy
import tomllib

import pytest

import activecath as ac
from activecath.design.files import catheter_from_dict, catheter_to_toml, design_names, load_design

BASE = {
    "name": "x",
    "backbone": {"outer_diameter_mm": 0.6, "youngs_modulus_gpa": 80.0},
    "sections": [{"length_mm": 25.0, "disk_count": 4, "disk_thickness_mm": 1.0, "disk_diameter_mm": 6.0}],
    "wires": [{"section": 1, "angle_deg": 0.0, "routing_radius_mm": 2.5}],
}


def _with(path, value):
    data = copy.deepcopy(BASE)
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


def test_builtin_designs_are_listed_and_load():
    names = design_names()
    assert {"liu2020", "two_section", "liu2020_two_units"} <= set(names)
    for name in names:
        assert load_design(name).name == name
    assert load_design(None).name == ac.DEFAULT_DESIGN == "liu2020"


def test_liu2020_values_in_si(liu2020):
    assert liu2020.backbone.outer_diameter == pytest.approx(0.6e-3)
    assert liu2020.backbone.material.youngs_modulus == pytest.approx(80e9)
    assert liu2020.wires[1].angle == pytest.approx(2.0943951023931953)
    assert liu2020.wires[0].youngs_modulus == pytest.approx(800e6)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("wires", 0, "routing_radius_mm"), 4.5, r"wires\[1\].routing_radius_mm"),
        (("wires", 0, "routing_radius_mm"), -1.0, r"wires\[1\].routing_radius_mm = -1.0"),
        (("wires", 0, "section"), 2, r"wires\[1\].section = 2: no such section"),
        (("wires", 0, "section"), 0, r"wires\[1\].section = 0"),
        (("wires", 0, "friction_coefficient"), -0.1, r"wires\[1\].friction_coefficient"),
        (("wires", 0, "youngs_modulus_mpa"), 800.0, r"wires\[1\].youngs_modulus_mpa needs diameter_mm"),
        (("wires", 0, "free_length_mm"), -5.0, r"wires\[1\].free_length_mm"),
        (("wires", 0, "rooting_radius_mm"), 2.5, r"wires\[1\].rooting_radius_mm: unknown key"),
        (("backbone", "youngs_modulus_gpa"), 0.0, r"backbone.youngs_modulus_gpa = 0.0"),
        (("backbone", "youngs_modulus_gpa"), float("inf"), r"backbone.youngs_modulus_gpa"),
        (("backbone", "poisson_ratio"), 0.7, r"backbone.poisson_ratio = 0.7"),
        (("backbone", "inner_diameter_mm"), 0.6, r"backbone.inner_diameter_mm = 0.6 must be < outer_diameter_mm"),
        (("backbone", "density_kg_m3"), -1.0, r"backbone.density_kg_m3"),
        (("sections", 0, "disk_count"), 0, r"sections\[1\].disk_count = 0"),
        (("sections", 0, "disk_count"), 30, r"sections\[1\]: 30 disks"),
        (("sections", 0, "length_mm"), 0.0, r"sections\[1\].length_mm"),
        (("sections", 0, "disk_diameter_mm"), 4.0, r"wires\[1\].routing_radius_mm = 2.5: the wire must lie inside"),
        (("name",), "", r"name"),
    ],
)
def test_every_validation_rule_names_the_field(path, value, match):
    with pytest.raises(ac.DesignError, match=match) as info:
        catheter_from_dict(_with(path, value), source="d.toml")
    assert str(info.value).startswith("d.toml: ")
    assert "\n" not in str(info.value)


def test_missing_required_key_is_named():
    data = copy.deepcopy(BASE)
    del data["backbone"]["youngs_modulus_gpa"]
    with pytest.raises(ac.DesignError, match=r"backbone.youngs_modulus_gpa: required key is missing"):
        catheter_from_dict(data)


def test_unknown_top_level_key():
    with pytest.raises(ac.DesignError, match="colour: unknown key"):
        catheter_from_dict(BASE | {"colour": "red"})


def test_both_shear_laws_refused():
    with pytest.raises(ac.DesignError, match="poisson_ratio or shear_modulus_gpa"):
        catheter_from_dict(_with(("backbone", "shear_modulus_gpa"), 30.0) | {
            "backbone": BASE["backbone"] | {"shear_modulus_gpa": 30.0, "poisson_ratio": 0.3}})


def test_bad_files(tmp_path):
    with pytest.raises(ac.DesignError, match="no such file and no built-in design"):
        load_design(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(ac.DesignError, match="bad.toml: not valid TOML"):
        load_design(bad)


@pytest.mark.parametrize("name", ["liu2020", "two_section", "liu2020_two_units"])
def test_round_trip_through_toml(tmp_path, name):
    cat = load_design(name)
    path = tmp_path / f"{name}.toml"
    text = catheter_to_toml(cat, path)
    tomllib.loads(text)
    again = load_design(path)
    assert again == cat
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_written_design_is_readable_by_others(tmp_path, liu2020):
    import os
    import stat

    path = tmp_path / "d.toml"
    old = os.umask(0o022)
    try:
        catheter_to_toml(liu2020, path)
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


# --- strict values (issue 9 item 7) -----------------------------------------------------------
@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("sections", 0, "disk_count"), True,
         "sections[1].disk_count = true: must be an integer in [1, 10000] (a boolean is not a number)"),
        (("sections", 0, "disk_count"), 4.0,
         "sections[1].disk_count = 4.0: must be an integer in [1, 10000] (write it without a decimal point)"),
        (("sections", 0, "length_mm"), "25",
         'sections[1].length_mm = "25": must be a number > 0 (text is not a number: write 25 without quotes)'),
        (("backbone", "youngs_modulus_gpa"), False, "backbone.youngs_modulus_gpa = false: must be a number > 0"),
        (("wires", 0, "section"), True, "wires[1].section = true: must be an integer >= 1"),
        (("wires", 0, "guided"), "yes", 'wires[1].guided = "yes": must be true or false'),
        (("wires", 0, "guided"), 1, "wires[1].guided = 1: must be true or false"),
        (("name",), 5, "name = 5: must be text in quotes"),
        (("wires", 0, "angle_deg"), 1e300, "wires[1].angle_deg = 1e+300: must be a number in [-360, 360]"),
        (("wires", 0, "angle_deg"), -360.5, "wires[1].angle_deg = -360.5: must be a number in [-360, 360]"),
        (("wires", 0, "angle_deg"), float("nan"), "wires[1].angle_deg = nan"),
        (("backbone", "elastic_strain_limit_percent"), 0.0,
         "backbone.elastic_strain_limit_percent = 0.0: must be a number in (0, 100]"),
        (("wires", 0, "elastic_strain_limit_percent"), 150.0,
         "wires[1].elastic_strain_limit_percent = 150.0: must be a number in (0, 100]"),
        (("wires", 0, "max_tension_n"), -1.0, "wires[1].max_tension_n = -1.0: must be a number > 0"),
        (("wires", 0, "max_tension_n"), "10", 'wires[1].max_tension_n = "10": must be a number > 0'),
    ],
)
def test_strict_values_are_refused_with_field_value_and_range(path, value, needle):
    with pytest.raises(ac.DesignError) as info:
        catheter_from_dict(_with(path, value), source="d.toml")
    message = str(info.value)
    assert message.startswith("d.toml: ") and "\n" not in message
    assert needle in message


def test_integers_are_numbers_and_the_limits_load_in_si():
    data = _with(("sections", 0, "length_mm"), 25)  # a TOML integer is a number
    data["backbone"]["elastic_strain_limit_percent"] = 4
    data["wires"][0] |= {"max_tension_n": 12.5, "elastic_strain_limit_percent": 2.5}
    cat = catheter_from_dict(data)
    assert cat.sections[0].length == pytest.approx(25e-3)
    assert cat.backbone.material.elastic_strain_limit == pytest.approx(0.04)
    assert cat.wires[0].max_tension == 12.5
    assert cat.wires[0].elastic_strain_limit == pytest.approx(0.025)


def _two_wires(first, second):
    data = copy.deepcopy(BASE)
    data["wires"] = [BASE["wires"][0] | first, BASE["wires"][0] | second]
    return data


@pytest.mark.parametrize(
    ("first", "second", "gap"),
    [
        ({"angle_deg": 0.0}, {"angle_deg": 0.0}, "0 mm apart"),
        ({"angle_deg": 0.0}, {"angle_deg": 360.0}, "mm apart"),
        ({"angle_deg": -180.0}, {"angle_deg": 180.0}, "mm apart"),
        # Wrap-around: 359 deg and 1 deg at 2.5 mm are 2 * 2.5 * sin(1 deg) = 0.0873 mm apart,
        # closer than the 0.3 mm wires' hole diameter.
        ({"angle_deg": 359.0, "diameter_mm": 0.3}, {"angle_deg": 1.0, "diameter_mm": 0.3}, "0.08726 mm apart"),
    ],
)
def test_wires_in_the_same_hole_are_refused_naming_both(first, second, gap):
    with pytest.raises(ac.DesignError) as info:
        catheter_from_dict(_two_wires(first, second), source="d.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("d.toml: ")
    assert "wires[1] (angle_deg" in message and "wires[2] (angle_deg" in message
    assert gap in message and "hole centres must be" in message


def test_wires_a_hole_apart_are_accepted():
    # 0.3 mm wires at 2.5 mm: 8 deg apart is 2 * 2.5 * sin(4 deg) = 0.349 mm > 0.3 mm.
    catheter_from_dict(_two_wires({"angle_deg": 0.0, "diameter_mm": 0.3}, {"angle_deg": 8.0, "diameter_mm": 0.3}))
    # 6 deg apart is 0.262 mm < 0.3 mm: the holes overlap.
    with pytest.raises(ac.DesignError, match=r"0.2617 mm apart: hole centres must be at least 0.3 mm apart"):
        catheter_from_dict(_two_wires({"angle_deg": 0.0, "diameter_mm": 0.3},
                                      {"angle_deg": 6.0, "diameter_mm": 0.3}))
    # Same angle, different radii: different holes.
    catheter_from_dict(_two_wires({"angle_deg": 0.0, "routing_radius_mm": 2.5},
                                  {"angle_deg": 0.0, "routing_radius_mm": 1.5}))


def test_a_directory_is_not_a_design(tmp_path):
    with pytest.raises(ac.DesignError, match="is a directory, not a design file"):
        load_design(tmp_path)


def test_round_trip_with_newlines_unicode_and_limits(tmp_path, liu2020):
    from dataclasses import replace

    wires = tuple(replace(w, max_tension=12.5) for w in liu2020.wires)
    cat = replace(liu2020, name='Kathéter "β" — 2', description='line one\nline "two" \\ tab\t ünïcode ✓',
                  wires=wires)
    path = tmp_path / "d.toml"
    text = catheter_to_toml(cat, path)
    assert tomllib.loads(text)["description"] == cat.description
    again = load_design(path)
    assert again == cat
    assert again.description == cat.description and again.name == cat.name
    assert again.wires[0].max_tension == 12.5 and again.wires[0].elastic_strain_limit == pytest.approx(0.025)
    assert list(tmp_path.iterdir()) == [path]


def test_presets_carry_sourced_limits(liu2020, two_section):
    # The values and their sources are the comments in the design files.
    assert liu2020.backbone.material.elastic_strain_limit == pytest.approx(0.04)
    assert all(w.elastic_strain_limit == pytest.approx(0.025) and w.max_tension is None for w in liu2020.wires)
    assert all(w.max_tension == 125.0 and w.elastic_strain_limit == pytest.approx(0.005) for w in two_section.wires)
