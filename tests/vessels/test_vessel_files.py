"""Vessel files: CSV/JSON/VTP read and written back; bad files get one-line errors naming row/field."""

from __future__ import annotations

import builtins
import json
import math

import numpy as np
import pytest

from activecath.studies.vessels import Vessel, VesselError, load_vessel, phantom, save_vessel

MM = 1e-3


def _rows(n=12, segment=True):
    lines = ["x_mm,y_mm,z_mm,radius_mm" + (",segment" if segment else "")]
    for i in range(n):
        phi = 0.1 * i
        label = "proximal" if i < 5 else "mid"
        lines.append(f"{20 * (1 - math.cos(phi)):.6f},0,{20 * math.sin(phi):.6f},{1.8 - 0.05 * i:.3f}"
                     + (f",{label}" if segment else ""))
    return lines


def test_csv_with_segments_reads_in_si(tmp_path):
    path = tmp_path / "arc.csv"
    path.write_text("# an arc of radius 20 mm\n" + "\n".join(_rows()) + "\n")
    v = load_vessel(path)
    assert v.name == "arc" and len(v.points) == 12
    assert v.points[-1] == pytest.approx(np.array([20 * (1 - math.cos(1.1)), 0, 20 * math.sin(1.1)]) * MM)
    assert v.radii[0] == pytest.approx(1.8 * MM)
    assert [g.name for g in v.segments] == ["proximal", "mid"]
    # 'proximal' runs from row 1 to the first 'mid' row (row 6, at phi = 0.5 on the 20 mm arc).
    assert v.segment("proximal").end == pytest.approx(20 * MM * 0.5, rel=1e-6)
    assert v.proximal_diameter == pytest.approx(3.6 * MM)


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_round_trip_through_a_file(tmp_path, suffix):
    v = phantom("lad")
    path = tmp_path / f"lad{suffix}"
    save_vessel(v, path)
    w = load_vessel(path)
    np.testing.assert_allclose(w.points, v.points, atol=1e-7)  # files hold 0.1 um
    np.testing.assert_allclose(w.radii, v.radii, atol=1e-7)
    assert [g.name for g in w.segments] == [g.name for g in v.segments]
    for a, b in zip(w.segments, v.segments, strict=True):
        assert a.start == pytest.approx(b.start, abs=1e-6) and a.end == pytest.approx(b.end, abs=1e-6)
    if suffix == ".json":
        assert w.bifurcation_angle == pytest.approx(v.bifurcation_angle, abs=1e-9)


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda r: r[:3] + ["1,2,abc,1.0,mid"] + r[4:], r"row 3 \(line 4\): z_mm = 'abc' is not a number"),
        (lambda r: r[:5] + ["1,2,3,-1.0,mid"] + r[6:], r"row 5 \(line 6\): radius_mm = -1 must be > 0"),
        (lambda r: r[:2] + ["1,2,3"] + r[3:], r"row 2 \(line 3\): 3 values for 5 columns"),
        (lambda r: ["x_mm,y_mm,z_mm,segment"] + [x.rsplit(",", 2)[0] + ",a" for x in r[1:]],
         "missing column radius_mm"),
        (lambda r: [r[0] + ",colour"] + [x + ",red" for x in r[1:]], "unknown column 'colour'"),
        (lambda r: r[:9] + [r[9].replace("mid", "proximal")] + r[10:],
         r"row 9: segment 'proximal' appears again after 'mid'"),
        (lambda r: r[:4], "3 rows; a centreline needs at least 6 points"),
        (lambda r: r[:3] + [r[2]] + r[4:], "rows 2 and 3 are the same point"),
        (lambda r: [], "empty"),
        (lambda r: r[:3] + ["1,2,inf,1.0,mid"] + r[4:], "z_mm = 'inf' must be finite"),
    ],
)
def test_bad_csv_files_name_the_row_and_field(tmp_path, edit, match):
    path = _write(tmp_path, "bad.csv", "\n".join(edit(_rows())) + "\n")
    with pytest.raises(VesselError, match=match) as info:
        load_vessel(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def _json(**changes):
    v = phantom("rca")
    data = json.loads(json.dumps({"name": "x", "points_mm": (v.points / MM).tolist(),
                                  "radius_mm": (v.radii / MM).tolist()}))
    data.update(changes)
    return json.dumps(data)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "expected a JSON object"),
        (_json(colour="red"), "colour: unknown key"),
        (json.dumps({"points_mm": [[0, 0, 0]] * 6}), "radius_mm: required key is missing"),
        (_json(radius_mm=[True] * 201), "radius_mm: booleans are not numbers"),
        (_json(points_mm=[[0, 0]] * 201), r"points_mm: expected a list of \[x, y, z\]"),
        (_json(radius_mm=[1.0] * 200 + [0.0]), r"radius_mm\[201\] = 0 must be > 0"),
        (_json(radius_mm=[1.0] * 7), "radius_mm has 7 values for 201 points_mm"),
        (_json(segments=[{"name": "a", "start_mm": 0}]), r"segments\[1\]: expected"),
        (_json(segments=[{"name": "a", "start_mm": 0, "end_mm": 500}]), "runs past the vessel's end"),
        (_json(format="other"), "format = 'other'"),
    ],
)
def test_bad_json_files_name_the_field(tmp_path, text, match):
    path = _write(tmp_path, "bad.json", text)
    with pytest.raises(VesselError, match=match) as info:
        load_vessel(path)
    assert "\n" not in str(info.value)


