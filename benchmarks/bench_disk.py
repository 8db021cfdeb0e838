"""Disk-resolved model: cold and warm solves through the full interface, pull control, friction path.

Target (issue "one solve strategy"): public ``solve()`` <= 0.8 ms median over the two-segment
robot's 34 load cases (:mod:`benchmarks._cases`), Shape, gate and error control included
(the cost of the error control is the difference to ``error_control=False``). The earlier
target (issue 4) was 5 ms for mixed tensions with a 0.1 N tip force.
"""

from __future__ import annotations

import os

import numpy as np

import activecath as ac
from activecath.design.catheter import replace
from benchmarks._cases import two_section_cases
from benchmarks._timing import median_ms


def run() -> list[dict]:
    nan = np.nan
    two = ac.get_model("disk", "two_section")
    mixed = ac.Actuation(tensions=[2.0, 0.0, 1.0, 0.0, 1.5, 0.5], tip_force=[0.1, 0.0, 0.0])
    first = two.solve(mixed)
    steps = int(two.gap_steps.sum())

    # a warm-started sweep: each solve starts from the previous one (as solve_path does)
    sweep = [ac.Actuation(tensions=[2.0 + 0.01 * k, 0.0, 1.0, 0.0, 1.5, 0.5], tip_force=[0.1, 0.0, 0.0])
             for k in range(50)]

    def warm_sweep() -> None:
        previous = first
        for a in sweep:
            previous = two.solve(a, initial_guess=previous)

    # pulls that stay taut against the tip force (a +x force would slacken wires 1 and 4)
    pull = ac.Actuation(displacements=[4e-3, nan, nan, 2e-3, nan, nan], tip_force=[-0.1, 0.0, 0.0])
    liu = ac.get_model("disk", "liu2020")
    liu_tension = ac.Actuation(tensions=[5.0, 0.0, 0.0])
    cat = ac.load_design("liu2020")
    rough = ac.get_model("disk", replace(cat, wires=tuple(replace(w, friction_coefficient=0.2) for w in cat.wires)))
    values = np.linspace(0.0, 4.0, 9)
    per_loop = 2 * len(values)
    loop_ms = median_ms(lambda: rough.hysteresis_loop(0, values), repeat=5, warmup=1)
    # wall-clock medians depend on what else runs on the machine: say how loaded it was
    load = f"load avg {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    import statistics
    import time

    def over_cases(model):
        cases = two_section_cases()
        for a in cases:
            model.solve(a)
        times = []
        for _ in range(3):
            for a in cases:
                t0 = time.perf_counter()
                model.solve(a)
                times.append(time.perf_counter() - t0)
        return statistics.median(times) * 1e3

    fixed = ac.get_model("disk", "two_section", error_control=False)
    B = 200
    T = np.array([2.0, 0.0, 1.0, 0.0, 1.5, 0.5])[None, :] * np.linspace(0.5, 1.5, B)[:, None]
    two.solve_batch(tensions=T[:8])
    t0 = time.perf_counter()
    two.solve_batch(tensions=T)
    batch_ms = (time.perf_counter() - t0) / B * 1e3
    rows = [
        {"name": "disk two_section solve() (34 load cases)", "median_ms": over_cases(two), "target_ms": 0.8,
         "note": "Shape, gate and error control included"},
        {"name": "disk two_section solve(), error_control=False", "median_ms": over_cases(fixed),
         "target_ms": None, "note": "one level: the difference is the error control's cost"},
        {"name": "disk two_section solve_batch, per solve", "median_ms": batch_ms, "target_ms": None,
         "note": f"{1e3 / batch_ms:,.0f} solves/s, chunks of rows in threads (the march releases the GIL)"},
        {"name": "disk two_section cold solve (mixed tensions, 0.1 N tip force)",
         "median_ms": median_ms(lambda: two.solve(mixed)), "target_ms": 5.0,
         "note": f"full Shape; {first.info.iterations} Newton iterations, {steps} RK4 steps"},
        {"name": "disk two_section warm-started solve in a sweep",
         "median_ms": median_ms(warm_sweep, repeat=5, warmup=1) / len(sweep), "target_ms": None,
         "note": "per solve, 50-step tension sweep"},
        {"name": "disk two_section cold solve (pull control, -0.1 N tip force)",
         "median_ms": median_ms(lambda: two.solve(pull), repeat=20), "target_ms": None,
         "note": "tensions of the two pulled wires are unknowns"},
        {"name": "disk liu2020 cold solve (tension)", "median_ms": median_ms(lambda: liu.solve(liu_tension)),
         "target_ms": None, "note": ""},
        {"name": "disk liu2020 friction loop (mu 0.2), per solve", "median_ms": loop_ms / per_loop,
         "target_ms": None, "note": f"hysteresis_loop: {per_loop} warm-started solves"},
    ]
    for row in rows:
        row["note"] = f"{row['note']}; {load}" if row["note"] else load
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['name']:<70} {row['median_ms']:8.3f} ms  target {row['target_ms']}  {row['note']}")
