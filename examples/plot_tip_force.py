"""
A tip force against a wire
==========================

The Cosserat model takes external loads. Wire 1 holds 6 N while a force at the tip pushes
along -x (against the bend) from 0 to 0.8 N; the tip's path and the shapes show the catheter
straightening. Models without tip loads refuse such an actuation with a clear error.
"""

import matplotlib.pyplot as plt
import numpy as np

import activecath as ac
from activecath.design.units import MM

model = ac.get_model("cosserat", "liu2020")
fig, ax = plt.subplots(figsize=(6, 5))
previous = None
tips = []
for force in np.linspace(0.0, 0.8, 9):
    previous = model.solve(ac.Actuation(tensions=[6.0, 0.0, 0.0], tip_force=[-force, 0.0, 0.0]),
                           initial_guess=previous)
    tips.append(previous.tip_position / MM)
    if np.isclose(force % 0.4, 0.0) or np.isclose(force, 0.8):
        ax.plot(previous.positions[:, 0] / MM, previous.positions[:, 2] / MM, lw=2, label=f"{force:.1f} N")
tips = np.array(tips)
ax.plot(tips[:, 0], tips[:, 2], "k.:", label="tip path")
ax.set_xlabel("x (mm)")
ax.set_ylabel("z (mm)")
ax.set_aspect("equal")
ax.legend(title="tip force")
ax.set_title("liu2020, 6 N on wire 1, tip force along -x")

try:
    ac.get_model("constant_curvature", "liu2020").solve(
        ac.Actuation(tensions=[6.0, 0.0, 0.0], tip_force=[-0.4, 0.0, 0.0]))
except ac.ModelInputError as exc:
    print(exc)
plt.show()
