"""Tests of the large-deflection (equivalent bar) model, Liu, Xu, Qi Sec. III.A and Appendix.

The independent reference is a shooting solution of the planar eccentric-column elastica written
here with scipy's solve_ivp: it assumes neither the symmetry of the bar nor elliptic integrals,
only (A.1) in moment form and straight wires between their holes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

import activecath as ac
from activecath.design.geometry import rotation_from_bend
from activecath.design.units import DEG, MM
from activecath.models.large_deflection import (
    EquivalentBar,
    LargeDeflectionModel,
    bend_from_load,
    exact_moment_arm,
    paper_moment_arm,
)
from activecath.models.large_deflection._elastica import _amplitude, _ellip_e, _ellip_f

NAN = float("nan")
READINGS = ["per_unit", "whole"]
MOMENTS = ["paper", "exact"]


def model(cat, **kw) -> LargeDeflectionModel:
    return ac.get_model("large_deflection", cat, **kw)


# --- independent reference: shooting on the eccentric-column elastica ---------------------------
def shoot_bar(P: float, EI: float, r: float, L: float):
    """Planar bar from the clamped base (tangent +W) under a wire of tension P from the base hole
    (U, W) = (r, 0) to the hole r * n_tip beside the tip, straight in between.

    EI psi' = P (b - p) . n_line (the moment of the wire force about p, A.1), psi(0) = 0,
    p(0) = 0. The wire line's angle gamma to W is unknown: it is shot until the tip hole lies on
    the line. Returns (gamma, solution) with dense output of (U, W, psi) over [0, L].
    """

    def run(gamma):
        n = np.array([math.cos(gamma), -math.sin(gamma)])  # line normal toward +U
        b = np.array([r, 0.0])

        def rhs(s, y):
            p = y[:2]
            return [math.sin(y[2]), math.cos(y[2]), P / EI * float((b - p) @ n)]

        return solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                         atol=1e-16, dense_output=True)

    def miss(gamma):
        sol = run(gamma)
        U, W, psi = sol.y[:, -1]
        a = np.array([U + r * math.cos(psi), W - r * math.sin(psi)])
        n = np.array([math.cos(gamma), -math.sin(gamma)])
        return float((a - np.array([r, 0.0])) @ n)

    gamma = brentq(miss, 1e-6, 1.5, xtol=1e-16, rtol=1e-15)
    return gamma, run(gamma)


@pytest.mark.parametrize("tension", [0.5, 2.0, 4.0])
def test_whole_bar_matches_shooting_ode(liu2020, tension):
    """Closed-form elastica (A.10)-(A.22) against the shooting ODE, shape and (A.30) lengths."""
    m = model(liu2020, equivalent_bar="whole")
    shape = m.solve(ac.Actuation(tensions=[tension, 0.0, 0.0]))
    EI, r, L = liu2020.backbone.bending_stiffness, 2.5 * MM, liu2020.length
    gamma, sol = shoot_bar(tension, EI, r, L)
    U, W, psi = sol.sol(shape.s)
    theta0 = psi[-1]
    # Symmetry of the bar (the half model, Fig. 4c): the wire line is parallel to the chord.
    assert gamma == pytest.approx(theta0 / 2, rel=1e-9)
    assert shape.bending_angles[0] == pytest.approx(theta0, rel=1e-9)
    ref = np.column_stack([U, np.zeros_like(U), W])
    np.testing.assert_allclose(shape.positions, ref, rtol=0, atol=1e-9 * L)
    np.testing.assert_allclose(shape.rotations, rotation_from_bend(psi, 0.0), rtol=0, atol=1e-9)
    # (A.26)-(A.30) from the ODE's tip: holes b_i = r d_i', a_i = O' + r R d_i' for all wires.
    R = rotation_from_bend(theta0, 0.0)
    tip = ref[-1]
    for i, w in enumerate(liu2020.wires):
        d = w.direction
        length = np.linalg.norm(tip + r * R @ d - r * d)
        assert shape.wire_lengths[i] == pytest.approx(length, rel=1e-9)


def test_per_unit_matches_shooting_ode_chain(liu2020):
    """per_unit: every gap is the shooting bar of length g, the disks rigid; compose in-plane."""
    m = model(liu2020)  # default: per_unit, paper moment
    P = 5.0
    shape = m.solve(ac.Actuation(tensions=[P, 0.0, 0.0]))
    EI, r = liu2020.backbone.bending_stiffness, 2.5 * MM
    gaps = liu2020.gap_spans
    g = gaps[0, 1] - gaps[0, 0]
    t = liu2020.sections[0].disk_thickness
    _, sol = shoot_bar(P, EI, r, g)
    U, W, psi = sol.y[:, -1]

    def rot(a):
        return np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])  # (U, W)

    p = np.array([0.0, t])  # top of the base plate
    heading = 0.0
    chord_sum = 0.0
    for _ in range(liu2020.sections[0].disk_count):
        start_hole = p + rot(heading) @ np.array([r, 0.0])
        p = p + rot(heading) @ np.array([U, W])
        heading += psi
        end_hole = p + rot(heading) @ np.array([r, 0.0])
        chord_sum += np.linalg.norm(end_hole - start_hole)
        p = p + rot(heading) @ np.array([0.0, t])  # rigid disk
    np.testing.assert_allclose(shape.tip_position, [p[0], 0.0, p[1]], rtol=0, atol=1e-9 * g)
    assert shape.bending_angles[0] == pytest.approx(4 * psi, rel=1e-9)
    # Wire 1: straight through the five plates, chords across the gaps (A.30 per unit, A.33).
    length = 5 * t + chord_sum
    assert shape.wire_lengths[0] == pytest.approx(length, rel=1e-9)
    assert liu2020.length - shape.wire_lengths[0] == pytest.approx(4 * (g - chord_sum / 4), rel=1e-9)


def test_elliptic_integrals_beyond_unit_parameter():
    """Reciprocal-modulus forms for m > 1 against direct quadrature of F and E."""
    for m, phi in [(1.5, 0.5), (3.0, 0.3), (0.4, 1.2), (1.0, 0.7)]:
        F = quad(lambda t, m=m: 1 / math.sqrt(1 - m * math.sin(t) ** 2), 0, phi, epsabs=0, epsrel=1e-13)[0]
        E = quad(lambda t, m=m: math.sqrt(1 - m * math.sin(t) ** 2), 0, phi, epsabs=0, epsrel=1e-13)[0]
        assert float(_ellip_f(phi, m)) == pytest.approx(F, rel=1e-13)
        assert float(_ellip_e(phi, m)) == pytest.approx(E, rel=1e-13)
        assert float(_amplitude(np.array([F]), m)[0]) == pytest.approx(phi, rel=1e-13)


def test_large_parameter_bar_matches_shooting():
    """A bar with k e > 2 (parameter m > 1): the closed form still matches the ODE."""
    EI, r, L, P = 1e-4, 0.05, 1e-3, 0.5  # a stubby bar: k e ~ 3.5
    k = math.sqrt(P / EI)
    theta, _ = bend_from_load(k, lambda th: r * np.cos(th / 2), L)
    bar = EquivalentBar(length=L, theta=theta, k=k, moment_arm=r * math.cos(theta / 2), load=P)
    assert bar.m > 1.0
    gamma, sol = shoot_bar(P, EI, r, L)
    assert theta == pytest.approx(sol.y[2, -1], rel=1e-9)
    s = np.linspace(0, L, 7)
    pos, _, _ = bar.poses(s)
    U, W, _ = sol.sol(s)
    np.testing.assert_allclose(pos[:, [0, 2]], np.column_stack([U, W]), rtol=0, atol=1e-9 * L)


# --- the printed formulas ------------------------------------------------------------------------
def a16_as_printed(theta0, beta0, P, r):
    """(A.16) with (A.11), (A.12), (A.13), (A.14), (A.15) as the errata correct them."""
    R = rotation_from_bend(theta0, beta0)
    d_prime = [np.array([1.0, 0, 0]), np.array([-0.5, math.sqrt(3) / 2, 0]),
               np.array([-0.5, -math.sqrt(3) / 2, 0])]
    c = np.array([math.sin(theta0 / 2) * math.cos(beta0), math.sin(theta0 / 2) * math.sin(beta0),
                  math.cos(theta0 / 2)])
    sin_phi = [math.sin(math.acos(float(R @ d @ c))) for d in d_prime]
    b = beta0 % (2 * math.pi)
    i, j, m = (0, 1, 1) if b <= 2 * math.pi / 3 else (1, 2, 2) if b <= 4 * math.pi / 3 else (2, 0, 3)
    num = math.sin(math.pi / 3) * sin_phi[i] * sin_phi[j]
    den = (sin_phi[j] * math.sin(2 * math.pi / 3 * m - b)
           + sin_phi[i] * math.sin(b - 2 * math.pi / 3 * m + 2 * math.pi / 3))
    return num / den * P * r


@pytest.mark.parametrize("beta_deg", [0.0, 25.0, 60.0, 119.0, 170.0, 240.0, 300.0])
@pytest.mark.parametrize("theta_deg", [5.0, 40.0, 80.0])
def test_paper_moment_arm_is_a16(beta_deg, theta_deg):
    a = np.radians([0.0, 120.0, 240.0])
    r = 2.5 * MM
    e = float(paper_moment_arm(theta_deg * DEG, beta_deg * DEG, a, [r] * 3))
    assert e == pytest.approx(a16_as_printed(theta_deg * DEG, beta_deg * DEG, 1.0, r), rel=1e-13)


def test_a16_reduces_to_single_wire_and_differs_from_exact_between_wires():
    a = np.radians([0.0, 120.0, 240.0])
    r = 2.5 * MM
    th = 0.8
    # On a wire: M = P r cos(theta0/2) (errata), both forms.
    assert float(paper_moment_arm(th, 0.0, a, [r] * 3)) == pytest.approx(r * math.cos(th / 2), rel=1e-14)
    e_exact, beta = exact_moment_arm(th, [1.0, 0, 0], a, [r] * 3)
    assert float(e_exact) == pytest.approx(r * math.cos(th / 2), rel=1e-14) and beta == 0.0
    # Midway (60 deg): exact e = (r/2) cos(theta/2); (A.16) uses the full hole distance
    # r sqrt(1 - sin^2(theta/2) cos^2(60 deg)) (A.15) -- a few per cent more at 0.8 rad.
    e_exact, beta = exact_moment_arm(th, [1.0, 1.0, 0], a, [r] * 3)
    assert beta == pytest.approx(60 * DEG, rel=1e-14)
    e_paper = float(paper_moment_arm(th, beta, a, [r] * 3))
    expected = math.sqrt(1 - math.sin(th / 2) ** 2 * 0.25) / math.cos(th / 2)
    assert e_paper / float(e_exact) == pytest.approx(expected, rel=1e-13)
    assert 0.03 < expected - 1 < 0.07


def test_tip_is_a20_and_wire_lengths_are_a30(liu2020):
    """Whole bar: O' of (A.20) with the corrected c (A.14), R of (A.11) = geometry.rotation_from_bend,
    T = Trans(O') Rot (A.23), holes r d_i' (A.12 corrected), lengths (A.30)."""
    m = model(liu2020, equivalent_bar="whole", moment="exact")
    shape = m.solve(ac.Actuation(tensions=[2.0, 1.5, 0.0]))
    bar = shape.state.bars[0]
    O, R = bar.tip()
    np.testing.assert_allclose(shape.tip_position, O, atol=1e-15)
    np.testing.assert_allclose(shape.tip_rotation, R, atol=1e-14)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, O
    for i, w in enumerate(liu2020.wires):
        a = (T @ np.append(w.routing_radius * w.direction, 1.0))[:3]
        b = w.routing_radius * w.direction
        assert shape.wire_lengths[i] == pytest.approx(np.linalg.norm(a - b), rel=1e-13)
        # The wire path is the straight segment (A.30 measures).
        np.testing.assert_allclose(shape.wire_paths[i], [b, a], atol=1e-15)


@pytest.mark.parametrize("reading", READINGS)
def test_wire_lengths_equal_path_lengths(liu2020, reading):
    shape = model(liu2020, equivalent_bar=reading).solve(ac.Actuation(tensions=[3.0, 1.0, 0.0]))
    for i, path in enumerate(shape.wire_paths):
        length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
        assert shape.wire_lengths[i] == pytest.approx(length, rel=1e-13)


def test_curvature_is_the_first_integral(liu2020):
    """(A.5): at the bar's ends EI kappa = M = P e, at the middle EI kappa = P (delta_y + e)."""
    m = model(liu2020, equivalent_bar="whole")
    P = 3.0
    shape = m.solve(ac.Actuation(tensions=[P, 0.0, 0.0]))
    bar = shape.state.bars[0]
    EI = liu2020.backbone.bending_stiffness
    _, _, kappa = bar.poses(np.array([0.0, bar.length / 2, bar.length]))
    np.testing.assert_allclose(kappa * EI, [P * bar.moment_arm, P * (bar.delta_y + bar.moment_arm),
                                            P * bar.moment_arm], rtol=1e-12)
    # Reported curvature vectors point toward the bend (local y for beta = 0).
    assert np.all(shape.curvatures[:, 1] > 0) and np.allclose(shape.curvatures[:, [0, 2]], 0)


# --- limits ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("reading", READINGS)
def test_straight_at_zero_tension(liu2020, reading):
    shape = model(liu2020, equivalent_bar=reading).solve(ac.Actuation(tensions=[0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(shape.positions[:, :2], 0.0)
    np.testing.assert_allclose(shape.positions[:, 2], shape.s, atol=1e-18)
    np.testing.assert_array_equal(shape.wire_lengths, liu2020.wire_inside_lengths)
    np.testing.assert_array_equal(shape.wire_displacements, 0.0)


@pytest.mark.parametrize("reading", READINGS)
def test_small_load_limit_is_the_linear_beam_law(liu2020, reading):
    """P -> 0: theta = P r L_bending / EI (constant moment P r; the P y term is second order),
    L_bending = flexible length (per_unit) or the section length (whole); wire shortening
    -> r theta cos(alpha - beta), eqs. (5)-(7). The relative error is the beam-column
    amplification k^2 L^2 / 12 (secant formula), 1e-5 for the whole bar here."""
    P = 1e-4
    shape = model(liu2020, equivalent_bar=reading).solve(ac.Actuation(tensions=[P, 0.0, 0.0]))
    EI, r = liu2020.backbone.bending_stiffness, 2.5 * MM
    L = liu2020.flexible_length if reading == "per_unit" else liu2020.length
    theta = P * r * L / EI
    assert shape.bending_angles[0] == pytest.approx(theta, rel=2e-5)
    shortening = liu2020.wire_inside_lengths - shape.wire_lengths
    np.testing.assert_allclose(shortening, r * theta * np.cos(liu2020.wire_angles), rtol=2e-4)
    if reading == "per_unit":  # the same limit as the constant-curvature model
        cc = ac.get_model("constant_curvature", liu2020).solve(ac.Actuation(tensions=[P, 0.0, 0.0]))
        assert shape.bending_angles[0] == pytest.approx(cc.bending_angles[0], rel=1e-5)


def test_small_deflection_limit_is_the_secant_formula():
    """e -> 0 at fixed k: the linearized (A.1), EI y'' + P y = -M with y(0) = y(L) = 0, gives the
    end slope e k tan(kL/2) (Timoshenko & Gere 1.11), so theta0 -> 2 e k tan(kL/2)."""
    L = 0.02
    for kL in (0.5, 2.0, 3.0):
        k = kL / L
        e = 1e-9
        theta, _ = bend_from_load(k, lambda th, e=e: e * np.cos(th / 2), L)
        assert theta == pytest.approx(2 * e * k * math.tan(kL / 2), rel=1e-8)


# --- round trips and control --------------------------------------------------------------------
@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("beta_deg", [0.0, 37.0, 60.0, 200.0, -75.0])
def test_forward_of_inverse(liu2020, reading, moment, beta_deg):
    m = model(liu2020, equivalent_bar=reading, moment=moment)
    target = ac.BendTarget(angle=45 * DEG, direction=beta_deg * DEG)
    sol = m.inverse_bend([target])
    assert sol.success, sol.reason
    assert np.count_nonzero(sol.tensions) <= 2  # one wire or the adjacent pair
    shape = m.solve(ac.Actuation(tensions=sol.tensions))
    assert shape.bending_angles[0] == pytest.approx(target.angle, abs=1e-12)
    assert math.remainder(shape.bending_directions[0] - target.direction, 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-12)
    # Pull control of the same displacements returns the same tensions.
    pulled = m.solve(sol.pull_actuation())
    np.testing.assert_allclose(pulled.wire_tensions, sol.tensions, rtol=1e-9, atol=1e-12)
    assert pulled.bending_angles[0] == pytest.approx(target.angle, abs=1e-10)


def test_pull_control_with_stretch_and_slack(liu2020):
    m = model(liu2020)
    c = liu2020.wire_compliances
    # Wires 2 and 3 held at zero pull: their paths lengthen, so they are stretched (taut).
    held = m.solve(ac.Actuation(displacements=[3.0 * MM, 0.0, 0.0]))
    short = liu2020.wire_inside_lengths - held.wire_lengths
    t = held.wire_tensions
    assert held.info.converged and short[1] < 0 and short[2] < 0
    # Pull = geometric shortening + stretch (the base-module convention), for every held wire.
    np.testing.assert_allclose(short + c * t, [3.0 * MM, 0.0, 0.0], atol=1e-12)
    assert t[1] > 0 and not held.wire_slack.any()
    # Let out by 1 mm, more than their paths lengthen: slack, zero tension.
    shape = m.solve(ac.Actuation(displacements=[3.0 * MM, -1.0 * MM, -1.0 * MM]))
    short = liu2020.wire_inside_lengths - shape.wire_lengths
    assert shape.info.converged and short[1] > -1.0 * MM
    assert shape.wire_tensions[1] == 0 and shape.wire_tensions[2] == 0
    assert shape.wire_slack[1] and shape.wire_slack[2] and not shape.wire_slack[0]
    assert short[0] + c[0] * shape.wire_tensions[0] == pytest.approx(3.0 * MM, abs=1e-12)
    # Inextensible wires: the whole pull is geometric.
    rigid = replace(liu2020, wires=tuple(replace(w, youngs_modulus=None) for w in liu2020.wires))
    stiff = model(rigid).solve(ac.Actuation(displacements=[1.0 * MM, NAN, NAN]))
    assert liu2020.length - stiff.wire_lengths[0] == pytest.approx(1.0 * MM, abs=1e-12)
    # Mixed: a tension on wire 2, a pull on wire 1.
    mixed = m.solve(ac.Actuation(displacements=[2.0 * MM, NAN, NAN], tensions=[NAN, 1.0, NAN]))
    assert mixed.info.converged and mixed.wire_tensions[1] == 1.0
    assert mixed.wire_displacements[0] == pytest.approx(2.0 * MM, abs=1e-12)


def test_multi_section_round_trip_and_loads(two_section):
    m = model(two_section)
    targets = [ac.BendTarget(angle=40 * DEG, direction=20 * DEG, section=0),
               ac.BendTarget(angle=60 * DEG, direction=-100 * DEG, section=1)]
    sol = m.inverse_bend(targets)
    assert sol.success, sol.reason
    shape = m.solve(ac.Actuation(tensions=sol.tensions))
    np.testing.assert_allclose(shape.bending_angles, [40 * DEG, 60 * DEG], atol=1e-12)
    np.testing.assert_allclose(shape.bending_directions, [20 * DEG, -100 * DEG], atol=1e-12)
    # Section 1's bars carry every wire, section 2's only its own (wires 4-6).
    loads = shape.info.extra["bar_loads"]
    assert loads[0] == pytest.approx(sol.tensions.sum(), rel=1e-14)
    assert loads[1] == pytest.approx(sol.tensions[3:].sum(), rel=1e-14)
    pulled = m.solve(sol.pull_actuation())
    np.testing.assert_allclose(pulled.wire_tensions, sol.tensions, rtol=1e-8, atol=1e-10)


def test_whole_catheter_target(two_section):
    m = model(two_section)
    sol = m.inverse_bend([ac.BendTarget(angle=40 * DEG, direction=20 * DEG)])
    assert sol.success, sol.reason
    theta, beta = sol.shape.tip_bend
    assert theta == pytest.approx(40 * DEG, abs=1e-12) and beta == pytest.approx(20 * DEG, abs=1e-12)


# --- Table II ----------------------------------------------------------------------------------------
# Our faithful values for liu2020, wire 1 pulled (beta = 0), default reading (per_unit, A.16):
# geometric shortening (A.30, A.33) and the pull including stretch T L_wire / EA, in mm.
# Source: this model (docs/large_deflection.md shows them next to the paper). The printed
# large-deflection column (0.283 ... 3.281 mm) could not be reproduced (errata note): no fit.
TABLE2_PER_UNIT_GEOMETRIC = [0.218559, 0.657967, 1.322462, 1.992869, 2.668569]
TABLE2_PER_UNIT_WITH_STRETCH = [0.688117, 2.057139, 4.095108, 6.118149, 8.130236]
TABLE2_WHOLE_GEOMETRIC = [0.226250, 0.729491, 1.618348, 2.672440, 3.890529]


@pytest.mark.regression  # expected values are this project's own earlier output
def test_table2_faithful_column(liu2020, table2):
    per_unit, whole = model(liu2020), model(liu2020, equivalent_bar="whole")
    geo, pull, geo_whole = [], [], []
    for angle in table2["angle_deg"]:
        target = [ac.BendTarget(angle=angle * DEG)]
        sol = per_unit.inverse_bend(target)
        assert sol.success and sol.tensions[1] == sol.tensions[2] == 0.0
        # Self-consistent: forward(inverse(theta)) = theta, and pull control returns it.
        assert per_unit.solve(sol.pull_actuation()).bending_angles[0] == pytest.approx(angle * DEG, abs=1e-10)
        geo.append((liu2020.length - sol.shape.wire_lengths[0]) / MM)
        pull.append(sol.displacements[0] / MM)
        sw = whole.inverse_bend(target)
        geo_whole.append((liu2020.length - sw.shape.wire_lengths[0]) / MM)
    np.testing.assert_allclose(geo, TABLE2_PER_UNIT_GEOMETRIC, atol=1e-6)
    np.testing.assert_allclose(pull, TABLE2_PER_UNIT_WITH_STRETCH, atol=1e-6)
    np.testing.assert_allclose(geo_whole, TABLE2_WHOLE_GEOMETRIC, atol=1e-6)
    # Small angles: both readings approach the circular-arc r theta (Table II, last column).
    assert geo[0] == pytest.approx(2.5 * 5 * DEG, rel=2e-3)
    # The printed column is off ours by more than its rounding everywhere (errata).
    assert np.all(np.abs(np.array(geo) - table2["large_deflection_mm"]) > 0.01)
    assert np.all(np.abs(np.array(geo_whole) - table2["large_deflection_mm"]) > 0.01)


# --- honesty and errors ------------------------------------------------------------------------------
def test_too_large_tension_is_not_silent(liu2020):
    m = model(liu2020, equivalent_bar="whole")
    with pytest.raises(ac.ConvergenceError, match="beyond"):
        m.solve(ac.Actuation(tensions=[50.0, 0.0, 0.0]))
    flagged = m.solve(ac.Actuation(tensions=[50.0, 0.0, 0.0]), on_failure="flag")
    assert not flagged.info.converged and "180 deg" in flagged.info.message


def test_pure_compression_beyond_euler_is_flagged(liu2020):
    m = model(liu2020, equivalent_bar="whole")
    assert m.solve(ac.Actuation(tensions=[1.0, 1.0, 1.0])).bending_angles[0] == 0.0
    with pytest.raises(ac.ConvergenceError, match="Euler"):
        m.solve(ac.Actuation(tensions=[5.0, 5.0, 5.0]))


def test_unreachable_target_is_reported(two_section):
    m = model(two_section, equivalent_bar="whole")
    sol = m.inverse_bend([ac.BendTarget(angle=40 * DEG, direction=20 * DEG, section=0),
                          ac.BendTarget(angle=60 * DEG, direction=-100 * DEG, section=1)])
    assert not sol.success and "not reachable" in sol.reason


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"equivalent_bar": "half"}, "equivalent_bar"), ({"moment": "sine"}, "moment"),
     ({"points_per_span": 0}, "points_per_span"), ({"bar": 1}, "unknown option")],
)
def test_bad_options_name_the_field(liu2020, kwargs, field):
    with pytest.raises(ac.ModelInputError, match=field):
        model(liu2020, **kwargs)


