"""Issue 22 item 12: the first call's kernel compilation is reported apart from the solve's time."""

from __future__ import annotations

import io

import numpy as np
from numba import njit

import activecath as ac
from activecath.cli import solve as cli_solve
from activecath.models.compile_clock import compile_seconds, progress


def _fresh_kernel():
    """A kernel numba has not compiled yet (not cached: a new function object each call)."""

    @njit(cache=False)
    def work(x):
        total = 0.0
        for i in range(x.shape[0]):
            total += np.sin(x[i]) ** 2
        return total

    return work


def test_compile_time_is_not_the_solve_time(monkeypatch):
    model = ac.get_model("constant_curvature", "liu2020")
    model.solve(ac.Actuation(tensions=[1.0, 0, 0]))  # its own kernels compiled (or loaded)
    solve = model._solve
    kernel = _fresh_kernel()

    def solve_after_compiling(*args, **kwargs):
        kernel(np.zeros(3))  # compiled here, inside the solve
        return solve(*args, **kwargs)

    monkeypatch.setattr(model, "_solve", solve_after_compiling)
    before = compile_seconds()
    shape = model.solve(ac.Actuation(tensions=[1.0, 0, 0]))
    compiled = compile_seconds() - before
    assert compiled > 0.01  # numba's compile event was seen
    assert shape.info.compile_time >= compiled * (1 - 1e-9)
    assert shape.info.solve_time < 0.5 * compiled  # the closed-form solve itself takes ~ms
    assert shape.as_dict()["compile_time_ms"] == shape.info.compile_time * 1e3
    again = model.solve(ac.Actuation(tensions=[1.0, 0, 0]))
    assert again.info.compile_time == 0.0


def test_progress_line_says_kernels_are_compiling_once():
    stream = io.StringIO()
    with progress(stream):
        _fresh_kernel()(np.zeros(2))
    text = stream.getvalue()
    assert "compiling numba kernels (the first run only; they are cached for the next)" in text
    assert "1 done" in text and text.endswith("\n")
    quiet = io.StringIO()
    with progress(quiet):
        pass
    assert quiet.getvalue() == ""  # nothing compiled, nothing said


def test_solve_line_reports_compile_time_and_iterations_apart(capsys):
    shape = ac.get_model("cosserat", "liu2020").solve(ac.Actuation(tensions=[5.0, 0, 0]))
    cli_solve._print_shape(shape.with_info(compile_time=21.46, solve_time=0.0031))
    first = capsys.readouterr().out.splitlines()[0]
    assert "(3.100 ms, " in first and "numba kernels compiled first, once: 21.5 s, not counted" in first
    cli_solve._print_shape(shape.with_info(iterations=0, compile_time=0.0))
    first = capsys.readouterr().out.splitlines()[0]
    assert "0 iterations: the starting guess met the tolerance" in first and "compiled" not in first
    cli_solve._print_shape(shape.with_info(iterations=4))
    assert "4 iterations)" in capsys.readouterr().out.splitlines()[0]
