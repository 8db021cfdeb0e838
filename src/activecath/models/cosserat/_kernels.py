"""Numba kernels of the ``cosserat`` model: the shooting residual and its entry into the
strategy's row driver.

The rod is the shared segment kernel (:func:`.._rod_kernels.integrate_spans`, Antman's
Cosserat rod with Rucker & Webster's tendon routing written for the total wrench of a cut;
the equations and their numbering are in that module). This module adds the shooting
problem on top of it:

- unknowns ``x = (m(s0), tau_q)``: the total moment at the base plate's upper face (3) and
  the tension of every taut pull-controlled wire q;
- residual (all in N): ``(m(L) - M_tip) / L`` (the free-end moment condition, Rucker & Webster
  2011 eq. (17) for the total wrench) and, for each unknown tension, the pull error as an
  equivalent tension ``k_q (straight - path + c_q tau_q - d_q)`` with ``k_q = EI / (r_q^2 L_q)``
  (the stiffness the wire sees when it bends the catheter alone), ``c_q`` the wire's compliance;
- its Jacobian: the forward sensitivities of the RK4 map (exact derivative of the discrete
  scheme, see :func:`.._rod_kernels.integrate_spans`).

Rows of load cases (a batch, or one row: the single solve's fast lane) are solved by the
strategy's row driver (:func:`.._strategy_rows.drive`: row loop, warm starts and predictor,
two-level error control, slack-set rounds, the shared Newton of :mod:`.._newton`);
:func:`solve_rows` hands it this model's :func:`_evaluate` (the residual of a row) and
:func:`_report` (what a converged row reports: tip pose, section frames, strain).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import _strategy_rows as SR
from .._rod_kernels import STATE_SIZE, integrate_spans, tendon_constitutive_newton

__all__ = ["Detail", "Level", "Rod", "RowOutputs", "Rows", "Settings", "WarmRow", "last_row_outputs",
           "no_last_row_outputs", "no_warm", "residual", "row_outputs", "shoot", "solve_rows"]

from ._structs import (  # noqa: F401 (the kernels' layout structs, re-exported for the model)
    FREE_WIRE,
    MOMENT_UNKNOWNS,
    NO_FRICTION,
    PULL_CONTROL,
    TENSION_CONTROL,
    Detail,
    Level,
    Rod,
    RowOutputs,
    Rows,
    Settings,
    WarmRow,
    last_row_outputs,
    no_last_row_outputs,
    no_warm,
    row_outputs,
)


@njit(cache=True, error_model="numpy", inline="always")
def shoot(
    x, tensions, unknown, y_start, span_len, span_steps, span_rigid, span_nw, span_row,
    point_force, kse, kbt, f, offsets, want_sens, samples, lengths, dlengths, span_factor,
):
    """Integrate a tendon-routed rod over all spans for shooting unknowns ``x``.

    ``x = (m(s0)[3], tension of each wire in unknown[...])``; ``tensions`` holds the known
    tensions (wires sorted so that the wires present in a span come first: span j uses
    ``offsets[:span_nw[j]]``). Rigid spans use :func:`rigid_transfer`. ``point_force[j]`` is
    applied at the end of span j (n drops by it). ``samples`` (rows, 18) gets span j's states
    from row ``span_row[j]`` (or pass (0, 18)). ``lengths``/``dlengths`` are overwritten.
    ``span_factor`` (n_spans, n_wires sorted), or (0, n) for none: wire friction, the tension
    of wire i in span j is ``tau_i * span_factor[j, i]`` (tau_i at the puller; the capstan law
    along the routing, :class:`..base.WireFriction`): the total wrench is unchanged by it (the
    friction forces are internal), only its split into backbone and wires is.
    Returns (y_end, Y_end) with Y = dy/dx.
    """
    nu = unknown.shape[0]
    k = 3 + nu if want_sens else 0
    nw = offsets.shape[0]
    tau = tensions.copy()
    for q in range(nu):
        tau[unknown[q]] = x[3 + q]
    dtau = np.zeros((nw, k))
    if want_sens:
        for q in range(nu):
            dtau[unknown[q], 3 + q] = 1.0
    y = y_start.copy()
    for a in range(3):
        y[15 + a] = x[a]
    Y = np.zeros((STATE_SIZE, k))
    if want_sens:
        for a in range(3):
            Y[15 + a, a] = 1.0
    for i in range(nw):
        lengths[i] = 0.0
        for j in range(dlengths.shape[1]):
            dlengths[i, j] = 0.0
    if span_factor.shape[0] == 0:
        integrate_spans(
            y, Y, span_len, span_steps, span_rigid, span_nw, span_row, point_force, kse, kbt, f,
            np.zeros(3), offsets, tau, dtau, samples, lengths, dlengths,
        )
        return y, Y
    # with friction: span by span, each with its own tensions (and their sensitivities)
    tau_j = np.empty(nw)
    dtau_j = np.empty((nw, k))
    for j in range(span_len.shape[0]):
        for i in range(nw):
            tau_j[i] = tau[i] * span_factor[j, i]
            for c in range(k):
                dtau_j[i, c] = dtau[i, c] * span_factor[j, i]
        integrate_spans(
            y, Y, span_len[j:j + 1], span_steps[j:j + 1], span_rigid[j:j + 1], span_nw[j:j + 1],
            span_row[j:j + 1], point_force[j:j + 1], kse, kbt, f, np.zeros(3), offsets, tau_j, dtau_j,
            samples, lengths, dlengths,
        )
    return y, Y


@njit(cache=True, error_model="numpy", inline="always")
def residual(x, tensions, unknown, y_start, geometry, level, loads, want_sens, samples, m_tip, lever, pull,
             span_factor):
    """Scaled shooting residual and its Jacobian (see ``CosseratModel`` Notes for scaling).

    r[0:3] = (m(L) - m_tip) / lever (N); r[3 + q] = pull_scale[q] * (straight - path +
    compliance * tension - pull_target) for each unknown-tension wire q (N).

    The arguments of :func:`shoot` come in tuples: ``geometry = (span_len, span_rigid,
    span_nw, kse, kbt, offsets)`` (the rod and its sorted wires), ``level = (span_steps,
    span_row)``, ``loads = (point_force, f)``; ``pull = (pull_target, compliance, straight,
    pull_scale)`` of the unknown-tension wires.
    """
    span_len, span_rigid, span_nw, kse, kbt, offsets = geometry
    span_steps, span_row = level
    point_force, f = loads
    pull_target, compliance, straight, pull_scale = pull
    nu = unknown.shape[0]
    nw = offsets.shape[0]
    k = 3 + nu if want_sens else 0
    lengths = np.zeros(nw)
    dlengths = np.zeros((nw, k))
    y, Y = shoot(
        x, tensions, unknown, y_start, span_len, span_steps, span_rigid, span_nw, span_row,
        point_force, kse, kbt, f, offsets, want_sens, samples, lengths, dlengths, span_factor,
    )
    r = np.empty(3 + nu)
    J = np.zeros((3 + nu, 3 + nu))
    for a in range(3):
        r[a] = (y[15 + a] - m_tip[a]) / lever
        if want_sens:
            for j in range(k):
                J[a, j] = Y[15 + a, j] / lever
    for q in range(nu):
        i = unknown[q]
        r[3 + q] = pull_scale[q] * (straight[q] - lengths[i] + compliance[q] * x[3 + q] - pull_target[q])
        if want_sens:
            for j in range(k):
                J[3 + q, j] = -pull_scale[q] * dlengths[i, j]
            J[3 + q, 3 + q] += pull_scale[q] * compliance[q]
    return r, J, y, lengths




@njit(cache=True, error_model="numpy")
def _bend_strain_max(samples, tendon_counts, offsets, tau, kse, kbt, radius, skip):
    """Largest |u_bend| * radius over sample states (the tendon constitutive law solved at each,
    by :func:`.._rod_kernels.tendon_constitutive_newton`, each sample's Newton started from the
    previous sample's strains); rows with ``skip`` are left out (rigid pieces carry no
    curvature; repeated span starts)."""
    best = 0.0
    A = np.zeros((6, 6))
    g = np.zeros(6)
    vu = np.zeros(6)
    nb = np.zeros(3)
    mb = np.zeros(3)
    v = np.zeros(3)
    u = np.zeros(3)
    have = False
    for q in range(samples.shape[0]):
        if skip[q]:
            continue
        y = samples[q]
        for a in range(3):
            sn = 0.0
            sm = 0.0
            for i in range(3):
                sn += y[3 + 3 * i + a] * y[12 + i]
                sm += y[3 + 3 * i + a] * y[15 + i]
            nb[a] = sn
            mb[a] = sm
        na = tendon_counts[q]
        ttot = 0.0
        for i in range(na):
            ttot += tau[i]
        if not have:
            v[0] = nb[0] / kse[0]
            v[1] = nb[1] / kse[1]
            v[2] = (nb[2] - ttot) / kse[2] + 1.0
            u0 = mb[0]
            u1 = mb[1]
            for i in range(na):
                u0 -= tau[i] * offsets[i, 1]
                u1 += tau[i] * offsets[i, 0]
            u[0] = u0 / kbt[0]
            u[1] = u1 / kbt[1]
            u[2] = mb[2] / kbt[2]
            have = True
        if na == 0 or ttot == 0.0:
            for a in range(3):
                v[a] = nb[a] / kse[a] + (1.0 if a == 2 else 0.0)
                u[a] = mb[a] / kbt[a]
        else:
            for a in range(3):
                vu[a] = v[a]
                vu[3 + a] = u[a]
            tendon_constitutive_newton(nb, mb, na, tau, offsets, kse, kbt, vu, A, g)
            for a in range(3):
                v[a] = vu[a]
                u[a] = vu[3 + a]
        e = np.sqrt(u[0] * u[0] + u[1] * u[1]) * radius
        if e > best or not np.isfinite(e):
            best = e
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _evaluate(problem, level, b, x, tau_sorted, unknown, pull, want, samples):
    """The cosserat ``evaluate`` of the strategy's row driver (:func:`.._strategy_rows.drive`):
    :func:`residual` for row ``b`` (its start state, tip moment and wire friction) at ``level``."""
    (span_len, span_rigid, span_nw, point_force, kse, kbt, f, offsets, _radius, lever, y_start, m_tip,
     span_factor) = problem
    friction = span_factor[b] if span_factor.shape[0] > 0 else np.zeros((0, offsets.shape[0]))
    return residual(x, tau_sorted, unknown, y_start[b], (span_len, span_rigid, span_nw, kse, kbt, offsets), level,
                    (point_force, f), want, samples, m_tip[b], lever, pull, friction)


@njit(cache=True, error_model="numpy", inline="always")
def _report(problem, detail, extra, b, y, samples, tau_sorted, with_strain):
    """The cosserat ``report`` of the strategy's row driver: tip pose, frames at the section
    ends and (``with_strain``) the largest bending strain of a converged row at the fine level
    (with the tensions at the puller: the batch, the one caller that asks for it, has no wire
    friction)."""
    tip_position, tip_rotation, section_rotations, strain = extra
    _, section_rows, row_tendons, row_skip = detail
    offsets, kse, kbt, radius = problem[7], problem[4], problem[5], problem[8]
    for a in range(3):
        tip_position[b, a] = y[a]
        for j in range(3):
            tip_rotation[b, a, j] = y[3 + 3 * a + j]
    for k in range(section_rows.shape[0]):
        row = section_rows[k]
        for a in range(3):
            for j in range(3):
                section_rotations[b, k, a, j] = samples[row, 3 + 3 * a + j]
    if with_strain:
        strain[b] = _bend_strain_max(samples, row_tendons, offsets, tau_sorted, kse, kbt, radius, row_skip)


@njit(cache=True, error_model="numpy", nogil=True)
def _solve_rows(problem, coarse, fine, detail, rows_t, wires_t, settings_t, first, last, warm_t, out_t, extra,
                samples_out, J_out):
    """The cosserat entry of the strategy's row driver: :func:`.._strategy_rows.drive` with
    :func:`_evaluate` and :func:`_report` (globals, all inlined here: one function compiled and
    cached, no typing of function arguments at a call from Python). The GIL is released
    (``nogil``): the caller runs chunks of rows in threads, in parallel."""
    fine_rows = detail[0]
    samples_a = np.zeros((fine_rows, STATE_SIZE))
    samples_b = np.zeros((fine_rows, STATE_SIZE))
    SR.drive(_evaluate, _report, problem, coarse, fine, detail, rows_t, wires_t, settings_t, first, last, warm_t,
             out_t, extra, samples_a, samples_b, samples_out, J_out)


def solve_rows(rows: Rows, rod: Rod, coarse: Level, fine: Level, detail: Detail, settings: Settings, first: int,
               last: int, warm: WarmRow, out: RowOutputs, samples_out: np.ndarray, J_out: np.ndarray) -> None:
    """Rows ``first .. last-1`` (tension, pull or mixed control; wire friction per row when
    ``rows.span_factor`` is not empty) by the strategy's row driver
    (:func:`.._strategy_rows.drive`: warm starts, sweep predictor, two levels, error estimate,
    slack-set rounds, status codes). Outputs in ``out`` (:class:`RowOutputs`); ``samples_out``
    (rows, 18), when not empty, receives the last row's fine samples and ``J_out`` (2, n, n)
    its coarse and fine Jacobians (n = 3 + its taut wires).

    The structs go to numba as plain tuples: numba types a NamedTuple argument in Python on
    every call (about 8 us, of a 0.3 ms single solve), a plain tuple in its C dispatcher.
    """
    problem = (rod.span_len, rod.span_rigid, rod.span_nw, rod.point_force, rod.kse, rod.kbt, rod.f, rod.offsets,
               rod.radius, rod.lever, rows.y_start, rows.m_tip, rows.span_factor)
    _solve_rows(problem, tuple(coarse), tuple(fine), tuple(detail),
                (rows.x0, rows.mode, rows.command, rows.cold, rows.loads),
                (rod.position, rod.straight, rod.compliance, rod.pull_scale, rod.lever), tuple(settings), first, last,
                tuple(warm), (out.xc, out.xf, out.status, out.iterations, out.evaluations, out.rounds, out.estimate,
                              out.lengths, out.tensions, out.taut),
                (out.tip_position, out.tip_rotation, out.section_rotations, out.strain), samples_out, J_out)
