"""Workspace sampling (activecath.kinematics.workspace): determinism, flagged samples, the reachable area of
a constant-curvature section against its closed-form surface, files and the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

import activecath as ac
from activecath.cli import app as cli
from activecath.kinematics import workspace
from activecath.studies import workspace_files

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")


@pytest.fixture(scope="module")
def cc_liu2020():
    return ac.get_model("constant_curvature", "liu2020")


def _columns_equal(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for key in a:
        if isinstance(a[key], list):
            assert a[key] == b[key], key
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_same_seed_same_table_other_seed_other_samples(cc_liu2020):
    first = workspace.sample(cc_liu2020, 16, seed=7)
    again = workspace.sample(cc_liu2020, 16, seed=7)
    _columns_equal(first.columns(), again.columns())
    other = workspace.sample(cc_liu2020, 16, seed=8)
    assert not np.allclose(other.tensions, first.tensions)
    # a prefix of the same sequence: N/2 samples are the first half of N
    half = workspace.sample(cc_liu2020, 8, seed=7)
    np.testing.assert_array_equal(half.tensions, first.tensions[:8])


def test_samples_fill_the_tension_box(cc_liu2020):
    ws = workspace.sample(cc_liu2020, 64, seed=0, max_tension=[3.0, 4.0, 5.0])
    assert ws.tensions.shape == (64, 3)
    assert np.all(ws.tensions >= 0.0) and np.all(ws.tensions <= np.array([3.0, 4.0, 5.0]))
    # stratified: every half of every axis holds half the points (a Sobol net, 64 = 2^6)
    for i, top in enumerate((3.0, 4.0, 5.0)):
        assert np.sum(ws.tensions[:, i] < top / 2) == 32


def _cc_section_area(cat, max_tension: float) -> float:
    """Closed-form reachable tip area of one constant-curvature section (the paper's circular
    arc over the section length L) whose three wires at 120 deg each carry up to ``max_tension``.

    By the linear beam law (Rucker & Webster 2011) a wire of tension t at radius r bends the
    section by t r L_flex / EI toward the wire, so the bend vectors reachable form the regular
    hexagon spanned by the three wires' full pulls (circumradius R = T r L_flex / EI). The tip
    of an arc of turn theta toward beta is rho(theta) (cos beta, sin beta), z(theta) with
    rho = L (1 - cos theta) / theta, z = L sin theta / theta: a surface of revolution, area
    element rho |(rho', z')| dtheta dbeta, integrated over the hexagon by quadrature."""
    L = cat.length
    w = cat.wires[0]
    EI = cat.backbone.material.youngs_modulus * math.pi * cat.backbone.outer_diameter**4 / 64.0
    R = max_tension * w.routing_radius * cat.flexible_lengths[0] / EI
    inradius = R * math.cos(math.pi / 6)

    def element(t):
        rho = L * (1 - math.cos(t)) / t
        d_rho = L * (t * math.sin(t) - (1 - math.cos(t))) / t**2
        d_z = L * (t * math.cos(t) - math.sin(t)) / t**2
        return rho * math.hypot(d_rho, d_z)

    def reach(beta):  # the hexagon's boundary in polar form (rotation does not change the area)
        return inradius / math.cos((beta % (math.pi / 3)) - math.pi / 6)

    kinks = [math.pi / 6 * (2 * k + 1) for k in range(6)]
    return quad(lambda b: quad(element, 1e-12, reach(b))[0], 0, 2 * math.pi, points=kinks, limit=200)[0]


@pytest.mark.slow
def test_single_section_area_against_the_closed_form_surface(cc_liu2020):
    T = 20.0  # N per wire: bends up to about 113 deg
    ws = workspace.sample(cc_liu2020, 256, seed=0, max_tension=T)
    info = workspace.summary(ws, cc_liu2020.catheter)
    exact = _cc_section_area(cc_liu2020.catheter, T) / 1e-6  # mm^2
    assert info["reachable_area_mm2"] == pytest.approx(exact, rel=0.01)
    assert "reachable_volume_mm3" not in info and "a surface" in info["method"]
    assert abs(info["relative_change_from_half_samples"]) < 0.03


def test_multi_section_summary_is_sane():
    model = ac.get_model("constant_curvature", "liu2020_two_units")
    ws = workspace.sample(model, 64, seed=1, max_tension=2.0)  # bends below ~20 deg: a compact set
    info = workspace.summary(ws, model.catheter)
    L = model.catheter.length * 1e3
    assert info["samples"] == 64 and info["converged"] + info["flagged"] == 64
    assert 0 < info["reachable_volume_mm3"] <= info["convex_hull_volume_mm3"] <= 4 / 3 * math.pi * L**3
    assert 0 < info["voxel_mm"] < L and info["voxel_half_samples_mm"] > info["voxel_mm"]
    box = np.array([info["bounding_box_mm"]["min"], info["bounding_box_mm"]["max"]])
    assert np.all(np.abs(box) <= L * (1 + 1e-9))
    m = info["manipulability"]
    assert m["column"] == "manipulability_mm3_per_n3" and 0 < m["min"] <= m["median"] <= m["max"]


def test_flagged_samples_are_rows_with_a_reason():
    """two_section at its design's 125 N per wire: many samples curl the sections past what a
    routed wire can follow; those rows are flagged with the gate's reason, never dropped."""
    model = ac.get_model("constant_curvature", "two_section")
    ws = workspace.sample(model, 32, seed=0, max_tension=125.0)  # the design's limit, not the default box
    assert len(ws) == 32
    assert 0 < np.sum(~ws.converged) < 32
    bad = ~ws.converged
    assert all(ws.reasons[i] for i in np.flatnonzero(bad))
    assert all(not ws.reasons[i] for i in np.flatnonzero(~bad))
    assert np.all(np.isnan(ws.tip_positions[bad])) and np.all(np.isfinite(ws.tip_positions[~bad]))
    info = workspace.summary(ws, model.catheter)
    assert info["flagged"] == int(bad.sum()) and sum(info["flagged_reasons"].values()) == info["flagged"]
    # issue 22 item 5: grouped by kind (the numbers of each sample replaced), with an example each
    assert len(info["flagged_reasons"]) <= 3 < info["flagged"]
    kind = next(iter(info["flagged_reasons"]))
    assert "#" in kind and workspace.reason_kind(info["flagged_examples"][kind]) == kind


