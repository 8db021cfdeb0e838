"""Convert an opencr-mujoco FTDCR sysid CSV to an activecath recording.

Their files (``data/sysid/ftdcr_v6/*_analysis/*.csv`` of github.com/ContinuumRoboticsLab/
opencr-mujoco, MIT licence) have the columns ``timestamp`` (s), ``pattern_label``, nine
``servo_<id>_mm`` (hardware servo ids) and ``tip_x, tip_y, tip_z`` (motion capture, mm). What
the columns mean is defined by that project's code (commit 17fff8b):

- Servo ``<id>`` drives tendon X where a label reads ``rep<N>_tendon<X>_id<id>_pull``
  (``opencr_mujoco/sysid/geometric_identifier.py`` l. 124-155); the recording's tendon-pull
  file gives tendon 0..8 = servo 1, 20, 23, 9, 6, 11, 24, 2, 3.
- Tendon X is the simulation's actuator X in the seg-major order ``seg_<s>_ten_<t>``, X = 3 s + t
  (``pipeline_data_loader.py`` l. 109-122, ``trajectory_simulator.py`` l. 138-157): our wire
  X + 1 of the design ``ftdcr_v6`` (whose wires list section 1's three first, at the angles of
  ``unified_tdcr_generator.py`` l. 2100-2114).
- A positive servo value pulls (shortens) the tendon (``trajectory_simulator.py`` l. 242-243):
  our ``pull_<k>_mm`` as it is, same sign, same unit.
- ``tip_*`` is the tracked marker, in the tracker's frame (mm): our ``tip_*_mm``.

``time_s`` counts from the file's first row. Run as ``python -m activecath.studies.calibration.ftdcr
THEIR.csv OURS.csv``.
"""

from __future__ import annotations

import csv
import os
import re
import sys
from pathlib import Path

import numpy as np

from ...design.units import MM
from .recording import Recording, RecordingError, recording_to_csv

__all__ = ["FTDCR_V6_SERVOS", "recording_from_ftdcr_csv"]

#: Hardware servo id of wires 1..9 (tendons 0..8), from the labels of the v6 tendon-pull file
#: (tdcrv6_sysid_20260406-181730_tendon_pull.csv: rep1_tendon0_id1_pull ... rep1_tendon8_id3_pull).
FTDCR_V6_SERVOS = (1, 20, 23, 9, 6, 11, 24, 2, 3)

_LABEL = re.compile(r"rep\d+_tendon(\d+)_id(\d+)_pull")


def recording_from_ftdcr_csv(path: str | os.PathLike[str], servos: tuple[int, ...] = FTDCR_V6_SERVOS) -> Recording:
    """Read one of their CSVs as a :class:`Recording` (wire k+1 = ``servos[k]``).

    Raises
    ------
    RecordingError
        A missing column, a label that maps a tendon to another servo than ``servos``, or a
        value that is not a finite number.
    """
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except OSError as exc:
        raise RecordingError(f"{source}: cannot read: {exc.strerror}") from None
    if not rows:
        raise RecordingError(f"{source}: no rows")
    need = ["timestamp", "pattern_label", *(f"servo_{s}_mm" for s in servos), "tip_x", "tip_y", "tip_z"]
    missing = [c for c in need if c not in rows[0]]
    if missing:
        raise RecordingError(f"{source}: missing column {missing[0]!r} (an opencr-mujoco sysid CSV has {need})")
    for r, row in enumerate(rows):
        match = _LABEL.match(row["pattern_label"])
        if match and servos[int(match.group(1))] != int(match.group(2)):
            raise RecordingError(f"{source} row {r + 1}: label {row['pattern_label']!r} says tendon "
                                 f"{match.group(1)} is servo {match.group(2)}, not {servos[int(match.group(1))]}")
    try:
        table = np.array([[float(row[c]) for c in need if c != "pattern_label"] for row in rows])
    except ValueError as exc:
        raise RecordingError(f"{source}: {exc}") from None
    if not np.all(np.isfinite(table)):
        r = int(np.flatnonzero(~np.all(np.isfinite(table), axis=1))[0])
        raise RecordingError(f"{source} row {r + 1}: a value is not a finite number")
    n_w = len(servos)
    return Recording(pulls=table[:, 1:1 + n_w] * MM, tensions=np.full((len(rows), n_w), np.nan),
                     tips=table[:, 1 + n_w:4 + n_w] * MM, time=table[:, 0] - table[0, 0],
                     phase=tuple(row["pattern_label"] for row in rows), source=source)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m activecath.studies.calibration.ftdcr THEIR.csv OURS.csv", file=sys.stderr)
        return 2
    try:
        rec = recording_from_ftdcr_csv(args[0])
    except RecordingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    recording_to_csv(rec, Path(args[1]), comments=(
        f"converted from {Path(args[0]).name} (opencr-mujoco, MIT licence) by activecath.studies.calibration.ftdcr",
        "wires 1..9 = servos " + ", ".join(map(str, FTDCR_V6_SERVOS)) + " (design ftdcr_v6)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
