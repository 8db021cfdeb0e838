"""``report.md`` of a calibration: metrics before and after, parameters, identifiability, figures."""

from __future__ import annotations

from pathlib import Path

from ...design.fileio import write_text_atomic
from ...design.units import MM
from .figures import replay_figure

__all__ = ["write_report"]

_METRICS = (("rmse_mm", "tip RMSE (mm)"), ("rmse_percent_length", "tip RMSE (% of length)"),
            ("mean_aligned_rmse_mm", "RMSE, mean error removed (mm)"), ("loading_rmse_mm", "loading RMSE (mm)"),
            ("unloading_rmse_mm", "unloading RMSE (mm)"), ("max_error_mm", "max error (mm)"),
            ("non_converged", "rows not converged"), ("rows", "rows"))


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:.3f}"


def write_report(cal, out: Path) -> dict[str, Path]:
    """Write ``out/report.md`` with ``train.png`` (and ``validation.png``); the paths written."""
    paths = {"report": out / "report.md", "train_figure": replay_figure(
        cal.train, out / "train.png", title=f"{cal.catheter.name}: calibrated, training recording")}
    columns = [("train, uncalibrated", cal.train_before), ("train, calibrated", cal.train)]
    if cal.validation is not None:
        paths["validation_figure"] = replay_figure(
            cal.validation, out / "validation.png", title=f"{cal.catheter.name}: calibrated, validation recording")
        columns += [("validation, uncalibrated", cal.validation_before), ("validation, calibrated", cal.validation)]
    lines = [f"# Calibration of {cal.catheter.name} ({cal.model})", "",
             f"Training recording: `{cal.train.recording.source}` ({cal.train.recording.rows} rows)."]
    if cal.validation is not None:
        lines.append(f"Validation recording (never used in the fit): `{cal.validation.recording.source}` "
                     f"({cal.validation.recording.rows} rows).")
    lines += ["", f"Catheter length {cal.catheter.length / MM:.1f} mm. Fit: {cal.fit.replays} replays, "
              f"{cal.fit.evaluations} residual evaluations, {cal.fit.seconds:.0f} s; {cal.fit.message}", "",
              "## Metrics", "", "| | " + " | ".join(name for name, _ in columns) + " |",
              "|---|" + "---|" * len(columns)]
    for key, label in _METRICS:
        lines.append(f"| {label} | " + " | ".join(_cell(r.metrics.get(key)) for _, r in columns) + " |")
    floors = cal.floors()
    latency = next(iter(floors.values()))["latency_s"]

    def mm(f):
        return "-" if f is None else f"{f:.2f} mm"

    lines += ["", "Half-loop floor of the data (half the measured loading/unloading gap at equal pulls in the "
              "single-wire phases, RMS; a model without history cannot get below it on those rows), with the "
              f"pulls as recorded / registered in time by the fitted latency ({latency:.3f} s): "
              + ", ".join(f"{name} {mm(f['recorded'])} / {mm(f['registered'])}" for name, f in floors.items())
              + ".", "", "## Parameters", "", "| parameter | value | std. error | unit |", "|---|---|---|---|"]
    for name, unit, value, err in zip(cal.fit.names, cal.fit.units, cal.fit.values, cal.fit.std_errors,
                                      strict=True):
        lines.append(f"| {name} | {value:.6g} | {err:.3g} | {unit or '-'} |")
    lines += ["", "Standard errors from the Jacobian at the solution (Gauss-Newton covariance).", ""]
    if cal.left_out:
        lines += ["Left out of the default fit: " + "; ".join(f"{g} ({why})" for g, why in cal.left_out) + ".", ""]
    if cal.fit.not_identifiable:
        lines += ["## Not identifiable from this recording", "",
                  "Pairs whose estimates are correlated above 0.95 in magnitude:", ""]
        lines += [f"- {a} and {b}: correlation {c:+.3f}" for a, b, c in cal.fit.not_identifiable]
    else:
        lines.append("No pair of parameters is correlated above 0.95.")
    lines += ["", "## Figures", "", "![training](train.png)", ""]
    if cal.validation is not None:
        lines += ["![validation](validation.png)", ""]
    write_text_atomic(paths["report"], "\n".join(lines) + "\n")
    return paths
