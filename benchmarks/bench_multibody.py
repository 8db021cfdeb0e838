"""Multibody (MuJoCo) model: quasi-static solves of the default catheter, the cost as the number
of disks and of links per gap grows, building (compiling) the model, one model serving two
threads, and one time-history run of the paper's procedure."""

from __future__ import annotations

import concurrent.futures
import math
import time

import numpy as np

import activecath as ac
from activecath.design.catheter import Backbone, Catheter, Material, Section, Wire
from activecath.design.units import DEG, GPA, MM
from benchmarks._timing import median_ms

NAN = math.nan


def _many_disks(n_disks: int) -> Catheter:
    """Table I backbone and wires, ``n_disks`` 0.5 mm disks over 50 mm."""
    mat = Material(youngs_modulus=80 * GPA, poisson_ratio=0.33, density=6450.0)
    wires = tuple(Wire(section=0, angle=a, routing_radius=2.5e-3) for a in (0.0, 2 * math.pi / 3, -2 * math.pi / 3))
    return Catheter(
        name=f"disks{n_disks}",
        backbone=Backbone(outer_diameter=0.6e-3, material=mat),
        sections=(Section(length=50e-3, disk_count=n_disks, disk_thickness=0.5e-3, disk_diameter=6e-3),),
        wires=wires,
    )


def _threads(model, actuations, workers: int) -> float:
    """Wall ms per solve for ``actuations`` solved on one model by ``workers`` threads."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(model.solve, actuations[:workers]))  # warm the MjData pool
        start = time.perf_counter()
        list(pool.map(model.solve, actuations))
        return (time.perf_counter() - start) * 1e3 / len(actuations)


def run() -> list[dict]:
    rows: list[dict] = []
    model = ac.get_model("multibody", "liu2020")
    tension = ac.Actuation(tensions=[5.0, 0.0, 0.0])
    pull = ac.Actuation(displacements=[1.3e-3, NAN, NAN])
    for label, act in (("tension 5 N", tension), ("pull 1.3 mm", pull)):
        shape = model.solve(act)
        rows.append({
            "name": f"multibody liu2020 quasi-static solve ({label})",
            "median_ms": median_ms(lambda act=act: model.solve(act), repeat=30),
            "target_ms": 10.0,
            "note": f"{model.mj_model.nv} DOF, Newton {shape.info.iterations} it "
                    f"({shape.info.extra['jacobians']} Jacobians), residual {shape.info.residual:.1e} N·m, "
                    f"tip {shape.tip_bend[0] / DEG:.2f} deg",
        })
    pulls = [ac.Actuation(displacements=[d * MM, NAN, NAN]) for d in np.linspace(0.2, 2.0, 40)]
    serial = median_ms(lambda: [model.solve(a) for a in pulls], repeat=3, warmup=1) / len(pulls)
    rows.append({
        "name": "multibody liu2020 one model, 2 threads (40 pulls)",
        "median_ms": min(_threads(model, pulls, 2) for _ in range(3)),
        "target_ms": None,
        "note": f"ms per solve; serial {serial:.3g} ms (numpy and MuJoCo release the GIL only in parts)",
    })
    rows.append({
        "name": "multibody liu2020 build (layout, MjSpec, compile)",
        "median_ms": median_ms(lambda: ac.get_model("multibody", "liu2020"), repeat=5, warmup=1),
        "target_ms": None,
        "note": f"{model.size.bodies} bodies, {model.size.dof} DOF",
    })
    cases = [(f"liu2020 links_per_gap={m} (tension 5 N)", ac.get_model("multibody", "liu2020", links_per_gap=m),
              tension) for m in (1, 2, 8)]
    cases += [(f"{n} disks / 50 mm, links_per_gap=1 (tension 2 N)",
               ac.get_model("multibody", _many_disks(n), links_per_gap=1),
               ac.Actuation(tensions=[2.0, 0.0, 0.0])) for n in (10, 20, 40)]
    for label, mod, act in cases:
        shape = mod.solve(act)
        rows.append({
            "name": f"multibody {label}",
            "median_ms": median_ms(lambda mod=mod, act=act: mod.solve(act), repeat=5, warmup=1),
            "target_ms": None,
            "note": f"{mod.mj_model.nv} DOF, {shape.info.iterations} it, {shape.info.extra['jacobians']} Jacobians",
        })
    big = _many_disks(40)
    size = ac.get_model("multibody", big, links_per_gap=4).size
    rows.append({
        "name": "multibody 40 disks / 50 mm, links_per_gap=4: build",
        "median_ms": median_ms(lambda: ac.get_model("multibody", big, links_per_gap=4), repeat=3, warmup=0),
        "target_ms": None,
        "note": f"{size.dof} DOF; estimate {size.compile_seconds:.2g} s of CPU (chain_size)",
    })
    angles = np.array([0, 5, 15, 30, 45, 60]) * DEG
    hist = model.pull_history(0, 5 * MM, angles=angles)
    rows.append({
        "name": "multibody liu2020 pull history to 60 deg at 5 mm/s",
        "median_ms": median_ms(lambda: model.pull_history(0, 5 * MM, angles=angles), repeat=3, warmup=0),
        "target_ms": None,
        "note": f"{len(hist.times)} steps of {model.options.timestep * 1e3:g} ms "
                f"({model.options.integrator} integrator)",
    })
    return rows


if __name__ == "__main__":  # pragma: no cover
    for row in run():
        print(f"{row['name']:<70} {row['median_ms']:10.3f} ms  {row['note']}")
