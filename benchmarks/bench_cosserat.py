"""Cosserat model: the public solve() with its Shape, warm sweeps, the batch path, Jacobians.

Targets (issue "one solve strategy", this 2-core machine):
- public ``solve()`` including the Shape: median <= 0.25 ms over the two-segment robot's 34
  load cases (tendon tensions, tip forces and moments; :mod:`benchmarks._cases`);
- ``solve_batch``: >= 10,000 solves/s on ``two_section`` (a 10,000-row tension sweep), and the
  same under pull control and mixed control (issue 20: the pulls the tension sweep needs on
  wires 1 and 5; mixed: those pulls with wires 2 and 6 under tension).
The cost of the error control is the difference to ``error_control=False`` (one level only).
Everything is a real solve to the same tolerances; the plausibility gate is included.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import activecath as ac
from benchmarks._cases import two_section_cases
from benchmarks._timing import median_ms


def _median_over_cases(model, cases, repeat=5):
    for a in cases:
        model.solve(a)
    times = []
    for _ in range(repeat):
        for a in cases:
            t0 = time.perf_counter()
            model.solve(a)
            times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def _warm_sweep(model, tensions, force):
    scales = np.linspace(0.8, 1.0, 41)
    times = []
    for _ in range(3):
        prev = model.solve(ac.Actuation(tensions=tensions * scales[0], tip_force=force))
        for sc in scales[1:]:
            act = ac.Actuation(tensions=tensions * sc, tip_force=force)
            t0 = time.perf_counter()
            prev = model.solve(act, initial_guess=prev)
            times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def run() -> list[dict]:
    rows = []
    cases = two_section_cases()
    model = ac.get_model("cosserat", "two_section")
    fixed = ac.get_model("cosserat", "two_section", error_control=False)
    rows.append({"name": "cosserat two_section solve() (34 load cases)",
                 "median_ms": _median_over_cases(model, cases), "target_ms": 0.25,
                 "note": "Shape and gate included; error control on"})
    rows.append({"name": "cosserat two_section solve(), error_control=False",
                 "median_ms": _median_over_cases(fixed, cases), "target_ms": None,
                 "note": "one level: the difference is the error control's cost"})
    liu = ac.get_model("cosserat", "liu2020")
    rows.append({"name": "cosserat liu2020 solve(), wire 1 at 5 N",
                 "median_ms": median_ms(lambda: liu.solve(ac.Actuation(tensions=[5.0, 0, 0])), repeat=200),
                 "target_ms": None, "note": "cold"})
    base, force = np.array([4.0, 1.0, 0.0, 0.0, 2.0, 0.5]), np.array([0.0, 0.1, 0.0])
    rows.append({"name": "cosserat two_section warm sweep step, solve()",
                 "median_ms": _warm_sweep(model, base, force), "target_ms": 0.1,
                 "note": "initial_guess = previous Shape (sweep predictor)"})
    B = 10_000
    T = base[None, :] * np.linspace(0.5, 1.5, B)[:, None]
    F = np.tile(force, (B, 1))
    model.solve_batch(tensions=T[:64], tip_forces=F[:64])
    t0 = time.perf_counter()
    res = model.solve_batch(tensions=T, tip_forces=F)
    per = (time.perf_counter() - t0) / B
    rows.append({"name": "cosserat two_section solve_batch, per solve",
                 "median_ms": per * 1e3, "target_ms": 0.1,
                 "note": f"{1 / per:,.0f} solves/s (target 10,000/s); {int(res.converged.sum())}/{B} converged"})
    D = np.full_like(T, np.nan)
    D[:, [0, 4]] = res.displacements[:, [0, 4]]
    T_mixed = np.where(np.isnan(D), T, np.nan)
    T_mixed[:, [2, 3]] = np.nan
    for label, kw in (("pull control", dict(displacements=D)),
                      ("mixed control", dict(displacements=D, tensions=T_mixed))):
        model.solve_batch(tip_forces=F[:64], **{k: v[:64] for k, v in kw.items()})
        t0 = time.perf_counter()
        got = model.solve_batch(tip_forces=F, **kw)
        per = (time.perf_counter() - t0) / B
        rows.append({"name": f"cosserat two_section solve_batch, {label}, per solve",
                     "median_ms": per * 1e3, "target_ms": 0.1,
                     "note": f"{1 / per:,.0f} solves/s (target 10,000/s); {int(got.converged.sum())}/{B} converged"})
    act = cases[0]
    shape = model.solve(act)
    rows.append({"name": "cosserat two_section jacobian (exact)",
                 "median_ms": median_ms(lambda: model.jacobian(act, shape=shape), repeat=100),
                 "target_ms": None, "note": "one sensitivity pass, implicit function theorem"})
    rows.append({"name": "cosserat two_section solve_tip (solve + Jacobian, no Shape)",
                 "median_ms": median_ms(lambda: model.solve_tip(act), repeat=100),
                 "target_ms": None, "note": ""})
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['name']:55s} {row['median_ms']:8.4f} ms  (target {row['target_ms']})  {row['note']}")
