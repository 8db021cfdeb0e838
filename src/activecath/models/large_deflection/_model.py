"""The large-deflection model: one equivalent bar per section or per gap (see the package docstring)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ...design.catheter import Catheter
from ...design.geometry import bend_vector
from ...design.routing import wire_paths as routed_wire_paths
from .._assemble import assemble, wire_displacements
from .._strategy import Budget, run
from ..base import (
    Actuation,
    BendTarget,
    Capabilities,
    InverseSolution,
    Model,
    ModelInputError,
    Shape,
    SolverInfo,
    WireControl,
)
from ..model import Guess
from ._elastica import (
    _EPS,
    EquivalentBar,
    _arm_for_load,
    _edge,
    _max_load_k,
    _paper_factor,
    _polar_distance,
    _Unbracketable,
    load_from_bend,
)
from ._mechanics import Mechanics, Section
from ._problem import PullProblem
from ._state import LargeDeflectionState

__all__ = ["LargeDeflectionModel", "LargeDeflectionOptions"]


@dataclass(frozen=True, slots=True, kw_only=True)
class LargeDeflectionOptions:
    """Settings of the large-deflection model.

    Parameters
    ----------
    equivalent_bar : {"per_unit", "whole"}
        ``"per_unit"`` (default): one bar per disk gap, bend theta/n each (A.33), rigid disks;
        exact for guided frictionless wires. ``"whole"``: one bar per section of the section's
        length, the paper's literal "L is the length of the catheter" (see the module notes).
    moment : {"paper", "exact"}
        Moment arm of the wire resultant: (A.16) (default, generalized) or the exact resultant.
    points_per_span : int
        Backbone samples per disk and per gap (every face is always sampled).
    scan_points : int
        Bracketing scan of the bend on (0, pi) before brentq.
    displacement_tolerance : float
        Largest accepted pull mismatch of a displacement-controlled wire, m.
    length_tolerance : float
        Largest accepted relative residual of (A.10) per bar.
    max_iterations : int
        Newton iterations for pull control.
    """

    equivalent_bar: Literal["per_unit", "whole"] = "per_unit"
    moment: Literal["paper", "exact"] = "paper"
    points_per_span: int = 8
    scan_points: int = 48
    displacement_tolerance: float = 1e-12
    length_tolerance: float = 1e-12
    max_iterations: int = 60

    def __post_init__(self) -> None:
        if self.equivalent_bar not in ("per_unit", "whole"):
            raise ValueError(
                f"equivalent_bar must be 'per_unit' or 'whole', got {self.equivalent_bar!r}"
            )
        if self.moment not in ("paper", "exact"):
            raise ValueError(f"moment must be 'paper' or 'exact', got {self.moment!r}")
        if not (isinstance(self.points_per_span, int) and 1 <= self.points_per_span <= 1000):
            raise ValueError(f"points_per_span must be an integer in 1..1000, got {self.points_per_span!r}")
        if not (isinstance(self.scan_points, int) and 4 <= self.scan_points <= 10000):
            raise ValueError(f"scan_points must be an integer in 4..10000, got {self.scan_points!r}")
        if not (0 < self.displacement_tolerance < 1e-4):
            raise ValueError(
                f"displacement_tolerance must be in (0, 1e-4) m, got {self.displacement_tolerance!r}"
            )
        if not (0 < self.length_tolerance < 1e-3):
            raise ValueError(f"length_tolerance must be in (0, 1e-3), got {self.length_tolerance!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")


@dataclass(frozen=True, slots=True)
class _State:
    """A solved configuration: per-section bars, the tensions, and how it went."""

    bars: tuple[EquivalentBar, ...]
    tensions: NDArray[np.float64]
    converged: bool
    message: str
    iterations: int


class LargeDeflectionModel(Model):
    """The paper's large deflection theory (see the module docstring for the derivation).

    Accepts tension, pull (with wire stretch) and mixed control; refuses tip loads and gravity
    (the equivalent bar carries only the wire resultant, assumption (1)).

    Examples
    --------
    >>> from activecath import Actuation, get_model
    >>> model = get_model("large_deflection", "liu2020")
    >>> shape = model.solve(Actuation(tensions=[2.0, 0.0, 0.0]))
    >>> shape.info.converged, bool(shape.tip_position[0] > 0)
    (True, True)
    """

    name = "large_deflection"
    capabilities = Capabilities(tip_force=False, tip_moment=False, gravity=False)
    State = LargeDeflectionState
    Options = LargeDeflectionOptions
    assumptions = (
        "weight ignored, no twist, backbone inextensible (paper Sec. III.A, assumptions 1-3)",
        "each equivalent bar is a planar elastica under the compressive resultant of the wire "
        "forces, offset from its chord (eq. 1 / A.1, A.4)",
        "wires run straight between their guides and are frictionless (A.30)",
        "per_unit: rigid disks, one bar per gap; whole: one bar per section, disks idealised",
        "wire stretch = tension * total length / EA; no tip loads, no gravity",
    )
    references = (
        "Liu, Xu, Qi, wire-driven active interventional catheter for PCI, Sec. III.A, (A.1)-(A.33)",
        "Frisch-Fay, Flexible Bars, Butterworths 1962",
    )
    options: LargeDeflectionOptions

    def __init__(self, catheter: Catheter, options: LargeDeflectionOptions | None = None, **kw):
        super().__init__(catheter, options, **kw)
        cat = self.catheter
        opts = self.options
        self._EI = cat.backbone.bending_stiffness
        for i, w in enumerate(cat.wires):
            if not w.guided and (opts.equivalent_bar == "per_unit" or w.section > 0):
                raise ModelInputError(
                    f"model {self.name!r}: wires[{i + 1}].guided = false: an unguided wire runs "
                    "straight past the disks, which "
                    + ("only equivalent_bar='whole' models (single-section wires)"
                       if w.section == 0 else "no equivalent bar of one section models")
                )
        gaps = cat.gap_spans
        gap_len = gaps[:, 1] - gaps[:, 0]
        owner = cat.disk_sections[1:]
        sections = []
        for k, sec in enumerate(cat.sections):
            through = cat.wires_through(k)
            if opts.equivalent_bar == "per_unit":
                lengths = gap_len[owner == k]
                # equal by the layout contract; the gaps come from cumulative arc lengths, so
                # their rounding scales with the section length, not with the gap
                if np.ptp(lengths) > 1e-9 * sec.length:  # pragma: no cover - layout contract
                    raise ModelInputError(f"model {self.name!r}: sections[{k + 1}] has unequal gaps")
                bar_length, units = float(lengths[0]), int(sec.disk_count)
            else:
                bar_length, units = float(sec.length), 1
            angles = cat.wire_angles[through]
            radii = cat.wire_radii[through]
            if opts.moment == "paper":
                a = np.mod(angles, 2 * math.pi)
                for x in range(len(a)):
                    same = np.flatnonzero(np.abs(np.angle(np.exp(1j * (a - a[x])))) < 1e-12)
                    if np.ptp(radii[same]) > 0:
                        raise ModelInputError(
                            f"model {self.name!r}: moment='paper' (A.16) needs one hole radius per "
                            f"wire angle; sections[{k + 1}] has wires at the same angle with "
                            "different routing_radius (use moment='exact')"
                        )
            sections.append(Section(bar_length, units, through,
                                     np.flatnonzero(cat.wire_sections == k), angles, radii))
        self._sections = tuple(sections)
        self._mech = Mechanics(self._sections, self._EI, opts.moment, opts.scan_points, cat.wire_count)
        self._compliance = cat.wire_compliances
        self._spans = self._layout_spans()
        self._s = self._sample_points()

    # --- control ------------------------------------------------------------------------------
    def _solve_control(self, control: WireControl, guess: NDArray | None) -> _State:
        held = control.displaced
        tensions = np.where(control.tensioned, control.value, 0.0)
        if not np.any(held):
            try:
                bars = self._mech.forward(tensions)
            except _Unbracketable as exc:
                return self._failed(tensions, str(exc))
            return _State(bars, tensions, True, "converged", sum(b.iterations for b in bars))
        return self._solve_pull(control, tensions, guess)

    def _failed(self, tensions: NDArray, message: str) -> _State:
        bars = tuple(EquivalentBar(length=s.bar_length) for s in self._sections)
        return _State(bars, tensions, False, message + " (straight placeholder shape)", 0)

    def _solve_pull(self, control: WireControl, tensions: NDArray, guess: NDArray | None) -> _State:
        """Pull control through the shared strategy (:class:`._problem.PullProblem`: the
        complementarity of each held wire, ``t >= 0``, ``g = shortening + c t - D >= 0``,
        ``t g = 0``, slack wires having excess length), from the guess's tensions, else from
        zero tension."""
        opts = self.options
        held = control.displaced
        # m/N: a wire's linear-beam pull per tension (makes a pull mismatch a tension)
        per_tension = self.catheter.wire_radii ** 2 * self.catheter.length / self._EI + self._compliance
        problem = PullProblem(self._mech, tensions, held, np.where(held, control.value, 0.0), self._compliance,
                              per_tension, opts.displacement_tolerance, opts.max_iterations)
        warm = None
        if guess is not None and guess.shape == (self.catheter.wire_count,):
            g0 = np.where(held, np.maximum(guess, 0.0), tensions)
            warm = (g0, held.copy(), None)
        out = run(problem, warm=warm, budget=Budget(math.inf), continuation_allowed=False,
                  warm_label="from the initial guess")
        ev = out.aux
        t = problem.tensions(out.g, out.taut, 1.0)
        message = "converged" if out.ok else f"pull control: {out.reason}"
        if ev is None or ev.bars is None:
            why = ev.message if ev is not None else out.reason
            return self._failed(t if ev is not None else tensions, f"pull control: {why}")
        return _State(ev.bars, ev.tensions.copy(), bool(out.ok), message, out.iterations)

    # --- the Model interface ------------------------------------------------------------------
    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        start = None if guess.state is None else guess.state.tensions
        state = self._solve_control(control, start)
        return self._shape(state, control)

    def _shape(self, state: _State, control: WireControl | None = None) -> Shape:
        cat = self.catheter
        opts = self.options
        bars = state.bars
        s = self._s
        positions, rotations, kappa, beta = self._poses(bars, s)
        disk_p, disk_R, _, _ = self._poses(bars, cat.disk_centers)
        curv = np.column_stack([-kappa * np.sin(beta), kappa * np.cos(beta), np.zeros_like(kappa)])
        shortening = self._mech.shortening(bars)
        wire_lengths = cat.wire_inside_lengths - shortening
        held = np.zeros(cat.wire_count, dtype=bool) if control is None else control.displaced
        displacements = wire_displacements(held, np.nan if control is None else control.value, shortening,
                                           self._compliance * state.tensions)
        if control is not None and np.any(control.displaced):
            slack = held & (state.tensions <= 0.0)
            gap = np.where(held & ~slack, np.abs(shortening + self._compliance * state.tensions
                                                 - control.value), 0.0)
            over = np.where(slack, np.maximum(control.value - shortening, 0.0), 0.0)
            residual = float(np.max(np.concatenate([gap, over])))
            tolerance = opts.displacement_tolerance
            converged = state.converged and residual <= tolerance
        else:
            slack = np.zeros(cat.wire_count, dtype=bool)
            residual = max((b.residual for b in bars), default=0.0)
            tolerance = opts.length_tolerance
            converged = state.converged and residual <= tolerance
        message = state.message
        if state.converged and not converged:
            message = f"residual {residual:.3g} above tolerance {tolerance:.3g}"
        return assemble(
            model=self.name,
            catheter=cat,
            s=s.copy(),
            positions=positions,
            rotations=rotations,
            disk_positions=disk_p,
            disk_rotations=disk_R,
            wire_paths=lambda shape: self._wire_paths(s, positions, rotations),
            wire_lengths=wire_lengths,
            wire_displacements=displacements,
            wire_tensions=state.tensions.copy(),
            wire_slack=slack,
            wire_routing="chord",
            curvatures=curv,
            info=SolverInfo(
                converged=bool(converged),
                iterations=int(state.iterations),
                residual=float(residual),
                tolerance=float(tolerance),
                message=message,
                extra={
                    "equivalent_bar": opts.equivalent_bar,
                    "moment": opts.moment,
                    "bar_bends": [b.theta for b in bars],
                    # units * bar bend: unlike bending_angles (the angle between the end
                    # tangents) it is not folded back above 180 deg.
                    "section_bends": [sec.units * b.theta for sec, b in zip(self._sections, bars,
                                                                             strict=True)],
                    "bar_loads": [b.load for b in bars],
                    "moment_arms": [b.moment_arm for b in bars],
                    "k": [b.k for b in bars],
                },
            ),
            state=LargeDeflectionState(bars=tuple(bars), tensions=state.tensions.copy()),
        )

    # --- geometry ------------------------------------------------------------------------------
    def _layout_spans(self) -> list[tuple[float, float, int, bool]]:
        """(start, end, section, is_bar) in order along the backbone."""
        cat = self.catheter
        if self.options.equivalent_bar == "whole":
            return [(float(a), float(e), k, True)
                    for k, (a, e) in enumerate(zip(cat.section_starts, cat.section_ends, strict=True))]
        spans = []
        disks, gaps, owner = cat.disk_spans, cat.gap_spans, cat.disk_sections
        for j in range(len(disks)):
            if disks[j, 1] > disks[j, 0]:
                spans.append((float(disks[j, 0]), float(disks[j, 1]), int(owner[j]), False))
            if j < len(gaps):
                spans.append((float(gaps[j, 0]), float(gaps[j, 1]), int(owner[j + 1]), True))
        return spans

    def _sample_points(self) -> NDArray[np.float64]:
        cat = self.catheter
        n = self.options.points_per_span
        faces = cat.disk_spans
        pieces = [np.linspace(a, e, n + 1) for a, e in np.column_stack([faces[:-1, 1], faces[1:, 0]])]
        pieces += [np.linspace(a, e, n + 1) for a, e in faces]
        s = np.unique(np.concatenate(pieces + [cat.section_ends, [0.0]]))
        return s[np.concatenate([[True], np.diff(s) > 1e-13])]

    def _poses(self, bars: Sequence[EquivalentBar], s: NDArray[np.float64]):
        """Positions, frames, curvature magnitude and local bending direction at sorted ``s``."""
        n = len(s)
        positions = np.zeros((n, 3))
        rotations = np.zeros((n, 3, 3))
        kappa = np.zeros(n)
        beta = np.zeros(n)
        base_p = np.zeros(3)
        base_R = np.eye(3)
        for a, e, k, is_bar in self._spans:
            inside = (s >= a - 1e-15) & (s <= e + 1e-15)
            local = np.concatenate([s[inside] - a, [e - a]])
            if is_bar:
                p_loc, R_loc, kap = bars[k].poses(local)
            else:
                p_loc = np.zeros((len(local), 3))
                p_loc[:, 2] = local
                R_loc = np.broadcast_to(np.eye(3), (len(local), 3, 3))
                kap = np.zeros(len(local))
            p_glob = base_p + p_loc @ base_R.T
            R_glob = np.einsum("ij,njk->nik", base_R, R_loc)
            positions[inside] = p_glob[:-1]
            rotations[inside] = R_glob[:-1]
            kappa[inside] = kap[:-1]
            beta[inside] = bars[k].beta
            base_p, base_R = p_glob[-1], R_glob[-1]
        return positions, rotations, kappa, beta

    def _wire_paths(self, s, positions, rotations) -> tuple[NDArray[np.float64], ...]:
        """per_unit: hole to hole through every face (routing.wire_paths); whole: straight from
        the hole at each section's start to the hole at its end, as (A.30) measures."""
        cat = self.catheter
        if self.options.equivalent_bar == "per_unit":
            return routed_wire_paths(cat, s, positions, rotations)
        paths = []
        stops = np.concatenate([[0.0], cat.section_ends])
        idx = np.searchsorted(s, stops - 1e-13)
        for w in cat.wires:
            j = idx[: w.section + 2]
            paths.append(positions[j] + rotations[j] @ w.offset)
        return tuple(paths)

    # --- inverse -------------------------------------------------------------------------------
    def inverse_bend(self, targets: Sequence[BendTarget], **kwargs) -> InverseSolution:
        """Tensions and pulls that give each section its target bend, through (A.10) and (A.16).

        Sections are solved from the tip down, since a section carries the wires of every
        section beyond it. For a section whose bar carries no deeper wire (a single-section
        catheter, or the tip section) this is the paper's procedure: ``e`` from (A.16) (or the
        exact resultant) for the adjacent wire pair around ``beta``, ``k`` by a bracketing search
        on (A.10), ``P = k^2 EI``, split between the pair by the lever rule (the resultant must
        point along ``beta``). Below, the own pair is found by a bracketing search on the total
        load of the section, for which (A.10) gives the needed moment arm.

        Pulls are the geometric shortening (A.30)-(A.33) plus each wire's stretch. A section
        without a target stays straight; ``section=None`` bends every section toward the same
        direction, sharing the angle in proportion to bar length times unit count.
        """
        if kwargs:
            raise ModelInputError(f"model {self.name!r}: inverse_bend takes no options {sorted(kwargs)}")
        cat = self.catheter
        n_sec = len(self._sections)
        theta, beta = self._targets(targets)
        tensions = np.zeros(cat.wire_count)
        reason = "exact"
        ok = True
        iterations = 0
        for k in reversed(range(n_sec)):
            try:
                its = self._inverse_section(k, float(theta[k]), float(beta[k]), tensions)
                iterations += its
            except _Unbracketable as exc:
                ok = False
                reason = f"sections[{k + 1}]: target not reachable: {exc}"
                break
        check = self.solve(Actuation(tensions=tensions), on_failure="flag")
        err = float(np.max(np.abs(bend_vector(check.bending_angles, check.bending_directions)
                                  - bend_vector(theta, beta))))
        tol = 1e-9
        success = ok and check.info.converged and err <= tol
        if ok and not success:
            reason = f"forward check misses the target by {err:.3g} rad ({check.info.message})"
        return InverseSolution(
            success=bool(success),
            tensions=tensions,
            displacements=check.wire_displacements.copy(),
            shape=check,
            iterations=iterations,
            residual=err,
            tolerance=tol,
            reason=reason,
        )

    def _targets(self, targets: Sequence[BendTarget]) -> tuple[NDArray, NDArray]:
        n_sec = len(self._sections)
        theta = np.zeros(n_sec)
        beta = np.zeros(n_sec)
        seen: set[int] = set()
        for t in targets:
            if t.section is None:
                weight = np.array([s.units * s.bar_length for s in self._sections])
                theta[:] = t.angle * weight / weight.sum()
                beta[:] = t.direction
                seen.update(range(n_sec))
                continue
            if not 0 <= t.section < n_sec:
                raise ModelInputError(
                    f"model {self.name!r}: target section {t.section + 1} does not exist "
                    f"(the design has {n_sec})"
                )
            if t.section in seen:
                raise ModelInputError(f"model {self.name!r}: target section {t.section + 1} given twice")
            seen.add(t.section)
            theta[t.section], beta[t.section] = t.angle, t.direction
        return theta, beta

    def _arm_factor(self, k: int, theta_bar: float, beta: float) -> float:
        sec = self._sections[k]
        if self.options.moment == "exact":
            return math.cos(theta_bar / 2.0)
        return float(_paper_factor(beta, sec.angles, sec.radii)(theta_bar))

    def _inverse_section(self, k: int, theta_sec: float, beta: float, tensions: NDArray) -> int:
        """Set the own wires' tensions of section ``k`` (deeper wires already set); iterations."""
        sec = self._sections[k]
        deeper = np.setdiff1d(sec.wires, sec.own)
        tf = tensions[deeper]
        rf = self.catheter.wire_radii[deeper]
        af = self.catheter.wire_angles[deeper]
        P_f = float(np.sum(tf))
        X_f = np.array([np.sum(tf * rf * np.cos(af)), np.sum(tf * rf * np.sin(af))])
        own_a = self.catheter.wire_angles[sec.own]
        own_r = self.catheter.wire_radii[sec.own]
        u = np.array([math.cos(beta), math.sin(beta)])
        if theta_sec == 0.0:
            if P_f > 0 and np.hypot(*X_f) > 1e-14 * P_f * float(np.max(sec.radii)):
                # Cancel the deeper wires' moment with the own wires (no bend).
                self._split(sec.own, own_a, own_r, -X_f, tensions, None)
            return 0
        theta_bar = theta_sec / sec.units
        L = sec.bar_length
        f = self._arm_factor(k, theta_bar, beta)
        if P_f == 0.0:
            if len(sec.own) == 0:
                raise _Unbracketable("no wire passes this section")
            i, j, gap, g = _edge(own_a, beta)
            rho = _polar_distance(own_r[i], own_r[j], gap, g)
            kk, its = load_from_bend(theta_bar, f * rho, L)  # the paper's "dichotomy"
            P = kk * kk * self._EI
            self._split(sec.own, own_a, own_r, P * rho * u, tensions, P)
            return its
        # Deeper wires carry P_f: search the section's total load P for which the own wires
        # supply exactly the remaining load and moment.
        kmax = _max_load_k(theta_bar, L)
        P_max = kmax * kmax * self._EI

        def excess(P):
            e = _arm_for_load(theta_bar, math.sqrt(P / self._EI), L)
            X_own = (e / f) * P * u - X_f
            t = self._pair_tensions(own_a, own_r, X_own)
            return float(np.sum(t)) - (P - P_f)

        lo = P_f
        if len(sec.own) == 0:
            raise _Unbracketable("no own wire: the deeper wires alone set this section's bend")
        if lo >= P_max:
            raise _Unbracketable("the deeper wires alone load the section beyond this bend")
        # The excess need not be monotone (near P_max the own wires must cancel the deeper
        # wires' moment): scan for the first sign change, as in the forward solve.
        grid = lo + (P_max - lo) * (1.0 - np.cos(np.linspace(0.0, math.pi / 2, 33))) * (1 - 1e-12)
        values = []
        for P in grid:
            try:
                values.append(excess(P))
            except _Unbracketable:
                values.append(math.nan)
        values = np.array(values)
        if values[0] == 0.0:
            P = lo
        else:
            change = np.flatnonzero((values[:-1] > 0.0) & (values[1:] <= 0.0))
            if change.size == 0:
                raise _Unbracketable("no non-negative tension of the own wires gives the target")
            j = int(change[0])
            P, res = brentq(excess, grid[j], grid[j + 1], xtol=1e-300, rtol=4 * _EPS,
                            maxiter=200, full_output=True)
            its = int(res.iterations)
        e = _arm_for_load(theta_bar, math.sqrt(P / self._EI), L)
        self._split(sec.own, own_a, own_r, (e / f) * P * u - X_f, tensions, None)
        return its if values[0] != 0.0 else 0

    @staticmethod
    def _pair_tensions(angles: NDArray, radii: NDArray, X: NDArray) -> NDArray:
        """Non-negative tensions of the adjacent pair around the direction of X with
        ``sum t_i r_i d_i = X`` (the lever rule; as few wires as possible)."""
        t = np.zeros(len(angles))
        size = float(np.hypot(*X))
        if size == 0.0:
            return t
        i, j, gap, g = _edge(angles, math.atan2(X[1], X[0]))
        if g <= 1e-12 or len(angles) == 1:
            t[i] = size / radii[i]
            if len(angles) == 1 and g > 1e-12:
                raise _Unbracketable("a single wire cannot bend this section toward that direction")
            return t
        if gap - g <= 1e-12:
            t[j] = size / radii[j]
            return t
        if gap >= math.pi - 1e-12:
            raise _Unbracketable("no pair of wires spans the bend direction")
        A = np.array([[radii[i] * math.cos(angles[i]), radii[j] * math.cos(angles[j])],
                      [radii[i] * math.sin(angles[i]), radii[j] * math.sin(angles[j])]])
        sol = np.linalg.solve(A, X)
        t[i], t[j] = max(sol[0], 0.0), max(sol[1], 0.0)
        return t

    def _split(self, own, angles, radii, X, tensions, P) -> None:
        t = self._pair_tensions(angles, radii, X)
        if P is not None and abs(float(np.sum(t)) - P) > 1e-9 * P:  # pragma: no cover
            raise _Unbracketable("lever rule inconsistent with the total load")
        tensions[own] = t
