"""A catheter drawn in a viser scene from a :class:`~activecath.Shape`, and redrawn from the next.

Scene tree (``prefix`` is ``/catheter`` for the live shape, ``/ghosts/<model>`` for overlays)::

    <prefix>/backbone            tube of the backbone's outer diameter along Shape.positions
    <prefix>/base_plate          the fixed first disk, with a hole per wire
    <prefix>/disks/disk_<j>      disk j (1-based after the base plate), posed at
                                 Shape.disk_positions[j], Shape.disk_rotations[j]
    <prefix>/wires/wire_<i>      wire i (1-based) along Shape.wire_paths[i - 1], coloured by tension
    <prefix>/tip                 the tip frame (axes), posed at Shape.tip

The scene's unit is the millimetre (:data:`SCENE_UNIT`): a 25 mm catheter is 25 units long and
the grid cells are 1 mm. Disk meshes are built once and only moved; the backbone and the wires
are re-meshed on each update (same faces, new vertices), inside one ``atomic`` block so a
browser never sees half an update.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..design.catheter import Catheter
from ..design.units import MM
from ..models.base import Shape
from . import meshes

__all__ = ["GHOST_COLORS", "SCENE_UNIT", "CatheterScene", "SceneStyle", "tension_colors", "wxyz_from_matrix"]

#: Length of one scene unit in metres: the scene is drawn in millimetres.
SCENE_UNIT = MM

#: Drawn wire diameter when the design gives none, m.
DEFAULT_WIRE_DIAMETER = 0.2 * MM
#: Wire holes are drawn this much wider than the wire (the design files give no hole size).
HOLE_CLEARANCE = 1.5
#: Thinnest disk drawn, m (a design may model disks of zero thickness).
MIN_DRAWN_THICKNESS = 0.05 * MM

SLACK_COLOR = (150, 150, 150)

#: Ghost colour of each model in the all-models overlay.
GHOST_COLORS: dict[str, tuple[int, int, int]] = {
    "constant_curvature": (255, 150, 30),
    "cosserat": (40, 120, 255),
    "disk": (40, 180, 80),
    "large_deflection": (170, 60, 220),
    "multibody": (230, 40, 60),
}


def wxyz_from_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Scalar-first unit quaternion(s) of rotation matrices, shape (..., 4)."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_quat()
    return np.roll(xyzw, 1, axis=-1)


def tension_colors(tensions: NDArray[np.float64], slack: NDArray[np.bool_], full_scale: float
                   ) -> NDArray[np.uint8]:
    """RGB per wire: slack grey, taut from the colour map's cold end (0 N) to hot (``full_scale``)."""
    from matplotlib import colormaps

    frac = np.clip(np.asarray(tensions, dtype=np.float64) / max(full_scale, 1e-12), 0.0, 1.0)
    rgb = (np.asarray(colormaps["plasma"](0.1 + 0.8 * frac))[:, :3] * 255).astype(np.uint8)
    rgb[np.asarray(slack, dtype=bool)] = SLACK_COLOR
    return rgb


@dataclass(frozen=True, slots=True, kw_only=True)
class SceneStyle:
    """How one catheter is drawn.

    ``color`` None = the natural colours (grey backbone, steel disks, wires by tension); a colour
    draws every part in it (a ghost of another model). ``opacity`` None = opaque. Ghosts leave out
    the disks (``disks=False``: solid disks of models that agree fight for the same pixels) and
    draw the backbone thicker (``backbone_scale``) so that each model's curve stands out.
    """

    color: tuple[int, int, int] | None = None
    opacity: float | None = None
    tip_frame: bool = True
    disks: bool = True
    backbone_scale: float = 1.0
    tension_full_scale: float = 10.0


