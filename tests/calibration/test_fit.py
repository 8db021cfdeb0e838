"""Calibration recovers the parameters of a synthetic recording made with known ones.

The recording is the model's own replay of a design with known registration, marker offset,
latency (temporal registration), zero offsets, compliance and friction (a valid
identifiability test: the fit starts elsewhere and must find them again). The JSON, report
and calibrated design are checked on the way.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from _pull_plans import ramps
from scipy.spatial.transform import Rotation

import activecath as ac
from activecath.design.catheter import Tracker, replace
from activecath.studies.calibration import Recording, RecordingError, load_recording, recording_to_csv, replay
from activecath.studies.calibration.fit import summary as fit_summary
from activecath.studies.calibration.pipeline import calibrate, half_loop_floor, write_calibration

DESIGN = Path(__file__).parents[1] / "data" / "one_section_friction.toml"
TRUE = {"zero_offset_mm": (0.3, -0.2, 0.1), "series_compliance_mm_per_n": 3.0, "friction_coefficient": 0.15,
        "rotation_vector_deg": (2.0, -1.0, 150.0), "translation_mm": (5.0, -3.0, 20.0), "marker_offset_mm": 6.0,
        "latency_s": 0.04}
#: s between rows in each of the four phases: friction does not depend on the speed of a pull, a
#: latency shifts the pulls by speed x latency, so phases at different speeds tell them apart
STEPS = (0.05, 0.2, 0.1, 0.15)


def _pulls() -> np.ndarray:
    """Each wire pulled up to 5 mm and back in turn (the others paid out), then two together."""
    return ramps(3, -0.5, 5.0, 9, -1.0, together=(((0, 1), 0.6),))


@pytest.fixture(scope="module")
def truth():
    cat = ac.load_design(DESIGN)
    tracker = Tracker(rotation=Rotation.from_rotvec(np.radians(TRUE["rotation_vector_deg"])).as_matrix(),
                      translation=np.array(TRUE["translation_mm"]) * 1e-3,
                      marker_offset=TRUE["marker_offset_mm"] * 1e-3, latency=TRUE["latency_s"])
    wires = tuple(replace(w, zero_offset=z * 1e-3, series_compliance=TRUE["series_compliance_mm_per_n"] * 1e-3,
                          friction_coefficient=TRUE["friction_coefficient"])
                  for w, z in zip(cat.wires, TRUE["zero_offset_mm"], strict=True))
    return replace(cat, wires=wires, tracker=tracker)


@pytest.fixture(scope="module")
def recording(truth):
    pulls = _pulls()
    dt = np.repeat(STEPS, len(pulls) // len(STEPS))
    time = np.concatenate([[0.0], np.cumsum(dt[1:])])
    blank = Recording(pulls=pulls, tensions=np.full_like(pulls, np.nan), time=time,
                      phase=tuple(f"phase{k // 17}" for k in range(len(pulls))))
    made = replay(truth, blank)
    assert made.metrics["non_converged"] == 0
    return replace(blank, tips=made.predicted, source="synthetic")


@pytest.fixture(scope="module")
def calibration(recording):
    return calibrate(DESIGN, recording, validate=recording, max_evaluations=30)


@pytest.mark.slow
def test_recovers_known_parameters(calibration):
    got = {k: v["value"] for k, v in fit_summary(calibration.fit).items()}
    for k, z in enumerate(TRUE["zero_offset_mm"]):
        assert got[f"zero_offset_{k + 1}_mm"] == pytest.approx(z, abs=0.02)
    assert got["series_compliance_section_1_mm_per_n"] == pytest.approx(3.0, rel=0.05)
    assert got["friction_coefficient"] == pytest.approx(0.15, abs=0.03)
    assert got["marker_offset_mm"] == pytest.approx(6.0, abs=0.3)
    # started at 0; 0.04 s is 0.2-0.8 of a row's step, a pull change of 0.14-0.55 mm along a ramp
    assert got["tracker_latency_s"] == pytest.approx(TRUE["latency_s"], abs=0.004)
    for a, axis in enumerate("xyz"):
        assert got[f"tracker_translation_{axis}_mm"] == pytest.approx(TRUE["translation_mm"][a], abs=0.3)
    R = calibration.catheter.tracker.rotation
    R_true = Rotation.from_rotvec(np.radians(TRUE["rotation_vector_deg"])).as_matrix()
    assert np.degrees(Rotation.from_matrix(R.T @ R_true).magnitude()) < 0.1
    assert calibration.train.metrics["rmse_mm"] < 0.05
    assert calibration.train_before.metrics["rmse_mm"] > 10 * calibration.train.metrics["rmse_mm"]


@pytest.mark.slow
def test_written_design_replays_alone_with_the_same_numbers(calibration, recording, tmp_path):
    paths = write_calibration(calibration, tmp_path)
    again = replay(paths["calibrated_design"], recording)
    assert again.metrics["rmse_mm"] == pytest.approx(calibration.train.metrics["rmse_mm"], rel=1e-9, abs=1e-12)
    text = paths["report"].read_text()
    assert "zero_offset_1_mm" in text and (tmp_path / "train.png").is_file()
    data = tomllib.loads(paths["calibrated_design"].read_text())
    assert data["tracker"]["marker_offset_mm"] == pytest.approx(calibration.catheter.tracker.marker_offset * 1e3)
    out = calibration.as_json(str(paths["calibrated_design"]))
    assert set(out) >= {"parameters", "train", "validation", "calibrated_design"}
    assert set(out["parameters"]["friction_coefficient"]) == {"value", "std_error", "unit"}
    json.dumps(out)


def test_fewer_rows_than_parameters(recording):
    with pytest.raises(RecordingError, match="fewer than needed"):
        calibrate(DESIGN, recording.take(slice(0, 3)))


def test_calibrate_needs_measured_tips(recording):
    with pytest.raises(RecordingError, match="no measured tips"):
        calibrate(DESIGN, replace(recording, tips=None))


def test_unknown_parameter_group(recording):
    with pytest.raises(RecordingError, match="unknown parameter group"):
        calibrate(DESIGN, recording, fit=("registration", "bogus"))


def test_half_loop_floor_of_a_hysteretic_recording(recording):
    # the synthetic recording has friction, so its single-wire loops are open
    floor = half_loop_floor(recording)
    assert floor is not None and floor > 1e-5
    no_tips = replace(recording, tips=None)
    assert half_loop_floor(no_tips) is None


def test_csv_round_trip_of_a_synthetic_recording(recording, tmp_path):
    recording_to_csv(recording, tmp_path / "r.csv")
    back = load_recording(tmp_path / "r.csv", 3, need_tips=True)
    np.testing.assert_allclose(back.tips, recording.tips, rtol=1e-9)
