"""The constant-curvature model class: options, single and batch solves, Jacobian, inverse.

The physics and its sources are in the package docstring (:mod:`.constant_curvature`); the
kernels in :mod:`._kernels`, the design tables in :mod:`._layout`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...design.catheter import Catheter
from ...design.geometry import bend_vector
from ...design.units import MM
from .._assemble import assemble, wire_displacements
from ..base import (
    DISPLACEMENT,
    TENSION,
    Actuation,
    BatchResult,
    BendTarget,
    Capabilities,
    ConvergenceError,
    InverseSolution,
    Model,
    ModelInputError,
    Shape,
    SolverInfo,
    WireControl,
)
from ..model import Guess
from . import _kernels as K
from ._layout import Layout, build_layout
from ._rows import RowsOut, Tables, solve_rows

__all__ = ["ConstantCurvatureBatch", "ConstantCurvatureModel", "ConstantCurvatureOptions"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantCurvatureOptions:
    """Numerical settings of the constant-curvature model.

    Parameters
    ----------
    bending_region : {"section", "gaps"}
        ``"section"`` (the paper): each section is drawn as one arc over its whole length.
        ``"gaps"``: rigid disks stay straight and the section's bend is spread over its
        flexible gaps (same total angle, a more faithful backbone curve for thick disks).
    wire_path : {"arc", "chord"}
        Wire length as the continuous offset arc (paper, eqs. 5-7) or as straight chords
        between the disk holes. The arc treats every wire as guided; with chords an unguided
        wire (``guided = false``) runs in one straight segment from the base plate to its end disk.
    points_per_span : int
        Backbone samples per disk and per gap of a :class:`Shape` (plus every face).
    max_samples : int
        Cap on ``points_per_span`` times the number of spans: long chains get fewer points per
        span (at least the faces), so a 10,000-disk design stays cheap to draw and check.
    tolerance : float
        Newton tolerance on the bend vector (chord routing), rad.
    max_iterations : int
        Newton iterations (chord routing); the wire active set may pivot ``max_iterations``
        times per held wire.
    """

    bending_region: Literal["section", "gaps"] = "section"
    wire_path: Literal["arc", "chord"] = "arc"
    points_per_span: int = 8
    max_samples: int = 4096
    tolerance: float = 1e-12
    max_iterations: int = 50

    def __post_init__(self) -> None:
        if self.bending_region not in ("section", "gaps"):
            raise ValueError(f"bending_region must be 'section' or 'gaps', got {self.bending_region!r}")
        if self.wire_path not in ("arc", "chord"):
            raise ValueError(f"wire_path must be 'arc' or 'chord', got {self.wire_path!r}")
        for name, low, high in (("points_per_span", 1, 1000), ("max_samples", 16, 10_000_000),
                                ("max_iterations", 1, 10_000)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and low <= value <= high):
                raise ValueError(f"{name} must be an integer in {low}..{high}, got {value!r}")
        if not (isinstance(self.tolerance, float | int) and 0 < self.tolerance < 1e-3):
            raise ValueError(f"tolerance must be in (0, 1e-3) rad, got {self.tolerance!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantCurvatureBatch(BatchResult):
    """:class:`~activecath.models.base.BatchResult` plus the unfolded bends of this model.

    Attributes
    ----------
    bend_vectors : ndarray, shape (B, n_sections, 2)
        ``theta_k (cos beta_k, sin beta_k)`` with the section's whole turn ``theta_k`` (it may
        exceed pi, where ``bending_angles``, the angle between end tangents, reads less).

    Notes
    -----
    Where every row was solved together, ``solve_time`` is a read-only view of one shared value
    (the batch's time over B), not B stored copies.
    """

    bend_vectors: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 1, 2)))

    @property
    def unfolded_bending_angles(self) -> NDArray[np.float64]:
        """Each section's whole turn, rad, shape (B, n_sections)."""
        return np.hypot(self.bend_vectors[..., 0], self.bend_vectors[..., 1])


@dataclass(frozen=True, slots=True)
class _Rows:
    """Raw kernel output for a batch (see :func:`._rows.solve_rows`; its :class:`._rows.RowsOut`)."""

    b: NDArray[np.float64]
    tip_positions: NDArray[np.float64]
    tip_rotations: NDArray[np.float64]
    bending_angles: NDArray[np.float64]
    bending_directions: NDArray[np.float64]
    tensions: NDArray[np.float64]
    displacements: NDArray[np.float64]
    wire_lengths: NDArray[np.float64]
    slack: NDArray[np.bool_]
    max_strain: NDArray[np.float64]
    residual: NDArray[np.float64]
    iterations: NDArray[np.int32]
    status: NDArray[np.int8]
    clean: NDArray[np.bool_]
    plausible: NDArray[np.bool_]

    @classmethod
    def empty(cls, B: int, n_sec: int, n_w: int) -> _Rows:
        f = np.empty
        return cls(f((B, 2 * n_sec)), f((B, 3)), f((B, 3, 3)), f((B, n_sec)), f((B, n_sec)),
                   f((B, n_w)), f((B, n_w)), f((B, n_w)), f((B, n_w), dtype=bool), f(B), f(B),
                   f(B, dtype=np.int32), f(B, dtype=np.int8), f(B, dtype=bool), f(B, dtype=bool))

    def arrays(self) -> tuple[NDArray, ...]:
        return tuple(getattr(self, name) for name in self.__slots__)


class ConstantCurvatureModel(Model):
    """Circular arc hypothesis with the linear beam law (see the package docstring).

    Accepts pull, tension and mixed control; refuses tip loads and gravity (they break the
    constant-curvature assumption).

    Examples
    --------
    >>> from activecath import Actuation, BendTarget, get_model
    >>> model = get_model("constant_curvature", "liu2020")
    >>> sol = model.inverse_bend([BendTarget(angle=np.radians(30), direction=0.0)])
    >>> round(float(sol.tensions[0]), 3)            # N, linear beam law
    5.33
    >>> round(float(sol.displacements[0]) * 1e3, 3)  # mm: r theta = 1.309 plus 2.827 of stretch
    4.136
    >>> shape = model.solve(Actuation(displacements=[sol.displacements[0], np.nan, np.nan]))
    >>> round(float(np.degrees(shape.bending_angles[0])), 6)
    30.0
    >>> batch = model.solve_batch(tensions=[[5.33, 0, 0], [0, 5.33, 0]])
    >>> np.degrees(batch.bending_angles[:, 0]).round(3).tolist()
    [30.0, 30.0]
    """

    name = "constant_curvature"
    capabilities = Capabilities(tip_force=False, tip_moment=False, gravity=False)
    Options = ConstantCurvatureOptions
    assumptions = (
        "each section bends as one circular arc (paper Sec. III.B, assumption 2)",
        "backbone length unchanged, weight and twist ignored (assumptions 1, 3, 4)",
        "tensions act through the linear beam law: bend = L_flex * sum(tau r) / EI",
        "backbone strain from the same law: curvature theta / L_flex in the flexible gaps",
        "no external loads; wire stretch = tension * length / EA",
    )
    references = (
        "Liu, Xu, Qi, wire-driven active interventional catheter for PCI, eqs. (5)-(9)",
        "Webster & Jones, Int. J. Robot. Res. 29(13), 2010, doi:10.1177/0278364910368147",
        "Rucker & Webster, IEEE T-RO 27(6), 2011, doi:10.1109/TRO.2011.2160469",
        "Murty, Linear Complementarity, Linear and Nonlinear Programming, 1988, ch. 4",
    )
    options: ConstantCurvatureOptions

    def __init__(self, catheter: Catheter, options: ConstantCurvatureOptions | None = None, **kw):
        super().__init__(catheter, options, **kw)
        opts = self.options
        lay = build_layout(self.catheter, opts.bending_region, opts.points_per_span, opts.max_samples)
        self._lay = lay
        sec = np.column_stack([lay.kinv[0::2], lay.geo_rate, lay.ds_max, 1.0 / lay.sec_flexible])
        wires = np.column_stack([lay.wire_sec, lay.compliance, lay.inside, lay.offsets, lay.max_tension,
                                 lay.axial_stiffness, lay.wire_strain_limit])
        pieces = np.column_stack([lay.piece_sec, lay.piece_len, lay.piece_rate, lay.piece_start])
        types = np.column_stack([lay.type_sec, lay.type_len, lay.type_rate, lay.type_count])
        self._wires = np.ascontiguousarray(wires, dtype=float)
        self._pieces = np.ascontiguousarray(pieces, dtype=float)
        self._types = np.ascontiguousarray(types, dtype=float)
        self._tables = Tables(lay.A, lay.G0, lay.kinv, np.ascontiguousarray(sec), self._wires, self._types,
                              self._pieces, lay.unguided, lay.pair_pieces, lay.pair_info,
                              float(lay.outer_radius), float(lay.backbone_strain_limit))
        self._chord = opts.wire_path == "chord"
        self._offsets3 = np.column_stack([lay.offsets, np.zeros(lay.n_wires)])

    @property
    def offset_routing(self) -> bool:  # type: ignore[override]
        return self.options.wire_path == "arc"

    # --- the kernel ----------------------------------------------------------------------
    def _solve_rows(self, D: NDArray[np.float64], T: NDArray[np.float64]) -> _Rows:
        """Kernel solve of rows (B or 1, n_w) of pulls and tensions, NaN = not controlled so.

        Raises ModelInputError for a row the kernel found invalid (inf, negative tension, a
        wire with both controls), naming the first such row and wire.
        """
        B = T.shape[0] if D.shape[0] == 1 else D.shape[0]  # a 1-row array applies to every row
        rows = _Rows.empty(B, self._lay.n_sec, self._lay.n_wires)
        solve_rows(D, T, self._tables, self._chord, float(self.options.tolerance),
                   int(self.options.max_iterations), RowsOut(*rows.arrays()))
        if B and rows.status.max() > K.NON_FINITE:
            _raise_bad_row(D, T, int(np.flatnonzero(rows.status > K.NON_FINITE)[0]))
        return rows

    def _message(self, rows: _Rows, r: int) -> str:
        status = int(rows.status[r])
        if status == K.OK:
            return "converged"
        if status == K.INFEASIBLE:
            if np.any(self._lay.compliance == 0.0):
                return ("held wires cannot all be met: the pulls need a wire to stretch but it is "
                        f"inextensible (pull mismatch {rows.residual[r] / MM:.3g} mm)")
            return f"the wire tensions do not meet the pulls (mismatch {rows.residual[r] / MM:.3g} mm)"
        if status == K.ITERATION_LIMIT:
            what = "Newton on the chord lengths" if self._chord else "the wire active set"
            return f"no equilibrium within max_iterations = {self.options.max_iterations} ({what})"
        if status == K.FOLDED:
            i, k = self._tightest_fold(rows.b[r])
            lay = self._lay
            kappa = lay.geo_rate[k] * math.hypot(*rows.b[r, 2 * k : 2 * k + 2])
            return (f"wire {i + 1} would fold back on itself: section {k + 1} bends at {kappa:.4g} 1/m, "
                    f"tighter than its routing radius {self.catheter.wires[i].routing_radius / MM:g} mm "
                    "allows (the chord between its holes would pass through the backbone)")
        return "non-finite result: the actuation is too large for floating point"

    def _tightest_fold(self, b: NDArray[np.float64]) -> tuple[int, int]:
        """(wire, section) of the smallest fold margin ``1 - rate_k r_i.b_k``."""
        lay = self._lay
        bs = b.reshape(-1, 2)
        margin = 1.0 - lay.geo_rate[None, :] * (lay.offsets @ bs.T)  # (n_w, n_sec)
        margin[np.arange(lay.n_sec)[None, :] > lay.wire_sec[:, None]] = np.inf
        i, k = np.unravel_index(int(np.argmin(margin)), margin.shape)
        return int(i), int(k)

    def _solve(self, actuation: Actuation, control: WireControl, guess: Guess) -> Shape:
        D = np.where(control.displaced, control.value, np.nan)[None]
        T = np.where(control.tensioned, control.value, np.nan)[None]
        return self._shape(self._solve_rows(D, T), 0)

    def _shape(self, rows: _Rows, r: int) -> Shape:
        """The full :class:`Shape` of row r."""
        lay = self._lay
        b = rows.b[r]
        q = lay.query
        Pq, Rq = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
        K.walk(b, self._pieces, q, Pq, Rq)
        P, R = np.empty_like(Pq), np.empty_like(Rq)
        P[lay.query_order], R[lay.query_order] = Pq, Rq
        n = len(lay.s)
        positions, rotations = P[:n], R[:n]
        # the material curvature of the beam law (theta / L_flex in the gaps), see the docstring
        bs = b.reshape(-1, 2)[lay.sample_sec]
        rate = lay.sample_strain_rate
        with np.errstate(over="ignore", invalid="ignore"):  # a non-finite answer is flagged by the gate
            curvatures = np.column_stack([-rate * bs[:, 1], rate * bs[:, 0], np.zeros(n)])
        paths = tuple(positions[f] + rotations[f] @ self._offsets3[i] for i, f in enumerate(lay.wire_faces))
        D = np.abs(rows.displacements[r][~np.isnan(rows.displacements[r])])
        delta = self._lay.inside - rows.wire_lengths[r]
        return assemble(
            model=self.name,
            catheter=self.catheter,
            s=lay.s.copy(),
            positions=positions,
            rotations=rotations,
            disk_positions=P[n:],
            disk_rotations=R[n:],
            wire_paths=paths,
            wire_lengths=rows.wire_lengths[r].copy(),
            wire_displacements=rows.displacements[r].copy(),
            wire_tensions=rows.tensions[r].copy(),
            wire_slack=rows.slack[r].copy(),
            bending_angles=rows.bending_angles[r].copy(),
            bending_directions=rows.bending_directions[r].copy(),
            curvatures=curvatures,
            info=SolverInfo(
                converged=bool(rows.status[r] == K.OK),
                iterations=int(rows.iterations[r]),
                residual=float(rows.residual[r]),
                tolerance=1e-9 + 1e-9 * float(max(D.max(initial=0.0), np.abs(delta).max(initial=0.0))),
                message=self._message(rows, r),
                extra={"bend_vectors": b.reshape(-1, 2).copy(),
                       "unfolded_bending_angles": np.hypot(b[0::2], b[1::2])},
            ),
        )

    def _batch_warnings(self, rows, over: set, redone: dict, D, T):
        """Each row's warnings, spelled out when read: a re-solved row's from its solve, a
        plausible row that is not clean (past 180 deg in all, disk rims close) from its single
        solve then, a clean row over a strain limit the gate's strain warnings
        (``_gate.strain_warnings``), else none."""
        from .._gate import strain_warnings
        from ..base import LazyRows

        cat = self.catheter

        def make(r: int) -> tuple[str, ...]:
            if r in redone:
                return redone[r]
            if not rows.clean[r]:  # plausible (else it was re-solved): the gate's warnings now
                shape, _ = self._single(D[0 if len(D) == 1 else r], T[0 if len(T) == 1 else r])
                return tuple(shape.info.warnings)
            if r in over:
                return tuple(strain_warnings(cat, float(rows.max_strain[r]), rows.tensions[r]))
            return ()

        return LazyRows(rows.clean.shape[0], make)

    def _over_strain_limits(self, rows) -> NDArray[np.int64]:
        """Clean rows whose backbone or wire strain exceeds the design's elastic limit (they get
        the gate's strain warnings here; vectorized)."""
        cat = self.catheter
        over = np.zeros(rows.clean.shape[0], dtype=bool)
        limit = cat.backbone.material.elastic_strain_limit
        if limit is not None:
            over |= rows.max_strain > limit
        for i, w in enumerate(cat.wires):
            if w.elastic_strain_limit is not None and math.isfinite(w.axial_stiffness):
                over |= rows.tensions[:, i] / w.axial_stiffness > w.elastic_strain_limit
        return np.flatnonzero(over & rows.clean)

    def _solve_modes(self, mode: NDArray[np.int64], D: NDArray, T: NDArray) -> _Rows:
        """Kernel rows for control modes (B, n_w) with values in D and T (used by the rod
        models for a first guess of the tensions; no plausibility gate)."""
        return self._solve_rows(np.where(mode == DISPLACEMENT, D, np.nan), np.where(mode == TENSION, T, np.nan))

    # --- batch -----------------------------------------------------------------------------
    def solve_batch(
        self,
        displacements: ArrayLike | None = None,
        tensions: ArrayLike | None = None,
        *,
        tip_forces: ArrayLike | None = None,
        tip_moments: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
    ) -> ConstantCurvatureBatch:
        """Solve many actuations at once; row b of every array is one :class:`Actuation`.

        Parameters
        ----------
        displacements, tensions : array_like, shape (B, n_wires) or (n_wires,)
            As in :class:`Actuation`: NaN = not controlled that way; each row may mix pull,
            tension and free wires as it likes.
        tip_forces, tip_moments, gravity
            Refused unless zero / None: this model takes no external loads.

        Returns
        -------
        ConstantCurvatureBatch
            Every row equals :meth:`solve` of the same actuation, its verdict included: a row
            is converged exactly when that solve passes the plausibility gate, with the same
            reason and warnings otherwise. Never raises for a row; bad input raises
            :class:`ModelInputError`.

        Notes
        -----
        One compiled kernel solves every row in closed form (arc routing: ``b = K^-1 A^T w``
        with the held wires' tensions from a small linear complementarity problem) or by Newton
        (chord routing), in parallel, and checks each row against the gate's thresholds with a
        margin. A row that is not clear of its checks (not converged, near a fold, a tension
        near its limit ...) is solved again through :meth:`solve`, whose gate then gives its
        verdict, reason and warnings: such rows cost a full single solve each. A row clear of
        the checks but where a warning may apply (past 180 deg in all, so a section may read
        past 180 deg or the backbone touch itself; disks close to touching) is converged; its
        warnings are made from its single solve when they are read, so a caller that needs only
        tips (the IK's table of starts) does not pay for them.
        """
        self._refuse_loads(tip_forces, tip_moments, gravity)
        D, T = _batch_controls(self.catheter.wire_count, displacements, tensions)
        start = time.perf_counter()
        rows = self._solve_rows(D, T)
        B = rows.clean.shape[0]
        share = (time.perf_counter() - start) / max(B, 1)
        # plausible rows are converged (the gate's checks pass with a margin; a row that is not
        # also clean has its warnings made from its single solve when they are read); the
        # others are re-solved now for the gate's verdict and reason
        converged = rows.plausible
        solve_time = np.broadcast_to(share, (B,))
        redo = np.flatnonzero(~rows.plausible)
        reasons: list[str] | tuple[str, ...] = ("",) * B
        over = set(self._over_strain_limits(rows).tolist())
        redone: dict[int, tuple[str, ...]] = {}
        if redo.size:
            reasons = list(reasons)
            solve_time = np.full(B, share)
            for r in redo:
                shape, reason = self._single(D[0 if len(D) == 1 else r], T[0 if len(T) == 1 else r])
                self._fill_row(rows, r, shape)
                converged[r] = shape.info.converged and not reason
                reasons[r] = "" if converged[r] else (reason or shape.info.message)
                redone[int(r)] = tuple(shape.info.warnings)
                solve_time[r] += shape.info.solve_time
        return ConstantCurvatureBatch(
            model=self.name,
            tip_positions=rows.tip_positions,
            tip_rotations=rows.tip_rotations,
            bending_angles=rows.bending_angles,
            bending_directions=rows.bending_directions,
            tensions=rows.tensions,
            displacements=rows.displacements,
            slack=rows.slack,
            converged=converged,
            reasons=tuple(reasons),
            warnings=self._batch_warnings(rows, over, redone, D, T),
            max_strain=rows.max_strain,
            solve_time=solve_time,
            wire_lengths=rows.wire_lengths,
            bend_vectors=rows.b.reshape(B, self._lay.n_sec, 2),
        )

    def _single(self, d: NDArray[np.float64], t: NDArray[np.float64]) -> tuple[Shape, str]:
        """:meth:`solve` of one batch row, flagged; a non-finite result comes back as its
        flagged shape and the error's text."""
        actuation = Actuation(displacements=d, tensions=t)
        try:
            return self.solve(actuation, on_failure="flag"), ""
        except ConvergenceError as exc:
            return exc.shape, str(exc)

    @staticmethod
    def _fill_row(rows: _Rows, r: int, shape: Shape) -> None:
        """Row r of the batch from a single solve (non-finite entries as NaN)."""
        def put(target: NDArray, value: NDArray) -> None:
            value = np.asarray(value, float)
            target[r] = np.where(np.isfinite(value), value, np.nan)

        put(rows.tip_positions, shape.tip_position)
        put(rows.tip_rotations, shape.tip_rotation)
        put(rows.bending_angles, shape.bending_angles)
        put(rows.bending_directions, shape.bending_directions)
        put(rows.tensions, shape.wire_tensions)
        put(rows.displacements, shape.wire_displacements)
        put(rows.wire_lengths, shape.wire_lengths)
        put(rows.b, shape.info.extra["bend_vectors"].ravel())
        rows.slack[r] = shape.wire_slack
        strain = shape.max_strain
        rows.max_strain[r] = strain if math.isfinite(strain) else math.nan

    def _refuse_loads(self, tip_forces, tip_moments, gravity) -> None:
        for value, what, name in ((tip_forces, "tip forces", "tip_forces"),
                                  (tip_moments, "tip moments", "tip_moments")):
            if value is not None and np.any(np.asarray(value, dtype=float) != 0.0):
                raise ModelInputError(f"model {self.name!r} does not support {what} (solve_batch "
                                      f"{name}); use a model that does, e.g. 'cosserat'")
        if gravity is not None:
            raise ModelInputError(f"model {self.name!r} does not support gravity (solve_batch gravity); "
                                  "use a model that does, e.g. 'cosserat'")

    # --- task-space derivatives ----------------------------------------------------------------
    def jacobian(
        self, actuation: Actuation, wrt: Literal["tensions", "displacements"] = "tensions",
        at: float | None = None, *, shape: Shape | None = None,
    ) -> NDArray[np.float64]:
        """Derivative of a backbone pose with respect to the wires, closed form, (6, n_wires).

        Parameters
        ----------
        actuation : Actuation
            The equilibrium to linearize about (any control; solved first).
        wrt : {"tensions", "displacements"}
            ``"tensions"``: every wire tension-controlled at the equilibrium's tensions; column j
            is the pose change per newton on wire j (m/N, rad/N). The beam law is linear in the
            tensions, so a wire that carries no tension (slack, free, or at 0 N) has the same
            column as a taut one: it is what taking up tension on it does (the derivative for
            a rising tension, the only side a wire allows).
            ``"displacements"``: every wire displacement-controlled at the equilibrium's pulls,
            with its set of taut wires (positive tension); column j is the pose change per metre
            of pull on wire j while the other taut wires hold their pulls (m/m, rad/m). A wire
            that carries no tension has a zero column: a small change of its pull only changes
            its slack (for a wire taut at exactly 0 N, such as a free one, this is the release
            side; pulling it would make it act, as ``wrt="tensions"`` describes). Where
            inextensible taut wires over-determine the bend, the pseudo-inverse is used (the limit
            of very stiff wires).
        at : float, optional
            Arc length along the backbone, m, in [0, L]; default the tip.
        shape : Shape, optional
            Accepted for the common signature; the closed form re-solves the (cheap) rows.

        Returns
        -------
        ndarray, shape (6, n_wires)
            Rows 0-2: position derivative (base frame); rows 3-5: rotation derivative as a
            base-frame rotation vector ``dphi`` with ``R(x + dx) = exp([dphi]x) R(x)``.

        Raises
        ------
        ModelInputError
            Bad ``wrt`` or ``at``, or an actuation this model refuses.
        ConvergenceError
            The equilibrium itself is not converged (no derivative of a flagged answer).

        Notes
        -----
        Chain rule through the closed form: the pose's derivative with respect to the bend
        vectors (the arcs' SE(3) derivatives, :func:`._kernels.pose_jacobian`) times the bend's
        derivative with respect to the wires, ``db/dtau = K_t^-1 J^T`` with ``J = dDelta/db``
        and the tangent stiffness ``K_t = K - sum_i tau_i d2 Delta_i / db2`` (``K`` for arc
        routing, where Delta is linear), and for pulls ``db/dd_S = K_t^-1 J_S^T (J_S K_t^-1
        J_S^T + C_S)^-1`` over the taut set S.
        """
        if wrt not in ("tensions", "displacements"):
            raise ModelInputError(f"model {self.name!r}: wrt must be 'tensions' or 'displacements', got {wrt!r}")
        L = self.catheter.length
        s = L if at is None else _arc_length(at, L)
        control = self.check_actuation(actuation)
        D = np.where(control.displaced, control.value, np.nan)[None]
        T = np.where(control.tensioned, control.value, np.nan)[None]
        rows = self._solve_rows(D, T)
        if not rows.clean[0]:
            self.solve(actuation)  # the gate's verdict: raises ConvergenceError if flagged
        b, tau = rows.b[0], rows.tensions[0]
        lay = self._lay
        Jpose = np.empty((6, lay.n_b))
        K.pose_jacobian(b, self._pieces, float(s), Jpose)
        Jd, H = self._shortening_jacobian(b, tau)
        Kt = np.diag(1.0 / lay.kinv) - H
        if wrt == "tensions":
            db = np.linalg.solve(Kt, Jd.T)
        else:
            taut = tau > 0.0
            db = np.zeros((lay.n_b, lay.n_wires))
            if np.any(taut):
                X = np.linalg.solve(Kt, Jd[taut].T)
                G = Jd[taut] @ X + np.diag(lay.compliance[taut])
                db[:, taut] = X @ np.linalg.pinv(G, hermitian=True)
        return Jpose @ db

    def compliance(self, actuation: Actuation, *, at: float | None = None,
                   shape: Shape | None = None) -> NDArray[np.float64]:
        """Not available: this model takes no tip loads (ModelInputError)."""
        raise ModelInputError(
            f"model {self.name!r} takes no tip loads, so it has no tip compliance; use a model "
            "that does, e.g. 'cosserat' or 'disk'"
        )

    def _shortening_jacobian(self, b: NDArray[np.float64], tau: NDArray[np.float64]):
        """``J = dDelta/db`` (n_w, n_b) and ``H = sum_i tau_i d2 Delta_i / db2`` (n_b, n_b)."""
        lay = self._lay
        if not self._chord:
            return lay.A, np.zeros((lay.n_b, lay.n_b))
        delta, Jd, H = self._chords(b, tau)
        return Jd, H

    def _chords(self, b, tau):
        lay = self._lay
        delta, Jd, H = np.empty(lay.n_wires), np.empty((lay.n_wires, lay.n_b)), np.empty((lay.n_b, lay.n_b))
        terms = K.chord_scratch(len(self._types))
        K.chord_shortening(np.ascontiguousarray(b, dtype=float), np.ascontiguousarray(tau, dtype=float),
                           self._wires, self._types, self._pieces, lay.unguided, delta, Jd, H, terms)
        return delta, Jd, H

    def wire_shortening(self, b: ArrayLike) -> NDArray[np.float64]:
        """Delta (B, n_wires): path shortening for bend vectors b (B, 2 n_sections), m."""
        b = np.atleast_2d(np.asarray(b, dtype=float))
        if not self._chord:
            return b @ self._lay.A.T
        zero = np.zeros(self._lay.n_wires)
        return np.array([self._chords(row, zero)[0] for row in b])

    # --- inverse -----------------------------------------------------------------------------
    def inverse_bend(self, targets: Sequence[BendTarget], **kwargs) -> InverseSolution:
        """Closed-form inverse: per-section bends -> wire displacements and tensions.

        Each section's target sets its bend vector (the paper's configuration space); the
        displacements follow from eqs. (5)-(7) (or the chords), plus each wire's stretch. The
        tensions are the non-negative set that produces those bends by the linear beam law,
        ``K b = J^T tau``, with as few wires as possible (one wire, or the two adjacent ones).
        A section without a target stays straight; ``section=None`` means every section bends
        alike toward the same direction, sharing the total angle in proportion to flexible length.
        """
        if kwargs:
            raise ModelInputError(f"model {self.name!r}: inverse_bend takes no options {sorted(kwargs)}")
        from scipy.optimize import nnls  # here, not at import: scipy.optimize takes 0.4 s to load

        lay = self._lay
        b = self.bend_vectors_from_targets(targets)
        zero = np.zeros(lay.n_wires)
        J = self._shortening_jacobian(b, zero)[0]
        rhs = b / lay.kinv
        tau, res = nnls(J.T, rhs)
        scale = max(np.linalg.norm(rhs), 1e-30)
        delta = self.wire_shortening(b[None])[0]
        displacements = wire_displacements(False, np.nan, delta, lay.compliance * tau)  # none held
        check = self.solve(Actuation(tensions=tau), on_failure="flag")
        reached = check.info.extra["bend_vectors"]
        err = float(np.max(np.abs(reached - b.reshape(-1, 2)), initial=0.0))
        reachable = res <= 1e-9 * scale
        reason = "exact" if reachable else (
            "target not reachable with non-negative tensions of this design's wires (e.g. a "
            "direction no wire pair spans); nearest tensions returned"
        )
        return InverseSolution(
            success=bool(reachable and err < 1e-9 and check.info.converged),
            tensions=tau,
            displacements=displacements,
            shape=check,
            iterations=1,
            residual=err,
            tolerance=1e-9,
            reason=reason if check.info.converged else check.info.message,
        )

    def bend_vectors_from_targets(self, targets: Sequence[BendTarget]) -> NDArray[np.float64]:
        """Targets -> flat bend vector (2 n_sections,), refusing duplicates or bad sections."""
        n_sec = self._lay.n_sec
        b = np.zeros((n_sec, 2))
        seen: set[int] = set()
        for t in targets:
            if t.section is None:
                share = self.catheter.flexible_lengths / self.catheter.flexible_length
                b[:] = bend_vector(t.angle * share, np.full(n_sec, t.direction))
                seen.update(range(n_sec))
                continue
            if not 0 <= t.section < n_sec:
                raise ModelInputError(f"target section {t.section + 1} does not exist (the design has {n_sec})")
            if t.section in seen:
                raise ModelInputError(f"target section {t.section + 1} given twice")
            seen.add(t.section)
            b[t.section] = bend_vector(t.angle, t.direction)
        return b.ravel()

    @property
    def layout(self) -> Layout:
        """The design tables the kernels read (read-only)."""
        return self._lay


# --- input helpers -----------------------------------------------------------------------------
def _arc_length(at: float, length: float) -> float:
    try:
        s = float(at)
    except (TypeError, ValueError):
        raise ModelInputError(f"at must be an arc length in m, got {at!r}") from None
    if not (math.isfinite(s) and 0.0 <= s <= length * (1.0 + 1e-12)):
        raise ModelInputError(f"at = {s!r} m must lie on the backbone, in [0, {length:g}] m")
    return min(s, length)


def _batch_controls(n_w: int, displacements: ArrayLike | None, tensions: ArrayLike | None):
    """(B or 1, n_w) float arrays of pulls and tensions, NaN where not controlled.

    Only shapes are checked here; the kernel checks the values as it reads them (one pass over
    the data instead of four) and :func:`_raise_bad_row` names the first bad entry.
    """

    def rows(value: ArrayLike | None, name: str) -> NDArray[np.float64]:
        if value is None:
            return np.full((1, n_w), np.nan)
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelInputError(f"solve_batch: {name} must be numbers, got {type(value).__name__}") from None
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != n_w:
            raise ModelInputError(f"solve_batch: {name} must have shape (B, {n_w}), got {np.shape(value)}")
        return np.ascontiguousarray(arr)

    D, T = rows(displacements, "displacements"), rows(tensions, "tensions")
    if D.shape[0] != T.shape[0] and 1 not in (D.shape[0], T.shape[0]):
        raise ModelInputError(f"solve_batch: the arrays have different batch sizes {D.shape[0]} and {T.shape[0]}")
    if 0 in (D.shape[0], T.shape[0]):  # an empty batch
        D, T = D[:0], T[:0]
    return D, T


def _raise_bad_row(D: NDArray[np.float64], T: NDArray[np.float64], r: int) -> None:
    """The ModelInputError for the first bad entry of batch row r."""
    d, t = D[0 if len(D) == 1 else r], T[0 if len(T) == 1 else r]
    for i in range(len(d)):
        if np.isinf(d[i]):
            raise ModelInputError(f"solve_batch: displacements[{r}, {i}] is {d[i]}; give finite values "
                                  "(NaN = not controlled this way)")
        if np.isinf(t[i]) and t[i] > 0:
            raise ModelInputError(f"solve_batch: tensions[{r}, {i}] is {t[i]}; give finite values "
                                  "(NaN = not controlled this way)")
        if t[i] < 0:
            raise ModelInputError(f"solve_batch: tensions[{r}, {i}] = {t[i]:g} N, but tensions must be "
                                  ">= 0 N (a wire cannot push)")
        if not np.isnan(d[i]) and not np.isnan(t[i]):
            raise ModelInputError(f"solve_batch: row {r}, wire {i + 1} has both a displacement and a "
                                  "tension; give one")
    raise ModelInputError(f"solve_batch: row {r} is not a valid actuation")
