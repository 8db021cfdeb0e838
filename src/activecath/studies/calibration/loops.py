"""The recording's loading/unloading loops, model-free: the pulls registered in time
(:func:`shifted`), the phases in which one wire alone moves (:func:`single_wire_phases`) and
the half-loop floor a history-free model cannot beat on them (:func:`half_loop_floor`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...design.units import MM
from .recording import Recording, RecordingError

__all__ = ["half_loop_floor", "shifted", "single_wire_phases"]


def shifted(values: NDArray[np.float64], time: NDArray[np.float64] | None, latency: float) -> NDArray[np.float64]:
    """Each column of ``values`` (n, k) at ``time + latency``: linear interpolation over the
    recording's own times, clamped at its first and last rows (NaN columns stay NaN). With
    ``latency == 0`` the values themselves (bit for bit)."""
    if latency == 0.0:
        return values
    if time is None:
        raise RecordingError("tracker latency_s needs a recording with time_s")
    out = values.copy()
    # repeated times would make np.interp's abscissa non-increasing: keep each time's last row
    keep = np.append(np.diff(time) > 0, True)
    t = time[keep]
    for k in range(values.shape[1]):
        if np.all(np.isfinite(values[:, k])):
            out[:, k] = np.interp(time + latency, t, values[keep, k])
    return out


def single_wire_phases(rec: Recording) -> list[tuple[str, int, np.ndarray]]:
    """Phases in which one wire alone changes its pull: (label, wire index, row indices)."""
    labels = np.asarray(rec.phase, dtype=object)
    out = []
    for label in dict.fromkeys(rec.phase):
        rows = np.flatnonzero(labels == label)
        if not label or len(rows) < 4:
            continue
        span = np.nan_to_num(np.ptp(rec.pulls[rows], axis=0))
        moving = np.flatnonzero(span > 0.2 * MM)
        if len(moving) == 1:
            out.append((label, int(moving[0]), rows))
    return out


def half_loop_floor(recording: Recording, latency: float = 0.0) -> float | None:
    """RMS of half the loading/unloading gap of the measured marker at equal pulls, m.

    ``latency`` (s) registers the pulls in time first (the design's ``[tracker] latency_s``:
    each row's pulls are the recording's at ``time_s + latency``, :func:`shifted`), so
    the floor is that of the loops the model is asked to follow; 0 takes the pulls as recorded.

    In every single-wire phase (one wire alone changes its pull) the rows up to the largest
    pull are the loading branch, those after it the unloading branch; at each loading row whose
    pull the unloading branch also reaches, the measured marker of the unloading branch is
    interpolated at that pull, and half the distance between the two is taken. A model without
    history predicts one position per pull, so it misses a loop by at least half its width:
    this is the floor such a model cannot beat on these rows. None without such phases.
    """
    if recording.tips is None:
        return None
    pulls = shifted(recording.pulls, recording.time, latency) if latency else recording.pulls
    halves = []
    for _, wire, rows in single_wire_phases(recording):
        pull = pulls[rows, wire]
        top = int(np.argmax(pull))
        if top < 2 or top > len(rows) - 3:
            continue
        up, down = rows[: top + 1], rows[top:]
        pu, pd = pulls[up, wire], pulls[down, wire]
        order = np.argsort(pd)
        lo, hi = pd.min(), pd.max()
        for r, p in zip(up, pu, strict=True):
            if lo <= p <= hi:
                other = np.array([np.interp(p, pd[order], recording.tips[down][order, a]) for a in range(3)])
                halves.append(0.5 * np.linalg.norm(recording.tips[r] - other))
    return float(np.sqrt(np.mean(np.square(halves)))) if halves else None
