"""Numba kernels of the ``cosserat`` model: the shooting residual and the batch solver.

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

The Newton iteration is the shared reverse-communication kernel (:mod:`.._newton`);
:func:`solve_rows` drives it over a batch in parallel (``prange``), each chunk of rows warm
started from its previous row.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import _newton as NK
from .. import _strategy_kernels as SK
from .._rod_kernels import STATE_SIZE, integrate_spans, tendon_constitutive_newton

__all__ = ["Detail", "Level", "Rod", "RowOutputs", "Rows", "Settings", "WarmRow", "last_row_outputs",
           "no_last_row_outputs", "no_warm", "residual", "row_outputs", "shoot", "solve_rows"]

from ._structs import (  # noqa: F401 (the kernels' layout structs, re-exported for the model)
    FREE_WIRE,
    MOMENT_UNKNOWNS,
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




@njit(cache=True, error_model="numpy", inline="always")
def _newton_solve(x0, J0, near, tol, max_it, tensions, unknown, y_start, level, rod, m_tip,
                  target, compliance, straight, pull_scale, samples_a, samples_b):
    """The shared Newton (:mod:`.._newton`) on :func:`residual`, driven inside numba.

    ``unknown`` (sorted wire positions) with ``target``, ``compliance``, ``straight`` and
    ``pull_scale`` per unknown: the taut pull-controlled wires and their pull rows of the
    residual (all empty under tension control). Samples of the accepted iterate end in
    ``samples_a`` or ``samples_b`` (two buffers: a trial point never overwrites the accepted
    one; empty buffers: no samples); returns (x, J, code, iterations, evaluations, y_end,
    lengths, which buffer holds the accepted samples). The evaluations come packed as
    ``evaluations + 10**6 * evaluations with the Jacobian``. Inlined into its one call site
    (:func:`_solve_level`, itself called once per row for both levels): one copy of the rod's
    code to compile. A flag is derived from the buffers rather than passed: numba compiles a
    function once per literal argument value.
    """
    record = samples_a.shape[0] > 0
    x, xt, dx, r, J, fs, ist = NK.new_workspace(x0.shape[0])
    want = NK.begin(x0, J0, near, tol, max_it, x, xt, dx, r, J, fs, ist)
    y_acc = y_start.copy()
    l_acc = np.zeros(rod.offsets.shape[0])
    kept = 0
    free = 0
    code = NK.EVALUATE
    no_samples = np.zeros((0, STATE_SIZE))
    no_friction = np.zeros((0, rod.offsets.shape[0]))
    while code == NK.EVALUATE:
        buf = no_samples
        if record:
            buf = samples_a if free == 0 else samples_b
        rt, Jt, yt, lt = residual(xt, tensions, unknown, y_start,
                                  (rod.span_len, rod.span_rigid, rod.span_nw, rod.kse, rod.kbt, rod.offsets),
                                  (level.span_steps, level.span_row), (rod.point_force, rod.f), want, buf, m_tip,
                                  rod.lever, (target, compliance, straight, pull_scale), no_friction)
        code = NK.feed(rt, Jt, x, xt, dx, r, J, fs, ist)
        if ist[NK.I_ACCEPTED] == 1:
            for a in range(STATE_SIZE):
                y_acc[a] = yt[a]
            for i in range(l_acc.shape[0]):
                l_acc[i] = lt[i]
            kept = free
            free = 1 - free
        want = ist[NK.I_SENS] == 1
    return x, J, code, ist[NK.I_ITERATIONS], ist[NK.I_EVALUATIONS] + 1000000 * ist[NK.I_JACOBIANS], y_acc, l_acc, kept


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


@njit(cache=True, error_model="numpy")
def _tensions(g, mode, command, taut, out):
    """Every wire's tension (design order) in guess ``g``: commanded for tension control, the
    unknown for a taut held wire, 0 for a slack or free one."""
    for w in range(mode.shape[0]):
        if mode[w] == TENSION_CONTROL:
            out[w] = command[w]
        elif taut[w]:
            out[w] = g[3 + w]
        else:
            out[w] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _solve_level(g0, taut0, J0, near, b, rows, rod, level, settings, samples_a, samples_b, tally):
    """One row at one resolution level: Newton with the slack set decided on the way.

    The rules of :func:`.._strategy.active_set` (:func:`.._strategy_kernels.slack_step`),
    started from guess ``g0`` (base moment, every wire's tension in design order) and set
    ``taut0`` with Jacobian ``J0`` (``near``: a neighbour's). Returns (ok, g, taut, J, y_end,
    lengths (sorted wires), which sample buffer holds the samples); ``tally`` (2,) adds the
    iterations and the packed evaluations. Not converged (``ok`` False) where the set cycles or
    Newton fails with one taut wire or none (the caller hands the row to the full strategy).
    """
    nw = rod.position.shape[0]
    mode = rows.mode[b]
    command = rows.command[b]
    tau_sorted = np.zeros(nw)
    held = np.zeros(nw, dtype=np.bool_)
    for w in range(nw):
        if mode[w] == TENSION_CONTROL:
            tau_sorted[rod.position[w]] = command[w]
        held[w] = mode[w] == PULL_CONTROL
    g = g0.copy()
    taut = np.zeros(nw, dtype=np.bool_)
    for w in range(nw):
        taut[w] = taut0[w] and held[w]
        if mode[w] == TENSION_CONTROL:
            g[3 + w] = command[w]
        elif not held[w]:
            g[3 + w] = 0.0
    J = J0
    near_now = near
    seen = np.zeros(4 * nw + 8, dtype=np.int64)
    n_seen = 0
    tau = np.zeros(nw)
    miss = np.zeros(nw)
    restart = np.zeros(nw)
    before = np.zeros(nw, dtype=np.bool_)
    empty_J = np.zeros((0, 0))
    x = np.zeros(3)
    Jn = np.zeros((3, 3))
    y = np.zeros(STATE_SIZE)
    lengths = np.zeros(nw)
    kept = 0
    while True:
        key = SK.taut_key(taut)
        for k in range(n_seen):
            if seen[k] == key:
                return False, g, taut, Jn, y, lengths, kept
        if n_seen == seen.shape[0]:
            return False, g, taut, Jn, y, lengths, kept
        seen[n_seen] = key
        n_seen += 1
        nu = 0
        for w in range(nw):
            if taut[w]:
                nu += 1
        unknown = np.zeros(nu, dtype=np.int64)
        target = np.zeros(nu)
        comp = np.zeros(nu)
        straight = np.zeros(nu)
        ks = np.zeros(nu)
        x0 = np.zeros(3 + nu)
        for a in range(3):
            x0[a] = g[a]
        q = 0
        for w in range(nw):  # unknowns in design order, as the strategy's pack
            if taut[w]:
                unknown[q] = rod.position[w]
                target[q] = command[w]
                comp[q] = rod.compliance[w]
                straight[q] = rod.straight[w]
                ks[q] = rod.pull_scale[w]
                x0[3 + q] = g[3 + w]
                q += 1
        J_start = J if (J.shape[0] == 3 + nu and J.shape[1] == 3 + nu) else empty_J
        x, Jn, code, it, ev, y, lengths, kept = _newton_solve(
            x0, J_start, near_now, settings.tolerance, settings.max_iterations, tau_sorted, unknown,
            rows.y_start[b], level, rod, rows.m_tip[b], target, comp, straight, ks, samples_a, samples_b)
        tally[0] += it
        tally[1] += ev
        g_new = g.copy()
        for a in range(3):
            g_new[a] = x[a]
        q = 0
        for w in range(nw):
            if taut[w]:
                g_new[3 + w] = x[3 + q]
                q += 1
            elif held[w]:
                g_new[3 + w] = 0.0
        J = empty_J
        near_now = False
        if code != NK.CONVERGED:
            if nu >= 2:
                # held wires whose pulls cannot all be met: the least tensioned goes slack
                _tensions(g_new, mode, command, taut, tau)
                worst = -1
                low = np.inf
                for w in range(nw):
                    t = tau[w] if np.isfinite(tau[w]) else np.inf
                    if taut[w] and (worst < 0 or t < low):
                        low = t
                        worst = w
                taut[worst] = False
                continue
            return False, g_new, taut, Jn, y, lengths, kept
        g = g_new
        if nu == 0:
            any_held = False
            for w in range(nw):
                any_held = any_held or held[w]
            if not any_held:
                break
        _tensions(g, mode, command, taut, tau)
        for w in range(nw):
            miss[w] = 0.0
            if held[w]:
                miss[w] = command[w] - (rod.straight[w] - lengths[rod.position[w]] + rod.compliance[w] * tau[w])
            before[w] = taut[w]
        action = SK.slack_step(tau, miss, held, taut, settings.tolerance, rod.pull_scale, restart)
        if action == SK.DONE:
            break
        if action == SK.RAISE:
            for w in range(nw):
                if taut[w] and not before[w]:
                    g[3 + w] = restart[w]
    return True, g, taut, Jn, y, lengths, kept


def solve_rows(rows: Rows, rod: Rod, coarse: Level, fine: Level, detail: Detail, settings: Settings, first: int,
               last: int, warm: WarmRow, out: RowOutputs, samples_out: np.ndarray, J_out: np.ndarray) -> None:
    """Rows ``first .. last-1`` (tension, pull or mixed control) by :func:`_solve_rows`.

    The structs go to numba as plain tuples and become the named ones again inside: numba
    types a NamedTuple argument in Python on every call (about 8 us, of a 0.3 ms single
    solve), a plain tuple in its C dispatcher.
    """
    _solve_rows(tuple(rows), tuple(rod), tuple(coarse), tuple(fine), tuple(detail), tuple(settings), first, last,
                tuple(warm), tuple(out), samples_out, J_out)


@njit(cache=True, error_model="numpy", nogil=True)
def _solve_rows(rows_t, rod_t, coarse_t, fine_t, detail_t, settings_t, first, last, warm_t, out_t, samples_out,
                J_out):
    """Rows ``first .. last-1`` (tension, pull or mixed control), error-controlled over two levels.

    Each row starts from the previous row's solutions, slack sets and Jacobians (a sweep's
    neighbours are close; on a straight, evenly spaced line of loads the last two rows
    extrapolate, :func:`.._strategy_kernels.on_a_line`), the first from its straight-rod base
    moment ``rows.x0`` and the cold tensions ``rows.cold`` (every held wire taut, as the
    strategy's cold start). The GIL is released (``nogil``): the caller runs chunks of rows in
    threads, in parallel. For each row: the slack-set Newton (:func:`_solve_level`) at the
    coarse level, then at the fine level from it, and the Richardson estimate of the fine tip
    pose's error. ``out.status``: 2 converged with the estimate within ``settings.pose_tolerance``,
    1 converged but the estimate is larger (the caller refines), 0 not settled here (Newton
    failed, the slack set cycled, or the two levels found different sets). Outputs at the fine
    level (:class:`RowOutputs`): tip pose, frames at the section ends, wire path lengths,
    tensions and taut flags, largest bending strain (when ``settings.with_strain``).

    ``warm`` (:class:`WarmRow`): when ``warm.have``, the first row starts from a previous
    solve instead. ``samples_out`` (rows, 18), when not empty, receives the last row's fine
    samples and ``J_out`` (2, n, n) its coarse and fine Jacobians (n = 3 + its taut wires).
    """
    rows, rod, coarse, fine = Rows(*rows_t), Rod(*rod_t), Level(*coarse_t), Level(*fine_t)
    detail, settings, warm, out = Detail(*detail_t), Settings(*settings_t), WarmRow(*warm_t), RowOutputs(*out_t)
    nw = rod.position.shape[0]
    n_g = 3 + nw
    sa = np.zeros((detail.rows, STATE_SIZE))
    sb = np.zeros((detail.rows, STATE_SIZE))
    sc = np.zeros((0, STATE_SIZE))
    tally = np.zeros(2, dtype=np.int64)
    tau = np.zeros(nw)
    tau_sorted = np.zeros(nw)
    have = warm.have
    have2 = False  # two previous rows solved: a linear sweep predictor is possible
    gc_prev = warm.gc.copy()
    gf_prev = warm.gf.copy()
    gc_prev2 = np.zeros(n_g)
    Jc = warm.Jc.copy()
    Jf = warm.Jf.copy()
    taut_prev = warm.taut.copy()
    held_prev = np.zeros(nw, dtype=np.bool_)
    for w in range(nw):
        held_prev[w] = taut_prev[w]
    if have and first < rows.mode.shape[0]:
        for w in range(nw):
            held_prev[w] = rows.mode[first, w] == PULL_CONTROL
    for b in range(first, last):
        mode = rows.mode[b]
        g0 = np.zeros(n_g)
        taut0 = np.zeros(nw, dtype=np.bool_)
        J0 = np.zeros((0, 0))
        near = False
        if have:
            linear = have2 and b >= first + 2 and SK.on_a_line(rows.loads, b)
            if linear:
                for w in range(nw):
                    if rows.mode[b - 1, w] != mode[w] or rows.mode[b - 2, w] != mode[w]:
                        linear = False
            for a in range(n_g):
                g0[a] = 2.0 * gc_prev[a] - gc_prev2[a] if linear else gc_prev[a]
            same = True
            for w in range(nw):
                if mode[w] == PULL_CONTROL:
                    if held_prev[w]:
                        taut0[w] = taut_prev[w]
                    else:  # newly held: as a cold start, taut at its cold tension
                        taut0[w] = True
                        g0[3 + w] = rows.cold[b, w] if rows.cold[b, w] > 0 else 1e-3
                same = same and taut0[w] == taut_prev[w]
            if same:
                J0 = Jc
                near = True
        else:
            for a in range(3):
                g0[a] = rows.x0[b, a]
            for w in range(nw):
                if mode[w] == PULL_CONTROL:
                    taut0[w] = True
                    g0[3 + w] = rows.cold[b, w] if rows.cold[b, w] > 0 else 1e-3
        for w in range(nw):
            if mode[w] == TENSION_CONTROL:
                g0[3 + w] = rows.command[b, w]
            elif mode[w] != PULL_CONTROL:
                g0[3 + w] = 0.0
        tally[0] = 0
        tally[1] = 0
        # both levels through one call site (one compiled copy of the rod's Newton): the
        # coarse level from the start above, then the fine level from the coarse solution
        # moved by the previous row's offset between the levels (when the slack sets agree),
        # else from the coarse solution and its Jacobian
        ok1 = False
        g1, taut1, J1, y1 = g0, taut0, J0, np.zeros(STATE_SIZE)
        ok2 = False
        g2, taut2, J2, y2, l2, k2 = g0, taut0, J0, y1, np.zeros(nw), 0
        g_start, taut_start, J_start, near_start = g0, taut0, J0, near
        for lv in range(2):
            level = coarse if lv == 0 else fine
            buf_a = sc if lv == 0 else sa
            buf_b = sc if lv == 0 else sb
            ok, g, taut, J, y, lengths, k = _solve_level(g_start, taut_start, J_start, near_start, b, rows, rod,
                                                        level, settings, buf_a, buf_b, tally)
            if lv == 1:
                ok2, g2, taut2, J2, y2, l2, k2 = ok, g, taut, J, y, lengths, k
                break
            ok1, g1, taut1, J1, y1 = ok, g, taut, J, y
            if not ok1:
                break
            g_start, taut_start, J_start, near_start = g1.copy(), taut1, J1, True
            if have:
                same = True
                for w in range(nw):
                    same = same and taut1[w] == taut_prev[w]
                if same and Jf.shape[0] == J1.shape[0]:
                    for a in range(n_g):
                        g_start[a] = gf_prev[a] + (g1[a] - gc_prev[a])
                    J_start = Jf
        out.iterations[b] = tally[0]
        out.evaluations[b] = tally[1]
        for a in range(n_g):
            out.xc[b, a] = g1[a]
        if not ok1:
            out.status[b] = 0
            have = False
            have2 = False
            continue
        for a in range(n_g):
            out.xf[b, a] = g2[a]
        agree = ok2
        for w in range(nw):
            agree = agree and taut2[w] == taut1[w]
        if not agree:
            out.status[b] = 0
            have = False
            have2 = False
            continue
        samples = sa if k2 == 0 else sb
        out.estimate[b] = SK.richardson(y1, y2, rod.lever)
        out.status[b] = 2 if out.estimate[b] <= settings.pose_tolerance else 1
        for a in range(3):
            out.tip_position[b, a] = y2[a]
            for j in range(3):
                out.tip_rotation[b, a, j] = y2[3 + 3 * a + j]
        for k in range(detail.section_rows.shape[0]):
            row = detail.section_rows[k]
            for a in range(3):
                for j in range(3):
                    out.section_rotations[b, k, a, j] = samples[row, 3 + 3 * a + j]
        for i in range(nw):
            out.lengths[b, i] = l2[i]
        _tensions(g2, mode, rows.command[b], taut2, tau)
        for w in range(nw):
            out.tensions[b, w] = tau[w]
            out.taut[b, w] = taut2[w]
            tau_sorted[rod.position[w]] = tau[w]
        if settings.with_strain:
            out.strain[b] = _bend_strain_max(samples, detail.row_tendons, rod.offsets, tau_sorted, rod.kse,
                                             rod.kbt, rod.radius, detail.row_skip)
        if samples_out.shape[0] > 0 and b == last - 1:
            for r in range(samples.shape[0]):
                for a in range(STATE_SIZE):
                    samples_out[r, a] = samples[r, a]
            n = J2.shape[0]
            for a in range(n):
                for j in range(n):
                    J_out[0, a, j] = J1[a, j]
                    J_out[1, a, j] = J2[a, j]
        have2 = have
        gc_prev2 = gc_prev
        gc_prev = g1
        gf_prev = g2
        Jc = J1
        Jf = J2
        for w in range(nw):
            taut_prev[w] = taut2[w]
            held_prev[w] = mode[w] == PULL_CONTROL
        have = True
