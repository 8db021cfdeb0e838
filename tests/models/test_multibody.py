"""Multibody model on MuJoCo: the paper's Adams simulation (Sec. IV) rebuilt from a design file.

Reference values come from (a) the exact equilibrium of the same disk-and-joint chain, derived
here independently of MuJoCo (forward kinematics written out below, joint-space potential
energy, its gradient by complex-step differentiation, the root of the gradient by
scipy.optimize.root), and (b) the closed-form constant-curvature bend of a continuous rod under
one tendon (Rucker & Webster 2011, doi:10.1109/TRO.2011.2160469: kappa = tau r / EI).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import importlib.util
import math
import os
import time

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from scipy.optimize import root
from scipy.spatial.transform import Rotation

import activecath as ac
from activecath.design.catheter import Backbone, Catheter, Material, Section, Wire
from activecath.design.fileio import write_text_atomic
from activecath.design.geometry import rotations_orthonormal_error
from activecath.design.routing import polyline_length, wire_face_arc_lengths
from activecath.design.units import DEG, GPA, MM
from activecath.models import _gate
from activecath.models.multibody import (
    MjcfExport,
    MjcfReloadWarning,
    MultibodyModel,
    PlaneObstacle,
    TubeObstacle,
    _layout,
    _model,
    chain_size,
    export_mjcf,
    mjcf_from_catheter,
    simulate_pull,
)

NAN = math.nan


@pytest.fixture(scope="module")
def model(liu2020):
    return ac.get_model("multibody", liu2020, links_per_gap=1)


# --- an independent derivation of the disk-and-joint chain with one link per gap -------------
def _rx(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.array([[one, zero, zero], [zero, c, -s], [zero, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.array([[c, zero, s], [zero, one, zero], [-s, zero, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.array([[c, -s, zero], [s, c, zero], [zero, zero, one]])


def _exp(phi):
    """Rodrigues' rotation of a rotation vector (complex-step safe: no abs, no branches)."""
    theta2 = phi @ phi
    theta = np.sqrt(theta2)
    K = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    return np.eye(3) + np.sin(theta) / theta * K + (1 - np.cos(theta)) / theta2 * (K @ K)


