"""The figure and the animation of a navigation run (matplotlib on Agg, Pillow for the GIF).

Both are drawn in the path's principal plane: the two directions along which the centreline
(from a little before the ostium to past the target) spreads most (the first two principal axes
of its points), so that a coronary's main bends show as bends; the figure adds the side view
(first and third axes). The lumen is drawn as its outline in
that plane (centreline +- the local radius, normal to the projected tangent), the guiding
catheter before the ostium likewise (lighter, its whole length: the catheter's proximal part lies
in it), the catheter as its backbone and the true outline of every disk (its rim circles,
projected). The plots beside it each have their own axis: wall force, push at the hub, the wall
contacts along the path over the insertion, penetration, tip offset, tensions (one colour per
wire).
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ...design.units import MM
from ..figures import figure_png as _png
from ._navigation_run import disk_rim_points

__all__ = ["animation_gif", "figure_png", "wire_colours"]

GUIDE_SHOWN = 6 * MM  #: how much of the guide the figures show before the ostium


class _Plane:
    """Projection onto two principal axes of the path, mm (``axes`` 0, 1: the principal plane;
    0, 2: the side view)."""

    def __init__(self, result, axes: tuple[int, int] = (0, 1)) -> None:
        path = result.path
        # From a little before the ostium (the guide is a straight line) to past the target.
        lo = max(path.start, -GUIDE_SHOWN)
        hi = min(path.end, max(result.target_s, float(np.max(result.tip_s))) + 2 * MM)
        self.S = np.linspace(lo, hi, 600)
        pts = path.position(self.S)
        self.origin = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - self.origin, full_matrices=False)
        self.axes = vt[list(axes)]  # rows: the two drawn directions
        self.names = tuple(("first", "second", "third")[a] for a in axes)
        self.centre = self.project(pts)
        t2 = np.gradient(self.centre, axis=0)
        t2 /= np.maximum(np.linalg.norm(t2, axis=1, keepdims=True), 1e-12)
        normal = np.c_[-t2[:, 1], t2[:, 0]]
        r = path.radius(self.S)[:, None] / MM
        self.walls = (self.centre + r * normal, self.centre - r * normal)
        self.target = self.project(path.position(np.array([result.target_s])))[0]
        self.ostium = self.project(path.ostium[None, :])[0]
        # The guide, its whole length (straight: two ends suffice), drawn apart from the vessel.
        g = np.array([path.start, 0.0])
        gc = self.project(path.position(g))
        gt = (gc[1] - gc[0]) / max(float(np.linalg.norm(gc[1] - gc[0])), 1e-12)
        gn = np.array([-gt[1], gt[0]]) * path.ostium_radius / MM
        self.guide = (gc + gn, gc - gn)

    def project(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return (np.asarray(points) - self.origin) @ self.axes.T / MM

    def draw_vessel(self, ax) -> None:
        for j, wall in enumerate(self.guide):
            ax.plot(wall[:, 0], wall[:, 1], color="0.7", lw=1.0, label="guide" if j == 0 else None)
        for wall in self.walls:
            ax.plot(wall[:, 0], wall[:, 1], color="0.35", lw=1.0)
        ax.plot(self.centre[:, 0], self.centre[:, 1], color="0.55", lw=0.8, ls="--", label="centreline")
        ax.plot(*self.ostium, marker="|", color="0.2", ms=12, mew=1.5, ls="none", label="ostium")
        ax.plot(*self.target, marker="*", color="crimson", ms=11, ls="none", label="target")
        ax.set_aspect("equal")
        corners = np.concatenate([*self.walls, *self.guide])
        pad = 0.06 * float(np.ptp(corners, axis=0).max())
        ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
        ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
        ax.set_xlabel(f"mm along the path's {self.names[0]} principal axis")
        ax.set_ylabel(f"mm, {self.names[1]} axis")

SNAPSHOTS = 6  #: catheter snapshots in the figure (the last step included)


def _catheter_lines(result, k: int, plane: _Plane) -> tuple[NDArray, list[NDArray]]:
    shape = result.shapes[k]
    backbone = plane.project(result.to_vessel(k, shape.positions))
    rims = result.to_vessel(k, disk_rim_points(result.catheter, shape)).reshape(-1, 2, 32, 3)
    outlines = []
    for disk in rims:  # the projected outline of a disk: the convex hull of its two rim circles
        pts = plane.project(disk.reshape(-1, 3))
        outlines.append(_hull(pts))
    return backbone, outlines


def _hull(points: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial import ConvexHull

    try:
        idx = ConvexHull(points).vertices
    except Exception:  # noqa: BLE001 (a disk seen edge-on: its outline is a segment)
        return points
    return points[np.r_[idx, idx[:1]]]


def wire_colours(n: int) -> list[tuple[float, float, float, float]]:
    """``n`` distinct colours, one per wire: ``tab10``'s up to ten wires, else ``n`` evenly spaced
    hues of ``turbo`` (never a colour twice, nor a light copy of another's hue)."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["turbo"](x) for x in np.linspace(0.03, 0.97, n)]


def _snapshot_steps(n: int, count: int, first: int = 0) -> list[int]:
    return sorted(set(np.linspace(first, n - 1, min(count, n - first)).round().astype(int).tolist()))


def figure_png(result) -> bytes:
    """``navigation.png``: vessel, path and catheter snapshots; wall force, penetration, tensions."""
    from matplotlib import colormaps


    fig = Figure(figsize=(13.0, 11.0))
    outer = fig.add_gridspec(1, 2, width_ratios=(1.45, 1.0), wspace=0.15, left=0.06, right=0.98, top=0.93,
                             bottom=0.08)
    left = outer[0].subgridspec(2, 1, hspace=0.3)
    right = outer[1].subgridspec(6, 1, hspace=0.75)
    # Snapshots from the step where the tip enters the vessel (before it, all is straight guide).
    inside = np.flatnonzero(result.tip_s > 1 * MM)
    steps = _snapshot_steps(result.steps, SNAPSHOTS, int(inside[0]) if inside.size else 0)
    cmap = colormaps["viridis"]
    for row, axes in enumerate(((0, 1), (0, 2))):
        plane = _Plane(result, axes)
        ax = fig.add_subplot(left[row])
        plane.draw_vessel(ax)
        for j, k in enumerate(steps):
            color = cmap(0.1 + 0.8 * j / max(len(steps) - 1, 1))
            backbone, outlines = _catheter_lines(result, k, plane)
            ax.plot(backbone[:, 0], backbone[:, 1], color=color, lw=1.6,
                    label=f"{result.insertion[k] / MM:.1f} mm")
            for outline in outlines:
                ax.plot(outline[:, 0], outline[:, 1], color=color, lw=0.7)
        if row == 0:
            verdict = "reached" if result.reached else "NOT reached"
            ax.set_title(f"{result.catheter.name} in {result.vessel.name}: target {result.target!r} {verdict}",
                         fontsize=10)
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=5,
                      title="catheter at insertion depth", title_fontsize=7)
        else:
            ax.set_title("side view", fontsize=9)
    depth = result.insertion / MM
    a1 = fig.add_subplot(right[0])
    a1.plot(depth, result.wall_force, color="tab:red")
    a1.set_ylabel("wall force (N)", fontsize=8)
    a1.set_title("sum of the wall's normal forces on the catheter", fontsize=9)
    a2 = fig.add_subplot(right[1], sharex=a1)
    a2.plot(depth, result.insertion_force, color="tab:brown")
    a2.axhline(0.0, color="0.6", lw=0.6)
    a2.set_ylabel("push (N)", fontsize=8)
    a2.set_title(f"push at the hub while sliding (friction {result.options.friction:g})", fontsize=9)
    a3 = fig.add_subplot(right[2], sharex=a1)
    xs = np.concatenate([np.full(len(s), d) for s, d in zip(result.contact_s, depth, strict=True)])
    ys = np.concatenate([np.asarray(s) / MM for s in result.contact_s])
    cs = np.concatenate(result.contact_force)
    if xs.size:
        dots = a3.scatter(xs, ys, c=cs, s=6, cmap="magma_r", vmin=0.0)
        fig.colorbar(dots, ax=a3, pad=0.01).set_label("N", fontsize=7)
    a3.axhline(0.0, color="0.6", lw=0.6)
    a3.set_ylabel("along path (mm)", fontsize=8)
    a3.set_title("wall contacts: where along the path (0 = ostium) and how hard", fontsize=9)
    a4 = fig.add_subplot(right[3], sharex=a1)
    a4.plot(depth, result.penetration / MM, color="tab:purple")
    a4.set_ylabel("penetration (mm)", fontsize=8)
    a4.set_title("disk rims / backbone past the true lumen", fontsize=9)
    a5 = fig.add_subplot(right[4], sharex=a1)
    a5.plot(depth, result.tip_offset / MM, color="tab:blue")
    a5.set_ylabel("tip offset (mm)", fontsize=8)
    a5.set_title("tip off the centreline", fontsize=9)
    a6 = fig.add_subplot(right[5], sharex=a1)
    colors = wire_colours(result.tensions.shape[1])
    for i in range(result.tensions.shape[1]):
        if np.any(result.tensions[:, i] > 0):
            a6.plot(depth, result.tensions[:, i], lw=1.0, color=colors[i], label=f"wire {i + 1}")
    a6.set_ylabel("tension (N)", fontsize=8)
    a6.set_xlabel("insertion depth (mm)")
    if a6.get_legend_handles_labels()[0]:
        a6.legend(fontsize=6, ncol=4)
    for ax in (a1, a2, a3, a4, a5, a6):
        ax.tick_params(labelsize=7)
    return _png(fig)


