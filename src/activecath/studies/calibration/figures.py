"""Figures of replays and calibrations (matplotlib, imported only here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...design.units import MM
from .loops import shifted, single_wire_phases

__all__ = ["replay_figure"]


def _plt():
    from ...models.extras import require

    matplotlib = require("matplotlib", "report", "figures")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def replay_figure(result, path: Path, *, title: str = "") -> Path:
    """Measured vs predicted marker paths, the error over time, and the tip deflection against
    the pull in single-wire phases (loading and unloading loops)."""
    plt = _plt()
    rec = result.recording
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax = axes[0]
    pred = result.predicted / MM
    if rec.tips is not None:
        meas = rec.tips / MM
        ax.plot(meas[:, 0], meas[:, 1], ".", ms=2.5, color="0.3", label="measured")
    ax.plot(pred[:, 0], pred[:, 1], ".", ms=2.5, color="C0", label=f"predicted ({result.model})")
    ax.set_xlabel("x (mm, tracker)")
    ax.set_ylabel("y (mm, tracker)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("marker paths (top view)")
    ax = axes[1]
    x = rec.time if rec.time is not None else np.arange(rec.rows)
    if result.errors is not None:
        ax.plot(x, result.errors / MM, lw=0.8, color="C3")
        m = result.metrics
        ax.set_title(f"error: RMSE {m['rmse_mm']:.2f} mm ({m['rmse_percent_length']:.2f} % of length)")
    ax.set_xlabel("time (s)" if rec.time is not None else "row")
    ax.set_ylabel("tip error (mm)")
    ax = axes[2]
    tracker = result.catheter.tracker
    latency = 0.0 if tracker is None else tracker.latency
    # the pulls the model was given (registered in time), so a loop shows what the model follows
    pulls = shifted(rec.pulls, rec.time, latency)
    for j, (_, wire, rows) in enumerate(single_wire_phases(result.recording)[:6]):
        pull = pulls[rows, wire] / MM
        rest_p = pred[rows[0]]
        ax.plot(pull, np.linalg.norm(pred[rows] - rest_p, axis=1), "-", lw=1, color=f"C{j}",
                label=f"wire {wire + 1} predicted")
        if rec.tips is not None:
            meas = rec.tips[rows] / MM
            ax.plot(pull, np.linalg.norm(meas - meas[0], axis=1), ".", ms=3, color=f"C{j}")
    ax.set_xlabel("pull of the moving wire (mm)" + (f", at time + {latency:.3f} s" if latency else ""))
    ax.set_ylabel("marker deflection from the phase's first row (mm)")
    ax.set_title("single-wire loops (dots: measured)")
    if ax.lines:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no single-wire phases in this recording", ha="center", va="center",
                transform=ax.transAxes)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
