"""Report files: numbers are the models' own, the paper's are printed exactly, writes are atomic."""

from __future__ import annotations

import csv
import json
import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath import models as registry
from activecath.cli.app import main
from activecath.design import fileio
from activecath.design.units import DEG, MM
from activecath.models.base import Actuation
from activecath.models.constant_curvature import ConstantCurvatureModel
from activecath.studies import figures as plots
from activecath.studies import report
from activecath.studies.compare import run_study
from activecath.studies.report import CSV_COLUMNS, LIU2020_TABLE_II, write_report

ANGLES = np.array([0.0, 5.0, 15.0, 30.0, 45.0, 60.0]) * DEG
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED_FILES = {"table.csv", "results.json", "report.md", "deflection.png", "shapes.png",
                  "pull_vs_angle.png", "tension_vs_angle.png"}


@pytest.fixture(scope="module")
def two_model_registry():
    # A second registry entry of the constant-curvature class with chord routing (a different
    # answer to compare with) and one that cannot be imported.
    saved = dict(registry._REGISTRY)
    registry._REGISTRY["cc_chord"] = "activecath.models.constant_curvature:ConstantCurvatureModel"
    registry._REGISTRY["missing"] = "activecath.models.does_not_exist:Nothing"
    yield
    registry._REGISTRY.clear()
    registry._REGISTRY.update(saved)


@pytest.fixture(scope="module")
def study(two_model_registry):
    return run_study("liu2020", angles=ANGLES, models=["constant_curvature", "cc_chord", "missing"],
                     model_options={"cc_chord": {"wire_path": "chord"}})


