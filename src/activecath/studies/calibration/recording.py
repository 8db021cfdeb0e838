"""Recordings of a robot: what was commanded, row by row, and where a tracker saw the tip.

The format (CSV, edge units)
----------------------------
``#`` lines are comments. The header names the columns; every other line is one row, in time
order:

- ``time_s`` (optional; without it row order is time order), ``phase`` (optional label);
- per wire either ``pull_<k>_mm`` (positive pulls, negative pays out) or ``tension_<k>_n``,
  ``k`` the 1-based wire of the design file; a wire without a column is free;
- the measured marker ``tip_x_mm, tip_y_mm, tip_z_mm`` (required to calibrate, optional to
  replay), optionally ``tip_dx, tip_dy, tip_dz`` (a measured tip direction, unitless).

Measured positions may be in the tracker's frame, not the base's (the design's ``[tracker]``
table says how the two relate). Every problem is one line naming the file, the row (1-based, as
a spreadsheet counts data rows), the column, the value and what is allowed.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...design.units import MM

__all__ = ["Recording", "RecordingError", "load_recording", "recording_to_csv"]

_PULL = re.compile(r"^pull_(\d+)_mm$")
_TENSION = re.compile(r"^tension_(\d+)_n$")
_TIP = ("tip_x_mm", "tip_y_mm", "tip_z_mm")
_DIRECTION = ("tip_dx", "tip_dy", "tip_dz")


class RecordingError(ValueError):
    """A recording that cannot be read, or does not fit the design it is replayed on."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Recording:
    """A recording in SI units.

    Parameters
    ----------
    pulls : ndarray, shape (n_rows, n_wires)
        Recorded pull of each wire, m (NaN = the wire is not pull-controlled).
    tensions : ndarray, shape (n_rows, n_wires)
        Tension of each wire, N (NaN = not tension-controlled).
    tips : ndarray, shape (n_rows, 3), or None
        Measured marker positions in the tracker's frame, m.
    time : ndarray, shape (n_rows,), or None
        s, non-decreasing.
    phase : tuple of str
        A label per row ("" where none).
    directions : ndarray, shape (n_rows, 3), or None
        Measured tip directions (unit vectors), tracker frame.
    source : str
        Where it came from (for messages).
    """

    pulls: NDArray[np.float64]
    tensions: NDArray[np.float64]
    tips: NDArray[np.float64] | None = None
    time: NDArray[np.float64] | None = None
    phase: tuple[str, ...] = ()
    directions: NDArray[np.float64] | None = None
    source: str = "<recording>"

    def __post_init__(self) -> None:
        if not self.phase:
            object.__setattr__(self, "phase", ("",) * len(self.pulls))

    @property
    def rows(self) -> int:
        return int(self.pulls.shape[0])

    @property
    def wire_count(self) -> int:
        return int(self.pulls.shape[1])

    def take(self, rows: slice | NDArray[np.int64]) -> Recording:
        """The recording restricted to ``rows`` (kept in order)."""
        def pick(a):
            return None if a is None else a[rows]

        return Recording(pulls=self.pulls[rows], tensions=self.tensions[rows], tips=pick(self.tips),
                         time=pick(self.time), phase=tuple(np.asarray(self.phase, dtype=object)[rows]),
                         directions=pick(self.directions), source=self.source)


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RecordingError(f"{where} = {text.strip()!r}: must be a number") from None
    return value


