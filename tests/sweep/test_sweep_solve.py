"""One batch as a worker solves it: rows equal to single solves, failures recorded, never raised."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sweep_cases import write

import activecath as ac
from activecath.design.units import DEG, MM
from activecath.studies.sweep import plan, read_sweep
from activecath.studies.sweep.solve import result_schema, solve_batch

TEMPLATE = """
name = "t"
designs = {designs}
models = {models}
batch_size = 8
{vary}
[actuation]
control = "{control}"
{loads}
[actuation.wires]
1 = {values}
"""


def _batches(tmp_path, *, designs='["two_section"]', models='["constant_curvature"]', vary="",
             control="tension", values="[0.0, 1.0, 3.0]", loads=""):
    text = TEMPLATE.format(designs=designs, models=models, vary=vary, control=control, values=values, loads=loads)
    spec, _ = read_sweep(write(tmp_path, text))
    return plan(spec, tmp_path).batches


def _rows(batch):
    version, table = solve_batch(batch)
    assert version == ac.__version__
    assert table.schema == result_schema(batch.layout)
    return table.to_pylist()


@pytest.mark.parametrize(("model", "control", "values", "rtol"), [
    ("constant_curvature", "tension", "[0.0, 1.0, 3.0]", 1e-12),
    ("cosserat", "tension", "[0.0, 1.0, 3.0]", 1e-7),  # warm-started along the batch: solver tolerance
    ("constant_curvature", "pull", "[0.5, 2.0]", 1e-12),
])
def test_rows_equal_single_solves_in_edge_units(tmp_path, two_section, model, control, values, rtol):
    (batch,) = _batches(tmp_path, models=f'["{model}"]', control=control, values=values)
    solver = ac.get_model(model, two_section)
    for row, command in zip(_rows(batch), json.loads(values), strict=True):
        given = np.full(two_section.wire_count, np.nan)
        given[0] = command * (MM if control == "pull" else 1.0)
        actuation = ac.Actuation(**{"tensions" if control == "tension" else "displacements": given})
        shape = solver.solve(actuation)
        assert row["status"] == "ok" and row["converged"] and row["reason"] == ""
        assert row[f"input_{control}_1_{'n' if control == 'tension' else 'mm'}"] == command
        got = [row["tip_x_mm"], row["tip_y_mm"], row["tip_z_mm"], row["bend_1_deg"], row["bend_2_deg"],
               row["tension_1_n"], row["pull_1_mm"], row["max_strain"]]
        want = [*(shape.tip_position / MM), *(shape.bending_angles / DEG), shape.wire_tensions[0],
                shape.wire_displacements[0] / MM, shape.max_strain]
        np.testing.assert_allclose(got, want, rtol=rtol, atol=1e-9)
        assert row["solve_time_ms"] > 0


def test_constant_curvature_rows_follow_the_beam_law(tmp_path, two_section):
    """Closed form (Euler-Bernoulli): the moment T r of a wire over a section bends it by T r L / (E I)."""
    vary = '[vary]\n[vary.fields]\n"sections[1].length_mm" = [100.0, 300.0]\n"wires[*].routing_radius_mm" = [4.0]\n'
    bending_stiffness = two_section.backbone.bending_stiffness  # E pi d^4 / 64 of the 1.4 mm rod
    for batch in _batches(tmp_path, vary=vary):
        length = batch.parameters["sections_1_length_mm"] * MM
        for row in _rows(batch):
            theta = row["input_tension_1_n"] * 4.0 * MM * length / bending_stiffness
            assert row["bend_1_deg"] == pytest.approx(theta / DEG, rel=1e-9, abs=1e-12)


def test_invalid_design_rows_carry_the_reason_and_no_numbers(tmp_path):
    vary = '[vary]\n[vary.fields]\n"wires[*].routing_radius_mm" = [11.9]\n'
    (batch,) = _batches(tmp_path, vary=vary)
    rows = _rows(batch)
    assert len(rows) == 3
    for row in rows:
        assert row["status"] == "invalid" and row["converged"] is False
        assert "routing_radius_mm = 11.9" in row["reason"] and "inside its disks" in row["reason"]
        assert row["tip_x_mm"] is None and row["tension_1_n"] is None
        assert row["wires_all_routing_radius_mm"] == 11.9 and row["input_tension_1_n"] is not None


def test_not_converged_rows_are_kept_with_their_reason(tmp_path):
    # 500 N on a 1.4 mm rod through the arc law folds section 1 past itself: the plausibility
    # gate flags it (a wire path of negative length), the row is stored, not dropped
    (batch,) = _batches(tmp_path, values="[50.0, 500.0]")
    ok, folded = _rows(batch)
    assert ok["status"] == "ok"
    assert folded["status"] == "not_converged" and folded["converged"] is False
    assert "implausible result" in folded["reason"] and "path length" in folded["reason"]


def test_an_actuation_a_model_refuses_is_recorded_per_row(tmp_path):
    loads = "tip_force_n = [0.0, 0.05, 0.0]"
    (cc, cosserat) = _batches(tmp_path, models='["constant_curvature", "cosserat"]', loads=loads)
    for row in _rows(cc):
        assert row["status"] == "invalid" and "does not support tip forces" in row["reason"]
    rows = _rows(cosserat)
    assert all(r["status"] == "ok" for r in rows)
    assert rows[0]["tip_y_mm"] > 0  # the tip force along +y bends the unactuated catheter toward +y


def test_designs_of_different_sizes_share_one_schema_with_nulls(tmp_path):
    batches = _batches(tmp_path, designs='["liu2020", "two_section"]')
    liu, two = batches
    assert liu.layout == two.layout and liu.layout.n_wires == 6 and liu.layout.n_sections == 2
    row = _rows(liu)[1]
    assert row["design"] == "liu2020" and row["tension_3_n"] == 0.0
    assert row["tension_4_n"] is None and row["bend_2_deg"] is None and row["bend_1_deg"] > 0
