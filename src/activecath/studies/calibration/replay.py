"""Replay a recording on a design: every row in order, with the wires' friction history.

A row's prediction is the tracked marker: the model's tip pose for the row's commands (the
recorded pulls at ``time_s + latency``, interpolated linearly over the recording's times and
clamped at its ends, less each wire's ``zero_offset``; the latency is the design's
``[tracker] latency_s``, the temporal registration of tracker and servos), carried ``marker_offset`` along the tip
tangent and mapped into the tracker's frame by the design's ``[tracker]`` registration. The
rows are solved by the history-aware loop (:mod:`activecath.models.history`), so a wire's
friction state (sliding direction or stuck) passes from one row to the next.

Metrics (mm unless named otherwise)
-----------------------------------
``rmse_mm`` over the rows with a measured tip (non-converged rows are predicted where possible
and counted); ``rmse_percent_length`` the same as a percentage of the catheter's length;
``mean_aligned_rmse_mm`` after removing the mean error vector (what is left once a constant
registration offset is taken out); ``loading_rmse_mm`` / ``unloading_rmse_mm`` over the rows
whose taut wires are being pulled / released (``motion``); ``max_error_mm``;
``non_converged`` rows; ``rows_per_s`` the replay's throughput (solves only).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter, Tracker
from ...design.files import load_design
from ...design.units import MM
from .loops import shifted
from .recording import Recording, RecordingError, load_recording

__all__ = ["ReplayResult", "motions", "replay", "replay_metrics", "shifted"]

#: A summed pull change of the taut wires below this (m) is a hold.
_HOLD_PULL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplayResult:
    """Per-row predictions of a replay and their metrics.

    ``predicted`` (n, 3) m, tracker frame; ``tip_positions`` (n, 3) m and ``tip_rotations``
    (n, 3, 3), base frame; ``converged`` (n,); ``motion`` per row ("loading", "unloading",
    "hold"); ``errors`` (n,) m or None without measured tips; ``metrics`` (module docstring).
    """

    catheter: Catheter = field(repr=False)
    recording: Recording = field(repr=False)
    model: str
    predicted: NDArray[np.float64]
    tip_positions: NDArray[np.float64]
    tip_rotations: NDArray[np.float64]
    tensions: NDArray[np.float64]
    converged: NDArray[np.bool_]
    motion: tuple[str, ...]
    errors: NDArray[np.float64] | None
    metrics: dict[str, Any]

    def table(self) -> dict[str, Any]:
        """The columns of ``replay.parquet`` (edge units)."""
        rec = self.recording
        n = rec.rows
        out: dict[str, Any] = {
            "row": np.arange(1, n + 1),
            "time_s": rec.time if rec.time is not None else np.full(n, np.nan),
            "phase": list(rec.phase),
            "predicted_tip_x_mm": self.predicted[:, 0] / MM,
            "predicted_tip_y_mm": self.predicted[:, 1] / MM,
            "predicted_tip_z_mm": self.predicted[:, 2] / MM,
        }
        if rec.tips is not None:
            out |= {"tip_x_mm": rec.tips[:, 0] / MM, "tip_y_mm": rec.tips[:, 1] / MM,
                    "tip_z_mm": rec.tips[:, 2] / MM, "error_mm": self.errors / MM}
        # the pulls as recorded, and registered in time (at time_s + latency_s: what the model
        # was given, before each wire's zero_offset_mm is taken off)
        registered = shifted(rec.pulls, rec.time, _latency(self.catheter, rec))
        for k in range(rec.wire_count):
            if np.all(np.isfinite(rec.pulls[:, k])):
                out[f"pull_{k + 1}_mm"] = rec.pulls[:, k] / MM
        for k in range(rec.wire_count):
            if np.all(np.isfinite(rec.pulls[:, k])):
                out[f"registered_pull_{k + 1}_mm"] = registered[:, k] / MM
        out["motion"] = list(self.motion)
        out["converged"] = self.converged
        return out


def motions(pulls: NDArray[np.float64], tensions: NDArray[np.float64]) -> tuple[str, ...]:
    """Loading / unloading / hold per row: the sign of the summed pull change of the wires
    that are taut in this row or the one before (the first row is "loading" if any is taut)."""
    n = pulls.shape[0]
    taut = tensions > 0
    out = []
    for k in range(n):
        if k == 0:
            out.append("loading" if np.any(taut[0]) else "hold")
            continue
        engaged = (taut[k] | taut[k - 1]) & np.isfinite(pulls[k]) & np.isfinite(pulls[k - 1])
        change = float(np.sum((pulls[k] - pulls[k - 1])[engaged]))
        out.append("loading" if change > _HOLD_PULL else "unloading" if change < -_HOLD_PULL else "hold")
    return tuple(out)


def _rms(values: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def replay_metrics(errors_xyz: NDArray[np.float64] | None, motion: tuple[str, ...], converged, length: float,
                   seconds: float) -> dict[str, Any]:
    """The replay metrics of the module docstring from per-row error vectors (n, 3) m."""
    n = len(motion)
    out: dict[str, Any] = {"rows": n, "non_converged": int(np.sum(~np.asarray(converged))),
                           "rows_per_s": float(n / seconds) if seconds > 0 else math.inf}
    if errors_xyz is None:
        return out | {k: None for k in ("rmse_mm", "rmse_percent_length", "mean_aligned_rmse_mm",
                                        "loading_rmse_mm", "unloading_rmse_mm", "max_error_mm")}
    ok = np.all(np.isfinite(errors_xyz), axis=1)
    e = errors_xyz[ok]
    dist = np.linalg.norm(e, axis=1)
    mot = np.asarray(motion)[ok]
    rmse = _rms(dist)
    return out | {
        "rmse_mm": rmse / MM,
        "rmse_percent_length": 100.0 * rmse / length,
        "mean_aligned_rmse_mm": _rms(np.linalg.norm(e - e.mean(axis=0), axis=1)) / MM if len(e) else math.nan,
        "loading_rmse_mm": _rms(dist[mot == "loading"]) / MM,
        "unloading_rmse_mm": _rms(dist[mot == "unloading"]) / MM,
        "max_error_mm": float(dist.max() / MM) if len(dist) else math.nan,
    }


def _latency(catheter: Catheter, recording: Recording) -> float:
    latency = 0.0 if catheter.tracker is None else catheter.tracker.latency
    if latency != 0.0 and recording.time is None:
        raise RecordingError(f"{recording.source}: the design's [tracker] latency_s = {latency:g} needs the "
                             f"recording's time_s column (it has none); set latency_s = 0 or add time_s")
    return latency


def model_pulls(catheter: Catheter, recording: Recording) -> NDArray[np.float64]:
    """The pulls the model is given, m: the recorded ones at ``time_s + latency`` (the design's
    ``[tracker]`` latency, :func:`shifted`) less each wire's ``zero_offset``."""
    if recording.wire_count != catheter.wire_count:
        raise RecordingError(f"{recording.source}: {recording.wire_count} wires but the design has "
                             f"{catheter.wire_count}")
    pulls = shifted(recording.pulls, recording.time, _latency(catheter, recording))
    return pulls - np.array([w.zero_offset for w in catheter.wires])[None, :]


