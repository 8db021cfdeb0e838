"""The shared solve strategy on toy problems with known answers (models/_newton.py, _strategy.py).

The toy "catheter": one bend b (rad) of stiffness K, wires i with lever a_i (m), a wire's
shortening a_i b, tensions tau_i >= 0 and equilibrium K b = sum tau_i a_i. Pull-controlled
wires meet their pull d_i exactly when taut (inextensible), or go slack. A fake discretization
error ``C h^4`` (h = 2^-level) on the reported tip makes the error control's ladder testable
against the exact answer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from activecath.models import _newton as NK
from activecath.models import _strategy as S


# --- the Newton kernel ---------------------------------------------------------------------------
def _drive(fun, x0, tol=1e-12, max_it=30, near=False, J0=None, free=False):
    n = len(x0)
    x, xt, dx, r, J, fs, ist = NK.new_workspace(n)
    J0 = np.zeros((0, 0)) if J0 is None else J0
    want = NK.begin(np.asarray(x0, float), J0, near, tol, max_it, x, xt, dx, r, J, fs, ist, free)
    while True:
        rt, Jt = fun(xt.copy())
        code = NK.feed(rt, Jt if want else np.zeros((n, n)), x, xt, dx, r, J, fs, ist)
        if code != NK.EVALUATE:
            return code, x.copy(), int(ist[NK.I_ITERATIONS]), float(fs[NK.F_NORM])
        want = bool(ist[NK.I_SENS])


def test_newton_converges_quadratically_on_a_smooth_system():
    a = np.array([8.0, 27.0])

    def cube(x):
        return x**3 - a, np.diag(3 * x**2)

    code, x, it, res = _drive(cube, [1.0, 1.0])
    assert code == NK.CONVERGED and res <= 1e-12
    np.testing.assert_allclose(x, [2.0, 3.0], rtol=1e-13)
    assert it <= 12


def test_newton_says_failed_on_a_singular_jacobian():
    def flat(x):
        return np.array([x[0] ** 2 + 1.0]), np.array([[0.0]])  # no root, zero slope at 0

    code, _, _, res = _drive(lambda x: flat(np.zeros(1)), [0.0])
    assert code == NK.FAILED and res > 0


def test_newton_backtracks_past_a_non_finite_trial():
    # atan: the full Newton step from x0 = 3 overshoots far; the damped step converges
    def f(x):
        return np.array([math.atan(x[0])]), np.array([[1.0 / (1.0 + x[0] ** 2)]])

    code, x, _, _ = _drive(f, [3.0])
    assert code == NK.CONVERGED and abs(x[0]) < 1e-12


def test_newton_from_a_neighbours_jacobian_uses_broyden_and_still_converges():
    a = np.array([8.0, 27.0])

    def cube(x):
        return x**3 - a, np.diag(3 * x**2)

    J0 = np.diag(3 * np.array([2.1, 3.1]) ** 2)
    code, x, _, _ = _drive(cube, [2.1, 3.1], near=True, J0=J0)
    assert code == NK.CONVERGED
    np.testing.assert_allclose(x, [2.0, 3.0], rtol=1e-12)


# --- a toy problem for the strategy ---------------------------------------------------------------
class Toy(S.Problem):
    """g = [b, tau_0 .. tau_n-1]; levers a; stiffness K; pulls d (NaN = tension control)."""

    def __init__(self, a, K, d, tau, level=0, max_level=0, C=0.0, diverge_above=None):
        self.a, self.K = np.asarray(a, float), K
        self.d, self.tau_cmd = np.asarray(d, float), np.asarray(tau, float)
        self.held = np.isfinite(self.d)
        self.tolerance = 1e-12
        self.max_iterations = 30
        self.pull_scale = np.full(len(a), K)
        self.level, self.max_level, self.C = level, max_level, C
        self.diverge_above = diverge_above  # scale above which a cold Newton diverges

    def at_level(self, level):
        return Toy(self.a, self.K, self.d, self.tau_cmd, level, self.max_level, self.C, self.diverge_above)

    def cold_guess(self, scale):
        return np.concatenate([[0.0], np.where(self.held, 1.0, np.nan_to_num(self.tau_cmd)) * scale])

    def pack(self, g, taut):
        return np.concatenate([g[:1], g[1:][taut]])

    def unpack(self, x, taut, g, aux):
        out = g.copy()
        out[0] = x[0]
        out[1:][taut] = x[1:]
        out[1:][self.held & ~taut] = 0.0
        return out

    def tensions(self, g, taut, scale):
        tau = np.where(self.held, 0.0, np.nan_to_num(self.tau_cmd) * scale)
        tau[taut] = g[1:][taut]
        return tau

    def set_tensions(self, g, wires, values):
        out = g.copy()
        out[1:][wires] = values[wires]
        return out

    def evaluate(self, x, g, taut, scale, want):
        b = x[0]
        tau = self.tensions(g, taut, scale)
        tau[taut] = x[1:]
        r = [self.K * b - float(tau @ self.a)]
        if self.diverge_above is not None and scale > self.diverge_above and abs(b) < 1e-9:
            r[0] = math.nan  # a start the model cannot evaluate: only the ramp gets there
        for i in np.flatnonzero(taut):
            r.append(self.K * (self.a[i] * b - self.d[i] * scale))
        J = None
        if want:
            n = len(x)
            J = np.zeros((n, n))
            J[0, 0] = self.K
            for q, i in enumerate(np.flatnonzero(taut)):
                J[0, 1 + q] = -self.a[i]
                J[1 + q, 0] = self.K * self.a[i]
        return np.array(r), J, {"b": b}

    def pull_miss(self, aux, g, scale):
        return np.where(self.held, self.d * scale - self.a * aux["b"], 0.0)

    def tip_pose(self, aux):
        h = 2.0**-self.level
        return np.array([aux["b"] + self.C * h**4, 0.0, 0.0]), np.eye(3)


def test_active_set_slackens_the_wire_that_would_push():
    # two antagonistic wires: wire 1 pulled 1 mm, wire 2 let out 2 mm. Both taut is inconsistent
    # (b = 1 and b = 2 at once: a singular system); the answer is wire 1 taut (b = d1 / a1 = 1),
    # wire 2 slack (its path gets 1 mm longer, less than the 2 mm it was let out)
    toy = Toy(a=[1e-3, -1e-3], K=2.0, d=[1e-3, -2e-3], tau=[np.nan, np.nan])
    out = S.active_set(toy, toy.cold_guess(1.0), toy.held.copy())
    assert out.ok
    assert out.taut.tolist() == [True, False]
    assert out.g[0] == pytest.approx(1.0, rel=1e-12)
    tau = toy.tensions(out.g, out.taut, 1.0)
    assert tau[0] == pytest.approx(toy.K * 1.0 / 1e-3, rel=1e-12) and tau[1] == 0.0
    # both pulled by 1 mm: no equilibrium (both cannot shorten); the reason says the set cycles
    # or Newton failed, never a converged answer
    bad = Toy(a=[1e-3, -1e-3], K=2.0, d=[1e-3, 1e-3], tau=[np.nan, np.nan])
    assert not S.active_set(bad, bad.cold_guess(1.0), bad.held.copy()).ok


def test_continuation_reaches_what_a_cold_start_cannot():
    toy = Toy(a=[1e-3], K=2.0, d=[np.nan], tau=[5.0], diverge_above=0.3)
    cold = S.active_set(toy, toy.cold_guess(1.0), toy.held.copy())
    assert not cold.ok
    ramp = S.continuation(toy)
    assert ramp.ok and ramp.continuation_steps >= 2
    assert ramp.g[0] == pytest.approx(5.0 * 1e-3 / 2.0, rel=1e-12)


def test_a_failing_warm_start_leaves_budget_for_the_cold_one():
    toy = Toy(a=[1e-3], K=2.0, d=[np.nan], tau=[5.0])
    bad_warm = (np.array([np.nan, 5.0]), np.zeros(1, bool), None)
    out = S.run(toy, warm=bad_warm, budget=S.Budget(40.0))
    assert out.ok and out.tried[-1] == "cold start"
    assert out.g[0] == pytest.approx(5.0 * 1e-3 / 2.0, rel=1e-12)


def test_error_control_refines_until_the_estimate_is_within_tolerance():
    # reported tip = b + C h^4: Richardson's estimate between levels k-1 and k is C h_k^4 exactly
    toy = Toy(a=[1e-3], K=2.0, d=[np.nan], tau=[5.0], max_level=8, C=1.0)
    tol = 1e-6
    result, state = S.solve_controlled(toy, warm=None, loads=np.array([5.0]), budget=S.Budget(1e4),
                                       pose_tolerance=tol, length=1.0)
    assert result.outcome.ok
    level = state.fine
    assert 2.0 ** (-4 * level) <= tol < 2.0 ** (-4 * (level - 1))  # the first level that is enough
    assert result.error_estimate == pytest.approx(2.0 ** (-4 * level), rel=1e-9)
    # too few levels allowed: not converged, and the reason says so
    short = Toy(a=[1e-3], K=2.0, d=[np.nan], tau=[5.0], max_level=2, C=1.0)
    result, _ = S.solve_controlled(short, warm=None, loads=np.array([5.0]), budget=S.Budget(1e4),
                                   pose_tolerance=tol, length=1.0)
    assert not result.outcome.ok and "discretization error estimate" in result.outcome.reason


def test_sweep_predictor_is_exact_on_lines_and_refuses_off_line_points():
    g = lambda p: np.array([1.0 + 2.0 * p[0] + 0.5 * p[0] ** 2, -p[0]])  # noqa: E731
    pts = [np.array([t, 2.0 * t]) for t in (0.0, 1.0, 2.0)]
    warm = S.WarmState(levels={}, fine=1, loads=pts[2],
                       history=((pts[2], g(pts[2])), (pts[1], g(pts[1])), (pts[0], g(pts[0]))))
    np.testing.assert_allclose(S.predict(warm, np.array([3.0, 6.0])), g(np.array([3.0])), rtol=1e-12)
    assert S.predict(warm, np.array([3.0, 5.0])) is None  # off the sweep's line


# --- complementarity (slack wires at once) --------------------------------------------------------
class _LCPWires(S.Problem):
    """Wires whose achieved pull is ``s0 + M t`` (M symmetric positive definite, strongly
    coupled: antagonistic wires), commanded pulls D: the slack-wire conditions are the linear
    complementarity problem ``t >= 0, w = s0 - D + M t >= 0, t w = 0`` (unique for a P-matrix)."""

    slack_rule = "complementarity"

    def __init__(self, M, q):
        self.M, self.q = M, q
        n = len(q)
        self.held = np.ones(n, dtype=bool)
        self.pull_scale = np.ones(n)
        self.tolerance = 1e-13
        self.max_iterations = 60

    def cold_guess(self, scale):
        return np.zeros(len(self.q))

    def pack(self, g, taut):
        return g[taut].copy()

    def unpack(self, x, taut, g, aux):
        out = np.zeros_like(g)
        out[taut] = x
        return out

    def tension_slots(self, taut):
        return np.arange(int(taut.sum()))

    def tensions(self, g, taut, scale):
        return np.where(taut, g, 0.0)

    def evaluate(self, x, g, taut, scale, want_jacobian):
        t = np.zeros(len(self.q))
        t[taut] = x
        w = self.q * scale + self.M @ t
        return w[taut], (self.M[np.ix_(taut, taut)] if want_jacobian else None), w

    def pull_miss(self, aux, g, scale):
        return -aux


def _lcp_by_enumeration(M, q):
    """The LCP's solution by trying every set of taut wires (independent of any Newton)."""
    n = len(q)
    for mask in range(2**n):
        S_ = np.array([(mask >> i) & 1 == 1 for i in range(n)])
        t = np.zeros(n)
        if S_.any():
            t[S_] = np.linalg.solve(M[np.ix_(S_, S_)], -q[S_])
        w = q + M @ t
        if np.all(t >= -1e-12) and np.all(w >= -1e-12):
            return t
    raise AssertionError("no solution (M not a P-matrix)")


