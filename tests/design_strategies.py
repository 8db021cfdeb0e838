"""Hypothesis strategies for random valid designs and actuations (shared by the property tests).

The ranges follow the reliability issue's fuzz: 1-3 sections of 10-150 mm, 2-15 disks each,
3-4 wires per section, tensions up to 50 N; backbones and disks span catheters (0.3 mm rods,
3 mm disks) to robots (2 mm rods, 25 mm disks). Every design is built through the design-file
path (``catheter_from_dict``), so it is valid by the project's own rules.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

import activecath as ac
from activecath.design.files import DesignError, catheter_from_dict


@st.composite
def design_dicts(draw, max_sections: int = 3):
    n_sec = draw(st.integers(1, max_sections))
    od = draw(st.floats(0.3, 2.0))
    disk_d = draw(st.floats(max(3.0, 3 * od), 25.0))
    # routing radius between the backbone and the disk rim, clear of both
    r = draw(st.floats(0.5 * od + 0.2, 0.5 * disk_d - 0.4))
    sections, wires = [], []
    for k in range(n_sec):
        length = draw(st.floats(10.0, 150.0))
        count = draw(st.integers(2, 15))
        thick = draw(st.sampled_from([0.0, 0.0, 0.3, 1.0]))
        if (count + (1 if k == 0 else 0)) * thick >= 0.8 * length:
            thick = 0.0
        sections.append({"length_mm": length, "disk_count": count, "disk_thickness_mm": thick,
                         "disk_diameter_mm": disk_d})
        n_w = draw(st.integers(3, 4))
        offset = 360.0 / n_w * k / n_sec  # sections' wires interleave, never share a hole
        for j in range(n_w):
            wire = {"section": k + 1, "angle_deg": offset + 360.0 * j / n_w, "routing_radius_mm": r}
            if draw(st.booleans()):
                wire |= {"diameter_mm": 0.3, "youngs_modulus_mpa": draw(st.sampled_from([800.0, 200_000.0])),
                         "free_length_mm": 5.0}
            wires.append(wire)
    return {
        "name": "fuzz",
        "backbone": {"outer_diameter_mm": od, "youngs_modulus_gpa": draw(st.floats(20.0, 200.0))},
        "sections": sections,
        "wires": wires,
    }


@st.composite
def catheters(draw, max_sections: int = 3):
    data = draw(design_dicts(max_sections))
    try:
        return catheter_from_dict(data, source="fuzz")
    except DesignError:
        assume(False)


@st.composite
def tension_actuations(draw, catheter, max_tension: float = 50.0, tip_force: bool = False):
    n = catheter.wire_count
    # mostly one or two wires pulled (the realistic use), sometimes any mix
    picks = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=min(3, n), unique=True))
    tensions = np.zeros(n)
    for i in picks:
        tensions[i] = draw(st.floats(0.0, max_tension))
    force = np.zeros(3)
    if tip_force:
        force = np.array(draw(st.tuples(*[st.floats(-0.5, 0.5)] * 3)))
    return ac.Actuation(tensions=tensions, tip_force=force)


@st.composite
def pull_actuations(draw, catheter, max_pull_mm: float = 5.0):
    n = catheter.wire_count
    picks = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=min(3, n), unique=True))
    pulls = np.full(n, math.nan)
    for i in picks:
        pulls[i] = draw(st.floats(-1.0, max_pull_mm)) * 1e-3
    return ac.Actuation(displacements=pulls)
