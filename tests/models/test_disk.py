"""The disk-resolved model: chord geometry, friction, slack, limits and error paths.

Reference values come from (a) an independent planar derivation of a single gap written below
(scipy's solve_ivp on the planar Reissner rod plus a 1-D root find for the chord angle), (b)
the exact constant curvature tau r / EI of a single straight wire without external load
(Rucker & Webster 2011, doi:10.1109/TRO.2011.2160469), which chords must approach as disks
multiply, (c) the ``cosserat`` model in the many-thin-disk limit, and (d) symmetry and
equilibrium identities.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import activecath as ac
from activecath.design.catheter import Backbone, Catheter, Material, Section, Wire, replace
from activecath.design.routing import wire_face_arc_lengths
from activecath.models.base import ConvergenceError, ModelInputError
from activecath.models.disk import DiskModel
from activecath.models.disk._problem import DiskProblem

warnings.filterwarnings("ignore", category=Warning, module="numba")

MM = 1e-3


def single_gap(thickness: float, mu: float = 0.0, length: float = 20 * MM) -> Catheter:
    """One disk above the base plate on a short NiTi rod, one wire at 2.5 mm."""
    return Catheter(
        name="single_gap",
        backbone=Backbone(outer_diameter=0.6 * MM, material=Material(youngs_modulus=80e9, poisson_ratio=0.33)),
        sections=(Section(length=length, disk_count=1, disk_thickness=thickness, disk_diameter=6 * MM),),
        wires=(Wire(section=0, angle=0.0, routing_radius=2.5 * MM, diameter=0.3 * MM,
                    youngs_modulus=800e6, free_length=5 * MM, friction_coefficient=mu),),
    )


def planar_single_gap(cat: Catheter, tension: float, mu: float = 0.0):
    """Independent derivation of the single-gap equilibrium (planar, x-z plane).

    The wire runs from the base-plate hole (r, 0, t) in one chord of angle alpha (from the
    axis toward +x) to the upper disk's lower-face hole and ends there. The chord's tension
    is tau_c = tau exp(-mu alpha) (capstan over the wrap alpha at the base-plate hole, the wire
    being pulled). Equilibrium of everything above a cut in the gap: backbone force
    n = -tau_c d (d = (sin alpha, 0, cos alpha)) and, about the gap start where the cut
    crosses the chord at the base hole, m_y(0) = tau_c r cos alpha (m + o x tau_c d = 0).
    The load-free planar Reissner rod (angle psi, curvature psi' = m_y / EI, shear and
    extension v1 = n.e1 / GA, v3 = 1 + n.e3 / EA, m_y' = -(p' x n)_y) is integrated over the
    gap; the chord angle must then point at the disk's hole: a 1-D root find for alpha.
    """
    bb = cat.backbone
    EI, EA, GA = bb.bending_stiffness, bb.axial_stiffness, bb.shear_stiffness
    t = cat.sections[0].disk_thickness
    r = cat.wires[0].routing_radius
    gap = cat.length - 2 * t

    def shoot(alpha):
        tc = tension * math.exp(-mu * alpha)
        nx, nz = -tc * math.sin(alpha), -tc * math.cos(alpha)

        def rhs(_, y):
            x, z, psi, my = y
            e1 = (math.cos(psi), -math.sin(psi))  # local x axis (x, z components)
            e3 = (math.sin(psi), math.cos(psi))   # tangent
            v1 = (nx * e1[0] + nz * e1[1]) / GA
            v3 = 1.0 + (nx * e3[0] + nz * e3[1]) / EA
            px, pz = v1 * e1[0] + v3 * e3[0], v1 * e1[1] + v3 * e3[1]
            return [px, pz, my / EI, -(pz * nx - px * nz)]

        sol = solve_ivp(rhs, (0, gap), [0.0, t, 0.0, tc * r * math.cos(alpha)], rtol=1e-13, atol=1e-16)
        x, z, psi, _ = sol.y[:, -1]
        hole = (x + r * math.cos(psi), z - r * math.sin(psi))
        return x, z, psi, hole, tc

    def mismatch(alpha):
        hole = shoot(alpha)[3]
        return math.atan2(hole[0] - r, hole[1] - t) - alpha

    alpha = brentq(mismatch, 0.0, 0.5, xtol=1e-15)
    x, z, psi, hole, tc = shoot(alpha)
    tip = (x + t * math.sin(psi), z + t * math.cos(psi))
    chord = math.hypot(hole[0] - r, hole[1] - t)
    return dict(alpha=alpha, tip=tip, psi=psi, path=t + chord + t, chord_tension=tc)


@pytest.mark.parametrize("thickness", [0.0, 1 * MM])
@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_single_gap_matches_planar_derivation(thickness, mu):
    cat = single_gap(thickness, mu)
    ref = planar_single_gap(cat, 3.0, mu)
    model = DiskModel(cat, max_step=0.05 * MM)
    shape = model.solve(ac.Actuation(tensions=[3.0]))
    assert shape.info.converged
    np.testing.assert_allclose(shape.tip_position[[0, 2]], ref["tip"], rtol=1e-9, atol=1e-13)
    assert abs(shape.tip_position[1]) < 1e-14
    assert shape.bending_angles[0] == pytest.approx(ref["psi"], rel=1e-9)
    assert shape.wire_lengths[0] == pytest.approx(ref["path"], rel=1e-12)
    # tension at the puller is the command; at the termination it has lost the capstan factor
    # of every contact: the base-plate hole (wrap alpha) and, entering a thick end disk's
    # hole, the kink from the chord to the disk axis (wrap psi - alpha)
    assert shape.wire_tensions[0] == 3.0
    end = ref["chord_tension"] * (math.exp(-mu * abs(ref["psi"] - ref["alpha"])) if thickness else 1.0)
    assert shape.info.extra["tip_tensions"][0] == pytest.approx(end, rel=1e-9)
    # the pull includes the stretch: free length and base plate at 3 N, chord at tau_c,
    # the end disk's channel at the termination tension
    w = cat.wires[0]
    chord0 = cat.length - 2 * thickness
    stretch = (3.0 * (w.free_length + thickness) + ref["chord_tension"] * chord0 + end * thickness) / w.axial_stiffness
    assert shape.wire_displacements[0] == pytest.approx(cat.length - ref["path"] + stretch, rel=1e-10)


def test_chords_change_the_bend_relative_to_the_continuous_wire():
    """A single chord's lever arm grows as the disk tilts: more bend than tau r L / EI here."""
    cat = single_gap(0.0)
    shape = DiskModel(cat).solve(ac.Actuation(tensions=[3.0]))
    linear = 3.0 * 2.5 * MM * cat.length / cat.backbone.bending_stiffness
    assert shape.bending_angles[0] > linear * 1.001