@pytest.mark.parametrize("seed", range(12))
def test_complementarity_solves_antagonistic_wires_as_the_enumerated_lcp(seed):
    # four wires in two antagonistic pairs (off-diagonal coupling -0.95 of the diagonal):
    # pulling both of a pair is nearly singular (in the nonlinear large_deflection model this
    # is where an active set of taut wires cycled); the reference is the enumerated LCP
    rng = np.random.default_rng(seed)
    B = np.array([[1.0, -0.95, 0.02, 0.0], [-0.95, 1.0, 0.0, 0.02], [0.02, 0.0, 1.0, -0.95],
                  [0.0, 0.02, -0.95, 1.0]])
    M = B + 1e-3 * np.eye(4)
    assert np.linalg.eigvalsh(M).min() > 0  # positive definite: the LCP has one solution
    q = rng.uniform(-1.0, 1.0, 4)
    problem = _LCPWires(M, q)
    out = S.active_set(problem, problem.cold_guess(1.0), problem.held.copy())
    expected = _lcp_by_enumeration(M, q)
    assert out.ok, out.reason
    t = problem.tensions(out.g, out.taut, 1.0)
    np.testing.assert_allclose(t, expected, atol=1e-9)
    assert np.all(t >= 0.0) and np.array_equal(out.taut, expected > 0.0)
