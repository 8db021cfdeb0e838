"""The layout structs of the cosserat kernels (:mod:`._kernels`): named tuples that carry the
rod, a resolution level, the batch's rows, the settings, a row's warm start and the output
arrays into numba as one argument each, and the functions that allocate them (the only place
their sizes are decided)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._rod_kernels import STATE_SIZE
from .._strategy_rows import FREE_WIRE, PULL_CONTROL, TENSION_CONTROL, Settings, WarmRow  # noqa: F401
from .._strategy_rows import no_warm as _no_warm

__all__ = ["NO_FRICTION", "Detail", "Level", "Rod", "RowOutputs", "Rows", "Settings", "WarmRow", "last_row_outputs",
           "no_last_row_outputs", "no_warm", "row_outputs"]

#: base-moment unknowns of the shooting problem (m(s0) has three components)
MOMENT_UNKNOWNS = 3
#: no wire friction in any row (``Rows.span_factor``)
NO_FRICTION = np.zeros((0, 0, 0))


class Rod(NamedTuple):
    """The level-independent rod and wires of :func:`solve_rows` (wires sorted where the
    integrator wants them, ``position``: design index -> sorted; per-wire data in design order)."""

    span_len: np.ndarray
    span_rigid: np.ndarray
    span_nw: np.ndarray
    point_force: np.ndarray  # (n_spans, 3), N, at each span's end
    kse: np.ndarray
    kbt: np.ndarray
    f: np.ndarray  # (3,) distributed force, N/m
    offsets: np.ndarray  # (n_wires, 3) sorted
    position: np.ndarray  # (n_wires,) int64
    straight: np.ndarray  # wire length inside the catheter beyond s0, straight, m (design order)
    compliance: np.ndarray  # m/N (design order)
    pull_scale: np.ndarray  # N/m (design order)
    radius: float  # backbone outer radius, m (the bending strain)
    lever: float  # catheter length, m (residual scale and rotation error weight)


class Level(NamedTuple):
    """One resolution level's steps per span and the sample row of each span's start."""

    span_steps: np.ndarray
    span_row: np.ndarray


class Detail(NamedTuple):
    """The fine level's sample rows: how many, the section ends, wires present, rows skipped
    by the strain maximum."""

    rows: int
    section_rows: np.ndarray
    row_tendons: np.ndarray
    row_skip: np.ndarray


class Rows(NamedTuple):
    """The batch: per row b, the straight-rod base moment ``x0`` (3), each wire's control
    ``mode`` (:data:`FREE_WIRE`, :data:`PULL_CONTROL`, :data:`TENSION_CONTROL`) and ``command``
    (N or m), the cold tensions for held wires ``cold`` (N), the start state ``y_start`` (18),
    the tip moment ``m_tip`` (3), the loads ``loads`` the sweep predictor compares and the
    wire friction ``span_factor`` (rows, n_spans, n_wires sorted: the tension factor of each
    wire in each span, :meth:`._constants.CosseratConstants.span_factors`; empty: none)."""

    x0: np.ndarray
    mode: np.ndarray
    command: np.ndarray
    cold: np.ndarray
    y_start: np.ndarray
    m_tip: np.ndarray
    loads: np.ndarray
    span_factor: np.ndarray = NO_FRICTION


class RowOutputs(NamedTuple):
    """What :func:`solve_rows` writes per row; only :func:`row_outputs` sizes it.

    Coarse and fine guesses (base moment, every wire's tension), status, iterations, packed
    evaluations, slack-set rounds at the fine level, error estimate, tip position and frame,
    section-end frames, wire path lengths (sorted wires), largest bending strain, tensions and
    taut flags (design order).
    """

    xc: np.ndarray
    xf: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    evaluations: np.ndarray
    rounds: np.ndarray
    estimate: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    section_rotations: np.ndarray
    lengths: np.ndarray
    strain: np.ndarray
    tensions: np.ndarray
    taut: np.ndarray


def row_outputs(rows: int, wire_count: int, section_count: int) -> RowOutputs:
    """The output arrays of :func:`solve_rows` for ``rows`` rows (NaN until a row is solved)."""
    nan = np.nan
    n_g = MOMENT_UNKNOWNS + wire_count
    return RowOutputs(
        np.zeros((rows, n_g)), np.zeros((rows, n_g)), np.zeros(rows, np.int64),
        np.zeros(rows, np.int64), np.zeros(rows, np.int64), np.zeros(rows, np.int64), np.full(rows, np.inf),
        np.full((rows, 3), nan),
        np.full((rows, 3, 3), nan), np.full((rows, section_count, 3, 3), nan), np.full((rows, wire_count), nan),
        np.full(rows, nan), np.full((rows, wire_count), nan), np.zeros((rows, wire_count), dtype=np.bool_),
    )


def last_row_outputs(fine_rows: int, wire_count: int) -> tuple[np.ndarray, np.ndarray]:
    """``(samples_out, J_out)`` of :func:`solve_rows`: the last row's fine samples (fine_rows,
    STATE_SIZE) and its coarse and fine Jacobians (2, n, n), n = 3 + n_wires (the leading
    3 + taut block is written)."""
    n = MOMENT_UNKNOWNS + wire_count
    return np.empty((fine_rows, STATE_SIZE)), np.zeros((2, n, n))


def no_last_row_outputs() -> tuple[np.ndarray, np.ndarray]:
    """``(samples_out, J_out)`` for a batch that keeps none of the last row's detail."""
    return np.empty((0, STATE_SIZE)), np.zeros((2, MOMENT_UNKNOWNS, MOMENT_UNKNOWNS))


def no_warm(wire_count: int) -> WarmRow:
    """A :class:`WarmRow` that says: start cold."""
    return _no_warm(MOMENT_UNKNOWNS, wire_count)