def thin_disk_design(count: int) -> Catheter:
    cat = ac.load_design("liu2020")
    return replace(cat, sections=(replace(cat.sections[0], disk_count=count, disk_thickness=0.0),))


def test_many_thin_disks_approach_the_constant_curvature_of_one_wire():
    """Exact continuous limit (Rucker & Webster): kappa = tau r / EI, so theta = tau r L / EI."""
    errors = []
    for count in (10, 20, 40):
        cat = thin_disk_design(count)
        shape = DiskModel(cat).solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]))
        exact = 2.0 * cat.wires[0].routing_radius * cat.length / cat.backbone.bending_stiffness
        errors.append(abs(shape.bending_angles[0] - exact) / exact)
    assert errors[-1] < 2e-4
    # the chord error is second order in the gap length
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.05)


def test_many_thin_disks_converge_to_cosserat():
    """Same loads (two wires, tip force and moment): the disk model -> the cosserat model at
    second order in the gap length."""
    a = ac.Actuation(tensions=[2.0, 0.5, 0.0], tip_force=[0.0, 0.05, -0.02], tip_moment=[0.0, 0.0, 1e-4])
    errors = []
    for count in (20, 40, 80):
        cat = thin_disk_design(count)
        ref = ac.get_model("cosserat", cat, steps=640).solve(a)
        shape = DiskModel(cat, max_step=cat.length / (4 * count)).solve(a)
        scale = np.linalg.norm(ref.tip_position[:2])
        errors.append(np.linalg.norm(shape.tip_position - ref.tip_position) / scale)
        np.testing.assert_allclose(shape.tip_rotation, ref.tip_rotation, atol=5 * errors[-1] + 1e-9)
    assert errors[-1] < 1e-4
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.05)