class Chain:
    """Rigid disks, one joint at the middle of every gap; wires straight between their hole
    points on the disk faces. Works on complex q for complex-step gradients.

    joint "ball": coordinates (psi, phi) per joint, R_k = R_{k-1} Rz(psi) exp(phi), energy
    k_h psi^2 / 2 + EI/g |phi|^2 / 2 with k_h in series with EI/g giving GJ/g.
    joint "hinges": (q1, q2, q3), R_k = R_{k-1} Rx(q1) Ry(q2) Rz(q3), stiffness EI/g, EI/g, GJ/g.
    """

    def __init__(self, cat: Catheter, joint: str = "ball"):
        self.cat = cat
        self.joint = joint
        self.dof = 4 if joint == "ball" else 3
        gaps = cat.gap_spans
        self.g = gaps[:, 1] - gaps[:, 0]
        self.joint_s = gaps.mean(axis=1)
        self.origin = np.concatenate([[0.0], self.joint_s])
        self.kb = cat.backbone.bending_stiffness / self.g
        self.kt = cat.backbone.torsional_stiffness / self.g
        spans = cat.disk_spans
        self.faces = []
        for i in range(cat.wire_count):
            f = wire_face_arc_lengths(cat, i)
            disk = np.array([np.flatnonzero((spans[:, 0] <= x + 1e-12) & (x <= spans[:, 1] + 1e-12))[0] for x in f])
            self.faces.append((f, disk))  # with one link per gap, disk k rides on body k

    def frames(self, q):
        q = q.reshape(-1, self.dof)
        R = [np.eye(3, dtype=q.dtype)]
        p = [np.zeros(3, dtype=q.dtype)]
        for k in range(len(q)):
            p.append(p[-1] + R[-1] @ np.array([0, 0, self.origin[k + 1] - self.origin[k]]))
            if self.joint == "ball":
                R.append(R[-1] @ _rz(q[k, 0]) @ _exp(q[k, 1:]))
            else:
                R.append(R[-1] @ _rx(q[k, 0]) @ _ry(q[k, 1]) @ _rz(q[k, 2]))
        return p, R

    def elastic(self, q):
        qq = q.reshape(-1, self.dof)
        if self.joint == "ball":
            kh = self.kb * self.kt / (self.kb - self.kt)
            return 0.5 * np.sum(kh * qq[:, 0] ** 2 + self.kb * np.sum(qq[:, 1:] ** 2, axis=1))
        return 0.5 * np.sum(self.kb * (qq[:, 0] ** 2 + qq[:, 1] ** 2) + self.kt * qq[:, 2] ** 2)

    @staticmethod
    def coordinates(model, shape):
        """The same coordinates read from the solved MuJoCo state (quaternion -> rotation vector)."""
        m, qpos = model.mj_model, shape.state.qpos
        out = []
        for b in range(1, model.layout.body_count):
            if model.options.joint == "ball":
                psi = qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{b}t")]]
                a = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{b}b")]
                w, x, y, z = qpos[a : a + 4]
                out.extend([psi, *Rotation.from_quat([x, y, z, w]).as_rotvec()])
            else:
                for axis in "xyz":
                    out.append(qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{b}{axis}")]])
        return np.array(out)

    def point(self, p, R, body, s, offset=(0.0, 0.0)):
        return p[body] + R[body] @ np.array([offset[0], offset[1], s - self.origin[body]])

    def wire_lengths(self, q):
        p, R = self.frames(q)
        out = []
        for w, (f, disk) in zip(self.cat.wires, self.faces, strict=True):
            pts = [self.point(p, R, b, s, w.offset[:2]) for s, b in zip(f, disk, strict=True)]
            out.append(sum(np.sqrt(np.sum((b - a) ** 2)) for a, b in zip(pts[:-1], pts[1:], strict=True)))
        return np.array(out)

    def pieces(self):
        """(body, mass, arc length of the centre) of every rigid piece: the half gaps of rod on
        either side of each disk and the disk (solid cylinder) itself."""
        cat, bb = self.cat, self.cat.backbone
        out = []
        for k, (a, b) in enumerate(cat.disk_spans[1:], start=1):
            lo, hi = self.joint_s[k - 1], (self.joint_s[k] if k < len(self.joint_s) else b)
            radius = 0.5 * cat.sections[0].disk_diameter
            out.append((k, bb.material.density * math.pi * radius**2 * (b - a), 0.5 * (a + b)))
            for x0, x1 in ((lo, a), (b, hi)):
                if x1 > x0:
                    out.append((k, bb.mass_per_length * (x1 - x0), 0.5 * (x0 + x1)))
        return out

    def energy(self, q, tensions=None, pulls=None, tip_force=None, gravity=None):
        U = self.elastic(q)
        shortening = self.cat.wire_inside_lengths - self.wire_lengths(q)
        if tensions is not None:
            U = U - np.dot(tensions, shortening)  # work of constant tensions
        if pulls is not None:  # a held wire is a spring of compliance c = L/EA while taut
            c = self.cat.wire_compliances
            for i, d in enumerate(pulls):
                if np.isfinite(d):
                    stretch = d - shortening[i]
                    U = U + 0.5 * stretch**2 / c[i]
        if tip_force is not None:
            p, R = self.frames(q)
            U = U - np.dot(tip_force, self.point(p, R, len(p) - 1, self.cat.length))
        if gravity is not None:
            p, R = self.frames(q)
            for body, mass, s in self.pieces():
                U = U - mass * np.dot(gravity, self.point(p, R, body, s))
        return U

    def equilibrium(self, **loads):
        n = self.dof * len(self.joint_s)

        def grad(x):
            h = 1e-30
            return np.array([self.energy(x + 1j * h * np.eye(n)[k], **loads).imag / h for k in range(n)])

        sol = root(grad, np.full(n, 1e-3), method="hybr", options={"xtol": 1e-14})
        # hybr may stop on "xtol too small" at the round-off floor: judge the gradient itself.
        assert np.max(np.abs(grad(sol.x))) < 1e-13, sol.message
        return sol.x


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# --- validation against the exact discrete equilibrium -----------------------------------------
@pytest.mark.parametrize("joint", ["ball", "hinges"])
@pytest.mark.parametrize("tensions", [[5.0, 0.0, 0.0], [3.0, 2.0, 0.0], [0.5, 4.0, 6.0]])
def test_tension_control_matches_exact_chain(liu2020, tensions, joint):
    model = ac.get_model("multibody", liu2020, joint=joint, links_per_gap=1)
    shape = model.solve(ac.Actuation(tensions=tensions))
    chain = Chain(liu2020, joint)
    q_ref = chain.equilibrium(tensions=np.array(tensions))
    assert shape.info.converged
    assert _rel(Chain.coordinates(model, shape), q_ref) < 1e-6
    p, R = chain.frames(q_ref)
    tip_ref = chain.point(p, R, len(p) - 1, liu2020.length)
    deflection = np.linalg.norm(tip_ref - [0, 0, liu2020.length])
    assert np.allclose(shape.tip_position, tip_ref, rtol=0, atol=1e-6 * deflection)
    assert np.allclose(shape.wire_tensions, tensions, rtol=1e-12)


def test_pull_control_with_wire_stretch_matches_exact_chain(model, liu2020):
    # Wire 1 pulled 1.3 mm at the puller; the Table I wire (EA = 56.5 N, 30 mm) stretches, so
    # the equilibrium is that of the chain plus a spring of compliance L/EA on the wire.
    pulls = np.array([1.3 * MM, NAN, NAN])
    shape = model.solve(ac.Actuation(displacements=pulls))
    q_ref = Chain(liu2020).equilibrium(pulls=pulls)
    assert shape.info.converged
    assert _rel(Chain.coordinates(model, shape), q_ref) < 1e-6
    # Stroke bookkeeping: geometric shortening + stretch = commanded pull.
    shortening = liu2020.wire_inside_lengths - shape.wire_lengths
    stretch = shape.wire_tensions * liu2020.wire_compliances
    assert shortening[0] + stretch[0] == pytest.approx(1.3 * MM, abs=1e-9)
    extra = shape.info.extra
    assert extra["stroke_error"] <= 1e-10
    # The servo alone would have swallowed tau / k_servo, tiny against the stroke.
    assert 0 < extra["servo_absorbed_stroke"][0] < 1e-4 * 1.3 * MM
    assert extra["servo_absorbed_stroke"][0] == pytest.approx(shape.wire_tensions[0] / extra["servo_stiffness"][0])


def _two_sections():
    mat = Material(youngs_modulus=60 * GPA, poisson_ratio=0.3, density=6450.0)
    return Catheter(
        name="two-small",
        backbone=Backbone(outer_diameter=0.8e-3, material=mat),
        sections=(Section(length=16e-3, disk_count=3, disk_thickness=0.5e-3, disk_diameter=6e-3),
                  Section(length=12e-3, disk_count=3, disk_thickness=0.5e-3, disk_diameter=5e-3)),
        wires=(Wire(section=0, angle=0.0, routing_radius=2.5e-3, diameter=0.3e-3, youngs_modulus=50 * GPA),
               Wire(section=0, angle=math.pi, routing_radius=2.5e-3),
               Wire(section=1, angle=math.pi / 2, routing_radius=2.0e-3, guided=False),
               Wire(section=1, angle=-math.pi / 2, routing_radius=2.0e-3)),
    )


def test_two_sections_mixed_control_match_exact_chain():
    # Two sections with different disks, a wire ending in each, one unguided, pull and tension.
    cat = _two_sections()
    model = ac.get_model("multibody", cat, links_per_gap=1)
    pulls = np.array([0.3 * MM, NAN, NAN, NAN])
    tensions = np.array([NAN, NAN, 1.5, 0.0])
    shape = model.solve(ac.Actuation(displacements=pulls, tensions=tensions))
    q_ref = Chain(cat).equilibrium(pulls=pulls, tensions=np.nan_to_num(tensions))
    assert shape.info.converged
    assert _rel(Chain.coordinates(model, shape), q_ref) < 1e-6
    assert shape.wire_tensions[0] > 0 and shape.wire_tensions[1] == 0.0
    assert len(shape.wire_paths[2]) == 4  # unguided: base plate and end disk faces only
    assert shape.bending_directions[1] == pytest.approx(math.pi / 2, abs=0.2)


def test_tip_force_matches_exact_chain(model, liu2020):
    force = np.array([0.05, -0.03, -0.2])
    shape = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0], tip_force=force))
    q_ref = Chain(liu2020).equilibrium(tensions=np.array([2.0, 0.0, 0.0]), tip_force=force)
    assert shape.info.converged
    assert _rel(Chain.coordinates(model, shape), q_ref) < 1e-6