def load_recording(path: str | os.PathLike[str], wire_count: int, *, need_tips: bool = False) -> Recording:
    """Read a recording CSV (the module's format) for a design of ``wire_count`` wires.

    Raises
    ------
    RecordingError
        One line: an unreadable file, an unknown or duplicated column, a wire the design does
        not have, a wire both pulled and tensioned, a NaN or non-numeric value, time going
        backwards, a partial set of tip columns, or (``need_tips``) no measured tips.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{source}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise RecordingError(f"{source}: no header and no rows")
    reader = list(csv.reader(lines))
    header = [h.strip() for h in reader[0]]
    body = reader[1:]
    if not body:
        raise RecordingError(f"{source}: a header but no rows")
    seen: set[str] = set()
    pulled: dict[int, int] = {}
    tensioned: dict[int, int] = {}
    for col, name in enumerate(header):
        if name in seen:
            raise RecordingError(f"{source}: column {name!r} appears twice")
        seen.add(name)
        match = _PULL.match(name) or _TENSION.match(name)
        if match:
            k = int(match.group(1))
            if not 1 <= k <= wire_count:
                raise RecordingError(f"{source}: column {name!r}: the design has no wire {k} "
                                     f"(it has wires 1..{wire_count})")
            (pulled if name.startswith("pull_") else tensioned)[k - 1] = col
        elif name not in ("time_s", "phase", *_TIP, *_DIRECTION):
            raise RecordingError(f"{source}: unknown column {name!r} (allowed: time_s, phase, pull_<k>_mm, "
                                 f"tension_<k>_n, tip_x_mm, tip_y_mm, tip_z_mm, tip_dx, tip_dy, tip_dz)")
    both = sorted(set(pulled) & set(tensioned))
    if both:
        raise RecordingError(f"{source}: wire {both[0] + 1} has both pull_{both[0] + 1}_mm and "
                             f"tension_{both[0] + 1}_n; give one")
    if not pulled and not tensioned:
        raise RecordingError(f"{source}: no pull_<k>_mm or tension_<k>_n column: nothing drives the wires")
    for group in (_TIP, _DIRECTION):
        present = [c for c in group if c in seen]
        if present and len(present) != 3:
            missing = [c for c in group if c not in seen]
            raise RecordingError(f"{source}: column {present[0]!r} needs {', '.join(missing)} too")
    if need_tips and "tip_x_mm" not in seen:
        raise RecordingError(f"{source}: no measured tips (tip_x_mm, tip_y_mm, tip_z_mm): calibration "
                             f"needs them")
    index = {name: col for col, name in enumerate(header)}
    n = len(body)
    pulls = np.full((n, wire_count), np.nan)
    tensions = np.full((n, wire_count), np.nan)
    tips = np.empty((n, 3)) if "tip_x_mm" in index else None
    directions = np.empty((n, 3)) if "tip_dx" in index else None
    time = np.empty(n) if "time_s" in index else None
    phase = []
    for r, row in enumerate(body):
        at = f"{source} row {r + 1}"
        if len(row) != len(header):
            raise RecordingError(f"{at}: {len(row)} values but the header has {len(header)} columns")

        def value(name: str, row=row, at=at) -> float:
            v = _number(row[index[name]], f"{at}: {name}")
            if not math.isfinite(v):
                raise RecordingError(f"{at}: {name} = {row[index[name]].strip()}: must be a finite number")
            return v

        for k, col in pulled.items():
            pulls[r, k] = value(header[col]) * MM
        for k, col in tensioned.items():
            t = value(header[col])
            if t < 0:
                raise RecordingError(f"{at}: {header[col]} = {t:g}: must be >= 0 N (a wire cannot push)")
            tensions[r, k] = t
        if tips is not None:
            tips[r] = [value(c) * MM for c in _TIP]
        if directions is not None:
            directions[r] = [value(c) for c in _DIRECTION]
            norm = float(np.linalg.norm(directions[r]))
            if not norm > 0:
                raise RecordingError(f"{at}: tip_dx, tip_dy, tip_dz = 0, 0, 0: a direction must not be zero")
            directions[r] /= norm
        if time is not None:
            time[r] = value("time_s")
            if r and time[r] < time[r - 1]:
                raise RecordingError(f"{at}: time_s = {time[r]:.9g} is before the previous row's "
                                     f"{time[r - 1]:.9g}: time must not go backwards")
        phase.append(row[index["phase"]].strip() if "phase" in index else "")
    return Recording(pulls=pulls, tensions=tensions, tips=tips, time=time, phase=tuple(phase),
                     directions=directions, source=source)


def recording_to_csv(recording: Recording, path: str | os.PathLike[str], *, comments: tuple[str, ...] = ()) -> None:
    """Write ``recording`` in the module's format (edge units), atomically."""
    from ...design.fileio import write_text_atomic

    cols: list[str] = []
    values: list[NDArray[np.float64]] = []
    if recording.time is not None:
        cols.append("time_s")
        values.append(recording.time[:, None])
    for k in range(recording.wire_count):
        if np.all(np.isfinite(recording.pulls[:, k])):
            cols.append(f"pull_{k + 1}_mm")
            values.append(recording.pulls[:, k:k + 1] / MM)
        elif np.all(np.isfinite(recording.tensions[:, k])):
            cols.append(f"tension_{k + 1}_n")
            values.append(recording.tensions[:, k:k + 1])
    if recording.tips is not None:
        cols += list(_TIP)
        values.append(recording.tips / MM)
    if recording.directions is not None:
        cols += list(_DIRECTION)
        values.append(recording.directions)
    table = np.hstack(values)
    out = io.StringIO()
    out.writelines(f"# {c}\n" for c in comments)
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["phase", *cols])
    for label, row in zip(recording.phase, table, strict=True):
        writer.writerow([label, *(f"{v:.10g}" for v in row)])
    write_text_atomic(Path(path), out.getvalue())
