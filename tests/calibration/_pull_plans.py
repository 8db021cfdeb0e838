"""Pull plans of the synthetic recordings that the fit tests generate with a model and fit back."""

from __future__ import annotations

import numpy as np


def ramps(wires: int, low_mm: float, high_mm: float, steps: int, rest_mm: float,
          together: tuple[tuple[tuple[int, ...], float], ...] = ()) -> np.ndarray:
    """Each wire pulled from ``low_mm`` to ``high_mm`` and back in turn (``steps`` values up,
    the others at ``rest_mm``), then each group of ``together`` (wire indices, scale) pulled the
    same way at that scale; m, shape (rows, wires)."""
    up = np.linspace(low_mm, high_mm, steps)
    ramp = np.concatenate([up, up[::-1][1:]])
    blocks = []
    for group in [((k,), 1.0) for k in range(wires)] + list(together):
        block = np.full((len(ramp), wires), rest_mm)
        for k in group[0]:
            block[:, k] = group[1] * ramp
        blocks.append(block)
    return np.vstack(blocks) * 1e-3


def synthetic(truth, pulls: np.ndarray):
    """The recording a design ``truth`` gives for ``pulls`` (its replayed tips as the measured
    ones) and that replay; every row must converge."""
    from dataclasses import replace

    from activecath.studies.calibration import Recording, replay

    blank = Recording(pulls=pulls, tensions=np.full_like(pulls, np.nan), source="synthetic")
    made = replay(truth, blank)
    assert made.metrics["non_converged"] == 0
    return replace(blank, tips=made.predicted), made
