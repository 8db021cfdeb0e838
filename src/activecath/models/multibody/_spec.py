"""The MuJoCo model of a chain layout, built in code with ``mujoco.MjSpec``, and its MJCF text.

:func:`chain_spec` turns a :class:`~._layout.ChainLayout` into an ``MjSpec``: bodies, joints
(stiffness, damping, armature), explicit inertials, collision geoms, the wires' sites and
spatial tendons, one pull servo per wire, sensors and obstacles. Building in code has no XML
nesting limit (a serial chain nests one body per link); :func:`mjcf_text` writes the spec as
MJCF with MuJoCo's own writer and says when MuJoCo's XML parser could not read it back.

Conventions of the file
-----------------------
SI units (m, kg, s, N). Each wire has one actuator on its tendon: a pull servo whose control is
the pull at the puller in metres (``ctrl = 0`` is the straight, unpulled catheter) and whose
force range is ``[-force_limit, 0]``: a wire can pull but not push. The statics do not use
these actuators (the model computes the wires' tensions itself); the dynamics switch a wire to
tension control or let it free by changing its gain and bias on a private copy of the model.

Obstacles
---------
Planes and tube segments are static geoms, a lumen's tiles hang from one mocap body (movable
per ``MjData``) or one driven free body (pose and velocity prescribed, so friction sees the
sliding); all have MuJoCo soft contacts (time constant 10 x the
time step, impedance width 10 um: the defaults are tuned for metre-sized robots). The backbone
collides as capsules; a disk collides with planes as its exact cylinder and with tube panels as
an oblate ellipsoid of the same radius and thickness, because MuJoCo's cylinder-box contacts
chatter at rest (the settle solver never converged). The ellipsoid reaches the disk radius only
at its mid-plane: a disk tilted by theta can overlap the tube wall by up to
``R cos(theta) + t/2 sin(theta) - sqrt(R^2 cos^2(theta) + t^2/4 sin^2(theta))``
(0.19 mm for a 6 mm x 1 mm disk at 23 deg; nothing for zero-thickness disks). Lumen tiles
(convex meshes) meet the disks' exact cylinders and the rod: the curved tiles touch a rim at a
point, and these contacts settle (measured on the navigation runs), while the ellipsoid would
let a disk tilted 30 deg against the wall sink its rim 0.11 mm into it (2.9 x 0.47 mm disk).
They carry ``priority = 1``: MuJoCo then takes the tiles' own contact parameters instead of
averaging them with the catheter geoms' defaults (``solmix``), which would make the contact 10
times softer and 50 times wider.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..base import ModelInputError
from ._layout import ChainLayout
from ._obstacles import DRIVEN_WALL_MASS, LumenObstacle, Obstacle, PlaneObstacle, TubeObstacle

__all__ = ["XML_DEPTH_LIMIT", "MjcfExport", "MjcfReloadWarning", "chain_spec", "mjcf_text"]

#: Element nesting at which MuJoCo's XML parser (tinyxml2) gives up, measured with MuJoCo 4.1: a
#: chain of 496 nested bodies (499 levels with <mujoco>, <worldbody> and the innermost body's
#: children) reloads, 497 do not.
XML_DEPTH_LIMIT = 500
_XML_EXTRA_LEVELS = 3  # <mujoco>, <worldbody>, and the innermost body's own elements

_WIRE_COLOURS = ((1, 0.85, 0, 1), (0.2, 0.8, 0.2, 1), (0.9, 0.2, 0.2, 1), (0.2, 0.4, 1, 1),
                 (0.8, 0.3, 0.9, 1), (0.1, 0.8, 0.8, 1))
_INTEGRATORS = {
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
}


def xml_depth(body_count: int) -> int:
    """Element nesting of the MJCF of a serial chain of ``body_count`` bodies."""
    return body_count + _XML_EXTRA_LEVELS


def chain_spec(
    layout: ChainLayout,
    *,
    servo_gain: NDArray[np.float64],
    force_limit: float,
    damping_time: float,
    timestep: float,
    integrator: Literal["discrete", "implicitfast", "implicit"] = "implicitfast",
    joint: Literal["ball", "hinges"] = "ball",
    obstacles: tuple[Obstacle, ...] = (),
    gravity: ArrayLike | None = None,
    max_pull: float | None = None,
) -> mujoco.MjSpec:
    """The ``MjSpec`` of the chain (see the module docstring for what it holds).

    Parameters
    ----------
    layout : ChainLayout
    servo_gain : ndarray, shape (n_wires,)
        Gain of each wire's pull servo (the wire's stretch in series with the servo), N/m.
    force_limit : float
        Largest tension a servo may apply, N (it cannot push).
    damping_time : float
        Joint damping as a time constant, s: damping = stiffness * damping_time.
    timestep : float
        s.
    integrator : str
    joint : {"ball", "hinges"}
        Joint type (:mod:`._layout`).
    obstacles : tuple of PlaneObstacle, TubeObstacle or LumenObstacle
    gravity : array_like, shape (3,), optional
        m/s^2 in the base frame (default none).
    max_pull : float, optional
        Upper end of each servo's control range, m (the viewer's slider; default half the
        catheter length).

    Returns
    -------
    mujoco.MjSpec
        Not compiled.
    """
    cat = layout.catheter
    if joint not in ("ball", "hinges"):
        raise ValueError(f"joint must be 'ball' or 'hinges', got {joint!r}")
    if joint == "ball" and not np.all(layout.torsional_stiffness < layout.bending_stiffness):
        raise ValueError(
            "joint = 'ball' needs GJ < EI (Poisson ratio > 0) for its series torsion hinge; "
            "use joint = 'hinges'"
        )
    spec = mujoco.MjSpec()
    spec.modelname = f"activecath {cat.name}"
    spec.comment = (f"Generated by activecath.models.multibody from the design {cat.name!r}: "
                    "SI units (m, kg, s, N).")
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = _INTEGRATORS[integrator]
    opt.gravity = np.zeros(3) if gravity is None else np.asarray(gravity, float)
    if obstacles:
        # A tight constraint-solver tolerance: the default 1e-8 leaves force noise that keeps a
        # frictionless contact from settling to the static tolerance.
        opt.tolerance = 1e-12
        opt.iterations = 500
    # No autoreset: a blown-up simulation must not come back as the straight catheter.
    opt.disableflags = int(mujoco.mjtDisableBit.mjDSBL_AUTORESET) | (
        0 if obstacles else int(mujoco.mjtDisableBit.mjDSBL_CONTACT))
    spec.visual.global_.azimuth = 120
    spec.visual.global_.elevation = -20
    spec.visual.scale.framelength = 0.2
    spec.visual.scale.framewidth = 0.02
    default = spec.default
    default.geom.contype = 1
    default.geom.conaffinity = 0
    default.geom.condim = 3
    default.geom.friction = [0.0, 0.0, 0.0]
    default.geom.rgba = [0.75, 0.75, 0.8, 1]
    default.site.size = [0.0002, 0.0002, 0.0002]
    default.site.rgba = [1, 0.8, 0, 1]

    world = spec.worldbody
    world.add_light(pos=[0, -0.1, 0.2], dir=[0, 0.5, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    extent = max(cat.length, 1e-3)
    for k, ob in enumerate(obstacles):
        add_obstacle(spec, k, ob, extent, timestep)
    _add_chain(spec, layout, joint=joint, damping_time=damping_time, timestep=timestep,
               smooth_disks=any(isinstance(ob, TubeObstacle) for ob in obstacles))
    _add_wires(spec, layout, servo_gain=servo_gain, force_limit=force_limit, max_pull=max_pull)
    return spec


def _add_chain(spec: mujoco.MjSpec, layout: ChainLayout, *, joint: str, damping_time: float,
               timestep: float, smooth_disks: bool) -> None:
    """Bodies, joints, inertials, geoms and sites of the serial chain, base plate first."""
    cat = layout.catheter
    r_bb = cat.backbone.outer_radius
    disks = cat.disk_spans
    radius = 0.5 * np.array([cat.sections[int(k)].disk_diameter for k in cat.disk_sections])
    body_disks: list[list[int]] = [[] for _ in range(layout.body_count)]
    for j, b in enumerate(layout.disk_body):
        body_disks[int(b)].append(j)
    body_sites: list[list[tuple[int, int, float]]] = [[] for _ in range(layout.body_count)]
    for i, (bodies, faces) in enumerate(layout.wire_sites):
        for k, (b, s) in enumerate(zip(bodies, faces, strict=True)):
            body_sites[int(b)].append((i, k, float(s)))
    distal_axial = np.cumsum(layout.inertia[::-1, 2])[::-1]  # axial inertia of body b and beyond
    hinge, ball = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL

    def armature(k: float) -> float:
        # Numerical armature k dt^2 / 4 on every joint caps its own frequency near 1/dt: short
        # links weigh almost nothing (2e-9 kg for a 1.25 mm link of Table I) and the
        # semi-implicit integrators blow up on them against a wall. It changes transients only,
        # never an equilibrium.
        return 0.25 * k * timestep**2

    parent = spec.worldbody
    for b in range(layout.body_count):
        o = float(layout.body_origin_s[b])
        if b == 0:
            body = parent.add_body(name="base", pos=[0, 0, 0])
        else:
            body = parent.add_body(name=f"link{b}", pos=[0, 0, o - float(layout.body_origin_s[b - 1])])
            kb, kt = float(layout.bending_stiffness[b - 1]), float(layout.torsional_stiffness[b - 1])
            if joint == "ball":
                kh = kb * kt / (kb - kt)
                # The torsion hinge spans the twist with the ball: it also needs a share of the
                # axial inertia it turns (everything distal), or the mass matrix is singular.
                arm_t = max(0.1 * float(distal_axial[b]), armature(kh), 1e-18)
                body.add_joint(name=f"j{b}t", type=hinge, axis=[0, 0, 1], stiffness=kh,
                               damping=kt * damping_time, armature=arm_t)
                body.add_joint(name=f"j{b}b", type=ball, stiffness=kb, damping=kb * damping_time,
                               armature=armature(kb))
            else:
                for axis, name, k in (([1, 0, 0], "x", kb), ([0, 1, 0], "y", kb), ([0, 0, 1], "z", kt)):
                    body.add_joint(name=f"j{b}{name}", type=hinge, axis=axis, stiffness=k,
                                   damping=k * damping_time, armature=armature(k))
        body.explicitinertial = True
        body.mass = float(layout.mass[b])
        body.ipos = [0, 0, float(layout.com_s[b]) - o]
        body.inertia = layout.inertia[b]
        lo, hi = layout.body_span[b]
        # The backbone piece of this body, drawn (and colliding) as a capsule.
        body.add_geom(name=f"rod{b}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r_bb, 0, 0], contype=3,
                      fromto=[0, 0, lo - o, 0, 0, max(hi, lo + 1e-9) - o], rgba=[0.3, 0.3, 0.35, 1])
        for j in body_disks[b]:
            a, e = disks[j]
            half = max(0.5 * (e - a), 0.01 * radius[j])  # zero-thickness disks get a visible sliver
            z = 0.5 * (a + e) - o
            body.add_geom(name=f"disk{j}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius[j], half, 0],
                          pos=[0, 0, z], rgba=[0.55, 0.7, 0.9, 0.6])
            if smooth_disks:
                # Against tube panels (boxes) a disk collides as an oblate ellipsoid: MuJoCo's
                # cylinder-box contacts chatter at rest; planes keep the exact cylinder.
                body.add_geom(name=f"disk{j}_smooth", type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                              size=[radius[j], radius[j], half], pos=[0, 0, z], contype=2, group=3,
                              rgba=[0.55, 0.7, 0.9, 0.2])
            body.add_site(name=f"disk{j}", pos=[0, 0, z])
        for i, k, s in body_sites[b]:
            off = cat.wires[i].offset
            body.add_site(name=f"w{i + 1}_{k}", pos=[off[0], off[1], s - o])
        if b == layout.body_count - 1:
            body.add_site(name="tip", pos=[0, 0, cat.length - o])
        parent = body


def _add_wires(spec: mujoco.MjSpec, layout: ChainLayout, *, servo_gain: NDArray[np.float64],
               force_limit: float, max_pull: float | None) -> None:
    """Each wire's spatial tendon, its pull servo and its sensors."""
    cat = layout.catheter
    L0 = cat.wire_inside_lengths
    top = max_pull if max_pull is not None else 0.5 * cat.length
    for i, (_, faces) in enumerate(layout.wire_sites):
        w = cat.wires[i]
        tendon = spec.add_tendon(name=f"wire{i + 1}", width=0.5 * (w.diameter or 0.2e-3),
                                 rgba=_WIRE_COLOURS[i % len(_WIRE_COLOURS)])
        for k in range(len(faces)):
            tendon.wrap_site(f"w{i + 1}_{k}")
    for i in range(cat.wire_count):
        kp = float(servo_gain[i])
        act = spec.add_actuator(name=f"pull{i + 1}", trntype=mujoco.mjtTrn.mjTRN_TENDON, target=f"wire{i + 1}",
                                ctrlrange=[0, top], forcerange=[-force_limit, 0])
        # force = -kp * ctrl + kp * L0 - kp * length: ctrl is the pull at the puller, m.
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = -kp
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.biasprm[:3] = [kp * L0[i], -kp, 0.0]
    for i in range(cat.wire_count):
        spec.add_sensor(name=f"wire{i + 1}_length", type=mujoco.mjtSensor.mjSENS_TENDONPOS,
                        objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=f"wire{i + 1}")
        spec.add_sensor(name=f"wire{i + 1}_force", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"pull{i + 1}")
    spec.add_sensor(name="tip_position", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="tip")


