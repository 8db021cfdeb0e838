"""Synthetic coronary arteries drawn from published statistics, seeded and deterministic.

How a vessel is built
---------------------
1. *The patient.* One uniform stream ``numpy.random.default_rng(seed)`` gives, in a fixed order,
   the quantiles of every statistic in :data:`~._anatomy.STATISTICS` (left main diameter and
   length, bifurcation angle, the proximal and distal diameters of all three arteries, the RCA's
   proximal bend), whatever artery is asked for: so ``lad`` and ``lcx`` of one seed share their
   left main and bifurcation, like two arteries of one heart.
2. *The left main bifurcation* (LAD, LCx). The left main runs straight from the ostium along +z
   for its length; then, over one left-main diameter of arc length, each daughter turns in the
   x-z plane (LAD toward +x, LCx toward -x) by its share of the drawn bifurcation angle B. The
   shares are Murray's (1926) minimum-work angles for the two daughters' radii, scaled so that
   they add up to B: the thinner daughter turns more. (Where one diameter would make the turn
   tighter than the lumen radius, ``kappa r`` at most 0.8, it takes longer: a lumen cannot bend
   tighter than its own radius without overlapping itself.)
3. *The course over the heart.* Distal to the bifurcation (RCA: distal to its proximal bend into
   the AV groove) the artery bends with the curvature of the heart's surface toward +y, plus
   random bends (:class:`~._anatomy.TortuosityModel`) whose number and sharpness per segment
   follow Zhu et al.'s ordering (LAD: highest distally; RCA: lowest mid-vessel).
4. *The curve* is integrated along arc length in a rotation-minimizing frame (exact rotations,
   0.05 mm steps, trapezoidal positions) from its curvature vector, and sampled every
   ``spacing`` (0.5 mm); the lumen diameter is linear between the left main, the proximal and
   the distal diameter.

Segments: ``left_main`` and ``bifurcation`` (LAD and LCx only), then the artery's own
(``proximal``, ``mid``, ``distal``; LCx ``proximal``, ``distal``). The RCA has no left main:
its ``left_main_length`` is ``None``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ...design.units import MM
from ._anatomy import ARTERIES, STATISTICS, murray_branch_angles
from ._vessel import Branch, Segment, Vessel, VesselError

__all__ = ["ARTERY_NAMES", "synthetic_coronary"]

ARTERY_NAMES = tuple(ARTERIES)
_STEP = 5e-5  # m, integration step
_RAMP = 5 * MM  # m, over which the heart's curvature sets in
#: Quantile order of the patient draw (never reorder: seeds would change meaning).
_PATIENT_ORDER = (
    "left_main_diameter", "left_main_length", "bifurcation_angle",
    "lad_proximal_diameter", "lad_distal_diameter",
    "lcx_proximal_diameter", "rca_proximal_diameter", "rca_proximal_bend",
)


def _patient(seed: int, mean_anatomy: bool, dominance: str) -> dict[str, float]:
    u = np.random.default_rng(seed).random(len(_PATIENT_ORDER))
    values = {}
    for key, q in zip(_PATIENT_ORDER, u, strict=True):
        name = key
        if dominance == "left" and key in ("lcx_proximal_diameter", "rca_proximal_diameter"):
            name = key + "_left_dominant"
        stat = STATISTICS[name]
        values[key] = stat.mean if mean_anatomy else stat.sample(float(q))
    return values


def _raised_cosine(s: NDArray[np.float64], start: float, width: float, angle: float) -> NDArray[np.float64]:
    """Curvature bump over ``[start, start + width]`` whose integral is ``angle``."""
    x = (s - start) / width
    inside = (x >= 0) & (x <= 1)
    return np.where(inside, angle / width * (1 - np.cos(2 * math.pi * x)), 0.0)


def synthetic_coronary(
    artery: Literal["lad", "lcx", "rca"] = "lad",
    seed: int = 0,
    *,
    mean_anatomy: bool = False,
    dominance: Literal["right", "left"] = "right",
    spacing: float = 0.5 * MM,
) -> Vessel:
    """A synthetic coronary artery from published statistics (see :mod:`._anatomy`).

    Parameters
    ----------
    artery : {"lad", "lcx", "rca"}
        Left anterior descending, left circumflex or right coronary artery.
    seed : int
        >= 0. The same seed gives the same vessel, bit for bit; ``lad`` and ``lcx`` of one seed
        share their left main.
    mean_anatomy : bool
        Use the population means instead of drawing the sizes and angles (the random bends
        are still drawn from ``seed``): a typical vessel, as the built-in phantoms are.
    dominance : {"right", "left"}
        Coronary dominance, which sets the LCx and RCA diameters (Dodge et al. 1992).
    spacing : float
        Distance between output points, m.

    Returns
    -------
    Vessel
        Ostium at the origin, heading along +z. ``left_main_length`` is the drawn left main
        length (None for the RCA, which has none), ``proximal_diameter`` the drawn proximal
        diameter, ``bifurcation_angle`` the drawn angle B (None for the RCA).

    Examples
    --------
    >>> v = synthetic_coronary("lad", seed=3)
    >>> v.left_main_length is not None, synthetic_coronary("rca", seed=3).left_main_length
    (True, None)
    """
    if artery not in ARTERIES:
        raise VesselError(f"artery must be one of {', '.join(ARTERIES)}, got {artery!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise VesselError(f"seed must be an integer >= 0, got {seed!r}")
    if dominance not in ("right", "left"):
        raise VesselError(f"dominance must be 'right' or 'left', got {dominance!r}")
    if not (math.isfinite(spacing) and 0.05 * MM <= spacing <= 5 * MM):
        raise VesselError(f"spacing must be between 0.05 and 5 mm, got {spacing / MM:g} mm")
    plan = ARTERIES[artery]
    p = _patient(int(seed), mean_anatomy, dominance)
    wiggle_rng = np.random.default_rng([int(seed), ARTERY_NAMES.index(artery)])

    proximal_d = p[f"{artery}_proximal_diameter"]
    distal_d = p["lad_distal_diameter"] if artery == "lad" else plan.distal_ratio * proximal_d
    segments: list[Segment] = []
    branches: list[Branch] = []
    if plan.has_left_main:
        lm_length, lm_d = p["left_main_length"], p["left_main_diameter"]
        # Murray's shares of the drawn angle B between the LAD and the LCx.
        a_lad, a_lcx = murray_branch_angles(0.5 * p["lad_proximal_diameter"], 0.5 * p["lcx_proximal_diameter"])
        share = a_lad / (a_lad + a_lcx)
        turn_lad = share * p["bifurcation_angle"]
        turn_lcx = p["bifurcation_angle"] - turn_lad
        turn, other_turn = (turn_lad, turn_lcx) if artery == "lad" else (-turn_lcx, -turn_lad)
        # One left-main diameter, or longer where that would bend the lumen tighter than its
        # radius (peak curvature of the raised cosine 2 turn / length; kept to 0.8 / radius).
        turn_length = max(lm_d, 2.0 * abs(turn) * 0.5 * max(lm_d, proximal_d) / 0.8)
        course_start = lm_length + turn_length
        segments += [Segment("left_main", 0.0, lm_length), Segment("bifurcation", lm_length, course_start)]
        other = "lcx" if artery == "lad" else "lad"
        branches.append(Branch(
            name=other, s=lm_length, diameter=p[f"{other}_proximal_diameter"],
            direction=(math.sin(-other_turn), 0.0, math.cos(other_turn)),
        ))
        d_knots = ([0.0, lm_length, course_start], [lm_d, lm_d, proximal_d])
    else:
        turn, turn_length, lm_length, course_start = 0.0, 0.0, 0.0, 0.0
        d_knots = ([0.0], [proximal_d])
    start = course_start
    for name, seg_length in plan.segments:
        segments.append(Segment(name, start, start + seg_length))
        start += seg_length
    length = start

    s = np.linspace(0.0, length, int(math.ceil(length / _STEP)) + 1)
    k1 = np.zeros_like(s)  # curvature toward the frame's x
    k2 = np.zeros_like(s)  # toward its y
    if plan.has_left_main:
        k1 += _raised_cosine(s, lm_length, turn_length, turn)
    on_course = s >= course_start
    if artery == "rca":
        # The RCA leaves the aorta and bends into the right AV groove (assumed profile).
        bend_start, bend_width = 4 * MM, 8 * MM
        k1 += _raised_cosine(s, bend_start, bend_width, p["rca_proximal_bend"])
        on_course = s >= bend_start + bend_width
    course_begin = float(s[np.argmax(on_course)])
    # The heart's curvature sets in over 5 mm (a C1 ramp: a curvature step would ring in the spline).
    ramp = 0.5 - 0.5 * np.cos(math.pi * np.clip((s - course_begin) / _RAMP, 0.0, 1.0))
    k2 += ramp / plan.heart_radius
    for seg in segments:
        model = plan.tortuosity.get(seg.name)
        if model is None:
            continue
        count = wiggle_rng.poisson(model.bends_per_length * seg.length)
        centres = wiggle_rng.uniform(seg.start, seg.end, count)
        angles = np.abs(wiggle_rng.normal(0.0, model.angle_sd, count))
        planes = wiggle_rng.uniform(0.0, 2 * math.pi, count)
        for c, a, phi in zip(centres, angles, planes, strict=True):
            bump = a * np.exp(-0.5 * ((s - c) / model.width) ** 2) / (model.width * math.sqrt(2 * math.pi))
            bump *= ramp  # never inside the left main or the turn, and set in smoothly
            k1 += math.cos(phi) * bump
            k2 += math.sin(phi) * bump

    positions = _integrate(s, k1, k2)
    n_out = max(int(round(length / spacing)), 5) + 1
    s_out = np.linspace(0.0, length, n_out)
    points = np.column_stack([np.interp(s_out, s, positions[:, i]) for i in range(3)])
    d_s = np.concatenate([d_knots[0], [length]])
    d_v = np.concatenate([d_knots[1], [distal_d]])
    radii = 0.5 * np.interp(s_out, d_s, d_v)
    label = f"{'mean anatomy, ' if mean_anatomy else ''}seed {seed}, {dominance}-dominant"
    lm = f"left main {lm_length / MM:.2f} mm, angle B {math.degrees(abs(turn) + abs(other_turn)):.1f} deg, " \
        if plan.has_left_main else "no left main, "
    return Vessel(
        name=f"synthetic_{artery}",
        points=points,
        radii=radii,
        segments=tuple(segments),
        branches=tuple(branches),
        description=(f"synthetic {artery.upper()} ({label}): {lm}proximal diameter {proximal_d / MM:.2f} mm, "
                     f"distal {distal_d / MM:.2f} mm, length {length / MM:.1f} mm"),
        source=f"activecath.studies.vessels.synthetic_coronary({artery!r}, seed={seed}, mean_anatomy={mean_anatomy}, "
               f"dominance={dominance!r})",
    )


def _integrate(s: NDArray[np.float64], k1: NDArray[np.float64], k2: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positions of the curve with Bishop curvatures (k1, k2), starting at 0 along +z.

    In the frame (x, y, t): dt/ds = k1 x + k2 y, so the body angular rate is (-k2, k1, 0); each
    step applies the exact rotation of the interval's mean rate.
    """
    ds = np.diff(s)
    rate = np.column_stack([-(k2[1:] + k2[:-1]) / 2, (k1[1:] + k1[:-1]) / 2, np.zeros(len(ds))])
    steps = Rotation.from_rotvec(rate * ds[:, None])
    R = np.empty((len(s), 3, 3))
    R[0] = np.eye(3)
    step_m = steps.as_matrix()
    for i in range(len(ds)):
        R[i + 1] = R[i] @ step_m[i]
    t = R[:, :, 2]
    positions = np.zeros((len(s), 3))
    positions[1:] = np.cumsum(0.5 * (t[1:] + t[:-1]) * ds[:, None], axis=0)
    return positions
