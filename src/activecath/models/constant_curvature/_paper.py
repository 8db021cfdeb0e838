"""The paper's circular-arc kinematics, eqs. (5)-(9), as pure functions on arrays.

Configuration space -> actuator space (eqs. 5-7) and back (eqs. 8-9, as the errata correct
them), generalised to any wire angle and to multi-section catheters: a wire shortens by
``r theta_k cos(beta_k - a)`` in every section it passes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...design.catheter import Catheter
from ...design.geometry import bend_vector

__all__ = [
    "bend_from_wire_displacements",
    "paper_bend_from_wire_lengths",
    "wire_displacement_matrix",
    "wire_displacements_from_bend",
]


def wire_displacement_matrix(catheter: Catheter) -> NDArray[np.float64]:
    """``A`` with ``Delta = A b`` for arc routing, shape (n_wires, 2 n_sections).

    Row i holds ``r_i (cos a_i, sin a_i)`` in the columns of every section wire i passes;
    ``b`` stacks the sections' bend vectors ``theta_k (cos beta_k, sin beta_k)``.
    """
    n_sec = len(catheter.sections)
    A = np.zeros((catheter.wire_count, 2 * n_sec))
    for i, w in enumerate(catheter.wires):
        for k in range(w.section + 1):
            A[i, 2 * k : 2 * k + 2] = w.routing_radius * w.direction[:2]
    return A


def wire_displacements_from_bend(
    catheter: Catheter, theta: ArrayLike, beta: ArrayLike
) -> NDArray[np.float64]:
    """Eqs. (5)-(7): wire shortening for per-section bends, shape (..., n_wires), m.

    Examples
    --------
    >>> from activecath import load_design
    >>> d = wire_displacements_from_bend(load_design("liu2020"), [np.pi / 6], [0.0])
    >>> round(float(d[0]) * 1e3, 4)   # r theta = 2.5 mm * 30 deg
    1.309
    """
    b = bend_vector(theta, beta).reshape(np.shape(theta)[:-1] + (-1,))
    return b @ wire_displacement_matrix(catheter).T


def bend_from_wire_displacements(
    catheter: Catheter, displacements: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares inverse of eqs. (5)-(7): per-section ``(theta, beta)`` from all wires'
    shortenings, shapes (..., n_sections). Exact for consistent input."""
    d = np.asarray(displacements, float)
    b = d @ np.linalg.pinv(wire_displacement_matrix(catheter)).T
    b = b.reshape(d.shape[:-1] + (-1, 2))
    return np.hypot(b[..., 0], b[..., 1]), np.arctan2(b[..., 1], b[..., 0])


def paper_bend_from_wire_lengths(
    l1: ArrayLike, l2: ArrayLike, l3: ArrayLike, length: float, routing_radius: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The paper's inverse (8)-(9) for three wires at 0, 120, 240 deg, as the errata correct it.

    ``theta = sqrt(D1^2 + (D2 - D3)^2 / 3) / r``, ``beta = atan2((D2 - D3) / sqrt(3), D1)``
    with ``Di = l - li``. Printed (9) does not return theta; (8) loses the quadrant of beta.
    """
    d1, d2, d3 = (length - np.asarray(li, float) for li in (l1, l2, l3))
    theta = np.sqrt(d1**2 + (d2 - d3) ** 2 / 3.0) / routing_radius
    beta = np.where(theta > 0, np.arctan2((d2 - d3) / math.sqrt(3.0), d1), 0.0)
    return theta, beta
