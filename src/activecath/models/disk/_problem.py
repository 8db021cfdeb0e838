"""The disk model's global problem in the shared strategy's terms (:class:`.._strategy.Problem`).

Guess vector ``g``: ``[zeta (3), tau (n_w), q (n_w x 3), y_gaps (n_gaps x 6), has_guess]`` —
the total moment of a cut about the base origin, every puller tension, every unguided wire's
end-hole position, each gap's local solution (backbone n, m at the gap start, disk frame) and
whether those are usable first guesses. The Newton unknowns for a set of taut held wires are
``(zeta, tau of those wires, q of the unguided wires)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...design.catheter import Catheter
from ...design.geometry import arc_poses
from .._strategy import Problem
from ._march import MarchLayout, TangentColumns, march

__all__ = ["DiskConstants", "DiskProblem", "March"]


@dataclass(frozen=True, slots=True, kw_only=True)
class DiskConstants:
    """The disk model's constants that a solve reads (built once by the model, read only):
    the layout of disks, gaps and wires, stiffnesses, scales and the solver settings."""

    catheter: Catheter
    gap_len: NDArray[np.float64]  # m, per gap
    disk_t: NDArray[np.float64]  # m, disk thicknesses
    coarse_steps: NDArray[np.int64]  # RK4 steps per gap at level 0
    max_level: int
    offsets: NDArray[np.float64]  # (n_w, 3) routing offsets, m
    end_disk: NDArray[np.int64]  # the disk each wire ends on
    guided: NDArray[np.bool_]
    free: NDArray[np.float64]  # free length of an unguided wire, m
    kse: NDArray[np.float64]  # shear, shear, axial stiffness (N)
    kbt: NDArray[np.float64]  # bending, bending, torsional stiffness (N m^2)
    inv_ea: NDArray[np.float64]  # 1/EA of each wire, 1/N
    series: NDArray[np.float64]  # series compliance at the puller, m/N
    straight: NDArray[np.float64]  # straight wire lengths inside, m
    lever: float  # catheter length: scales the moment residual to a force, m
    pull_scale: NDArray[np.float64]  # N/m
    hole_scale: NDArray[np.float64]  # N/m, unguided wire end-hole residual scale
    straight_holes: NDArray[np.float64]  # (n_w, 3) end holes of the straight catheter
    tolerance: float
    max_iterations: int
    local_max_iterations: int

    def steps_at(self, level: int) -> NDArray[np.int64]:
        """RK4 steps of every gap at resolution ``level`` (1 = nominal)."""
        return self.coarse_steps * (2**level)


def arc_tip(c: DiskConstants, tensions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Tip of the linear-beam constant-curvature shape for these tensions (a first guess
    of the lever of the tip force): section bend = L_flex sum(tau r dir) / EI."""
    cat = c.catheter
    p, R = np.zeros(3), np.eye(3)
    moments = tensions[:, None] * c.offsets[:, :2]
    for k, sec in enumerate(cat.sections):
        through = cat.wire_sections >= k
        b = moments[through].sum(axis=0) * cat.flexible_lengths[k] / cat.backbone.bending_stiffness
        theta = float(np.hypot(b[0], b[1]))
        beta = float(np.arctan2(b[1], b[0]))
        pl, Rl = arc_poses(theta / sec.length, beta, np.array([sec.length]))
        p = p + R @ pl[0]
        R = R @ Rl[0]
    return p


def cc_tension_guess(catheter: Catheter, held, pulls, tensions) -> NDArray[np.float64]:
    """Tensions of the constant-curvature model for the same control (a first guess)."""
    from ..constant_curvature import ConstantCurvatureModel

    cc = ConstantCurvatureModel(catheter)  # arc routing: closed form, fast
    res = cc.solve_batch(displacements=np.where(held, pulls, np.nan)[None],
                         tensions=np.where(held, np.nan, tensions)[None])
    t = np.asarray(res.tensions[0], dtype=float)
    return np.where(np.isfinite(t), t, 0.0)


@dataclass(slots=True)
class March:
    """One march over the disks: what the model keeps of an evaluation."""

    x: NDArray[np.float64]
    taut: NDArray[np.bool_]
    scale: float
    ok: bool
    local_res: float
    local_it: int
    p_disk: NDArray[np.float64]
    R_disk: NDArray[np.float64]
    path: NDArray[np.float64]
    TL: NDArray[np.float64]
    tau: NDArray[np.float64]
    q: NDArray[np.float64]
    tau_gap: NDArray[np.float64]
    tau_end: NDArray[np.float64]
    y_gaps: NDArray[np.float64]
    dy_gaps: NDArray[np.float64]