def test_gravity_matches_exact_chain(model, liu2020):
    # A heavy catheter (x200 gravity) held horizontally, plus a tension: the weight of every
    # disk and rod piece, computed here from the design, enters the chain's potential energy.
    g = np.array([0.0, -200 * 9.80665, 0.0])
    shape = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0], gravity=g))
    q_ref = Chain(liu2020).equilibrium(tensions=np.array([2.0, 0.0, 0.0]), gravity=g)
    assert shape.info.converged
    assert _rel(Chain.coordinates(model, shape), q_ref) < 1e-6
    assert shape.tip_position[1] < 0


def test_tip_twist_is_torsional_stiffness(model, liu2020):
    # A pure moment about the axis only twists: each torsion hinge turns Mz / (GJ/g), so the
    # tip twists Mz L_flex / GJ (the beam's torsion law) - GJ, not EI, sets it.
    mz = 1e-4
    shape = model.solve(ac.Actuation(tip_moment=[0.0, 0.0, mz]))
    R = shape.tip_rotation
    twist = math.atan2(R[1, 0], R[0, 0])
    gj = liu2020.backbone.torsional_stiffness
    assert twist == pytest.approx(mz * liu2020.flexible_length / gj, rel=1e-9)
    assert gj == pytest.approx(liu2020.backbone.bending_stiffness / (1 + 0.33), rel=1e-12)


def test_inextensible_wire_servo_does_not_absorb_stroke(liu2020):
    wires = tuple(dataclasses.replace(w, youngs_modulus=None) for w in liu2020.wires)
    cat = dataclasses.replace(liu2020, wires=wires)
    model = ac.get_model("multibody", cat)
    shape = model.solve(ac.Actuation(displacements=[1.0 * MM, NAN, NAN]))
    shortening = cat.wire_inside_lengths - shape.wire_lengths
    assert shortening[0] == pytest.approx(1.0 * MM, abs=1e-10)
    absorbed = shape.info.extra["servo_absorbed_stroke"][0]
    # The default servo is 1e4 x stiffer than the catheter seen by the wire (EI / (r^2 L)).
    assert absorbed == pytest.approx(shape.wire_tensions[0] / model.servo_stiffness[0])
    assert absorbed < 2e-4 * 1.0 * MM
    assert model.servo_stiffness[0] == pytest.approx(
        1e4 * cat.backbone.bending_stiffness / (2.5e-3**2 * cat.flexible_length)
    )


def test_wire_cannot_push(model):
    shape = model.solve(ac.Actuation(displacements=[-0.5 * MM, NAN, NAN]))
    assert shape.wire_slack[0] and shape.wire_tensions[0] == 0.0
    assert shape.tip_bend[0] < 1e-12
    # Pulling one wire and holding the opposite ones straight: they are taut, none pushes.
    shape = model.solve(ac.Actuation(displacements=[1.0 * MM, 0.0, 0.0]))
    assert np.all(shape.wire_tensions >= 0) and shape.wire_tensions[1] > 0


def test_unactuated_is_straight_and_gravity_sags(model, liu2020):
    shape = model.solve(ac.Actuation())
    assert np.allclose(shape.positions[:, :2], 0, atol=1e-15)
    assert np.allclose(shape.positions[:, 2], shape.s, atol=1e-15)
    g = model.solve(ac.Actuation(gravity=[-9.80665, 0.0, 0.0]))
    assert g.info.converged
    # Sag toward gravity, and far below what a tip load of the total weight would give.
    weight = float(model.layout.mass[1:].sum()) * 9.80665
    stiff = liu2020.backbone.bending_stiffness
    assert -weight * liu2020.length**3 / (3 * stiff) < g.tip_position[0] < 0


# --- the shape contract --------------------------------------------------------------------------
def test_shape_contract(model, liu2020):
    shape = model.solve(ac.Actuation(tensions=[3.0, 1.0, 0.0]))
    for s in np.concatenate([[0.0], liu2020.disk_spans.ravel(), liu2020.section_ends]):
        assert np.min(np.abs(shape.s - s)) < 1e-12
    assert np.all(np.diff(shape.s) > 0)
    assert rotations_orthonormal_error(shape.rotations) < 1e-12
    # Rigid links: consecutive samples are one arc-length step apart (inextensible backbone).
    assert np.allclose(np.linalg.norm(np.diff(shape.positions, axis=0), axis=1), np.diff(shape.s), atol=1e-12)
    assert shape.disk_positions.shape == (len(liu2020.disk_centers), 3)
    for i, path in enumerate(shape.wire_paths):
        assert len(path) == len(wire_face_arc_lengths(liu2020, i))
        assert polyline_length(path) == pytest.approx(shape.wire_lengths[i], rel=1e-12)
        assert np.allclose(path[0], liu2020.wires[i].offset, atol=1e-15)
    # The tip wire hole is on the tip face, at the routing offset in the tip frame.
    end = shape.positions[-1] + shape.rotations[-1] @ liu2020.wires[0].offset
    assert np.allclose(shape.wire_paths[0][-1], end, atol=1e-12)
    assert shape.bending_angles[0] == pytest.approx(shape.tip_bend[0], abs=1e-12)
    assert shape.max_strain > 0


def test_unguided_wire_runs_straight_base_to_end(liu2020):
    wires = (dataclasses.replace(liu2020.wires[0], guided=False),) + liu2020.wires[1:]
    cat = dataclasses.replace(liu2020, wires=wires)
    shape = ac.get_model("multibody", cat).solve(ac.Actuation(tensions=[3.0, 0.0, 0.0]))
    assert len(shape.wire_paths[0]) == 4  # base plate's two faces, end disk's two faces
    guided = ac.get_model("multibody", liu2020).solve(ac.Actuation(tensions=[3.0, 0.0, 0.0]))
    assert shape.tip_bend[0] != pytest.approx(guided.tip_bend[0], rel=1e-3)


