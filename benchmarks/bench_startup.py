"""Where a user waits for a new process: the command line's start-up and first calls (issue 20).

Each figure is the wall time of a whole command in a new Python process (interpreter start,
imports, numba's cache loads, the work, the output), the median of a few runs:

- ``activecath ik two_section --tip 60,20,370 --json``: target <= 2 s in a new process once the
  design's table of IK starts is stored (``activecath.kinematics._ik_seeds``, one build per design and code
  version); the first run for a design, with an empty table cache, is measured too (it builds
  and stores the table).
- ``activecath solve liu2020 --model cosserat --tension 1=5 --json`` with numba's cache warm:
  target <= 0.6 s.
- an 8-point ``activecath sweep`` (liu2020, cosserat, 8 tensions), start-up included: <= 4 s.
- the first cosserat solve in a process whose numba cache is empty (``NUMBA_CACHE_DIR`` a new
  folder): target <= 8 s. Set ``ACTIVECATH_BENCH_COLD=0`` to skip it (it compiles for ~30 s).

The machine's 2 cores are shared by other work: every note gives the load average, and
``python -X importtime -m activecath.cli ...`` shows what a command imports.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

IK = ["ik", "two_section", "--tip", "60,20,370", "--json"]
SOLVE = ["solve", "liu2020", "--model", "cosserat", "--tension", "1=5", "--json"]
SWEEP = textwrap.dedent("""\
    name = "bench_startup"
    designs = ["liu2020"]
    models = ["cosserat"]
    batch_size = 8
    [actuation]
    control = "tension"
    sampling = "grid"
    [actuation.wires]
    1 = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    """)
FIRST_SOLVE = ("import activecath as ac; "
               "ac.get_model('cosserat', 'liu2020').solve(ac.Actuation(tensions=[5.0, 0.0, 0.0]))")


def _run(argv: list[str], env: dict[str, str] | None = None) -> float:
    """Wall time (s) of one new process running ``argv``; it must exit 0."""
    start = time.perf_counter()
    done = subprocess.run(argv, env={**os.environ, **(env or {})}, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()[-500:]}")
    return elapsed


def _cli(args: list[str]) -> list[str]:
    return [sys.executable, "-m", "activecath.cli", *args]


def _median_s(make, repeat: int) -> tuple[float, list[float]]:
    times = [make() for _ in range(repeat)]
    return statistics.median(times), times


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def _row(name: str, seconds: float, target_s: float | None, note: str) -> dict:
    return {"name": name, "median_ms": seconds * 1e3, "target_ms": None if target_s is None else target_s * 1e3,
            "note": note}


def run() -> list[dict]:
    rows = []
    _run(_cli(SOLVE))  # numba's cache filled for what follows (the warm figures)
    with tempfile.TemporaryDirectory() as tables:
        env = {"ACTIVECATH_CACHE_DIR": tables}
        first = _run(_cli(IK), env)
        rows.append(_row("cli ik two_section, first for the design (builds the start table)", first, None,
                         f"one run, an empty table cache; {_load()}"))
        median, times = _median_s(lambda: _run(_cli(IK), env), 5)
        rows.append(_row("cli ik two_section, new process, table stored", median, 2.0,
                         f"runs {', '.join(f'{t:.2f}' for t in times)} s; {_load()}"))
    median, times = _median_s(lambda: _run(_cli(SOLVE)), 5)
    rows.append(_row("cli solve liu2020 cosserat --json, warm cache", median, 0.6,
                     f"runs {', '.join(f'{t:.2f}' for t in times)} s; {_load()}"))
    with tempfile.TemporaryDirectory() as folder:
        sweep = Path(folder) / "sweep.toml"
        sweep.write_text(SWEEP)

        def one_sweep() -> float:
            out = Path(tempfile.mkdtemp(dir=folder))
            return _run(_cli(["sweep", str(sweep), "--out", str(out / "out"), "--json"]))

        median, times = _median_s(one_sweep, 3)
        rows.append(_row("cli sweep, 8 points, start-up included", median, 4.0,
                         f"runs {', '.join(f'{t:.2f}' for t in times)} s; one batch: solved in the command's "
                         f"process; {_load()}"))
    if os.environ.get("ACTIVECATH_BENCH_COLD", "1") != "0":
        with tempfile.TemporaryDirectory() as cache:
            cold = _run([sys.executable, "-c", FIRST_SOLVE], {"NUMBA_CACHE_DIR": cache})
        rows.append(_row("first cosserat solve, empty numba cache", cold, 8.0,
                         f"one run, new process, NUMBA_CACHE_DIR empty (compiles every kernel it calls); {_load()}"))
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['name']:70s} {row['median_ms']:9.0f} ms  (target {row['target_ms']})  {row['note']}")