class DiskProblem(Problem):
    #: the march carries the tangents anyway (they predict the local first guesses)
    free_jacobian = True

    def __init__(self, constants: DiskConstants, force, moment, tau_fixed, pulls, held, sm, level: int) -> None:
        self.c = model = constants
        self.force = np.asarray(force, dtype=float)
        self.moment = np.asarray(moment, dtype=float)
        self.tau_fixed = tau_fixed
        self.pulls = pulls
        self.held = held
        self.sm = sm
        self.level = level
        self.max_level = model.max_level
        self.tolerance = model.tolerance
        self._march_layout = MarchLayout(model.gap_len, model.disk_t, model.offsets, model.end_disk, model.guided,
                                         model.free, model.kse, model.kbt, float(model.lever))
        self.max_iterations = model.max_iterations
        self.pull_scale = model.pull_scale
        self.gap_steps = model.steps_at(level)
        self._anchor: March | None = None
        nw, ng = model.catheter.wire_count, len(model.gap_len)
        self._n = (nw, ng)
        self._unguided = np.flatnonzero(~model.guided)

    # --- levels ---------------------------------------------------------------------------------
    def at_level(self, level: int) -> DiskProblem:
        if level == self.level:
            return self
        return DiskProblem(self.c, self.force, self.moment, self.tau_fixed, self.pulls, self.held,
                           self.sm, level)

    def cost(self, want_jacobian: bool, unknowns: int) -> float:
        ratio = float(self.gap_steps.sum()) / float(self.c.steps_at(1).sum())
        return ratio

    # --- vectors ----------------------------------------------------------------------------------
    def _split(self, g):
        nw, ng = self._n
        zeta = g[:3]
        tau = g[3:3 + nw]
        q = g[3 + nw:3 + 4 * nw].reshape(nw, 3)
        y = g[3 + 4 * nw:3 + 4 * nw + 6 * ng].reshape(ng, 6)
        return zeta, tau, q, y, bool(g[-1] > 0.5)

    def make_guess(self, zeta, tau, q, y_gaps, has_guess: bool) -> NDArray[np.float64]:
        return np.concatenate([zeta, tau, np.asarray(q, float).ravel(), np.asarray(y_gaps, float).ravel(),
                               [1.0 if has_guess else 0.0]])

    def cold_guess(self, scale: float) -> NDArray[np.float64]:
        m = self.c
        F, M = self.force * scale, self.moment * scale
        tau_fixed, pulls = self.tau_fixed * scale, self.pulls * scale
        tau = tau_fixed.copy()
        if np.any(self.held):
            tau[self.held] = cc_tension_guess(m.catheter, self.held, pulls, tau_fixed)[self.held]
        tip = arc_tip(m, tau) if np.any(F != 0.0) else np.array([0.0, 0.0, m.catheter.length])
        zeta = M + np.cross(tip, F)
        return self.make_guess(zeta, tau, m.straight_holes, np.zeros((len(m.gap_len), 6)), False)

    def pack(self, g, taut):
        zeta, tau, q, _, _ = self._split(g)
        return np.concatenate([zeta, tau[taut], q[self._unguided].ravel()])

    def unpack(self, x, taut, g, aux):
        zeta, tau, q, y, has = self._split(g)
        kp = int(np.count_nonzero(taut))
        z, tau_sel, q_new = x[:3], x[3:3 + kp], q.copy()
        for u, i in enumerate(self._unguided):
            q_new[i] = x[3 + kp + 3 * u:6 + kp + 3 * u]
        tau = tau.copy()
        tau[taut] = tau_sel
        tau[self.held & ~taut] = 0.0
        y_new = aux.y_gaps if aux is not None else y
        return self.make_guess(z, tau, q_new, y_new, aux is not None or has)

    def set_tensions(self, g, wires, values):
        out = g.copy()
        nw, _ = self._n
        out[3:3 + nw][wires] = values[wires]
        return out

    def tensions(self, g, taut, scale):
        _, tau_g, _, _, _ = self._split(g)
        tau = self.tau_fixed * scale
        tau = np.where(self.held, 0.0, tau)
        tau[taut] = tau_g[taut]
        return tau

    # --- physics ------------------------------------------------------------------------------------
    def begin(self, g) -> None:
        """A new Newton solve starts: forget the last accepted march."""
        self._anchor = None

    def accept(self, aux: March) -> None:
        self._anchor = aux

    def evaluate(self, x, g, taut, scale, want_jacobian):
        m = self.c
        nw = m.catheter.wire_count
        zeta_g, tau_g, q_g, y_g, has = self._split(g)
        active = np.flatnonzero(taut)
        unguided = self._unguided
        kp, ku = len(active), len(unguided)
        ncol = 3 + kp + 3 * ku
        tau = np.where(self.held, 0.0, self.tau_fixed * scale)
        tau[active] = x[3:3 + kp]
        q = q_g.copy()
        for u, i in enumerate(unguided):
            q[i] = x[3 + kp + 3 * u:6 + kp + 3 * u]
        # first guesses of the local solves: the last accepted march's solutions moved by its
        # tangents (first order in the step), else the guess's own
        anchor = self._anchor
        if (anchor is not None and anchor.dy_gaps.shape[2] >= len(x) and anchor.scale == scale
                and np.array_equal(anchor.taut, taut)):
            y_gaps = anchor.y_gaps + anchor.dy_gaps[:, :, :len(x)] @ (x - anchor.x)
            has_guess = True
        elif anchor is not None:
            y_gaps, has_guess = anchor.y_gaps.copy(), True
        else:
            y_gaps, has_guess = y_g.copy(), has
        y_gaps = np.ascontiguousarray(y_gaps)
        # tangents always (also without the Jacobian): they predict the next trial's local guesses
        col_tau = np.full(nw, -1, dtype=np.int64)
        col_q = np.full(nw, -1, dtype=np.int64)
        col_tau[active] = 3 + np.arange(kp)
        col_q[unguided] = 3 + kp + 3 * np.arange(ku)
        out = march(
            x[:3].copy(), self.force * scale, tau, q, self.gap_steps, self.sm, self._march_layout,
            TangentColumns(col_tau, col_q, -1, ncol), y_gaps, has_guess, 0.1 * self.tolerance,
            m.local_max_iterations,
        )
        (ok, local_res, local_it, p_disk, R_disk, dp_tip, h_end, dh_end, path, dpath, TL, dTL,
         tau_gap, tau_end, dy_gaps) = out
        p_tip = p_disk[-1]
        F = self.force * scale
        r = np.empty(ncol)
        r[:3] = (x[:3] - self.moment * scale - np.cross(p_tip, F)) / m.lever
        ks = self.pull_scale[active]
        stretch = TL * m.inv_ea + m.series * tau  # series compliance at the puller's tension
        r[3:3 + kp] = ks * (m.straight[active] - path[active] + stretch[active] - self.pulls[active] * scale)
        kh = m.hole_scale[unguided]
        for u, i in enumerate(unguided):
            r[3 + kp + 3 * u:6 + kp + 3 * u] = kh[u] * (q[i] - h_end[i])
        if not ok or not local_res <= self.tolerance:
            r[:] = np.nan  # a gap's local solve failed: this point is not evaluable
        J = None
        if want_jacobian:
            J = np.zeros((ncol, ncol))
            Fx = np.array([[0.0, -F[2], F[1]], [F[2], 0.0, -F[0]], [-F[1], F[0], 0.0]])
            J[:3] = Fx @ dp_tip
            J[:3, :3] += np.eye(3)
            J[:3] /= m.lever
            J[3:3 + kp] = ks[:, None] * (-dpath[active] + dTL[active] * m.inv_ea[active, None])
            J[3 + np.arange(kp), 3 + np.arange(kp)] += ks * m.series[active]
            for u, i in enumerate(unguided):
                rows = slice(3 + kp + 3 * u, 6 + kp + 3 * u)
                J[rows] = -kh[u] * dh_end[i]
                J[rows, 3 + kp + 3 * u:6 + kp + 3 * u] += kh[u] * np.eye(3)
        aux = March(x=x.copy(), taut=taut.copy(), scale=scale, ok=bool(ok), local_res=float(local_res),
                    local_it=int(local_it), p_disk=p_disk, R_disk=R_disk, path=path, TL=TL, tau=tau, q=q,
                    tau_gap=tau_gap, tau_end=tau_end, y_gaps=y_gaps.copy(), dy_gaps=dy_gaps)
        return r, J, aux

    def pull_miss(self, aux: Any, g, scale):
        m = self.c
        achieved = m.straight - aux.path + aux.TL * m.inv_ea + m.series * aux.tau
        return np.where(self.held, self.pulls * scale - achieved, 0.0)

    def tip_pose(self, aux):
        return aux.p_disk[-1].copy(), aux.R_disk[-1].copy()