# --- toward the continuum -----------------------------------------------------------------------
def _dense(n_disks=20, length=20e-3):
    mat = Material(youngs_modulus=80 * GPA, poisson_ratio=0.33, density=6450.0)
    return Catheter(
        name="dense",
        backbone=Backbone(outer_diameter=0.6e-3, material=mat),
        sections=(Section(length=length, disk_count=n_disks, disk_thickness=0.0, disk_diameter=6e-3),),
        wires=(Wire(section=0, angle=0.0, routing_radius=2.5e-3),),
    )


def test_links_per_gap_approach_constant_curvature():
    # A single tendon, no external load: a continuous rod with the wire along it bends into an
    # exact arc, kappa = tau r / EI (Rucker & Webster 2011). The chain approaches it as the
    # links per gap grow; what is left is the chords between disks (wire straight between
    # holes), of relative order g theta_gap / (8 r), ~3e-4 here.
    cat = _dense()
    tau = 0.3
    kappa = tau * 2.5e-3 / cat.backbone.bending_stiffness
    L = cat.length
    exact = np.array([(1 - math.cos(kappa * L)) / kappa, 0.0, math.sin(kappa * L) / kappa])
    errors = []
    for m in (1, 2, 4):
        shape = ac.get_model("multibody", cat, links_per_gap=m).solve(ac.Actuation(tensions=[tau]))
        errors.append(np.linalg.norm(shape.tip_position - exact) / np.linalg.norm(exact - [0, 0, L]))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-3


@pytest.mark.slow  # the cosserat model's first solve compiles its numba kernels (20-40 s here)
def test_links_per_gap_approach_cosserat(liu2020):
    # The cosserat model routes the wire continuously along the rod (Rucker & Webster); the
    # chain's wire is a chord between disks. So the chain approaches it as links are added,
    # down to the chord effect (~0.4 % of the deflection at 5.6 deg for Table I's 5 mm gaps).
    if importlib.util.find_spec("activecath.models.cosserat") is None:
        pytest.skip("cosserat model not in this tree")
    cos = ac.get_model("cosserat", liu2020).solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    deflection = np.linalg.norm(cos.tip_position - [0, 0, liu2020.length])
    errors = []
    for m in (1, 2, 4, 8):
        shape = ac.get_model("multibody", liu2020, links_per_gap=m).solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
        errors.append(np.linalg.norm(shape.tip_position - cos.tip_position) / deflection)
    assert errors[0] > errors[1] > errors[2] > errors[3]
    assert errors[-1] < 6e-3


@pytest.mark.slow  # the disk model's first solve compiles its numba kernels (20-40 s here)
def test_links_per_gap_converge_to_disk_model(liu2020):
    # The disk model is the continuum version of this chain (rigid disks, rod gaps, wire chords
    # between the holes): the midpoint-rule chain converges to it at second order in the link
    # length (error ratio ~4 per doubling), down to the rod's axial compression (tau L / EA,
    # 4e-6 m at 5 N), which the chain leaves out.
    if importlib.util.find_spec("activecath.models.disk") is None:
        pytest.skip("disk model not in this tree")
    act = ac.Actuation(tensions=[5.0, 0.0, 0.0])
    ref = ac.get_model("disk", liu2020).solve(act)
    errors = [np.linalg.norm(ac.get_model("multibody", liu2020, links_per_gap=m).solve(act).tip_position
                             - ref.tip_position) for m in (1, 2, 4)]
    assert errors[0] / errors[1] > 3.5 and errors[1] / errors[2] > 3.5
    assert errors[2] < 2e-5


# --- the paper's procedure: pull at constant speed, record at bending angles ----------------------
def test_pull_history_records_target_angles(model):
    targets = np.array([0.0, 5.0, 15.0, 30.0]) * DEG
    hist = model.pull_history(0, 5 * MM, angles=targets)
    assert hist.reached.all()
    got = np.array([s.tip_bend[0] for s in hist.shapes])
    assert np.allclose(got, targets, atol=1e-3 * DEG)
    assert np.all(np.diff(hist.commanded_pull) >= 0)
    assert np.all(hist.wire_tensions >= 0)
    assert np.all(hist.wire_tensions[:, 1:] == 0)  # the other wires are let out
    # The servo swallows tau / k_servo of the stroke: under 1e-4 of it.
    assert np.max(hist.servo_absorbed_stroke) < 1e-4 * hist.commanded_pull[-1]
    # A slow pull is quasi-static: each snapshot is close to the static solution at its pull.
    for s in hist.shapes[1:]:
        assert s.info.converged
        static = model.solve(ac.Actuation(displacements=[s.wire_displacements[0], NAN, NAN]))
        assert static.tip_bend[0] == pytest.approx(s.tip_bend[0], abs=0.05 * DEG)


def test_pull_history_holding_the_other_wires(model):
    # The other wires held at zero pull resist the bend (they must stretch): the same angle
    # needs more pull and they carry tension.
    free = model.pull_history(0, 5 * MM, angles=[10 * DEG])
    held = model.pull_history(0, 5 * MM, angles=[10 * DEG], others="hold")
    assert free.reached.all() and held.reached.all()
    assert held.shapes[0].wire_displacements[0] > free.shapes[0].wire_displacements[0]
    assert np.all(held.shapes[0].wire_tensions[1:] > 0)


def test_settle_solver_reaches_the_newton_equilibrium(model, liu2020):
    # Settling the damped dynamics (what obstacles need) must end where Newton ends: the force
    # tolerance (1e-9 rad x the joint stiffness) bounds the angle error by ~1e-9 rad per joint.
    act = ac.Actuation(displacements=[1.3 * MM, NAN, NAN])
    settled = ac.get_model("multibody", liu2020, solver="settle", links_per_gap=1).solve(act)
    newton = model.solve(act)
    assert settled.info.converged and settled.info.extra["solver"] == "settle"
    assert np.allclose(settled.positions, newton.positions, atol=1e-10)


def test_warm_start_path(model):
    acts = [ac.Actuation(tensions=[t, 0.0, 0.0]) for t in (1.0, 2.0, 3.0)]
    path = model.solve_path(acts)
    cold = model.solve(acts[-1])
    assert path[-1].info.iterations <= cold.info.iterations
    assert np.allclose(path[-1].positions, cold.positions, atol=1e-12)


