"""Fit a design to a recording: bounded nonlinear least squares on the replayed marker positions.

Parameters (names as in ``--fit`` and in the JSON; edge units)
--------------------------------------------------------------
Fitted by default (``DEFAULT_FIT``):

- ``registration``: the tracker's rotation vector (``tracker_rotation_{x,y,z}_deg``) and origin
  (``tracker_translation_{x,y,z}_mm``);
- ``marker_offset``: ``marker_offset_mm``, the marker's distance beyond the tip along its tangent;
- ``latency``: ``tracker_latency_s``, the temporal registration (a row measured at ``t`` responds
  to the recorded pulls at ``t + latency``; bounded to +-1 s; only for a recording with
  ``time_s``);
- ``zero_offset``: every pulled wire's ``zero_offset_<k>_mm``;
- ``compliance``: ``series_compliance_section_<s>_mm_per_n``, the series compliance of the wires
  that end in section s;
- ``friction``: ``friction_coefficient``, one for every wire;
- ``wire_angles``: ``wire_angle_section_<s>_deg``, a rotation of section s's wires about the
  backbone (with ``registration``, the first section's is the tracker's rotation and is left
  out: sections 2.. turn against section 1). A default since it lowered the error on held-out
  rows of the v6 train file (docs/calibration.md).

On request: ``modulus`` (``youngs_modulus_gpa`` of the backbone),
``lengths`` (``section_length_<s>_mm``, each section's backbone length; disks keep their count)
``wire_compliance`` (``series_compliance_<k>_mm_per_n``, each wire's own, in place of
``compliance``'s one per section) and ``disk_thickness`` (``disk_thickness_section_<s>_mm``, the
rigid length of each of section s's disks: what of the section does not bend), ``torsion``
(``shear_modulus_gpa`` of the backbone: its torsional stiffness G J against the bending E I),
``gravity`` (``backbone_density_kg_m3``, an effective density: every mass of the robot spread
along its backbone, bounded by :data:`DENSITY_BOUNDS`; with the design's ``[tracker]
gravity_m_per_s2`` or, without it, standard gravity along the tracker's -z) and
``gravity_direction`` (``gravity_tilt_x_deg``, ``gravity_tilt_y_deg``: the tracker-frame gravity
is ``|g| R_x(a) R_y(b) (0, 0, -1)``, within +-90 deg). ``latency`` asked of a recording without
``time_s`` is an error; the default groups leave it out there (:func:`default_fit`).

Method
------
The residual is the vector of marker errors (predicted minus measured, mm) of every row with a
measured tip. ``scipy.optimize.least_squares`` (trust-region reflective, bounds) minimises it;
its Jacobian is by forward differences, where the registration and marker columns reuse the
replay of the unchanged mechanics (they only move the predicted markers), so a Jacobian costs
one replay per mechanical parameter. The registration starts from the Kabsch fit of the
starting design's replay to the measurements (``scipy.spatial.transform.Rotation.align_vectors``).
The latency starts where the measured single-wire loops close best (:func:`loop_latency`, from
the data alone). With friction or gravity and other groups the fit runs in two stages: first every group but
friction and gravity (the design's friction and gravity held, or gravity at the light
:data:`DENSITY_START`: a smooth, history-free problem that finds the latency, registration and
compliances), then every group from there (``max_evaluations`` each). Started far from the
latency, the one-stage fit lands in a local minimum of friction's stick/slip (a latency makes
the tip lead the recorded pulls, friction makes it lag them).
Standard errors: ``sqrt(diag(s^2 (J^T J)^-1))`` with ``s^2 = |r|^2 / (m - n)`` at the solution
(Gauss-Newton covariance); pairs whose correlation exceeds 0.95 in magnitude are flagged as not
identifiable from this recording.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter, Tracker, replace
from ...design.units import DEG, GPA, MM
from .recording import Recording, RecordingError

__all__ = [
    "DEFAULT_FIT", "OPTIONAL_FIT", "Fit", "Parameter", "default_fit", "fit_parameters", "left_out", "parameters_for"]

DEFAULT_FIT = ("registration", "marker_offset", "latency", "zero_offset", "compliance", "friction", "wire_angles")
OPTIONAL_FIT = ("modulus", "lengths", "wire_compliance", "disk_thickness", "gravity",
                "gravity_direction", "torsion")

#: The fitted latency stays within +- this, s (a servo-to-tracker lag of a second would be a
#: broken set-up, not a registration).
LATENCY_BOUND = 1.0

#: Correlations above this (in magnitude) mark a pair as not identifiable.
CORRELATED = 0.95


@dataclass(frozen=True, slots=True)
class Parameter:
    """One fitted parameter: its name, unit, bounds (edge units), how to read and set it."""

    name: str
    unit: str
    lower: float
    upper: float
    get: Callable[[Catheter], float] = field(repr=False)
    set: Callable[[Catheter, float], Catheter] = field(repr=False)
    mechanical: bool = True
    #: where the fit starts when the design holds exactly 0 (a bound the fit could not leave
    #: by a forward difference of a non-smooth stick/slip replay)
    start_if_zero: float = 0.0


def _tracker(cat: Catheter) -> Tracker:
    return cat.tracker if cat.tracker is not None else Tracker()


def _rotvec(cat: Catheter) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(_tracker(cat).rotation).as_rotvec()


def _set_rotvec(cat: Catheter, axis: int, deg: float) -> Catheter:
    from scipy.spatial.transform import Rotation

    v = _rotvec(cat)
    v[axis] = deg * DEG
    return replace(cat, tracker=replace(_tracker(cat), rotation=Rotation.from_rotvec(v).as_matrix()))


def _set_translation(cat: Catheter, axis: int, mm: float) -> Catheter:
    t = _tracker(cat).translation.copy()
    t[axis] = mm * MM
    return replace(cat, tracker=replace(_tracker(cat), translation=t))


#: Bounds of the fitted effective backbone density, kg/m^3: every mass of the robot (backbone,
#: disks, wires) spread along its backbone. 4e5 kg/m^3 on the FTDCR v6's 1 mm backbone is
#: 0.31 kg/m, 70 g over 222 mm: more than the 50 g its source gives the whole robot
#: (opencr-mujoco configs/generation/ftdcr_v6_sysid.json l. 15, "mass": 0.05).
DENSITY_BOUNDS = (1.0, 4.0e5)
#: Where the density starts when the design has none, kg/m^3: a light robot (gravity a small
#: perturbation of the history-free fit that comes first). The source's 37,708 kg/m^3
#: (ftdcr_v6_sysid.json l. 19) at its 10 GPa puts the upright rod near buckling under its own
#: weight (Greenhill: w L^3 = 7.84 EI at w = 0.35 N/m, the source's is 0.29 N/m): replays from
#: there fail before the compliances are fitted.
DENSITY_START = 2000.0


def _gravity(cat: Catheter) -> NDArray[np.float64]:
    """The tracker-frame gravity of ``cat``; standard gravity along the tracker's -z if unset."""
    from ...design.units import G_STANDARD

    g = _tracker(cat).gravity
    return np.array([0.0, 0.0, -G_STANDARD]) if g is None else g


