"""The interactive viewer: a viser server that solves on every slider move and redraws.

One :class:`CatheterViewer` owns a :class:`viser.ViserServer`, the live catheter
(:class:`~.scene.CatheterScene` under ``/catheter``), optional ghosts of the other models
(``/ghosts/<model>``), a workspace point cloud (``/workspace``), a vessel lumen (``/vessel``) and
the controls. Every control change runs :meth:`CatheterViewer.update`: read the controls, solve
(warm-started from the last good shape of the same model), draw. A solve that fails — not
converged, an actuation the model refuses, or any error at all — leaves the scene as it was and
says why in the panel; the server keeps running.

Controls are added in the pattern of viser's URDF example (a slider per joint, visibility
toggles, reset): one slider per wire in tension (N) or pull (mm) mode, tip force and moment
sliders for the models that take them, a model selector, an all-models overlay and reset.
With ``replay`` (an ``activecath navigate`` folder) the viewer instead steps through a navigation
in its vessel (:mod:`.replay`).
"""

from __future__ import annotations

import contextlib
import io
import sys
import threading
import time
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..design.catheter import Catheter
from ..design.fileio import write_bytes_atomic
from ..design.files import load_design
from ..design.units import DEG, MM, NMM
from ..models import available_models, get_model, model_names
from ..models.base import Actuation, ConvergenceError, Model, Shape
from . import export, overlays
from .controls import control_ranges, readout_markdown, tension_step
from .scene import GHOST_COLORS, SCENE_UNIT, CatheterScene, SceneStyle

__all__ = ["CatheterViewer", "ik_module"]

TENSION, PULL = "tension (N)", "pull (mm)"


def ik_module():
    """:mod:`activecath.kinematics.ik` (None where it cannot be imported)."""
    try:
        from ..kinematics import ik
    except ImportError:
        return None
    return ik if hasattr(ik, "solve") else None


def _solve_quietly(model: Model, actuation: Actuation, guess: Shape | None) -> tuple[Shape | None, str]:
    """(shape, '') for a converged solve, (None, reason) otherwise; never raises."""
    try:
        shape = model.solve(actuation, initial_guess=guess, on_failure="flag")
    except ConvergenceError as exc:
        return None, " ".join(str(exc).split())
    except ValueError as exc:  # ModelInputError and friends: the message names the field
        return None, " ".join(str(exc).split())
    except Exception as exc:  # noqa: BLE001 (the server must survive whatever a model does)
        return None, f"model {model.name!r}: unexpected {type(exc).__name__} during the solve"
    if not shape.info.converged:
        return None, shape.info.message or "not converged"
    return shape, ""


