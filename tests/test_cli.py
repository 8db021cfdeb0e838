"""The command line: output contract, readable errors, exit codes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import activecath as ac
from activecath.cli import app as cli
from activecath.cli.app import main


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_designs_and_show(capsys):
    code, out, _ = run(capsys, "designs")
    assert code == 0 and "liu2020" in out and "two_section" in out
    code, out, _ = run(capsys, "show", "liu2020")
    assert code == 0 and "EI 0.00050894" in out
    code, out, _ = run(capsys, "show", "liu2020", "--json")
    assert json.loads(out)["flexible_length_mm"] == pytest.approx(20.0)


def test_solve_json_contract(capsys):
    code, out, _ = run(capsys, "solve", "liu2020", "--model", "constant_curvature", "--pull", "1=1.309", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("model", "converged", "tip_position_mm", "tip_rotation", "bending_angle_deg",
                "bending_direction_deg", "wire_displacements_mm", "wire_tensions_n", "backbone_mm",
                "disks_mm", "solve_time_ms"):
        assert key in d
    assert d["converged"] is True
    assert d["wire_displacements_mm"][0] == pytest.approx(1.309)
    assert len(d["disks_mm"]) == 5
    assert len(d["bending_angle_deg"]) == 1


def test_solve_table_and_tension(capsys):
    code, out, _ = run(capsys, "solve", "liu2020", "--tension", "1=5")
    assert code == 0 and "tip position" in out and "converged" in out


def test_inverse_round_trip(capsys):
    code, out, _ = run(capsys, "inverse", "liu2020", "--model", "constant_curvature", "--bend", "1=30@60", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["success"] is True
    assert d["forward"]["bending_angle_deg"][0] == pytest.approx(30.0)
    assert d["forward"]["bending_direction_deg"][0] == pytest.approx(60.0)
    pulls = d["wire_displacements_mm"]
    args = [f"--pull={i + 1}={p}" for i, (p, t) in enumerate(zip(pulls, d["wire_tensions_n"], strict=True)) if t > 0]
    code, out, _ = run(capsys, "solve", "liu2020", *args, "--json")
    assert json.loads(out)["bending_angle_deg"][0] == pytest.approx(30.0, abs=1e-6)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["solve", "nope", "--tension", "1=1"], "no such file and no built-in design"),
        (["solve", "liu2020", "--tension", "4=1"], "wire must be 1..3"),
        (["solve", "liu2020", "--tension", "1=x"], "expected WIRE=VALUE"),
        (["solve", "liu2020", "--tension", "1=-2"], "tensions must be >= 0"),
        (["solve", "liu2020", "--tension", "1=1", "--tip-force-n", "0,0,1"], "does not support tip forces"),
        (["solve", "liu2020", "--tension", "1=1", "--tip-force-n", "0,1"], "expected three numbers"),
        (["solve", "liu2020", "--model", "bogus", "--tension", "1=1"], "unknown model 'bogus'"),
        (["solve", "liu2020", "--tension", "1=1", "--option", "wire_path=spline"], "wire_path must be"),
        (["solve", "liu2020"], "give at least one"),
        (["inverse", "liu2020", "--bend", "2=30@0"], "section must be 1..1"),
    ],
)
def test_errors_are_one_line(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_design_file_error_names_field(tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text(
        'name = "d"\n[backbone]\nouter_diameter_mm = 0.6\nyoungs_modulus_gpa = 80\n'
        "[[sections]]\nlength_mm = 25\ndisk_count = 4\ndisk_diameter_mm = 6\n"
        "[[wires]]\nsection = 1\nangle_deg = 0\nrouting_radius_mm = 2.5\n"
        "[[wires]]\nsection = 1\nangle_deg = 120\nrouting_radius_mm = 4.5\n"
    )
    code, _, err = run(capsys, "show", str(path))
    assert code == 2 and "wires[2].routing_radius_mm = 4.5" in err


def test_console_script_help():
    for args in ([], ["solve"], ["inverse"], ["show"]):
        result = subprocess.run([sys.executable, "-m", "activecath.cli", *args, "--help"],
                                capture_output=True, text=True, check=False)
        assert result.returncode == 0 and "usage:" in result.stdout


def test_nan_never_printed(capsys):
    code, out, _ = run(capsys, "solve", "liu2020", "--pull", "1=2", "--json")
    d = json.loads(out)
    assert all(math.isfinite(x) for row in d["backbone_mm"] for x in row)


# --- loose ends of issue 9 item 8 --------------------------------------------------------------
@pytest.mark.regression  # expected values are this project's own earlier output
def test_solve_readable_output_has_warnings_and_no_doubled_wording(capsys):
    # liu2020 wire 1 at 5 N: strain 5 N / (800 MPa * pi/4 * (0.3 mm)^2) = 8.84 % > its 2.5 % limit.
    code, out, _ = run(capsys, "solve", "liu2020", "--tension", "1=5")
    assert code == 0
    assert "converged (converged" not in out and ": converged (" in out
    assert "warnings:\n  - wire 1 strain 8.84 % exceeds its elastic limit 2.5 %" in out
    # the beam law: curvature tau r / EI on the flexible length, strain times the 0.3 mm radius
    assert "max strain 0.7368 %" in out  # 5 N * 2.5 mm / (80 GPa * pi 0.6^4 / 64 mm^4) * 0.3 mm
    code, out, _ = run(capsys, "solve", "liu2020", "--tension", "1=5", "--json")
    d = json.loads(out)
    assert d["warnings"] == ["wire 1 strain 8.84 % exceeds its elastic limit 2.5 %"]
    assert d["max_strain"] == pytest.approx(0.007368, rel=1e-3)  # a fraction in JSON
    assert d["max_strain_percent"] == pytest.approx(100 * d["max_strain"], rel=1e-12)


def test_negative_angle_is_read_as_a_value_and_refused_clearly(capsys, tmp_path):
    code, _, err = run(capsys, "compare", "--angles", "-5,10", "--models", "constant_curvature",
                       "--out", str(tmp_path / "r"))
    assert code == 2 and err.count("\n") == 1
    assert "--angles '-5,10': every angle must be >= 0 and < 180 deg, got -5" in err
    assert not (tmp_path / "r").exists()
    code, out, _ = run(capsys, "solve", "liu2020", "--model", "cosserat", "--tension", "1=1",
                       "--tip-force-n", "-0.01,0,0", "--json")
    assert code == 0 and json.loads(out)["converged"] is True


@pytest.mark.parametrize("kind", ["file_parent", "proc"])
def test_unwritable_out_is_found_before_any_solve(capsys, tmp_path, monkeypatch, kind):
    from activecath.studies import compare as study

    def no_solves(*args, **kwargs):
        raise AssertionError("the study ran before --out was checked")

    monkeypatch.setattr(study, "run_study", no_solves)
    if kind == "file_parent":
        (tmp_path / "a_file").write_text("x")
        out, needle = tmp_path / "a_file" / "report", "is a file, so the folder cannot be made"
    else:
        if not Path("/proc").is_dir():
            pytest.skip("no /proc here")
        out, needle = Path("/proc/activecath-report"), "cannot write in /proc"
    code, _, err = run(capsys, "compare", "--models", "constant_curvature", "--out", str(out))
    assert code == 2 and needle in err and err.count("\n") == 1


def test_a_directory_as_design_says_so(capsys, tmp_path):
    code, _, err = run(capsys, "solve", str(tmp_path), "--tension", "1=1")
    assert code == 2 and "is a directory, not a design file" in err and "no such file" not in err


def test_inverse_solution_prints_in_one_line(liu2020):
    from activecath.kinematics.inverse import inverse

    model = ac.get_model("constant_curvature", liu2020)
    sol = inverse(model, ac.BendTarget(angle=0.5))
    text = str(sol)
    assert "\n" not in text and len(text) < 400 and repr(sol) == text
    assert text.startswith("InverseSolution(success=True, tensions_n=[") and "<Shape of constant_curvature>" in text


def test_compare_output_has_no_progress_litter_when_not_a_terminal(tmp_path):
    # stderr is a pipe here (not a terminal): tqdm is disabled, nothing runs into the tables.
    result = subprocess.run(
        [sys.executable, "-m", "activecath.cli", "compare", "--models", "constant_curvature",
         "--angles", "0,30", "--out", str(tmp_path / "r")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, check=False)
    assert result.returncode == 0
    assert result.stdout.startswith("Wire shortening inside the catheter, mm (Table II)\n")
    assert "\r" not in result.stdout and "case/s" not in result.stdout


def test_compare_json(capsys, tmp_path):
    code, out, _ = run(capsys, "compare", "--models", "constant_curvature", "--angles", "30",
                       "--out", str(tmp_path / "r"), "--json")
    assert code == 0
    d = json.loads(out)
    assert d["cases"][0]["wire_shortening_mm"] == pytest.approx(2.5 * math.pi / 6, rel=1e-12)
    assert "fraction" in d["units"]["max_strain"]


# --- optional extras: the message names the extra ----------------------------------------------
@pytest.fixture
def without_mujoco(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now raises ImportError
    for name in [m for m in sys.modules if m.startswith("activecath.models.multibody")
                 or m.startswith("activecath.models._mjcf")]:
        monkeypatch.delitem(sys.modules, name)


def test_missing_multibody_extra_is_named(without_mujoco, capsys, liu2020):
    with pytest.raises(ac.ModelUnavailableError, match=r"pip install 'activecath\[multibody\]'"):
        ac.get_model("multibody", liu2020)
    code, out, _ = run(capsys, "models")
    assert code == 0 and "pip install 'activecath[multibody]'" in out
    code, _, err = run(capsys, "export-mjcf", "liu2020", "-o", "/tmp/never.xml")
    assert code == 2 and "pip install 'activecath[multibody]'" in err and err.count("\n") == 1
    code, _, err = run(capsys, "solve", "liu2020", "--model", "multibody", "--tension", "1=1")
    assert code == 2 and "pip install 'activecath[multibody]'" in err


def test_compare_without_the_report_extra_writes_the_numbers_and_names_the_extra(monkeypatch, capsys, tmp_path):
    # issue 22 item 13: the numbers need no figures
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    code, out, err = run(capsys, "compare", "--models", "constant_curvature", "--angles", "0,30",
                         "--out", str(tmp_path / "r"))
    assert code == 0 and err.count("\n") == 1
    assert "figures were not drawn: they need matplotlib" in err and "pip install 'activecath[report]'" in err
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == ["report.md", "results.json", "table.csv"]
    assert "pip install 'activecath[report]'" in (tmp_path / "r" / "report.md").read_text()
    assert "Wire shortening" in out
    rows = (tmp_path / "r" / "table.csv").read_text().splitlines()
    assert len(rows) == 3  # header + one row per angle
    code, out, _ = run(capsys, "compare", "--models", "constant_curvature", "--angles", "30",
                       "--out", str(tmp_path / "j"), "--json")
    d = json.loads(out)
    assert code == 0 and sorted(d["files"]) == ["report.md", "results.json", "table.csv"]
    assert d["cases"][0]["wire_shortening_mm"] == pytest.approx(2.5 * math.pi / 6, rel=1e-12)


# --- the command registry ----------------------------------------------------------------------
def register(subparsers):
    """A contributed command, as another package would write it (used by the tests below)."""
    p = subparsers.add_parser("echo-design", help="test command", description="print a design's name")
    p.add_argument("design")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cli.lazy(f"{__name__}:cmd_echo_design"))


def cmd_echo_design(args):
    cat = ac.load_design(args.design)
    print(json.dumps({"name": cat.name}) if args.json else cat.name)
    return 0


@pytest.fixture
def contributed(monkeypatch):
    monkeypatch.setattr(cli, "EXTRA_COMMANDS", (
        cli.CommandEntry("echo-design", "print a design's name (test)", f"{__name__}:register"),
        cli.CommandEntry("needs-extra", "a command whose module is missing (test)",
                         "activecath_no_such_module.cli:register", extra="sweeps"),
    ))


def test_contributed_command_runs(contributed, capsys):
    code, out, _ = run(capsys, "echo-design", "two_section", "--json")
    assert code == 0 and json.loads(out) == {"name": "two_section"}


def test_contributed_command_module_is_imported_only_for_its_command(contributed, capsys, monkeypatch):
    imported = []
    real = cli.importlib.import_module

    def spy(name, *args):
        imported.append(name)
        return real(name, *args)

    monkeypatch.setattr(cli.importlib, "import_module", spy)
    code, out, _ = run(capsys, "designs")
    assert code == 0 and "liu2020" in out
    assert __name__ not in imported and "activecath_no_such_module.cli" not in imported
    with pytest.raises(SystemExit):
        main(["--help"])
    listing = capsys.readouterr().out
    assert "echo-design" in listing and "needs-extra" in listing


def test_contributed_command_with_missing_module_names_the_extra(contributed, capsys):
    code, _, err = run(capsys, "needs-extra", "liu2020", "--whatever", "1")
    assert code == 2 and err.count("\n") == 1
    assert "command 'needs-extra' is not available here" in err and "pip install 'activecath[sweeps]'" in err


def test_package_exports_load_lazily():
    # Every public name resolves (PEP 562), and importing the package alone loads no model,
    # no design reader (pydantic) and no plotting.
    for name in ac.__all__:
        assert getattr(ac, name) is not None
    code = ("import sys, activecath, activecath.cli; "
            "print(sorted(m for m in ('pydantic', 'scipy', 'numba', 'matplotlib', 'activecath.design.files') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


# --- issue 22 items 6 and 7: exit status through a pipe; our failures are not "bad input" -----
@pytest.mark.parametrize(("args", "expected"), [
    (["ik", "liu2020", "--tip", "500,0,0"], 3),  # 500 mm is 20 times the 25 mm catheter: unreachable
    (["solve", "liu2020", "--tension", "1=1"], 0),
])
def test_a_reader_gone_keeps_the_exit_status(args, expected):
    # `activecath ... | true`: the reader closes the pipe before anything is written.
    proc = subprocess.Popen([sys.executable, "-m", "activecath.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == expected
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_pipe_safe_stdout_sends_the_rest_to_devnull(tmp_path):
    import os

    read_end, write_end = os.pipe()
    os.close(read_end)
    stream = os.fdopen(os.dup(write_end), "w", buffering=1)
    os.close(write_end)
    guard = cli._PipeSafeStdout(stream)
    guard.write("line\n")  # EPIPE here: from now on devnull
    guard.write("more\n")
    guard.flush()
    assert guard.broken
    stream.close()


@pytest.mark.parametrize("failure", [
    RuntimeError("a workspace of the wrong size"),
    KeyError("slots"),
    "numpy",  # a ValueError raised inside numpy, not by our validation
])
def test_our_failures_exit_3_with_a_plain_line(capsys, monkeypatch, failure):
    import numpy as np

    def broken(args):
        if failure == "numpy":
            np.zeros(3) + np.zeros(2)  # operands could not be broadcast together
        raise failure

    monkeypatch.setattr(cli, "cmd_show", broken)
    code, _, err = run(capsys, "show", "liu2020")
    assert code == 3 and err.count("\n") == 1
    assert "internal error" in err and "not in your input" in err and "Traceback" not in err


def test_bad_input_is_still_exit_2(capsys, monkeypatch):
    def refuses(args):
        ac.get_model("no_such_model", ac.load_design("liu2020"))  # our own ValueError

    monkeypatch.setattr(cli, "cmd_show", refuses)
    code, _, err = run(capsys, "show", "liu2020")
    assert code == 2 and "error: " in err and "no_such_model" in err and "internal" not in err