def _tilts(g: NDArray[np.float64]) -> tuple[float, float]:
    """(about x, about y), rad: ``g / |g| = R_x(a) R_y(b) (0, 0, -1)``."""
    u = g / np.linalg.norm(g)
    return math.atan2(u[1], -u[2]), -math.asin(float(np.clip(u[0], -1.0, 1.0)))


def _set_tilt(cat: Catheter, axis: int, deg: float) -> Catheter:
    from scipy.spatial.transform import Rotation

    g = _gravity(cat)
    t = list(_tilts(g))
    t[axis] = deg * DEG
    down = Rotation.from_euler("XY", t).apply([0.0, 0.0, -1.0])  # intrinsic x then y: R_x R_y
    return replace(cat, tracker=replace(_tracker(cat), gravity=np.linalg.norm(g) * down))


def _set_density(cat: Catheter, value: float) -> Catheter:
    """Backbone density (kg/m^3) and, where the design has none, gravity along the tracker's -z."""
    bb = cat.backbone
    cat = replace(cat, backbone=replace(bb, material=replace(bb.material, density=value)))
    return replace(cat, tracker=replace(_tracker(cat), gravity=_gravity(cat)))


def _set_wire(cat: Catheter, wires, **change) -> Catheter:
    return replace(cat, wires=tuple(replace(w, **change) if i in wires else w for i, w in enumerate(cat.wires)))