class CatheterViewer:
    """A browser viewer of one catheter design.

    Parameters
    ----------
    design : str, path or Catheter
        Built-in name, design file or catheter.
    model : str
        Registry name of the model to start with.
    host : str
        Address to bind; 127.0.0.1 keeps the viewer on this machine.
    port : int
        TCP port; 0 lets the system choose (see :attr:`port`).
    vessel : str, path or Vessel, optional
        A vessel (phantom name, file, or :class:`activecath.studies.vessels.Vessel`) to draw as a
        translucent lumen.
    workspace : path, optional
        An ``activecath workspace`` output folder to draw as a point cloud.
    replay : path, optional
        An ``activecath navigate`` output folder: draw its vessel and step through its catheter
        shapes (the design and the vessel come from the folder; the wire, load and model
        controls are hidden).
    models : sequence of str, optional
        Models offered in the selector and the overlay (default: every model available here).
    export_dir : path
        Where the export buttons write their files.
    verbose : bool
        Let viser print its banner.

    Raises
    ------
    ValueError
        An unknown design or model, or a vessel or workspace that cannot be read (one line).

    Examples
    --------
    >>> viewer = CatheterViewer("liu2020", "constant_curvature", port=0)  # doctest: +SKIP
    >>> viewer.wire_sliders[0].value = 5.0      # runs the solve and redraws  # doctest: +SKIP
    >>> viewer.shape.tip_position               # doctest: +SKIP
    """

    def __init__(
        self,
        design: str | Path | Catheter = "liu2020",
        model: str = "cosserat",
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        vessel: str | Path | None = None,
        workspace: str | Path | None = None,
        replay: Any = None,
        models: Sequence[str] | None = None,
        export_dir: str | Path = ".",
        verbose: bool = False,
    ) -> None:
        import viser

        self._replay_data = None
        self.replay = None
        if replay is not None:
            from .replay import load_replay

            self._replay_data = load_replay(replay)
            design, vessel = self._replay_data.catheter, self._replay_data.vessel
        self.catheter = load_design(design)
        self.ranges = control_ranges(self.catheter)
        status = available_models()
        if model not in status:
            raise ValueError(f"unknown model {model!r} (models: {', '.join(model_names())})")
        if status[model] is not None:
            raise ValueError(status[model])
        unknown = sorted(set(models or ()) - set(status))
        if unknown:
            raise ValueError(f"unknown model {', '.join(unknown)} (models: {', '.join(model_names())})")
        self.model_choices = [name for name, why in status.items() if why is None
                              and (models is None or name in models or name == model)]
        self._models: dict[str, Model] = {}
        self.model = self._model(model)
        self._vessel = None if vessel is None else (
            vessel if hasattr(vessel, "radii") else overlays.load_vessel_lumen(vessel))
        self._workspace = overlays.load_workspace_points(workspace) if workspace is not None else None
        self.export_dir = Path(export_dir)
        self.ik = ik_module()

        self._verbose = verbose
        with self._viser_prints():  # viser prints its banner on stdout, which --json keeps for JSON
            self.server = viser.ViserServer(host=host, port=port, label=f"activecath: {self.catheter.name}",
                                            verbose=verbose)
        self._lock = threading.RLock()  # the live catheter and the controls
        self._ghost_lock = threading.RLock()  # the overlay (its solves must not hold up the sliders)
        self._model_locks: dict[str, threading.Lock] = {}  # one solve at a time per model object
        self._quiet = False  # set while controls are moved in a group (one solve afterwards)
        self.shape: Shape | None = None  # the shape on screen (the last good one)
        self.status = ""  # why the last solve did not replace it ('' when it did)
        self.note = ""  # what was changed in the controls' values (a typed value out of range)
        self.updates = 0  # redraws so far (the benchmark counts them)
        self._last_good: dict[str, Shape] = {}

        self._setup_scene()
        self.live = CatheterScene(self.server, self.catheter, "/catheter",
                                  SceneStyle(tension_full_scale=float(np.max(self.ranges.tension))))
        self.ghosts: dict[str, CatheterScene] = {}
        self.ghost_notes: dict[str, str] = {}
        self._build_gui()
        if self._replay_data is not None:
            from .replay import ReplayControls

            self.replay = ReplayControls(self, self._replay_data)
            self.replay.show(self.replay.step)
        elif not self.update():
            self.stop()
            raise ConvergenceError(f"viewer: the unactuated {self.catheter.name} did not solve with "
                                   f"{self.model.name}: {self.status}")
        self._overlay_wanted = threading.Event()
        self._closing = False
        self._overlay_thread = threading.Thread(target=self._overlay_worker, daemon=True, name="ghosts")
        self._overlay_thread.start()

    # --- life cycle ---------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{shown}:{self.port}"

    def open_browser(self) -> None:
        webbrowser.open(self.url)

    def stop(self) -> None:
        """Stop the server (and the overlay thread)."""
        self._closing = True
        if getattr(self, "replay", None) is not None:
            self.replay.stop()
        event = getattr(self, "_overlay_wanted", None)
        if event is not None:
            event.set()
        with self._viser_prints():
            self.server.stop()

    def _viser_prints(self):
        """viser's own messages go to stderr when verbose, nowhere otherwise."""
        return contextlib.redirect_stdout(sys.stderr if self._verbose else io.StringIO())

    def __enter__(self) -> CatheterViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- the scene around the catheter --------------------------------------------------------
    def _setup_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        length = self.catheter.length / SCENE_UNIT
        disk = max(s.disk_diameter for s in self.catheter.sections) / SCENE_UNIT
        self.home_look_at = np.array([0.0, 0.0, 0.5 * length])
        floor = 0.0
        if self._replay_data is not None:  # frame the catheter where the navigation ended
            points = self._replay_data.shapes[-1].positions / SCENE_UNIT
            self.home_look_at = 0.5 * (points.min(axis=0) + points.max(axis=0))
            length = float(np.ptp(points, axis=0).max())
            floor = float(points[:, 2].min()) - 2.0
        size = 10.0 * np.ceil(2.0 * length / 10.0)
        self.grid = scene.add_grid("/grid", width=size, height=size, plane="xy", cell_size=1.0, section_size=5.0,
                                   fade_distance=6.0 * (length + disk), position=(*self.home_look_at[:2], floor))
        view = np.array([1.0, -1.4, 0.7])  # from the front right, a little above
        self.home_position = self.home_look_at + view / np.linalg.norm(view) * 1.2 * (length + disk)
        camera = self.server.initial_camera
        camera.position = self.home_position
        camera.look_at = self.home_look_at
        camera.near = 0.05
        camera.far = 50.0 * (length + disk)

        @self.server.on_client_connect
        def _frame(client) -> None:  # every new browser starts framed on the whole catheter
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = self.home_position
            client.camera.look_at = self.home_look_at
        scene.add_light_ambient("/light/ambient", intensity=0.6)
        if self._workspace is not None:
            points, converged = self._workspace
            colors = np.where(converged[:, None], [[40, 150, 240]], [[230, 60, 60]]).astype(np.uint8)
            self.workspace_cloud = scene.add_point_cloud(
                "/workspace", points / SCENE_UNIT, colors, point_size=0.02 * length, visible=True)
        if self._vessel is not None:
            from . import meshes

            # A plain --vessel in the catheter's frame (its base at the ostium); a replay's in the
            # vessel's frame, as its shapes.
            points, radii = overlays.vessel_arrays(self._vessel, in_catheter_frame=self._replay_data is None)
            verts = meshes.tube_vertices(points / SCENE_UNIT, radii / SCENE_UNIT, sides=24, capped=False)
            self.vessel_mesh = scene.add_mesh_simple(
                "/vessel", verts, meshes.tube_faces(len(points), 24, capped=False), color=(220, 80, 80),
                opacity=0.25, side="double")
            if self._replay_data is not None:
                from .replay import guide_arrays

                points, radii = guide_arrays(self._replay_data)
                verts = meshes.tube_vertices(points / SCENE_UNIT, radii / SCENE_UNIT, sides=24, capped=False)
                self.guide_mesh = scene.add_mesh_simple(
                    "/guide", verts, meshes.tube_faces(len(points), 24, capped=False), color=(150, 150, 160),
                    opacity=0.15, side="double")

    # --- controls -----------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        cat, r = self.catheter, self.ranges
        live = self._replay_data is None  # a replay shows what was computed: no solving controls
        with gui.add_folder("Wires", visible=live):
            self.mode = gui.add_dropdown("drive", (TENSION, PULL), initial_value=TENSION)
            self.wire_sliders = []
            self.pull_sliders = []
            for i, w in enumerate(cat.wires):
                where = f"wire {i + 1} (s{w.section + 1}, {w.angle / DEG:.0f}°)"
                t = gui.add_slider(f"{where} N", min=0.0, max=float(r.tension[i]),
                                   step=tension_step(float(r.tension[i])), initial_value=0.0)
                p = gui.add_slider(f"{where} mm", min=-float(r.pull[i] / MM), max=float(r.pull[i] / MM),
                                   step=float(r.pull[i] / MM) / 200, initial_value=0.0, visible=False)
                for handle in (t, p):
                    handle.on_update(self._on_control)
                self.wire_sliders.append(t)
                self.pull_sliders.append(p)
        self.mode.on_update(lambda _event: None if self._quiet else self.set_mode(self.mode.value))
        with gui.add_folder("Readout"):
            self.readout = gui.add_markdown("")
        with gui.add_folder("Tip load", visible=live):
            self.force_sliders = [gui.add_slider(f"F{a} (N)", min=-r.tip_force, max=r.tip_force,
                                                 step=r.tip_force / 100, initial_value=0.0) for a in "xyz"]
            self.moment_sliders = [gui.add_slider(f"M{a} (N·mm)", min=-r.tip_moment / NMM, max=r.tip_moment / NMM,
                                                  step=r.tip_moment / NMM / 100, initial_value=0.0) for a in "xyz"]
            for handle in self.force_sliders + self.moment_sliders:
                handle.on_update(self._on_control)
        with gui.add_folder("Model", visible=live):
            self.model_dropdown = gui.add_dropdown("model", self.model_choices, initial_value=self.model.name)
            self.model_dropdown.on_update(lambda _e: self.select_model(self.model_dropdown.value))
            self.overlay_box = gui.add_checkbox("all models (ghosts)", False)
            self.overlay_box.on_update(lambda _e: self.set_overlay(self.overlay_box.value))
            self.overlay_legend = gui.add_markdown("", visible=False)
            self.reset_button = gui.add_button("reset")
            self.reset_button.on_click(lambda _e: self.reset())
        self._show_load_controls()
        with gui.add_folder("Show"):
            self.grid_box = gui.add_checkbox("grid (1 mm cells, 5 mm lines)", True)
            self.grid_box.on_update(lambda _e: setattr(self.grid, "visible", self.grid_box.value))
            self.workspace_box = gui.add_checkbox("workspace points", True, visible=self._workspace is not None)
            self.workspace_box.on_update(lambda _e: setattr(self.workspace_cloud, "visible", self.workspace_box.value))
            self.vessel_box = gui.add_checkbox("vessel lumen", True, visible=self._vessel is not None)
            self.vessel_box.on_update(lambda _e: setattr(self.vessel_mesh, "visible", self.vessel_box.value))
            self.ik_box = gui.add_checkbox("tip gizmo (IK)", False, visible=self.ik is not None,
                                           hint="drag the gizmo: the wires follow (activecath.kinematics.ik)")
            self.ik_box.on_update(lambda _e: self.set_gizmo(self.ik_box.value))
        self.gizmo = None
        with gui.add_folder("Export"):
            self.png_button = gui.add_button("screenshot (PNG)")
            self.png_button.on_click(self._on_png)
            self.glb_button = gui.add_button("scene (GLB)")
            self.glb_button.on_click(self._on_glb)

    def _show_load_controls(self) -> None:
        caps = self.model.capabilities
        for handle in self.force_sliders:
            handle.visible = caps.tip_force
        for handle in self.moment_sliders:
            handle.visible = caps.tip_moment

    def _on_control(self, event: Any) -> None:
        if self._quiet:
            return
        handle = getattr(event, "target", None)
        if handle is not None:
            self._into_range(handle)
        self.update()

    def _into_range(self, handle: Any) -> None:
        """A value typed outside a slider's range is set to the nearest end, and the readout
        says so: the box then shows what is solved, never a value the shape does not have."""
        value = handle.value
        if not np.isfinite(value) or handle.min <= value <= handle.max:
            return
        clamped = float(min(max(value, handle.min), handle.max))
        self._quiet = True
        try:
            handle.value = clamped
        finally:
            self._quiet = False
        self.note = (f"{handle.label} = {value:g} is outside its range {handle.min:g}..{handle.max:g}: "
                     f"set to {clamped:g}")

    # --- what the controls ask for ------------------------------------------------------------
    def actuation(self) -> Actuation:
        """The :class:`~activecath.Actuation` the controls describe now (SI)."""
        for handle in self.wire_sliders + self.pull_sliders + self.force_sliders + self.moment_sliders:
            if not np.isfinite(handle.value):
                raise ValueError(f"control {handle.label!r} = {handle.value!r}: must be a finite number")
        caps = self.model.capabilities
        force = np.array([h.value for h in self.force_sliders]) if caps.tip_force else np.zeros(3)
        moment = np.array([h.value for h in self.moment_sliders]) * NMM if caps.tip_moment else np.zeros(3)
        if self.mode.value == PULL:
            return Actuation(displacements=np.array([h.value for h in self.pull_sliders]) * MM,
                             tip_force=force, tip_moment=moment)
        return Actuation(tensions=np.array([h.value for h in self.wire_sliders]),
                         tip_force=force, tip_moment=moment)

    def update(self) -> bool:
        """Solve what the controls ask for and draw it; True when the scene now shows it.

        A failed solve keeps the scene and the readout's numbers, and puts the reason in
        :attr:`status` and in the panel.
        """
        if self.replay is not None:  # nothing to solve: show the step again
            self.replay.show(self.replay.step)
            return True
        with self._lock:
            try:
                actuation = self.actuation()
            except ValueError as exc:
                shape, why = None, " ".join(str(exc).split())
            else:
                with self._model_lock(self.model.name):
                    shape, why = _solve_quietly(self.model, actuation, self._last_good.get(self.model.name))
            if shape is None:
                self.status = why
                if self.shape is not None:
                    self.readout.content = readout_markdown(self.shape, why)
                return False
            self.show(shape)
        if getattr(self, "overlay_box", None) is not None and self.overlay_box.value:
            self._overlay_wanted.set()
        return True

    def show(self, shape: Shape) -> None:
        """Draw ``shape`` as the live catheter (a shape of the current model)."""
        with self._lock:
            self.live.draw(shape)
            self.shape = shape
            self.status = ""
            self._last_good[shape.model] = shape
            self.readout.content = readout_markdown(shape, note=self.note)
            self.note = ""
            if self.gizmo is not None and not self._gizmo_dragging:
                self.gizmo.position = shape.tip_position / SCENE_UNIT
            self.updates += 1

    def set_controls(self, *, tensions: ArrayLike | None = None, pulls: ArrayLike | None = None,
                     tip_force: ArrayLike | None = None, tip_moment: ArrayLike | None = None) -> bool:
        """Move several controls at once (SI: N, m, N, N·m) and solve once; returns :meth:`update`.

        Values outside a slider's range are refused with a ValueError naming the control.
        """
        groups = (
            ("tensions", tensions, self.wire_sliders, 1.0),
            ("pulls", pulls, self.pull_sliders, MM),
            ("tip_force", tip_force, self.force_sliders, 1.0),
            ("tip_moment", tip_moment, self.moment_sliders, NMM),
        )
        checked = []
        for name, values, handles, unit in groups:
            if values is None:
                continue
            arr = np.asarray(values, dtype=np.float64).reshape(-1) / unit
            if arr.shape != (len(handles),):
                raise ValueError(f"{name}: {arr.size} values for {len(handles)} controls")
            for k, (v, h) in enumerate(zip(arr, handles, strict=True)):
                if not (np.isfinite(v) and h.min - 1e-9 <= v <= h.max + 1e-9):
                    raise ValueError(f"{name}[{k + 1}] = {v:g}: the control's range is {h.min:g}..{h.max:g}")
            checked.append((arr, handles))
        if pulls is not None and tensions is not None:
            raise ValueError("give tensions or pulls, not both")
        with self._lock:
            self._quiet = True
            try:
                if tensions is not None:
                    self.mode.value = TENSION
                elif pulls is not None:
                    self.mode.value = PULL
                self._show_mode()
                for arr, handles in checked:
                    for v, h in zip(arr, handles, strict=True):
                        h.value = float(np.clip(v, h.min, h.max))
            finally:
                self._quiet = False
            return self.update()

    def set_mode(self, mode: str) -> None:
        """Switch the wire sliders between tension and pull; the shape on screen stays.

        The new sliders start at the shape's own tensions (or pulls), so switching changes
        how the wires are driven, not where the catheter is.
        """
        if mode not in (TENSION, PULL):
            raise ValueError(f"drive mode must be {TENSION!r} or {PULL!r}, got {mode!r}")
        with self._lock:
            self._quiet = True
            try:
                self.mode.value = mode
                self._show_mode()
                if self.shape is not None:
                    values, handles, unit = ((self.shape.wire_tensions, self.wire_sliders, 1.0) if mode == TENSION
                                             else (self.shape.wire_displacements, self.pull_sliders, MM))
                    for v, h in zip(values / unit, handles, strict=True):
                        h.value = float(np.clip(v, h.min, h.max))
            finally:
                self._quiet = False
            self.update()

    def _show_mode(self) -> None:
        pull = self.mode.value == PULL
        for t, p in zip(self.wire_sliders, self.pull_sliders, strict=True):
            t.visible, p.visible = not pull, pull

    def reset(self) -> None:
        """Every wire and load back to zero (the straight catheter)."""
        with self._lock:
            self._quiet = True
            try:
                for h in self.wire_sliders + self.pull_sliders + self.force_sliders + self.moment_sliders:
                    h.value = 0.0
            finally:
                self._quiet = False
            self.update()

    def select_model(self, name: str) -> bool:
        """Solve the current controls with model ``name``; on failure keep the previous model."""
        with self._lock:
            previous = self.model
            try:
                self.model = self._model(name)
            except (ValueError, RuntimeError) as exc:  # unknown, or unavailable here
                self.status = " ".join(str(exc).split())
                self.readout.content = readout_markdown(self.shape, self.status) if self.shape else self.status
                return False
            self.readout.content = f"solving with {name} (its first solve may compile for up to a minute)..."
            ok = self.update()
            if not ok:
                why = self.status
                self.model = previous
                self.status = why
                self.readout.content = readout_markdown(self.shape, f"{name}: {why}")
            self._quiet = True
            try:
                self.model_dropdown.value = self.model.name
            finally:
                self._quiet = False
            self._show_load_controls()
            return ok

    def _model_lock(self, name: str) -> threading.Lock:
        with self._lock:
            return self._model_locks.setdefault(name, threading.Lock())

    def _model(self, name: str) -> Model:
        model = self._models.get(name)
        if model is None:
            model = self._models[name] = get_model(name, self.catheter)
        return model

    # --- the all-models overlay ---------------------------------------------------------------
    def set_overlay(self, on: bool) -> None:
        """Show (or hide) a ghost of every other available model at the same controls."""
        if not on:
            with self._ghost_lock:
                for ghost in self.ghosts.values():
                    ghost.remove()
                self.ghosts.clear()
                self.overlay_legend.visible = False
            return
        self.refresh_overlay()

    def refresh_overlay(self) -> None:
        """Solve the current controls with every other model and redraw the ghosts (blocking)."""
        with self._ghost_lock:
            self._refresh_overlay()

    def _refresh_overlay(self) -> None:
        with self._lock:
            actuation = self.actuation()
            current = self.model.name
        notes = {}
        for name in self.model_choices:
            if name == current:
                continue
            model = self._model(name)
            with self._model_lock(name):
                shape, why = _solve_quietly(model, actuation, self._last_good.get(name))
            ghost = self.ghosts.get(name)
            if shape is None:
                notes[name] = why
                if ghost is not None:
                    ghost.set_visible(False)
                continue
            self._last_good[name] = shape
            if ghost is None:
                ghost = self.ghosts[name] = CatheterScene(
                    self.server, self.catheter, f"/ghosts/{name}",
                    SceneStyle(color=GHOST_COLORS.get(name, (128, 128, 128)), opacity=0.5, tip_frame=False,
                               disks=False, backbone_scale=2.5))
            ghost.draw(shape)
            ghost.set_visible(True)
            notes[name] = f"tip {', '.join(f'{v / MM:.2f}' for v in shape.tip_position)} mm"
        if current in self.ghosts:
            self.ghosts.pop(current).remove()
        self.ghost_notes = notes
        self.overlay_legend.content = "\n\n".join(
            f"<span style='color:rgb{GHOST_COLORS.get(n, (128, 128, 128))}'>■</span> {n}: {note}"
            for n, note in notes.items())
        self.overlay_legend.visible = True

    def _overlay_worker(self) -> None:
        while True:
            self._overlay_wanted.wait()
            self._overlay_wanted.clear()
            if self._closing:
                return
            if self.overlay_box.value:
                try:
                    self.refresh_overlay()
                except Exception:  # noqa: BLE001 (a ghost must never take the viewer down)
                    self.overlay_legend.content = "overlay failed; the live model is unaffected"

    # --- inverse kinematics gizmo -------------------------------------------------------------
    _gizmo_dragging = False

    def set_gizmo(self, on: bool) -> None:
        """Show a draggable tip target whose moves solve :func:`activecath.kinematics.ik.solve`."""
        if self.ik is None:
            return
        if not on:
            if self.gizmo is not None:
                self.gizmo.remove()
                self.gizmo = None
            return
        if self.gizmo is None:
            scale = max(s.disk_diameter for s in self.catheter.sections) / SCENE_UNIT * 1.5
            self.gizmo = self.server.scene.add_transform_controls(
                "/ik_target", scale=scale, disable_rotations=True,
                position=self.shape.tip_position / SCENE_UNIT)
            self.gizmo.on_update(lambda _e: self.move_tip_to(np.asarray(self.gizmo.position) * SCENE_UNIT))

    def move_tip_to(self, position: ArrayLike) -> bool:
        """Drive the wires by inverse kinematics so that the tip reaches ``position`` (m).

        The tension sliders take the solution; when the target is unreachable the closest shape
        the solver found is shown with its reason.
        """
        if self.ik is None:
            raise ValueError("tip targets need activecath.kinematics.ik, which this installation does not have")
        target = np.asarray(position, dtype=np.float64)
        with self._lock:
            try:
                result = self.ik.solve(self.model, position=target, initial=self.shape,  # warm: a drag
                                       max_tension=float(np.min(self.ranges.tension)))
            except Exception as exc:  # noqa: BLE001 (report, keep serving)
                self.status = f"ik: {' '.join(str(exc).split()) or type(exc).__name__}"
                self.readout.content = readout_markdown(self.shape, self.status)
                return False
            tensions = np.clip(np.asarray(result.tensions, dtype=np.float64), 0.0, self.ranges.tension)
            self._gizmo_dragging = True
            try:
                ok = self.set_controls(tensions=tensions)
            finally:
                self._gizmo_dragging = False
            if not result.success:
                self.status = f"ik: {result.reason}"
                self.readout.content = readout_markdown(self.shape, self.status)
                return False
            return ok

    # --- export -------------------------------------------------------------------------------
    def scene_glb(self) -> bytes:
        """The scene on screen (catheter, ghosts, vessel) as GLB bytes, metres."""
        ghosts = {n: g.shape for n, g in self.ghosts.items() if g.shape is not None}
        vessel = (overlays.vessel_arrays(self._vessel, in_catheter_frame=self._replay_data is None)
                  if self._vessel is not None else None)
        return export.scene_glb(self.shape, ghosts=ghosts, vessel=vessel,
                                tension_full_scale=float(np.max(self.ranges.tension)))

    def save_glb(self, path: str | Path) -> Path:
        path = Path(path)
        write_bytes_atomic(path, self.scene_glb())
        return path

    def render_png(self, client=None, size: tuple[int, int] = (720, 960), timeout: float = 30.0) -> bytes:
        """A PNG of the 3D view as a connected browser renders it (the first client by default)."""
        if client is None:
            clients = list(self.server.get_clients().values())
            if not clients:
                raise ValueError("a screenshot needs a browser connected to the viewer")
            client = clients[0]
        image = client.get_render(height=size[0], width=size[1], transport_format="png", timeout=timeout)
        return export.png_bytes(image)

    def save_png(self, path: str | Path, client=None, size: tuple[int, int] = (720, 960)) -> Path:
        path = Path(path)
        write_bytes_atomic(path, self.render_png(client, size))
        return path

    def _export_name(self, suffix: str) -> Path:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        return self.export_dir / f"activecath-{self.catheter.name}-{self.model.name}-{stamp}.{suffix}"

    def _on_png(self, event: Any) -> None:
        self._export(event, "png", lambda: self.render_png(event.client))

    def _on_glb(self, event: Any) -> None:
        self._export(event, "glb", self.scene_glb)

    def _export(self, event: Any, suffix: str, make) -> None:
        try:
            data = make()
            path = self._export_name(suffix)
            write_bytes_atomic(path, data)
        except Exception as exc:  # noqa: BLE001 (report in the panel, keep serving)
            self.readout.content = readout_markdown(self.shape, f"export failed: {type(exc).__name__}: {exc}")
            return
        if event is not None and event.client is not None:
            event.client.send_file_download(path.name, data)
            event.client.add_notification(f"saved {path}", body="", auto_close_seconds=4.0)

    # --- helpers for tests and benchmarks -----------------------------------------------------
    def node_names(self) -> Sequence[str]:
        """Names of the live catheter's scene nodes."""
        return list(self.live.handles)

