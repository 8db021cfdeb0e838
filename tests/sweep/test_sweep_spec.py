"""Sweep files: what is refused, in one line naming the field; what a valid file expands to."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sweep_cases import SMALL_EXPECTED, SMALL_SWEEP, write

from activecath.cli.app import main
from activecath.studies.sweep import plan, read_sweep
from activecath.studies.sweep.points import column_name, parse_path, samples, set_field
from activecath.studies.sweep.spec import Range, SweepError

BASE = """
name = "t"
designs = ["two_section"]
models = ["constant_curvature"]
[actuation]
control = "tension"
[actuation.wires]
1 = [1.0, 2.0]
"""


def _plan(tmp_path, text):
    spec, _ = read_sweep(write(tmp_path, text))
    return plan(spec, tmp_path)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("colour = 1\n" + BASE, "colour: unknown key"),
        (BASE + "2 = 1.5\n", "actuation.wires.2 = 1.5: expected a list of values"),
        (BASE.replace('control = "tension"', 'control = "force"'), "actuation.control = 'force'"),
        (BASE.replace("1 = [1.0, 2.0]", "1 = [1.0, -2.0]"), "actuation.wires.1: tension -2 N < 0"),
        (BASE.replace("1 = [1.0, 2.0]", "1 = [1.0, 1.0]"), "actuation.wires.1: a value is given twice"),
        (BASE.replace("1 = [1.0, 2.0]", '1 = [1.0, "2"]'), "actuation.wires.1[2] = '2'"),
        (BASE.replace("1 = [1.0, 2.0]", "x = [1.0]"), "actuation.wires.x: a wire number"),
        (BASE.replace("1 = [1.0, 2.0]", "1 = { low = 0, high = 2 }"), "grid sampling needs a list"),
        (BASE.replace('control = "tension"', 'control = "tension"\nsampling = "sobol"\npoints = 10')
         .replace("1 = [1.0, 2.0]", "1 = { low = 0, high = 2 }"), "actuation.points = 10: Sobol points"),
        (BASE.replace('control = "tension"', 'control = "tension"\nsampling = "sobol"\npoints = 8')
         .replace("1 = [1.0, 2.0]", "1 = { low = 2, high = 1 }"), "actuation.wires.1.low = 2 must be < high = 1"),
        (BASE.replace('models = ["constant_curvature"]', 'models = [{ name = "cosserat", option = {} }]'),
         "models[1].option: unknown key"),
        (BASE.replace("[actuation]\n", "batch_size = 0\n[actuation]\n"), "batch_size = 0"),
        ("name = \"t\"\n[actuation\n", "not valid TOML"),
    ],
)
def test_malformed_sweep_files_are_refused_naming_the_field(tmp_path, text, field):
    with pytest.raises(SweepError, match="^" + str(tmp_path).replace("\\", "\\\\")) as info:
        read_sweep(write(tmp_path, text))
    assert field in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ('[vary.fields]\n"sections[3].length_mm" = [10.0]\n', "vary.fields.sections[3].length_mm: design "
         "'two_section' has 2 sections"),
        ('[vary.fields]\n"wires[*].radius_mm" = [10.0]\n', "no key 'radius_mm'"),
        ('[vary.fields]\n"sections" = [1.0]\n', "vary.fields.sections: not a number"),
        ('[vary.fields]\n"sections[1].length_mm" = [true]\n', "vary.fields.sections[1].length_mm[1] = True"),
        ('[vary.fields]\n"sections[1].disk_count" = [2.5]\n', "is a whole number"),
        ('[vary.fields]\n"wires[0].angle_deg" = [1.0]\n', "positions are 1-based"),
    ],
)
def test_field_paths_are_checked_against_the_base_designs(tmp_path, extra, field):
    with pytest.raises(SweepError) as info:
        _plan(tmp_path, BASE + "[vary]\n" + extra)
    assert field in str(info.value)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (("1 = [1.0, 2.0]", "7 = [1.0, 2.0]"), "actuation.wires.7: design 'two_section' has 6 wires"),
        (('["constant_curvature"]', '["nosuch"]'), "models[1] = 'nosuch': unknown model"),
        (('["constant_curvature"]', '[{ name = "cosserat", options = { stepz = 3 } }]'),
         "models[1].options: model 'cosserat': unknown option stepz"),
        (('["two_section"]', '["missing.toml"]'), "designs[1] = 'missing.toml'"),
    ],
)
def test_designs_wires_and_models_are_checked(tmp_path, change, field):
    with pytest.raises(SweepError) as info:
        _plan(tmp_path, BASE.replace(*change))
    assert field in str(info.value)


def test_cli_bad_sweep_file_exits_2_with_one_line(tmp_path, capsys):
    path = write(tmp_path, BASE.replace('["constant_curvature"]', '["nosuch"]'))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "models[1] = 'nosuch'" in err
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_grid_expands_every_combination_with_unique_stable_ids(tmp_path):
    the_plan = _plan(tmp_path, SMALL_SWEEP)
    ids = [pid for b in the_plan.batches for pid in b.point_ids]
    assert the_plan.expected == len(ids) == len(set(ids)) == SMALL_EXPECTED
    assert the_plan.layout.parameters == {"sections_1_length_mm": "sections[1].length_mm",
                                          "wires_all_routing_radius_mm": "wires[*].routing_radius_mm"}
    again = _plan(tmp_path, SMALL_SWEEP)
    assert [b.point_ids for b in again.batches] == [b.point_ids for b in the_plan.batches]
    assert again.sweep_id == the_plan.sweep_id
    # one design and one model per batch; [*] set every wire; the int 150 became the float 150.0
    for batch in the_plan.batches:
        radius = batch.parameters["wires_all_routing_radius_mm"]
        assert {w["routing_radius_mm"] for w in batch.design_data["wires"]} == {radius}
        assert isinstance(batch.design_data["sections"][0]["length_mm"], float)
        assert len(batch.point_ids) <= 2


def test_a_changed_value_changes_the_ids_of_exactly_its_points(tmp_path):
    before = _plan(tmp_path, SMALL_SWEEP)
    after = _plan(tmp_path, SMALL_SWEEP.replace("250.0]", "260.0]"))
    ids_before = {pid for b in before.batches for pid in b.point_ids}
    ids_after = {pid for b in after.batches for pid in b.point_ids}
    assert len(ids_before & ids_after) == SMALL_EXPECTED // 2  # the 150 mm points are unchanged
    assert after.sweep_id != before.sweep_id
    options = _plan(tmp_path, SMALL_SWEEP.replace('"cosserat"]', '{ name = "cosserat", options = { steps = 64 } }]'))
    changed = {pid for b in options.batches for pid in b.point_ids} - ids_before
    assert len(changed) == SMALL_EXPECTED // 2  # the cosserat points only


def test_sobol_samples_are_seeded_scaled_and_deterministic():
    table = {"a": Range(low=1.0, high=3.0), "b": Range(low=-1.0, high=0.0)}
    first = samples(table, "sobol", 64, seed=5)
    assert first == samples(table, "sobol", 64, seed=5)
    assert first != samples(table, "sobol", 64, seed=6)
    a = np.array([s["a"] for s in first])
    b = np.array([s["b"] for s in first])
    assert np.all((a >= 1) & (a < 3)) and np.all((b >= -1) & (b < 0))
    # balanced: each quarter of a base-2 Sobol range holds exactly a quarter of 64 points
    assert np.bincount(((a - 1.0) / 0.5).astype(int), minlength=4).tolist() == [16, 16, 16, 16]


def test_sobol_design_field_of_an_integer_is_rounded(tmp_path):
    text = BASE + ('[vary]\nsampling = "sobol"\npoints = 8\n[vary.fields]\n'
                   '"sections[2].disk_count" = { low = 4, high = 12 }\n')
    the_plan = _plan(tmp_path, text)
    counts = [b.design_data["sections"][1]["disk_count"] for b in the_plan.batches]
    assert all(isinstance(c, int) and 4 <= c <= 12 for c in counts)
    assert the_plan.layout.parameter_types == {"sections_2_disk_count": "int"}
    # rounding can make two samples the same design: their points are kept once
    assert the_plan.expected + the_plan.duplicates == 8 * 2


def test_paths_and_column_names():
    assert parse_path("wires[2].routing_radius_mm") == (("wires", 1), ("routing_radius_mm", None))
    assert parse_path("wires[*].angle_deg") == (("wires", "*"), ("angle_deg", None))
    assert column_name("sections[1].length_mm") == "sections_1_length_mm"
    assert column_name("backbone.youngs_modulus_gpa") == "backbone_youngs_modulus_gpa"
    design = {"wires": [{"r": 1.0}, {"r": 2.0}]}
    set_field(design, "wires[*].r", 5.0)
    assert design == {"wires": [{"r": 5.0}, {"r": 5.0}]}
    with pytest.raises(ValueError, match="1-based"):
        parse_path("wires[0].r")


@pytest.mark.slow  # starts a one-process local cluster
def test_sweep_json_records_the_file_and_the_count(tmp_path, capsys):
    """Nothing to solve (every point invalid) still writes sweep.json and the rows."""
    text = BASE + '[vary]\n[vary.fields]\n"wires[*].routing_radius_mm" = [30.0]\n'
    path = write(tmp_path, text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--json"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(line) == {"expected": 2, "done": 2, "failed": 2, "skipped": 0, "out": str(tmp_path / "out")}
    record = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert record["expected"] == 2 and record["sweep_text"] == text and record["versions"]["activecath"]


def test_resume_solves_whole_missing_batches_and_the_rest_of_a_partial_one(tmp_path):
    from activecath.studies.sweep.engine import _pending

    the_plan = _plan(tmp_path, SMALL_SWEEP)
    first, second, third = the_plan.batches[:3]
    stored = {*first.point_ids, second.point_ids[0]}  # a partial batch: only from a folder edited by hand
    pending = _pending(the_plan, stored)
    assert len(pending) == len(the_plan.batches) - 1 and first not in pending
    assert pending[0].point_ids == second.point_ids[1:] and pending[0].actuations == second.actuations[1:]
    assert pending[1] is third


# --- issue 22 item 10: as strict as design files; design errors name the sweep file ----------
@pytest.mark.parametrize(("change", "message"), [
    (("batch_size = 2", 'batch_size = "2"'), "batch_size = '2': Input should be a valid integer "
     "(text is not a number: write 2 without quotes)"),
    (("batch_size = 2", "batch_size = 2.0"), "batch_size = 2.0: Input should be a valid integer"),
    (("seed = 3", "seed = true"), "actuation.seed = True"),
])
def test_sweep_files_are_as_strict_as_design_files(tmp_path, change, message):
    assert change[0] in SMALL_SWEEP
    path = write(tmp_path, SMALL_SWEEP.replace(*change))
    with pytest.raises(SweepError) as info:
        read_sweep(path)
    assert message in str(info.value) and str(path) in str(info.value)


def test_a_design_error_in_a_sweep_names_the_sweep_file_and_the_design(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(
        'name = "d"\n[backbone]\nouter_diameter_mm = 0.6\nyoungs_modulus_gpa = "80"\n'
        "[[sections]]\nlength_mm = 25\ndisk_count = 4\ndisk_diameter_mm = 6\n"
        "[[wires]]\nsection = 1\nangle_deg = 0\nrouting_radius_mm = 2.5\n")
    path = write(tmp_path, BASE.replace('["two_section"]', '["bad.toml"]'))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"error: {path}: designs[1] = 'bad.toml': " in err
    assert 'backbone.youngs_modulus_gpa = "80": must be a number > 0 (text is not a number' in err
