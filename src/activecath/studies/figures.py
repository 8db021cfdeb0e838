"""Figures of a comparison study (the paper's Figs. 8 and 9, and the pull/tension curves).

Every function returns a :class:`matplotlib.figure.Figure` built on the Agg canvas directly
(no pyplot, no global state, no display needed); :func:`figure_png` turns one into PNG bytes
so that :mod:`activecath.studies.report` can write it atomically. Lengths are drawn in mm, angles in
degrees. Only verified answers (``CaseResult.usable``) are drawn: a model without any
(unavailable, failed or flagged on every case) and every flagged case are named in a note on the
figure instead of being drawn as if they were good, or silently left out.

Every function takes a :class:`~activecath.studies.compare.Study` or a
:class:`~activecath.studies.compare.Comparison` of several designs. With one design the colour, line
style and marker all follow the model; with several, the colour follows the model and the
line style and tip marker the design, and the legend says which is which (:func:`series_style`).

matplotlib is the ``[report]`` extra; :func:`activecath.studies.report.render_report` checks for it first.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from numpy.typing import NDArray

from ..design.units import DEG, MM
from ..models import model_names
from .compare import CaseResult, Comparison, Study

__all__ = [
    "SHAPE_MODEL_PREFERENCE",
    "SeriesStyle",
    "deflection_figure",
    "figure_png",
    "model_color",
    "pull_figure",
    "series_style",
    "shapes_figure",
    "tension_figure",
]

#: Which model's shape the 3D figure shows by default: the paper's Fig. 8 is its multibody
#: (Adams) simulation, so the most physically complete model available comes first.
SHAPE_MODEL_PREFERENCE: tuple[str, ...] = (
    "multibody", "disk", "cosserat", "large_deflection", "constant_curvature",
)

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_LINESTYLES: tuple[Any, ...] = ("-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (3, 1, 1, 1, 1, 1)))


def model_color(name: str) -> str:
    """A fixed colour per registered model, the same in every figure."""
    names = model_names()
    index = names.index(name) if name in names else len(names) + abs(hash(name)) % 5
    return f"C{index % 10}"


def _model_index(name: str) -> int:
    names = model_names()
    return names.index(name) if name in names else 0


@dataclass(frozen=True, slots=True)
class SeriesStyle:
    """How one (design, model) series is drawn, and its legend label."""

    color: str
    linestyle: Any
    marker: str
    label: str


def series_style(comparison: Comparison, design: int, model: str) -> SeriesStyle:
    """The style of ``model`` in design number ``design`` of ``comparison``.

    One design: colour, line style and marker by model (the curves lie within a hair of one
    another, so each model differs in all three). Several: colour by model, line style and
    marker by design, label ``"model · design"``.
    """
    if comparison.single:
        k = _model_index(model)
        return SeriesStyle(model_color(model), _LINESTYLES[k % len(_LINESTYLES)], _MARKERS[k % len(_MARKERS)], model)
    return SeriesStyle(model_color(model), _LINESTYLES[design % len(_LINESTYLES)], _MARKERS[design % len(_MARKERS)],
                       f"{model} · {comparison.designs[design]}")


def _legend_handles(comparison: Comparison, models: Sequence[str]) -> list[Line2D]:
    """Several designs: one handle per model (its colour) and one per design (its line style
    and marker, in black), instead of one per pair."""
    handles = [Line2D([], [], color=model_color(m), lw=1.8, label=m) for m in models]
    for d, design in enumerate(comparison.designs):
        style = series_style(comparison, d, models[0] if models else "")
        handles.append(Line2D([], [], color="0.2", lw=1.4, ls=style.linestyle, marker=style.marker, mfc="none",
                              label=f"design {design}"))
    return handles


def figure_png(fig: Figure, *, dpi: int = 110) -> bytes:
    """PNG bytes of ``fig`` (rendered with Agg)."""
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def _with_results(study: Study) -> list[str]:
    return [m for m in study.model_names if any(r.usable for r in study.for_model(m))]


def _shown_anywhere(comparison: Comparison) -> list[str]:
    """Models with a verified result in at least one design, in the study's order."""
    return [m for m in comparison.model_names if any(m in _with_results(s) for s in comparison.studies)]