# --- friction ---------------------------------------------------------------------------------
def friction_design(mu: float) -> Catheter:
    cat = ac.load_design("liu2020")
    return replace(cat, wires=tuple(replace(w, friction_coefficient=mu) for w in cat.wires))


def test_without_friction_loading_and_unloading_coincide():
    model = DiskModel(friction_design(0.0))
    loop = model.hysteresis_loop(0, np.linspace(0.0, 4.0, 5))
    np.testing.assert_allclose(loop.loading_angles, loop.unloading_angles, rtol=1e-10, atol=1e-13)


def test_friction_opens_a_loop_that_closes_at_both_ends():
    model = DiskModel(friction_design(0.2))
    values = np.linspace(0.0, 4.0, 5)
    loop = model.hysteresis_loop(0, values)
    load, unload = loop.loading_angles, loop.unloading_angles
    # pulling: tension falls toward the tip, so less bend than releasing at the same tension
    assert np.all(unload[1:-1] > load[1:-1] * 1.01)
    assert np.all(np.diff(load) > 0) and np.all(np.diff(unload) > 0)
    # closes: same state at the top (unchanged command keeps the branch) and at zero
    np.testing.assert_allclose(loop.unloading[-1].tip_position, loop.loading[-1].tip_position, atol=1e-15)
    np.testing.assert_allclose(loop.unloading[0].tip_position, loop.loading[0].tip_position, atol=1e-15)
    assert [s.info.extra["sliding"][0] for s in loop.unloading[:-1]] == [-1.0] * 4
    # frictionless curve lies between the branches
    free = DiskModel(friction_design(0.0)).solve(ac.Actuation(tensions=[2.0, 0.0, 0.0])).tip_bend[0]
    assert load[2] < free < unload[2]


def test_friction_loop_under_pull_control():
    model = DiskModel(friction_design(0.2))
    loop = model.hysteresis_loop(0, np.linspace(0.0, 1.0, 5) * MM, mode="displacement")
    t_load = np.array([s.wire_tensions[0] for s in loop.loading])
    t_unload = np.array([s.wire_tensions[0] for s in loop.unloading])
    # the puller must pull harder on the way in than it holds on the way out
    # (narrow here: the paper's polyethylene wire stretches 0.5 mm/N, most of the pull)
    assert np.all(t_load[1:-1] > t_unload[1:-1] * 1.003)
    for s in loop.loading + loop.unloading:
        assert s.info.converged
        assert s.wire_displacements[0] == pytest.approx(s.actuation.displacements[0], abs=1e-15)


def test_stick_rule_keeps_the_branch_for_an_unchanged_command():
    model = DiskModel(friction_design(0.2))
    up = model.solve_path([ac.Actuation(tensions=[t, 0.0, 0.0]) for t in (0.0, 2.0, 4.0)])
    down = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]), initial_guess=up[-1])
    again = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]), initial_guess=down)
    assert again.info.extra["sliding"][0] == -1.0
    np.testing.assert_allclose(again.tip_position, down.tip_position, atol=1e-15)
    assert down.tip_bend[0] > up[1].tip_bend[0]


