"""The kinematics layer, on top of any model: where can the tip go and what must be pulled.

- :mod:`.ik`: inverse kinematics to a tip position (and direction), single targets and paths;
- :mod:`.inverse`: bending angle / direction targets per section (the paper's configuration
  space);
- :mod:`.workspace`: the reachable set, sampled and measured.

Derivatives (Jacobians, compliance) belong to the models (``Model.jacobian``); this layer uses
them.
"""