def _missing_note(comparison: Comparison) -> str:
    """Who is not drawn, and which flagged cases are left out (design named when several)."""
    parts = []
    for s in comparison.studies:
        shown = _with_results(s)
        where = "" if comparison.single else f"{s.design}: "
        missing = [m for m in s.model_names if m not in shown]
        if missing:
            parts.append(f"{where}no verified results: {', '.join(missing)}")
        flagged = [f"{c.model} {c.target_angle / DEG:.4g}°" for c in s.results
                   if c.model in shown and not c.usable and c.status != "unavailable"]
        if flagged:
            parts.append(f"{where}not drawn (flagged or failed): {', '.join(flagged)}")
    return "; ".join(parts) + " (see report.md)" if parts else ""


def _titled(fig: Figure, title: str, note: str, fontsize: float = 11, ax: Any = None) -> None:
    """``title`` with ``note`` wrapped under it to the figure's width (a long note of several
    designs would otherwise run off the figure), as the suptitle or ``ax``'s title."""
    width = max(40, int(fig.get_figwidth() * 130 / fontsize))
    text = "\n".join([title] + _wrap(note, width)) if note else title
    if ax is None:
        fig.suptitle(text, fontsize=fontsize)
    else:
        ax.set_title(text, fontsize=fontsize)


def _designs_title(comparison: Comparison) -> str:
    """``liu2020`` or ``designs liu2020 vs variant``."""
    return comparison.designs[0] if comparison.single else "designs " + " vs ".join(comparison.designs)


def _plane_coordinates(points: NDArray[np.float64], direction: float) -> tuple[NDArray, NDArray]:
    """In-plane (toward the wire) and axial coordinates of base-frame points, mm."""
    d = np.array([math.cos(direction), math.sin(direction), 0.0])
    return points @ d / MM, points[:, 2] / MM


def _grid(count: int) -> tuple[int, int]:
    cols = min(3, max(count, 1))
    return math.ceil(count / cols), cols


def _angle_label(angle: float) -> str:
    return f"{angle / DEG:.4g}°"


def _series(comparison: Comparison):
    """(design index, study, model, style) of every drawn series: verified results only."""
    for d, s in enumerate(comparison.studies):
        for name in _with_results(s):
            yield d, s, name, series_style(comparison, d, name)


def deflection_figure(found: Study | Comparison, reference: str | None = None) -> Figure:
    """Fig. 9 style: every model's backbone in the bending plane, one panel per angle.

    The horizontal axis is the distance toward the pulled wire, the vertical the base axis;
    both in mm with equal scales. Because the curves lie within a fraction of a millimetre of
    one another, a bottom panel shows, at the largest angle, each model's distance from the
    ``reference`` model (default ``constant_curvature`` when present) along the arc length
    (with several designs: from the same design's reference). Only verified results are
    drawn; the figure's note names the flagged ones left out.
    """
    comparison = Comparison.of(found)
    n_angles = len(comparison.angles)
    rows, cols = _grid(n_angles)
    fig = Figure(figsize=(4.0 * cols, 4.4 * rows + 2.8), layout="constrained")
    grid = fig.add_gridspec(rows + 1, cols, height_ratios=[1.0] * rows + [0.55])
    (u_lo, u_hi), (z_lo, z_hi) = _plane_limits(comparison)
    first = None
    labelled: set[str] = set()
    for k in range(n_angles):
        ax = fig.add_subplot(grid[k // cols, k % cols], sharex=first, sharey=first)
        first = first or ax
        for _, study, name, style in _series(comparison):
            case = study.result(name, k)
            if not case.usable:
                continue
            u, z = _plane_coordinates(case.shape.positions, _wire_direction(study))
            ax.plot(u, z, color=style.color, lw=1.5, ls=style.linestyle,
                    label=None if style.label in labelled else style.label)
            labelled.add(style.label)
            ax.plot(u[-1:], z[-1:], marker=style.marker, color=style.color, ms=5, mfc="none")
        ax.set_title(f"target {_angle_label(comparison.angles[k])}")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.set_xlim(u_lo, u_hi)
        ax.set_ylim(z_lo, z_hi)
        if k % cols == 0:
            ax.set_ylabel("along the base axis (mm)")
        ax.set_xlabel("toward the pulled wire (mm)")
    panels = list(fig.axes)
    _deviation_panel(fig.add_subplot(grid[rows, :]), comparison, reference)
    shown = _shown_anywhere(comparison)
    if shown:  # the models' curves only (the distance panel has its own legend)
        handles = ([h for ax in panels for h in ax.get_legend_handles_labels()[0]] if comparison.single
                   else _legend_handles(comparison, shown))
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), frameon=False)
    _titled(fig, f"Backbone curves, {_designs_title(comparison)}, wire {comparison.wire + 1} pulled",
            _missing_note(comparison))
    return fig


