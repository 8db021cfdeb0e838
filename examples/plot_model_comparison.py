"""
Every model on the same pull
============================

Tip bending angle against the tension of wire 1 for every model available here, on liu2020.
Where the curves part shows what each model's assumptions cost: constant curvature ignores the
disks' rigid length and the wire's stretch does not enter a tension-controlled bend.
"""

import matplotlib.pyplot as plt
import numpy as np

import activecath as ac
from activecath.design.units import DEG

catheter = ac.load_design("liu2020")
tensions = np.linspace(0.0, 12.0, 13)

fig, ax = plt.subplots(figsize=(6, 4))
for name, why in ac.available_models().items():
    if why is not None:
        continue
    model = ac.get_model(name, catheter)
    angles, previous = [], None
    for tension in tensions:
        previous = model.solve(ac.Actuation(tensions=[tension, 0.0, 0.0]), initial_guess=previous)
        angles.append(previous.tip_bend[0] / DEG)
    ax.plot(tensions, angles, marker="o", ms=3, label=name)

ax.set_xlabel("tension of wire 1 (N)")
ax.set_ylabel("tip bending angle (deg)")
ax.set_title("liu2020: tip angle by model")
ax.grid(alpha=0.3)
ax.legend()
plt.show()