def test_files_and_the_viewer_reads_them(cc_liu2020, tmp_path):
    from activecath.viewer.overlays import load_workspace_points

    ws = workspace.sample(cc_liu2020, 16, seed=3)
    paths = workspace_files.write(ws, cc_liu2020.catheter, tmp_path / "out")
    table = pq.read_table(paths["workspace.parquet"])
    expected = ["sample_id", "tension_1_n", "tension_2_n", "tension_3_n", "tip_x_mm", "tip_y_mm", "tip_z_mm",
                "tip_tangent_x", "tip_tangent_y", "tip_tangent_z", "tip_bend_deg", "tip_bend_direction_deg",
                "bend_1_deg", "bend_direction_1_deg", "converged", "reason", "max_strain",
                "manipulability_mm2_per_n2"]
    assert table.column_names == expected and table.num_rows == 16
    np.testing.assert_allclose(table["tip_x_mm"].to_numpy(), ws.tip_positions[:, 0] * 1e3)
    summary = json.loads(paths["summary.json"].read_text())
    assert summary["samples"] == 16 and "reachable_area_mm2" in summary
    assert paths["workspace.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    points, converged = load_workspace_points(tmp_path / "out")
    assert points.shape == (16, 3) and converged.all()


@pytest.mark.parametrize(("kwargs", "field"), [({"samples": 4}, "samples"), ({"samples": 16, "seed": -1}, "seed"),
                                               ({"samples": 16, "max_tension": 0.0}, "max_tension")])
def test_bad_input_names_the_field(cc_liu2020, kwargs, field):
    from activecath.models.base import ModelInputError

    with pytest.raises(ModelInputError, match=field):
        workspace.sample(cc_liu2020, **kwargs)


def test_cli_workspace_json(tmp_path, capsys):
    out = tmp_path / "ws"
    code = cli.main(["workspace", "liu2020", "--samples", "16", "--seed", "2", "--out", str(out), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert code == 0
    assert info["samples"] == 16 and info["seed"] == 2 and set(info["files"]) == {
        "workspace.parquet", "summary.json", "workspace.png"}
    assert (out / "workspace.parquet").is_file()


def test_cli_workspace_bad_input(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert cli.main(["workspace", "liu2020", "--samples", "16", "--out", str(afile)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert cli.main(["workspace", "liu2020", "--samples", "2", "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "samples" in err
    assert not (tmp_path / "w").exists()  # nothing half-written


def test_cli_workspace_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["workspace", "--help"])
    assert exc.value.code == 0
    assert "--samples" in capsys.readouterr().out


def test_a_box_above_the_design_max_tension_is_refused(capsys, tmp_path):
    """Issue 22 item 8: --max-tension-n 500 on two_section (max_tension_n 125 N) was sampled as 125 N."""
    from activecath.cli import app as cli
    from activecath.models.base import ModelInputError

    code = cli.main(["workspace", "two_section", "--samples", "16", "--max-tension-n", "500",
                     "--out", str(tmp_path / "w")])
    err = capsys.readouterr().err
    assert code == 2 and "500 N is above wire 1's max_tension_n 125 N in design 'two_section'" in err
    assert not (tmp_path / "w").exists()
    with pytest.raises(ModelInputError, match="above its max_tension_n 125 N"):
        workspace.sample(ac.get_model("constant_curvature", "two_section"), 16, seed=0, max_tension=500.0)


# --- issue 22 item 5: a volume that converges, the change from the old value, the default box ---
def test_occupancy_volume_converges_to_a_known_volume():
    """Uniform points in the unit ball (volume 4 pi / 3): the estimate's bias is about half a
    voxel layer, and the voxel shrinks as N^(-1/3), so the error falls with the samples (unlike
    the volume of an alpha shape of fixed alpha on unevenly spread tips)."""
    rng = np.random.default_rng(4)
    errors = []
    for n in (4096, 32768, 262144):
        p = rng.normal(size=(n, 3))
        p *= rng.uniform(0.0, 1.0, (n, 1)) ** (1 / 3) / np.linalg.norm(p, axis=1)[:, None]
        volume, h = workspace.occupancy_volume(p)
        errors.append(abs(volume / (4 / 3 * math.pi) - 1.0))
        assert h == pytest.approx((16 * 4 / 3 * math.pi / n) ** (1 / 3), rel=0.05)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.12
    assert errors[1] / errors[2] > 1.5  # about halved with the voxel edge


def test_relative_change_is_divided_by_the_old_value_and_the_error_is_stated():
    model = ac.get_model("constant_curvature", "liu2020_two_units")
    ws = workspace.sample(model, 64, seed=1, max_tension=2.0)
    info = workspace.summary(ws, model.catheter)
    new, old = info["reachable_volume_mm3"], info["reachable_volume_half_samples_mm3"]
    assert info["relative_change_from_half_samples"] == pytest.approx((new - old) / old, rel=1e-12)
    assert info["estimated_error"] == pytest.approx(abs(new - old), rel=1e-12)
    assert info["size_converged"] == (abs(new - old) / old <= 0.05)


def test_default_box_folds_no_wire():
    """two_section: EI = 0.010183 N m^2, every wire at r = 10 mm. Section 1 carries its own
    three wires and section 2's: two wires 120 deg apart in each group, both groups toward the
    same side, give a moment of 2 T r at a corner; the fold limit kappa = 1/r then gives
    T = EI / (2 r^2) = 50.915 N (closed form), below the design's 125 N breaking load."""
    cat = ac.load_design("two_section")
    np.testing.assert_allclose(workspace.default_box(cat), 0.010183001347713275 / (2 * 0.01**2), rtol=1e-9)
    ws = workspace.sample(ac.get_model("constant_curvature", cat), 64, seed=0)
    assert not any("fold back" in why for why in ws.reasons)
    np.testing.assert_allclose(ws.max_tensions, workspace.default_box(cat))


def test_manipulability_colours_spread():
    pytest.importorskip("matplotlib")
    from matplotlib.colors import Normalize

    values = np.random.default_rng(0).lognormal(0.0, 2.5, 2000)  # decades apart, as the measure is
    spread = np.asarray(workspace_files.manipulability_norm(values)(values))
    q1, q3 = np.percentile(spread, [25, 75])
    assert q3 - q1 > 0.3
    linear = np.asarray(Normalize(values.min(), values.max())(values))
    assert np.subtract(*np.percentile(linear, [75, 25])) < 0.01  # what the plain scale made of it
