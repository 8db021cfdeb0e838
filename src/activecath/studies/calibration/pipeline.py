"""``calibrate``: fit a design to a training recording, check it on a validation recording.

The fit (:mod:`.fit`) replays with the model's error control off (one resolution level: its
discretization error is micrometres, the marker errors are millimetres); every reported figure
comes from a full replay (:func:`.replay.replay`, the model's default options) of the design as
it is written to ``calibrated.toml``, so ``activecath replay calibrated.toml ...`` gives the
same numbers.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...design.catheter import Catheter, replace
from ...design.files import load_design
from ...design.units import MM
from .fit import Fit, fit_parameters, left_out, parameters_for, summary
from .loops import half_loop_floor
from .recording import Recording, RecordingError, load_recording
from .replay import ReplayResult, _replay_with, model_pulls

__all__ = ["Calibration", "calibrate", "half_loop_floor"]

#: Options of the fit's replays (see the module docstring).
FIT_OPTIONS = {"error_control": False}


@dataclass(frozen=True, slots=True, kw_only=True)
class Calibration:
    """What :func:`calibrate` found: the fit, the calibrated design, and replays before/after."""

    fit: Fit
    catheter: Catheter = field(repr=False)
    start: Catheter = field(repr=False)
    train: ReplayResult
    train_before: ReplayResult
    validation: ReplayResult | None
    validation_before: ReplayResult | None
    model: str
    #: default groups the training recording could not serve, with why (:func:`.fit.left_out`)
    left_out: tuple[tuple[str, str], ...] = ()

    def floors(self) -> dict[str, Any]:
        """The data's half-loop floor (:func:`half_loop_floor`), mm, of the training and
        validation recordings: with the pulls as recorded and registered in time by the
        calibrated latency (None where a recording has no single-wire phases)."""
        latency = self.catheter.tracker.latency if self.catheter.tracker is not None else 0.0
        out = {}
        for name, r in (("train", self.train), ("validation", self.validation)):
            if r is not None:
                timed = r.recording.time is not None
                out[name] = {"recorded": _mm(half_loop_floor(r.recording)),
                             "registered": _mm(half_loop_floor(r.recording, latency)) if timed else None,
                             "latency_s": latency}
        return out

    def as_json(self, calibrated_design: str | None = None) -> dict[str, Any]:
        """``{parameters, train, validation, calibrated_design, ...}`` (the CLI's ``--json``)."""
        return {
            "parameters": summary(self.fit),
            "train": self.train.metrics,
            "validation": None if self.validation is None else self.validation.metrics,
            "uncalibrated": {"train": self.train_before.metrics,
                             "validation": None if self.validation_before is None else self.validation_before.metrics},
            "not_identifiable": [{"parameters": [a, b], "correlation": c} for a, b, c in self.fit.not_identifiable],
            "left_out": [{"group": g, "reason": why} for g, why in self.left_out],
            "half_loop_floor_mm": self.floors(),
            "calibrated_design": calibrated_design,
            "model": self.model,
            "replays": self.fit.replays,
            "fit_seconds": self.fit.seconds,
        }


def _load(design, recording, need_tips: bool) -> tuple[Catheter, Recording]:
    cat = load_design(design)
    rec = recording if isinstance(recording, Recording) else load_recording(recording, cat.wire_count,
                                                                            need_tips=need_tips)
    if need_tips and rec.tips is None:
        raise RecordingError(f"{rec.source}: no measured tips (tip_x_mm, tip_y_mm, tip_z_mm): calibration needs them")
    model_pulls(cat, rec)
    return cat, rec


def calibrate(design: str | os.PathLike[str] | Catheter, recording: str | os.PathLike[str] | Recording, *,
              validate: str | os.PathLike[str] | Recording | None = None, fit: tuple[str, ...] | None = None,
              model: str = "cosserat", progress: bool = False, max_evaluations: int = 40) -> Calibration:
    """Fit ``fit``'s parameters (:mod:`.fit`; None: the default groups, without ``latency``
    for a recording without ``time_s``) of ``design`` to ``recording``; replay both recordings
    before and after.

    Raises
    ------
    RecordingError, DesignError, ModelInputError
        Bad input (one line): e.g. a recording without measured tips, fewer rows than parameters.
    """
    from ...models import get_model

    cat, train = _load(design, recording, True)
    val = None if validate is None else _load(cat, validate, True)[1]
    get_model(model, cat)  # refuse an unknown model before any work
    parameters_for(cat, train, None if fit is None else tuple(fit))  # refuse bad groups before any work

    def replay_tips(c: Catheter):
        r = _replay_with(get_model(model, c, **FIT_OPTIONS), c, train)
        return r.tip_positions, r.tip_rotations

    before = _replay_with(get_model(model, cat), cat, train, progress=progress)
    result = fit_parameters(cat, train, replay_tips, fit=None if fit is None else tuple(fit), progress=progress,
                            max_evaluations=max_evaluations)
    # what calibrated.toml will hold: the design rounded to the file's 12 digits
    import tomllib

    from ...design.files import catheter_from_dict, catheter_to_toml

    fitted = replace(result.catheter, description=(f"{cat.description} (calibrated by activecath calibrate on "
                                                   f"{Path(train.source).name})").strip())
    final = catheter_from_dict(tomllib.loads(catheter_to_toml(fitted)), source="calibrated design")
    after = _replay_with(get_model(model, final), final, train, progress=progress)
    val_before = val_after = None
    if val is not None:
        val_before = _replay_with(get_model(model, cat), cat, val, progress=progress)
        val_after = _replay_with(get_model(model, final), final, val, progress=progress)
    return Calibration(fit=result, catheter=final, start=cat, train=after, train_before=before,
                       validation=val_after, validation_before=val_before, model=model,
                       left_out=left_out(train, None if fit is None else tuple(fit)))


def write_calibration(cal: Calibration, out: str | os.PathLike[str]) -> dict[str, Path]:
    """``calibrated.toml``, ``report.md`` and its figures in ``out``; the paths written."""
    from ...design.files import catheter_to_toml
    from .report import write_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"calibrated_design": out / "calibrated.toml"}
    catheter_to_toml(cal.catheter, paths["calibrated_design"])
    paths |= write_report(cal, out)
    return paths


def _mm(value):
    return None if value is None else value / MM
