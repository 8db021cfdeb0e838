"""Friction at the wall in ``navigate``: the capstan law, and what friction does to an insertion.

Reference (independent of the simulation): a flexible line pulled around a bend against a load
``F_tip`` needs ``F_hub = F_tip exp(mu phi)`` at the other end, ``phi`` the angle the line turns
through while it touches the wall (the capstan or Euler-Eytelwein law; e.g. Johnson, *Contact
Mechanics*, 1985, sec. 7.x; any statics text). Here a thin-backbone catheter lies through a
90 deg bend of a 3.2 mm lumen, its tip is pulled along the exit leg by ``F_tip`` and the catheter
is drawn back 3 mm; the push at the hub (negative: a pull) is compared with the law, ``phi``
measured on the simulated backbone between its first and last wall contact (the rest of the 90
deg is turned by the backbone's own stiffness, off the wall, where no friction acts). Without
friction the pull must equal the load (a frictionless line passes its tension on unchanged).
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from activecath.models.base import SolverInfo
from activecath.studies.vessels import Vessel, design_for
from activecath.studies.vessels._navigation_run import Run
from activecath.studies.vessels.navigate import NavigationOptions

MM = 1e-3
DEG = math.pi / 180
TIP_LOAD = 0.2  # N


def _bend(radius: float = 8 * MM, angle_deg: float = 90.0, lead: float = 3 * MM, out: float = 6 * MM) -> Vessel:
    points = [(0.0, 0.0, z) for z in np.arange(0.0, lead, 0.5 * MM)]
    theta = angle_deg * DEG
    for a in np.linspace(0.0, theta, int(math.ceil(radius * theta / (0.5 * MM))) + 1):
        points.append((radius * (1 - math.cos(a)), 0.0, lead + radius * math.sin(a)))
    end, t = np.array(points[-1]), np.array([math.sin(theta), 0.0, math.cos(theta)])
    points += [tuple(end + k * 0.5 * MM * t) for k in range(1, int(round(out / (0.5 * MM))) + 1)]
    pts = np.array(points)
    return Vessel(name="bend", points=pts, radii=np.full(len(pts), 1.6 * MM))


def _pull_back(friction: float) -> tuple[float, float]:
    """(hub pull / tip load, capstan prediction exp(mu phi_contact)) after drawing back 3 mm."""
    vessel = _bend()
    cat = design_for(vessel, sections=1).catheter
    # A thin backbone (0.1 mm NiTi): bending stiffness small against the tension.
    cat = replace(cat, backbone=replace(cat.backbone, outer_diameter=0.1 * MM))
    run = Run(cat, vessel, vessel.length, NavigationOptions(step=1 * MM, steering="none", friction=friction))
    run.start()
    zero = np.zeros(cat.wire_count)
    depth, end = 0.0, vessel.length - 1 * MM
    while depth < end - 1e-12:
        new = min(depth + 1 * MM, end)
        assert run.advance(depth, new, zero, zero)
        depth = new
    tip_body = run.m.site_bodyid[mujoco.mj_name2id(run.m, mujoco.mjtObj.mjOBJ_SITE, "tip")]
    exit_direction = np.array([1.0, 0.0, 0.0])  # the exit leg, in the base frame (the base is in the guide)
    run.d.xfrc_applied[tip_body, :3] = TIP_LOAD * exit_direction
    assert run.advance(depth, depth, zero, zero)
    pulls = []
    for _ in range(3):
        assert run.advance(depth, depth - 1 * MM, zero, zero)
        depth -= 1 * MM
        pulls.append(-float(np.mean(run.push)) / TIP_LOAD)
    mujoco.mj_forward(run.m, run.d)
    shape = run.model.shape_from_data(run.d, SolverInfo(converged=True, residual=0.0, tolerance=1.0, message=""))
    touching = [int(np.argmin(np.linalg.norm(shape.positions - q, axis=1))) for q in run.d.contact.pos[: run.d.ncon]]
    t = shape.rotations[:, :, 2]
    phi = math.acos(float(np.clip(t[min(touching)] @ t[max(touching)], -1.0, 1.0)))
    assert 60 * DEG < phi <= 90 * DEG + 1e-9  # the catheter lies on the wall over most of the bend
    return float(np.mean(pulls[1:])), math.exp(friction * phi)


@pytest.mark.slow
def test_pull_back_through_a_bend_follows_the_capstan_law():
    ratio, capstan = _pull_back(0.3)
    # Within the chain's discretisation: contacts at discrete disks, a soft contact model.
    assert ratio == pytest.approx(capstan, rel=0.03)
    assert ratio > 1.3  # friction did act: exp(0.3 * 60 deg) = 1.37 at the least


@pytest.mark.slow
def test_pull_back_without_friction_passes_the_load_on():
    ratio, capstan = _pull_back(0.0)
    assert capstan == 1.0
    assert ratio == pytest.approx(1.0, rel=0.02)