def default_fit(recording: Recording) -> tuple[str, ...]:
    """``DEFAULT_FIT`` for this recording: without ``time_s`` there is no latency to fit."""
    left = {group for group, _ in left_out(recording, None)}
    return tuple(g for g in DEFAULT_FIT if g not in left)


def left_out(recording: Recording, fit: tuple[str, ...] | None) -> tuple[tuple[str, str], ...]:
    """The default groups that this recording cannot serve, each with why: ``(group, reason)``
    (only when ``fit`` is None, the default; a group asked for by name is an error instead).
    The report and the JSON name them, so that nothing is left out unannounced."""
    if fit is None and recording.time is None:
        return (("latency", f"{recording.source} has no time_s column"),)
    return ()


def parameters_for(cat: Catheter, recording: Recording, fit: tuple[str, ...] | None = None) -> list[Parameter]:
    """The parameters that ``fit`` (group names, module docstring; None = :func:`default_fit`)
    means for this design and recording (zero offsets only for the wires the recording pulls).

    Raises
    ------
    RecordingError
        An unknown group; ``latency`` asked of a recording without ``time_s``; ``gravity_direction``
        without ``gravity`` on a design without density.
    """
    fit = default_fit(recording) if fit is None else tuple(fit)
    unknown = [g for g in fit if g not in DEFAULT_FIT + OPTIONAL_FIT]
    if unknown:
        raise RecordingError(f"--fit {unknown[0]!r}: unknown parameter group (allowed: "
                             f"{', '.join(DEFAULT_FIT + OPTIONAL_FIT)})")
    if "latency" in fit and recording.time is None:
        raise RecordingError(f"--fit latency: {recording.source} has no time_s column, so there is no latency to "
                             f"fit (add time_s or leave latency out of --fit)")
    if "gravity_direction" in fit and "gravity" not in fit and cat.backbone.material.density is None:
        raise RecordingError("--fit gravity_direction: the design has no backbone density_kg_m3 for gravity to act "
                             "on (add it, or fit gravity too)")
    out: list[Parameter] = []
    if "registration" in fit:
        for a, axis in enumerate("xyz"):
            out.append(Parameter(f"tracker_rotation_{axis}_deg", "deg", -360.0, 360.0,
                                 lambda c, a=a: float(_rotvec(c)[a] / DEG),
                                 lambda c, v, a=a: _set_rotvec(c, a, v), mechanical=False))
        for a, axis in enumerate("xyz"):
            out.append(Parameter(f"tracker_translation_{axis}_mm", "mm", -1e4, 1e4,
                                 lambda c, a=a: float(_tracker(c).translation[a] / MM),
                                 lambda c, v, a=a: _set_translation(c, a, v), mechanical=False))
    if "marker_offset" in fit:
        out.append(Parameter("marker_offset_mm", "mm", -50.0, 100.0, lambda c: _tracker(c).marker_offset / MM,
                             lambda c, v: replace(c, tracker=replace(_tracker(c), marker_offset=v * MM)),
                             mechanical=False))
    if "latency" in fit:
        out.append(Parameter("tracker_latency_s", "s", -LATENCY_BOUND, LATENCY_BOUND,
                             lambda c: _tracker(c).latency,
                             lambda c, v: replace(c, tracker=replace(_tracker(c), latency=v))))
    if "zero_offset" in fit:
        pulled = np.flatnonzero(np.all(np.isfinite(recording.pulls), axis=0))
        for i in pulled:
            out.append(Parameter(f"zero_offset_{i + 1}_mm", "mm", -50.0, 50.0,
                                 lambda c, i=i: c.wires[i].zero_offset / MM,
                                 lambda c, v, i=i: _set_wire(c, {i}, zero_offset=v * MM)))
    if "compliance" in fit and "wire_compliance" not in fit:
        for s in range(len(cat.sections)):
            wires = set(np.flatnonzero(cat.wire_sections == s).tolist())
            if not wires:
                continue
            first = min(wires)
            out.append(Parameter(f"series_compliance_section_{s + 1}_mm_per_n", "mm/N", 0.0, 50.0,
                                 lambda c, first=first: c.wires[first].series_compliance / MM,
                                 lambda c, v, wires=wires: _set_wire(c, wires, series_compliance=v * MM)))
    if "wire_compliance" in fit:
        for i in range(cat.wire_count):
            out.append(Parameter(f"series_compliance_{i + 1}_mm_per_n", "mm/N", 0.0, 50.0,
                                 lambda c, i=i: c.wires[i].series_compliance / MM,
                                 lambda c, v, i=i: _set_wire(c, {i}, series_compliance=v * MM)))
    if "friction" in fit:
        every = set(range(cat.wire_count))
        out.append(Parameter("friction_coefficient", "", 0.0, 1.0, lambda c: c.wires[0].friction_coefficient,
                             lambda c, v: _set_wire(c, every, friction_coefficient=v), start_if_zero=0.05))
    if "modulus" in fit:
        out.append(Parameter("youngs_modulus_gpa", "GPa", 0.1, 1000.0,
                             lambda c: c.backbone.material.youngs_modulus / GPA,
                             lambda c, v: replace(c, backbone=replace(
                                 c.backbone, material=replace(c.backbone.material, youngs_modulus=v * GPA)))))
    if "wire_angles" in fit:
        base = cat.wire_angles
        # with the registration fitted, a rotation of every wire is the tracker's rotation about
        # the backbone: the first section with wires is the reference, the others turn against it
        sections = [s for s in range(len(cat.sections)) if np.any(cat.wire_sections == s)]
        for s in sections[1:] if "registration" in fit else sections:
            wires = np.flatnonzero(cat.wire_sections == s)
            first = int(wires[0])

            def set_angle(c, v, wires=wires):
                return replace(c, wires=tuple(replace(w, angle=base[i] + v * DEG) if i in wires else w
                                              for i, w in enumerate(c.wires)))

            out.append(Parameter(f"wire_angle_section_{s + 1}_deg", "deg", -60.0, 60.0,
                                 lambda c, first=first: (c.wires[first].angle - base[first]) / DEG, set_angle))
    if "lengths" in fit:
        for s, section in enumerate(cat.sections):
            lo = section.disk_count * section.disk_thickness / MM if section.disk_thickness else 0.0
            out.append(Parameter(f"section_length_{s + 1}_mm", "mm", max(0.5 * section.length / MM, lo + 1.0),
                                 2.0 * section.length / MM, lambda c, s=s: c.sections[s].length / MM,
                                 lambda c, v, s=s: replace(c, sections=tuple(
                                     replace(q, length=v * MM) if j == s else q for j, q in enumerate(c.sections)))))
    if "disk_thickness" in fit:
        for s, section in enumerate(cat.sections):
            # at most 80 % of the section rigid (the disks must leave gaps to bend in)
            top = 0.8 * section.length / (section.disk_count + (1 if s == 0 else 0)) / MM
            out.append(Parameter(f"disk_thickness_section_{s + 1}_mm", "mm", 0.0, top,
                                 lambda c, s=s: c.sections[s].disk_thickness / MM,
                                 lambda c, v, s=s: replace(c, sections=tuple(
                                     replace(q, disk_thickness=v * MM) if j == s else q
                                     for j, q in enumerate(c.sections))), start_if_zero=0.5))
    if "torsion" in fit:
        # G sets the torsional stiffness G J (and shear G A) against the bending E I: twist from
        # the wires of a distal section, offset in angle, running through a bent proximal one
        out.append(Parameter("shear_modulus_gpa", "GPa", 0.01, 1000.0,
                             lambda c: c.backbone.material.shear / GPA,
                             lambda c, v: replace(c, backbone=replace(
                                 c.backbone, material=replace(c.backbone.material, shear_modulus=v * GPA)))))
    if "gravity" in fit:
        out.append(Parameter("backbone_density_kg_m3", "kg/m^3", *DENSITY_BOUNDS,
                             lambda c: c.backbone.material.density or DENSITY_START, _set_density))
    if "gravity_direction" in fit:
        for a, axis in enumerate("xy"):
            out.append(Parameter(f"gravity_tilt_{axis}_deg", "deg", -90.0, 90.0,
                                 lambda c, a=a: _tilts(_gravity(c))[a] / DEG,
                                 lambda c, v, a=a: _set_tilt(c, a, v)))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Fit:
    """The outcome of :func:`fit_parameters`."""

    catheter: Catheter
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: NDArray[np.float64]
    std_errors: NDArray[np.float64]
    correlation: NDArray[np.float64]
    not_identifiable: tuple[tuple[str, str, float], ...]
    cost_mm2: float
    evaluations: int
    replays: int
    seconds: float
    message: str


