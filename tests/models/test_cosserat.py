"""Cosserat rod with Rucker-Webster tendon routing: closed forms, the elastica, convergence
order, pull control, slack wires, honest non-convergence and the rod kernels themselves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import activecath as ac
from activecath.design.catheter import replace
from activecath.models import _rod_kernels as K
from activecath.models.cosserat import CosseratModel

NAN = math.nan


@pytest.fixture(scope="module")
def liu(liu2020):
    return ac.get_model("cosserat", liu2020)


@pytest.fixture(scope="module")
def continuous(liu2020):
    """liu2020 with the disks ignored: one continuous rod clamped at s = 0."""
    return ac.get_model("cosserat", liu2020, disks="ignore", steps=256)


@pytest.fixture(scope="module")
def long_rod(two_section):
    """two_section: zero-thickness disks, so a continuous 400 mm rod."""
    return ac.get_model("cosserat", two_section, steps=200)


# --- closed forms ------------------------------------------------------------------------------
def test_single_wire_is_exactly_constant_curvature(continuous, liu2020):
    # Rucker & Webster 2011 (and engine notes): a straight wire ending at the tip, no external
    # load -> constant curvature kappa = tau r / EI. Independent derivation of the rest: the
    # total wrench is zero, so the backbone carries -tau along its tangent and shortens by
    # v3 = 1 - tau/EA; the arc is p(s) = v3 ((1 - cos ks)/k, 0, sin(ks)/k).
    tau = 3.0
    shape = continuous.solve(ac.Actuation(tensions=[tau, 0.0, 0.0]))
    bb = liu2020.backbone
    r = liu2020.wires[0].routing_radius
    kappa = tau * r / bb.bending_stiffness
    v3 = 1.0 - tau / bb.axial_stiffness
    s = shape.s
    expected = np.column_stack([v3 * (1 - np.cos(kappa * s)) / kappa, 0 * s, v3 * np.sin(kappa * s) / kappa])
    np.testing.assert_allclose(shape.positions, expected, rtol=0, atol=1e-13)
    np.testing.assert_allclose(shape.curvatures[:, 1], kappa, rtol=1e-12)
    np.testing.assert_allclose(shape.curvatures[:, [0, 2]], 0.0, atol=1e-9)
    # the wire's path runs at offset r inside the bend: length (v3 - kappa r) L
    assert shape.wire_lengths[0] == pytest.approx((v3 - kappa * r) * liu2020.length, rel=1e-12)
    assert shape.wire_tensions[0] == tau and not shape.wire_slack.any()


def test_rigid_disks_bend_only_the_gaps(liu, liu2020):
    # With rigid disks the constant moment tau r bends only the flexible gaps:
    # theta = tau r L_flex / EI (the linear beam law, exact here), L_flex = 20 mm (errata).
    tau = 2.0
    shape = liu.solve(ac.Actuation(tensions=[tau, 0.0, 0.0]))
    expected = tau * liu2020.wires[0].routing_radius * liu2020.flexible_length / liu2020.backbone.bending_stiffness
    assert liu2020.flexible_length == pytest.approx(0.020)
    assert shape.bending_angles[0] == pytest.approx(expected, rel=1e-10)
    # inside every disk the frame does not turn
    for a, b in liu2020.disk_spans:
        i, j = np.searchsorted(shape.s, [a - 1e-15, b - 1e-15])
        np.testing.assert_allclose(shape.rotations[i], shape.rotations[j], atol=1e-14)


def test_small_tip_force_matches_euler_bernoulli(long_rod, two_section):
    # Cantilever, end load P: deflection P L^3 / 3EI (Euler-Bernoulli) + P L / kGA
    # (Timoshenko shear term). P is chosen so P L^2/EI = 1e-5: geometric nonlinearity ~1e-10.
    bb = two_section.backbone
    L = two_section.length
    P = 1e-5 * bb.bending_stiffness / L**2
    shape = long_rod.solve(ac.Actuation(tensions=[0.0] * 6, tip_force=[P, 0.0, 0.0]))
    expected = P * L**3 / (3 * bb.bending_stiffness) + P * L / bb.shear_stiffness
    assert shape.tip_position[0] == pytest.approx(expected, rel=1e-6)
    assert shape.tip_position[1] == pytest.approx(0.0, abs=1e-15)


def _elastica_tip(alpha: float) -> tuple[float, float]:
    """Cantilever elastica under a perpendicular dead end load, Bisshopp & Drucker (1945).

    alpha = P L^2 / EI. With modulus k, k^2 = (1 + sin theta_L)/2 and sin(phi1) = 1/(k sqrt 2):
    sqrt(alpha) = K(k) - F(phi1, k); the tip lies at x/L = sqrt(2 (2k^2 - 1)/alpha) along the
    undeformed axis and deflects y/L = 1 - 2 (E(k) - E(phi1, k)) / sqrt(alpha).
    (scipy's elliptic functions take the parameter m = k^2.)
    """
    def length_condition(k):
        phi1 = math.asin(1.0 / (k * math.sqrt(2.0)))
        return ellipk(k * k) - ellipkinc(phi1, k * k) - math.sqrt(alpha)

    k = brentq(length_condition, 1 / math.sqrt(2) + 1e-12, 1 - 1e-12, xtol=1e-15)
    phi1 = math.asin(1.0 / (k * math.sqrt(2.0)))
    x = math.sqrt(2 * (2 * k * k - 1) / alpha)
    y = 1 - 2 * (ellipe(k * k) - ellipeinc(phi1, k * k)) / math.sqrt(alpha)
    return x, y


def test_large_tip_force_matches_the_elastica(long_rod, two_section):
    bb = two_section.backbone
    L = two_section.length
    alpha = 3.0
    P = alpha * bb.bending_stiffness / L**2
    shape = long_rod.solve(ac.Actuation(tensions=[0.0] * 6, tip_force=[0.0, P, 0.0]))
    x, y = _elastica_tip(alpha)
    assert y > 0.5  # a genuinely large deflection (tip angle ~ 60 deg)
    # the rod also stretches and shears (P/EA ~ 2e-6, P/kGA ~ 6e-6): allow 2e-5 of L
    assert shape.tip_position[2] / L == pytest.approx(x, abs=2e-5)
    assert shape.tip_position[1] / L == pytest.approx(y, abs=2e-5)
    assert shape.tip_position[0] == pytest.approx(0.0, abs=1e-15)


def test_integrator_converges_at_fourth_order(two_section):
    act = ac.Actuation(tensions=[4.0, 1.0, 0.0, 0.0, 2.0, 0.5], tip_force=[0.0, 0.05, 0.0])
    # pose_tolerance=1: no automatic refinement, each solve stays at its nominal resolution;
    # a tight Newton tolerance so that the solver's stopping error (~1e-10 m at 1e-9 N) does not
    # blur the integrator's
    kw = dict(pose_tolerance=1.0, tolerance=1e-12)
    ref = ac.get_model("cosserat", two_section, steps=1600, **kw).solve(act).tip_position
    errors = []
    for steps in (40, 80, 160):
        tip = ac.get_model("cosserat", two_section, steps=steps, **kw).solve(act).tip_position
        errors.append(np.linalg.norm(tip - ref))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


# --- loads and sections --------------------------------------------------------------------
def test_section_beyond_a_terminated_wire_stays_straight(two_section):
    # A wire ending at section 1's end loads nothing beyond it: section 2 is straight.
    shape = ac.get_model("cosserat", two_section).solve(ac.Actuation(tensions=[3.0, 0, 0, 0, 0, 0]))
    assert shape.bending_angles[0] > 0.3
    assert shape.bending_angles[1] == pytest.approx(0.0, abs=1e-12)
    beyond = shape.s > two_section.section_ends[0] + 1e-9
    np.testing.assert_allclose(shape.internal_forces[beyond], 0.0, atol=1e-12)
    np.testing.assert_allclose(shape.curvatures[beyond], 0.0, atol=1e-10)
    # before the termination the backbone carries the wire's compression
    before = shape.s < two_section.section_ends[0] - 1e-9
    np.testing.assert_allclose(np.linalg.norm(shape.internal_forces[before], axis=1), 3.0, rtol=1e-6)


def test_small_gravity_sag_matches_beam_theory(long_rod, two_section):
    # Uniform load w = rho A g on a cantilever: tip deflection w L^4 / 8EI + w L^2 / 2kGA.
    bb = two_section.backbone
    g = 1e-4  # m/s^2, small enough for the linear result (wL^3/EI ~ 6e-6)
    shape = long_rod.solve(ac.Actuation(tensions=[0.0] * 6, gravity=[-g, 0.0, 0.0]))
    w = bb.mass_per_length * g
    L = two_section.length
    expected = -(w * L**4 / (8 * bb.bending_stiffness) + w * L**2 / (2 * bb.shear_stiffness))
    assert shape.tip_position[0] == pytest.approx(expected, rel=1e-5)


def test_disk_masses_add_point_loads(liu2020):
    # Gravity along the axis only compresses: the disks' weight adds to the base force.
    model = ac.get_model("cosserat", liu2020)
    shape = model.solve(ac.Actuation(tensions=[0.0] * 3, gravity=[0.0, 0.0, -9.81]))
    sec = liu2020.sections[0]
    disk = 6450 * math.pi / 4 * sec.disk_diameter**2 * sec.disk_thickness
    rod = liu2020.backbone.mass_per_length * (liu2020.length - sec.disk_thickness)
    assert shape.internal_forces[-1] == pytest.approx([0, 0, 0], abs=1e-15)
    np.testing.assert_allclose(shape.internal_forces[0], [0, 0, -9.81 * (rod + 4 * disk)], rtol=1e-10)


# --- pull control and slack ----------------------------------------------------------------------
def test_pull_control_round_trip(liu):
    act = ac.Actuation(tensions=[3.0, 0.5, 0.0], tip_force=[0.0, 0.02, 0.0])
    forward = liu.solve(act)
    pulls = forward.wire_displacements
    # the pull includes the wire's stretch over its whole length
    stretch = 3.0 * liu.catheter.wire_compliances[0]
    assert pulls[0] == pytest.approx(liu.catheter.wire_inside_lengths[0] - forward.wire_lengths[0] + stretch)
    back = liu.solve(ac.Actuation(displacements=[pulls[0], NAN, NAN], tensions=[NAN, 0.5, 0.0],
                                  tip_force=[0.0, 0.02, 0.0]))
    assert back.info.converged
    assert back.wire_tensions[0] == pytest.approx(3.0, rel=1e-9)
    np.testing.assert_allclose(back.tip_position, forward.tip_position, atol=1e-12)
    both = liu.solve(ac.Actuation(displacements=[pulls[0], pulls[1], NAN], tensions=[NAN, NAN, 0.0],
                                  tip_force=[0.0, 0.02, 0.0]))
    np.testing.assert_allclose(both.wire_tensions, [3.0, 0.5, 0.0], rtol=1e-8, atol=1e-9)


def test_wire_that_would_push_goes_slack(liu):
    # A tip force toward wire 2 bends the catheter that way and shortens wire 2's path; holding
    # wire 2 at zero pull would then need compression -> slack, zero tension, flagged, and the
    # shape is the one with wire 2 free.
    a2 = liu.catheter.wires[1].angle
    force = 0.05 * np.array([math.cos(a2), math.sin(a2), 0.0])
    shape = liu.solve(ac.Actuation(displacements=[NAN, 0.0, NAN], tensions=[0.0, NAN, 0.0], tip_force=force))
    assert shape.info.converged
    assert shape.wire_slack.tolist() == [False, True, False]
    assert shape.wire_tensions[1] == 0.0
    assert "slack" in shape.info.message
    free = liu.solve(ac.Actuation(tensions=[0.0, 0.0, 0.0], tip_force=force))
    np.testing.assert_allclose(shape.tip_position, free.tip_position, atol=1e-14)
    # the slack wire's geometric shortening exceeds its commanded pull
    assert liu.catheter.wire_inside_lengths[1] - shape.wire_lengths[1] > 0.0
    # holding a wire whose path lengthens makes it taut instead (it pulls back)
    held = liu.solve(ac.Actuation(displacements=[1e-3, 0.0, NAN]))
    assert not held.wire_slack.any() and held.wire_tensions[1] > 0
    # pushing the only wire: slack, straight
    pushed = liu.solve(ac.Actuation(displacements=[-1e-3, NAN, NAN]))
    assert pushed.wire_slack[0] and pushed.wire_tensions[0] == 0.0
    np.testing.assert_allclose(pushed.positions[:, :2], 0.0, atol=1e-15)


# --- solver honesty --------------------------------------------------------------------------------
def test_non_convergence_is_reported(two_section):
    model = ac.get_model("cosserat", two_section, max_iterations=1, continuation=False)
    act = ac.Actuation(tensions=[8.0, 0, 0, 0, 4.0, 0], tip_force=[0.0, 0.3, 0.0])
    with pytest.raises(ac.ConvergenceError, match="did not converge"):
        model.solve(act)
    flagged = model.solve(act, on_failure="flag")
    assert not flagged.info.converged
    assert flagged.info.residual > flagged.info.tolerance
    # one iteration per attempt: the coarse level, then the next (a coarse level may be the
    # unstable one), and the reason lists them
    assert 1 <= flagged.info.iterations <= 2
    assert "cold start" in flagged.info.message
    # the lean fast path is just as honest
    with pytest.raises(ac.ConvergenceError, match="solve_tensions"):
        model.solve_tensions(act.tensions, tip_force=act.tip_force)
    fast = model.solve_tensions(act.tensions, tip_force=act.tip_force, on_failure="flag")
    assert not fast.converged and fast.residual > model.options.tolerance


def test_continuation_rescues_a_hard_cold_solve(two_section):
    model = ac.get_model("cosserat", two_section, max_iterations=4)
    act = ac.Actuation(tensions=[8.0, 0, 0, 0, 4.0, 0], tip_force=[0.0, 0.3, 0.0])
    shape = model.solve(act)
    assert shape.info.converged and shape.info.residual <= shape.info.tolerance
    assert shape.info.extra["continuation_steps"] >= 1
    reference = ac.get_model("cosserat", two_section).solve(act)
    np.testing.assert_allclose(shape.tip_position, reference.tip_position, atol=1e-10)


def test_warm_start_needs_fewer_iterations(two_section):
    model = ac.get_model("cosserat", two_section)
    a = model.solve(ac.Actuation(tensions=[4.0, 1.0, 0, 0, 2.0, 0.5], tip_force=[0, 0.1, 0]))
    act = ac.Actuation(tensions=[4.1, 1.0, 0, 0, 2.0, 0.5], tip_force=[0, 0.1, 0])
    cold = model.solve(act)
    warm = model.solve(act, initial_guess=a)
    # the warm solve reuses the previous Jacobians (Broyden updates) at both levels, so it needs
    # no pass with sensitivities, and no more passes in all
    ec, ew = cold.info.extra, warm.info.extra
    assert ew["warm_start"] and not ec["warm_start"]
    assert ew["sensitivity_passes"] < ec["sensitivity_passes"]
    assert ew["rk4_passes"] <= ec["rk4_passes"]
    np.testing.assert_allclose(warm.tip_position, cold.tip_position, atol=1e-12)


def test_fast_path_is_the_same_solve(two_section):
    model = ac.get_model("cosserat", two_section)
    T = [4.0, 1.0, 0, 0, 2.0, 0.5]
    full = model.solve(ac.Actuation(tensions=T, tip_force=[0, 0.1, 0]))
    fast = model.solve_tensions(T, tip_force=[0, 0.1, 0])
    assert fast.converged
    np.testing.assert_allclose(fast.tip_position, full.tip_position, atol=1e-13)
    np.testing.assert_allclose(fast.tip_rotation, full.tip_rotation, atol=1e-7)
    again = model.solve_tensions(T, tip_force=[0, 0.1, 0], initial_base_moment=fast.base_moment)
    # started at the solution: the fine level needs no step, the coarse one at most two
    assert again.iterations <= 2
    np.testing.assert_allclose(again.tip_position, fast.tip_position, atol=1e-12)


def test_bad_input_names_the_field(liu2020, liu):
    with pytest.raises(ac.ModelInputError, match="steps"):
        CosseratModel(liu2020, steps=0)
    with pytest.raises(ac.ModelInputError, match="disks"):
        CosseratModel(liu2020, disks="soft")
    with pytest.raises(ac.ModelInputError, match="tensions"):
        liu.solve_tensions([1.0, 2.0])
    with pytest.raises(ac.ModelInputError, match="tip_force"):
        liu.solve_tensions([1.0, 0, 0], tip_force=[1.0, math.inf, 0])


# --- the kernels -----------------------------------------------------------------------------------
def test_kernel_sensitivities_match_finite_differences():
    # Forward-mode sensitivities are the exact derivative of the RK4 map: compare with central
    # differences (truncation ~h^2, round-off ~eps/h) on a loaded segment with two tendons.
    y0 = K.initial_state(np.zeros(3), np.eye(3))
    y0[12], y0[16] = 0.01, 2e-4
    EI = 5e-4
    kse, kbt = np.array([8e3, 8e3, 2e4]), np.array([EI, EI, EI / 1.33])
    offsets = np.array([[2.5e-3, 0, 0], [2.5e-3 * math.cos(2.1), 2.5e-3 * math.sin(2.1), 0]])
    tau = np.array([5.0, 1.0])
    Y0 = np.zeros((18, 8))
    Y0[12:, :6] = np.eye(6)
    dtau = np.zeros((2, 8))
    dtau[0, 6] = dtau[1, 7] = 1.0
    f = np.array([0.0, 0.0, -0.1])

    def run(y, t):
        lengths, dlengths = np.zeros(2), np.zeros((2, 8))
        ye, Ye = K.rod_integrate_sens(y, Y0, 0.02, 32, kse, kbt, f, np.zeros(3), offsets, t, dtau,
                                      np.empty((0, 18)), lengths, dlengths)
        return np.concatenate([ye, lengths]), np.vstack([Ye, dlengths])

    _, analytic = run(y0, tau)
    steps = [1e-6] * 3 + [1e-8] * 3 + [1e-5] * 2
    for j, h in enumerate(steps):
        dy, dt = np.zeros(18), np.zeros(2)
        if j < 6:
            dy[12 + j] = h
        else:
            dt[j - 6] = h
        fd = (run(y0 + dy, tau + dt)[0] - run(y0 - dy, tau - dt)[0]) / (2 * h)
        np.testing.assert_allclose(analytic[:, j], fd, rtol=0, atol=1e-8 * np.abs(analytic[:, j]).max())


def test_kernel_load_free_rod_samples_and_plain_call_agree():
    y0 = K.initial_state(np.zeros(3), np.eye(3))
    y0[12], y0[16] = 0.01, 2e-4
    kse, kbt = np.array([8e3, 8e3, 2e4]), np.array([5e-4, 5e-4, 3.8e-4])
    samples = np.zeros((9, 18))
    end = K.rod_integrate(y0, 0.02, 8, kse, kbt, np.zeros(3), np.zeros(3), np.zeros((0, 3)), np.zeros(0),
                          samples, np.zeros(0))
    np.testing.assert_array_equal(samples[0], y0)
    np.testing.assert_array_equal(samples[-1], end)
    # a rigid piece: frame kept, p advances along the tangent, m' = -p' x n exactly
    ye, _ = K.rigid_transfer(end, np.zeros((18, 0)), 1e-3, np.zeros(3))
    R = end[3:12].reshape(3, 3)
    np.testing.assert_allclose(ye[:3], end[:3] + 1e-3 * R[:, 2], atol=1e-16)
    np.testing.assert_allclose(ye[15:], end[15:] - np.cross(1e-3 * R[:, 2], end[12:15]), atol=1e-18)


def test_warm_start_from_another_models_shape(liu2020):
    # A constant-curvature solution (same pulls) is a good first guess: its tensions for the
    # pull-controlled wire and the base moment its geometry implies.
    act = ac.Actuation(displacements=[1.2e-3, NAN, NAN], tensions=[NAN, 0.0, 0.0])
    cc = ac.get_model("constant_curvature", liu2020).solve(act)
    model = ac.get_model("cosserat", liu2020)
    guided = model.solve(act, initial_guess=cc)
    cold = model.solve(act)
    assert guided.info.converged
    np.testing.assert_allclose(guided.tip_position, cold.tip_position, atol=1e-13)
    loaded = ac.Actuation(tensions=[2.0, 0.0, 0.0], tip_force=[0.0, 0.1, 0.0])
    first = model.solve(loaded)
    np.testing.assert_allclose(model._moment_balance(loaded, first.s, first.positions),
                               first.state.fine_guess[:3], atol=1e-12)


def test_unguided_wires_are_refused_when_actuated(liu2020):
    # This model routes every wire along the backbone; an unguided wire is a straight chord.
    wires = list(liu2020.wires)
    wires[0] = replace(wires[0], guided=False)
    cat = replace(liu2020, wires=tuple(wires))
    model = ac.get_model("cosserat", cat)
    with pytest.raises(ac.ModelInputError, match=r"wires\[1\]\.guided"):
        model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    with pytest.raises(ac.ModelInputError, match=r"wires\[1\]\.guided"):
        model.solve_tensions([1.0, 0.0, 0.0])
    assert model.solve(ac.Actuation(tensions=[0.0, 1.0, 0.0])).info.converged


def _hat(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rucker_webster_tip(catheter, tensions, shape):
    """Integrate Rucker & Webster's (2011, Sec. III) body-frame strain ODE from ``shape``'s base
    state to the tip, written out independently of the model: per section, with the wires
    present there, [Kse + A, G; B, Kbt + H] [v'; u'] = [d; c] (straight routing, no distributed
    external load); at each section end the terminating wires' point forces
    F_i = -tau_i R t_i and moments (R r_i) x F_i make the backbone wrench jump, and so do the
    point forces of the continuing wires where their paths kink. Returns the tip state
    (p, R, v, u)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    bb = catheter.backbone
    Kse = np.diag([bb.shear_stiffness, bb.shear_stiffness, bb.axial_stiffness])
    Kbt = np.diag([bb.bending_stiffness, bb.bending_stiffness, bb.torsional_stiffness])
    r = catheter.wire_offsets
    e3 = np.array([0.0, 0.0, 1.0])

    def rhs(s, y, wires):
        R, v, u = y[3:12].reshape(3, 3), y[12:15], y[15:18]
        A, B, G, H = (np.zeros((3, 3)) for _ in range(4))
        a, b = np.zeros(3), np.zeros(3)
        uh = _hat(u)
        for i in wires:
            pb = uh @ r[i] + v  # tendon tangent in the body frame (r_i' = 0)
            Ai = -tensions[i] * _hat(pb) @ _hat(pb) / np.linalg.norm(pb) ** 3
            Bi = _hat(r[i]) @ Ai
            A, B, G, H = A + Ai, B + Bi, G - Ai @ _hat(r[i]), H - Bi @ _hat(r[i])
            ai = Ai @ (uh @ pb)
            a, b = a + ai, b + _hat(r[i]) @ ai
        c = -uh @ Kbt @ u - _hat(v) @ Kse @ (v - e3) - b
        d = -uh @ Kse @ (v - e3) - a
        dvu = np.linalg.solve(np.block([[Kse + A, G], [B, Kbt + H]]), np.concatenate([d, c]))
        return np.concatenate([R @ v, (R @ uh).ravel(), dvu])

    R0 = shape.rotations[0]
    v = np.linalg.solve(Kse, R0.T @ shape.internal_forces[0]) + e3
    u = np.linalg.solve(Kbt, R0.T @ shape.internal_moments[0])
    y = np.concatenate([shape.positions[0], R0.ravel(), v, u])
    start = 0.0
    for k, end in enumerate(catheter.section_ends):
        wires = [i for i, w in enumerate(catheter.wires) if w.section >= k]
        y = solve_ivp(rhs, (start, end), y, args=(wires,), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        if k < len(catheter.sections) - 1:
            # Jump at the section end, body frame (R is continuous). The backbone loses the
            # terminating wires' point loads, and every continuing wire whose tangent kinks
            # here (the strains jump) pushes with tau_j (t_j- - t_j+) at its hole. The kink
            # depends on the strains after the jump, so solve for them.
            v, u = y[12:15], y[15:18]

            def tangent(i, v, u):
                pb = _hat(u) @ r[i] + v
                return pb / np.linalg.norm(pb)

            force = Kse @ (v - e3)
            moment = Kbt @ u
            for i, w in enumerate(catheter.wires):
                if w.section == k:  # F_i = -tau_i t_i acts on the distal side
                    force = force + tensions[i] * tangent(i, v, u)
                    moment = moment + tensions[i] * np.cross(r[i], tangent(i, v, u))
            cont = [i for i, w in enumerate(catheter.wires) if w.section > k]

            def jump(z, force=force, moment=moment, cont=cont, v=v, u=u):
                vp, up = z[:3], z[3:]
                f_ = Kse @ (vp - e3) - force
                m_ = Kbt @ up - moment
                for i in cont:
                    kink = tensions[i] * (tangent(i, vp, up) - tangent(i, v, u))
                    f_, m_ = f_ + kink, m_ + np.cross(r[i], kink)
                return np.concatenate([f_ / Kse[2, 2], m_ / Kbt[0, 0]])

            z = fsolve(jump, np.concatenate([v, u]), xtol=1e-12)
            y = np.concatenate([y[:12], z])
        start = end
    return y, Kse, Kbt


@pytest.mark.parametrize("design", ["liu2020", "two_section"])
def test_agrees_with_rucker_webster_original_formulation(design):
    # Independent check of the total-wrench formulation (one section, and two sections with a
    # termination in the middle): Rucker & Webster's strain ODE started from our base state
    # must land on our tip pose, and its backbone wrench at the tip must balance the tip load
    # plus the tip wires' termination loads.
    cat = ac.load_design(design)
    model = ac.get_model("cosserat", cat, disks="ignore", steps=400)
    T = np.array([3.0, 1.0, 0.0]) if design == "liu2020" else np.array([3.0, 1.0, 0.0, 0.0, 1.5, 0.5])
    F = np.array([0.02, -0.01, 0.0])
    Mt = np.array([0.0, 0.0, 1e-4])
    shape = model.solve(ac.Actuation(tensions=T, tip_force=F, tip_moment=Mt))
    yL, Kse, Kbt = _rucker_webster_tip(cat, T, shape)
    L = cat.length
    np.testing.assert_allclose(yL[:3], shape.tip_position, atol=1e-12 * L / 0.025)
    np.testing.assert_allclose(yL[3:12].reshape(3, 3), shape.tip_rotation, atol=1e-10)
    RL, vL, uL = yL[3:12].reshape(3, 3), yL[12:15], yL[15:18]
    n_tip, m_tip = F.copy(), Mt.copy()
    for i, w in enumerate(cat.wires):
        if w.section == len(cat.sections) - 1:
            pb = _hat(uL) @ cat.wire_offsets[i] + vL
            Fi = -T[i] * RL @ pb / np.linalg.norm(pb)
            n_tip, m_tip = n_tip + Fi, m_tip + np.cross(RL @ cat.wire_offsets[i], Fi)
    np.testing.assert_allclose(RL @ Kse @ (vL - np.array([0, 0, 1.0])), n_tip, atol=1e-9)
    np.testing.assert_allclose(RL @ Kbt @ uL, m_tip, atol=1e-12)


def test_tip_torque_twists_by_ml_over_gj(liu2020):
    # Pure torsion of a round rod: twist angle M L / GJ (Saint-Venant), exact for a straight
    # rod (no coupling without bending).
    model = ac.get_model("cosserat", liu2020, disks="ignore")
    M = 1e-4
    shape = model.solve(ac.Actuation(tensions=[0.0] * 3, tip_moment=[0.0, 0.0, M]))
    phi = M * liu2020.length / liu2020.backbone.torsional_stiffness
    R = shape.tip_rotation
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(phi, rel=1e-10)
    np.testing.assert_allclose(shape.positions[:, :2], 0.0, atol=1e-15)


def test_error_control_refines_a_sharp_bend(two_section):
    # A very sharp bend (37 N on a 400 mm robot): 40 RK4 steps are not enough for the default
    # pose tolerance (1e-6 of the length), so the solve refines by itself; the answer agrees with
    # a much finer fixed discretization within that tolerance.
    act = ac.Actuation(displacements=[30e-3, NAN, NAN, NAN, 15e-3, NAN], tensions=[NAN, 0, 0, 0, NAN, 0])
    auto = ac.get_model("cosserat", two_section).solve(act)
    assert auto.info.converged
    assert auto.info.extra["rk4_steps"] > 40 and auto.info.extra["error_estimate"] <= 1e-6 * two_section.length
    fine = ac.get_model("cosserat", two_section, steps=1280, pose_tolerance=1.0).solve(act)
    assert np.linalg.norm(fine.tip_position - auto.tip_position) < 1e-6 * two_section.length
    # a budget too small for the refinement: not converged, and the reason says why
    tight = ac.get_model("cosserat", two_section, max_steps=80).solve(act, on_failure="flag")
    assert not tight.info.converged and "discretization error estimate" in tight.info.message


def test_sweep_predictor_matches_cold_solves_and_survives_jumps():
    # The warm-start sweep predictor only changes Newton's starting point: every point of a
    # chained sweep, and a point after a jump off the sweep's line, must equal a cold solve to
    # within the solver tolerance (tip position within ~1e-9 m here).
    model = ac.get_model("cosserat", "two_section")
    force = np.array([0.0, 0.1, 0.0])
    base = np.array([2.0, 0.0, 1.0, 0.5, 0.0, 3.0])
    previous = None
    for k, scale in enumerate(np.linspace(0.5, 1.5, 12)):
        tensions = base * scale
        if k == 11:  # leave the line: the predictor must not be trusted blindly
            tensions = np.array([0.0, 4.0, 0.5, 3.0, 0.0, 0.2])
        warm = model.solve_tensions(tensions, tip_force=force, initial_guess=previous)
        cold = model.solve_tensions(tensions, tip_force=force)
        assert warm.converged and cold.converged
        np.testing.assert_allclose(warm.tip_position, cold.tip_position, atol=2e-9)
        previous = warm
