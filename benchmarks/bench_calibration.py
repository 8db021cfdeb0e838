"""Replay and calibration: history-aware replay throughput and the time of a calibration.

Targets (issue "fit the model to the robot"): replay >= 1,000 rows/s with cosserat (here:
ms per row <= 1); ``calibrate`` <= 10 min for ~1,000 rows on the 2-core machine. Measured on
the FTDCR v6 excerpt (tests/data/ftdcr_v6, 300 rows of the train file) with the design
ftdcr_v6, with and without wire friction; the calibration time is the excerpt's default fit
(registration, marker, latency, zero offsets, compliance, friction: two stages, history-free
then with friction) scaled to 1,000 rows (a fit costs one replay per mechanical parameter per
Jacobian, so it scales with the rows).
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import activecath as ac
from activecath.design.catheter import replace
from activecath.studies.calibration import load_recording

EXCERPT = Path(__file__).parents[1] / "tests" / "data" / "ftdcr_v6" / "train_excerpt.csv"


def _rows_ms(design, rec, repeat: int = 3, **options) -> float:
    """Median ms per row of ``repeat`` replays, after one untimed replay of the same recording:
    the steady rate (the first replay in a process also loads the kernels of the rows that
    fall back to the full strategy, once)."""
    ac.replay(design, rec, options=options or None)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = ac.replay(design, rec, options=options or None)
        times.append((time.perf_counter() - t0) / r.metrics["rows"] * 1e3)
    return statistics.median(times)


def run() -> list[dict]:
    load = f"load avg {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    cat = ac.load_design("ftdcr_v6")
    # zero offsets near the recording's (the tendons engage near -1.5 mm) so the wires are taut
    engaged = replace(cat, wires=tuple(replace(w, zero_offset=-1.5e-3) for w in cat.wires))
    rough = replace(engaged, wires=tuple(replace(w, friction_coefficient=0.1) for w in engaged.wires))
    rec = load_recording(EXCERPT, cat.wire_count, need_tips=True)
    plain = _rows_ms(engaged, rec)
    friction = _rows_ms(rough, rec)
    fast = _rows_ms(rough, rec, error_control=False)
    t0 = time.perf_counter()
    cal = ac.calibrate(cat, rec, max_evaluations=15)
    seconds = time.perf_counter() - t0
    per_1000 = seconds * 1000 / rec.rows
    return [
        {"name": "replay ftdcr_v6 excerpt, cosserat, no friction (ms/row)", "median_ms": plain, "target_ms": 1.0,
         "note": f"{1e3 / plain:,.0f} rows/s, median of 3 after one untimed replay; {load}"},
        {"name": "replay ftdcr_v6 excerpt, cosserat, friction 0.1 (ms/row)", "median_ms": friction,
         "target_ms": 1.0, "note": f"{1e3 / friction:,.0f} rows/s, history (sliding/stick) carried row to row"},
        {"name": "replay, friction, error_control=False (the fit's replays, ms/row)", "median_ms": fast,
         "target_ms": None, "note": f"{1e3 / fast:,.0f} rows/s"},
        {"name": "calibrate ftdcr_v6 excerpt (300 rows), scaled to 1,000 rows (ms)", "median_ms": per_1000 * 1e3,
         "target_ms": 600_000.0,
         "note": f"{seconds:.0f} s for {rec.rows} rows, {cal.fit.replays} replays; train RMSE "
                 f"{cal.train.metrics['rmse_mm']:.2f} mm"},
    ]
