"""The paper's study in one call: every model driven to the same bends, side by side.

Liu, Xu and Qi (Sec. IV-V, Table II, Figs. 8-9) pull one wire until the catheter's tip has
turned by 5, 15, 30, 45 and 60 degrees and compare the wire displacement and the backbone curve
of three methods (Adams multibody simulation, large deflection theory, circular arc
hypothesis). :func:`run_study` does the same for every registered model: for each target angle
it drives each model toward the chosen wire and records what that took.

How a model is driven to a bend
-------------------------------
Every answer comes from a path the model is walked along, never from a root found anywhere a
root finder happens to land: a root find from zero with a bracket grown by doubling can jump
past the 180 deg fold of the tip angle and land on a shape coiled once or several times whose
tip *reads* the target angle (the false roots of ``compare`` on long catheters,
``tests/data/three_sections_12_wires.toml``).

``method="search"`` (:func:`drive_to_tip_angle`) therefore walks the tension of the chosen wire
alone (the other wires at zero tension) up from the previous, verified angle's tension by the
continuation of :func:`activecath.kinematics.inverse.walk_to_tip_angle` (the one implementation, shared
with :func:`activecath.kinematics.inverse.tension_for_tip_angle`): steps of at most
:data:`CONTINUATION_STEP` of tip turn, each forward solve warm-started from the last and
accepted only if converged (plausibility gate included) and continuous, then Brent's method
within the last step. A model that cannot be walked to the target says so: the case is not
``"ok"`` and the reason names the tension, the angle reached and what failed.

``method="auto"`` (the default) first asks the model's own inverse where it has one
(:meth:`Model.inverse_bend` with ``BendTarget(angle, direction=wire angle, section=None)``)
and verifies it the same way: a tension-driven forward solve must converge, meet the target
within ``angle_tolerance``, and need no less tension than the previous angle (the path is
monotonic). An inverse that fails any of these, pulls other wires too, or does not exist, is
replaced by the search.

What is recorded (:class:`CaseResult`) for the chosen wire: the pull at the puller
(``Shape.wire_displacements``, wire stretch included), the geometric shortening of the wire
inside the catheter (straight inside length - ``Shape.wire_lengths``: what the paper's
Table II reports, since the paper ignores stretch), the tension, the tip position, the
backbone curve, the largest backbone strain, the time spent and whether it converged. A model
that is not available, or fails on a case, is recorded with the reason and the study goes on.

Several designs side by side (:func:`run_comparison`, ``activecath compare liu2020
variant.toml``) run the same study on each design: every design is loaded and checked first,
each gets a label (:func:`design_labels`), and the :class:`Comparison` holds one
:class:`Study` per design. With ``jobs > 1`` the (design, model) pairs go to a pool of spawned
worker processes. The sweep machinery (:mod:`activecath.studies.sweep`: dask, Parquet) is not used:
a comparison is a few (design, model) chains of warm-started solves that take milliseconds per
angle and must run in order, so a dask cluster's start-up (2.5 s measured here, more than the
whole ``liu2020`` study) and a resumable dataset would buy nothing; its output is one report.

This module computes; it writes no files (see :mod:`activecath.studies.report`).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.catheter import Catheter
from ..design.files import load_design
from ..design.units import DEG
from ..kinematics.inverse import CONTINUATION_STEP
from ..models import get_model, model_class, model_names
from ..models.base import Actuation, Model, ModelUnavailableError, Shape
from .drive import DriveResult, Method, drive_to_tip_angle

__all__ = [
    "CONTINUATION_STEP",
    "DEFAULT_ANGLES_DEG",
    "DEFAULT_MODEL_OPTIONS",
    "CaseResult",
    "Comparison",
    "DriveResult",
    "ModelEntry",
    "Study",
    "design_labels",
    "drive_to_tip_angle",
    "run_comparison",
    "run_study",
]

#: The paper's Fig. 8 angles (Table II uses 5..60), degrees.
DEFAULT_ANGLES_DEG: tuple[float, ...] = (0.0, 5.0, 15.0, 30.0, 45.0, 60.0)

#: Per-model options the comparison uses unless the caller overrides them (keyword options of
#: each model's ``Options``). Empty: with their own defaults every model reaches an angle of the
#: paper's design in 2-20 ms (measured), so the study needs no lighter settings; the only slow
#: part of a first run is the models' one-time numba compilation, which no option changes.
DEFAULT_MODEL_OPTIONS: Mapping[str, Mapping[str, Any]] = {}

Status = Literal["ok", "not_converged", "failed", "unavailable"]


# --- the study ---------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class ModelEntry:
    """One model of the study: whether it could be used, and what it assumes.

    ``reason`` says why a model is unavailable (import or construction failed);
    ``setup_time`` (s) is the time to build the model and run one small warm-up solve, which
    is where any one-time JIT compilation lands (so that the per-case times do not carry it).
    """

    name: str
    available: bool
    reason: str = ""
    class_name: str = ""
    assumptions: tuple[str, ...] = ()
    references: tuple[str, ...] = ()
    options: str = ""
    setup_time: float = math.nan


@dataclass(frozen=True, slots=True, kw_only=True)
class CaseResult:
    """One model at one target angle (SI units; NaN where the case has no result).

    Attributes
    ----------
    model : str
        Registry name.
    target_angle : float
        rad.
    status : {"ok", "not_converged", "failed", "unavailable"}
    converged : bool
    method : str
        How the bend was reached (see :func:`drive_to_tip_angle`).
    tip_angle, tip_direction : float
        Achieved tip bend, rad.
    wire_pull : float
        Pull of the chosen wire at the puller, m (wire stretch included).
    wire_shortening : float
        Geometric shortening of the chosen wire inside the catheter, m (the paper's Table II).
    wire_tension : float
        N.
    tip_position : ndarray, shape (3,)
        m.
    max_strain : float
        Largest bending strain at the backbone surface, a fraction (0.01 = 1 %).
    solve_time : float
        Wall time spent reaching this angle (inverse and every forward solve), s. One-time
        JIT compilation is not in it (see :attr:`ModelEntry.setup_time`).
    final_solve_time : float
        Time of the last forward solve alone, s.
    forward_solves : int
    reason : str
        Why the case failed, is unavailable or did not converge; notes on fallbacks.
    warnings : tuple of str
        What is possible but unwise about the answer (``Shape.info.warnings``: a strain above
        the material's elastic limit ...).
    shape : Shape or None
        The model's forward solution (not part of equality).
    """

    model: str
    target_angle: float
    status: Status
    converged: bool = False
    method: str = ""
    tip_angle: float = math.nan
    tip_direction: float = math.nan
    wire_pull: float = math.nan
    wire_shortening: float = math.nan
    wire_tension: float = math.nan
    tip_position: NDArray[np.float64] = field(default_factory=lambda: np.full(3, np.nan))
    max_strain: float = math.nan
    solve_time: float = math.nan
    final_solve_time: float = math.nan
    forward_solves: int = 0
    reason: str = ""
    warnings: tuple[str, ...] = ()
    shape: Shape | None = field(default=None, repr=False, compare=False)

    @property
    def has_result(self) -> bool:
        """True when numbers are available (verified, or flagged not converged)."""
        return self.shape is not None

    @property
    def usable(self) -> bool:
        """A verified answer (status ``"ok"``): the only cases that the discussion, the paper
        comparison and the figures use as results; flagged ones are shown as flagged."""
        return self.status == "ok"


@dataclass(frozen=True, slots=True, kw_only=True)
class Study:
    """Every model at every target angle, driven toward one wire.

    Attributes
    ----------
    catheter : Catheter
    angles : ndarray
        Target tip angles, rad.
    wire : int
        0-based index of the pulled wire.
    method : str
    angle_tolerance : float
        rad.
    models : tuple of ModelEntry
    results : tuple of CaseResult
        Model-major order (all angles of the first model first).
    label : str
        What the design is called beside others (:func:`design_labels`); default its name.
    """

    catheter: Catheter
    angles: NDArray[np.float64]
    wire: int
    method: str
    angle_tolerance: float
    models: tuple[ModelEntry, ...]
    results: tuple[CaseResult, ...]
    label: str = ""

    @property
    def design(self) -> str:
        """The design's label (``label``, else the catheter's name): the ``design`` column."""
        return self.label or self.catheter.name

    @property
    def model_names(self) -> list[str]:
        return [m.name for m in self.models]

    def entry(self, model: str) -> ModelEntry:
        return _named(self.models, lambda m: m.name, model, "model", "study")

    def result(self, model: str, angle_index: int) -> CaseResult:
        """The case of ``model`` at ``angles[angle_index]``."""
        return self.for_model(model)[angle_index]

    def for_model(self, model: str) -> list[CaseResult]:
        """All cases of one model, in angle order."""
        found = [r for r in self.results if r.model == model]
        if not found:
            raise KeyError(f"model {model!r} is not in this study ({', '.join(self.model_names)})")
        return found

    def column(self, model: str, quantity: str) -> NDArray[np.float64]:
        """One quantity (a float attribute of :class:`CaseResult`) of a model over the angles."""
        return np.array([float(getattr(r, quantity)) for r in self.for_model(model)])


@dataclass(frozen=True, slots=True, kw_only=True)
class Comparison:
    """Several designs' studies side by side: the same angles, models, wire and method.

    Attributes
    ----------
    studies : tuple of Study
        One per design, in the order given; their ``design`` labels are distinct.
    """

    studies: tuple[Study, ...]

    @classmethod
    def of(cls, found: Study | Comparison) -> Comparison:
        """``found`` itself, or a one-design comparison of a single study (so that the report
        functions take either)."""
        return found if isinstance(found, Comparison) else cls(studies=(found,))

    @property
    def single(self) -> bool:
        """One design only (the report then reads exactly as for a single study)."""
        return len(self.studies) == 1

    def __post_init__(self) -> None:
        if not self.studies:
            raise ValueError("a comparison needs at least one study")
        first = self.studies[0]
        for s in self.studies[1:]:
            same = (np.array_equal(s.angles, first.angles) and s.wire == first.wire and s.method == first.method
                    and s.model_names == first.model_names and s.angle_tolerance == first.angle_tolerance)
            if not same:
                raise ValueError(f"design {s.design!r}: a comparison needs the same angles, models, wire "
                                 f"and method as {first.design!r}")
        if len(set(self.designs)) != len(self.designs):
            raise ValueError(f"design labels must be distinct, got {self.designs}")

    @property
    def designs(self) -> list[str]:
        """The designs' labels, in order."""
        return [s.design for s in self.studies]

    def study(self, design: str) -> Study:
        """The study of one design (by label)."""
        return _named(self.studies, lambda s: s.design, design, "design", "comparison")

    @property
    def angles(self) -> NDArray[np.float64]:
        return self.studies[0].angles

    @property
    def wire(self) -> int:
        return self.studies[0].wire

    @property
    def method(self) -> str:
        return self.studies[0].method

    @property
    def angle_tolerance(self) -> float:
        return self.studies[0].angle_tolerance

    @property
    def model_names(self) -> list[str]:
        return self.studies[0].model_names


def _named(items: Sequence[Any], name_of: Callable[[Any], str], name: str, what: str, where: str) -> Any:
    """The item called ``name``; a KeyError listing the names there are."""
    for item in items:
        if name_of(item) == name:
            return item
    raise KeyError(f"{what} {name!r} is not in this {where} ({', '.join(name_of(i) for i in items)})")


def _resolve_models(models: str | Sequence[str] | None) -> list[str]:
    known = model_names()
    if models is None or (isinstance(models, str) and models.strip() == "all"):
        return known
    names = [m.strip() for m in models.split(",")] if isinstance(models, str) else list(models)
    names = [m for m in names if m]
    unknown = [m for m in names if m not in known]
    if unknown:
        raise ValueError(f"unknown model {', '.join(map(repr, unknown))} (models: {', '.join(known)})")
    if not names:
        raise ValueError(f"no model given (models: {', '.join(known)})")
    return list(dict.fromkeys(names))


def _check_angles(angles: ArrayLike) -> NDArray[np.float64]:
    a = np.atleast_1d(np.asarray(angles, dtype=np.float64))
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"angles must be a non-empty list of finite numbers, got {angles!r}")
    if np.any(a < 0) or np.any(a >= math.pi):
        raise ValueError(f"angles must be >= 0 and < 180 deg, got {(a / DEG).round(6).tolist()} deg")
    return a


