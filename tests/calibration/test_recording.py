"""Recordings: the CSV format, its one-line errors, and the FTDCR v6 converter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from activecath.studies.calibration import RecordingError, load_recording, recording_to_csv
from activecath.studies.calibration.ftdcr import FTDCR_V6_SERVOS, recording_from_ftdcr_csv

DATA = Path(__file__).parents[1] / "data"
EXCERPT = DATA / "ftdcr_v6" / "train_excerpt.csv"


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "rec.csv"
    path.write_text(text)
    return path


def test_excerpt_loads_in_si():
    rec = load_recording(EXCERPT, 9, need_tips=True)
    assert rec.rows == 300 and rec.wire_count == 9
    # first data row of the excerpt: servo_9 (wire 4) -0.01534 mm, tip z 233.974647 mm
    assert rec.pulls[0, 3] == pytest.approx(-0.01534e-3)
    assert rec.tips[0, 2] == pytest.approx(0.233974647)
    assert rec.phase[0] == "rep1_tendon0_id1_pull"
    assert np.all(np.diff(rec.time) >= 0)


def test_round_trip(tmp_path):
    rec = load_recording(EXCERPT, 9).take(slice(0, 20))
    recording_to_csv(rec, tmp_path / "out.csv", comments=("a comment",))
    back = load_recording(tmp_path / "out.csv", 9)
    np.testing.assert_allclose(back.pulls, rec.pulls, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(back.tips, rec.tips, rtol=1e-9)
    assert back.phase == rec.phase


@pytest.mark.parametrize(("text", "match"), [
    ("pull_1_mm,pull_12_mm\n1,2\n", r"column 'pull_12_mm': the design has no wire 12 \(it has wires 1..9\)"),
    ("pull_1_mm\nnan\n", r"row 1: pull_1_mm = nan: must be a finite number"),
    ("pull_1_mm\nabc\n", r"row 1: pull_1_mm = 'abc': must be a number"),
    ("time_s,pull_1_mm\n0.2,1\n0.1,2\n", r"row 2: time_s = 0.1 is before the previous row's 0.2"),
    ("pull_1_mm,tension_1_n\n1,2\n", r"wire 1 has both"),
    ("pull_1_mm,tip_x_mm\n1,2\n", r"column 'tip_x_mm' needs tip_y_mm, tip_z_mm"),
    ("pull_1_mm,bogus\n1,2\n", r"unknown column 'bogus'"),
    ("phase,tip_x_mm,tip_y_mm,tip_z_mm\na,1,2,3\n", r"nothing drives the wires"),
    ("pull_1_mm\n1,2\n", r"row 1: 2 values but the header has 1 columns"),
    ("tension_2_n\n-1\n", r"tension_2_n = -1: must be >= 0 N"),
    ("# only a comment\n", r"no header and no rows"),
])
def test_bad_recordings_are_one_line_errors(tmp_path, text, match):
    with pytest.raises(RecordingError, match=match) as info:
        load_recording(_write(tmp_path, text), 9)
    assert "\n" not in str(info.value)


def test_calibration_needs_tips(tmp_path):
    with pytest.raises(RecordingError, match="no measured tips"):
        load_recording(_write(tmp_path, "pull_1_mm\n1\n"), 9, need_tips=True)


def test_missing_file():
    with pytest.raises(RecordingError, match="cannot read"):
        load_recording(DATA / "no_such.csv", 9)


def test_ftdcr_converter_maps_servos_to_wires(tmp_path):
    # their column order is not the wire order: wire k + 1 is servo FTDCR_V6_SERVOS[k]
    servos = sorted(FTDCR_V6_SERVOS)
    head = "timestamp,pattern_label," + ",".join(f"servo_{s}_mm" for s in servos) + ",tip_x,tip_y,tip_z\n"
    values = {s: float(s) / 10 for s in servos}
    row = "100.5,rep1_tendon1_id20_pull," + ",".join(str(values[s]) for s in servos) + ",1,2,3\n"
    path = _write(tmp_path, head + row + row.replace("100.5", "101.0"))
    rec = recording_from_ftdcr_csv(path)
    np.testing.assert_allclose(rec.pulls[0] * 1e3, [values[s] for s in FTDCR_V6_SERVOS])
    np.testing.assert_allclose(rec.time, [0.0, 0.5])
    np.testing.assert_allclose(rec.tips[0], [1e-3, 2e-3, 3e-3])
    bad = _write(tmp_path, head + row.replace("tendon1_id20", "tendon1_id9"))
    with pytest.raises(RecordingError, match="says tendon 1 is servo 9, not 20"):
        recording_from_ftdcr_csv(bad)
