"""The temporal registration ``[tracker] latency_s``: a row measured at ``t`` is the response to
the recorded pulls at ``t + latency`` (linear interpolation over the recording's times, clamped
at its ends).

Independent checks: a latency of exactly one sampling step is the recording with its pulls
advanced by one row (the last row repeated); half a step gives the midpoints of neighbouring
rows; a latency of 0 is the replay as it was (bit for bit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath.design.catheter import Tracker, replace
from activecath.models import get_model
from activecath.models.history import replay_rows
from activecath.studies.calibration import Recording, RecordingError, replay
from activecath.studies.calibration.replay import model_pulls, shifted

DESIGN = Path(__file__).parents[1] / "data" / "one_section_friction.toml"
STEP = 0.1  # s between rows


@pytest.fixture(scope="module")
def design():
    cat = ac.load_design(DESIGN)
    wires = tuple(replace(w, series_compliance=2e-3, friction_coefficient=0.15) for w in cat.wires)
    return replace(cat, wires=wires)


@pytest.fixture(scope="module")
def recording():
    up = np.linspace(-0.5, 4.0, 7)
    ramp = np.concatenate([up, up[::-1][1:]])
    pulls = np.full((len(ramp), 3), -1.0)
    pulls[:, 0] = ramp
    pulls *= 1e-3
    return Recording(pulls=pulls, tensions=np.full_like(pulls, np.nan), time=np.arange(len(pulls)) * STEP)


def _late(cat, latency):
    return replace(cat, tracker=Tracker(latency=latency))


def test_zero_latency_is_the_replay_as_it_was(design, recording):
    # the definition before latency existed: the recorded pulls less the zero offsets, row by row
    solver = get_model("cosserat", design)
    pulls = recording.pulls - np.array([w.zero_offset for w in design.wires])
    direct = np.array([r.shape.positions[-1] for r in replay_rows(solver, pulls, recording.tensions)])
    for cat in (design, _late(design, 0.0)):
        got = replay(cat, recording)
        assert np.array_equal(got.tip_positions, direct)
    untimed = replay(_late(design, 0.0), replace(recording, time=None))
    assert np.array_equal(untimed.tip_positions, direct)
    assert shifted(recording.pulls, recording.time, 0.0) is recording.pulls


def test_one_step_latency_advances_the_pulls_by_one_row(design, recording):
    ahead = np.vstack([recording.pulls[1:], recording.pulls[-1:]])
    np.testing.assert_allclose(model_pulls(_late(design, STEP), recording), ahead, rtol=0, atol=1e-15)
    late = replay(_late(design, STEP), recording)
    advanced = replay(design, replace(recording, pulls=ahead))
    np.testing.assert_allclose(late.tip_positions, advanced.tip_positions, rtol=0, atol=1e-9)
    # the motion labels follow the shifted pulls: the turn-around comes one row earlier
    assert late.motion == advanced.motion
    turn = int(np.argmax(recording.pulls[:, 0]))
    assert replay(design, recording).motion[turn + 1] == "unloading"
    assert late.motion[turn] == "unloading"


def test_half_step_latency_gives_midpoints_and_clamps_at_the_ends(design, recording):
    p = recording.pulls
    got = model_pulls(_late(design, 0.5 * STEP), recording)
    np.testing.assert_allclose(got[:-1], 0.5 * (p[:-1] + p[1:]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[-1], p[-1], rtol=0, atol=0)
    early = model_pulls(_late(design, -0.5 * STEP), recording)
    np.testing.assert_allclose(early[0], p[0], rtol=0, atol=0)
    np.testing.assert_allclose(early[1:], 0.5 * (p[:-1] + p[1:]), rtol=0, atol=1e-15)


def test_repeated_times_keep_the_last_row(design):
    pulls = np.array([[0.0], [1.0], [2.0], [3.0]]) * 1e-3
    time = np.array([0.0, 1.0, 1.0, 2.0])
    np.testing.assert_allclose(shifted(pulls, time, 0.5)[:, 0], [1.0e-3, 2.5e-3, 2.5e-3, 3e-3], atol=1e-15)


def test_latency_needs_time(design, recording):
    with pytest.raises(RecordingError, match="latency_s = 0.1 needs the recording's time_s"):
        replay(_late(design, STEP), replace(recording, time=None))


def test_half_loop_floor_registered_in_time(design, recording):
    # a frictionless robot has no loop: seen through a latency its loading and unloading
    # branches part at equal recorded pulls, and registering the pulls in time closes them
    from activecath.studies.calibration.pipeline import half_loop_floor

    smooth = replace(design, wires=tuple(replace(w, friction_coefficient=0.0) for w in design.wires))
    made = replay(_late(smooth, 0.5 * STEP), recording)
    seen = replace(recording, tips=made.predicted, phase=("a",) * recording.rows)
    recorded, registered = half_loop_floor(seen), half_loop_floor(seen, 0.5 * STEP)
    assert recorded > 1e-4  # 0.1 mm
    assert registered < 0.02 * recorded  # what is left is the floor's linear interpolation


def test_optional_groups_set_what_they_name(design, recording):
    # each optional structural group reads back what it sets, on the part of the design it names
    from activecath.studies.calibration.fit import parameters_for

    params = {p.name: p for p in parameters_for(design, recording, ("lengths", "wire_compliance",
                                                                     "disk_thickness", "latency"))}
    assert "series_compliance_section_1_mm_per_n" not in params  # wire_compliance replaces it
    cat = params["section_length_1_mm"].set(design, 40.0)
    cat = params["series_compliance_2_mm_per_n"].set(cat, 1.5)
    cat = params["disk_thickness_section_1_mm"].set(cat, 0.5)
    cat = params["tracker_latency_s"].set(cat, 0.3)
    assert cat.sections[0].length == pytest.approx(0.040) and cat.sections[0].disk_thickness == pytest.approx(5e-4)
    assert cat.wires[1].series_compliance == pytest.approx(1.5e-3)
    assert cat.wires[0].series_compliance == design.wires[0].series_compliance
    assert cat.tracker.latency == 0.3
    for name, value in (("section_length_1_mm", 40.0), ("series_compliance_2_mm_per_n", 1.5),
                        ("disk_thickness_section_1_mm", 0.5), ("tracker_latency_s", 0.3)):
        assert params[name].get(cat) == pytest.approx(value)
    shear = {p.name: p for p in parameters_for(design, recording, ("torsion",))}["shear_modulus_gpa"]
    twisted = shear.set(design, 2.0)
    assert twisted.backbone.torsional_stiffness == pytest.approx(2e9 * twisted.backbone.polar_moment)
    assert twisted.backbone.bending_stiffness == design.backbone.bending_stiffness and shear.get(twisted) == 2.0
    # without time_s: the default groups leave latency out, asking for it is an error
    untimed = replace(recording, time=None)
    assert "tracker_latency_s" not in {p.name for p in parameters_for(design, untimed)}
    assert "tracker_latency_s" in {p.name for p in parameters_for(design, recording)}
    with pytest.raises(RecordingError, match="--fit latency: .* has no time_s column"):
        parameters_for(design, untimed, ("latency",))


def test_table_holds_the_registered_pulls(design, recording):
    # a latency of one sampling step: the registered pulls are the recorded ones advanced by one
    # row (the last repeated), beside the pulls as recorded
    table = replay(_late(design, STEP), recording).table()
    recorded = recording.pulls[:, 0] / 1e-3
    assert np.array_equal(table["pull_1_mm"], recorded)
    np.testing.assert_allclose(table["registered_pull_1_mm"], np.append(recorded[1:], recorded[-1]), atol=1e-12)
