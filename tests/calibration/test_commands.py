"""The ``replay`` and ``calibrate`` commands: outputs, JSON keys, exit codes, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from activecath.cli.app import main

DATA = Path(__file__).parents[1] / "data"
EXCERPT = DATA / "ftdcr_v6" / "train_excerpt.csv"
SMALL = DATA / "one_section_friction.toml"

REPLAY_KEYS = {"rows", "rmse_mm", "rmse_percent_length", "mean_aligned_rmse_mm", "loading_rmse_mm",
               "unloading_rmse_mm", "max_error_mm", "non_converged", "rows_per_s"}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def small_recording(tmp_path_factory):
    """60 rows of the one-section design: wires 1 and 2 pulled up and back, tips from a made-up
    registration (a plain offset) so the file has every column of the format."""
    path = tmp_path_factory.mktemp("rec") / "small.csv"
    up = np.linspace(-0.5, 4.0, 15)
    ramp = np.concatenate([up, up[::-1]])
    lines = ["# synthetic", "time_s,phase,pull_1_mm,pull_2_mm,pull_3_mm,tip_x_mm,tip_y_mm,tip_z_mm"]
    for k, u in enumerate(np.concatenate([ramp, -1 + 0 * ramp])):
        p2 = -1.0 if k < 30 else ramp[k - 30]
        p1 = u if k < 30 else -1.0
        lines.append(f"{0.1 * k:.1f},{'a' if k < 30 else 'b'},{p1},{p2},-1,{10 + p1},{p2},{100 + 0.1 * k}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_replay_writes_parquet_and_figure(capsys, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    code, out, err = run(capsys, "replay", "ftdcr_v6", EXCERPT, "--out", tmp_path, "--json")
    assert code == 0, err
    metrics = json.loads(out)
    assert set(metrics) == REPLAY_KEYS and metrics["rows"] == 300 and metrics["non_converged"] == 0
    table = pq.read_table(tmp_path / "replay.parquet").to_pydict()
    for col in ("row", "time_s", "phase", "predicted_tip_x_mm", "predicted_tip_y_mm", "predicted_tip_z_mm",
                "tip_x_mm", "error_mm", "motion", "converged"):
        assert col in table
    assert len(table["row"]) == 300 and set(table["motion"]) <= {"loading", "unloading", "hold"}
    err_mm = np.array(table["error_mm"])
    assert np.sqrt(np.mean(err_mm**2)) == pytest.approx(metrics["rmse_mm"], rel=1e-9)
    assert (tmp_path / "replay.png").is_file()


@pytest.mark.parametrize(("header", "row", "match"), [
    ("pull_10_mm", "1", "the design has no wire 10"),
    ("pull_1_mm", "nan", "pull_1_mm = nan"),
])
def test_replay_bad_recording_exit_2(capsys, tmp_path, header, row, match):
    rec = tmp_path / "bad.csv"
    rec.write_text(f"{header}\n{row}\n")
    code, out, err = run(capsys, "replay", SMALL, rec, "--out", tmp_path / "out", "--json")
    assert code == 2 and match in err and err.count("\n") == 1 and out == ""
    assert not (tmp_path / "out").exists()


def test_time_going_backwards_exit_2(capsys, tmp_path):
    rec = tmp_path / "bad.csv"
    rec.write_text("time_s,pull_1_mm\n1.0,0\n0.5,0\n")
    code, _, err = run(capsys, "replay", SMALL, rec, "--out", tmp_path / "out")
    assert code == 2 and "time must not go backwards" in err


def test_latency_without_time_exit_2(capsys, tmp_path):
    design = tmp_path / "late.toml"
    design.write_text(SMALL.read_text() + "\n[tracker]\nlatency_s = 0.2\n")
    rec = tmp_path / "no_time.csv"
    rec.write_text("pull_1_mm\n0\n1\n")
    code, out, err = run(capsys, "replay", design, rec, "--out", tmp_path / "out", "--json")
    assert code == 2 and "latency_s = 0.2 needs the recording's time_s" in err and err.count("\n") == 1
    assert out == "" and not (tmp_path / "out").exists()


def test_fit_latency_without_time_exit_2(capsys, tmp_path):
    # asked for explicitly, latency is not silently dropped (the default groups drop it)
    rec = tmp_path / "no_time.csv"
    rec.write_text("pull_1_mm,tip_x_mm,tip_y_mm,tip_z_mm\n" + "".join(f"{k},0,0,100\n" for k in range(8)))
    code, out, err = run(capsys, "calibrate", SMALL, rec, "--fit", "registration,latency", "--out",
                         tmp_path / "out", "--json")
    assert code == 2 and "--fit latency" in err and "time_s" in err and err.count("\n") == 1
    assert out == "" and not (tmp_path / "out").exists()


def test_calibrate_without_tips_exit_2(capsys, tmp_path):
    rec = tmp_path / "no_tips.csv"
    rec.write_text("pull_1_mm\n0\n1\n")
    code, _, err = run(capsys, "calibrate", SMALL, rec, "--out", tmp_path / "out", "--json")
    assert code == 2 and "no measured tips" in err and err.count("\n") == 1


def test_calibrate_too_few_rows_exit_2(capsys, tmp_path):
    rec = tmp_path / "short.csv"
    rec.write_text("pull_1_mm,tip_x_mm,tip_y_mm,tip_z_mm\n0,0,0,100\n1,1,0,99\n")
    code, _, err = run(capsys, "calibrate", SMALL, rec, "--out", tmp_path / "out", "--json")
    assert code == 2 and "fewer than needed" in err


@pytest.mark.slow
def test_calibrate_json_and_calibrated_design_replays_alone(capsys, tmp_path, small_recording):
    code, out, err = run(capsys, "calibrate", SMALL, small_recording, "--validate", small_recording,
                         "--fit", "registration,zero_offset", "--max-evaluations", "4", "--out", tmp_path, "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data) >= {"parameters", "train", "validation", "calibrated_design"}
    assert set(data["train"]) == REPLAY_KEYS
    assert set(data["parameters"]["zero_offset_1_mm"]) == {"value", "std_error", "unit"}
    assert (tmp_path / "report.md").is_file() and (tmp_path / "calibrated.toml").is_file()
    code, out2, _ = run(capsys, "replay", data["calibrated_design"], small_recording, "--out", tmp_path / "r",
                        "--json")
    assert code == 0
    assert json.loads(out2)["rmse_mm"] == pytest.approx(data["train"]["rmse_mm"], rel=1e-9)


def test_help_of_both_commands(capsys):
    for command in ("replay", "calibrate"):
        with pytest.raises(SystemExit) as info:
            main([command, "--help"])
        assert info.value.code == 0
        assert "--out" in capsys.readouterr().out


@pytest.mark.slow
def test_default_groups_name_what_they_leave_out(capsys, tmp_path, small_recording):
    # without time_s the default fit has no latency to fit: it says so in the JSON and the report
    untimed = tmp_path / "untimed.csv"
    lines = small_recording.read_text().splitlines()
    head = lines.index(next(line for line in lines if line.startswith("time_s")))
    untimed.write_text("\n".join(lines[:head] + [",".join(c.split(",")[1:]) for c in lines[head:]]) + "\n")
    code, out, err = run(capsys, "calibrate", SMALL, untimed, "--max-evaluations", "2", "--out", tmp_path / "o",
                         "--json")
    assert code == 0, err
    data = json.loads(out)
    assert [entry["group"] for entry in data["left_out"]] == ["latency"]
    assert "time_s" in data["left_out"][0]["reason"] and "tracker_latency_s" not in data["parameters"]
    assert "Left out of the default fit: latency" in (tmp_path / "o" / "report.md").read_text()
    code, out, err = run(capsys, "calibrate", SMALL, small_recording, "--fit", "registration", "--max-evaluations",
                         "2", "--out", tmp_path / "p", "--json")
    assert code == 0 and json.loads(out)["left_out"] == []  # groups named: nothing left out