def test_pull_and_tension_control_agree_with_friction():
    model = DiskModel(friction_design(0.15))
    by_tension = model.solve(ac.Actuation(tensions=[3.0, 0.5, 0.0]))
    by_pull = model.solve(ac.Actuation(displacements=by_tension.wire_displacements[:2].tolist() + [np.nan],
                                       tensions=[np.nan, np.nan, 0.0]))
    np.testing.assert_allclose(by_pull.wire_tensions, by_tension.wire_tensions, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(by_pull.tip_position, by_tension.tip_position, atol=1e-11)


# --- slack, symmetry, equilibrium ---------------------------------------------------------------
def test_slack_wire_detected_and_equivalent_to_a_free_wire(liu2020):
    model = DiskModel(liu2020)
    nan = np.nan
    slack = model.solve(ac.Actuation(displacements=[1.0 * MM, -2.0 * MM, nan]))
    free = model.solve(ac.Actuation(displacements=[1.0 * MM, nan, nan]))
    assert slack.wire_slack.tolist() == [False, True, False]
    assert slack.wire_tensions[1] == 0.0
    np.testing.assert_allclose(slack.tip_position, free.tip_position, atol=1e-14)
    # held at zero instead, the same wire is on the stretched side: taut, resisting
    taut = model.solve(ac.Actuation(displacements=[1.0 * MM, 0.0, nan]))
    assert not taut.wire_slack[1] and taut.wire_tensions[1] > 0
    assert taut.wire_displacements[1] == 0.0
    assert taut.tip_bend[0] < free.tip_bend[0]


def test_three_wires_at_120_degrees_are_symmetric(liu2020):
    model = DiskModel(liu2020)
    shapes = [model.solve(ac.Actuation(tensions=np.roll([3.0, 1.0, 0.0], k))) for k in range(3)]
    for k, shape in enumerate(shapes):
        c, s = math.cos(2 * math.pi * k / 3), math.sin(2 * math.pi * k / 3)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        np.testing.assert_allclose(shape.tip_position, rot @ shapes[0].tip_position, atol=1e-13)
        np.testing.assert_allclose(shape.wire_displacements, np.roll(shapes[0].wire_displacements, k), atol=1e-15)
    equal = model.solve(ac.Actuation(tensions=[2.0, 2.0, 2.0]))
    np.testing.assert_allclose(equal.tip_position[:2], 0.0, atol=1e-15)
    # compressed only: 6 N over EA
    expected = liu2020.length - 6.0 * liu2020.flexible_length / liu2020.backbone.axial_stiffness
    assert equal.tip_position[2] == pytest.approx(expected, rel=1e-12)


def test_unguided_wire_is_one_straight_chord_in_equilibrium():
    """Above any cut, the backbone's wrench balances the chord's tension exactly:
    n_b = -tau d and m_b = -(c - p) x tau d (c the base-plate hole, p the backbone point)."""
    cat = ac.load_design("liu2020")
    cat = replace(cat, wires=(replace(cat.wires[0], guided=False),) + cat.wires[1:])
    shape = DiskModel(cat).solve(ac.Actuation(tensions=[4.0, 0.0, 0.0]))
    path = shape.wire_paths[0]
    assert len(path) == 4  # base plate faces, end disk faces
    base_hole, end_hole = path[1], path[2]
    d = (end_hole - base_hole) / np.linalg.norm(end_hole - base_hole)
    gaps = (shape.s > cat.disk_spans[0, 1] + 1e-12) & (shape.s < cat.disk_spans[-1, 0] - 1e-12)
    np.testing.assert_allclose(shape.internal_forces[gaps], np.broadcast_to(-4.0 * d, (gaps.sum(), 3)), atol=1e-12)
    lever = base_hole - shape.positions[gaps]
    np.testing.assert_allclose(shape.internal_moments[gaps], -np.cross(lever, 4.0 * d), atol=1e-14)
    guided = DiskModel(ac.load_design("liu2020")).solve(ac.Actuation(tensions=[4.0, 0.0, 0.0]))
    assert shape.tip_bend[0] != pytest.approx(guided.tip_bend[0], rel=1e-3)


def test_jacobian_is_exact():
    """Forward tangents through the local solves vs central differences of the residual."""
    cat = friction_design(0.2)
    cat = replace(cat, wires=(cat.wires[0], replace(cat.wires[1], guided=False), cat.wires[2]))
    model = DiskModel(cat)
    held = np.array([True, True, False])
    pb = DiskProblem(model._constants, np.array([0.05, -0.1, 0.02]), np.array([1e-4, 2e-4, -1e-4]),
                     np.array([0.0, 0.0, 1.0]), np.array([5e-4, 3e-4, 0.0]), held,
                     np.array([0.2, -0.2, 0.0]), 1)
    q = model._straight_holes.copy()
    q[1] += [1e-4, 2e-4, -1e-5]
    g = pb.make_guess(np.array([1e-3, -2e-3, 1e-4]), np.array([3.0, 1.5, 1.0]), q,
                      np.zeros((len(cat.gap_spans), 6)), False)
    x = pb.pack(g, held)
    _, J, mo = pb.evaluate(x, g, held, 1.0, True)
    assert mo.ok
    fd = np.zeros_like(J)
    for j in range(len(x)):
        h = 1e-7 * max(1.0, abs(x[j]))
        rp = pb.evaluate(x + h * np.eye(len(x))[j], g, held, 1.0, False)[0]
        rm = pb.evaluate(x - h * np.eye(len(x))[j], g, held, 1.0, False)[0]
        fd[:, j] = (rp - rm) / (2 * h)
    np.testing.assert_allclose(J, fd, atol=1e-7 * np.abs(J).max())


# --- solver honesty and shape contract ----------------------------------------------------------
def test_two_section_solve_is_converged_and_samples_every_face(two_section):
    model = DiskModel(two_section)
    shape = model.solve(ac.Actuation(tensions=[2.0, 0.0, 1.0, 0.0, 1.5, 0.5], tip_force=[0.1, 0.0, 0.0]))
    assert shape.info.converged and shape.info.residual <= shape.info.tolerance
    for s in np.concatenate([two_section.disk_spans.ravel(), two_section.section_ends, [0.0]]):
        assert np.min(np.abs(shape.s - s)) < 1e-12
    assert np.all(np.diff(shape.s) > 0)
    warm = model.solve(shape.actuation, initial_guess=shape)
    np.testing.assert_allclose(warm.tip_position, shape.tip_position, atol=1e-12)
    assert warm.info.iterations <= 1


def test_non_convergence_is_reported_not_hidden(liu2020):
    model = DiskModel(liu2020, max_iterations=1, max_continuation_steps=1)
    act = ac.Actuation(tensions=[8.0, 0.0, 0.0], tip_force=[0.0, 0.3, 0.0])
    shape = model.solve(act, on_failure="flag")
    assert not shape.info.converged
    assert shape.info.residual > shape.info.tolerance
    with pytest.raises(ConvergenceError, match="did not converge"):
        model.solve(act)
    # with its normal settings the same case converges
    assert DiskModel(liu2020).solve(act).info.converged


def test_error_paths(liu2020):
    model = DiskModel(liu2020)
    with pytest.raises(ModelInputError, match="gravity"):
        model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0], gravity=[0.0, 0.0, -9.81]))
    with pytest.raises(ModelInputError, match="tensions"):
        model.solve(ac.Actuation(tensions=[1.0, 0.0]))
    with pytest.raises(ModelInputError, match="max_step"):
        DiskModel(liu2020, max_step=-1.0)
    with pytest.raises(ModelInputError, match="initial_sliding"):
        DiskModel(liu2020, initial_sliding="sideways")
    with pytest.raises(ModelInputError, match="unknown option"):
        DiskModel(liu2020, steps=3)
    with pytest.raises(ModelInputError, match="wire"):
        model.hysteresis_loop(5, [0.0, 1.0])
    with pytest.raises(ModelInputError, match="values"):
        model.hysteresis_loop(0, [1.0, 0.5])
    with pytest.raises(ModelInputError, match="mode"):
        model.hysteresis_loop(0, [0.0, 1.0], mode="speed")


