"""``activecath view``: the command line of the viewer (parse, start, print; no physics).

Importing this module is cheap (argparse only): viser, trimesh and playwright are imported when
the command runs, so the rest of the command line does not pay for them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["cmd_view", "register"]


def register(subparsers: Any) -> None:
    """Add the ``view`` command to the ``activecath`` subparsers."""
    from ..design.files import DEFAULT_DESIGN
    from ..models import model_names

    p = subparsers.add_parser(
        "view", help="interactive 3D viewer in the browser (sliders per wire, every model)",
        description="Start a viser server that draws DESIGN and solves it as you move the sliders; "
        "print its URL and serve until interrupted (Ctrl-C). With --screenshot or --glb, write the "
        "file(s) for the given wire values and exit instead. Exit status 3 when the given values do "
        "not solve (the files then show the last shape that did).",
    )
    p.add_argument("design", nargs="?", default=DEFAULT_DESIGN, help=f"name or path (default {DEFAULT_DESIGN})")
    p.add_argument("--model", default="cosserat", help=f"model to start with: {', '.join(model_names())}")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only; 0.0.0.0 for the network)")
    p.add_argument("--port", type=int, default=None,
                   help="TCP port (default 8080 when serving, any free port when only writing files; 0 = any free)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser tab")
    p.add_argument("--tension", action="append", metavar="WIRE=N", help="start with wire WIRE at N newtons")
    p.add_argument("--pull", action="append", metavar="WIRE=MM", help="start with wire WIRE pulled by MM")
    p.add_argument("--vessel", metavar="NAME_OR_FILE", help="draw a vessel lumen (activecath.studies.vessels)")
    p.add_argument("--workspace", metavar="DIR", help="draw the tip points of an 'activecath workspace' folder")
    p.add_argument("--replay", metavar="DIR",
                   help="step through an 'activecath navigate' folder in its vessel (its design and vessel are used; "
                   "starts at the last step)")
    p.add_argument("--screenshot", metavar="FILE.png",
                   help="write a PNG of the 3D view (headless Chromium) and exit")
    p.add_argument("--glb", metavar="FILE.glb", help="write the scene as GLB (metres) and exit")
    p.add_argument("--size", default="960x720", metavar="WxH", help="screenshot size in pixels (default 960x720)")
    p.add_argument("--json", action="store_true", help="one JSON object: url, shape summary, files written")
    p.set_defaults(func=cmd_view)


def _size(raw: str) -> tuple[int, int]:
    from .args import CliError

    w, sep, h = raw.lower().partition("x")
    try:
        width, height = int(w), int(h)
    except ValueError:
        width = height = 0
    if not sep or not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise CliError(f"--size {raw!r}: expected WIDTHxHEIGHT in pixels, each 16..4096, e.g. 960x720")
    return width, height


def cmd_view(args: argparse.Namespace) -> int:
    """Run ``activecath view`` (see :func:`register` for the arguments)."""
    import numpy as np

    from ..design.files import load_design
    from ..design.units import MM
    from .args import CliError, wire_values

    replay = None
    if args.replay is not None:
        from ..viewer.replay import load_replay

        if args.tension or args.pull or args.vessel:
            raise CliError("--replay shows a navigation as computed: --tension, --pull and --vessel do not apply")
        replay = load_replay(args.replay)
        cat = replay.catheter
    else:
        cat = load_design(args.design)
    tensions = wire_values(args.tension, "--tension", cat.wire_count, 1.0)
    pulls = wire_values(args.pull, "--pull", cat.wire_count, MM)
    if np.any(np.isfinite(tensions)) and np.any(np.isfinite(pulls)):
        raise CliError("give --tension or --pull, not both (the viewer drives all wires one way)")
    size = _size(args.size)
    exporting = args.screenshot is not None or args.glb is not None
    port = args.port if args.port is not None else (0 if exporting else 8080)
    if not 0 <= port <= 65535:
        raise CliError(f"--port {port}: must be 0..65535")

    from ..viewer.app import CatheterViewer

    try:
        viewer = CatheterViewer(cat, args.model, host=args.host, port=port, vessel=args.vessel,
                                workspace=args.workspace, replay=replay, verbose=False)
    except OSError as exc:
        raise CliError(f"cannot serve on {args.host}:{port}: {exc.strerror or exc}") from None
    try:
        ok = True
        if np.any(np.isfinite(tensions)):
            ok = viewer.set_controls(tensions=np.nan_to_num(tensions))
        elif np.any(np.isfinite(pulls)):
            ok = viewer.set_controls(pulls=np.nan_to_num(pulls))
        if port != 0 and viewer.port != port:  # viser moves to the next free port by itself: say so
            print(f"activecath view: port {port} is busy; serving on port {viewer.port} instead", file=sys.stderr)
        written = _export(viewer, args, size) if exporting else {}
        summary = _summary(viewer, ok, written)
        if args.json:
            print(json.dumps(summary))
        else:
            _print_summary(summary)
        if exporting:
            return 0 if ok else 3
        sys.stdout.flush()  # the URL must reach a pipe now, not when the server stops
        if not args.no_browser:
            viewer.open_browser()
        print("serving; press Ctrl-C to stop", file=sys.stderr)
        _serve(viewer)
        return 0
    finally:
        viewer.stop()


def _serve(viewer) -> None:
    """Serve until Ctrl-C or SIGTERM (a service manager's stop), then return for a clean stop."""
    import signal

    def stop(_signum, _frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        viewer.server.sleep_forever()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)


def _export(viewer, args: argparse.Namespace, size: tuple[int, int]) -> dict[str, str]:
    from .args import CliError

    written = {}
    if args.glb is not None:
        try:
            written["glb"] = str(viewer.save_glb(args.glb))
        except OSError as exc:
            raise CliError(f"--glb {args.glb}: cannot write: {exc.strerror or exc}") from None
    if args.screenshot is not None:
        from ..design.fileio import write_bytes_atomic
        from ..viewer.browser import BrowserUnavailable, render_view

        try:
            png = render_view(viewer, width=size[0], height=size[1])
            write_bytes_atomic(Path(args.screenshot), png)
            written["screenshot"] = args.screenshot
        except BrowserUnavailable as exc:
            raise CliError(f"--screenshot: {exc}") from None
        except OSError as exc:
            raise CliError(f"--screenshot {args.screenshot}: cannot write: {exc.strerror or exc}") from None
    return written


def _summary(viewer, ok: bool, written: dict[str, str]) -> dict[str, Any]:
    from ..design.units import MM, MS

    shape = viewer.shape
    replay = viewer.replay
    return {
        "url": viewer.url,
        "design": viewer.catheter.name,
        "model": viewer.model.name if replay is None else "multibody (replay)",
        "replay": None if replay is None else {"folder": str(replay.data.directory), "step": replay.step,
                                               "steps": replay.data.steps},
        "converged": bool(ok),
        "reason": viewer.status,
        "tip_position_mm": (shape.tip_position / MM).tolist(),
        "wire_tensions_n": shape.wire_tensions.tolist(),
        "wire_displacements_mm": (shape.wire_displacements / MM).tolist(),
        "solve_time_ms": shape.info.solve_time / MS,
        "written": written,
    }


def _print_summary(summary: dict[str, Any]) -> None:
    x, y, z = summary["tip_position_mm"]
    print(f"activecath viewer: {summary['design']} with {summary['model']} at {summary['url']}")
    print(f"tip ({x:.3f}, {y:.3f}, {z:.3f}) mm"
          + ("" if summary["converged"] else f"; the given values did not solve: {summary['reason']}"))
    for kind, path in summary["written"].items():
        print(f"wrote {kind}: {path}")
