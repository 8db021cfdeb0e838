"""Time spent compiling numba kernels, kept apart from the time spent solving.

numba compiles a kernel the first time it is called (and caches it beside the module, so only
once per installation). That first call can take tens of seconds, which a solve's time must
not include: :meth:`Model.solve <activecath.models.base.Model.solve>` subtracts what
:func:`compile_seconds` counted on its thread during the solve and reports it apart
(``SolverInfo.compile_time``). The count comes from numba's own event API (the
``"numba:compile"`` event, which fires only for a real compilation, not for a kernel loaded
from the cache); nested compilations (a kernel's callees) count once, in the outermost.

:func:`progress` is the command line's notice: while it is active, a line on a terminal says
that kernels are being compiled (once), how many and for how long.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TextIO

from numba.core import event

__all__ = ["compile_seconds", "progress"]


class _Clock(event.Listener):
    """Seconds of outermost ``numba:compile`` events, per thread; observers of each event."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth: dict[int, int] = {}
        self._started: dict[int, float] = {}
        self._seconds: dict[int, float] = {}
        self.observers: list[Callable[[str, str, float], None]] = []

    def on_start(self, ev: Any) -> None:
        tid = threading.get_ident()
        with self._lock:
            depth = self._depth.get(tid, 0)
            self._depth[tid] = depth + 1
            if depth == 0:
                self._started[tid] = time.perf_counter()
        if depth == 0:
            self._notify("start", ev, 0.0)

    def on_end(self, ev: Any) -> None:
        tid = threading.get_ident()
        with self._lock:
            depth = self._depth.get(tid, 1) - 1
            self._depth[tid] = depth
            seconds = 0.0
            if depth == 0 and tid in self._started:
                seconds = time.perf_counter() - self._started.pop(tid)
                self._seconds[tid] = self._seconds.get(tid, 0.0) + seconds
        if depth == 0:
            self._notify("end", ev, seconds)

    def _notify(self, what: str, ev: Any, seconds: float) -> None:
        dispatcher = (ev.data or {}).get("dispatcher") if isinstance(ev.data, dict) else None
        name = getattr(getattr(dispatcher, "py_func", None), "__qualname__", "kernel")
        for observer in list(self.observers):
            observer(what, name, seconds)

    def seconds(self) -> float:
        with self._lock:
            return self._seconds.get(threading.get_ident(), 0.0)


_CLOCK = _Clock()
event.register("numba:compile", _CLOCK)


def compile_seconds() -> float:
    """Seconds this thread has spent compiling numba kernels so far (0 once all are cached)."""
    return _CLOCK.seconds()


@contextlib.contextmanager
def progress(stream: TextIO) -> Iterator[None]:
    """While active, say on ``stream`` (a terminal) that kernels are being compiled, with a count.

    The line is rewritten in place (``\\r``) as each kernel is done and ended with a newline
    when the block ends, so a command's own output starts on a line of its own.
    """
    state = {"count": 0, "seconds": 0.0, "shown": False}

    def show(what: str, name: str, seconds: float) -> None:
        if what == "end":
            state["count"] += 1
            state["seconds"] += seconds
        text = (f"\rcompiling numba kernels (the first run only; they are cached for the next): "
                f"{state['count']} done, {state['seconds']:.1f} s" + (f"; now {name}" if what == "start" else ""))
        stream.write(text.ljust(110)[:160])
        stream.flush()
        state["shown"] = True

    _CLOCK.observers.append(show)
    try:
        yield
    finally:
        _CLOCK.observers.remove(show)
        if state["shown"]:
            stream.write("\n")
            stream.flush()
