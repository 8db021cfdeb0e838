"""Vessel files: CSV and JSON (read and write), VTP and legacy VTK centrelines (read, optional ``vtk``).

Formats (lengths in mm in every file; SI inside)
------------------------------------------------
CSV
    A header row ``x_mm,y_mm,z_mm,radius_mm`` with an optional ``segment`` column, then one row
    per centreline point from the ostium to the distal end; lines starting with ``#`` are
    comments. Segment labels must form contiguous runs (an empty label = no segment); a run
    spans from its first row to the first row of the next run (or its own last row).
JSON
    ``{"name", "description", "points_mm": [[x, y, z], ...], "radius_mm": [...],
    "segments": [{"name", "start_mm", "end_mm"}], "branches": [{"name", "s_mm",
    "direction": [dx, dy, dz], "diameter_mm"}], "smoothing_mm"}``; only ``points_mm`` and
    ``radius_mm`` are required. The built-in phantoms are such files.
VTP, VTK
    A centreline as VTK polydata, XML (``.vtp``) or legacy (``.vtk``): polylines with the lumen
    radius (mm) as a point scalar, ``MaximumInscribedSphereRadius`` (vmtk's
    ``vmtkcenterlines``), ``radii``, ``radius`` or ``Radius``, or the one given. The polylines
    may be vmtk's (one per outlet, each from the inlet, sharing their common points) or a
    tree of pieces: either way they are joined at shared points into a tree rooted at the
    first point of the first polyline, and each root-to-leaf path is one vessel (``path``, or
    the one ending nearest ``near``); the other paths become its branches. Needs the optional
    ``vtk`` package (``pip install 'activecath[vtk]'``).

Measured files (CSV, VTP, VTK; JSON without ``smoothing_mm``) are smoothed as their estimated
noise calls for, the residual bounded by half the local lumen radius
(:func:`._fitting.measured_vessel`); segment labels keep their points. Every vessel's lumen is
checked not to overlap itself (:func:`._fitting.check_lumen_geometry`).

Saving: JSON holds everything. CSV holds points, radii and segment labels per row; it cannot
hold branches, the smoothing or segment ends between two points: :func:`save_vessel` returns
what it dropped or moved, in words.

Every error is one line naming the file and the row, line or field.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...design.fileio import write_text_atomic
from ...design.units import MM
from ._vessel import Branch, Segment, Vessel, VesselError
from ._vtk import RADIUS_ARRAYS, VMTK_RADIUS  # noqa: F401 (the names a VTP radius is looked up by)

__all__ = ["load_vessel", "phantom", "phantom_names", "save_vessel"]

_CSV_COLUMNS = ("x_mm", "y_mm", "z_mm", "radius_mm")
_JSON_KEYS = {"format", "version", "name", "description", "source", "points_mm", "radius_mm", "segments",
              "branches", "smoothing_mm", "radius_smoothing_mm", "generator"}
FORMAT = "activecath-vessel"


# --- public ---------------------------------------------------------------------------------------
def phantom_names() -> list[str]:
    """Names of the built-in phantoms (``activecath vessels``)."""
    folder = resources.files("activecath.studies.vessels") / "phantoms"
    return sorted(p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json"))


def phantom(name: str) -> Vessel:
    """A built-in phantom by name (``lad``, ``lcx``, ``rca``)."""
    entry = resources.files("activecath.studies.vessels") / "phantoms" / f"{name}.json"
    if not entry.is_file():
        raise VesselError(f"no phantom {name!r} (phantoms: {', '.join(phantom_names())})")
    return _from_json_text(entry.read_text(encoding="utf-8"), source=f"built-in phantom {name!r}", stem=name)


def load_vessel(
    vessel: str | os.PathLike[str] | Vessel,
    *,
    smoothing: float | None = None,
    path: int | None = None,
    near: ArrayLike | None = None,
    radius_array: str | None = None,
    line: int | None = None,
) -> Vessel:
    """A vessel from a phantom name, a ``.csv``/``.json``/``.vtp``/``.vtk`` file, or a Vessel (as is).

    Parameters
    ----------
    vessel : str, path or Vessel
    smoothing : float, optional
        Position noise of the points, m (see :class:`Vessel`). Default: a JSON file's own
        (phantoms: 0); for measured files estimated from the data, the residual bounded by
        half the local radius (:func:`._fitting.measured_vessel`).
    path : int, optional
        VTP/VTK: which root-to-leaf path of a branching centreline (0-based; default 0).
    near : array_like, shape (3,), optional
        VTP/VTK: the path whose distal end is nearest this point (m), instead of ``path``.
    radius_array : str, optional
        VTP/VTK: the point array holding the lumen radius (mm); default the first of
        :data:`RADIUS_ARRAYS` present.
    line : int, optional
        Old name of ``path``.

    Raises
    ------
    VesselError
        Unknown name, unreadable file, or invalid content (the message names the row/field).
    """
    if isinstance(vessel, Vessel):
        return vessel if smoothing is None else vessel.with_smoothing(smoothing)
    text = os.fspath(vessel)
    file = Path(text)
    if path is None:
        path = line
    if not file.is_file():
        if "/" not in text and not file.suffix and text in phantom_names():
            v = phantom(text)
            return v if smoothing is None else v.with_smoothing(smoothing)
        if file.is_dir():
            raise VesselError(f"vessel {text!r}: is a folder, not a vessel file")
        raise VesselError(f"vessel {text!r}: no such file and no phantom of that name "
                          f"(phantoms: {', '.join(phantom_names())})")
    suffix = file.suffix.lower()
    if suffix in (".vtp", ".vtk"):
        from ._vtk import read_polydata_paths

        return read_polydata_paths(file, path_index=path, near=near, radius_array=radius_array, smoothing=smoothing)
    if suffix not in (".csv", ".json"):
        raise VesselError(f"{file}: unknown vessel format {suffix or '(no suffix)'!r} (use .csv, .json, .vtp or .vtk)")
    try:
        raw = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise VesselError(f"{file}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    if suffix == ".csv":
        return _from_csv_text(raw, str(file), file.stem, smoothing)
    v = _from_json_text(raw, source=str(file), stem=file.stem, smoothing=smoothing)
    return v


def save_vessel(vessel: Vessel, path: str | os.PathLike[str], *,
                generator: dict[str, Any] | None = None) -> tuple[str, ...]:
    """Write ``vessel`` as ``.json`` (everything) or ``.csv`` (points, radii, segment labels), atomically.

    Returns
    -------
    tuple of str
        What the format could not hold (CSV: branches, the smoothing, segment ends between two
        points, which move to the nearest point), one sentence each; empty for JSON.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        write_text_atomic(path, vessel_to_json(vessel, generator=generator))
        return ()
    if suffix == ".csv":
        text, dropped = _to_csv(vessel)
        write_text_atomic(path, text)
        return dropped
    raise VesselError(f"{path}: can write .json or .csv, not {suffix or '(no suffix)'!r}")