def test_simulate_pull_by_times(liu2020):
    hist = simulate_pull(liu2020, 0, 10 * MM, times=[0.01, 0.02], links_per_gap=1)
    assert hist.reached.all()
    assert [s.info.extra["time"] for s in hist.shapes] == pytest.approx([0.01, 0.02], abs=1e-9)
    assert hist.shapes[1].tip_bend[0] > hist.shapes[0].tip_bend[0] > 0


# --- obstacles ----------------------------------------------------------------------------------
def test_plane_wall_stops_the_bend(liu2020):
    free = ac.get_model("multibody", liu2020).solve(ac.Actuation(tensions=[5.0, 0.0, 0.0]))
    wall = PlaneObstacle(point=[7e-3, 0, 0], normal=[-1, 0, 0], friction=0.0)
    model = ac.get_model("multibody", liu2020, obstacles=(wall,))
    shape = model.solve(ac.Actuation(tensions=[5.0, 0.0, 0.0]))
    assert shape.info.converged and shape.info.extra["solver"] == "settle"
    assert shape.tip_bend[0] < free.tip_bend[0] - 5 * DEG
    # The tip disk rests on the wall: its rim reaches x = 7 mm (soft contact: tiny overlap).
    R = shape.disk_rotations[-1]
    rim_x = shape.disk_positions[-1, 0] + 3e-3 * abs(R[0, 0]) + 0.5e-3 * abs(R[0, 2])
    assert rim_x == pytest.approx(7e-3, abs=1e-6)
    assert shape.info.extra["max_penetration"] < 1e-6


@pytest.mark.parametrize("friction", [0.0, 0.2])
def test_tube_wall_contains_the_bend(liu2020, friction):
    tube = TubeObstacle(start=[0, 0, -1e-3], end=[0, 0, 40e-3], inner_radius=4.5e-3, friction=friction)
    shape = ac.get_model("multibody", liu2020, obstacles=(tube,)).solve(ac.Actuation(tensions=[5.0, 0.0, 0.0]))
    assert shape.info.converged
    reach = np.hypot(shape.disk_positions[:, 0], shape.disk_positions[:, 1]) + 3e-3
    assert np.all(reach < 4.5e-3 + 0.3e-3)  # contained by the wall, up to the soft-contact overlap
    assert shape.tip_bend[0] < 20 * DEG


# --- export --------------------------------------------------------------------------------------
def test_export_loads_back_in_mujoco(liu2020, tmp_path):
    xml = mjcf_from_catheter(liu2020, links_per_gap=2)
    path = tmp_path / "liu2020.xml"
    write_text_atomic(path, xml)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.njnt, m.ntendon, m.nu) == (2 * 2 * 4, 3, 3)  # a torsion hinge and a ball per joint
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.allclose(d.ten_length, liu2020.wire_inside_lengths, rtol=1e-12)
    # The exported servo's control is the pull in metres: pulling bends toward wire 1.
    d.ctrl[0] = 1e-3
    for _ in range(3000):
        mujoco.mj_step(m, d)
    assert d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")][0] > 1e-3
    assert d.actuator_force[0] < 0 and np.all(d.actuator_force <= 0)  # tension only


def test_export_mjcf_cli(tmp_path):
    from activecath.cli import main

    out = tmp_path / "cat.xml"
    assert main(["export-mjcf", "liu2020", "-o", str(out)]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).ntendon == 3


# --- errors --------------------------------------------------------------------------------------
def test_bad_options_and_inputs(liu2020):
    with pytest.raises(ac.ModelInputError, match="links_per_gap"):
        ac.get_model("multibody", liu2020, links_per_gap=0)
    with pytest.raises(ac.ModelInputError, match="solver"):
        ac.get_model("multibody", liu2020, solver="magic")
    wall = PlaneObstacle(point=[7e-3, 0, 0], normal=[-1, 0, 0])
    with pytest.raises(ac.ModelInputError, match="solver"):
        ac.get_model("multibody", liu2020, solver="newton", obstacles=(wall,))
    with pytest.raises(ac.ModelInputError, match="obstacles"):
        ac.get_model("multibody", liu2020, obstacles=("wall",))
    with pytest.raises(ValueError, match="inner_radius"):
        TubeObstacle(start=[0, 0, 0], end=[0, 0, 1], inner_radius=-1.0)
    model = ac.get_model("multibody", liu2020, force_limit=10.0)
    with pytest.raises(ac.ModelInputError, match="force_limit"):
        model.solve(ac.Actuation(tensions=[20.0, 0.0, 0.0]))
    with pytest.raises(ac.ModelInputError, match="wire"):
        model.pull_history(7, 1e-3, angles=[0.1])
    with pytest.raises(ac.ModelInputError, match="speed"):
        model.pull_history(0, -1.0, angles=[0.1])


def test_ball_joint_needs_gj_below_ei(liu2020):
    # An auxetic backbone (nu < 0) has GJ > EI: no positive series torsion hinge exists.
    mat = dataclasses.replace(liu2020.backbone.material, poisson_ratio=-0.2)
    cat = dataclasses.replace(liu2020, backbone=dataclasses.replace(liu2020.backbone, material=mat))
    with pytest.raises(ac.ModelInputError, match="joint"):
        ac.get_model("multibody", cat)
    shape = ac.get_model("multibody", cat, joint="hinges").solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    assert shape.info.converged


def test_design_without_density(liu2020):
    # Statics do not need masses; the dynamics get a nominal density and say so.
    bb = liu2020.backbone
    cat = dataclasses.replace(liu2020, backbone=dataclasses.replace(
        bb, material=dataclasses.replace(bb.material, density=None)))
    model = ac.get_model("multibody", cat)
    assert model.layout.nominal_density
    shape = model.solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]))
    assert shape.info.extra["nominal_density"]
    reference = ac.get_model("multibody", liu2020).solve(ac.Actuation(tensions=[2.0, 0.0, 0.0]))
    assert np.allclose(shape.positions, reference.positions, atol=1e-15)
    with pytest.raises(ac.ModelInputError, match="gravity"):
        model.solve(ac.Actuation(gravity=[0.0, 0.0, -9.81]))


