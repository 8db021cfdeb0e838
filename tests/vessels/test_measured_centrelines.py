"""Measured centrelines (noisy, unlabelled, branching, impossible): the fixtures in ``data/``.

The fixtures come from ``data/make_measured_centrelines.py`` (seeded; the geometry's sources are
named there). The reference for the measured LAD is the noise-free vessel it was drawn from
(``data/lad_truth.json``): smoothing must give back that vessel's lumen, within what 0.15 mm of
noise allows, not the noise's curvature.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from activecath.cli.app import main
from activecath.studies.vessels import VesselError, load_vessel, save_vessel
from activecath.studies.vessels._fitting import RESIDUAL_FRACTION, estimate_noise

MM = 1e-3
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def truth():
    return load_vessel(DATA / "lad_truth.json")


@pytest.fixture(scope="module")
def measured():
    return load_vessel(DATA / "lad_measured.csv")


def test_noise_estimate_recovers_the_noise_put_in():
    # 0.15 mm per coordinate on the points, 0.10 mm on the radii (make_measured_centrelines.py).
    raw = np.loadtxt(DATA / "lad_measured.csv", delimiter=",", skiprows=2)
    assert estimate_noise(raw[:, :3]) == pytest.approx(0.15, rel=0.15)
    assert estimate_noise(raw[:, 3]) == pytest.approx(0.10, rel=0.15)
    # A smooth curve sampled exactly has no noise (below the 1 um floor).
    assert estimate_noise(load_vessel("lad").points) < 1e-6


def test_measured_centreline_has_the_lumen_curvature_not_the_noise(measured, truth):
    # Interpolated, the noisy points bend tighter than the lumen (a bend radius below 1 mm):
    # such a lumen overlaps itself and is refused; smoothed by default, the curvature is the
    # vessel's own: within 30 % of the truth's largest (the sharpest turn, at the bifurcation,
    # is 2 mm long: 0.15 mm noise costs it some), and nowhere near the noise's.
    with pytest.raises(VesselError, match="bends tighter than its lumen radius"):
        load_vessel(DATA / "lad_measured.csv", smoothing=0.0)
    assert measured.max_curvature == pytest.approx(truth.max_curvature, rel=0.3)
    assert measured.length == pytest.approx(truth.length, rel=0.01)
    s = np.linspace(0.0, min(measured.length, truth.length), 400)
    assert float(np.max(np.linalg.norm(measured.position(s) - truth.position(s), axis=1))) < 0.5 * MM
    # The residual is reported and bounded by half the local radius.
    assert float(np.max(measured.fit_residuals / measured.radius(measured.s))) <= RESIDUAL_FRACTION
    assert measured.smoothing == pytest.approx(math.sqrt(3) * 0.15 * MM, rel=0.2)
    # Lumen numbers without labels: the narrowest lumen of the smoothed radii is the truth's
    # within 0.15 mm (the raw radii's minimum is biased low by about 2.5 sigma of the noise).
    assert measured.narrowest()[1] == pytest.approx(truth.narrowest()[1], abs=0.15 * MM)
    assert measured.proximal_diameter == pytest.approx(2 * float(np.mean(truth.radius(np.linspace(0, 5 * MM, 101)))),
                                                       abs=0.15 * MM)


def test_vessels_command_reports_smoothing_and_lumen_numbers(capsys):
    assert main(["vessels", str(DATA / "lad_measured.csv"), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["vessels"][0]
    assert row["max_curvature_per_mm"] < 0.3  # the truth's is 0.18 1/mm; the noise's 60
    assert row["proximal_diameter_mm"] is not None and row["narrowest_diameter_mm"] > 2.0
    assert 0 < row["fit_residual_max_of_radius"] <= RESIDUAL_FRACTION and row["smoothing_mm"] > 0.2


def test_segment_labels_survive_smoothing(tmp_path):
    # The measured CSV with labels added by hand: rows 0-59 proximal, 60-159 mid, 160- distal.
    lines = (DATA / "lad_measured.csv").read_text().splitlines()
    rows = [ln for ln in lines if ln and not ln.startswith("#")][1:]
    labels = ["proximal"] * 60 + ["mid"] * 100 + ["distal"] * (len(rows) - 160)
    path = tmp_path / "labelled.csv"
    path.write_text("x_mm,y_mm,z_mm,radius_mm,segment\n" + "\n".join(f"{r},{g}" for r, g in zip(rows, labels,
                                                                                                 strict=True)))
    auto = load_vessel(path)
    for v in (auto, load_vessel(path, smoothing=auto.smoothing)):  # estimated, or given: both shorten the curve
        assert v.length < 0.9 * float(np.sum(np.linalg.norm(np.diff(v.points, axis=0), axis=1)))
        assert [g.name for g in v.segments] == ["proximal", "mid", "distal"]
        # Each boundary is at its labelled row's own arc length on the smoothed curve.
        assert v.segments[0].end == pytest.approx(v.s[60]) and v.segments[1].end == pytest.approx(v.s[160])
        assert v.segments[2].end == pytest.approx(v.length, rel=1e-4)
        assert v.proximal_diameter == pytest.approx(2 * float(v.radius(0.0)), rel=1e-9)
    # A labelled vessel given a new smoothing keeps its segments on the same points.
    again = load_vessel(v, smoothing=1.05 * auto.smoothing)
    assert again.segments[1].end == pytest.approx(again.s[160])


def test_branching_vtk_gives_each_root_to_leaf_path(truth):
    pytest.importorskip("vtkmodules")
    lad = load_vessel(DATA / "branching.vtk")
    lcx = load_vessel(DATA / "branching.vtk", path=1)
    assert lad.length == pytest.approx(truth.length, rel=0.01)
    assert lcx.length < lad.length and lcx.name == "branching_path1"
    # They share the left main: each has the other as a branch where it leaves (7.0 mm, the
    # synthetic left main's length for seed 0).
    assert lad.branches[0].s == pytest.approx(7.0 * MM, abs=0.6 * MM)
    # The path ending nearest a point: the LCx's distal end.
    near = load_vessel(DATA / "branching.vtk", near=lcx.position(lcx.length) + 1e-4)
    assert near.name == "branching_path1"
    with pytest.raises(VesselError, match=r"path = 2: the centreline has 2 root-to-leaf path\(s\)"):
        load_vessel(DATA / "branching.vtk", path=2)


def test_vtk_refusals(tmp_path):
    pytest.importorskip("vtkmodules")
    bad = tmp_path / "grid.vtk"
    bad.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 1 1 1\n")
    with pytest.raises(VesselError, match="not a legacy VTK polydata file"):
        load_vessel(bad)
    loop = tmp_path / "ring.vtk"
    pts = "\n".join(f"{math.cos(a):.4f} {math.sin(a):.4f} 0" for a in np.linspace(0, 2 * math.pi, 9)[:-1])
    loop.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 8 double\n" + pts
                    + "\nLINES 1 10\n9 0 1 2 3 4 5 6 7 0\nPOINT_DATA 8\nSCALARS radii double 1\nLOOKUP_TABLE default\n"
                    + "0.1\n" * 8)
    with pytest.raises(VesselError, match="close a loop"):
        load_vessel(loop)


@pytest.mark.parametrize(("name", "words"), [
    ("cusp.csv", r"cusp.csv: vessel 'cusp': the centreline .* at 2\d\.\d mm from the ostium"),
    ("loop.csv", r"the lumen runs into itself: the centreline at \d+\.\d mm and at \d+\.\d mm"),
])
def test_impossible_lumens_are_refused_with_where(name, words, capsys):
    with pytest.raises(VesselError, match=words):
        load_vessel(DATA / name)
    assert main(["vessels", str(DATA / name)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_csv_save_says_what_it_drops(tmp_path, truth):
    lad = truth  # branches, and segment ends between its points
    dropped = save_vessel(lad, tmp_path / "lad.csv")
    assert any("branches" in d and "lcx" in d for d in dropped)
    assert any("segment ends" in d for d in dropped)
    assert save_vessel(lad, tmp_path / "lad.json") == ()
    back = load_vessel(tmp_path / "lad.json")
    assert [b.name for b in back.branches] == [b.name for b in lad.branches]
    assert [x for g in back.segments for x in (g.start, g.end)] == pytest.approx(
        [x for g in lad.segments for x in (g.start, g.end)])
    # The measured vessel keeps its smoothing in JSON and says it drops it in CSV.
    m = load_vessel(DATA / "lad_measured.csv")
    assert any("smoothing" in d for d in save_vessel(m, tmp_path / "m.csv"))
    save_vessel(m, tmp_path / "m.json")
    again = load_vessel(tmp_path / "m.json")
    assert again.smoothing == m.smoothing and again.radius_smoothing == m.radius_smoothing
    assert again.max_curvature == pytest.approx(m.max_curvature, rel=1e-6)


def test_target_mm_on_an_unlabelled_vessel(measured, capsys, tmp_path):
    from activecath.studies.vessels._vessel import resolve_target

    assert resolve_target(measured, target_s=45 * MM) == ("45 mm", 45 * MM)
    assert resolve_target(measured)[0] == "(whole vessel)"
    with pytest.raises(VesselError, match="target_mm must be > 0 and at most"):
        resolve_target(measured, target_s=-1 * MM)
    with pytest.raises(VesselError, match="not both"):
        resolve_target(load_vessel("lad"), "proximal", 10 * MM)
    assert main(["navigate", "liu2020", "lad", "--target-mm", "900", "--out", str(tmp_path / "n")]) == 2
    assert "target_mm must be" in capsys.readouterr().err
