"""Large-deflection (equivalent bar) model: forward by tension and by pull, closed-form inverse."""

from __future__ import annotations

import numpy as np

import activecath as ac
from activecath.design.units import DEG, MM
from benchmarks._timing import median_ms


def run() -> list[dict]:
    nan = np.nan
    rows = []
    for reading in ("per_unit", "whole"):
        model = ac.get_model("large_deflection", "liu2020", equivalent_bar=reading)
        tension = ac.Actuation(tensions=[3.0, 1.0, 0.0])
        pull = ac.Actuation(displacements=[2.0 * MM, nan, nan])
        target = [ac.BendTarget(angle=45 * DEG, direction=50 * DEG)]
        rows += [
            {"name": f"ld liu2020 {reading} solve (tension, full Shape)",
             "median_ms": median_ms(lambda m=model, a=tension: m.solve(a)), "target_ms": None,
             "note": "one brentq per bar"},
            {"name": f"ld liu2020 {reading} solve (pull + stretch)",
             "median_ms": median_ms(lambda m=model, a=pull: m.solve(a), repeat=20), "target_ms": None,
             "note": "Newton on the forward map"},
            {"name": f"ld liu2020 {reading} inverse_bend 45 deg",
             "median_ms": median_ms(lambda m=model, t=target: m.inverse_bend(t), repeat=20),
             "target_ms": None, "note": "dichotomy for k + forward check"},
        ]
    two = ac.get_model("large_deflection", "two_section")
    targets = [ac.BendTarget(angle=40 * DEG, direction=20 * DEG, section=0),
               ac.BendTarget(angle=60 * DEG, direction=-100 * DEG, section=1)]
    rows += [
        {"name": "ld two_section per_unit solve (tension)",
         "median_ms": median_ms(lambda: two.solve(ac.Actuation(tensions=[2, 0, 0, 0, 1, 0]))),
         "target_ms": None, "note": ""},
        {"name": "ld two_section per_unit inverse_bend",
         "median_ms": median_ms(lambda: two.inverse_bend(targets), repeat=10),
         "target_ms": None, "note": "section load search, tip to base"},
    ]
    return rows