def complex_design() -> Catheter:
    """Two sections of thick disks, a wire that skips the disks, six wires."""
    cat = ac.load_design("two_section")
    sections = tuple(replace(s, disk_count=6, disk_thickness=3 * MM) for s in cat.sections)
    wires = list(cat.wires)
    wires[4] = replace(wires[4], guided=False)
    return replace(cat, sections=sections, wires=tuple(wires))


def test_every_cut_balances_the_tip_load():
    """Equilibrium of everything above any cut in a gap (independent of how it was solved):
    n_b + sum tau_i d_i = F_tip and m_b + sum (c_i - p) x tau_i d_i = M_tip + (p_tip - p) x F_tip,
    summed over the wire chords the cut crosses (frictionless: each wire's tension is uniform).
    Two sections, thick disks, an unguided wire, pull and tension control, tip force and moment."""
    cat = complex_design()
    nan = np.nan
    F, M = np.array([0.005, -0.008, -0.01]), np.array([2e-4, 1e-4, -5e-5])
    act = ac.Actuation(displacements=[6 * MM, nan, nan, nan, 4 * MM, nan],
                       tensions=[nan, 0.5, 0.0, 1.0, nan, 0.2], tip_force=F, tip_moment=M)
    shape = DiskModel(cat).solve(act)
    assert not np.any(shape.wire_slack) and np.all(shape.wire_tensions[[0, 4]] > 0)
    faces = [wire_face_arc_lengths(cat, i) for i in range(cat.wire_count)]
    checked = 0
    for a, e in cat.gap_spans:
        inside = np.flatnonzero((shape.s > a + 1e-12) & (shape.s < e - 1e-12))
        for k in inside:
            p = shape.positions[k]
            force = shape.internal_forces[k].copy()
            moment = shape.internal_moments[k].copy()
            for i in range(cat.wire_count):
                f = faces[i]
                below = np.flatnonzero(f <= a + 1e-12)
                if below.size == 0 or below[-1] + 1 >= len(f):
                    continue
                lo, hi = shape.wire_paths[i][below[-1]], shape.wire_paths[i][below[-1] + 1]
                if np.linalg.norm(hi - lo) < 1e-15 or f[below[-1] + 1] < e - 1e-12:
                    continue  # wire ends below this gap
                d = (hi - lo) / np.linalg.norm(hi - lo)
                force += shape.wire_tensions[i] * d
                moment += np.cross(lo - p, shape.wire_tensions[i] * d)
            np.testing.assert_allclose(force, F, atol=1e-9)
            np.testing.assert_allclose(moment, M + np.cross(shape.tip_position - p, F), atol=1e-10)
            checked += 1
    assert checked > 20