def test_refused_inputs_name_the_field(liu2020, two_section):
    m = model(liu2020)
    with pytest.raises(ac.ModelInputError, match="tip_force"):
        m.solve(ac.Actuation(tensions=[1.0, 0, 0], tip_force=[0, 0, 1.0]))
    with pytest.raises(ac.ModelInputError, match="tip_moment"):
        m.solve(ac.Actuation(tensions=[1.0, 0, 0], tip_moment=[0, 0.01, 0]))
    with pytest.raises(ac.ModelInputError, match="gravity"):
        m.solve(ac.Actuation(tensions=[1.0, 0, 0], gravity=[0, 0, -9.81]))
    with pytest.raises(ac.ModelInputError, match="section 3"):
        m.inverse_bend([ac.BendTarget(angle=0.1, section=2)])
    loose = replace(liu2020, wires=(replace(liu2020.wires[0], guided=False),) + liu2020.wires[1:])
    with pytest.raises(ac.ModelInputError, match=r"wires\[1\]\.guided"):
        model(loose)
    assert model(loose, equivalent_bar="whole").solve(ac.Actuation(tensions=[1.0, 0, 0])).info.converged
    odd = replace(two_section, wires=two_section.wires[:3] + (
        replace(two_section.wires[3], angle=0.0, routing_radius=8 * MM),) + two_section.wires[4:])
    with pytest.raises(ac.ModelInputError, match="routing_radius"):
        model(odd)
    assert model(odd, moment="exact").solve(ac.Actuation(tensions=[1.0, 0, 0, 1.0, 0, 0])).info.converged


