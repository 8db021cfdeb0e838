"""The three frozen phantoms and the ``activecath vessels`` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from activecath.cli.app import main
from activecath.studies.vessels import phantom, phantom_names
from activecath.studies.vessels._phantoms import RECIPES, build_phantom

MM = 1e-3


def test_three_phantoms_with_the_published_mean_anatomy():
    assert phantom_names() == ["lad", "lcx", "rca"]
    lad, lcx, rca = (phantom(n) for n in ("lad", "lcx", "rca"))
    # Dodge et al. 1992 means (mm) and Medrano-Gracia et al. 2016 means.
    assert lad.proximal_diameter == pytest.approx(3.7 * MM, abs=1e-4 * MM)
    assert lcx.proximal_diameter == pytest.approx(3.4 * MM, abs=1e-4 * MM)
    assert rca.proximal_diameter == pytest.approx(3.9 * MM, abs=1e-4 * MM)
    assert 2 * float(lad.radius(0.0)) == pytest.approx(4.5 * MM)
    assert 2 * float(lad.radius(lad.length)) == pytest.approx(1.9 * MM)
    for v in (lad, lcx):
        assert v.left_main_length == pytest.approx(10.5 * MM)
        assert math.degrees(v.bifurcation_angle) == pytest.approx(75.0, abs=0.05)
    assert rca.left_main_length is None and rca.bifurcation_angle is None


@pytest.mark.parametrize("name", sorted(RECIPES))
@pytest.mark.regression  # expected values are this project's own earlier output
def test_frozen_files_are_what_their_recipe_makes(name):
    """Regression: the files hold the generator's output for RECIPES (rewrite both together)."""
    frozen, fresh = phantom(name), build_phantom(name)
    np.testing.assert_allclose(frozen.points, fresh.points, atol=1e-7)  # files hold 0.1 um
    np.testing.assert_allclose(frozen.radii, fresh.radii, atol=1e-7)
    assert [g.name for g in frozen.segments] == [g.name for g in fresh.segments]
    for a, b in zip(frozen.segments, fresh.segments, strict=True):
        assert a.start == pytest.approx(b.start, abs=1e-7) and a.end == pytest.approx(b.end, abs=1e-7)


def test_vessels_command_lists_the_phantoms_with_key_numbers(capsys):
    assert main(["vessels", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["name"]: r for r in out["vessels"]}
    assert set(rows) == {"lad", "lcx", "rca"}
    lad, rca = rows["lad"], rows["rca"]
    assert lad["left_main_length_mm"] == pytest.approx(10.5)
    assert lad["proximal_diameter_mm"] == pytest.approx(3.7, abs=1e-4)
    assert lad["narrowest_diameter_mm"] == pytest.approx(1.9)
    assert lad["bifurcation_angle_deg"] == pytest.approx(75.0, abs=0.05)
    assert lad["length_mm"] == pytest.approx(125.0, abs=1e-3)
    assert lad["max_curvature_per_mm"] == pytest.approx(phantom("lad").max_curvature * MM)
    assert rca["left_main_length_mm"] is None and rca["bifurcation_angle_deg"] is None
    assert any("Dodge" in ref for ref in out["references"])
    assert main(["vessels"]) == 0
    text = capsys.readouterr().out
    assert "none (no left main)" in text and "lcx" in text


def test_vessels_command_on_a_file_and_on_a_bad_name(tmp_path, capsys):
    from activecath.studies.vessels import save_vessel

    path = tmp_path / "mine.csv"
    save_vessel(phantom("rca"), path)
    assert main(["vessels", str(path), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["vessels"]
    assert row["name"] == "mine" and row["proximal_diameter_mm"] == pytest.approx(3.9, abs=1e-3)
    assert main(["vessels", "aorta"]) == 2
    assert "no such file and no phantom" in capsys.readouterr().err