class CatheterScene:
    """Scene nodes of one catheter, created on the first :meth:`draw` and moved by the next ones.

    Parameters
    ----------
    server : viser.ViserServer
        The server whose scene gets the nodes.
    catheter : Catheter
    prefix : str
        Root of this catheter's nodes.
    style : SceneStyle
    """

    def __init__(self, server, catheter: Catheter, prefix: str = "/catheter", style: SceneStyle | None = None):
        self.server = server
        self.scene = server.scene
        self.catheter = catheter
        self.prefix = prefix.rstrip("/")
        self.style = style or SceneStyle()
        self.shape: Shape | None = None
        self.handles: dict[str, object] = {}
        self._disk_meshes = disk_meshes(catheter)
        self._ring_counts: dict[str, int] = {}

    # --- names ----------------------------------------------------------------------------
    def disk_name(self, j: int) -> str:
        """Node name of disk ``j`` (0 = the base plate)."""
        return f"{self.prefix}/base_plate" if j == 0 else f"{self.prefix}/disks/disk_{j}"

    def wire_name(self, i: int) -> str:
        """Node name of wire ``i`` (0-based index, 1-based name)."""
        return f"{self.prefix}/wires/wire_{i + 1}"

    @property
    def backbone_name(self) -> str:
        return f"{self.prefix}/backbone"

    @property
    def tip_name(self) -> str:
        return f"{self.prefix}/tip"

    # --- drawing --------------------------------------------------------------------------
    def draw(self, shape: Shape) -> None:
        """Show ``shape``: create the nodes the first time, move and re-mesh them afterwards."""
        k = 1.0 / SCENE_UNIT
        style = self.style
        backbone = meshes.tube_vertices(shape.positions * k,
                                        self.catheter.backbone.outer_radius * k * style.backbone_scale,
                                        frames=shape.rotations)
        wire_r = [0.5 * (w.diameter or DEFAULT_WIRE_DIAMETER) * k for w in self.catheter.wires]
        wires = [meshes.tube_vertices(p * k, r) for p, r in zip(shape.wire_paths, wire_r, strict=True)]
        if style.color is None:
            colors = tension_colors(shape.wire_tensions, shape.wire_slack, style.tension_full_scale)
        else:
            colors = np.tile(np.array(style.color, dtype=np.uint8), (len(wires), 1))
        disk_wxyz = wxyz_from_matrix(shape.disk_rotations)
        tip_wxyz = wxyz_from_matrix(shape.tip_rotation)
        with self.server.atomic():
            self._set_tube(self.backbone_name, backbone, len(shape.positions),
                           style.color or (110, 110, 120))
            for i, (verts, color) in enumerate(zip(wires, colors, strict=True)):
                self._set_tube(self.wire_name(i), verts, len(shape.wire_paths[i]), tuple(int(c) for c in color))
            for j, (pos, q) in enumerate(zip(shape.disk_positions * k, disk_wxyz, strict=True)):
                if style.disks:
                    self._set_disk(j, pos, q)
            if style.tip_frame:
                length = 0.5 * self.catheter.sections[-1].disk_diameter * k * 1.6
                handle = self.handles.get(self.tip_name)
                if handle is None:
                    handle = self.handles[self.tip_name] = self.scene.add_frame(
                        self.tip_name, axes_length=length, axes_radius=0.04 * length)
                handle.position = shape.tip_position * k
                handle.wxyz = tip_wxyz
        self.shape = shape

    def _set_tube(self, name: str, vertices: NDArray[np.float32], rings: int, color) -> None:
        handle = self.handles.get(name)
        if handle is None or self._ring_counts.get(name) != rings:
            if handle is not None:
                handle.remove()
            self.handles[name] = self.scene.add_mesh_simple(
                name, vertices, meshes.tube_faces(rings), color=color, opacity=self.style.opacity,
                flat_shading=False)
            self._ring_counts[name] = rings
            return
        handle.vertices = vertices
        if tuple(handle.color) != tuple(color):
            handle.color = color

    def _set_disk(self, j: int, position, wxyz) -> None:
        name = self.disk_name(j)
        handle = self.handles.get(name)
        if handle is None:
            mesh = self._disk_meshes[j]
            color = self.style.color or ((90, 100, 115) if j == 0 else (175, 185, 200))
            handle = self.handles[name] = self.scene.add_mesh_simple(
                name, mesh.vertices / SCENE_UNIT, mesh.faces, color=color, opacity=self.style.opacity,
                flat_shading=True)
        handle.position = position
        handle.wxyz = wxyz

    def set_visible(self, visible: bool) -> None:
        for handle in self.handles.values():
            handle.visible = visible

    def remove(self) -> None:
        """Take every node of this catheter out of the scene."""
        for handle in self.handles.values():
            handle.remove()
        self.handles.clear()
        self._ring_counts.clear()
        self.shape = None


def disk_meshes(catheter: Catheter) -> list:
    """One trimesh per disk (base plate first) in its own frame, metres, with its wire holes.

    Disk ``j`` has a hole for every wire that passes through it or ends in it (wires of its
    section or a later one), at the wire's routing offset, and a bore for the backbone.
    """
    spans = catheter.disk_spans
    sections = catheter.disk_sections
    offsets = catheter.wire_offsets[:, :2]
    hole = HOLE_CLEARANCE * max((w.diameter or DEFAULT_WIRE_DIAMETER) for w in catheter.wires)
    out = []
    for j, (lower, upper) in enumerate(spans):
        sec = catheter.sections[int(sections[j])]
        passing = catheter.wire_sections >= sections[j]
        out.append(meshes.disk_mesh(sec.disk_diameter, max(upper - lower, MIN_DRAWN_THICKNESS),
                                    offsets[passing], hole, catheter.backbone.outer_diameter))
    return out