def _apply(cat: Catheter, params: list[Parameter], x: NDArray[np.float64]) -> Catheter:
    for p, v in zip(params, x, strict=True):
        cat = p.set(cat, float(v))
    return cat


def _kabsch(cat: Catheter, tips: NDArray[np.float64], rotations, measured) -> Catheter:
    """The tracker registration that best maps the markers of ``cat`` onto ``measured``."""
    from scipy.spatial.transform import Rotation

    tr = _tracker(cat)
    marker = tips + tr.marker_offset * rotations[:, :, 2]
    ok = np.all(np.isfinite(marker), axis=1) & np.all(np.isfinite(measured), axis=1)
    a, b = marker[ok], measured[ok]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    rot, _ = Rotation.align_vectors(b - cb, a - ca)
    R = rot.as_matrix()
    return replace(cat, tracker=replace(tr, rotation=R, translation=cb - R @ ca))


def fit_parameters(cat: Catheter, recording: Recording, replay_tips: Callable[[Catheter], tuple], *,
                   fit: tuple[str, ...] | None = None, progress: bool = False, max_evaluations: int = 60) -> Fit:
    """Fit ``fit``'s parameters of ``cat`` to ``recording`` (module docstring).

    ``replay_tips(catheter)`` replays the recording and returns the tip positions (n, 3) and
    rotations (n, 3, 3) in the base frame (NaN where a row failed). ``fit`` None is
    :func:`default_fit`.
    """
    from tqdm import tqdm

    if recording.tips is None:
        raise RecordingError(f"{recording.source}: no measured tips (tip_x_mm, tip_y_mm, tip_z_mm): "
                             f"calibration needs them")
    fit = default_fit(recording) if fit is None else tuple(fit)
    if "gravity" in fit:
        # gravity acts from the first replay (the Kabsch start included)
        cat = _set_density(cat, cat.backbone.material.density or DENSITY_START)
    params = parameters_for(cat, recording, fit)
    measured = recording.tips
    m = 3 * int(np.sum(np.all(np.isfinite(measured), axis=1)))
    if m <= len(params):
        raise RecordingError(f"{recording.source}: {recording.rows} rows give {m} measured coordinates, fewer "
                             f"than needed for {len(params)} parameters (more than {len(params) // 3 + 1} rows)")
    start = time.perf_counter()
    counts = {"replays": 0, "evaluations": 0}
    bar = tqdm(desc="calibrate", unit="replay", disable=not progress, leave=False)
    stages = [params]
    late = ("friction", "backbone_density", "gravity_tilt")
    if any(p.name.startswith(late) for p in params) and any(not p.name.startswith(late) for p in params):
        # history-free first (the design's friction held), then everything from there: started
        # far from the latency, friction's stick/slip lands in a local minimum (a latency leads
        # the pulls, friction lags them; tests/calibration/test_fit.py), while the smooth
        # history-free problem finds the latency, registration and compliances on its own
        # (gravity likewise: the design's or the light start's held first)
        stages.insert(0, [p for p in params if not p.name.startswith(late)])
    kabsch = "registration" in fit
    if any(p.name == "tracker_latency_s" for p in params) and _tracker(cat).latency == 0.0:
        cat = replace(cat, tracker=replace(_tracker(cat), latency=loop_latency(recording)))
    for stage in stages:
        cat, sol = _least_squares(cat, stage, recording, replay_tips, counts, bar, kabsch=kabsch,
                                  max_evaluations=max_evaluations)
        kabsch = False
    bar.close()
    J = sol.jac
    dof = max(len(sol.fun) - len(params), 1)
    s2 = float(sol.fun @ sol.fun) / dof
    cov = np.linalg.pinv(J.T @ J) * s2
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    corr = np.nan_to_num(corr)
    flagged = tuple((params[i].name, params[j].name, float(corr[i, j])) for i in range(len(params))
                    for j in range(i + 1, len(params)) if abs(corr[i, j]) > CORRELATED)
    return Fit(catheter=cat, names=tuple(p.name for p in params), units=tuple(p.unit for p in params),
               values=sol.x.copy(), std_errors=std, correlation=corr, not_identifiable=flagged,
               cost_mm2=float(2 * sol.cost), evaluations=counts["evaluations"], replays=counts["replays"],
               seconds=time.perf_counter() - start, message=str(sol.message))