def test_pull_iteration_limit_is_flagged(liu2020):
    m = model(liu2020, max_iterations=1)
    with pytest.raises(ac.ConvergenceError, match="Newton"):
        m.solve(ac.Actuation(displacements=[2.0 * MM, NAN, NAN]))
    flagged = m.solve(ac.Actuation(displacements=[2.0 * MM, NAN, NAN]), on_failure="flag")
    assert not flagged.info.converged and flagged.info.residual > flagged.info.tolerance


def test_direction_no_wire_pair_spans_is_unreachable(liu2020):
    two = replace(liu2020, wires=(liu2020.wires[0], replace(liu2020.wires[1], angle=math.pi)))
    for moment in MOMENTS:
        m = model(two, moment=moment)
        sol = m.inverse_bend([ac.BendTarget(angle=0.3, direction=1.0)])
        assert not sol.success and "180 deg or more apart" in sol.reason
        assert m.inverse_bend([ac.BendTarget(angle=0.3, direction=math.pi)]).success


def test_whole_reading_multi_section_round_trip(two_section):
    m = model(two_section, equivalent_bar="whole", moment="exact")
    targets = [ac.BendTarget(angle=10 * DEG, direction=20 * DEG, section=0),
               ac.BendTarget(angle=10 * DEG, direction=-100 * DEG, section=1)]
    sol = m.inverse_bend(targets)
    assert sol.success, sol.reason
    np.testing.assert_allclose(sol.shape.bending_angles, [10 * DEG, 10 * DEG], atol=1e-12)
    # Section 2 starts where section 1's bar ends: its start frame is section 1's tip frame.
    bar0 = sol.shape.state.bars[0]
    O, R = bar0.tip()
    i = int(np.searchsorted(sol.shape.s, two_section.section_ends[0] - 1e-13))
    np.testing.assert_allclose(sol.shape.positions[i], O, atol=1e-14)
    np.testing.assert_allclose(sol.shape.rotations[i], R, atol=1e-14)


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("moment", MOMENTS)
def test_random_round_trips(liu2020, reading, moment):
    rng = np.random.default_rng(20261213)
    m = model(liu2020, equivalent_bar=reading, moment=moment)
    for theta, beta in zip(rng.uniform(0.5, 80, 8) * DEG, rng.uniform(-180, 180, 8) * DEG, strict=True):
        sol = m.inverse_bend([ac.BendTarget(angle=theta, direction=beta)])
        assert sol.success, sol.reason
        assert sol.residual <= 1e-9


