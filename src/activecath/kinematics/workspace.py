"""Reachable sets and maps: where the tip of a design can go, by any model.

:func:`sample` draws wire tensions from a scrambled Sobol sequence (``scipy.stats.qmc``, the
same points for the same seed) in the box ``[0, max tension]`` of every wire, solves them all
through the model's batch path (:meth:`Model.solve_batch`, with its plausibility gate: a sample
that fails is a row with ``converged = False`` and its reason, never a silent point), and takes
at each converged sample the Jacobian of the tip (:meth:`Model.jacobian`, exact where the model
has it) for a manipulability measure. :func:`reach_estimate` measures the reachable set and
:func:`write` writes ``workspace.parquet``, ``summary.json`` and ``workspace.png``.

Manipulability
--------------
Yoshikawa's measure (T. Yoshikawa, "Manipulability of robotic mechanisms", Int. J. Robot. Res.
4(2), 1985, doi:10.1177/027836498500400201), ``w = sqrt(det(J_p J_p^T))`` with ``J_p`` the
(3, n_wires) tip position Jacobian with respect to the tensions, taken over the dimension of
the tip set: the product of the ``k`` largest singular values of ``J_p``, ``k = 3`` for two or
more sections and ``k = 2`` for one (a single section's tip moves on a surface: with one bend
vector its third singular value is zero for the constant-curvature model and the backbone's
axial compliance for the rods). Units mm^k per N^k; the column name says which.

Reachable size
--------------
Two or more sections: the volume of the voxels that hold a converged tip
(:func:`occupancy_volume`), at a voxel edge tied to the sampling density (16 samples per voxel
on average over the convex hull, so the edge shrinks as ``N^(-1/3)``), beside the convex hull's
volume (an upper bound). A fixed resolution does not work here: the tips of uniformly sampled
tensions crowd at moderate bends and thin out toward the workspace's edge, so the volume of a
union of shapes at a fixed size (an alpha shape of fixed alpha) grows with every doubling of the
samples (1.47e6 -> 2.98e6 -> 6.56e6 mm^3 on two_section), following the sampling, not the
workspace. The estimate is also computed from the first half of the samples;
``relative_change_from_half_samples`` is that change divided by the half-sample value,
``estimated_error`` its size, and ``size_converged`` says whether it is within 5 %. Where it is
not, the command says so plainly: the number is then an estimate still moving with the sample
count.

One section: the tip set is a
surfaceOne section: the tip set is a
surface, so its area instead, from the Delaunay triangulation of the samples in the plane of
their bend vector by the linear beam law (``b = M tau``, the constant-curvature model's, which
is one-to-one with the tip of a single section for every model; its set is the linear image of the tension box, a
convex polygon whose corners join the triangulation), each triangle's area in that plane times
the mean area stretch ``|dp/db1 x dp/db2|`` at its corners, from the Jacobian. Against the
closed-form surface of a constant-curvature section this is within 0.5 % at 512 samples (see
the tests). Both estimates are also computed from the first half of the samples: the relative
change says how far they still move with the sample count.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.units import DEG, MM
from ..models.base import Actuation, BatchResult, ConvergenceError, Model, ModelInputError

__all__ = ["WorkspaceSamples", "default_box", "occupancy_volume", "reach_estimate",
           "reason_kind", "sample", "summary"]


@dataclass(frozen=True, slots=True, kw_only=True)
class WorkspaceSamples:
    """Sampled tips of one model on one design, SI units, one row per sample.

    Attributes
    ----------
    model, design : str
    seed : int
    max_tensions : ndarray (n_wires,)
        N, the sampled box's upper corner.
    tensions : ndarray (B, n_wires)
        N.
    tip_positions : ndarray (B, 3)
        m (NaN where nothing came back).
    tip_tangents : ndarray (B, 3)
        Unit tip tangents.
    tip_bending_angles, tip_bending_directions : ndarray (B,)
        rad, the tip relative to the base.
    bending_angles, bending_directions : ndarray (B, n_sections)
        rad.
    converged : ndarray of bool (B,)
    reasons : tuple of str
        '' for converged samples.
    max_strain : ndarray (B,)
        Largest backbone bending strain, a fraction.
    manipulability : ndarray (B,)
        m^k / N^k (see the module docstring; NaN for flagged samples).
    position_jacobians : ndarray (B, 3, n_wires)
        Tip position per tension, m/N (NaN for flagged samples).
    manipulability_rank : int
        k.
    solve_time : float
        s for the whole batch (solves and Jacobians).
    """

    model: str
    design: str
    seed: int
    max_tensions: NDArray[np.float64]
    tensions: NDArray[np.float64]
    tip_positions: NDArray[np.float64]
    tip_tangents: NDArray[np.float64]
    tip_bending_angles: NDArray[np.float64]
    tip_bending_directions: NDArray[np.float64]
    bending_angles: NDArray[np.float64]
    bending_directions: NDArray[np.float64]
    converged: NDArray[np.bool_]
    reasons: tuple[str, ...]
    max_strain: NDArray[np.float64]
    manipulability: NDArray[np.float64]
    manipulability_rank: int
    solve_time: float
    length: float = field(repr=False)
    position_jacobians: NDArray[np.float64] = field(repr=False, default=None)  # (B, 3, n), m/N

    def __len__(self) -> int:
        return int(self.converged.shape[0])

    @property
    def manipulability_column(self) -> str:
        k = self.manipulability_rank
        return f"manipulability_mm{k}_per_n{k}"

    def columns(self) -> dict[str, Any]:
        """The table of ``workspace.parquet``: edge units, one column per quantity."""
        k = self.manipulability_rank
        cols: dict[str, Any] = {"sample_id": np.arange(len(self), dtype=np.int64)}
        for i in range(self.tensions.shape[1]):
            cols[f"tension_{i + 1}_n"] = self.tensions[:, i]
        for axis, name in enumerate("xyz"):
            cols[f"tip_{name}_mm"] = self.tip_positions[:, axis] / MM
        for axis, name in enumerate("xyz"):
            cols[f"tip_tangent_{name}"] = self.tip_tangents[:, axis]
        cols["tip_bend_deg"] = self.tip_bending_angles / DEG
        cols["tip_bend_direction_deg"] = self.tip_bending_directions / DEG
        for s in range(self.bending_angles.shape[1]):
            cols[f"bend_{s + 1}_deg"] = self.bending_angles[:, s] / DEG
            cols[f"bend_direction_{s + 1}_deg"] = self.bending_directions[:, s] / DEG
        cols["converged"] = self.converged
        cols["reason"] = list(self.reasons)
        cols["max_strain"] = self.max_strain
        cols[self.manipulability_column] = self.manipulability / MM**k
        return cols


# --- sampling ----------------------------------------------------------------------------------
def default_box(catheter) -> NDArray[np.float64]:
    """Upper tensions of the default sampling box, N: no wire folds back at any of its corners.

    The plausibility gate flags a wire whose offset curve folds back on itself, a curvature
    ``kappa >= 1 / r`` of a section with a wire routed at ``r``. By the linear beam law a
    section's curvature is its wires' moment over ``EI``: ``|sum tau_i r_i e_i| / EI`` over the
    wires that run through it (its own and those of the sections beyond). The box
    :func:`activecath.kinematics.ik.default_max_tensions` (the design's ``max_tension_n``: the breaking
    load, 125 N on two_section, where one wire alone folds near 102 N) is scaled down, where
    needed, until the largest such curvature over its corners is ``1 / r_max`` of every section:
    the tensions that fold wires are then outside the box instead of a quarter of its samples.
    """
    from .ik import default_max_tensions

    upper = default_max_tensions(catheter)
    EI = catheter.backbone.bending_stiffness
    n = catheter.wire_count
    radii = np.asarray(catheter.wire_radii, dtype=float)
    angles = np.array([w.angle for w in catheter.wires])
    ends = np.array([w.section for w in catheter.wires])
    scale = 1.0
    for k in range(len(catheter.sections)):
        through = np.flatnonzero(ends >= k)
        if through.size == 0:
            continue
        m = through.size
        corners = ((np.arange(2**m)[:, None] >> np.arange(m)[None, :]) & 1) * upper[through][None, :]
        moment = corners @ (radii[through, None] * np.stack([np.cos(angles[through]), np.sin(angles[through])], 1))
        worst = float(np.max(np.linalg.norm(moment, axis=1))) / EI  # 1/m
        allowed = 1.0 / float(np.max(radii[through]))
        if worst > allowed:
            scale = min(scale, allowed / worst)
    return upper * scale if n else upper


def sobol_tensions(n_wires: int, samples: int, seed: int, max_tensions: NDArray[np.float64]) -> NDArray[np.float64]:
    """``samples`` points of a scrambled Sobol sequence (seed ``seed``) in ``[0, max]^n``, N.

    The first ``samples`` points of the next power-of-two block: a prefix of the same sequence,
    so that a run with N/2 samples is the first half of a run with N.
    """
    from scipy.stats import qmc

    power = max(samples - 1, 1).bit_length()
    unit = qmc.Sobol(n_wires, scramble=True, seed=seed).random_base2(power)[:samples]
    return unit * max_tensions[None, :]


def _common_batch(model: Model, tensions: NDArray[np.float64]) -> BatchResult:
    """``model.solve_batch`` as the generic :class:`BatchResult` (a model whose own batch
    returns something else is solved by the generic, row-by-row version: same numbers)."""
    result = model.solve_batch(tensions=tensions)
    if isinstance(result, BatchResult):
        return result
    return Model.solve_batch(model, tensions=tensions)


def sample(
    model: Model,
    samples: int,
    seed: int = 0,
    max_tension: ArrayLike | None = None,
    *,
    progress: bool = False,
) -> WorkspaceSamples:
    """Sample the tip workspace of ``model`` over the wire tensions.

    Parameters
    ----------
    model : Model
    samples : int
        Number of Sobol points (>= 8).
    seed : int
        Scrambling seed: the same seed gives the same samples and the same table.
    max_tension : float or array_like (n_wires,), optional
        Upper corner of the tension box, N; default :func:`default_box`: no corner of the box
        folds a wire back on itself (the plausibility gate's check), within the design's
        ``max_tension_n``. Above a design's ``max_tension_n`` is refused (ModelInputError), not
        lowered to it.
    progress : bool
        A progress bar on stderr for the Jacobians.

    Returns
    -------
    WorkspaceSamples

    Raises
    ------
    ModelInputError
        Bad ``samples``, ``seed`` or ``max_tension``.
    """
    from .ik import _upper_bounds

    if not (isinstance(samples, int) and not isinstance(samples, bool) and 8 <= samples <= 10_000_000):
        raise ModelInputError(f"workspace: samples must be an integer in 8..10000000, got {samples!r}")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise ModelInputError(f"workspace: seed must be an integer >= 0, got {seed!r}")
    cat = model.catheter
    upper = default_box(cat) if max_tension is None else _upper_bounds(cat, max_tension)
    start = time.perf_counter()
    T = sobol_tensions(cat.wire_count, samples, seed, upper)
    result = _common_batch(model, T)
    converged = np.asarray(result.converged, dtype=bool).copy()
    reasons = list(result.reasons)
    positions = np.where(converged[:, None], result.tip_positions, np.nan)
    rotations = np.asarray(result.tip_rotations)
    tangents = np.where(converged[:, None], rotations[:, :, 2], np.nan)
    from ..design.geometry import bend_from_rotation

    theta, beta = bend_from_rotation(np.nan_to_num(rotations, nan=0.0))
    theta, beta = np.where(converged, theta, np.nan), np.where(converged, beta, np.nan)
    rank = 2 if len(cat.sections) == 1 else 3
    measure = np.full(samples, np.nan)
    jacobians = np.full((samples, 3, cat.wire_count), np.nan)
    from tqdm import tqdm

    for b in tqdm(np.flatnonzero(converged), desc="jacobians", unit="sample", leave=False,
                  disable=None if progress else True):
        try:
            J = model.jacobian(Actuation(tensions=T[b]), "tensions")
        except ConvergenceError as exc:  # the batch row converged but its derivative's solves did not
            converged[b] = False
            reasons[b] = f"Jacobian: {' '.join(str(exc).split())}"
            continue
        jacobians[b] = J[:3]
        sv = np.linalg.svd(J[:3], compute_uv=False)
        measure[b] = float(np.prod(sv[:rank]))
    for arr in (positions, tangents):
        arr[~converged] = np.nan
    return WorkspaceSamples(
        model=model.name, design=cat.name, seed=seed, max_tensions=upper, tensions=T,
        tip_positions=positions, tip_tangents=tangents, tip_bending_angles=theta, tip_bending_directions=beta,
        bending_angles=np.where(converged[:, None], result.bending_angles, np.nan),
        bending_directions=np.where(converged[:, None], result.bending_directions, np.nan),
        converged=converged, reasons=tuple(reasons),
        max_strain=np.where(converged, result.max_strain, np.nan), manipulability=measure,
        manipulability_rank=rank, solve_time=time.perf_counter() - start, length=cat.length,
        position_jacobians=jacobians,
    )


# --- reachable size ----------------------------------------------------------------------------
#: Samples per voxel, on average over the convex hull, of the occupancy estimate of the volume.
SAMPLES_PER_VOXEL = 16
#: The volume counts as converged when it changes by less than this between N/2 and N samples.
VOLUME_CONVERGED_CHANGE = 0.05


def _hull_volume(points: NDArray[np.float64]) -> float:
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(points).volume) if len(points) >= 4 else 0.0
    except QhullError:
        return 0.0


def occupancy_volume(points: NDArray[np.float64], samples_per_voxel: float = SAMPLES_PER_VOXEL) -> tuple[float, float]:
    """Volume of the voxels that hold a point, at a voxel edge tied to the sampling density.

    The edge ``h = (samples_per_voxel * V_hull / N)^(1/3)`` gives, on average over the convex
    hull, ``samples_per_voxel`` of the N points per voxel: few enough voxels that nearly every
    one inside the set holds a point, so the count does not follow the sampling (the volume of
    a union of sampled shapes at a fixed resolution grows with every doubling), and an edge that
    shrinks as ``N^(-1/3)``, so the boundary's share (about half a voxel layer) shrinks too.
    Returns (volume, h), in the units of ``points``.
    """
    if len(points) < 5:
        return 0.0, 0.0
    hull = _hull_volume(points)
    if hull <= 0:
        return 0.0, 0.0
    h = (samples_per_voxel * hull / len(points)) ** (1.0 / 3.0)
    cells = np.floor((points - points.min(axis=0)) / h).astype(np.int64)
    # the boundary voxels stick out (an overestimate by about half a voxel layer, which shrinks
    # with h); the convex hull bounds the volume from above
    return min(float(len(np.unique(cells, axis=0)) * h**3), hull), float(h)


def _zonotope_vertices(M: NDArray[np.float64], upper: NDArray[np.float64]) -> NDArray[np.float64]:
    """Vertices of ``{M tau : 0 <= tau <= upper}`` (2D): the hull of the box corners' images."""
    from scipy.spatial import ConvexHull, QhullError

    n = M.shape[1]
    corners = ((np.arange(2**n)[:, None] >> np.arange(n)[None, :]) & 1) * upper[None, :]
    images = corners @ M.T
    try:
        return images[ConvexHull(images).vertices]
    except QhullError:  # a flat image (e.g. wires in one plane): no area
        return np.zeros((0, 2))


def _surface_area(plane: NDArray[np.float64], stretch: NDArray[np.float64], domain: NDArray[np.float64]) -> float:
    """Area of a surface over the convex parameter set with vertices ``domain`` (2D), sampled
    at ``plane`` (k, 2) with area stretch ``|dp/db1 x dp/db2|``: the Delaunay triangles of the
    samples and the domain's vertices (which take the stretch of their nearest sample), each
    triangle's parameter area times the mean stretch at its corners."""
    from scipy.spatial import Delaunay, QhullError, cKDTree

    if len(plane) < 3 or len(domain) < 3:
        return 0.0
    corner_stretch = stretch[cKDTree(plane).query(domain)[1]]
    points = np.vstack([plane, domain])
    values = np.concatenate([stretch, corner_stretch])
    try:
        tri = Delaunay(points)
    except QhullError:
        return 0.0
    Q = points[tri.simplices]
    e1, e2 = Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]
    area_b = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    return float(np.sum(area_b * values[tri.simplices].mean(axis=1)))


