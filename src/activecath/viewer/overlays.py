"""What the viewer can show beside the catheter: a workspace point cloud and a vessel lumen.

Both come from other parts of activecath that may not be installed or written yet
(``activecath workspace`` writes the point cloud, :mod:`activecath.studies.vessels` loads vessels); each
loader raises a one-line :class:`ValueError` naming what is missing.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..design.units import MM

__all__ = ["load_vessel_lumen", "load_workspace_points", "vessel_arrays"]

WORKSPACE_COLUMNS = ("tip_x_mm", "tip_y_mm", "tip_z_mm", "converged")


def load_workspace_points(directory: str | os.PathLike[str]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Tip positions of a workspace run, m, and which samples converged.

    Parameters
    ----------
    directory : path
        An output folder of ``activecath workspace`` (it holds ``workspace.parquet``), or the
        Parquet file itself.

    Returns
    -------
    points : ndarray, shape (n, 3)
        Tip positions, m.
    converged : ndarray of bool, shape (n,)

    Raises
    ------
    ValueError
        No such file, no pyarrow, or a column missing (named).
    """
    path = Path(directory)
    if path.is_dir():
        path = path / "workspace.parquet"
    if not path.is_file():
        raise ValueError(f"--workspace {directory}: no workspace.parquet there (run 'activecath workspace' first)")
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise ValueError("--workspace needs pyarrow: pip install 'activecath[viewer]'") from None
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow's own error classes: a corrupt or foreign file
        raise ValueError(f"--workspace {path}: not a readable Parquet table ({type(exc).__name__})") from None
    missing = [c for c in WORKSPACE_COLUMNS if c not in table.column_names]
    if missing:
        raise ValueError(f"--workspace {path}: column {', '.join(missing)} missing "
                         f"(needs {', '.join(WORKSPACE_COLUMNS)})")
    xyz = np.column_stack([table[c].to_numpy(zero_copy_only=False) for c in WORKSPACE_COLUMNS[:3]])
    converged = np.asarray(table["converged"].to_numpy(zero_copy_only=False), dtype=bool)
    points = np.asarray(xyz, dtype=np.float64) * MM
    finite = np.all(np.isfinite(points), axis=1)
    return points[finite], converged[finite]


def vessel_arrays(vessel, *, in_catheter_frame: bool = False,
                  spacing: float = 2.5e-4) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centreline points (n, 3) and lumen radii (n,), m, of a :mod:`activecath.studies.vessels` vessel.

    The vessel's own centreline (its spline, smoothed if it was: not the raw measured points)
    every ``spacing`` m. ``in_catheter_frame``: in the catheter's base frame, its base plate at
    the ostium along the vessel (``p_cat = F0^T (p - ostium)``, ``F0`` the vessel's twist-free
    frame at the ostium, columns x, y, tangent), as the catheter is drawn; else in the
    vessel's frame (a navigation replay, whose shapes are in it).
    """
    if hasattr(vessel, "position") and hasattr(vessel, "length"):
        s = np.linspace(0.0, vessel.length, max(int(np.ceil(vessel.length / spacing)), 2) + 1)
        points, radii = vessel.position(s), vessel.radius(s)
        if in_catheter_frame:
            points = (points - vessel.position(0.0)) @ vessel.frames(0.0)
        return np.asarray(points, dtype=np.float64), np.asarray(radii, dtype=np.float64)
    points = next((getattr(vessel, n) for n in ("points", "centreline", "centerline") if hasattr(vessel, n)), None)
    radii = next((getattr(vessel, n) for n in ("radii", "radius", "lumen_radius") if hasattr(vessel, n)), None)
    if points is None or radii is None or callable(points) or callable(radii):
        raise ValueError(f"vessel {getattr(vessel, 'name', vessel)!r}: has no centreline points and radii")
    return np.asarray(points, dtype=np.float64), np.asarray(radii, dtype=np.float64)


def load_vessel_lumen(name_or_path: str | os.PathLike[str]):
    """A vessel by phantom name or file path, through :func:`activecath.studies.vessels.load_vessel`.

    Raises
    ------
    ValueError
        :mod:`activecath.studies.vessels` is not part of this installation, or the vessel cannot be read.
    """
    try:
        from ..studies import vessels
    except ImportError:
        raise ValueError("--vessel needs activecath.studies.vessels, which this installation does not have") from None
    return vessels.load_vessel(name_or_path)
