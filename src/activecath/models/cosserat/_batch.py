"""The cosserat model's batches: many solves at once, rows in the numba batch driver
(:func:`._kernels.solve_rows`), chunks of consecutive rows on threads, rows the kernel cannot
settle re-solved one by one through the full strategy. A part of :class:`~.model.CosseratModel`
(a mixin: the methods read the model's layout and options)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._assemble import bends_between, wire_displacements
from .._threads import in_parallel
from ..base import (
    Actuation,
    BatchResult,
    ConvergenceError,
    ModelInputError,
    batch_arrays,
)
from . import _kernels as K

__all__ = ["BatchSolves"]


class BatchSolves:
    """:meth:`solve_batch` of :class:`~.model.CosseratModel`."""

    # --- many solves at once ---------------------------------------------------------------------
    def solve_batch(self, displacements=None, tensions=None, *, tip_forces=None, tip_moments=None,
                    gravity=None) -> BatchResult:
        """Many solves at once: every row in numba, in parallel over the batch.

        Rows under tension, pull or mixed control (tip loads and gravity allowed) are solved by
        :func:`._kernels.solve_rows`: chunks of consecutive rows in parallel, each row
        warm-started from the previous one of its chunk (its solution, slack set and
        Jacobians), at the coarse and the nominal level with the same error estimate and the
        same slack-wire rules as :meth:`solve`. A row goes through :meth:`solve` instead (the
        full strategy: cold start, refinement, continuation, the whole plausibility gate and
        its warnings) when it was not settled there (Newton failed, the slack set cycled, the
        levels disagree on it), its error estimate exceeds the tolerance, or its largest
        curvature makes a gate check or a warning possible (a wire folding, a section turning
        past 180 deg, disks touching, a strain limit). An actuated unguided wire sends the
        whole batch through :meth:`solve` (which refuses it row by row).
        """
        cat = self.catheter
        D, T, F, M, g = batch_arrays(cat.wire_count, displacements, tensions, tip_forces, tip_moments, gravity)
        actuated_unguided = self._unguided[None, :] & (np.isfinite(D) | (np.nan_to_num(T) > 0))
        if np.any(actuated_unguided):
            return super().solve_batch(displacements, tensions, tip_forces=tip_forces, tip_moments=tip_moments,
                                       gravity=gravity)
        if g is not None and cat.backbone.mass_per_length is None:
            raise ModelInputError("model 'cosserat': gravity needs backbone.density_kg_m3 in the design")
        import time

        start = time.perf_counter()
        B = D.shape[0]
        n = cat.wire_count
        lay = self.layout
        held = np.isfinite(D)
        pulled_rows = np.any(held, axis=1)
        T = np.nan_to_num(T)  # free wires carry no tension

        def row(b: int) -> Actuation:
            if pulled_rows[b]:
                return Actuation(displacements=D[b], tensions=np.where(held[b], np.nan, T[b]), tip_force=F[b],
                                 tip_moment=M[b], gravity=g)
            return Actuation(tensions=T[b], tip_force=F[b], tip_moment=M[b], gravity=g)

        if g is not None:
            f, point, y0 = self._loads(row(0))
        else:
            f, point, y0 = self._zero3, self._zero_points, self._y_base
        y_start = np.tile(y0, (B, 1))
        y_start[:, 12:15] = F + (f * (cat.length - lay.s0) + point.sum(axis=0))[None, :]
        # straight-shape moment balance, as _straight_moment, for every row
        v = (cat.length - lay.s0) * F
        if g is not None:
            v = v + (0.5 * (cat.length - lay.s0) ** 2 * f + (lay.disk_lever[:, None] * point).sum(axis=0))[None, :]
        X0 = np.column_stack([M[:, 0] - v[:, 1], M[:, 1] + v[:, 0], M[:, 2]])
        mode = np.where(held, K.PULL_CONTROL, K.TENSION_CONTROL).astype(np.int64)
        command = np.where(held, D, T)
        cold = np.zeros((B, n))
        if np.any(pulled_rows):
            # the cold start's tensions of a pulled row, as _cold_tensions (constant curvature)
            from ..constant_curvature import ConstantCurvatureModel

            sub = np.flatnonzero(pulled_rows)
            cc = ConstantCurvatureModel(cat).solve_batch(displacements=D[sub],
                                                         tensions=np.where(held[sub], np.nan, T[sub]))
            cold[sub] = np.nan_to_num(np.asarray(cc.tensions, dtype=float))
        # what the sweep predictor compares: the commands (pulls as equivalent tensions), the
        # tip force, the tip moment
        scaled = np.where(held, D * self._pull_scale[None, :], T)
        loads = np.ascontiguousarray(np.hstack([scaled[:, lay.order], y_start[:, 12:15], M]))
        rows = K.Rows(x0=X0, mode=mode, command=command, cold=cold, y_start=y_start, m_tip=M, loads=loads)
        out = K.row_outputs(B, n, len(cat.sections))
        no_samples, no_J2 = K.no_last_row_outputs()
        rod = self._kernel_rod(f, point)
        coarse, fine, detail = self._kernel_levels()
        settings = self._kernel_settings(True)
        warm = K.no_warm(n)

        def run(first: int, last: int) -> None:
            K.solve_rows(rows, rod, coarse, fine, detail, settings, first, last, warm, out, no_samples, no_J2)

        in_parallel(run, B)
        elapsed = time.perf_counter() - start
        status, tip_p, sec_R, strain = out.status, out.tip_position, out.section_rotations, out.strain
        tau = np.where(np.isfinite(out.tensions), out.tensions, 0.0)
        lengths = out.lengths[:, lay.position] + lay.s0
        redo = (status != 2) | ~np.all(np.isfinite(tip_p), axis=1) | ~np.all(lengths > 0, axis=1)
        redo |= self._batch_needs_full_gate(strain, tau, tip_p)
        # per-section bends from the frames at the section ends (base frame = identity)
        prev = np.concatenate([np.broadcast_to(np.eye(3), (B, 1, 3, 3)), sec_R[:, :-1]], axis=1)
        theta, beta = bends_between(prev, sec_R)
        shortening = self._straight[None, :] - lengths
        slack = held & ~out.taut
        tau = np.where(slack, 0.0, tau)
        result = dict(
            tip_positions=tip_p, tip_rotations=out.tip_rotation, bending_angles=theta, bending_directions=beta,
            tensions=tau, displacements=wire_displacements(held, D, shortening, self._compliance[None, :] * tau),
            wire_lengths=lengths, max_strain=strain, solve_time=np.full(B, elapsed / max(B, 1)),
        )
        converged = np.ones(B, dtype=bool)
        reasons = [""] * B
        warnings: list[tuple[str, ...]] = [()] * B
        again = np.flatnonzero(redo)
        if again.size:
            # these rows go through the full strategy, one by one, warm-started along the way
            shapes, why, previous = [], [], None
            for b in again:
                try:
                    shape = self.solve(row(b), initial_guess=previous, on_failure="flag")
                    why.append("")
                except ConvergenceError as exc:
                    shape = None
                    why.append(str(exc))
                shapes.append(shape)
                if shape is not None and shape.info.converged:
                    previous = shape
            sub = BatchResult.from_shapes(self.name, shapes, cat, why)
            for key in result:
                result[key][again] = getattr(sub, key)
            slack[again] = sub.slack
            converged[again] = sub.converged
            for j, b in enumerate(again):
                reasons[b] = sub.reasons[j]
                warnings[b] = sub.warnings[j]
        return BatchResult(model=self.name, slack=slack, converged=converged, reasons=tuple(reasons),
                           warnings=tuple(warnings), **result)

    def _batch_needs_full_gate(self, strain, T, tip_p) -> NDArray[np.bool_]:
        """Rows whose largest curvature makes a gate check or a warning possible (they are
        solved again by :meth:`solve`); see :meth:`solve_batch`."""
        cat = self.catheter
        kappa = np.nan_to_num(strain, nan=np.inf) / cat.backbone.outer_radius
        limits = [1.0 / cat.wire_radii.max()]  # a wire can fold only where kappa r >= 1
        limits.append(math.pi / max(s.length for s in cat.sections))  # a section may turn past 180 deg
        # consecutive disks touch where the bend per gap closes it at the rim: kappa d / 2 >= 1
        limits.append(2.0 / max(s.disk_diameter for s in cat.sections))
        need = kappa >= 0.5 * min(limits)
        lim = cat.backbone.material.elastic_strain_limit
        if lim is not None:
            need |= strain >= 0.5 * lim
        for i, w in enumerate(cat.wires):
            if w.max_tension is not None:
                need |= T[:, i] > w.max_tension
            if w.elastic_strain_limit is not None and math.isfinite(w.axial_stiffness):
                need |= T[:, i] / w.axial_stiffness > w.elastic_strain_limit
        need |= np.linalg.norm(tip_p, axis=1) > cat.length * (1.0 + 1e-3)
        return need