@pytest.fixture(scope="module")
def out(study, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("report")
    write_report(study, folder)
    return folder


_NUMBER = re.compile(r"[-+\u2212]?\d+(?:\.\d+)?")


def numbers_in(text: str) -> list[float]:
    """Every number written in ``text`` (generated prose is checked by its numbers, so that a
    rewording of a sentence does not break a test and a wrong number does)."""
    return [float(m.replace("\u2212", "-")) for m in _NUMBER.findall(text)]


def says(text: str, value: float, decimals: int) -> bool:
    """``text`` states ``value`` to ``decimals`` places (either sign convention of a difference)."""
    half = 0.5 * 10.0**-decimals * (1 + 1e-9)
    return any(abs(abs(x) - abs(value)) <= half for x in numbers_in(text))


def paragraph(text: str, *names: str) -> str:
    """The paragraphs of ``text`` that name all of ``names`` (model, column or design names),
    joined: where the numbers about those names must stand, whatever the sentences say."""
    found = [p for p in text.split("\n\n") if all(n in p for n in names)]
    assert found, f"no paragraph names {names}"
    return "\n\n".join(found)


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "table.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_files_written(out):
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES


def test_csv_is_long_form_with_units(out, study):
    rows = _rows(out)
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 3 * len(ANGLES)
    assert [r["model"] for r in rows[:: len(ANGLES)]] == ["constant_curvature", "cc_chord", "missing"]
    missing = [r for r in rows if r["model"] == "missing"]
    assert all(r["status"] == "unavailable" and "not available" in r["reason"] and r["wire_pull_mm"] == ""
               for r in missing)


def test_csv_and_json_numbers_are_the_models_direct_results(out, liu2020):
    rows = _rows(out)
    data = json.loads((out / "results.json").read_text())
    cases = {(c["model"], c["angle_deg"]): c for c in data["cases"]}
    for name, options in (("constant_curvature", {}), ("cc_chord", {"wire_path": "chord"})):
        model = ac.get_model("constant_curvature", liu2020, **options)
        for row in (r for r in rows if r["model"] == name):
            angle = float(row["angle_deg"]) * DEG
            # Recompute directly: the model's inverse, then its forward solve at those tensions.
            sol = model.inverse_bend([ac.BendTarget(angle=angle, direction=0.0)])
            shape = model.solve(Actuation(tensions=sol.tensions))
            expected = {
                "wire_pull_mm": shape.wire_displacements[0] / MM,
                "wire_shortening_mm": (liu2020.wire_inside_lengths[0] - shape.wire_lengths[0]) / MM,
                "wire_tension_n": shape.wire_tensions[0],
                "tip_x_mm": shape.tip_position[0] / MM,
                "tip_z_mm": shape.tip_position[2] / MM,
                "max_strain": shape.max_strain,
                "tip_angle_deg": shape.tip_bend[0] / DEG,
            }
            case = cases[(name, float(row["angle_deg"]))]
            for key, value in expected.items():
                assert float(row[key]) == pytest.approx(value, rel=1e-9, abs=1e-12), (name, key)
                assert case[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (name, key)
            np.testing.assert_allclose(case["backbone_mm"], shape.positions / MM, rtol=1e-9, atol=1e-12)
            assert row["converged"] == "True"


def test_json_has_models_assumptions_and_paper(out):
    data = json.loads((out / "results.json").read_text())
    entry = next(m for m in data["models"] if m["name"] == "constant_curvature")
    assert entry["assumptions"] == list(ac.model_class("constant_curvature").assumptions)
    assert data["paper"]["columns"][2]["printed"][4] == "2.610"
    assert data["paper"]["columns"][2]["errata"][0]["corrected_mm"] == 2.618


def test_paper_data_match_the_paper():
    # Table II of Liu, Xu, Qi ("The displacements of wire under the same bending angles"), as
    # printed in the paper; stored once, as package data beside the design.
    assert LIU2020_TABLE_II.angles_deg == (5.0, 15.0, 30.0, 45.0, 60.0)
    printed = [c.printed for c in LIU2020_TABLE_II.columns]
    assert printed == [
        ("0.243", "0.799", "1.693", "2.617", "3.695"),
        ("0.283", "0.880", "1.667", "2.472", "3.281"),
        ("0.218", "0.654", "1.308", "1.963", "2.610"),
    ]
    assert [c.counterpart for c in LIU2020_TABLE_II.columns] == ["multibody", "large_deflection",
                                                                 "constant_curvature"]
    assert "Table II" in LIU2020_TABLE_II.source
    # Errata: r theta at 60 deg = 2.5 mm * pi / 3 = 2.61799 mm.
    corrected, why = LIU2020_TABLE_II.columns[2].errata[4]
    assert corrected == pytest.approx(2.5 * math.pi / 3, abs=5e-4) and "typo" in why


def test_table_ii_is_stored_once_as_package_data():
    from importlib import resources

    data = json.loads((resources.files("activecath.design") / "builtin" / "liu2020_table2.json").read_text("utf-8"))
    assert report.PaperTable.from_dict(data) == LIU2020_TABLE_II
    assert not (Path(__file__).parent / "data" / "liu2020_table2.json").exists()


def test_report_shows_the_printed_values_exactly(out, study):
    text = (out / "report.md").read_text()
    section = text.split("## The paper's Table II beside ours")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 5
    for j, line in enumerate(rows):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert float(cells[0]) == LIU2020_TABLE_II.angles_deg[j]
        # Columns: angle, then (printed, ours, difference) per paper column.
        flagged = cells[7] if j == 4 else None
        assert cells[1] == LIU2020_TABLE_II.columns[0].printed[j]
        assert cells[4] == LIU2020_TABLE_II.columns[1].printed[j]
        if j == 4:
            assert flagged == "2.610 †"
        else:
            assert cells[7] == LIU2020_TABLE_II.columns[2].printed[j]
        # Ours beside the circular-arc column is constant_curvature's own number.
        ours = study.result("constant_curvature", j + 1).wire_shortening / MM
        assert cells[8] == f"{ours:.3f}"
        assert cells[9].startswith(f"{ours - LIU2020_TABLE_II.columns[2].values_mm[j]:+.3f}")
    note = paragraph(section, "†", LIU2020_TABLE_II.columns[2].label)
    assert says(note, 2.610, 3) and says(note, 2.5 * math.pi / 3, 3)  # printed, and r theta (errata)


def test_report_tables_and_unavailable_reason(out, study):
    text = (out / "report.md").read_text()
    assert "| `missing` | unavailable |" in text
    assert "No module named 'activecath.models.does_not_exist'" in text
    table = text.split("## Wire shortening inside the catheter (mm)")[1].split("\n## ")[0]
    row60 = next(line for line in table.splitlines() if line.startswith("| 60 |"))
    cc = study.result("constant_curvature", 5).wire_shortening / MM
    chord = study.result("cc_chord", 5).wire_shortening / MM
    assert row60 == f"| 60 | {cc:.3f} | {chord:.3f} | n/a |"


def test_discussion_is_generated_from_the_numbers(out, study):
    text = (out / "report.md").read_text().split("## Discussion")[1]
    cc = study.result("constant_curvature", 5)
    chord = study.result("cc_chord", 5)
    # The chords are shorter than the arcs: the chord model's shortening is the larger one.
    assert chord.wire_shortening > cc.wire_shortening
    spread = paragraph(text, "`constant_curvature`", "`cc_chord`", "mm (")
    assert says(spread, cc.wire_shortening / MM, 3) and says(spread, chord.wire_shortening / MM, 3)
    assert says(spread, 100 * (chord.wire_shortening / cc.wire_shortening - 1), 1)
    # the circular-arc column against constant_curvature, computed here from the two tables
    column = LIU2020_TABLE_II.columns[2]
    ours = [study.result("constant_curvature", j + 1).wire_shortening / MM for j in range(5)]
    fixed = [2.5 * math.pi / 3 if j == 4 else v for j, v in enumerate(column.values_mm)]  # errata: 2.618
    agreement = paragraph(text, "`constant_curvature`", column.label)
    assert says(agreement, max(abs(a - b) for a, b in zip(ours, column.values_mm, strict=True)), 3)
    assert says(agreement, max(abs(a - b) for a, b in zip(ours, fixed, strict=True)), 4)
    for assumption in ac.model_class("constant_curvature").assumptions:
        assert assumption in text
    assert "does_not_exist" in paragraph(text, "`missing`")
    # Against eq. (5) (r theta at 60 deg) and the linear beam law, computed here independently.
    r_theta = 2.5e-3 * math.pi / 3
    beam = (math.pi / 3) * 80e9 * math.pi * 0.6e-3**4 / 64 / (2.5e-3 * 20e-3)
    assert f"`cc_chord` {100 * (chord.wire_shortening / r_theta - 1):+.1f} %" in text
    assert f"`cc_chord` {100 * (chord.wire_tension / beam - 1):+.1f} %" in text
    assert f"`constant_curvature` {100 * (cc.wire_tension / beam - 1):+.1f} %" in text


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("name", sorted(report.FIGURE_NAMES))
def test_figures_are_valid_pngs(out, name):
    data = (out / name).read_bytes()
    width, height = _png_size(data)
    assert 500 <= width <= 3000 and 300 <= height <= 3000
    assert 10_000 < len(data) < 3_000_000
    assert data.endswith(b"IEND\xaeB`\x82")


def test_interrupted_render_leaves_no_files(study, tmp_path, monkeypatch):
    calls = []

    def failing_png(fig, dpi=110):
        calls.append(fig)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return b"png"

    monkeypatch.setattr(plots, "figure_png", failing_png)
    with pytest.raises(KeyboardInterrupt):
        write_report(study, tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_interrupted_write_leaves_only_whole_files(study, tmp_path, monkeypatch):
    folder = tmp_path / "r"
    folder.mkdir()
    for name in EXPECTED_FILES:
        (folder / name).write_bytes(b"old " + name.encode())
    new = report.render_report(study, figures=False)
    real_write = fileio.os.fdopen
    opened = []

    class HalfWriter:
        # Writes half the data, then the process is "interrupted".
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()
            return False

        def write(self, data):
            self.handle.write(data[: len(data) // 2])
            raise KeyboardInterrupt

    def fdopen(fd, mode):
        opened.append(fd)
        handle = real_write(fd, mode)
        return HalfWriter(handle) if len(opened) == 2 else handle

    monkeypatch.setattr(fileio.os, "fdopen", fdopen)
    with pytest.raises(KeyboardInterrupt):
        write_report(study, folder, figures=False)
    names = {p.name for p in folder.iterdir()}
    assert names == EXPECTED_FILES  # no temporary files left behind
    for name in EXPECTED_FILES:
        content = (folder / name).read_bytes()
        assert content in (b"old " + name.encode(), new.get(name)), name
    # The first file is new and whole, the interrupted second one is still the old one.
    assert (folder / "table.csv").read_bytes() == new["table.csv"]
    assert (folder / "results.json").read_bytes() == b"old results.json"


def test_summary_text(study):
    text = report.summary_text(study)
    assert "Wire shortening inside the catheter, mm (Table II)" in text
    assert "2.610†" in text and "paper:simulation" in text
    assert "missing: unavailable" in text
    # The CLI and the report share one table helper.
    from activecath.cli import solve as cli

    assert cli.text_table is report.text_table


def test_cli_compare(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["compare", "liu2020", "--models", "constant_curvature", "--angles", "0,30",
                 "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr()
    assert "report: " + str(out / "report.md") in printed.out
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    rows = _rows(out)
    assert [r["angle_deg"] for r in rows] == ["0.0", "30.0"]
    assert float(rows[1]["wire_shortening_mm"]) == pytest.approx(2.5 * math.pi / 6, rel=1e-12)


def test_cli_compare_errors(tmp_path, capsys):
    assert main(["compare", "--models", "nope", "--out", str(tmp_path / "x")]) == 2
    assert "unknown model 'nope'" in capsys.readouterr().err
    assert main(["compare", "--angles", "5,x", "--out", str(tmp_path / "x")]) == 2
    assert "--angles" in capsys.readouterr().err
    assert main(["compare", "--wire", "4", "--models", "constant_curvature", "--out", str(tmp_path / "x")]) == 2
    assert "wire must be 1..3" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


class InterruptingModel(ConstantCurvatureModel):
    """Raises KeyboardInterrupt on a bent case: a run interrupted mid-way."""

    name = "interrupting"

    def _solve(self, actuation, control, initial_guess):
        if np.max(control.value, initial=0.0) > 0.0:
            raise KeyboardInterrupt
        return super()._solve(actuation, control, initial_guess)


def test_cli_interrupted_mid_run_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(registry._REGISTRY, "interrupting", f"{__name__}:InterruptingModel")
    out = tmp_path / "cli"
    code = main(["compare", "--models", "constant_curvature,interrupting", "--angles", "0,30",
                 "--out", str(out)])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()


def test_cli_compare_out_is_a_file(tmp_path, capsys):
    target = tmp_path / "a_file"
    target.write_text("keep me")
    assert main(["compare", "--models", "constant_curvature", "--out", str(target)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert target.read_text() == "keep me"


def test_paper_columns_only_for_the_papers_design(liu2020):
    from dataclasses import replace

    assert report.paper_table_for(liu2020) is LIU2020_TABLE_II
    stiffer = replace(liu2020, backbone=replace(liu2020.backbone, outer_diameter=0.7e-3))
    assert report.paper_table_for(stiffer) is None
    study = run_study(stiffer, angles=[30 * DEG], models="constant_curvature")
    text = report.report_markdown(study)
    assert "Table II beside ours" not in text and "2.610" not in text


# --- loose ends of issue 9 item 8 --------------------------------------------------------------
def test_method_paragraph_says_what_each_method_did(liu2020):
    auto = run_study(liu2020, angles=[30 * DEG], models="constant_curvature")
    search = run_study(liu2020, angles=[30 * DEG], models="constant_curvature", method="search")
    intro = [report.report_markdown(s).split("## Models")[0] for s in (auto, search)]
    assert "`auto`" in intro[0] and "`search`" not in intro[0]
    assert "`search`" in intro[1] and "`auto`" not in intro[1]


def test_max_strain_units_are_unambiguous(out, study):
    rows = _rows(out)
    data = json.loads((out / "results.json").read_text())
    assert "fraction" in data["units"]["max_strain"] and data["units"]["max_strain_percent"].startswith("%")
    for row in rows:
        if row["max_strain"]:
            assert float(row["max_strain_percent"]) == pytest.approx(100 * float(row["max_strain"]), rel=1e-12)
    text = (out / "report.md").read_text()
    heading = next(line for line in text.splitlines() if line.startswith("## ") and "strain" in line)
    assert "%" in heading and "`max_strain`" in heading  # the table is in %, the CSV column a fraction


def _two_units_study():
    return run_study("liu2020_two_units", angles=np.array([10.0, 90.0]) * DEG, models="constant_curvature")


def test_deflection_figure_holds_the_tip_at_large_bends():
    # liu2020_two_units, wire 1 (section 1) to 90 deg: the straight distal unit reaches out
    # sideways, past the old fixed limits (0.75 of the length).
    study = _two_units_study()
    fig = plots.deflection_figure(study)
    direction = float(study.catheter.wire_angles[0])
    panels = fig.axes[:2]
    for k, ax in enumerate(panels):
        tip = study.result("constant_curvature", k).shape.positions[-1]
        u = (tip[0] * math.cos(direction) + tip[1] * math.sin(direction)) / MM
        z = tip[2] / MM
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        assert x0 < u < x1 and y0 < z < y1
    assert max(study.result("constant_curvature", 1).shape.positions[:, 0]) / MM > 0.75 * 49.0


def test_distance_panel_draws_the_reference_line(study):
    fig = plots.deflection_figure(study)
    panel = fig.axes[len(study.angles)]
    labels = [line.get_label() for line in panel.get_lines()]
    assert "constant_curvature (reference, 0)" in labels
    ref = next(line for line in panel.get_lines() if line.get_label().startswith("constant_curvature"))
    assert ref.get_linewidth() > 2 and ref.get_zorder() >= 3


def test_flagged_cases_are_never_used_as_results(study):
    from dataclasses import replace

    # Flag the 60 deg case of cc_chord as not converged: it must leave the discussion and the
    # figures (named in their note), and show marked in the tables.
    flagged = tuple(replace(c, status="not_converged", converged=False, reason="test flag")
                    if c.model == "cc_chord" and c.target_angle == ANGLES[-1] else c for c in study.results)
    s2 = replace(study, results=flagged)
    text = report.report_markdown(s2)
    chord = study.result("cc_chord", 5)
    assert f"{chord.wire_shortening / MM:.3f} (not converged)" in text
    discussion = text.split("## Discussion")[1]
    assert f"{chord.wire_shortening / MM:.3f} mm (`cc_chord`)" not in discussion
    flag = paragraph(discussion, "`cc_chord`", "test flag")
    assert "not_converged" in flag and says(flag, 60, 0)
    fig = plots.deflection_figure(s2)
    title = fig._suptitle.get_text()
    assert "cc_chord" in title and says(title, 60, 0)
    assert "60.000*" in report.summary_text(s2) or f"{chord.wire_shortening / MM:.3f}*" in report.summary_text(s2)


def test_warnings_reach_the_report(liu2020):
    # liu2020's wire: at 60 deg the beam-law tension 10.66 N strains it by 10.66 / 56.55 N = 18.8 %,
    # past its 2.5 % elastic limit (the design file's sourced value).
    study = run_study(liu2020, angles=[5 * DEG, 60 * DEG], models="constant_curvature")
    case = study.result("constant_curvature", 1)
    assert case.warnings == ("wire 1 strain 18.8 % exceeds its elastic limit 2.5 %",)
    assert study.result("constant_curvature", 0).warnings == ()  # 0.89 N: 1.6 %
    text = report.report_markdown(study)
    warned = paragraph(text.split("## Discussion")[1], case.warnings[0])
    assert "`constant_curvature`" in warned and says(warned, 60, 0)
    row = report.case_row(case)
    assert row["warnings"] == case.warnings[0]


# --- several designs in one report (issue 12 item 6) ---------------------------------------------
R2_ANGLES = np.array([0.0, 30.0, 60.0]) * DEG


def _variant_file(folder: Path, liu2020) -> Path:
    """liu2020 with its wires routed on 2.0 mm instead of 2.5 mm, as a design file."""
    from dataclasses import replace

    wires = tuple(replace(w, routing_radius=2.0e-3) for w in liu2020.wires)
    path = folder / "variant.toml"
    path.write_text(ac.catheter_to_toml(replace(liu2020, name="liu2020_r2", description="wires on 2 mm",
                                                wires=wires)))
    return path


@pytest.fixture(scope="module")
def two_designs(two_model_registry, tmp_path_factory, liu2020):
    from activecath.studies.compare import run_comparison

    variant = _variant_file(tmp_path_factory.mktemp("designs"), liu2020)
    comparison = run_comparison(["liu2020", variant], angles=R2_ANGLES, models=["constant_curvature", "cc_chord"],
                                model_options={"cc_chord": {"wire_path": "chord"}})
    folder = tmp_path_factory.mktemp("two_designs")
    write_report(comparison, folder)
    return comparison, folder


def test_two_designs_rows_follow_each_designs_closed_forms(two_designs, liu2020):
    # constant_curvature: shortening r theta (eq. (5)), tension theta EI / (r L_flex), for
    # r = 2.5 mm (liu2020) and 2.0 mm (the variant); EI and L_flex = 20 mm are shared.
    comparison, out = two_designs
    rows = _rows(out)
    assert tuple(rows[0]) == CSV_COLUMNS and CSV_COLUMNS[0] == "design"
    assert len(rows) == 2 * 2 * len(R2_ANGLES)
    assert [r["design"] for r in rows] == ["liu2020"] * 6 + ["liu2020_r2"] * 6
    data = json.loads((out / "results.json").read_text())
    assert [d["design"] for d in data["designs"]] == ["liu2020", "liu2020_r2"]
    ei = liu2020.backbone.bending_stiffness
    for design, r in (("liu2020", 2.5), ("liu2020_r2", 2.0)):
        cc = [row for row in rows if row["design"] == design and row["model"] == "constant_curvature"]
        cases = [c for c in data["cases"] if c["design"] == design and c["model"] == "constant_curvature"]
        for row, case, angle in zip(cc, cases, R2_ANGLES, strict=True):
            assert float(row["wire_shortening_mm"]) == pytest.approx(r * angle, rel=1e-12, abs=1e-15)
            assert case["wire_tension_n"] == pytest.approx(angle * ei / (r * 1e-3 * 20e-3), rel=1e-12, abs=1e-15)
    # The paper's Table II belongs to liu2020 alone.
    assert data["designs"][0]["paper"]["columns"][2]["printed"][4] == "2.610"
    assert data["designs"][1]["paper"] is None


def test_two_designs_report_compares_the_designs_per_model(two_designs):
    comparison, out = two_designs
    text = (out / "report.md").read_text()
    assert text.startswith("# Model comparison of 2 designs: `liu2020`, `liu2020_r2`")
    designs = text.split("## Designs")[1].split("\n## ")[0]
    assert "| `liu2020` | `liu2020` | 25 | 1 | 3 | 1: 0, 2.5, yes |" in designs
    assert "| `liu2020_r2` | `liu2020_r2` | 25 | 1 | 3 | 1: 0, 2, yes |" in designs
    shortening = text.split("## Wire shortening inside the catheter (mm)")[1].split("\n## ")[0]
    cc = shortening.split("### `constant_curvature`")[1].split("###")[0]
    assert "| θ (°) | `liu2020` | `liu2020_r2` | `liu2020_r2` − `liu2020` |" in cc
    # r theta at 60 deg: 2.618 and 2.094 mm, 20 % less (2.0 / 2.5 - 1).
    a, b = 2.5 * math.pi / 3, 2.0 * math.pi / 3
    assert f"| 60 | {a:.3f} | {b:.3f} | {b - a:+.3f} (-20.0 %) |" in cc
    # The paper's Table II once, beside liu2020 only.
    assert text.count("## The paper's Table II beside") == 1
    paper = text.split("## The paper's Table II beside `liu2020` (that design only)")[1].split("\n## ")[0]
    assert "2.610 †" in paper and f"{b:.3f}" not in paper
    # The closed forms' ratio (beam law: r_a / r_b = 1.25) next to the models' own ratios.
    discussion = text.split("### The designs compared, model by model")[1].split("\n### ")[0]
    # beam law: tension ratio r_a / r_b = 2.5 / 2 = 1.25, shortening ratio 2 / 2.5 = 0.8
    assert says(discussion, 1.25, 2) and says(discussion, 0.8, 1)
    needs = paragraph(discussion, "`constant_curvature`", " N ")
    assert says(needs, (math.pi / 3) * 80e9 * math.pi * 0.6e-3**4 / 64 / (2e-3 * 20e-3), 3) and says(needs, 25.0, 1)
    assert "### Design `liu2020`" in text and "### Design `liu2020_r2`" in text
    assert text.count("Why they differ — what each model assumes") == 1


def test_two_designs_figures_tell_the_designs_apart(two_designs):
    comparison, out = two_designs
    for name in report.FIGURE_NAMES:
        width, height = _png_size((out / name).read_bytes())
        assert 500 <= width <= 3000 and 300 <= height <= 3000
    fig = plots.deflection_figure(comparison)
    panel = fig.axes[0]  # the first panel carries each series' label
    curves = {line.get_label(): line for line in panel.get_lines() if not line.get_label().startswith("_")}
    a, b = curves["constant_curvature · liu2020"], curves["constant_curvature · liu2020_r2"]
    assert a.get_color() == b.get_color() and a.get_linestyle() != b.get_linestyle()
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"constant_curvature", "cc_chord", "design liu2020", "design liu2020_r2"} <= set(legend)
    shapes = plots.shapes_figure(comparison)
    assert len(shapes.axes) == 2 * len(R2_ANGLES)  # one row per design
    assert shapes.axes[len(R2_ANGLES)].get_title().startswith("liu2020_r2")


def test_two_designs_summary_groups_by_design(two_designs):
    comparison, _ = two_designs
    text = report.summary_text(comparison)
    first, second = text.index("design liu2020 ("), text.index("design liu2020_r2 (")
    assert first < second < text.index("Designs side by side at 60 deg")
    side = text.split("Designs side by side at 60 deg")[1]
    cc_row = next(line for line in side.splitlines() if line.strip().startswith("constant_curvature"))
    # r theta and theta EI / (r L_flex) at 60 deg, for r = 2.5 and 2.0 mm.
    moment = (math.pi / 3) * 80e9 * math.pi * 0.6e-3**4 / 64 / 20e-3
    assert cc_row.split()[1:] == [f"{2.5 * math.pi / 3:.3f}", f"{2.0 * math.pi / 3:.3f}",
                                  f"{moment / 2.5e-3:.3f}", f"{moment / 2.0e-3:.3f}"]


def test_cli_compare_two_designs(tmp_path, capsys, liu2020):
    variant = _variant_file(tmp_path, liu2020)
    out = tmp_path / "cli"
    code = main(["compare", "liu2020", str(variant), "--models", "constant_curvature", "--angles", "0,30",
                 "--out", str(out), "--json"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["designs"] == ["liu2020", "liu2020_r2"] and "design" not in printed
    assert [(c["design"], c["angle_deg"]) for c in printed["cases"]] == [
        ("liu2020", 0.0), ("liu2020", 30.0), ("liu2020_r2", 0.0), ("liu2020_r2", 30.0)]
    assert printed["cases"][3]["wire_shortening_mm"] == pytest.approx(2.0 * math.pi / 6, rel=1e-12)
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    # A bad second design: one line naming the file and the field, before any solve or file.
    bad = tmp_path / "bad.toml"
    bad.write_text(variant.read_text().replace("angle_deg = 120.0", "angle_deg = 1000.0"))
    code = main(["compare", "liu2020", str(bad), "--out", str(tmp_path / "never")])
    err = capsys.readouterr().err
    assert code == 2 and str(bad) in err and "wires[2].angle_deg" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()