def _wire_direction(study: Study) -> float:
    return float(study.catheter.wire_angles[study.wire])


def _plane_limits(comparison: Comparison) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits (mm) that hold every drawn curve at every angle, tip included, with a margin
    of 5 % of the longest catheter; never smaller than the straight catheters' box."""
    length = max(s.catheter.length for s in comparison.studies) / MM
    u_all = [0.0, 0.0]
    z_all = [0.0, length]
    for _, study, name, _ in _series(comparison):
        for case in study.for_model(name):
            if case.usable:
                u, z = _plane_coordinates(case.shape.positions, _wire_direction(study))
                u_all += [float(u.min()), float(u.max())]
                z_all += [float(z.min()), float(z.max())]
    margin = 0.05 * length
    return (min(u_all) - margin, max(u_all) + margin), (min(z_all) - margin, max(z_all) + margin)


def _deviation_panel(ax: Any, comparison: Comparison, reference: str | None) -> None:
    """Distance of each model's backbone from the reference's (of the same design) at equal arc
    length, largest angle."""
    k = int(np.argmax(comparison.angles)) if len(comparison.angles) else 0
    shown = _shown_anywhere(comparison)
    ref = reference if reference is not None else (
        "constant_curvature" if "constant_curvature" in shown else (shown[0] if shown else None))
    drawn = False
    for d, study in enumerate(comparison.studies):
        ref_case = study.result(ref, k) if ref is not None and ref in study.model_names else None
        if ref_case is None or not ref_case.usable:
            continue
        if not drawn:
            # The reference is at distance 0 from itself: draw that line on top, thick, so that it
            # is seen even where another model lies within a hair of it.
            ax.axhline(0.0, color=model_color(ref), lw=2.4, ls="-", zorder=3, label=f"{ref} (reference, 0)")
            drawn = True
        s_ref = ref_case.shape.s
        p_ref = ref_case.shape.positions
        for name in _with_results(study):
            case = study.result(name, k)
            if name == ref or not case.usable:
                continue
            style = series_style(comparison, d, name)
            s = case.shape.s
            grid = s[(s >= s_ref[0]) & (s <= s_ref[-1])]
            ours = case.shape.positions[np.searchsorted(s, grid)]
            theirs = np.column_stack([np.interp(grid, s_ref, p_ref[:, j]) for j in range(3)])
            ax.plot(grid / MM, np.linalg.norm(ours - theirs, axis=1) / MM, color=style.color,
                    ls=style.linestyle, lw=1.4, label=None if comparison.single else style.label)
    if not drawn:
        ax.text(0.5, 0.5, "no verified reference result", transform=ax.transAxes, ha="center")
        ax.set_axis_off()
        return
    ax.set_xlabel("arc length s (mm)")
    ax.set_ylabel("distance (mm)")
    ax.legend(fontsize=7, frameon=False, loc="upper left", ncols=1 if comparison.single else 2)
    of = "" if comparison.single else " of the same design"
    ax.set_title(f"distance from `{ref}`{of} at equal arc length, target {_angle_label(comparison.angles[k])}",
                 fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.6)


def _circle(center: NDArray, rotation: NDArray, radius: float, n: int = 48) -> NDArray:
    t = np.linspace(0.0, 2.0 * math.pi, n)
    local = np.column_stack([radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)])
    return center + local @ rotation.T