def add_obstacle(spec: mujoco.MjSpec, k: int, ob: Obstacle, extent: float, timestep: float) -> None:
    """Static contact geoms of obstacle ``k`` in the world (base frame)."""
    # Collision bits: planes and lumen tiles meet the disks' cylinders and the rod (contype 1),
    # tube panels the disks' ellipsoids and the rod (contype 2).
    bit = 2 if isinstance(ob, TubeObstacle) else 1
    fr = ob.friction
    tc = max(10.0 * timestep, 1e-5)
    # Stiff, narrow contact (the defaults are tuned for metre-sized robots: 1 mm impedance width).
    contact = dict(friction=[fr, 0.005, 0.0001], condim=3 if fr > 0 else 1, solref=[tc, 1.0],
                   solimp=[0.95, 0.99, 1e-5, 0.5, 2.0], contype=0, conaffinity=bit, rgba=[0.8, 0.5, 0.5, 0.35])
    if isinstance(ob, PlaneObstacle):
        size = 4 * extent
        geom = spec.worldbody.add_geom(name=f"obstacle{k + 1}", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                       pos=ob.point, size=[size, size, 0.1 * extent], **contact)
        geom.alt.type = mujoco.mjtOrientation.mjORIENTATION_ZAXIS
        geom.alt.zaxis = ob.normal
        return
    if isinstance(ob, LumenObstacle):
        _add_lumen(spec, k, ob, contact)
        return
    mid = 0.5 * (ob.start + ob.end)
    length = float(np.linalg.norm(ob.end - ob.start))
    half_width = (ob.inner_radius + ob.wall_thickness) * math.tan(math.pi / ob.segments)
    body = spec.worldbody.add_body(name=f"obstacle{k + 1}", pos=mid)
    centres, radial, tangent = ob.panel_frames
    for j in range(ob.segments):
        geom = body.add_geom(name=f"obstacle{k + 1}_{j}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centres[j] - mid,
                             size=[0.5 * ob.wall_thickness, half_width, 0.5 * length], **contact)
        geom.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        geom.alt.xyaxes = np.concatenate([radial[j], tangent[j]])