def test_hard_cold_start_uses_continuation_and_finds_the_path_equilibrium(two_section):
    act = ac.Actuation(tensions=[5.0, 0.0, 0.0, 0.0, 0.0, 5.0], tip_force=[1.0, 0.5, 0.0])
    model = DiskModel(two_section)
    cold = model.solve(act)
    assert cold.info.converged and cold.info.extra["continuation_steps"] > 0
    ramp = [ac.Actuation(tensions=act.tensions * s, tip_force=act.tip_force * s) for s in np.linspace(0.05, 1, 20)]
    path = model.solve_path(ramp)[-1]
    np.testing.assert_allclose(cold.tip_position, path.tip_position, atol=1e-9)


@pytest.mark.parametrize("design, act", [
    ("liu2020", ac.Actuation(tensions=[20.0, 0.0, 0.0])),
    ("liu2020", ac.Actuation(tensions=[10.0, 5.0, 0.0], tip_force=[0.0, 0.0, -0.5])),
    ("liu2020", ac.Actuation(tensions=[5.0, 0.0, 0.0], tip_force=[0.5, 0.3, -0.2], tip_moment=[0.002, 0.0, 0.001])),
    ("liu2020", ac.Actuation(displacements=[8 * MM, np.nan, np.nan])),
    ("liu2020", ac.Actuation(displacements=[2 * MM, 0.0, 0.0])),
    ("two_section", ac.Actuation(tensions=[10.0, 0.0, 0.0, 0.0, 0.0, 8.0], tip_force=[0.3, 0.2, 0.0])),
    ("two_section", ac.Actuation(displacements=[10 * MM, np.nan, np.nan, 5 * MM, np.nan, np.nan])),
])
def test_converges_where_cosserat_converges(design, act):
    ref = ac.get_model("cosserat", design).solve(act, on_failure="flag")
    shape = ac.get_model("disk", design).solve(act, on_failure="flag")
    assert ref.info.converged
    assert shape.info.converged and shape.info.residual <= shape.info.tolerance
    # a different model, but the same physics to within the chord effect
    assert shape.tip_bend[0] == pytest.approx(ref.tip_bend[0], rel=0.1)