def test_iteration_limit_is_reported_not_hidden(liu2020):
    model = ac.get_model("multibody", liu2020, max_iterations=1)
    shape = model.solve(ac.Actuation(tensions=[6.0, 0.0, 0.0]), on_failure="flag")
    assert not shape.info.converged and shape.info.residual > shape.info.tolerance
    with pytest.raises(ac.ConvergenceError, match="multibody"):
        model.solve(ac.Actuation(tensions=[6.0, 0.0, 0.0]))


def test_docstring_examples():
    import doctest

    import activecath.models.multibody._layout as layout_module
    import activecath.models.multibody._model as model_module

    for mod in (model_module, layout_module):
        assert doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE).failed == 0


def test_registered(liu2020):
    assert ac.available_models()["multibody"] is None
    assert isinstance(ac.get_model("multibody", liu2020), MultibodyModel)


# --- every valid design builds, or is refused naming the option (issue 9, item 6) ----------------
def _no_density(cat: Catheter) -> Catheter:
    bb = cat.backbone
    return dataclasses.replace(cat, backbone=dataclasses.replace(
        bb, material=dataclasses.replace(bb.material, density=None)))


def _zero_thickness(cat: Catheter, n_disks: int) -> Catheter:
    return dataclasses.replace(cat, sections=(dataclasses.replace(cat.sections[0], disk_count=n_disks,
                                                                  disk_thickness=0.0),))


def test_massless_zero_thickness_design_builds(liu2020):
    # 40 zero-thickness disks and no density: MuJoCo refused the short links ("mass and inertia
    # of moving bodies must be larger than mjMINVAL"); the floors make it build.
    cat = _no_density(_zero_thickness(liu2020, 40))
    model = ac.get_model("multibody", cat)
    lay = model.layout
    assert lay.nominal_density and lay.floored.sum() > 0
    assert np.all(model.mj_model.body_mass[model._body_ids[1:]] >= _layout.ABSOLUTE_FLOOR)
    assert np.all(model.mj_model.body_inertia[model._body_ids[1:]] >= _layout.ABSOLUTE_FLOOR)
    shape = model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    assert shape.info.converged and shape.info.extra["floored_bodies"] == lay.floored.sum()
    # a floor adds at most FLOOR_FRACTION of the chain's mass per body where the design has some
    assert np.all(lay.mass[1:] - lay.design_mass[1:]
                  <= max(_layout.FLOOR_FRACTION * lay.design_mass.sum(), _layout.ABSOLUTE_FLOOR))


@pytest.mark.parametrize("gravity", [False, True])
def test_statics_do_not_depend_on_the_floors(liu2020, monkeypatch, gravity):
    # Quasi-statics use masses only through gravity, and inertias not at all: raising the
    # floors (100x on the inertia scale, where they bind on the short links) changes nothing.
    cat = _zero_thickness(liu2020, 40)
    act = ac.Actuation(tensions=[1.5, 0.0, 0.3], tip_force=[0.0, 0.02, -0.05],
                       gravity=[0.0, -50 * 9.80665, 0.0] if gravity else None)
    low = ac.get_model("multibody", cat)
    monkeypatch.setattr(_layout, "ABSOLUTE_FLOOR", 100 * _layout.ABSOLUTE_FLOOR)
    high = ac.get_model("multibody", cat)
    assert np.array_equal(low.layout.mass, high.layout.mass)  # masses of rod links are far above
    assert np.any(high.layout.inertia > low.layout.inertia) and high.layout.floored.sum() > 0
    a, b = low.solve(act), high.solve(act)
    assert a.info.converged and b.info.converged
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-14)
    np.testing.assert_allclose(b.wire_lengths, a.wire_lengths, rtol=0, atol=1e-15)


def test_compile_refusal_is_plain_model_input_error(liu2020, monkeypatch):
    # Without the floors MuJoCo refuses this chain; its text must not reach the user.
    monkeypatch.setattr(_layout, "ABSOLUTE_FLOOR", 0.0)
    monkeypatch.setattr(_layout, "FLOOR_FRACTION", 0.0)
    with pytest.raises(ac.ModelInputError, match="MuJoCo cannot build the chain") as info:
        ac.get_model("multibody", _no_density(_zero_thickness(liu2020, 40)))
    assert "mjMINVAL" not in str(info.value) and "links_per_gap" in str(info.value)
    assert "mjMINVAL" in str(info.value.__cause__)  # the engine's words stay on the chain


def _thin_disks(n_disks: int, length: float = 0.15) -> Catheter:
    mat = Material(youngs_modulus=80 * GPA, poisson_ratio=0.33, density=6450.0)
    return Catheter(
        name=f"thin{n_disks}",
        backbone=Backbone(outer_diameter=0.6e-3, material=mat),
        sections=(Section(length=length, disk_count=n_disks, disk_thickness=1e-6, disk_diameter=6e-3),),
        wires=tuple(Wire(section=0, angle=a, routing_radius=2.5e-3) for a in (0.0, 2 * math.pi / 3, -2 * math.pi / 3)),
    )


def test_oversized_chains_are_refused_before_building(monkeypatch):
    # 10 000 thin disks were killed for memory after 75 s; now refused at once with the estimate.
    with pytest.raises(ac.ModelInputError) as info:
        ac.get_model("multibody", _thin_disks(10_000))
    text = str(info.value)
    assert "160,000 degrees of freedom" in text and "TB of memory" in text
    assert "links_per_gap = 1" in text and "'disk'" in text and "max_dof" in text
    # 200 disks: four links per gap is too many, three fit the default budget
    with pytest.raises(ac.ModelInputError, match=r"lower options.links_per_gap to 3 or less"):
        ac.get_model("multibody", _thin_disks(200))
    # raising max_dof past what this machine's memory holds is refused too
    monkeypatch.setattr(_model, "_physical_memory", lambda: 1e9)
    with pytest.raises(ac.ModelInputError, match=r"more than this machine's memory allows \(1 GB\)"):
        ac.get_model("multibody", _thin_disks(200), max_dof=100_000)


def test_size_estimate_matches_the_built_chain():
    cat = _thin_disks(20, 0.05)
    for joint, m in (("ball", 2), ("hinges", 1)):
        size = chain_size(cat, m, joint)
        model = ac.get_model("multibody", cat, links_per_gap=m, joint=joint)
        mm = model.mj_model
        assert (size.bodies, size.dof, size.joints) == (model.layout.body_count, mm.nv, model.layout.joint_count)
        assert size.sites == sum(len(ids) for ids in model._site_ids)
        d = mujoco.MjData(mm)
        actual = mm.nbuffer + d.nbuffer + mm.narena
        assert 0.5 * actual < size.memory < 3 * actual


