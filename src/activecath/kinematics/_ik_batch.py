"""Many targets side by side for the models with a vectorized batch (``ik.BATCH_MODELS``).

:func:`reach_rows` is the reach phase of :func:`._ik_engine.reach` written over rows: one
:meth:`Model.solve_batch` call evaluates every row and its difference neighbours per
iteration. ``ik.track`` uses it to solve a path in chunks side by side (see there).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import _ik_engine as E
from ._ik_step import bounded_steps

__all__ = ["reach_rows"]


def _open_parts(A: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per row, the largest entry of the part of d the task does not see (as
    :func:`._ik_engine._open_part`, batched through one stacked SVD)."""
    _, sv, vt = np.linalg.svd(A, full_matrices=False)  # (k, m), (k, m, n)
    keep = sv > 100.0 * E.LEAST_TENSION_WEIGHT
    coeff = np.einsum("kmn,kn->km", vt, d) * keep
    return np.max(np.abs(d - np.einsum("km,kmn->kn", coeff, vt)), axis=1, initial=0.0)


def reach_rows(task: E.Task, evaluator, idx: NDArray[np.int64], x0: NDArray[np.float64], max_iterations: int):
    """The reach phase on k rows at once (targets ``idx``, starts ``x0`` in natural units).

    Returns tensions (k, n), the last accepted evaluation (k rows), a done flag per row (within
    the tolerance with no least-tension move left, :data:`._ik_engine.TENSION_STEP_TOLERANCE`,
    or after a full least-tension step that landed) and the iterations. Rows not done go to the
    one-target iteration.
    """
    k, n = x0.shape
    T0, s, mu = task.tension_scale, task.settings, E.LEAST_TENSION_WEIGHT
    upper = task.upper
    x = np.clip(x0, 0.0, upper)
    ev = evaluator.evaluate(x * T0, [None] * k, True)
    r, A, pe, de = task.rows(ev, idx)
    done = np.zeros(k, dtype=bool)
    live = ev.ok.copy()
    iterations = np.zeros(k, dtype=np.int64)
    radius = 1.0 + 0.5 * np.max(x, axis=1, initial=0.0)
    scale = np.sqrt(np.maximum(np.einsum("kmn,kmn->k", A, A) / n, 1e-30))
    active = np.zeros((k, n), dtype=np.int8)
    full = np.empty_like(x)
    y = np.empty_like(x)
    zeros = np.zeros(k)
    length = task.length
    for _ in range(max_iterations):
        rows = np.flatnonzero(live & ~done)
        if rows.size == 0:
            break
        bounded_steps(A, r, x, upper, zeros, mu, active, full, rows)
        d_full = full[rows] - x[rows]
        open_size = _open_parts(A[rows], d_full)
        met = task.met(pe[rows], de[rows])
        done[rows[met & (open_size <= E.TENSION_STEP_TOLERANCE)]] = True
        # within the tolerance but with tension to shed: the full least-tension step if short
        # (taken where it stays within the tolerance with less tension), else the one-target
        # iteration and its least-tension phase
        shed = met & (open_size > E.TENSION_STEP_TOLERANCE)
        live[rows[shed & (open_size > E.CHECK_STEP)]] = False
        shed &= open_size <= E.CHECK_STEP
        going = ~met | shed
        predicted = r[rows] - np.einsum("kmn,kn->km", A[rows], d_full)
        lands = np.linalg.norm(predicted[:, :3], axis=1) * length <= 0.1 * s.tolerance
        if task.directions is not None:
            lands &= np.linalg.norm(predicted[:, 3:], axis=1) <= 0.1 * s.direction_tolerance * s.direction_weight
        final = (going & lands & (np.max(np.abs(d_full), axis=1, initial=0.0) <= E.CHECK_STEP) & (
            open_size <= E.CHECK_STEP)) | shed
        step_rows = rows[going & ~final]
        y[rows[final]] = full[rows[final]]
        if step_rows.size:  # Levenberg-Marquardt within the trust radius, no least-tension term
            lam = E.REACH_DAMPING * scale.copy()
            bounded_steps(A, r, x, upper, lam, 0.0, active, y, step_rows)
            for _ in range(30):
                long = step_rows[np.max(np.abs(y[step_rows] - x[step_rows]), axis=1) > radius[step_rows]]
                if long.size == 0:
                    break
                lam[long] = np.maximum(4.0 * lam[long], 1e-3 * scale[long])
                bounded_steps(A, r, x, upper, lam, 0.0, active, y, long)
        trying = rows[going]
        if trying.size == 0:
            continue
        iterations[trying] += 1
        step = y[trying] - x[trying]
        size = np.max(np.abs(step), axis=1, initial=0.0)
        new = evaluator.evaluate(y[trying] * T0, [None] * len(trying), True)
        r_new, A_new, pe_new, de_new = task.rows(new, idx[trying])
        met_new = task.met(pe_new, de_new) & new.ok
        pred = r[trying] - np.einsum("kmn,kn->km", A[trying], step)
        phi = np.einsum("km,km->k", r[trying], r[trying])
        expected = np.maximum(phi - np.einsum("km,km->k", pred, pred), 1e-300)
        gain = np.where(new.ok, (phi - np.einsum("km,km->k", r_new, r_new)) / expected, -np.inf)
        was_final = final[going]
        less = np.einsum("kn,kn->k", y[trying], y[trying]) < np.einsum("kn,kn->k", x[trying], x[trying])
        # a final step that misses but gets closer is kept as an ordinary one (the next round goes on)
        accept = new.ok & np.where(was_final, (met_new & (less | ~shed[going])) | (~shed[going] & (gain > 1e-4)),
                                   (gain > 1e-4) | met_new)
        acc = trying[accept]
        x[acc], r[acc], A[acc], pe[acc], de[acc] = y[acc], r_new[accept], A_new[accept], pe_new[accept], de_new[accept]
        for name in ("positions", "directions"):
            getattr(ev, name)[acc] = getattr(new, name)[accept]
        ev.position_jacobians[acc] = new.position_jacobians[accept]
        ev.direction_jacobians[acc] = new.direction_jacobians[accept]
        ev.ok[acc] = True
        for j in np.flatnonzero(accept):
            ev.checks[trying[j]] = new.checks[j]
        done[trying[accept & was_final & met_new & ~shed[going]]] = True  # a shed step is checked next round
        grow = accept & ~was_final & (gain > 0.75)
        radius[trying[grow]] = np.maximum(radius[trying[grow]], 2.0 * size[grow])
        shrink = ~accept
        radius[trying[shrink]] = 0.25 * size[shrink]
        live[trying[shrink & ((was_final & shed[going]) | (radius[trying] <= 1e-3 * E.TENSION_STEP_TOLERANCE))]] = False
    return x, ev, done, iterations
