"""What ``activecath navigate`` writes to its folder, and how a replay reads it back.

Files (each written atomically: a reader sees the old file or the whole new one)
--------------------------------------------------------------------------------
=========================  ===========================================================================
``navigation.json``        the command's JSON (see :meth:`NavigationResult.as_dict`) and the file list
``navigation.parquet``     one row per step: insertion, wire tensions, tip pose, wall force, push at the
                           hub, penetration, strain, bends, and the wall contacts as two lists
                           (``contact_s_mm`` along the path, ``contact_force_n``); units in the
                           column names; frame: the vessel's
``navigation.png``         the vessel (lumen outline), its centreline and catheter snapshots, projected
                           on the path's principal plane; wall force, penetration and tensions along
                           the insertion
``navigation.gif``         the insertion as an animation (Pillow), one frame per step
``navigation_shapes.npz``  every step's catheter (backbone, disks, wires) in the vessel's frame, m,
                           for ``activecath view --replay``
``design.toml``            the design that was navigated
``vessel.json``            the vessel that was navigated
=========================  ===========================================================================
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...design.fileio import write_bytes_atomic, write_text_atomic
from ...design.units import DEG, MM
from ._vessel import VesselError

__all__ = ["FILES", "NavigationReplay", "load_navigation", "write_navigation"]

FILES = {
    "json": "navigation.json",
    "parquet": "navigation.parquet",
    "figure": "navigation.png",
    "animation": "navigation.gif",
    "shapes": "navigation_shapes.npz",
    "design": "design.toml",
    "vessel": "vessel.json",
}
MAX_FRAMES = 150  #: the animation shows at most this many steps (evenly picked, the last included)


def write_navigation(result, directory: str | os.PathLike[str],
                     summary: dict[str, Any] | None = None) -> dict[str, str]:
    """Write every file of a navigation run into ``directory`` (created if missing).

    Returns the paths written by kind (the keys of :data:`FILES`).
    """
    from ...design.files import catheter_to_toml
    from ._io import save_vessel

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = {kind: str(out / name) for kind, name in FILES.items()}
    catheter_to_toml(result.catheter, out / FILES["design"])
    save_vessel(result.vessel, out / FILES["vessel"])
    write_bytes_atomic(out / FILES["parquet"], _parquet_bytes(result))
    write_bytes_atomic(out / FILES["shapes"], _shapes_bytes(result))
    from ._navigation_plots import animation_gif, figure_png

    write_bytes_atomic(out / FILES["figure"], figure_png(result))
    write_bytes_atomic(out / FILES["animation"], animation_gif(result, MAX_FRAMES))
    doc = dict(summary if summary is not None else result.as_dict())
    doc["files"] = written
    write_text_atomic(out / FILES["json"], json.dumps(doc, indent=1) + "\n")
    return written


def step_table(result) -> dict[str, NDArray]:
    """The per-step columns of ``navigation.parquet`` (mm, N, deg; the vessel's frame)."""
    from scipy.spatial.transform import Rotation

    n = result.steps
    quat = Rotation.from_matrix(result.tip_rotation).as_quat()  # x, y, z, w
    cols: dict[str, NDArray] = {
        "step": np.arange(n, dtype=np.int64),
        "insertion_mm": result.insertion / MM,
        "tip_x_mm": result.tip_position[:, 0] / MM,
        "tip_y_mm": result.tip_position[:, 1] / MM,
        "tip_z_mm": result.tip_position[:, 2] / MM,
        "tip_qw": quat[:, 3], "tip_qx": quat[:, 0], "tip_qy": quat[:, 1], "tip_qz": quat[:, 2],
        "tip_s_mm": result.tip_s / MM,
        "tip_offset_mm": result.tip_offset / MM,
        "wall_force_n": result.wall_force,
        "insertion_force_n": result.insertion_force,
        "max_contact_force_n": result.max_contact_force,
        "contacts": result.contacts,
        "penetration_mm": result.penetration / MM,
        "contact_penetration_mm": result.contact_penetration / MM,
        "max_strain": result.max_strain,
        "out_of_balance_nm": result.out_of_balance,
        "quasi_static": result.quasi_static,
        "base_x_mm": result.base_position[:, 0] / MM,
        "base_y_mm": result.base_position[:, 1] / MM,
        "base_z_mm": result.base_position[:, 2] / MM,
    }
    for i in range(result.tensions.shape[1]):
        cols[f"tension_{i + 1}_n"] = result.tensions[:, i]
    for k in range(result.required_bends.shape[1]):
        cols[f"required_bend_{k + 1}_deg"] = result.required_bends[:, k] / DEG
        cols[f"achieved_bend_{k + 1}_deg"] = result.achieved_bends[:, k] / DEG
    return cols


def _parquet_bytes(result) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(step_table(result))
    # The wall contacts along the path: one list per step (where, how hard).
    table = table.append_column("contact_s_mm", pa.array([(s / MM).tolist() for s in result.contact_s],
                                                          type=pa.list_(pa.float64())))
    table = table.append_column("contact_force_n", pa.array([f.tolist() for f in result.contact_force],
                                                             type=pa.list_(pa.float64())))
    table = table.replace_schema_metadata({
        "activecath": json.dumps({"design": result.catheter.name, "vessel": result.vessel.name,
                                  "target": result.target, "target_s_mm": result.target_s / MM,
                                  "frame": "vessel", "reached": bool(result.reached)}),
    })
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def _shapes_bytes(result) -> bytes:
    """Every step's shape in the vessel's frame (m), as arrays for the replay."""
    P, R = result.base_position, result.base_rotation
    shapes = result.shapes

    def world(points: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        return P[k] + points @ R[k].T

    arrays: dict[str, NDArray] = {
        "s": shapes[0].s,
        "positions": np.stack([world(sh.positions, k) for k, sh in enumerate(shapes)]),
        "rotations": np.stack([R[k] @ sh.rotations for k, sh in enumerate(shapes)]),
        "disk_positions": np.stack([world(sh.disk_positions, k) for k, sh in enumerate(shapes)]),
        "disk_rotations": np.stack([R[k] @ sh.disk_rotations for k, sh in enumerate(shapes)]),
        "wire_tensions": np.stack([sh.wire_tensions for sh in shapes]),
        "wire_slack": np.stack([sh.wire_slack for sh in shapes]),
        "wire_lengths": np.stack([sh.wire_lengths for sh in shapes]),
        "wire_displacements": np.stack([sh.wire_displacements for sh in shapes]),
        "insertion": result.insertion,
        "quasi_static": result.quasi_static,
        "base_position": P,
        "base_rotation": R,
    }
    for i in range(len(shapes[0].wire_paths)):
        arrays[f"wire_path_{i}"] = np.stack([world(sh.wire_paths[i], k) for k, sh in enumerate(shapes)])
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


# --- reading it back -------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True, eq=False)
class NavigationReplay:
    """A navigation folder read back: the design, the vessel, every step's shape and the table.

    ``shapes`` are in the *vessel's* frame (the catheter's base moves from step to step);
    ``table`` holds the columns of ``navigation.parquet``; ``summary`` the JSON.
    """

    directory: Path
    catheter: Any
    vessel: Any
    shapes: tuple
    table: dict[str, NDArray]
    summary: dict[str, Any]

    @property
    def steps(self) -> int:
        return len(self.shapes)


def load_navigation(directory: str | os.PathLike[str]) -> NavigationReplay:
    """Read an ``activecath navigate`` output folder (see :data:`FILES`).

    Raises
    ------
    VesselError
        Not a navigation folder, or a file missing or unreadable (named).
    """
    from ...design.files import load_design
    from ...models import SolverInfo, assemble
    from ._io import load_vessel

    folder = Path(directory)
    if not folder.is_dir():
        raise VesselError(f"--replay {directory}: not a folder (give an 'activecath navigate --out' folder)")
    for kind in ("json", "parquet", "shapes", "design", "vessel"):
        if not (folder / FILES[kind]).is_file():
            raise VesselError(f"--replay {directory}: {FILES[kind]} is missing (not an 'activecath navigate' folder?)")
    try:
        summary = json.loads((folder / FILES["json"]).read_text(encoding="utf-8"))
        with np.load(folder / FILES["shapes"]) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError) as exc:
        raise VesselError(f"--replay {directory}: cannot read {FILES['shapes']} or {FILES['json']} "
                          f"({type(exc).__name__})") from None
    catheter = load_design(folder / FILES["design"])
    vessel = load_vessel(folder / FILES["vessel"])
    table = _read_table(folder / FILES["parquet"])
    n = len(arrays.get("insertion", ()))
    wires = sorted(k for k in arrays if k.startswith("wire_path_"))
    if n == 0 or len(wires) != catheter.wire_count or len(table.get("step", ())) != n:
        raise VesselError(f"--replay {directory}: the files do not belong together (steps or wires differ)")
    shapes = []
    for k in range(n):
        info = SolverInfo(converged=bool(arrays["quasi_static"][k]),
                          message=f"replay of step {k} ({arrays['insertion'][k] / MM:.2f} mm)")
        shapes.append(assemble(
            model="multibody", catheter=catheter, s=arrays["s"], positions=arrays["positions"][k],
            rotations=arrays["rotations"][k], wire_lengths=arrays["wire_lengths"][k],
            wire_displacements=arrays["wire_displacements"][k], wire_tensions=arrays["wire_tensions"][k],
            wire_slack=arrays["wire_slack"][k].astype(bool), info=info,
            disk_positions=arrays["disk_positions"][k], disk_rotations=arrays["disk_rotations"][k],
            wire_paths=tuple(arrays[f"wire_path_{i}"][k] for i in range(len(wires))),
        ))
    return NavigationReplay(directory=folder, catheter=catheter, vessel=vessel, shapes=tuple(shapes),
                            table=table, summary=summary)


def _read_table(path: Path) -> dict[str, NDArray]:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise VesselError("reading a navigation needs pyarrow: pip install 'activecath[viewer]'") from None
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow's own error classes: a corrupt or foreign file
        raise VesselError(f"{path}: not a readable Parquet table ({type(exc).__name__})") from None
    return {name: table[name].to_numpy(zero_copy_only=False) for name in table.column_names}


def replay_readout(replay: NavigationReplay, k: int) -> str:
    """One step's numbers as Markdown (the viewer's replay panel)."""
    t = replay.table
    lines = [
        f"**step {k} of {replay.steps - 1}**: insertion {t['insertion_mm'][k]:.2f} mm",
        f"tip {t['tip_s_mm'][k]:.2f} mm along the path, {t['tip_offset_mm'][k]:.3f} mm off the centreline",
        f"wall force {t['wall_force_n'][k]:.4g} N ({int(t['contacts'][k])} contacts), "
        f"penetration {t['penetration_mm'][k]:.4f} mm",
        f"max strain {100 * t['max_strain'][k]:.3g} %",
        "tensions (N): " + ", ".join(f"{t[f'tension_{i + 1}_n'][k]:.3g}"
                                     for i in range(replay.catheter.wire_count)),
    ]
    if not bool(t["quasi_static"][k]):
        lines.append(f"not at rest at this step (out-of-balance {t['out_of_balance_nm'][k]:.3g} N·m)")
    return "\n\n".join(lines)
