"""Write the measured-centreline test fixtures in this folder (run: python make_measured_centrelines.py).

Every file is deterministic (seeded). Geometry and its sources:

- ``lad_measured.csv`` -- a LAD-like path as a clinical segmentation exports it: the synthetic LAD
  of seed 0 (``activecath.studies.vessels.synthetic_coronary``: diameters of Dodge et al. 1992, left
  main and bifurcation angle of Medrano-Gracia et al. 2016, tortuosity after Zhu et al.), points
  every 0.5 mm, Gaussian noise of 0.15 mm on every coordinate and 0.10 mm on the radius (the
  0.1-0.2 mm of coronary CTA segmentations, voxels about 0.4 mm), rounded to 0.1 um, no
  segment labels. ``lad_truth.json`` is the noise-free vessel it came from.
- ``branching.vtk`` -- legacy VTK polydata as vmtk writes a centreline with two outlets: the LAD
  of seed 0 and the LCx of seed 0 (they share the left main: one patient), one polyline each
  from the ostium, radius in the point scalar ``MaximumInscribedSphereRadius``; same noise.
- ``cusp.csv`` -- a tube that runs 20 mm along +z and straight back along itself 1 mm to the side
  (a 180 degree reversal over 0.5 mm): no lumen does that.
- ``loop.csv`` -- a 1.5 mm radius lumen that winds twice round a circle of radius 6 mm (it comes
  back onto itself after one turn).

References
----------
Dodge, J. T., Brown, B. G., Bolson, E. L., Dodge, H. T. (1992). Lumen diameter of normal human
coronary arteries. Circulation 86(1), 232-246. doi:10.1161/01.CIR.86.1.232
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activecath.studies.vessels import save_vessel, synthetic_coronary

HERE = Path(__file__).parent
POINT_NOISE_MM = 0.15
RADIUS_NOISE_MM = 0.10


def noisy(points_mm: np.ndarray, radii_mm: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (np.round(points_mm + rng.normal(0.0, POINT_NOISE_MM, points_mm.shape), 4),
            np.round(radii_mm + rng.normal(0.0, RADIUS_NOISE_MM, radii_mm.shape), 4))


def write_csv(path: Path, points_mm: np.ndarray, radii_mm: np.ndarray, comment: str) -> None:
    rows = [f"# {comment}", "x_mm,y_mm,z_mm,radius_mm"]
    rows += [f"{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{r:.4f}" for p, r in zip(points_mm, radii_mm, strict=True)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def write_legacy_vtk(path: Path, lines: list[tuple[np.ndarray, np.ndarray]]) -> None:
    points = np.concatenate([p for p, _ in lines])
    radii = np.concatenate([r for _, r in lines])
    out = ["# vtk DataFile Version 3.0", "activecath test centreline (two outlets)", "ASCII",
           "DATASET POLYDATA", f"POINTS {len(points)} double"]
    out += [f"{x:.4f} {y:.4f} {z:.4f}" for x, y, z in points]
    out.append(f"LINES {len(lines)} {sum(len(p) + 1 for p, _ in lines)}")
    first = 0
    for p, _ in lines:
        out.append(" ".join(map(str, [len(p), *range(first, first + len(p))])))
        first += len(p)
    out += [f"POINT_DATA {len(points)}", "SCALARS MaximumInscribedSphereRadius double 1", "LOOKUP_TABLE default"]
    out += [f"{r:.4f}" for r in radii]
    path.write_text("\n".join(out) + "\n", encoding="utf-8")


def main() -> None:
    lad = synthetic_coronary("lad", seed=0)
    save_vessel(lad, HERE / "lad_truth.json")
    p, r = noisy(lad.points * 1e3, lad.radii * 1e3, seed=1)
    write_csv(HERE / "lad_measured.csv", p, r, "LAD-like centreline, noise 0.15 mm (points), 0.10 mm (radii), "
              "no labels; see make_measured_centrelines.py")
    lcx = synthetic_coronary("lcx", seed=0)
    # vmtk repeats the shared points in every polyline: both start exactly at the same ostium.
    p2, r2 = noisy(lcx.points * 1e3, lcx.radii * 1e3, seed=2)
    shared = int(np.searchsorted(lcx.s, lcx.segment("left_main").end))
    p2[:shared], r2[:shared] = p[:shared], r[:shared]
    write_legacy_vtk(HERE / "branching.vtk", [(p, r), (p2, r2)])
    z = np.arange(0.0, 20.01, 0.5)
    back = np.c_[np.full(z.size, 1.0), np.zeros(z.size), z[::-1]]
    cusp = np.concatenate([np.c_[np.zeros(z.size), np.zeros(z.size), z], back])
    write_csv(HERE / "cusp.csv", cusp, np.full(len(cusp), 1.5), "runs back along itself at 20 mm")
    phi = np.linspace(0.0, 4 * np.pi, 151)
    loop = np.c_[6 * np.cos(phi), 6 * np.sin(phi), 0.05 * phi]
    write_csv(HERE / "loop.csv", loop, np.full(len(loop), 1.5), "winds twice round a 6 mm circle")


if __name__ == "__main__":
    main()
