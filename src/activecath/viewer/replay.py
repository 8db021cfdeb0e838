"""Replay of an ``activecath navigate`` folder in the viewer: the catheter step by step in its vessel.

``activecath view --replay DIR`` (or ``CatheterViewer(replay=DIR)``) reads the folder with
:func:`activecath.studies.vessels.navigation_files.load_navigation`: the design, the vessel and every
step's multibody shape in the vessel's frame. The scene then draws the vessel lumen (and the
straight guide before the ostium) with the catheter where the navigation put it; a *Replay*
panel holds a step slider, a play toggle (10 steps a second, looping) and the step's numbers
(insertion, tip, wall force, penetration, strain, tensions). The wire, load and model controls
are hidden: a replay shows what was computed, it does not solve.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ReplayControls", "load_replay"]

PLAY_INTERVAL = 0.1  #: s between steps while playing


def load_replay(replay: Any):
    """A :class:`~activecath.studies.vessels.navigation_files.NavigationReplay` from a folder (or itself).

    Raises
    ------
    ValueError
        Not a navigation folder (the message names the missing file).
    """
    from ..studies.vessels.navigation_files import NavigationReplay, load_navigation

    if isinstance(replay, NavigationReplay):
        return replay
    return load_navigation(Path(replay))


def guide_arrays(data) -> tuple[np.ndarray, np.ndarray]:
    """The straight guide before the ostium (centreline points, radii; m) of a replay."""
    vessel = data.vessel
    length = data.catheter.length + 2e-3
    t = np.linspace(-length, 0.0, 12)
    points = vessel.position(0.0) + t[:, None] * vessel.tangent(0.0)
    return points, np.full(len(t), float(vessel.radius(0.0)))


class ReplayControls:
    """The *Replay* panel of a viewer and the playback thread.

    Parameters
    ----------
    viewer : CatheterViewer
    data : NavigationReplay
    """

    def __init__(self, viewer, data) -> None:
        self.viewer = viewer
        self.data = data
        gui = viewer.server.gui
        last = data.steps - 1
        with gui.add_folder("Replay", order=-1.0):
            self.slider = gui.add_slider("step", min=0, max=max(last, 1), step=1, initial_value=last,
                                         hint="insertion step of the navigation")
            self.play_box = gui.add_checkbox("play", False, hint="step through the insertion, 10 steps a second")
            self.readout = gui.add_markdown("")
        self.step = last
        self.slider.on_update(lambda _event: self.show(int(self.slider.value)))
        self.play_box.on_update(lambda _event: self.set_playing(self.play_box.value))
        self._playing = threading.Event()
        self._thread: threading.Thread | None = None

    def show(self, k: int) -> None:
        """Draw step ``k`` (clipped to the steps there are)."""
        from ..studies.vessels.navigation_files import replay_readout

        k = int(np.clip(k, 0, self.data.steps - 1))
        self.step = k
        self.viewer.show(self.data.shapes[k])
        self.readout.content = replay_readout(self.data, k)

    def set_playing(self, on: bool) -> None:
        if not on:
            self._playing.clear()
            return
        self._playing.set()
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._play, daemon=True, name="replay")
            self._thread.start()

    def _play(self) -> None:
        while self._playing.is_set() and not self.viewer._closing:
            nxt = (self.step + 1) % self.data.steps
            self.slider.value = nxt  # its callback draws the step
            time.sleep(PLAY_INTERVAL)

    def stop(self) -> None:
        self._playing.clear()