@pytest.mark.slow  # compiles a 1500-DOF chain and writes it twice (~15 s of CPU)
def test_build_ignores_the_xml_nesting_limit_and_export_warns():
    # 125 disks x 4 links: 501 nested bodies. MuJoCo's XML parser stops at 496 (issue 9: "XML
    # parse error ... Element nesting is too deep"); MjSpec builds the chain in code.
    cat = _thin_disks(125, 0.125)
    model = ac.get_model("multibody", cat, joint="hinges")
    assert model.layout.body_count == 501 and model.mj_model.nv == 3 * 500
    with pytest.warns(MjcfReloadWarning) as record:
        xml = mjcf_from_catheter(cat, joint="hinges")
    assert len(record) == 1
    note = str(record[0].message)
    assert "cannot reload" in note and "lower links_per_gap to 3" in note
    with pytest.raises(ValueError):
        mujoco.MjSpec.from_string(xml)  # MuJoCo's own parser, as the warning says
    # the advice holds: three links per gap reload
    fine = export_mjcf(cat, joint="hinges", links_per_gap=3)
    assert fine.warnings == ()
    assert len(mujoco.MjSpec.from_string(fine.xml).bodies) == 1 + 1 + 125 * 3


def test_export_cli_prints_the_reload_warning(tmp_path, monkeypatch, capsys, liu2020):
    import activecath.models.multibody as package

    cli = pytest.importorskip("activecath.cli")
    xml = export_mjcf(liu2020).xml
    monkeypatch.setattr(package, "export_mjcf", lambda cat, **kw: MjcfExport(xml=xml, warnings=("too deep",)))
    out = tmp_path / "cat.xml"
    assert cli.main(["export-mjcf", "liu2020", "-o", str(out)]) in (0, None)
    assert "warning: too deep" in capsys.readouterr().out
    assert mujoco.MjModel.from_xml_path(str(out)).ntendon == 3


# --- no MuJoCo text reaches a user (issue 9, item 4) ---------------------------------------------
def test_engine_failure_inside_a_solve_is_a_convergence_error(model, monkeypatch):
    def broken(*args):
        raise mujoco.FatalError("mj_tendon: engine words nobody should read")

    monkeypatch.setattr(mujoco, "mj_tendon", broken)
    with pytest.raises(ac.ConvergenceError, match="model 'multibody': numerical failure during solve") as info:
        model.solve(ac.Actuation(tensions=[1.0, 0.0, 0.0]))
    assert "engine words" not in str(info.value)
    monkeypatch.setattr(mujoco, "mj_step", lambda *a: (_ for _ in ()).throw(ValueError("engine words")))
    with pytest.raises(ac.ConvergenceError, match="numerical failure during pull history") as info:
        model.pull_history(0, 5 * MM, angles=[5 * DEG])
    assert "engine words" not in str(info.value)


def test_mujoco_warnings_stay_silent_and_a_bad_warm_start_retries_cold(liu2020, tmp_path, monkeypatch, capfd):
    # A warm start with absurd joint coordinates blows up MuJoCo's dynamics ("Nan, Inf or huge
    # value in QACC"): MuJoCo would print that and write MUJOCO_LOG.TXT into the working
    # directory. Neither happens, and the solve retries from the straight catheter.
    monkeypatch.chdir(tmp_path)
    wall = PlaneObstacle(point=[7e-3, 0, 0], normal=[-1, 0, 0])
    model = ac.get_model("multibody", liu2020, obstacles=(wall,), links_per_gap=1)
    act = ac.Actuation(tensions=[5.0, 0.0, 0.0])
    good = model.solve(act)
    state = dataclasses.replace(good.state, qpos=np.full_like(good.state.qpos, 1e12))
    shape = model.solve(act, initial_guess=dataclasses.replace(good, state=state))
    assert shape.info.converged and "retried" in shape.info.extra["warm_start"]
    np.testing.assert_allclose(shape.positions, good.positions, atol=1e-9)
    captured = capfd.readouterr()
    assert "WARNING" not in captured.out + captured.err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# --- one model, many threads (issue 10, item 1) --------------------------------------------------
def _mixed_actuations(n_wires: int = 3) -> list[ac.Actuation]:
    acts = []
    for k in range(12):
        t = 0.5 + 0.4 * k
        if k % 3 == 0:
            acts.append(ac.Actuation(tensions=[t, 0.2 * k % 1.0, 0.0]))
        elif k % 3 == 1:
            acts.append(ac.Actuation(displacements=[0.1 * k * MM, NAN, 0.0]))
        else:
            acts.append(ac.Actuation(tensions=[0.0, t, 0.5], tip_force=[0.01, 0.0, -0.02],
                                     gravity=[0.0, 0.0, -9.80665 * 20]))
    return acts


def _snapshot(m: mujoco.MjModel) -> dict:
    return {name: np.array(getattr(m, name), copy=True) for name in (
        "actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "actuator_ctrllimited",
        "body_mass", "jnt_stiffness", "qpos0")} | {"gravity": m.opt.gravity.copy(), "timestep": m.opt.timestep}


def test_one_model_serves_many_threads(model, liu2020):
    acts = _mixed_actuations()
    serial = [model.solve(a) for a in acts]
    before = _snapshot(model.mj_model)
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(model.solve, acts * 2))
        history = pool.submit(model.pull_history, 0, 10 * MM, angles=[10 * DEG])
        more = list(pool.map(model.solve, acts))
        assert history.result().reached.all()
    for s, p in zip(serial * 3, parallel + more, strict=True):
        assert p.info.converged
        np.testing.assert_array_equal(p.positions, s.positions)
        np.testing.assert_array_equal(p.wire_tensions, s.wire_tensions)
    after = _snapshot(model.mj_model)
    for key, value in before.items():
        np.testing.assert_array_equal(after[key], value, err_msg=key)  # the shared model is never written