def _build(name: str, catheter: Catheter, options: Mapping[str, Any]) -> tuple[Model | None, ModelEntry]:
    try:
        cls = model_class(name)
    except ModelUnavailableError as exc:
        return None, ModelEntry(name=name, available=False, reason=str(exc))
    meta = dict(
        class_name=cls.__name__,
        assumptions=tuple(getattr(cls, "assumptions", ()) or ()),
        references=tuple(getattr(cls, "references", ()) or ()),
    )
    try:
        model = get_model(name, catheter, **options)
    except Exception as exc:  # any construction failure is reported, the study goes on
        return None, ModelEntry(name=name, available=False, reason=f"{type(exc).__name__}: {exc}", **meta)
    return model, ModelEntry(name=name, available=True, options=repr(model.options), **meta)


def _case_from(name: str, angle: float, wire: int, drive: DriveResult, elapsed: float) -> CaseResult:
    shape = drive.shape
    cat = shape.catheter
    theta, beta = shape.tip_bend
    status: Status = "ok" if drive.converged else "not_converged"
    return CaseResult(
        model=name,
        target_angle=angle,
        status=status,
        converged=drive.converged,
        method=drive.method,
        tip_angle=theta,
        tip_direction=beta,
        wire_pull=float(shape.wire_displacements[wire]),
        wire_shortening=float(cat.wire_inside_lengths[wire] - shape.wire_lengths[wire]),
        wire_tension=float(shape.wire_tensions[wire]),
        tip_position=np.array(shape.tip_position, dtype=np.float64),
        max_strain=shape.max_strain,
        solve_time=elapsed,
        final_solve_time=float(shape.info.solve_time),
        forward_solves=drive.forward_solves,
        reason=drive.note,
        warnings=tuple(shape.info.warnings),
        shape=shape,
    )