def loop_latency(recording: Recording, step: float = 0.01) -> float:
    """The latency (s, on a ``step`` grid within +-LATENCY_BOUND / 2) that best closes the
    recording's measured single-wire loops (the smallest half-loop floor,
    :func:`.loops.half_loop_floor`), the fit's start; 0 without such loops or ``time_s``.
    A model-free estimate: friction opens loops of its own, so the fit moves on from it."""
    from .loops import half_loop_floor

    if recording.time is None or recording.tips is None or half_loop_floor(recording) is None:
        return 0.0
    grid = np.round(np.arange(-0.5 * LATENCY_BOUND, 0.5 * LATENCY_BOUND + 0.5 * step, step), 9)
    floors = [half_loop_floor(recording, float(L)) for L in grid]
    return float(grid[int(np.nanargmin(np.array(floors, dtype=float)))])


def _least_squares(cat: Catheter, params: list[Parameter], recording: Recording, replay_tips, counts, bar, *,
                   kabsch: bool, max_evaluations: int):
    """One bounded least-squares fit of ``params`` from ``cat``: (the fitted catheter, the
    scipy solution); ``kabsch`` starts the registration from the Kabsch fit."""
    from scipy.optimize import least_squares

    measured = recording.tips
    cache: dict[bytes, tuple] = {}
    mech = np.array([p.mechanical for p in params])

    def tips_for(x):
        key = np.ascontiguousarray(x[mech]).tobytes()
        hit = cache.get(key)
        if hit is None:
            hit = replay_tips(_apply(cat, params, x))
            counts["replays"] += 1
            bar.update()
            if len(cache) > 64:
                cache.clear()
            cache[key] = hit
        return hit

    if kabsch:
        x_start = np.array([p.get(cat) for p in params])
        p0, R0 = tips_for(x_start)
        cat = _kabsch(cat, p0, R0, measured)
    x0 = np.array([p.get(cat) or p.start_if_zero for p in params])
    x0 = np.clip(x0, [p.lower for p in params], [p.upper for p in params])
    rows = np.all(np.isfinite(measured), axis=1)

    def residual(x):
        counts["evaluations"] += 1
        p, R = tips_for(x)
        tracker = _tracker(_apply(cat, [q for q in params if not q.mechanical], x[~mech]))
        pred = tracker.markers_from_tips(p, R)
        r = (pred - measured)[rows] / MM
        # a row that failed costs as much as missing by the catheter's length (bounded, finite)
        return np.nan_to_num(r, nan=cat.length / MM).ravel()

    lower = np.array([p.lower for p in params])
    upper = np.array([p.upper for p in params])
    steps = np.array([1e-3 if p.mechanical else 1e-6 for p in params])
    sol = least_squares(residual, x0, bounds=(lower, upper), method="trf", x_scale="jac", diff_step=steps,
                        max_nfev=max_evaluations, xtol=1e-6, ftol=1e-6)
    return _apply(cat, params, sol.x), sol


def nan_safe(value: float) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def summary(fit_result: Fit) -> dict[str, Any]:
    """``{NAME: {value, std_error, unit}}``."""
    return {n: {"value": float(v), "std_error": nan_safe(float(s)), "unit": u}
            for n, u, v, s in zip(fit_result.names, fit_result.units, fit_result.values, fit_result.std_errors,
                                  strict=True)}