def shape_model(study: Study, model: str | None = None) -> str | None:
    """The model whose shapes :func:`shapes_figure` draws: ``model`` or the preferred one."""
    shown = _with_results(study)
    if model is not None:
        if model not in study.model_names:
            raise ValueError(f"model {model!r} is not in this study ({', '.join(study.model_names)})")
        return model
    for name in SHAPE_MODEL_PREFERENCE:
        if name in shown:
            return name
    return shown[0] if shown else None


def shapes_figure(found: Study | Comparison, model: str | None = None) -> Figure:
    """Fig. 8 style: a 3D view of the catheter (backbone, disks, wires) at each angle; with
    several designs, one row per design.

    Parameters
    ----------
    model : str, optional
        Whose shapes to draw; default, per design, the first of
        :data:`SHAPE_MODEL_PREFERENCE` with results (the paper's Fig. 8 is its multibody
        simulation).
    """
    comparison = Comparison.of(found)
    n_angles = len(comparison.angles)
    if comparison.single:
        study = comparison.studies[0]
        name = shape_model(study, model)
        rows, cols = _grid(n_angles)
        fig = Figure(figsize=(3.6 * cols, 3.9 * rows + 0.5), layout="constrained")
        for k in range(n_angles):
            ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
            _draw_shape(ax, study, name, k, _angle_label(study.angles[k]))
        who = name if name is not None else "no model with results"
        fig.suptitle(f"Catheter shapes ({who}), {study.catheter.name}; pulled wire in gold", fontsize=11)
        return fig
    rows, cols = len(comparison.studies), n_angles
    fig = Figure(figsize=(3.0 * cols, 3.3 * rows + 0.5), layout="constrained")
    for d, study in enumerate(comparison.studies):
        name = shape_model(study, model)
        for k in range(n_angles):
            ax = fig.add_subplot(rows, cols, d * cols + k + 1, projection="3d")
            who = name if name is not None else "no model with results"
            _draw_shape(ax, study, name, k, f"{study.design} ({who}), {_angle_label(study.angles[k])}")
    fig.suptitle(f"Catheter shapes, {_designs_title(comparison)} (one row per design); pulled wire in gold",
                 fontsize=11)
    return fig


def _draw_shape(ax: Any, study: Study, name: str | None, k: int, title: str) -> None:
    """One 3D panel: backbone, disks and wires of ``name``'s shape at ``angles[k]``."""
    cat = study.catheter
    disk_radius = np.array([cat.sections[j].disk_diameter / 2 for j in cat.disk_sections]) / MM
    direction = _wire_direction(study)
    half = 0.5 * max(cat.length / MM, 2.2 * float(disk_radius.max()))
    case: CaseResult | None = study.result(name, k) if name is not None else None
    ax.set_title(title, fontsize=10 if len(title) < 12 else 8)
    if case is None or not case.usable:
        reason = "no result" if case is None else f"{case.status}: {case.reason}"
        ax.text2D(0.05, 0.5, "\n".join(_wrap(reason, 36)[:4]), transform=ax.transAxes, fontsize=7)
    else:
        shape = case.shape
        p = shape.positions / MM
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color="0.15", lw=2.0)
        for j, (c, R) in enumerate(zip(shape.disk_positions / MM, shape.disk_rotations, strict=True)):
            ring = _circle(c, R, float(disk_radius[j]))
            ax.add_collection3d(Poly3DCollection([ring], facecolor="tab:blue", alpha=0.25, edgecolor="none"))
            ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="tab:blue", lw=1.2)
        for i, path in enumerate(shape.wire_paths):
            w = path / MM
            pulled = i == study.wire
            ax.plot(w[:, 0], w[:, 1], w[:, 2], color="gold" if pulled else "0.55", lw=1.6 if pulled else 0.8)
    center = np.array([0.35 * half * math.cos(direction), 0.35 * half * math.sin(direction), half])
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    # Look perpendicular to the bending plane so that the bend is seen edge-on.
    ax.view_init(elev=18.0, azim=direction / DEG - 90.0)
    ax.tick_params(labelsize=6)
    ax.set_xlabel("x (mm)", fontsize=7)
    ax.set_ylabel("y (mm)", fontsize=7)
    ax.set_zlabel("z (mm)", fontsize=7)