def reach_estimate(ws: WorkspaceSamples, catheter) -> dict[str, Any]:
    """The reachable volume (two or more sections) or area (one), its method and resolution,
    and its value from the first half of the samples (see the module docstring); mm units."""
    ok = ws.converged & np.all(np.isfinite(ws.tip_positions), axis=1)
    half = np.zeros_like(ok)
    half[: len(ws) // 2] = True
    tips = ws.tip_positions / MM
    out: dict[str, Any] = {}
    if ws.manipulability_rank == 3:
        full, h = occupancy_volume(tips[ok])
        part, h_half = occupancy_volume(tips[ok & half])
        out.update(reachable_volume_mm3=full, reachable_volume_half_samples_mm3=part,
                   method=f"voxel occupancy of the converged tips: cubes of edge h holding a tip, h set so that "
                   f"{SAMPLES_PER_VOXEL} samples fall in a voxel on average over the convex hull (h shrinks as "
                   "N^(-1/3) with the sample count N)", voxel_mm=h, voxel_half_samples_mm=h_half,
                   convex_hull_volume_mm3=_hull_volume(tips[ok]))
    else:
        from ._ik_engine import bend_per_tension

        M = bend_per_tension(catheter)  # (2, n): the linear beam law's bend vector per tension
        plane = ws.tensions @ M.T
        dp_db = ws.position_jacobians @ np.linalg.pinv(M)[None]  # (B, 3, 2), m per rad
        stretch = np.linalg.norm(np.cross(dp_db[:, :, 0], dp_db[:, :, 1]), axis=1) / MM**2
        good = ok & np.isfinite(stretch)
        domain = _zonotope_vertices(M, ws.max_tensions)
        full = _surface_area(plane[good], stretch[good], domain)
        part = _surface_area(plane[good & half], stretch[good & half], domain)
        out.update(reachable_area_mm2=full, reachable_area_half_samples_mm2=part,
                   method="single section: the tip set is a surface, so its area: over the linear-beam-law bend "
                   "vectors b = M tau (one-to-one with the tip of one section), whose set is the image of the "
                   "tension box (a convex polygon, its corners included), the Delaunay triangles' areas in b "
                   "times the area stretch |dp/db1 x dp/db2| from the Jacobian at their corners",
                   resolution="the samples' Delaunay triangulation in b")
    # the change from the old value (half the samples) to the new, divided by the old
    change = (full - part) / part if part > 0 else None
    out["relative_change_from_half_samples"] = change
    out["estimated_error"] = abs(full - part) if change is not None else None
    out["size_converged"] = change is not None and abs(change) <= VOLUME_CONVERGED_CHANGE
    return out


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def reason_kind(reason: str) -> str:
    """A flag's reason with its numbers replaced by ``#``: one kind for every sample it names
    (``wire # would fold back on itself: curvature # 1/m at s = # mm ...``)."""
    return _NUMBER.sub("#", reason)


def summary(ws: WorkspaceSamples, catheter) -> dict[str, Any]:
    """The contents of ``summary.json`` (edge units in the keys)."""
    ok = ws.converged
    tips = ws.tip_positions[ok] / MM
    reasons: dict[str, int] = {}
    examples: dict[str, str] = {}
    for why, good in zip(ws.reasons, ok, strict=True):
        if not good:
            kind = reason_kind(why)
            reasons[kind] = reasons.get(kind, 0) + 1
            examples.setdefault(kind, why)
    measure = ws.manipulability[ok & np.isfinite(ws.manipulability)] / MM**ws.manipulability_rank
    out: dict[str, Any] = {
        "model": ws.model,
        "design": ws.design,
        "seed": ws.seed,
        "samples": len(ws),
        "converged": int(ok.sum()),
        "flagged": int((~ok).sum()),
        "flagged_reasons": dict(sorted(reasons.items(), key=lambda kv: -kv[1])),
        "flagged_examples": {kind: examples[kind] for kind in sorted(reasons, key=lambda k: -reasons[k])},
        "max_tension_n": ws.max_tensions.tolist(),
        "sampling": "scrambled Sobol sequence (scipy.stats.qmc.Sobol) over [0, max_tension_n] per wire",
    }
    out.update(reach_estimate(ws, catheter))
    out["bounding_box_mm"] = ({"min": tips.min(axis=0).tolist(), "max": tips.max(axis=0).tolist()}
                              if len(tips) else None)
    out["manipulability"] = {
        "column": ws.manipulability_column,
        "definition": f"Yoshikawa: product of the {ws.manipulability_rank} largest singular values of the tip "
                      "position Jacobian w.r.t. the tensions (sqrt(det(J_p J_p^T)) over the tip set's dimension)",
        "unit": f"mm^{ws.manipulability_rank}/N^{ws.manipulability_rank}",
        "min": float(measure.min()) if measure.size else None,
        "median": float(np.median(measure)) if measure.size else None,
        "max": float(measure.max()) if measure.size else None,
    }
    out["solve_time_s"] = ws.solve_time
    return out
