"""Navigation: the done-when run of the vessels issue, `design-for lad` then `navigate` (in process).

No target in the issue; the rows say what a navigation costs: the whole LAD run (71 steps of
0.5 mm to the end of the proximal segment) and its time per insertion step, and the short curved
phantom of the tests (16.5 mm, 1 mm steps).
"""

from __future__ import annotations

import math
import time

import numpy as np


def _curved():
    from activecath.studies.vessels import Vessel

    mm = 1e-3
    points = [(0.0, 0.0, z) for z in np.arange(0.0, 3 * mm, 0.5 * mm)]
    theta, bend = math.radians(40.0), 15 * mm
    for a in np.linspace(0.0, theta, int(math.ceil(bend * theta / (0.5 * mm))) + 1):
        points.append((bend * (1 - math.cos(a)), 0.0, 3 * mm + bend * math.sin(a)))
    end, t = np.array(points[-1]), np.array([math.sin(theta), 0.0, math.cos(theta)])
    points += [tuple(end + k * 0.5 * mm * t) for k in range(1, 7)]
    pts = np.array(points)
    return Vessel(name="curved", points=pts, radii=np.full(len(pts), 1.6 * mm))


def run() -> list[dict]:
    from activecath.studies.vessels import design_for, phantom
    from activecath.studies.vessels.navigate import NavigationOptions, navigate

    rows = []
    warm = _curved()
    navigate(design_for(warm).catheter, warm, options=NavigationOptions(step=2e-3))  # numba, caches
    for vessel, step in ((_curved(), 1e-3), (phantom("lad"), 0.5e-3)):
        design = design_for(vessel).catheter
        start = time.perf_counter()
        result = navigate(design, vessel, options=NavigationOptions(step=step))
        total = time.perf_counter() - start
        rows.append({
            "name": f"navigate {vessel.name} ({result.steps} steps of {step * 1e3:g} mm)",
            "median_ms": total * 1e3,
            "target_ms": None,
            "note": f"{'reached' if result.reached else 'NOT reached'}; {total / result.steps * 1e3:.0f} ms per "
                    f"step; {result.redone_steps} redone",
        })
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