def _wrap(text: str, width: int) -> list[str]:
    words, lines, line = text.split(), [], ""
    for word in words:
        if len(line) + len(word) + 1 > width and line:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    return lines + ([line] if line else [])


def _angle_series(study: Study, name: str, quantity: str, scale: float) -> tuple[NDArray, NDArray]:
    cases = study.for_model(name)
    x = np.array([c.target_angle / DEG for c in cases])
    y = np.array([getattr(c, quantity) / scale if c.usable else np.nan for c in cases])
    order = np.argsort(x)
    return x[order], y[order]


def _series_legend(ax: Any, comparison: Comparison, extra: Sequence[Any] = ()) -> None:
    """One design: the labelled lines. Several: models by colour, designs by line style, and
    the ``extra`` handles (paper points, beam laws)."""
    shown = _shown_anywhere(comparison)
    if comparison.single:
        if shown or extra:
            ax.legend(fontsize=8, frameon=False)
        return
    ax.legend(handles=_legend_handles(comparison, shown) + list(extra), fontsize=7, frameon=False)


def pull_figure(found: Study | Comparison,
                paper: Sequence[tuple[str, Sequence[float], Sequence[float]]] = ()) -> Figure:
    """Wire shortening inside the catheter and pull at the puller versus tip angle.

    Parameters
    ----------
    paper : sequence of (label, angles_deg, values_mm)
        Printed reference points to draw beside the models (e.g. the paper's Table II).
    """
    comparison = Comparison.of(found)
    fig = Figure(figsize=(10.0, 4.4), layout="constrained")
    left, right = fig.subplots(1, 2)
    for _, study, name, style in _series(comparison):
        for ax, quantity in ((left, "wire_shortening"), (right, "wire_pull")):
            x, y = _angle_series(study, name, quantity, MM)
            ax.plot(x, y, marker=style.marker, color=style.color, ls=style.linestyle, lw=1.4, ms=4,
                    label=style.label if ax is left else None)
    points = [left.plot(angles, values, ls="none", marker="x+1"[j % 3], color="k", ms=7, mew=1.3,
                        label=f"paper: {label}")[0]
              for j, (label, angles, values) in enumerate(paper)]
    left.set_title("wire shortening inside the catheter\n(the paper's Table II; no stretch)", fontsize=10)
    right.set_title("pull at the puller\n(includes the wire's stretch)", fontsize=10)
    for ax in (left, right):
        ax.set_xlabel("tip bending angle (deg)")
        ax.set_ylabel("mm")
        ax.grid(True, lw=0.4, alpha=0.6)
    _series_legend(left, comparison, points)
    _titled(fig, f"Wire {comparison.wire + 1}, {_designs_title(comparison)}", _missing_note(comparison))
    return fig


def tension_figure(found: Study | Comparison) -> Figure:
    """Wire tension versus tip angle, with each design's linear beam law for reference."""
    comparison = Comparison.of(found)
    fig = Figure(figsize=(6.0, 4.4), layout="constrained")
    ax = fig.subplots()
    for _, study, name, style in _series(comparison):
        x, y = _angle_series(study, name, "wire_tension", 1.0)
        ax.plot(x, y, marker=style.marker, color=style.color, ls=style.linestyle, lw=1.4, ms=4, label=style.label)
    top = float(np.max(comparison.angles)) / DEG if len(comparison.angles) else 0.0
    grid = np.linspace(0.0, top, 50)
    beams = []
    for d, study in enumerate(comparison.studies):
        per_degree = float(study.catheter.tension_per_degree[study.wire])
        ls = ":" if comparison.single else series_style(comparison, d, "").linestyle
        of = "" if comparison.single else f" ({study.design})"
        beams += ax.plot(grid, grid * per_degree, color="k", lw=0.8, ls=ls,
                         label=f"linear beam law{of}, {per_degree:.3f} N/deg")
    ax.set_xlabel("tip bending angle (deg)")
    ax.set_ylabel("wire tension (N)")
    ax.grid(True, lw=0.4, alpha=0.6)
    _series_legend(ax, comparison, beams)
    _titled(fig, f"Wire {comparison.wire + 1} tension, {_designs_title(comparison)}", _missing_note(comparison),
            fontsize=10, ax=ax)
    return fig