def animation_gif(result, max_frames: int) -> bytes:
    """``navigation.gif``: one frame per step (at most ``max_frames``), 10 frames a second."""
    from PIL import Image

    plane = _Plane(result)
    fig = Figure(figsize=(6.4, 4.8), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    plane.draw_vessel(ax)
    (backbone_line,) = ax.plot([], [], color="tab:blue", lw=1.8)
    n_disks = len(result.shapes[0].disk_positions)
    disk_lines = [ax.plot([], [], color="tab:blue", lw=0.8)[0] for _ in range(n_disks)]
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace")
    fig.tight_layout()
    frames = []
    steps = _snapshot_steps(result.steps, max_frames)
    for k in steps:
        backbone, outlines = _catheter_lines(result, k, plane)
        backbone_line.set_data(backbone[:, 0], backbone[:, 1])
        for line, outline in zip(disk_lines, outlines, strict=True):
            line.set_data(outline[:, 0], outline[:, 1])
        label.set_text(f"insertion {result.insertion[k] / MM:5.2f} mm\nwall force {result.wall_force[k]:.3f} N")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[:, :, :3]).convert("P", palette=Image.Palette.ADAPTIVE, colors=64))
    buffer = io.BytesIO()
    hold = [100] * (len(frames) - 1) + [1500]  # ms; the last frame stays a moment
    frames[0].save(buffer, format="GIF", save_all=True, append_images=frames[1:], duration=hold, loop=0)
    return buffer.getvalue()