def model_tensions(catheter: Catheter, recording: Recording) -> NDArray[np.float64]:
    """The tensions the model is given, N: the recorded ones at ``time_s + latency``."""
    return shifted(recording.tensions, recording.time, _latency(catheter, recording))


def replay(design: str | os.PathLike[str] | Catheter, recording: str | os.PathLike[str] | Recording, *,
           model: str = "cosserat", options: Any = None, progress: bool = False) -> ReplayResult:
    """Predict every row of ``recording`` in order on ``design`` (see the module docstring).

    Parameters
    ----------
    design : str, path or Catheter
        A built-in name, a design file or a catheter (its ``[tracker]`` and wire
        ``zero_offset_mm``, ``series_compliance_mm_per_n``, ``friction_coefficient`` apply).
    recording : path or Recording
        A recording CSV (:mod:`.recording`).
    model : str
        A registered model name (friction needs one that takes per-solve wire compliances:
        ``cosserat``).
    options : dict, optional
        The model's options (e.g. ``{"error_control": False}``).

    Returns
    -------
    ReplayResult

    Raises
    ------
    RecordingError, DesignError, ModelInputError
        Bad input, in one line.
    """
    from ...models import get_model

    cat = load_design(design)
    rec = recording if isinstance(recording, Recording) else load_recording(recording, cat.wire_count)
    solver = get_model(model, cat, **(options or {}))
    return _replay_with(solver, cat, rec, progress=progress)


def _replay_with(solver, cat: Catheter, rec: Recording, *, progress: bool = False) -> ReplayResult:
    from tqdm import tqdm

    from ...models.history import replay_rows

    pulls = model_pulls(cat, rec)
    n = rec.rows
    p = np.full((n, 3), np.nan)
    R = np.full((n, 3, 3), np.nan)
    tau = np.full((n, cat.wire_count), np.nan)
    ok = np.zeros(n, dtype=bool)
    bar = tqdm(total=n, desc="replay", unit="row", disable=not progress, leave=False)
    start = time.perf_counter()
    tensions = model_tensions(cat, rec)
    gravity = None if cat.tracker is None else cat.tracker.base_gravity
    for k, row in enumerate(replay_rows(solver, pulls, tensions, on_row=lambda _: bar.update(), gravity=gravity)):
        shape = row.shape
        ok[k] = shape.info.converged
        if np.all(np.isfinite(shape.positions[-1])):
            p[k], R[k] = shape.positions[-1], shape.rotations[-1]
        tau[k] = np.nan_to_num(shape.wire_tensions)
    seconds = time.perf_counter() - start
    bar.close()
    tracker = cat.tracker if cat.tracker is not None else Tracker()
    predicted = tracker.markers_from_tips(p, R)
    motion = motions(pulls, tau)
    err_xyz = None if rec.tips is None else predicted - rec.tips
    metrics = replay_metrics(err_xyz, motion, ok, cat.length, seconds)
    errors = None if err_xyz is None else np.linalg.norm(err_xyz, axis=1)
    return ReplayResult(catheter=cat, recording=rec, model=solver.name, predicted=predicted, tip_positions=p,
                        tip_rotations=R, tensions=tau, converged=ok, motion=motion, errors=errors, metrics=metrics)


def write_replay(result: ReplayResult, out: str | os.PathLike[str], *, figure: bool = True) -> list[Path]:
    """``out/replay.parquet`` (one row per recording row) and ``out/replay.png``; the files written."""
    from ...models.extras import require

    pa = require("pyarrow", "sweeps", "writing replay.parquet")
    pq = require("pyarrow.parquet", "sweeps", "writing replay.parquet")
    from ...design.fileio import write_bytes_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = pa.table(result.table())
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    written = [out / "replay.parquet"]
    write_bytes_atomic(written[0], sink.getvalue().to_pybytes())
    if figure:
        from .figures import replay_figure

        written.append(replay_figure(result, out / "replay.png"))
    return written