def vessel_to_json(vessel: Vessel, *, generator: dict[str, Any] | None = None) -> str:
    """The JSON text of a vessel (mm, rounded to 0.1 um)."""
    data: dict[str, Any] = {
        "format": FORMAT, "version": 1, "name": vessel.name, "description": vessel.description,
        "source": vessel.source,
        "points_mm": np.round(vessel.points / MM, 4).tolist(),
        "radius_mm": np.round(vessel.radii / MM, 4).tolist(),
        "segments": [{"name": g.name, "start_mm": round(g.start / MM, 6), "end_mm": round(g.end / MM, 6)}
                     for g in vessel.segments],
        "branches": [{"name": b.name, "s_mm": round(b.s / MM, 6), "direction": [round(x, 12) for x in b.direction],
                      "diameter_mm": round(b.diameter / MM, 6)} for b in vessel.branches],
        "smoothing_mm": vessel.smoothing / MM,
        "radius_smoothing_mm": vessel.radius_smoothing / MM,
    }
    if generator is not None:
        data["generator"] = generator
    return json.dumps(data, indent=1) + "\n"


# --- CSV ------------------------------------------------------------------------------------------
def _number(text: str, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise VesselError(f"{where}: {column} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise VesselError(f"{where}: {column} = {text!r} must be finite")
    return value


def _from_csv_text(text: str, source: str, stem: str, smoothing: float | None = None) -> Vessel:
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise VesselError(f"{source}: empty (expected a header {','.join(_CSV_COLUMNS)}[,segment] and rows)")
    header_line, header_text = lines[0]
    header = [h.strip() for h in next(csv.reader([header_text]))]
    allowed = (*_CSV_COLUMNS, "segment")
    for h in header:
        if h not in allowed:
            raise VesselError(f"{source}: line {header_line}: unknown column {h!r} (columns: {', '.join(allowed)})")
    if len(set(header)) != len(header):
        raise VesselError(f"{source}: line {header_line}: a column is named twice")
    missing = [c for c in _CSV_COLUMNS if c not in header]
    if missing:
        raise VesselError(f"{source}: line {header_line}: missing column {', '.join(missing)} "
                          f"(header must have {','.join(_CSV_COLUMNS)}[,segment])")
    col = {h: j for j, h in enumerate(header)}
    points, radii, labels = [], [], []
    for row_number, (line_number, raw) in enumerate(lines[1:], start=1):
        where = f"{source}: row {row_number} (line {line_number})"
        cells = next(csv.reader(io.StringIO(raw)))
        if len(cells) != len(header):
            raise VesselError(f"{where}: {len(cells)} values for {len(header)} columns")
        xyz = [_number(cells[col[c]].strip(), where, c) * MM for c in ("x_mm", "y_mm", "z_mm")]
        r = _number(cells[col["radius_mm"]].strip(), where, "radius_mm")
        if r <= 0:
            raise VesselError(f"{where}: radius_mm = {r:g} must be > 0")
        points.append(xyz)
        radii.append(r * MM)
        labels.append(cells[col["segment"]].strip() if "segment" in col else "")
    if len(points) < 6:
        raise VesselError(f"{source}: {len(points)} rows; a centreline needs at least 6 points")
    pts = np.array(points)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    same = np.flatnonzero(steps <= 1e-12)
    if same.size:
        i = int(same[0])
        raise VesselError(f"{source}: rows {i + 1} and {i + 2} are the same point (a centreline must advance)")
    runs = _label_runs(labels, source)
    from ._fitting import measured_vessel

    try:
        return measured_vessel(name=stem, points=pts, radii=np.array(radii), runs=runs, source=source,
                               smoothing=smoothing)
    except VesselError as exc:
        raise VesselError(f"{source}: {exc}") from None


def _label_runs(labels: list[str], source: str) -> list[tuple[str, int, int]]:
    runs: list[tuple[str, int, int]] = []
    seen: set[str] = set()
    for i, name in enumerate(labels):
        if runs and runs[-1][0] == name and runs[-1][2] == i - 1:
            runs[-1] = (name, runs[-1][1], i)
            continue
        if not name:
            continue
        if name in seen:
            raise VesselError(f"{source}: row {i + 1}: segment {name!r} appears again after "
                              f"{runs[-1][0]!r} (a segment's rows must be contiguous)")
        seen.add(name)
        runs.append((name, i, i))
    return runs


def _to_csv(vessel: Vessel) -> tuple[str, tuple[str, ...]]:
    s = vessel.s
    out = io.StringIO()
    out.write(f"# {vessel.name}: {vessel.description}\n".replace("\r", " "))
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([*_CSV_COLUMNS, "segment"])
    for p, r, si in zip(vessel.points / MM, vessel.radii / MM, s, strict=True):
        # A row on a boundary starts the next segment; the last row closes the last one.
        inside = [g for g in vessel.segments if g.start - 1e-6 <= si <= g.end + 1e-6]  # 1 um
        label = max(inside, key=lambda g: g.start).name if inside else ""
        writer.writerow([f"{p[0]:.4f}", f"{p[1]:.4f}", f"{p[2]:.4f}", f"{r:.4f}", label])
    dropped = []
    if vessel.branches:
        dropped.append(f"CSV cannot hold branches: {len(vessel.branches)} dropped "
                       f"({', '.join(b.name for b in vessel.branches)}); save as .json to keep them")
    if vessel.smoothing or vessel.radius_smoothing:
        dropped.append(f"CSV cannot hold the smoothing ({vessel.smoothing / MM:.3g} mm points, "
                       f"{vessel.radius_smoothing / MM:.3g} mm radii): reading it back estimates it again")
    moved = []
    for g in vessel.segments:
        for end in (g.start, g.end):
            gap = float(np.min(np.abs(s - end)))
            if gap > 1e-6:
                moved.append((gap, g.name))
    if moved:
        gap, name = max(moved)
        dropped.append(f"CSV labels rows, so segment ends between two points move to a point: by up to "
                       f"{gap / MM:.3g} mm (segment {name!r}); save as .json to keep them exactly")
    return out.getvalue(), tuple(dropped)


# --- JSON -----------------------------------------------------------------------------------------
def _field_numbers(data: dict[str, Any], key: str, source: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    value = data[key]
    if _has_bool(value):
        raise VesselError(f"{source}: {key}: booleans are not numbers")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise VesselError(f"{source}: {key}: expected numbers, got {str(value)[:60]!r}") from None
    if shape is not None and (arr.ndim != len(shape)
                              or any(s not in (-1, a) for s, a in zip(shape, arr.shape, strict=True))):
        want = "a list of [x, y, z]" if len(shape) == 2 else "a list of numbers"
        raise VesselError(f"{source}: {key}: expected {want}, got an array of shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1)) if arr.ndim else []
    if len(bad):
        raise VesselError(f"{source}: {key}[{bad[0] + 1}]: must be finite")
    return arr


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, list) and any(_has_bool(x) for x in value)


def _from_json_text(text: str, *, source: str, stem: str, smoothing: float | None = None) -> Vessel:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise VesselError(f"{source}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    if not isinstance(data, dict):
        raise VesselError(f"{source}: expected a JSON object with points_mm and radius_mm")
    unknown = sorted(set(data) - _JSON_KEYS)
    if unknown:
        raise VesselError(f"{source}: {unknown[0]}: unknown key (keys: {', '.join(sorted(_JSON_KEYS))})")
    for key in ("points_mm", "radius_mm"):
        if key not in data:
            raise VesselError(f"{source}: {key}: required key is missing")
    if data.get("format", FORMAT) != FORMAT:
        raise VesselError(f"{source}: format = {data['format']!r}, expected {FORMAT!r}")
    points = _field_numbers(data, "points_mm", source, (-1, 3)) * MM
    radii = _field_numbers(data, "radius_mm", source, (-1,))
    bad = np.flatnonzero(radii <= 0)
    if bad.size:
        raise VesselError(f"{source}: radius_mm[{bad[0] + 1}] = {radii[bad[0]]:g} must be > 0")
    if len(radii) != len(points):
        raise VesselError(f"{source}: radius_mm has {len(radii)} values for {len(points)} points_mm")
    segments = []
    for i, seg in enumerate(data.get("segments", [])):
        where = f"{source}: segments[{i + 1}]"
        if not isinstance(seg, dict) or set(seg) != {"name", "start_mm", "end_mm"}:
            raise VesselError(f"{where}: expected {{\"name\", \"start_mm\", \"end_mm\"}}")
        start = _field_numbers(seg, "start_mm", where)
        end = _field_numbers(seg, "end_mm", where)
        segments.append(Segment(str(seg["name"]), float(start) * MM, float(end) * MM))
    branches = []
    for i, br in enumerate(data.get("branches", [])):
        where = f"{source}: branches[{i + 1}]"
        if not isinstance(br, dict) or set(br) != {"name", "s_mm", "direction", "diameter_mm"}:
            raise VesselError(f"{where}: expected {{\"name\", \"s_mm\", \"direction\", \"diameter_mm\"}}")
        d = _field_numbers(br, "direction", where, (3,))
        norm = float(np.linalg.norm(d))
        if not norm > 0:
            raise VesselError(f"{where}: direction must not be zero")
        branches.append(Branch(name=str(br["name"]), s=float(_field_numbers(br, "s_mm", where)) * MM,
                               direction=tuple(float(x) for x in d / norm),
                               diameter=float(_field_numbers(br, "diameter_mm", where)) * MM))
    name = str(data.get("name") or stem)
    try:
        if "smoothing_mm" not in data and not segments and not branches:
            from ._fitting import measured_vessel  # measured: smoothed as its noise calls for

            return measured_vessel(name=name, points=points, radii=radii * MM, source=source, smoothing=smoothing,
                                   description=str(data.get("description", "")))
        own = float(_field_numbers(data, "smoothing_mm", source)) * MM if "smoothing_mm" in data else 0.0
        own_r = (float(_field_numbers(data, "radius_smoothing_mm", source)) * MM
                 if "radius_smoothing_mm" in data else 0.0)
        v = Vessel(
            name=name, points=points, radii=radii * MM, segments=tuple(segments),
            branches=tuple(branches), smoothing=own, radius_smoothing=own_r,
            description=str(data.get("description", "")), source=source,
        )
        return v if smoothing is None else v.with_smoothing(smoothing)
    except VesselError as exc:
        raise VesselError(f"{source}: {exc}") from None