def run_study(
    design: str | Catheter | None = None,
    *,
    angles: ArrayLike | None = None,
    models: str | Sequence[str] | None = "all",
    wire: int = 0,
    method: Method = "auto",
    model_options: Mapping[str, Mapping[str, Any]] | None = None,
    angle_tolerance: float = 1e-5,
    progress: bool = False,
    jobs: int = 1,
) -> Study:
    """Drive every model to every target tip angle toward one wire, and record the results.

    Parameters
    ----------
    design : str, path or Catheter, optional
        Default: the paper's ``liu2020``.
    angles : array_like, optional
        Target tip bending angles, rad (default :data:`DEFAULT_ANGLES_DEG`).
    models : "all", comma-separated str or sequence of str
        Registry names; unavailable ones are recorded as such.
    wire : int
        0-based index of the wire to pull.
    method : {"auto", "inverse", "search"}
        See :func:`drive_to_tip_angle`.
    model_options : mapping, optional
        ``{model name: {option: value}}``, merged over :data:`DEFAULT_MODEL_OPTIONS`.
    angle_tolerance : float
        rad.
    progress : bool
        Show a tqdm progress bar on stderr.
    jobs : int
        Worker processes, one model per worker (1 = everything in this process). Models'
        first-time JIT compilations then overlap; registry entries added at run time (tests)
        are not seen by the workers.

    Returns
    -------
    Study

    Raises
    ------
    ValueError
        Unknown model name, bad wire index, bad angles, bad method; ``DesignError`` (a
        ``ValueError``) for a design that cannot be loaded.

    Examples
    --------
    >>> study = run_study("liu2020", angles=[30 * DEG], models="constant_curvature")
    >>> round(study.result("constant_curvature", 0).wire_shortening * 1e3, 4)   # r theta
    1.309
    """
    return run_comparison(
        [design], angles=angles, models=models, wire=wire, method=method, model_options=model_options,
        angle_tolerance=angle_tolerance, progress=progress, jobs=jobs,
    ).studies[0]