def _add_lumen(spec: mujoco.MjSpec, k: int, ob: LumenObstacle, contact: dict) -> None:
    """The tiles of a lumen as convex meshes on one mocap body, or on a driven free body (see
    :class:`LumenObstacle`)."""
    if ob.driven:
        body = spec.worldbody.add_body(name=f"obstacle{k + 1}", mass=DRIVEN_WALL_MASS,
                                       inertia=[0.4 * DRIVEN_WALL_MASS * 0.1**2] * 3, explicitinertial=True)
        body.add_freejoint(name=f"obstacle{k + 1}")
    else:
        body = spec.worldbody.add_body(name=f"obstacle{k + 1}", mocap=True)
    tiles = ob.tiles
    centres = tiles.mean(axis=2)
    for i in range(tiles.shape[0]):
        for j in range(tiles.shape[1]):
            name = f"obstacle{k + 1}_{i}_{j}"
            spec.add_mesh(name=name, uservert=(tiles[i, j] - centres[i, j]).ravel().tolist())
            body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=centres[i, j],
                          priority=1, **contact)


def mjcf_text(spec: mujoco.MjSpec, body_count: int, links_per_gap: int) -> tuple[str, tuple[str, ...]]:
    """MJCF of ``spec`` (MuJoCo's own writer), and warnings where MuJoCo could not reload it.

    The file is read back with MuJoCo's XML parser (parse only, no compile); a chain nested
    deeper than the parser's limit (:data:`XML_DEPTH_LIMIT`) is still written, with a warning
    that names the option to change.

    Returns
    -------
    xml : str
    warnings : tuple of str

    Raises
    ------
    ModelInputError
        MuJoCo's writer refused the spec (its own text stays on ``__cause__``).
    """
    try:
        xml = spec.to_xml()
    except Exception as exc:  # MuJoCo's writer compiles first; its text is not for users
        raise ModelInputError(
            f"model 'multibody': MuJoCo cannot write the chain of this design ({body_count:,} bodies) as MJCF; "
            "try options.joint = 'hinges' or another options.links_per_gap") from exc
    try:
        mujoco.MjSpec.from_string(xml)
    except Exception:  # MuJoCo's parser error text is not for users: say what it means
        depth = xml_depth(body_count)
        if depth >= XML_DEPTH_LIMIT:
            gaps = (body_count - 1) // max(links_per_gap, 1)
            most_bodies = XML_DEPTH_LIMIT - 1 - _XML_EXTRA_LEVELS
            fits = (most_bodies - 1) // max(gaps, 1)
            hint = (f"lower links_per_gap to {fits} or less" if fits >= 1 else
                    "the design has too many disks for one file even at links_per_gap = 1")
            return xml, (f"MuJoCo's own XML parser cannot reload this file: its chain nests {body_count} "
                         f"bodies ({depth} XML levels, the parser's limit is about {XML_DEPTH_LIMIT}); "
                         f"{hint}, or build the model in Python (activecath.get_model('multibody', ...), "
                         f"whose .spec compiles without that limit)",)
        return xml, ("MuJoCo's own XML parser could not read this file back; build the model in Python "
                     "(activecath.get_model('multibody', ...)) instead",)
    return xml, ()


# --- export -------------------------------------------------------------------------------------
class MjcfReloadWarning(UserWarning):
    """The exported MJCF is valid but MuJoCo's own XML parser could not load it back."""


@dataclass(frozen=True, slots=True)
class MjcfExport:
    """An exported MJCF document and what to know about it.

    Attributes
    ----------
    xml : str
        A complete ``<mujoco>`` document in SI units.
    warnings : tuple of str
        E.g. that MuJoCo's XML parser cannot reload the file (a chain nested too deep).
    """

    xml: str
    warnings: tuple[str, ...] = ()
