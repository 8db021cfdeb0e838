"""``activecath view``: exit codes, JSON, files written, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from activecath import Actuation, get_model
from activecath.cli.app import main
from activecath.design.units import MM


def test_view_help_lists_the_flags(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["view", "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--model", "--port", "--host", "--no-browser", "--vessel", "--workspace", "--screenshot", "--glb"):
        assert flag in out


def test_view_writes_glb_and_json(tmp_path, capsys):
    glb = tmp_path / "scene.glb"
    code = main(["view", "liu2020", "--model", "constant_curvature", "--tension", "1=3", "--glb", str(glb),
                 "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)  # stdout is one JSON object (viser's banner kept off it)
    assert out["written"] == {"glb": str(glb)} and glb.stat().st_size > 1000
    assert out["url"].startswith("http://127.0.0.1:")
    direct = get_model("constant_curvature", "liu2020").solve(Actuation(tensions=[3.0, 0.0, 0.0]))
    np.testing.assert_allclose(out["tip_position_mm"], direct.tip_position / MM, atol=1e-9)


def test_view_exit_3_when_the_given_values_do_not_solve(tmp_path, capsys, monkeypatch):
    from activecath.models.base import ConvergenceError, Model

    real_solve = Model.solve

    def failing_above_10_n(self, actuation, **kwargs):  # a solver that gives up on large tensions
        if actuation.tensions is not None and actuation.tensions[0] > 10.0:
            raise ConvergenceError(f"model {self.name!r}: numerical failure during solve: a test failure")
        return real_solve(self, actuation, **kwargs)

    monkeypatch.setattr(Model, "solve", failing_above_10_n)
    code = main(["view", "liu2020", "--tension", "1=15", "--glb", str(tmp_path / "s.glb"), "--json"])
    assert code == 3
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] is False and "a test failure" in out["reason"]
    assert out["tip_position_mm"] == pytest.approx([0.0, 0.0, 25.0])  # the last good shape: straight
    assert (tmp_path / "s.glb").exists()  # the file shows that shape


def test_view_refuses_values_outside_the_sliders(capsys):
    assert main(["view", "liu2020", "--tension", "1=200", "--glb", "/nonexistent/x.glb"]) == 2
    assert "range is 0..32" in capsys.readouterr().err  # the 180 deg tension to 0.1 N (test_controls)


@pytest.mark.parametrize(("argv", "words"), [
    (["--tension", "1=2", "--pull", "2=1"], "not both"),
    (["--size", "big"], "--size"),
    (["--model", "nope"], "unknown model"),
    (["--tension", "9=1"], "wire must be 1..3"),
    (["--port", "70000"], "--port"),
])
def test_view_bad_input_is_one_line_and_exit_2(argv, words, tmp_path, capsys):
    code = main(["view", "liu2020", "--glb", str(tmp_path / "x.glb"), *argv])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "x.glb").exists()


@pytest.mark.slow
def test_view_serves_until_stopped():
    """The real command: prints its URL at once, serves the page, stops cleanly on SIGTERM."""
    import re
    import signal
    import subprocess
    import sys
    import urllib.request

    proc = subprocess.Popen([sys.executable, "-m", "activecath.cli", "view", "liu2020", "--model",
                             "constant_curvature", "--port", "0", "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+", line).group(0)  # bound to this machine only
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200 and b"<html" in page.read(2000).lower()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_busy_port_is_said(tmp_path, capsys):
    """Issue 22 item 11: viser moves to the next free port by itself; the command says so."""
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = main(["view", "liu2020", "--model", "constant_curvature", "--port", str(port),
                     "--glb", str(tmp_path / "s.glb"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0
    served = int(json.loads(out)["url"].rsplit(":", 1)[1])
    assert served != port and f"port {port} is busy; serving on port {served} instead" in err