def test_capstan_law_between_chords_and_cut_equilibrium_with_friction():
    """With friction the chord tensions follow tau_next = tau exp(-mu phi) at every hole, phi
    the angle between the two chords there (read off the wire path), starting from the
    puller's tension with the wrap from the axis at the base plate; and every cut still balances
    the tip load with those tensions."""
    cat = friction_design(0.25)
    cat = replace(cat, sections=(replace(cat.sections[0], disk_count=6, disk_thickness=0.0),))
    F = np.array([0.02, -0.01, 0.0])
    shape = DiskModel(cat).solve(ac.Actuation(tensions=[4.0, 1.0, 0.0], tip_force=F))
    chords = shape.state.chord_tensions
    for i in (0, 1):
        path = shape.wire_paths[i]
        d = np.diff(path, axis=0)
        d /= np.linalg.norm(d, axis=1)[:, None]
        incoming = np.vstack([[0.0, 0.0, 1.0], d[:-1]])
        wrap = np.arccos(np.clip(np.einsum("ij,ij->i", incoming, d), -1.0, 1.0))
        expected = shape.wire_tensions[i] * np.exp(-0.25 * np.cumsum(wrap))
        np.testing.assert_allclose(chords[:, i], expected, rtol=1e-11)
        assert chords[-1, i] < chords[0, i] < shape.wire_tensions[i]
    for j, (a, e) in enumerate(cat.gap_spans):
        k = np.flatnonzero((shape.s > a + 1e-12) & (shape.s < e - 1e-12))[0]
        p = shape.positions[k]
        force, moment = shape.internal_forces[k].copy(), shape.internal_moments[k].copy()
        for i in range(cat.wire_count):
            lo, hi = shape.wire_paths[i][j], shape.wire_paths[i][j + 1]
            d = (hi - lo) / np.linalg.norm(hi - lo)
            force += chords[j, i] * d
            moment += np.cross(lo - p, chords[j, i] * d)
        np.testing.assert_allclose(force, F, atol=1e-10)
        np.testing.assert_allclose(moment, np.cross(shape.tip_position - p, F), atol=1e-11)


def test_cycling_slack_set_is_resolved_by_following_the_load_path(two_section):
    """Antagonistic pulls on section 2 (found by a random sweep): from a cold start Newton finds
    a root with wire 2 pushing; dropping it makes it too short, so it is taut again. The model
    then ramps the actuation from zero and must reach the loading path's equilibrium."""
    nan = np.nan
    act = ac.Actuation(tensions=[2.30805263, nan, nan, nan, nan, nan],
                       displacements=[nan, 13.97708 * MM, nan, -2.03196 * MM, 8.19152 * MM, 12.40971 * MM])
    model = DiskModel(two_section)
    shape = model.solve(act)
    assert shape.info.converged and not np.any(shape.wire_slack)
    assert shape.info.extra["continuation_steps"] > 0
    ramp = [ac.Actuation(tensions=act.tensions * s, displacements=act.displacements * s)
            for s in np.linspace(0.05, 1, 20)]
    path = model.solve_path(ramp)[-1]
    np.testing.assert_allclose(shape.wire_tensions, path.wire_tensions, rtol=1e-7)
    np.testing.assert_allclose(shape.tip_position, path.tip_position, atol=1e-10)


def test_path_steps_start_from_the_previous_solve(two_section):
    """On a path each solve starts every resolution level from the previous solve (its Jacobian,
    and the change one level down; from the third point on, the sweep predictor): at most three
    Newton steps per level (two once the predictor has two points), fewer marches than a cold
    solve, and the result is the cold solve's to within the solver's tolerance."""
    nan = np.nan
    model = DiskModel(two_section)
    acts = [ac.Actuation(tensions=[2.0 + 0.01 * k, nan, 1.0, 0.0, nan, 0.5],
                         displacements=[nan, 0.5 * MM, nan, nan, 3 * MM - 0.01 * MM * k, nan],
                         tip_force=[0.1, 0.002 * k, 0.0]) for k in range(4)]
    path = model.solve_path(acts)
    assert max(path[1].info.extra["level_iterations"]) <= 3
    assert all(max(shape.info.extra["level_iterations"]) <= 2 for shape in path[2:])
    calm = model.solve_path([replace(a, tip_force=acts[0].tip_force) for a in acts])
    assert all(max(shape.info.extra["level_iterations"]) <= 2 for shape in calm[2:])
    for a, shape in zip(acts, path, strict=True):
        cold = model.solve(a)
        if shape is not path[0]:
            assert shape.info.extra["marches"] < cold.info.extra["marches"]
        np.testing.assert_allclose(shape.tip_position, cold.tip_position, atol=1e-9)
        np.testing.assert_allclose(shape.wire_tensions, cold.wire_tensions, rtol=1e-8, atol=1e-9)
