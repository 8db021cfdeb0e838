"""The workspace's files and figure: ``workspace.parquet``, ``summary.json``, ``workspace.png``.

The sampling and the numbers are :mod:`activecath.kinematics.workspace`'s; this module only
draws and writes them (matplotlib and pyarrow are imported here, when a figure is drawn).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.units import MM
from ..kinematics.workspace import WorkspaceSamples, summary

__all__ = ["json_safe", "manipulability_norm", "workspace_figure", "write"]


# --- files -------------------------------------------------------------------------------------
def workspace_figure(ws: WorkspaceSamples, catheter):
    """Three projections of the tips (x-z, y-z, x-y), flagged samples marked, the catheter at
    rest drawn in (backbone and disks)."""
    from matplotlib.figure import Figure

    ok = ws.converged
    tips = ws.tip_positions / MM
    flagged_t = ws.tensions[~ok]
    fig = Figure(figsize=(13, 4.6), layout="constrained")
    axes = fig.subplots(1, 3)
    L = catheter.length / MM
    centers = catheter.disk_centers / MM
    radii = np.array([catheter.sections[min(k, len(catheter.sections) - 1)].disk_diameter / 2
                      for k in catheter.disk_sections]) / MM
    measure = ws.manipulability / MM**ws.manipulability_rank
    color = np.where(np.isfinite(measure), measure, np.nan)
    norm = manipulability_norm(color[ok])
    planes = (("x", 0, "z", 2), ("y", 1, "z", 2), ("x", 0, "y", 1))
    scatter = None
    for ax, (hn, h, vn, v) in zip(axes, planes, strict=True):
        scatter = ax.scatter(tips[ok, h], tips[ok, v], s=3, c=color[ok], cmap="viridis", norm=norm, linewidths=0)
        if v == 2:  # the catheter at rest: backbone along z, disks across it
            ax.plot([0, 0], [0, L], color="0.2", lw=1.5, label="catheter at rest")
            for c, r in zip(centers, radii, strict=True):
                ax.plot([-r, r], [c, c], color="0.2", lw=1.0)
        else:
            t = np.linspace(0, 2 * math.pi, 90)
            r = float(radii.max())
            ax.plot(r * np.cos(t), r * np.sin(t), color="0.2", lw=1.0, label="catheter at rest (disk)")
        ax.set_xlabel(f"{hn} (mm)")
        ax.set_ylabel(f"{vn} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
    if flagged_t.size:
        axes[0].plot([], [], "x", color="C3", label=f"{len(flagged_t)} flagged samples (no tip)")
    axes[0].legend(loc="lower left", fontsize=8)
    if scatter is not None:
        bar = fig.colorbar(scatter, ax=axes, shrink=0.8)
        bar.set_label(f"manipulability (mm^{ws.manipulability_rank}/N^{ws.manipulability_rank}), log scale, "
                      "2nd to 98th percentile")
    fig.suptitle(f"{ws.model} on {ws.design}: {int(ok.sum())} of {len(ws)} tension samples converged")
    return fig


def manipulability_norm(values: NDArray[np.float64]):
    """A colour scale that spreads the manipulability: logarithmic between its 2nd and 98th
    percentiles (the measure spans decades, with a few large values near the straight shape; a
    linear scale from min to max gives almost every point one colour)."""
    from matplotlib.colors import LogNorm, Normalize

    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size < 2:
        return Normalize()
    low, high = np.percentile(positive, [2.0, 98.0])
    if not high > low:
        return Normalize(vmin=float(low) * 0.9, vmax=float(low) * 1.1)
    return LogNorm(vmin=float(low), vmax=float(high), clip=True)


def write(ws: WorkspaceSamples, catheter, out_dir: str | Path) -> dict[str, Path]:
    """Write ``workspace.parquet``, ``summary.json`` and ``workspace.png`` into ``out_dir``
    (created if missing; each file written atomically). Returns the paths."""
    import io
    import json

    from ..models.extras import require

    require("pyarrow", "sweeps", "the workspace table")
    require("matplotlib", "report", "the workspace figure")
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..design.fileio import write_bytes_atomic, write_text_atomic
    from .figures import figure_png

    out = Path(out_dir)
    table = pa.table(ws.columns())
    buffer = io.BytesIO()
    pq.write_table(table, buffer)
    paths = {"workspace.parquet": out / "workspace.parquet", "summary.json": out / "summary.json",
             "workspace.png": out / "workspace.png"}
    write_bytes_atomic(paths["workspace.parquet"], buffer.getvalue())
    text = json.dumps(json_safe(summary(ws, catheter)), indent=1, allow_nan=False) + "\n"
    write_text_atomic(paths["summary.json"], text)
    write_bytes_atomic(paths["workspace.png"], figure_png(workspace_figure(ws, catheter)))
    return paths


def json_safe(value: Any) -> Any:
    """JSON-safe: non-finite floats become None."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