def test_quasi_static_path_matches_independent_solves(liu2020):
    m = model(liu2020)
    pulls = [ac.Actuation(displacements=[d * MM, NAN, NAN]) for d in (0.5, 1.0, 2.0, 1.0)]
    path = m.solve_path(pulls)
    for a, shape in zip(pulls, path, strict=True):
        cold = m.solve(a)
        assert shape.bending_angles[0] == pytest.approx(cold.bending_angles[0], rel=1e-10)


@pytest.mark.parametrize("reading", READINGS)
def test_bar_satisfies_a4_with_its_boundary_conditions(liu2020, reading):
    """Integrate (A.4) theta'' + k^2 sin(theta) = 0 in the chord frame from the loaded end with
    theta = theta0/2 and EI theta' = -M = -P e, x' = cos(theta), y' = sin(theta) (A.17): the
    middle must have theta = 0, (x, y) = (delta_x, delta_y) (A.18-19), the far end theta = -theta0/2,
    y = 0, x = 2 delta_x."""
    bar = model(liu2020, equivalent_bar=reading, moment="exact").solve(
        ac.Actuation(tensions=[4.0, 2.0, 0.0])).state.bars[0]
    k, L = bar.k, bar.length

    def rhs(s, z):
        return [z[1], -k * k * math.sin(z[0]), math.cos(z[0]), math.sin(z[0])]

    sol = solve_ivp(rhs, (0, L), [bar.theta / 2, -k * k * bar.moment_arm, 0.0, 0.0],
                    method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True)
    mid, end = sol.sol(L / 2), sol.y[:, -1]
    assert abs(mid[0]) < 1e-9 * bar.theta
    assert mid[2] == pytest.approx(bar.delta_x, rel=1e-9) and mid[3] == pytest.approx(bar.delta_y, rel=1e-9)
    assert end[0] == pytest.approx(-bar.theta / 2, rel=1e-9)
    assert abs(end[3]) < 1e-9 * L and end[2] == pytest.approx(bar.chord, rel=1e-9)
