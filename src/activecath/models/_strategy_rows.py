"""The solve strategy's numba row driver: many load cases of one model, each row warm started
from the previous one, every rule of :mod:`._strategy` applied in numba (issue 18).

:mod:`._strategy` solves one load case from Python; this module is its batch path, the one
numba code that iterates a model's equilibrium over rows. It owns

- the row loop: each row starts from the previous row's solutions, slack sets and Jacobians
  (a sweep's neighbours are close), on a straight, evenly spaced line of loads the last two
  rows extrapolate (:func:`._strategy_kernels.on_a_line`, as :func:`._strategy.predict`);
  the first row starts from its cold guess (the model's straight-rod unknowns ``rows.x0`` and
  the cold tensions ``rows.cold``, every held wire taut) or from a previous solve;
- the two-level error control: the coarse level, then the fine level from it, and the
  Richardson estimate of the fine tip pose's error (:func:`._strategy_kernels.richardson`);
- the slack-set rounds (:func:`._strategy_kernels.slack_step`, the rules of
  :func:`._strategy.active_set`) and a cycle check (:func:`._strategy_kernels.taut_key`);
- the Newton iteration: the shared reverse-communication kernel (:mod:`._newton`).

What is the model's comes in as two jitted functions (numba dispatchers, passed as arguments).
The model calls :func:`drive` from its own ``@njit(cache=True)`` entry point with its global
kernels, and every function on the way is inlined there (``inline="always"``, the model's two
kernels too), so a dispatcher is never a run-time value: the calls are resolved when the entry
is compiled, and the entry caches. (A dispatcher passed as a value is a process-local address,
which numba refuses to cache; a jitted function called from Python with a dispatcher argument
pays ~30 us of typing per call; and with the model's kernels compiled apart, the first solve's
compilation took ~30 % more CPU than with one inlined function.)

``evaluate(problem, level, b, x, tau_sorted, unknown, pull, want_sens, samples)``
    the residual and its Jacobian at unknowns ``x`` for row ``b`` at resolution ``level``:
    returns ``(r, J, y, lengths)``, ``y`` the end state whose first 12 entries are the tip
    position and frame (row-major), ``lengths`` every wire's path length (sorted wires).
    ``x = (the model's own unknowns (nb = rows.x0.shape[1]), the tension of each wire in
    unknown)``; ``tau_sorted`` the known tensions (sorted wires); ``pull = (target, compliance,
    straight, pull_scale)`` of the unknown-tension wires; ``samples`` receives the states along
    the rod (or is empty).
``report(problem, detail, extra, b, y, samples, tau_sorted, with_strain)``
    writes what the model reports of a converged row (fine level) into its own outputs
    ``extra`` (tip pose, section frames, strain ...).

``problem``, ``level`` (the coarse and the fine one, of one type), ``detail`` and ``extra`` are
the model's tuples; the driver only passes them on. A row these rules cannot settle is
reported with a status (:class:`RowOutputs`) and the model solves it again through
:func:`._strategy.solve_controlled` (cold start, load ramp, refinement): the driver is a fast
lane, never a different answer.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import _newton as NK
from . import _strategy_kernels as SK

__all__ = ["FREE_WIRE", "PULL_CONTROL", "TENSION_CONTROL", "RowOutputs", "Rows", "Settings", "WarmRow", "Wires",
           "drive", "no_warm", "row_outputs"]

#: ``Rows.mode`` per wire, as :data:`.base.DISPLACEMENT` and :data:`.base.TENSION`
FREE_WIRE, PULL_CONTROL, TENSION_CONTROL = 0, 1, 2

#: the tip pose at the head of a model's end state: position (3) and frame (9, row-major)
POSE_SIZE = 12


class Wires(NamedTuple):
    """The wires as the driver sees them (per-wire data in design order): ``position`` design
    index -> sorted index of the model's path lengths, the straight length inside the catheter
    (m), the compliance (m/N), the pull scale (N/m: a pull error as an equivalent tension) and
    the lever (m: the rotation error's weight in the estimate)."""

    position: np.ndarray
    straight: np.ndarray
    compliance: np.ndarray
    pull_scale: np.ndarray
    lever: float


class Rows(NamedTuple):
    """The batch: per row b, the model's own unknowns of a cold start ``x0`` (nb), each wire's
    control ``mode`` (:data:`FREE_WIRE`, :data:`PULL_CONTROL`, :data:`TENSION_CONTROL`) and
    ``command`` (N or m), the cold tensions of held wires ``cold`` (N) and the loads ``loads``
    the sweep predictor compares."""

    x0: np.ndarray
    mode: np.ndarray
    command: np.ndarray
    cold: np.ndarray
    loads: np.ndarray


class Settings(NamedTuple):
    tolerance: float  # Newton, residual max-norm, N
    max_iterations: int
    pose_tolerance: float  # m, the error estimate's bound
    with_strain: bool


class WarmRow(NamedTuple):
    """A previous solve to start the first row from (``have`` False: none): guesses (nb +
    n_wires: the model's unknowns, every wire's tension) and Jacobians at the coarse and fine
    levels and the taut held wires."""

    have: bool
    gc: np.ndarray
    gf: np.ndarray
    Jc: np.ndarray
    Jf: np.ndarray
    taut: np.ndarray


class RowOutputs(NamedTuple):
    """What :func:`drive` writes per row (the model's own outputs aside); only
    :func:`row_outputs` sizes it. Coarse and fine guesses (the model's unknowns, every wire's
    tension), status, iterations, packed evaluations, slack-set rounds at the fine level (Newton
    solves of one set each, as :func:`._strategy.active_set` counts them), error estimate, wire
    path lengths (sorted wires), tensions and taut flags (design order)."""

    xc: np.ndarray
    xf: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    evaluations: np.ndarray
    rounds: np.ndarray
    estimate: np.ndarray
    lengths: np.ndarray
    tensions: np.ndarray
    taut: np.ndarray


def row_outputs(rows: int, own_unknowns: int, wire_count: int) -> RowOutputs:
    """The output arrays of :func:`drive` for ``rows`` rows (NaN until a row is solved)."""
    n_g = own_unknowns + wire_count
    return RowOutputs(
        np.zeros((rows, n_g)), np.zeros((rows, n_g)), np.zeros(rows, np.int64), np.zeros(rows, np.int64),
        np.zeros(rows, np.int64), np.zeros(rows, np.int64), np.full(rows, np.inf), np.full((rows, wire_count), np.nan),
        np.full((rows, wire_count), np.nan), np.zeros((rows, wire_count), dtype=np.bool_),
    )


def no_warm(own_unknowns: int, wire_count: int) -> WarmRow:
    """A :class:`WarmRow` that says: start cold."""
    n = own_unknowns + wire_count
    return WarmRow(False, np.zeros(n), np.zeros(n), np.zeros((0, 0)), np.zeros((0, 0)),
                   np.zeros(wire_count, dtype=np.bool_))


@njit(cache=True, error_model="numpy")
def tensions_of(g, nb, mode, command, taut, out):
    """Every wire's tension (design order) in guess ``g`` (nb own unknowns first): commanded
    for tension control, the unknown for a taut held wire, 0 for a slack or free one."""
    for w in range(mode.shape[0]):
        if mode[w] == TENSION_CONTROL:
            out[w] = command[w]
        elif taut[w]:
            out[w] = g[nb + w]
        else:
            out[w] = 0.0


@njit(error_model="numpy", inline="always")
def _newton_solve(evaluate, problem, level, b, x0, J0, near, tol, max_it, tau_sorted, unknown, pull,
                  samples_a, samples_b):
    """The shared Newton (:mod:`._newton`) on the model's ``evaluate``, driven inside numba.

    ``unknown`` (sorted wire positions) with ``pull = (target, compliance, straight,
    pull_scale)`` per unknown: the taut pull-controlled wires and their pull rows of the
    residual (all empty under tension control). Samples of the accepted iterate end in
    ``samples_a`` or ``samples_b`` (two buffers: a trial point never overwrites the accepted
    one; empty buffers: no samples); returns (x, J, code, iterations, evaluations, y_end,
    lengths, which buffer holds the accepted samples). The evaluations come packed as
    ``evaluations + 10**6 * evaluations with the Jacobian``.
    """
    x, xt, dx, r, J, fs, ist = NK.new_workspace(x0.shape[0])
    want = NK.begin(x0, J0, near, tol, max_it, x, xt, dx, r, J, fs, ist)
    y_acc = np.zeros(POSE_SIZE)
    l_acc = np.zeros(tau_sorted.shape[0])
    kept = 0
    free = 0
    code = NK.EVALUATE
    while code == NK.EVALUATE:
        buf = samples_a if free == 0 else samples_b
        rt, Jt, yt, lt = evaluate(problem, level, b, xt, tau_sorted, unknown, pull, want, buf)
        code = NK.feed(rt, Jt, x, xt, dx, r, J, fs, ist)
        if ist[NK.I_ACCEPTED] == 1:
            y_acc = yt  # evaluate returns new arrays at every call: no copy needed
            l_acc = lt
            kept = free
            free = 1 - free
        want = ist[NK.I_SENS] == 1
    return x, J, code, ist[NK.I_ITERATIONS], ist[NK.I_EVALUATIONS] + 1000000 * ist[NK.I_JACOBIANS], y_acc, l_acc, kept


@njit(error_model="numpy", inline="always")
def _solve_level(evaluate, problem, level, g0, taut0, J0, near, b, rows, wires, settings, samples_a, samples_b,
                 tally):
    """One row at one resolution level: Newton with the slack set decided on the way.

    The rules of :func:`._strategy.active_set` (:func:`._strategy_kernels.slack_step`),
    started from guess ``g0`` (the model's unknowns, every wire's tension in design order) and
    set ``taut0`` with Jacobian ``J0`` (``near``: a neighbour's). Returns (ok, g, taut, J,
    y_end, lengths (sorted wires), which sample buffer holds the samples); ``tally`` (3,) adds
    the iterations, the packed evaluations and the rounds (a Newton solve of one set each). Not
    converged (``ok`` False) where the set cycles or Newton fails with one taut wire or none
    (the caller hands the row to the full strategy).
    """
    nw = wires.position.shape[0]
    nb = rows.x0.shape[1]
    mode = rows.mode[b]
    command = rows.command[b]
    tau_sorted = np.zeros(nw)
    held = np.zeros(nw, dtype=np.bool_)
    for w in range(nw):
        if mode[w] == TENSION_CONTROL:
            tau_sorted[wires.position[w]] = command[w]
        held[w] = mode[w] == PULL_CONTROL
    g = g0.copy()
    taut = np.zeros(nw, dtype=np.bool_)
    for w in range(nw):
        taut[w] = taut0[w] and held[w]
        if mode[w] == TENSION_CONTROL:
            g[nb + w] = command[w]
        elif not held[w]:
            g[nb + w] = 0.0
    J = J0
    near_now = near
    seen = np.zeros(4 * nw + 8, dtype=np.int64)
    n_seen = 0
    tau = np.zeros(nw)
    miss = np.zeros(nw)
    restart = np.zeros(nw)
    before = np.zeros(nw, dtype=np.bool_)
    empty_J = np.zeros((0, 0))
    x = np.zeros(nb)
    Jn = np.zeros((nb, nb))
    y = np.zeros(POSE_SIZE)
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
        tally[2] += 1
        nu = 0
        for w in range(nw):
            if taut[w]:
                nu += 1
        unknown = np.zeros(nu, dtype=np.int64)
        target = np.zeros(nu)
        comp = np.zeros(nu)
        straight = np.zeros(nu)
        ks = np.zeros(nu)
        x0 = np.zeros(nb + nu)
        for a in range(nb):
            x0[a] = g[a]
        q = 0
        for w in range(nw):  # unknowns in design order, as the strategy's pack
            if taut[w]:
                unknown[q] = wires.position[w]
                target[q] = command[w]
                comp[q] = wires.compliance[w]
                straight[q] = wires.straight[w]
                ks[q] = wires.pull_scale[w]
                x0[nb + q] = g[nb + w]
                q += 1
        J_start = J if (J.shape[0] == nb + nu and J.shape[1] == nb + nu) else empty_J
        x, Jn, code, it, ev, y, lengths, kept = _newton_solve(
            evaluate, problem, level, b, x0, J_start, near_now, settings.tolerance, settings.max_iterations,
            tau_sorted, unknown, (target, comp, straight, ks), samples_a, samples_b)
        tally[0] += it
        tally[1] += ev
        g_new = g.copy()
        for a in range(nb):
            g_new[a] = x[a]
        q = 0
        for w in range(nw):
            if taut[w]:
                g_new[nb + w] = x[nb + q]
                q += 1
            elif held[w]:
                g_new[nb + w] = 0.0
        J = empty_J
        near_now = False
        if code != NK.CONVERGED:
            if nu >= 2:
                # held wires whose pulls cannot all be met: the least tensioned goes slack
                tensions_of(g_new, nb, mode, command, taut, tau)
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
        tensions_of(g, nb, mode, command, taut, tau)
        for w in range(nw):
            miss[w] = 0.0
            if held[w]:
                miss[w] = command[w] - (wires.straight[w] - lengths[wires.position[w]] + wires.compliance[w] * tau[w])
            before[w] = taut[w]
        action = SK.slack_step(tau, miss, held, taut, settings.tolerance, wires.pull_scale, restart)
        if action == SK.DONE:
            break
        if action == SK.RAISE:
            for w in range(nw):
                if taut[w] and not before[w]:
                    g[nb + w] = restart[w]
    return True, g, taut, Jn, y, lengths, kept


@njit(cache=True, error_model="numpy")
def _start(b, first, have, have2, rows, gc_prev, gc_prev2, Jc, taut_prev, held_prev):
    """Row ``b``'s coarse start: (g0, taut0, J0, near). From the previous row (extrapolated
    along a straight line of loads, a newly held wire taut at its cold tension; its Jacobian
    when the slack set is the same), else cold."""
    nb = rows.x0.shape[1]
    nw = rows.mode.shape[1]
    mode = rows.mode[b]
    g0 = np.zeros(nb + nw)
    taut0 = np.zeros(nw, dtype=np.bool_)
    J0 = np.zeros((0, 0))
    near = False
    if have:
        linear = have2 and b >= first + 2 and SK.on_a_line(rows.loads, b)
        if linear:
            for w in range(nw):
                if rows.mode[b - 1, w] != mode[w] or rows.mode[b - 2, w] != mode[w]:
                    linear = False
        for a in range(nb + nw):
            g0[a] = 2.0 * gc_prev[a] - gc_prev2[a] if linear else gc_prev[a]
        same = True
        for w in range(nw):
            if mode[w] == PULL_CONTROL:
                if held_prev[w]:
                    taut0[w] = taut_prev[w]
                else:  # newly held: as a cold start, taut at its cold tension
                    taut0[w] = True
                    g0[nb + w] = rows.cold[b, w] if rows.cold[b, w] > 0 else 1e-3
            same = same and taut0[w] == taut_prev[w]
        if same:
            J0 = Jc
            near = True
    else:
        for a in range(nb):
            g0[a] = rows.x0[b, a]
        for w in range(nw):
            if mode[w] == PULL_CONTROL:
                taut0[w] = True
                g0[nb + w] = rows.cold[b, w] if rows.cold[b, w] > 0 else 1e-3
    for w in range(nw):
        if mode[w] == TENSION_CONTROL:
            g0[nb + w] = rows.command[b, w]
        elif mode[w] != PULL_CONTROL:
            g0[nb + w] = 0.0
    return g0, taut0, J0, near


@njit(error_model="numpy", inline="always")
def drive(evaluate, report, problem, coarse, fine, detail, rows_t, wires_t, settings_t, first, last, warm_t, out_t,
          extra, samples_a, samples_b, samples_out, J_out):
    """Rows ``first .. last-1`` (tension, pull or mixed control), error-controlled over two levels.

    For each row (its start: :func:`_start`): the slack-set Newton (:func:`_solve_level`) at the
    ``coarse`` level, then at the ``fine`` level from it (moved by the previous row's offset
    between the levels when the slack sets agree), and the Richardson estimate of the fine tip
    pose's error. ``out.status``: 2 converged with the estimate within
    ``settings.pose_tolerance``, 1 converged but the estimate is larger (the caller refines), 0
    not settled here (Newton failed, the slack set cycled, or the two levels found different
    sets). Outputs at the fine level (:class:`RowOutputs`, and the model's ``report`` into
    ``extra``). ``samples_a``/``samples_b``: two buffers of the fine level's samples (the
    model sizes them). ``warm`` (:class:`WarmRow`): when ``warm.have``, the first row starts
    from a previous solve instead. ``samples_out``, when not empty, receives the last row's
    fine samples and ``J_out`` (2, n, n) its coarse and fine Jacobians (n = nb + its taut
    wires).

    The structs come as plain tuples (numba types a NamedTuple argument in Python on every
    call, a plain tuple in its C dispatcher) and become the named ones here. Inlined into the
    model's ``@njit(cache=True)`` entry point, which passes its own kernels (module doc).
    """
    rows, wires, settings = Rows(*rows_t), Wires(*wires_t), Settings(*settings_t)
    warm, out = WarmRow(*warm_t), RowOutputs(*out_t)
    nw = wires.position.shape[0]
    nb = rows.x0.shape[1]
    n_g = nb + nw
    sc = samples_a[:0]
    tally = np.zeros(3, dtype=np.int64)
    tau = np.zeros(nw)
    tau_sorted = np.zeros(nw)
    have = warm.have
    # two previous rows solved: a linear sweep predictor is possible (False, written as a
    # run-time bool: a literal False would have numba compile :func:`_start` twice)
    have2 = first < 0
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
        g0, taut0, J0, near = _start(b, first, have, have2, rows, gc_prev, gc_prev2, Jc, taut_prev, held_prev)
        tally[0] = 0
        tally[1] = 0
        # both levels through one call site (one compiled copy of the model's Newton): the
        # coarse level from the start above, then the fine level from the coarse solution
        # moved by the previous row's offset between the levels (when the slack sets agree),
        # else from the coarse solution and its Jacobian
        ok1 = False
        g1, taut1, J1, y1 = g0, taut0, J0, np.zeros(POSE_SIZE)
        ok2 = False
        g2, taut2, J2, y2, l2, k2 = g0, taut0, J0, y1, np.zeros(nw), 0
        g_start, taut_start, J_start, near_start = g0, taut0, J0, near
        for lv in range(2):
            tally[2] = 0  # the rounds of the last level solved
            level = coarse if lv == 0 else fine
            buf_a = sc if lv == 0 else samples_a
            buf_b = sc if lv == 0 else samples_b
            ok, g, taut, J, y, lengths, k = _solve_level(evaluate, problem, level, g_start, taut_start, J_start,
                                                        near_start, b, rows, wires, settings, buf_a, buf_b, tally)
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
        out.rounds[b] = tally[2]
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
        samples = samples_a if k2 == 0 else samples_b
        out.estimate[b] = SK.richardson(y1, y2, wires.lever)
        out.status[b] = 2 if out.estimate[b] <= settings.pose_tolerance else 1
        for i in range(nw):
            out.lengths[b, i] = l2[i]
        tensions_of(g2, nb, mode, rows.command[b], taut2, tau)
        for w in range(nw):
            out.tensions[b, w] = tau[w]
            out.taut[b, w] = taut2[w]
            tau_sorted[wires.position[w]] = tau[w]
        report(problem, detail, extra, b, y2, samples, tau_sorted, settings.with_strain)
        if samples_out.shape[0] > 0 and b == last - 1:
            for r in range(samples.shape[0]):
                for a in range(samples.shape[1]):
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
