"""Centrelines as VTK polydata (``.vtp`` XML, ``.vtk`` legacy): read with the optional ``vtk``.

A branching centreline is a tree: vmtk's ``vmtkcenterlines`` writes one polyline per outlet,
each from the inlet, repeating the points they share; other tools write one polyline per
branch piece. Both become the same tree here: points at the same place (within 1 um) are one
node, every polyline's consecutive points are edges, the root is the first point of the first
polyline, and each root-to-leaf path (in the order a depth-first walk from the root meets the
leaves) is one vessel. The paths not chosen become the chosen path's branches where they leave
it. See :mod:`._io` for the radius arrays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...design.units import MM
from ._vessel import Branch, Vessel, VesselError

__all__ = ["read_polydata_paths", "tree_paths"]

_SAME_POINT = 1e-3  # mm: points closer than this are one node (1 um)
_BRANCH_PROBE = 1.0  # mm along a branch where its direction is taken

VMTK_RADIUS = "MaximumInscribedSphereRadius"
#: Point arrays taken as the radius (mm), in this order, when none is named.
RADIUS_ARRAYS = (VMTK_RADIUS, "radii", "radius", "Radius")


def _read(path: Path):
    try:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkObject
        from vtkmodules.vtkIOLegacy import vtkPolyDataReader
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    except ImportError:
        raise VesselError(
            f"{path}: reading {path.suffix} centrelines needs the optional 'vtk' package: "
            "pip install 'activecath[vtk]'") from None
    if path.suffix.lower() == ".vtp":
        reader = vtkXMLPolyDataReader()
        if not reader.CanReadFile(str(path)):
            raise VesselError(f"{path}: not a VTK XML PolyData (.vtp) file")
    else:
        reader = vtkPolyDataReader()
        reader.SetFileName(str(path))
        if not reader.IsFilePolyData():
            raise VesselError(f"{path}: not a legacy VTK polydata file (DATASET POLYDATA)")
    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()  # VTK's own messages never reach the user
    try:
        reader.SetFileName(str(path))
        reader.Update()
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)
    poly = reader.GetOutput()
    if poly is None or poly.GetNumberOfPoints() == 0 or poly.GetPoints() is None:
        raise VesselError(f"{path}: the file has no points")
    xyz = vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64)
    lines = poly.GetLines()
    cells: list[NDArray[np.int64]] = []
    if lines is not None and lines.GetNumberOfCells() > 0:
        conn = vtk_to_numpy(lines.GetConnectivityArray()).astype(np.int64)
        offsets = vtk_to_numpy(lines.GetOffsetsArray()).astype(np.int64)
        cells = [conn[a:b] for a, b in zip(offsets[:-1], offsets[1:], strict=True) if b - a >= 2]
    if not cells:
        raise VesselError(f"{path}: the file has no polylines (a centreline is a polyline)")
    data = poly.GetPointData()
    names = [data.GetArrayName(i) for i in range(data.GetNumberOfArrays())]
    arrays = {n: vtk_to_numpy(data.GetArray(n)).astype(np.float64).reshape(len(xyz), -1)[:, 0]
              for n in names if n and data.GetArray(n) is not None}
    return xyz, cells, arrays


def tree_paths(xyz: NDArray[np.float64], cells: list[NDArray[np.int64]]) -> list[list[int]]:
    """Root-to-leaf paths (lists of point indices) of the tree the polylines make (see module).

    Raises
    ------
    VesselError
        The polylines close a loop (not a tree) or do not all hang together.
    """
    # One node per place: the first point index seen there.
    keys = np.round(xyz / _SAME_POINT).astype(np.int64)
    node_of: dict[tuple[int, int, int], int] = {}
    node = np.empty(len(xyz), dtype=np.int64)
    for i, key in enumerate(map(tuple, keys)):
        node[i] = node_of.setdefault(key, i)
    edges: dict[int, list[int]] = {}
    seen: set[tuple[int, int]] = set()
    for cell in cells:
        ids = node[cell]
        for a, b in zip(ids[:-1], ids[1:], strict=True):
            if a == b or (min(a, b), max(a, b)) in seen:
                continue
            seen.add((min(a, b), max(a, b)))
            edges.setdefault(int(a), []).append(int(b))
            edges.setdefault(int(b), []).append(int(a))
    root = int(node[cells[0][0]])
    paths: list[list[int]] = []
    parent = {root: -1}
    stack = [(root, [root])]
    while stack:
        here, trail = stack.pop()
        children = [c for c in edges.get(here, []) if c != parent[here]]
        if not children:
            paths.append(trail)
        for c in reversed(children):
            if c in parent:
                raise VesselError(f"the polylines close a loop at point {c} ({', '.join(f'{x:.3g}' for x in xyz[c])} "
                                  "mm): a centreline is a tree")
            parent[c] = here
            stack.append((c, [*trail, c]))
    if len(parent) < len(edges):
        raise VesselError(f"the polylines do not hang together: {len(edges) - len(parent)} points cannot be "
                          f"reached from the first point of the first polyline")
    return paths


def read_polydata_paths(
    path: Path, *, path_index: int | None = None, near: ArrayLike | None = None, radius_array: str | None = None,
    smoothing: float | None = None,
) -> Vessel:
    """The vessel along one root-to-leaf path of a VTK polydata centreline (see the module).

    Parameters
    ----------
    path : Path
    path_index : int, optional
        0-based path; default 0 (``near`` picks the path ending nearest that point, m).
    radius_array : str, optional
        Point array holding the radius, mm.
    smoothing : float, optional
        As :func:`._fitting.measured_vessel` (None: estimated).
    """
    from ._fitting import measured_vessel

    xyz, cells, arrays = _read(path)
    wanted = [radius_array] if radius_array else list(RADIUS_ARRAYS)
    name = next((n for n in wanted if n in arrays), None)
    if name is None:
        raise VesselError(f"{path}: no point array {' or '.join(map(repr, wanted))} holding the radius "
                          f"(arrays: {', '.join(arrays) or 'none'})")
    radius = arrays[name]
    try:
        paths = tree_paths(xyz, cells)
    except VesselError as exc:
        raise VesselError(f"{path}: {exc}") from None
    ends = np.array([xyz[p[-1]] for p in paths])
    if near is not None:
        q = np.asarray(near, dtype=np.float64) / MM
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise VesselError(f"near must be 3 finite numbers (a point), got {near!r}")
        k = int(np.argmin(np.linalg.norm(ends - q, axis=1)))
    else:
        k = 0 if path_index is None else path_index
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < len(paths):
            raise VesselError(f"{path}: path = {k!r}: the centreline has {len(paths)} root-to-leaf path(s) "
                              f"(0..{len(paths) - 1})")
    ids = np.array(paths[k])
    r = radius[ids]
    bad = np.flatnonzero(~(np.isfinite(r) & (r > 0)))
    if bad.size:
        raise VesselError(f"{path}: point {int(ids[bad[0]])}: {name} = {r[bad[0]]:g} must be > 0")
    stem = path.stem if len(paths) == 1 else f"{path.stem}_path{k}"
    try:
        vessel = measured_vessel(name=stem, points=xyz[ids] * MM, radii=r * MM, source=str(path),
                                 smoothing=smoothing, description=f"path {k} of {len(paths)} (radius: {name})")
        branches = _branches(vessel, paths, k, xyz, radius)
        if branches:
            vessel = Vessel(name=vessel.name, points=vessel.points, radii=vessel.radii, branches=branches,
                            smoothing=vessel.smoothing, radius_smoothing=vessel.radius_smoothing,
                            description=vessel.description, source=vessel.source)
    except VesselError as exc:
        raise VesselError(f"{path}: {exc}") from None
    return vessel


def _branches(vessel: Vessel, paths: list[list[int]], k: int, xyz: NDArray[np.float64],
              radius: NDArray[np.float64]) -> tuple[Branch, ...]:
    """Where the other paths leave path ``k``: one branch per distinct departure."""
    chosen = paths[k]
    found: dict[int, Branch] = {}
    for j, other in enumerate(paths):
        if j == k:
            continue
        n = 0
        while n < min(len(other), len(chosen)) and other[n] == chosen[n]:
            n += 1
        if n == 0 or n >= len(other) or other[n] in found:
            continue
        tail = xyz[other[n - 1:]]
        run = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tail, axis=0), axis=1))])
        probe = tail[min(int(np.searchsorted(run, _BRANCH_PROBE)), len(tail) - 1)]
        d = probe - tail[0]
        if not np.linalg.norm(d) > 0:
            continue
        found[other[n]] = Branch(name=f"path{j}", s=float(vessel.s[n - 1]), direction=tuple(d / np.linalg.norm(d)),
                                 diameter=float(2 * radius[other[n]] * MM))
    return tuple(sorted(found.values(), key=lambda b: b.s))