def test_settle_solves_share_a_model_across_threads(liu2020):
    wall = PlaneObstacle(point=[7e-3, 0, 0], normal=[-1, 0, 0])
    model = ac.get_model("multibody", liu2020, obstacles=(wall,), links_per_gap=1)
    acts = [ac.Actuation(tensions=[t, 0.0, 0.0]) for t in (3.0, 5.0)]
    serial = [model.solve(a) for a in acts]
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(model.solve, acts))
    for s, p in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(p.positions, s.positions)


def test_statics_tensions_match_mujocos_actuators(model, liu2020):
    # The statics compute the wires' generalized forces themselves (no MuJoCo actuator, so no
    # shared model to reconfigure); at a bent pose they equal MuJoCo's actuators and gravity on
    # a configured copy.
    from activecath.models.multibody._statics import Workspace

    rng = np.random.default_rng(3)
    act = ac.Actuation(tensions=[2.0, NAN, 0.7], gravity=[0.0, -30.0, -9.8])
    control = act.control(3)
    q = model.mj_model.qpos0.copy()
    mujoco.mj_integratePos(model.mj_model, q, rng.normal(0.0, 0.1, model.mj_model.nv), 1.0)
    with model._workspace(control, act) as ws:
        ours, _ = ws.balance(q, np.zeros(0))
        tensions = ws.tensions.copy()
    m = model._configured_copy(control, act, statics=True)
    d = mujoco.MjData(m)
    d.ctrl[:] = np.where(control.mode != 0, control.value, 0.0)
    mine = Workspace(model._chain, m, d, control, act, contacts=True)
    theirs, _ = mine.balance(q, np.zeros(0))
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12 * np.max(np.abs(theirs)))
    np.testing.assert_allclose(tensions, mine.tensions, rtol=1e-12)


def test_chord_routing_is_declared():
    # tendons are straight between their hole sites: the gate's offset-fold test does not apply
    assert MultibodyModel.offset_routing is False


# --- property tests over random valid designs (issue 9, items 2, 4, 9) ----------------------------
# Fast profile (make test): 12 examples, derandomized so CI sees the same ones every run. Long
# profile: ACTIVECATH_LONG_PROPERTIES=1 (300 random examples, up to 4 links per gap).
LONG = os.environ.get("ACTIVECATH_LONG_PROPERTIES", "") not in ("", "0")
PROPERTIES = settings(
    max_examples=300 if LONG else 12,
    derandomize=not LONG,
    # No wall-clock deadline: the machine is shared (timings vary 3x with load). Time is bounded
    # instead by CPU time against the model's own work budget (see _cpu_budget).
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@st.composite
def designs_and_loads(draw):
    """1-3 sections of 10-150 mm with 2-15 disks and 3-4 wires each; tensions up to 50 N, or
    pulls up to 3 mm (some wires free), for the multibody model's options."""
    n_sec = draw(st.integers(1, 3))
    od = draw(st.floats(0.4, 1.0)) * MM
    disk_d = draw(st.floats(4.0, 8.0)) * MM
    density = draw(st.sampled_from([None, 6450.0]))
    mat = Material(youngs_modulus=draw(st.floats(40.0, 80.0)) * GPA, poisson_ratio=0.33, density=density)
    extensible = draw(st.booleans())
    sections, wires = [], []
    for k in range(n_sec):
        length = draw(st.floats(10.0, 150.0)) * MM
        n = draw(st.integers(2, 15))
        t = min(draw(st.floats(0.0, 1.0)) * MM, 0.5 * length / (n + 1))
        sections.append(Section(length=length, disk_count=n, disk_thickness=t, disk_diameter=disk_d))
        n_w = draw(st.integers(3, 4))
        r = draw(st.floats(od / 2 + 0.4 * MM, disk_d / 2 - 0.4 * MM))
        phase = 2 * math.pi * k / (n_w * n_sec)
        for j in range(n_w):
            wires.append(Wire(section=k, angle=2 * math.pi * j / n_w + phase, routing_radius=r,
                              diameter=0.2 * MM if extensible else None,
                              youngs_modulus=60 * GPA if extensible else None))
    try:
        cat = Catheter(name="random", backbone=Backbone(outer_diameter=od, material=mat),
                       sections=tuple(sections), wires=tuple(wires))
    except ValueError:
        assume(False)  # a design the design file itself would refuse
    n_wires = len(wires)
    active = draw(st.lists(st.booleans(), min_size=n_wires, max_size=n_wires))
    if draw(st.booleans()):
        values = draw(st.lists(st.floats(0.0, 50.0), min_size=n_wires, max_size=n_wires))
        act = ac.Actuation(tensions=np.where(active, values, 0.0))
    else:
        values = draw(st.lists(st.floats(0.0, 3.0), min_size=n_wires, max_size=n_wires))
        act = ac.Actuation(displacements=np.where(active, np.array(values) * MM, NAN))
    links = draw(st.sampled_from([1, 2, 4] if LONG else [1, 2]))
    return cat, act, links


def _cpu_budget(model) -> float:
    """CPU seconds a solve may take: twice its work budget at the size estimate's rates."""
    size = model.size
    return 2.0 * (size.compile_seconds + model.options.max_jacobians * size.jacobian_seconds) + 5.0


@PROPERTIES
@given(designs_and_loads())
def test_random_valid_designs_converge_honestly(case):
    cat, act, links = case
    start = time.process_time()
    try:
        model = ac.get_model("multibody", cat, links_per_gap=links)
    except ac.ModelInputError as exc:
        assert "options." in str(exc) or "model" in str(exc)  # refused naming what to change
        event("refused")
        return
    built = time.process_time()
    event(f"{model.mj_model.nv // 100 * 100}+ degrees of freedom")
    try:
        shape = model.solve(act, on_failure="flag")
    except ac.ConvergenceError as exc:  # the only other exception allowed
        assert "multibody" in str(exc)
        event("ConvergenceError")
        return
    event("converged" if shape.info.converged else "flagged not converged")
    elapsed = time.process_time() - start
    assert elapsed - (built - start) < _cpu_budget(model), (elapsed, model.size.describe())
    assert not _gate.non_finite_fields(shape)
    if shape.info.converged:
        assert _gate.check(shape, offset_routing=False) is None
        assert np.all(shape.wire_tensions >= 0)
        assert shape.info.residual <= shape.info.tolerance
    else:
        assert shape.info.reason  # a failure always says why
