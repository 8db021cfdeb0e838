"""Calibration recovers known section wire rotations (the ``wire_angles`` group, a default).

A recording made by the model itself on the 3-section FTDCR v6 design (only its geometry: no
real data) whose section 2 and 3 wires are turned by +4 and -3 deg about the backbone, seen by a
tracker turned 30 deg about z, is fitted back from the design's angles and no registration.
Section 1's rotation is not fitted: with the registration it is the tracker's rotation about
the backbone (the two are one parameter; :func:`parameters_for`).
"""

from __future__ import annotations

import numpy as np
import pytest
from _pull_plans import ramps, synthetic
from scipy.spatial.transform import Rotation

import activecath as ac
from activecath.design.catheter import Tracker, replace
from activecath.studies.calibration.fit import parameters_for, summary
from activecath.studies.calibration.pipeline import calibrate

TURN_DEG = {1: 4.0, 2: -3.0}  # section index (0-based) -> rotation of its wires


def _pulls() -> np.ndarray:
    """Each wire pulled to 2.5 mm and back in turn (the others just slack), then section 2 and 3
    pairs together: bends of every section, alone and combined."""
    return ramps(9, 0.0, 2.5, 4, -0.2, together=(((3, 6), 0.8), ((4, 8), 0.8)))


@pytest.fixture(scope="module")
def truth():
    cat = ac.load_design("ftdcr_v6")
    wires = tuple(replace(w, angle=w.angle + np.radians(TURN_DEG.get(w.section, 0.0)), series_compliance=2e-3)
                  for w in cat.wires)
    tracker = Tracker(rotation=Rotation.from_rotvec([0.0, 0.0, np.radians(30.0)]).as_matrix(),
                      translation=np.array([1e-3, -2e-3, 5e-3]), marker_offset=8e-3)
    return replace(cat, wires=wires, tracker=tracker)


@pytest.fixture(scope="module")
def recording(truth):
    return synthetic(truth, _pulls())[0]


def test_first_section_left_to_the_registration(recording):
    cat = ac.load_design("ftdcr_v6")
    with_reg = [p.name for p in parameters_for(cat, recording, ("registration", "wire_angles"))]
    alone = [p.name for p in parameters_for(cat, recording, ("wire_angles",))]
    assert "wire_angle_section_1_deg" not in with_reg and "wire_angle_section_2_deg" in with_reg
    assert alone == [f"wire_angle_section_{s}_deg" for s in (1, 2, 3)]


@pytest.mark.slow
def test_recovers_section_rotations(recording):
    start = replace(ac.load_design("ftdcr_v6"), wires=tuple(replace(w, series_compliance=2e-3)
                                                            for w in ac.load_design("ftdcr_v6").wires))
    cal = calibrate(start, recording, fit=("registration", "marker_offset", "wire_angles"), max_evaluations=40)
    got = {k: v["value"] for k, v in summary(cal.fit).items()}
    assert got["wire_angle_section_2_deg"] == pytest.approx(TURN_DEG[1], abs=0.05)
    assert got["wire_angle_section_3_deg"] == pytest.approx(TURN_DEG[2], abs=0.05)
    assert got["tracker_rotation_z_deg"] == pytest.approx(30.0, abs=0.05)
    assert got["marker_offset_mm"] == pytest.approx(8.0, abs=0.05)
    assert cal.train.metrics["rmse_mm"] < 0.01
    # the section rotations are identifiable (the tracker height and the marker offset are not
    # told apart by bends this small, and are flagged: not what this test is about)
    assert np.all(np.isfinite(cal.fit.std_errors))
    assert not [pair for pair in cal.fit.not_identifiable if "wire_angle" in pair[0] + pair[1]]