def run_comparison(
    designs: Sequence[str | os.PathLike[str] | Catheter | None],
    *,
    angles: ArrayLike | None = None,
    models: str | Sequence[str] | None = "all",
    wire: int = 0,
    method: Method = "auto",
    model_options: Mapping[str, Mapping[str, Any]] | None = None,
    angle_tolerance: float = 1e-5,
    progress: bool = False,
    jobs: int = 1,
) -> Comparison:
    """:func:`run_study` on several designs at once: the same angles, models, wire and method.

    Every design is loaded and every argument checked before the first solve, so that a bad
    file (or a wire that one of the designs does not have) stops the run at once, with a
    one-line message naming the file and the field.

    Parameters
    ----------
    designs : sequence of (str, path or Catheter)
        Built-in names, design files or catheters (None: ``liu2020``). Each is labelled by
        its catheter's name, or, where two share a name, by the name or path given
        (:func:`design_labels`).
    angles, models, wire, method, model_options, angle_tolerance, progress
        As for :func:`run_study`; ``wire`` must exist in every design.
    jobs : int
        Worker processes, one (design, model) pair per worker (1 = everything in this
        process).

    Returns
    -------
    Comparison
        One :class:`Study` per design, in the order given.

    Raises
    ------
    ValueError
        As :func:`run_study`; also no design, or the same design given twice.

    Examples
    --------
    >>> both = run_comparison(["liu2020", "liu2020_two_units"], angles=[30 * DEG],
    ...                       models="constant_curvature")
    >>> both.designs
    ['liu2020', 'liu2020_two_units']
    """
    given = list(designs)
    if not given:
        raise ValueError("no design given")
    catheters = [load_design(d) for d in given]
    labels = design_labels(given, catheters)
    targets = _check_angles(np.asarray(DEFAULT_ANGLES_DEG) * DEG if angles is None else angles)
    names = _resolve_models(models)
    for label, catheter in zip(labels, catheters, strict=True):
        if not (isinstance(wire, int | np.integer) and 0 <= wire < catheter.wire_count):
            which = f" (design {label!r} has {catheter.wire_count} wires)" if len(catheters) > 1 else ""
            raise ValueError(f"wire must be 1..{catheter.wire_count}, got "
                             f"{wire + 1 if isinstance(wire, int) else wire!r}{which}")
    if method not in ("auto", "inverse", "search"):
        raise ValueError(f"method must be 'auto', 'inverse' or 'search', got {method!r}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if not (math.isfinite(angle_tolerance) and angle_tolerance > 0):
        raise ValueError(f"angle_tolerance must be > 0 rad, got {angle_tolerance!r}")
    options = {k: dict(v) for k, v in DEFAULT_MODEL_OPTIONS.items()}
    for k, v in (model_options or {}).items():
        if k not in model_names():
            raise ValueError(f"model_options: unknown model {k!r} (models: {', '.join(model_names())})")
        options.setdefault(k, {}).update(v)

    units = [(d, name) for d in range(len(catheters)) for name in names]
    several = len(catheters) > 1
    bar = _progress_bar(len(units) * len(targets), progress)
    done: dict[tuple[int, str], tuple[ModelEntry, list[CaseResult]]] = {}
    try:
        if jobs > 1 and len(units) > 1:
            done = _run_parallel(units, catheters, targets, wire, method, options, angle_tolerance, jobs, bar)
        else:
            for d, name in units:
                where = f"{labels[d]}: {name}" if several else name
                bar.set_description(f"{where} (setup, JIT)")
                done[d, name] = _run_model(name, catheters[d], targets, wire, method, options.get(name, {}),
                                           angle_tolerance, bar.update,
                                           lambda _, where=where: bar.set_description(where))
    finally:
        bar.close()
    return Comparison(studies=tuple(
        Study(
            catheter=catheter,
            label=labels[d],
            angles=targets,
            wire=int(wire),
            method=method,
            angle_tolerance=angle_tolerance,
            models=tuple(done[d, n][0] for n in names),
            results=tuple(c for n in names for c in done[d, n][1]),
        )
        for d, catheter in enumerate(catheters)
    ))


def design_labels(given: Sequence[str | os.PathLike[str] | Catheter | None],
                  catheters: Sequence[Catheter]) -> list[str]:
    """How each design is called in a comparison: its catheter's name, or, where two designs
    share a name (an edited copy of ``liu2020`` that kept it), the name or path given.

    Raises
    ------
    ValueError
        The same design given twice (the labels would not tell the rows apart).
    """
    counts = Counter(c.name for c in catheters)
    labels = []
    for k, (source, catheter) in enumerate(zip(given, catheters, strict=True)):
        if counts[catheter.name] == 1:
            labels.append(catheter.name)
        elif isinstance(source, str | os.PathLike):
            labels.append(os.fspath(source))
        else:
            labels.append(f"{catheter.name} #{k + 1}")
    repeated = sorted(label for label, n in Counter(labels).items() if n > 1)
    if repeated:
        raise ValueError(f"design {repeated[0]!r} is given more than once")
    return labels


def _run_model(
    name: str,
    catheter: Catheter,
    targets: NDArray[np.float64],
    wire: int,
    method: Method,
    options: Mapping[str, Any],
    angle_tolerance: float,
    tick: Callable[[int], Any],
    describe: Callable[[str], Any] | None = None,
) -> tuple[ModelEntry, list[CaseResult]]:
    """One model over every angle; ``tick(n)`` after each case, ``describe(text)`` when the
    setup is done (progress)."""
    start = time.perf_counter()
    model, entry = _build(name, catheter, options)
    if model is not None:
        _warm_up(model, wire)
        entry = replace(entry, setup_time=time.perf_counter() - start)
    if describe is not None:
        describe(name)
    if model is None:
        tick(len(targets))
        return entry, [CaseResult(model=name, target_angle=float(a), status="unavailable",
                                  reason=entry.reason) for a in targets]
    # Solve angles in increasing order (each warm-starts the next), then report them in the
    # caller's order.
    cases: dict[int, CaseResult] = {}
    previous: CaseResult | None = None
    for idx in np.argsort(targets, kind="stable"):
        angle = float(targets[idx])
        start = time.perf_counter()
        try:
            drive = drive_to_tip_angle(
                model, wire, angle, method=method, angle_tolerance=angle_tolerance,
                initial_guess=previous.shape if previous is not None else None,
            )
        except Exception as exc:  # a failed case is reported, the study goes on
            case = CaseResult(
                model=name, target_angle=angle, status="failed",
                solve_time=time.perf_counter() - start,
                reason=f"{type(exc).__name__}: {' '.join(str(exc).split())}",
            )
        else:
            case = _case_from(name, angle, wire, drive, time.perf_counter() - start)
            if case.status == "ok":
                previous = case
        cases[int(idx)] = case
        tick(1)
    return entry, [cases[i] for i in range(len(targets))]


def _warm_up(model: Model, wire: int) -> None:
    """One small bend (1 degree by the linear beam law), so that JIT compilation and other
    one-time costs are paid before the timed cases. Its failure is not reported here: the
    cases that follow report their own."""
    tensions = np.zeros(model.catheter.wire_count)
    tensions[wire] = float(model.catheter.tension_per_degree[wire])
    try:
        model.solve(Actuation(tensions=tensions), on_failure="flag")
    except Exception:  # noqa: BLE001 - see docstring
        pass


# --- parallel: one model per worker process ------------------------------------------------------
_PROGRESS: Any = None


def _worker_init(queue: Any) -> None:
    global _PROGRESS
    _PROGRESS = queue


def _worker_tick(n: int) -> None:
    if _PROGRESS is not None:
        _PROGRESS.put(n)


def _worker_run(name: str, catheter: Catheter, targets: NDArray[np.float64], wire: int, method: Method,
                options: Mapping[str, Any], angle_tolerance: float) -> tuple[ModelEntry, list[CaseResult]]:
    entry, cases = _run_model(name, catheter, targets, wire, method, options, angle_tolerance,
                              _worker_tick)
    # Engine handles (e.g. MuJoCo data) in Shape.state do not cross process boundaries.
    stripped = [c if c.shape is None else replace(c, shape=replace(c.shape, state=None)) for c in cases]
    return entry, stripped


def _run_parallel(units, catheters, targets, wire, method, options, angle_tolerance, jobs, bar):
    """Each (design index, model name) unit in a spawned worker process."""
    import multiprocessing
    import queue as queue_mod
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # spawn, not fork: the parent may hold threads (numba, MuJoCo, BLAS) that fork would copy
    # in an undefined state.
    ctx = multiprocessing.get_context("spawn")
    progress = ctx.Queue()
    done: dict[tuple[int, str], tuple[ModelEntry, list[CaseResult]]] = {}
    workers = min(jobs, len(units))
    bar.set_description(f"{workers} workers")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                             initializer=_worker_init, initargs=(progress,)) as pool:
        try:
            futures = {pool.submit(_worker_run, n, catheters[d], targets, wire, method, options.get(n, {}),
                                   angle_tolerance): (d, n) for d, n in units}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
                _drain(progress, bar, queue_mod)
                for f in finished:
                    done[futures[f]] = f.result()
            _drain(progress, bar, queue_mod)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return done


def _drain(progress: Any, bar: Any, queue_mod: Any) -> None:
    while True:
        try:
            bar.update(progress.get_nowait())
        except queue_mod.Empty:
            return
        except (OSError, ValueError):  # queue closed under us at shutdown
            return


def _progress_bar(total: int, progress: bool) -> Any:
    """A tqdm bar on stderr. ``disable=None`` lets tqdm switch itself off when stderr is not a
    terminal (a log file, a pipe, a test's capture): its carriage-return redraws would otherwise
    stay in the output and run into the tables printed after it."""
    from tqdm import tqdm

    return tqdm(total=total, file=sys.stderr, unit="case", leave=False, dynamic_ncols=True,
                disable=None if progress else True)
