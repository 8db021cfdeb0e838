"""The solve strategy's rules for its numba row driver: the same rules as :mod:`._strategy`.

:mod:`._strategy` solves one load case from Python; its row driver (:mod:`._strategy_rows`)
solves rows in numba (a batch, or one row: a model's fast lane), each warm-started from the
previous row of its chunk. The rules that decide a row are the strategy's, not the model's,
and live here once so that the Python strategy and the row driver apply them the same way:

- :func:`on_a_line`: the sweep predictor's test (the row's loads continue a straight, evenly
  spaced line through the previous two rows: extrapolate linearly, as :func:`._strategy.predict`
  does along a chain of warm starts);
- :func:`slack_step`: one round of :func:`._strategy.active_set` (a taut held wire below
  ``-tolerance`` goes slack, the most negative first; a slack held wire whose path leaves more
  than ``tolerance / pull_scale`` of its pull unmet is taut again at the linear-beam tension
  for the missing pull);
- :func:`taut_key`: the set of taut wires as an integer, to detect a cycling set (several
  equilibria; the row then goes to the full strategy, whose load ramp follows the path);
- :func:`richardson`: the error estimate of the finer of two levels' tip poses
  (:func:`._strategy._pose_difference` over ``2**4 - 1``: RK4).

A row the kernel cannot settle by these rules (Newton fails, the set cycles, the levels find
different sets, the estimate is above the tolerance) is reported with a status, and the model
solves it again through :func:`._strategy.solve_controlled` (cold start, load ramp,
refinement): the kernel is a fast lane, never a different answer.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["DONE", "DROP", "RAISE", "on_a_line", "richardson", "slack_step", "taut_key"]

#: :func:`slack_step` outcomes: the set stands; a wire goes slack; wires become taut again
DONE, DROP, RAISE = 0, 1, 2


@njit(cache=True, error_model="numpy")
def on_a_line(loads, b):
    """Whether row ``b``'s loads continue the straight, evenly spaced line of rows ``b - 2``,
    ``b - 1`` (second difference <= 1e-6 of the step, squared norms): then the previous two
    solutions extrapolate linearly to a start for row ``b``."""
    dd = 0.0
    ee = 0.0
    for i in range(loads.shape[1]):
        d1 = loads[b, i] - loads[b - 1, i]
        d0 = loads[b - 1, i] - loads[b - 2, i]
        dd += (d1 - d0) * (d1 - d0)
        ee += d1 * d1
    return dd <= 1e-12 * ee


@njit(cache=True, error_model="numpy")
def slack_step(tau, miss, held, taut, tolerance, pull_scale, restart):
    """One round of the active-set rules after a converged Newton solve of set ``taut``.

    ``tau`` every wire's tension (N), ``miss`` commanded pull minus what path and stretch give
    (m, held wires). Returns DONE (``taut`` stands), DROP (the most negative taut wire was
    made slack in ``taut``) or RAISE (slack wires short of their pull were made taut in
    ``taut``, their starting tensions written to ``restart``: ``pull_scale * miss``)."""
    worst = -1
    low = -tolerance
    for i in range(tau.shape[0]):
        if taut[i] and tau[i] < low:
            low = tau[i]
            worst = i
    if worst >= 0:
        taut[worst] = False
        return DROP
    raised = False
    for i in range(tau.shape[0]):
        if held[i] and not taut[i] and miss[i] > tolerance / pull_scale[i]:
            taut[i] = True
            restart[i] = pull_scale[i] * max(miss[i], 0.0)
            raised = True
    return RAISE if raised else DONE


@njit(cache=True)
def taut_key(taut):
    """The set ``taut`` (at most 62 wires) as one integer: equal sets, equal keys."""
    key = 0
    for i in range(taut.shape[0]):
        if taut[i]:
            key |= 1 << i
    return key


@njit(cache=True, error_model="numpy")
def richardson(y_coarse, y_fine, lever):
    """Richardson estimate of the finer level's tip pose error, m: ``(|dp| + lever |dR|_F /
    sqrt(2)) / 15`` from the states (position 0:3, frame 3:12 row-major) at the two levels."""
    dp = 0.0
    for a in range(3):
        d = y_fine[a] - y_coarse[a]
        dp += d * d
    dr = 0.0
    for a in range(9):
        d = y_fine[3 + a] - y_coarse[3 + a]
        dr += d * d
    return (np.sqrt(dp) + lever * np.sqrt(0.5 * dr)) / 15.0
