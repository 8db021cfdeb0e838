"""Calibration recovers a known gravity: a recording made by the model itself with a known
effective density and a tilted gravity direction is fitted back from elsewhere.

The truth: the 100 mm test design (EI = 4.9e-4 N m^2) at 13,000 kg/m^3 (w = rho A g = 0.10 N/m,
a cantilever sag w L^4 / (8 EI) = 2.6 mm when horizontal), gravity tilted 25 deg about the
tracker's x and -40 deg about its y from its -z, wires of 3 mm/N. The fit starts at
the light start density (2,000 kg/m^3), gravity along -z and the design's 2 mm/N. (At 30
evaluations the fit stops short on a valley where only the lateral load w sin(tilt) is right:
density 15,800 at 36 deg; it converges by xtol within 100.)
Independent of the real data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _pull_plans import ramps, synthetic
from scipy.spatial.transform import Rotation

import activecath as ac
from activecath.design.catheter import Tracker, replace
from activecath.design.units import G_STANDARD
from activecath.studies.calibration import replay
from activecath.studies.calibration.fit import _tilts, summary
from activecath.studies.calibration.pipeline import calibrate

DESIGN = Path(__file__).parents[1] / "data" / "one_section_friction.toml"
DENSITY = 13000.0
TILT_DEG = (25.0, -40.0)


def _pulls() -> np.ndarray:
    return ramps(3, -0.5, 4.0, 7, -1.0)


@pytest.fixture(scope="module")
def truth():
    cat = ac.load_design(DESIGN)
    g = G_STANDARD * Rotation.from_euler("XY", np.radians(TILT_DEG)).apply([0.0, 0.0, -1.0])
    bb = cat.backbone
    wires = tuple(replace(w, series_compliance=3e-3) for w in cat.wires)
    return replace(cat, wires=wires, backbone=replace(bb, material=replace(bb.material, density=DENSITY)),
                   tracker=Tracker(gravity=g))


@pytest.fixture(scope="module")
def recording(truth):
    rec, made = synthetic(truth, _pulls())
    without = replay(replace(truth, tracker=Tracker()), rec)
    # gravity moves the tip by millimetres here: there is something to identify
    assert np.max(np.linalg.norm(made.predicted - without.predicted, axis=1)) > 1e-3
    return rec


def test_tilts_invert_the_direction():
    g = Rotation.from_euler("XY", np.radians(TILT_DEG)).apply([0.0, 0.0, -1.0])
    np.testing.assert_allclose(np.degrees(_tilts(g)), TILT_DEG, atol=1e-12)


@pytest.mark.slow
def test_recovers_density_and_direction(recording):
    cal = calibrate(DESIGN, recording, fit=("compliance", "gravity", "gravity_direction"), max_evaluations=100)
    got = {k: v["value"] for k, v in summary(cal.fit).items()}
    assert got["backbone_density_kg_m3"] == pytest.approx(DENSITY, rel=0.02)
    assert got["gravity_tilt_x_deg"] == pytest.approx(TILT_DEG[0], abs=0.5)
    assert got["gravity_tilt_y_deg"] == pytest.approx(TILT_DEG[1], abs=0.5)
    assert got["series_compliance_section_1_mm_per_n"] == pytest.approx(3.0, rel=0.02)
    assert cal.train.metrics["rmse_mm"] < 0.02
    # the calibrated design holds gravity and density: it replays alone with the same numbers
    assert cal.catheter.tracker.gravity is not None
    again = replay(cal.catheter, recording)
    assert again.metrics["rmse_mm"] == pytest.approx(cal.train.metrics["rmse_mm"], rel=1e-9, abs=1e-12)
