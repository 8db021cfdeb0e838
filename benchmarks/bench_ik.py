"""Inverse kinematics (activecath.kinematics.ik): path-following rate and cold solves, every model.

Targets (issue 11): ``ik.track`` >= 1,000 targets/s along smooth paths for ``cosserat`` on
liu2020 and two_section (<= 1 ms per target); a cold ``ik.solve`` median <= 2 ms;
``constant_curvature`` >= 20,000 targets/s (<= 0.05 ms per target). ``disk`` and ``multibody``
are measured too (no target).

Paths are reachable by construction: the tips of forward solves of a smooth tension path (the
bend direction turns once around while its size breathes), their spacing in the note. Cold
targets: tips of 40 seeded random tensions (up to 40 % of the tension that bends the catheter
by 180 deg with one wire). Every row says which Jacobian path the model has (its own
exact ``jacobian``/``solve_tip`` or the generic differences) and the machine's load average,
since this machine's 2 cores are shared.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

import activecath as ac
from activecath.kinematics import ik
from activecath.models.base import Model

#: (model, design, path targets, cold targets, target ms per path target, target cold ms)
CASES = [
    ("cosserat", "liu2020", 1000, 40, 1.0, 2.0),
    ("cosserat", "two_section", 1000, 40, 1.0, 2.0),
    ("constant_curvature", "liu2020", 10000, 40, 0.05, 2.0),
    ("constant_curvature", "two_section", 10000, 40, 0.05, 2.0),
    ("disk", "liu2020", 40, 5, None, None),
    ("multibody", "liu2020", 20, 3, None, None),
]


def smooth_path(model: Model, count: int) -> np.ndarray:
    """Tips of a smooth tension path, solved by the model's batch path."""
    cat = model.catheter
    t = np.linspace(0.0, 2.0 * math.pi, count)
    alpha = np.array([w.angle for w in cat.wires])
    amplitude = 0.3 * 180.0 * cat.tension_per_degree
    T = amplitude * np.maximum(0.0, np.cos(t[:, None] - alpha[None, :])) * (1.0 + 0.3 * np.sin(3 * t))[:, None]
    result = model.solve_batch(tensions=T)
    return np.asarray(result.tip_positions)[np.asarray(result.converged, dtype=bool)]


def jacobian_path(model: Model) -> str:
    own_jacobian = getattr(type(model), "jacobian", None) is not getattr(Model, "jacobian", None)
    own_tip = getattr(type(model), "solve_tip", None) is not getattr(Model, "solve_tip", None)
    if model.name in ik.BATCH_MODELS:
        return "forward differences of solve_batch"
    return ("exact jacobian" if own_jacobian else "differenced jacobian") + (
        ", own solve_tip" if own_tip else ", generic solve_tip")


def run() -> list[dict]:
    rows = []
    for name, design, count, cold_count, target_track, target_cold in CASES:
        try:
            model = ac.get_model(name, design)
        except ac.ModelUnavailableError as exc:
            rows.append({"name": f"ik {name} {design}", "median_ms": math.nan, "target_ms": None,
                         "note": f"not available: {exc}"})
            continue
        how = jacobian_path(model)
        path = smooth_path(model, count)
        count = len(path)
        spacing = float(np.median(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        # compile and warm the caches of the path that is timed (a batch model's track of
        # 2 * CHUNK targets or more runs in chunks, see ik.track)
        ik.track(model, path[: min(2 * ik.CHUNK if model.name in ik.BATCH_MODELS else 5, count)])
        start = time.perf_counter()
        results = ik.track(model, path)
        elapsed = time.perf_counter() - start
        reached = sum(r.success for r in results)
        rows.append({
            "name": f"ik.track {name} {design} (ms per target)",
            "median_ms": elapsed / count * 1e3,
            "target_ms": target_track,
            "note": f"{count / elapsed:,.0f} targets/s, {reached}/{count} reached, {spacing * 1e3:.3g} mm apart; "
                    f"{how}; load {os.getloadavg()[0]:.2f}",
        })
        cat = model.catheter
        rng = np.random.default_rng(1)
        tensions = rng.uniform(0.0, 0.4, (cold_count, cat.wire_count)) * 180.0 * cat.tension_per_degree
        batch = model.solve_batch(tensions=tensions)
        targets = np.asarray(batch.tip_positions)[np.asarray(batch.converged, dtype=bool)]
        cold_count = len(targets)
        times, ok = [], 0
        for target in targets:
            t0 = time.perf_counter()
            result = ik.solve(model, position=target)
            times.append(time.perf_counter() - t0)
            ok += result.success
        rows.append({
            "name": f"ik.solve {name} {design} cold",
            "median_ms": statistics.median(times) * 1e3,
            "target_ms": target_cold,
            "note": f"{ok}/{cold_count} reached; {how}; load {os.getloadavg()[0]:.2f}",
        })
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['name']:50s} {row['median_ms']:9.4f} ms  (target {row['target_ms']})  {row['note']}")
