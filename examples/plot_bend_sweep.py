"""
Bending liu2020 by pulling one wire
===================================

The paper's Table I catheter, wire 1 tensioned from 0 to 16 N (about 90 degrees by the linear
beam law), solved by the Cosserat rod model with each solve warm-started from the last, and the
constant-curvature model at the same tensions for comparison. The disks are drawn at their
centres.
"""

import matplotlib.pyplot as plt
import numpy as np

import activecath as ac
from activecath.design.units import MM

catheter = ac.load_design("liu2020")
cosserat = ac.get_model("cosserat", catheter)
constant_curvature = ac.get_model("constant_curvature", catheter)

fig, ax = plt.subplots(figsize=(6, 5))
previous = None
for tension in np.linspace(0.0, 16.0, 5):
    actuation = ac.Actuation(tensions=[tension, 0.0, 0.0])
    previous = cosserat.solve(actuation, initial_guess=previous)
    cc = constant_curvature.solve(actuation)
    (line,) = ax.plot(previous.positions[:, 0] / MM, previous.positions[:, 2] / MM, lw=2,
                      label=f"{tension:4.1f} N")
    ax.plot(previous.disk_positions[:, 0] / MM, previous.disk_positions[:, 2] / MM, "s", color=line.get_color())
    ax.plot(cc.positions[:, 0] / MM, cc.positions[:, 2] / MM, "--", color=line.get_color(), lw=1)

ax.set_xlabel("x (mm)")
ax.set_ylabel("z (mm)")
ax.set_aspect("equal")
ax.set_title("liu2020, wire 1: cosserat (solid) and constant curvature (dashed)")
ax.legend(title="tension", loc="lower right")
plt.show()