def test_unknown_names_suffixes_and_folders(tmp_path):
    with pytest.raises(VesselError, match="no such file and no phantom of that name.*lad, lcx, rca"):
        load_vessel("aorta")
    with pytest.raises(VesselError, match="unknown vessel format '.stl'"):
        load_vessel(_write(tmp_path, "v.stl", "solid"))
    with pytest.raises(VesselError, match="is a folder"):
        load_vessel(tmp_path)


def test_vtp_without_vtk_names_the_extra(tmp_path, monkeypatch):
    real_import = builtins.__import__

    def no_vtk(name, *args, **kwargs):
        if name.startswith("vtk"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_vtk)
    with pytest.raises(VesselError, match=r"needs the optional 'vtk' package: pip install 'activecath\[vtk\]'"):
        load_vessel(_write(tmp_path, "c.vtp", "<VTKFile/>"))


def _write_vtp(path, lines, radius_name="MaximumInscribedSphereRadius"):
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData, vtkPolyLine
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    points, radii, cells = vtkPoints(), [], vtkCellArray()
    for xyz, r in lines:
        line = vtkPolyLine()
        line.GetPointIds().SetNumberOfIds(len(xyz))
        for i, (p, ri) in enumerate(zip(xyz, r, strict=True)):
            line.GetPointIds().SetId(i, points.InsertNextPoint(*p))
            radii.append(ri)
        cells.InsertNextCell(line)
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetLines(cells)
    array = numpy_to_vtk(np.array(radii))
    array.SetName(radius_name)
    poly.GetPointData().AddArray(array)
    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(poly)
    writer.Write()


def test_vmtk_style_vtp_centreline(tmp_path):
    pytest.importorskip("vtkmodules")
    z = np.linspace(0.0, 30.0, 31)
    main = (np.c_[0 * z, 0 * z, z], np.full(31, 1.75))
    branch = (np.c_[0.5 * z, 0 * z, z], np.linspace(1.5, 1.0, 31))
    path = tmp_path / "centrelines.vtp"
    _write_vtp(path, [main, branch])
    v = load_vessel(path)
    assert v.length == pytest.approx(30 * MM, rel=1e-9) and v.radii[0] == pytest.approx(1.75 * MM)
    w = load_vessel(path, path=1)
    assert w.length == pytest.approx(30 * MM * math.hypot(1, 0.5), rel=1e-9)
    # The two paths share the root: each is the other's branch there.
    assert [b.s for b in v.branches] == [0.0] and v.branches[0].diameter == pytest.approx(2 * 1.5 * MM, rel=0.05)
    with pytest.raises(VesselError, match=r"path = 2: the centreline has 2 root-to-leaf path\(s\) \(0..1\)"):
        load_vessel(path, path=2)
    _write_vtp(tmp_path / "other.vtp", [main], radius_name="Radius")
    _write_vtp(tmp_path / "other.vtp", [main], radius_name="R_mm")
    with pytest.raises(VesselError, match="no point array 'MaximumInscribedSphereRadius' or 'radii'.*arrays: R_mm"):
        load_vessel(tmp_path / "other.vtp")
    _write_vtp(tmp_path / "other.vtp", [main], radius_name="Radius")
    assert load_vessel(tmp_path / "other.vtp", radius_array="Radius").radii[0] == pytest.approx(1.75 * MM)
    with pytest.raises(VesselError, match="not a VTK XML PolyData"):
        load_vessel(_write(tmp_path, "junk.vtp", "not xml at all"))


def test_smoothing_option_fits_noisy_points():
    rng = np.random.default_rng(1)
    phi = np.linspace(0.0, 1.0, 120)
    R = 20 * MM
    pts = np.c_[R * (1 - np.cos(phi)), np.zeros(120), R * np.sin(phi)] + rng.normal(0, 0.02 * MM, (120, 3))
    # The interpolating spline follows the noise, bending tighter than the lumen: refused.
    with pytest.raises(VesselError, match="bends tighter than its lumen radius at .* mm from the ostium"):
        Vessel(name="noisy", points=pts, radii=np.full(120, 1.5 * MM))
    # Noise 0.02 mm per coordinate: an RMS distance of 0.02 * sqrt(3) mm from the arc.
    fitted = Vessel(name="noisy", points=pts, radii=np.full(120, 1.5 * MM), smoothing=0.02 * math.sqrt(3) * MM)
    assert load_vessel(fitted) is fitted  # a Vessel is returned as is
    s = np.linspace(0.2, 0.8, 13) * fitted.length
    assert np.max(np.abs(fitted.curvature(s) * R - 1)) < 0.1
