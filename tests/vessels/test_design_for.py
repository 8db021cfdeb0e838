"""``activecath design-for`` on each phantom, checked independently of the design code.

The checks use only the written design file, the JSON contract and the public API: a fresh
``cosserat`` model solves the reported tensions cold; the disk rims are rebuilt here from the
shape and placed in the vessel with the reported base frame.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from activecath import Actuation, get_model, load_design
from activecath.cli.app import main
from activecath.studies.vessels import phantom
from activecath.studies.vessels._design_for import (
    CLEARANCE_PER_SIDE,
    NITI_STRAIN_LIMIT,
    STAINLESS_304,
    WIRE_SAFETY_FACTOR,
)

MM = 1e-3
DEG = math.pi / 180


DATA = Path(__file__).parent / "data"  # measured-centreline fixtures (make_measured_centrelines.py)


def _run(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if "--json" in args and captured.out else captured)


def _rims(shape, cat):
    phi = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
    points = []
    for c, R, sec, (lo, hi) in zip(shape.disk_positions, shape.disk_rotations, cat.disk_sections, cat.disk_spans,
                                   strict=True):
        r = 0.5 * cat.sections[sec].disk_diameter
        for h in (-0.5 * (hi - lo), 0.5 * (hi - lo)):
            points.append(c + r * np.cos(phi)[:, None] * R[:, 0] + r * np.sin(phi)[:, None] * R[:, 1] + h * R[:, 2])
    return np.concatenate(points)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lad", "lcx", "rca"])
def test_design_fits_and_bends_as_reported(name, tmp_path, capsys):
    out = tmp_path / f"{name}.toml"
    code, d = _run(["design-for", name, "--out", str(out), "--json"], capsys)
    assert code == 0 and d["feasible"] is True and d["reasons"][0].startswith("binding:")
    vessel = phantom(name)
    cat = load_design(out)  # the written file is a valid design
    target = vessel.segment("proximal").end
    assert d["target_s_mm"] == pytest.approx(target / MM)
    assert cat.length == pytest.approx(target, abs=1e-9)

    # Disks fit the narrowest lumen on the path with 0.25 mm per side (radius linear between points).
    on_path = vessel.s <= target
    narrowest = 2 * min(vessel.radii[on_path].min(), float(vessel.radius(target)))
    assert d["narrowest_lumen_diameter_mm"] == pytest.approx(narrowest / MM, abs=1e-6)
    for sec in cat.sections:
        assert sec.disk_diameter + 2 * CLEARANCE_PER_SIDE <= narrowest + 1e-12

    # The required bends are the centreline's turning angles over the section spans.
    spans = np.array(d["section_spans_mm"]) * MM
    np.testing.assert_allclose(np.diff(spans, axis=1)[:, 0], [s.length for s in cat.sections], atol=1e-9)
    turning = [vessel.turning_angle(a, b) / DEG for a, b in spans]
    np.testing.assert_allclose(d["required_bend_deg"], turning, atol=1e-6)

    # Independent cold forward solve of the reported tensions on a fresh cosserat model.
    tensions = np.array(d["wire_tensions_n"])
    shape = get_model("cosserat", cat).solve(Actuation(tensions=tensions), on_failure="flag")
    assert shape.info.converged
    np.testing.assert_allclose(shape.bending_angles / DEG, d["required_bend_deg"], atol=0.05)
    np.testing.assert_allclose(shape.bending_directions[shape.bending_angles > 1 * DEG] / DEG,
                               np.array(d["bend_direction_deg"])[shape.bending_angles > 1 * DEG], atol=0.05)

    # Limits: backbone strain (NiTi default) and wire tension (304 stainless, ASTM A313).
    assert shape.max_strain <= NITI_STRAIN_LIMIT
    assert d["max_strain"] == pytest.approx(shape.max_strain, rel=1e-6)
    wire = cat.wires[0]
    breaking = STAINLESS_304["tensile_strength"] * math.pi / 4 * wire.diameter**2
    assert tensions.max() <= breaking / WIRE_SAFETY_FACTOR
    assert wire.youngs_modulus == pytest.approx(STAINLESS_304["youngs_modulus"])

    # In the vessel: base plate at the ostium, base frame as reported; every rim inside the lumen.
    F = np.array(d["base_frame"])
    np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(F[:, 2], vessel.tangent(0.0), atol=1e-9)
    world = vessel.position(0.0) + _rims(shape, cat) @ F.T
    assert np.min(vessel.wall_clearance(world)) >= 0.0
    tip_tangent = F @ shape.tip_rotation[:, 2]
    assert math.degrees(math.acos(min(1.0, float(tip_tangent @ vessel.tangent(target))))) < 0.05


@pytest.mark.slow
def test_base_liu2020_is_scaled_and_the_original_does_not_fit(tmp_path, capsys):
    code, d = _run(["design-for", "lad", "--base", "liu2020", "--out", str(tmp_path / "d.toml"), "--json"], capsys)
    assert code == 0
    base = load_design("liu2020")
    assert base.sections[0].disk_diameter == pytest.approx(6 * MM)  # Table I: 6 mm plates
    assert d["base"]["name"] == "liu2020" and d["base"]["fits"] is False
    assert "6 mm disks" in d["base"]["why"] and "does not fit" in d["base"]["why"]
    assert base.sections[0].disk_diameter > d["narrowest_lumen_diameter_mm"] * MM - 2 * CLEARANCE_PER_SIDE
    # Proportions kept: routing radius / disk diameter and disk thickness / disk diameter as in Table I.
    cat = load_design(tmp_path / "d.toml")
    k = cat.sections[0].disk_diameter / base.sections[0].disk_diameter
    assert cat.wires[0].routing_radius == pytest.approx(base.wires[0].routing_radius * k, abs=0.01 * MM)
    assert cat.sections[0].disk_thickness == pytest.approx(base.sections[0].disk_thickness * k, abs=0.01 * MM)


@pytest.mark.slow
def test_too_few_sections_is_infeasible_with_the_reason(tmp_path, capsys):
    out = tmp_path / "one.toml"
    code, d = _run(["design-for", "lad", "--sections", "1", "--out", str(out), "--json"], capsys)
    assert code == 3 and d["feasible"] is False
    # The bend that cannot be made is named: its section, span, angle, and where the catheter
    # leaves the lumen (inside that span).
    lumen = [r for r in d["reasons"] if "cannot be made in the lumen" in r]
    assert len(lumen) == 1 and lumen[0].startswith("section 1 (0.0-")
    where = float(lumen[0].split(" mm from the ostium (disk")[0].rsplit(" at ", 1)[1])
    a, b = d["section_spans_mm"][0]
    assert a <= where <= b + 1.0  # the tip's disk rims may reach 1 mm past the section's end
    assert d["min_wall_clearance_mm"] < 0
    assert len(load_design(out).sections) == 1  # the attempt is still a valid design file


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["lad", "--target", "aortic_root"], "no segment 'aortic_root'"),
        (["lad", "--sections", "0"], "sections must be an integer in 1..12"),
        (["lad", "--base", "nosuchdesign"], "no such file and no built-in design"),
        (["aorta"], "no such file and no phantom"),
        (["lad", "--target-mm", "400"], "target_mm must be > 0 and at most the vessel's length"),
        (["lad", "--target-mm", "10", "--target", "proximal"],
         "give a segment or a distance from the ostium, not both"),
        ([str(DATA / "cusp.csv")], "the lumen would overlap itself there"),
        ([str(DATA / "loop.csv")], "the lumen runs into itself"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(args, message, tmp_path, capsys):
    code = main(["design-for", *args, "--out", str(tmp_path / "x.toml")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "x.toml").exists()


def test_out_folder_is_refused_before_any_solve(tmp_path, capsys):
    assert main(["design-for", "lad", "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["design-for", "lad", "--out", str(tmp_path / "missing" / "d.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
