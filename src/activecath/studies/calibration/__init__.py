"""Calibration against recordings of a robot: recordings, history-aware replays, fits.

A *recording* (:mod:`.recording`) lists what was commanded row by row and where a tracker saw
the tip. :func:`replay` predicts every row in order on a design, carrying each wire's friction
state from row to row (:mod:`activecath.models.history`); :func:`calibrate` fits the
parameters nobody can measure (registration, marker offset, zero offsets, compliance,
friction) by bounded nonlinear least squares and writes a design that replays alone.
"""

from .pipeline import Calibration, calibrate, write_calibration
from .recording import Recording, RecordingError, load_recording, recording_to_csv
from .replay import ReplayResult, replay, write_replay

__all__ = ["Calibration", "Recording", "RecordingError", "ReplayResult", "calibrate", "load_recording",
           "recording_to_csv", "replay", "write_calibration", "write_replay"]
