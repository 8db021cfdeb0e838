"""The backbone's own wrench and strains at reported states (the rod kernels' constitutive
law, :mod:`._rod_kernels`, read back from a state: what a Shape reports, not what a solve
iterates on)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ._rod_kernels import tendon_constitutive_newton

__all__ = ["backbone_strains", "backbone_wrench"]


@njit(cache=True, error_model="numpy")
def _strain_rows(nb, mb, tau, counts, offsets, kse, kbt, v, u):
    """:func:`tendon_constitutive_newton` for every row of :func:`backbone_strains` (v, u: first
    guesses in, solutions out; a row without tension keeps its first guess, which is exact)."""
    A = np.empty((6, 6))
    g = np.empty(6)
    vu = np.empty(6)
    for q in range(nb.shape[0]):
        loaded = False
        for i in range(counts[q]):
            if tau[q, i] != 0.0:
                loaded = True
        if not loaded:
            continue
        for a in range(3):
            vu[a] = v[q, a]
            vu[3 + a] = u[q, a]
        tendon_constitutive_newton(nb[q], mb[q], counts[q], tau[q], offsets, kse, kbt, vu, A, g)
        for a in range(3):
            v[q, a] = vu[a]
            u[q, a] = vu[3 + a]
    return v, u


def backbone_strains(states, tendon_counts, kse, kbt, offsets, tensions):
    """Backbone strains and own wrench at many states (vectorized numpy, for reporting).

    Solves the tendon constitutive system of the module docstring for every row by the one
    Newton of the hot loop (:func:`tendon_constitutive_newton`), from every tendon along the
    tangent. Row q uses the first ``tendon_counts[q]`` tendons.

    Parameters
    ----------
    states : ndarray (n, 18)
    tendon_counts : ndarray of int (n,)
    kse, kbt : ndarray (3,)
    offsets : ndarray (n_t, 3)
    tensions : ndarray (n_t,) or (n, n_t)
        One tension per tendon, or per row and tendon.

    Returns
    -------
    n_b, m_b : ndarray (n, 3)
        The backbone's own force and moment, base frame: with tendons the state's n, m are the
        total wrench and the backbone carries ``n - sum tau_i R t_i``,
        ``m - sum (R r_i) x tau_i R t_i``.
    v, u : ndarray (n, 3)
        Body-frame shear/extension strain and curvature/twist.
    """
    states = np.atleast_2d(states)
    n = states.shape[0]
    R = states[:, 3:12].reshape(n, 3, 3)
    nb = np.einsum("nji,nj->ni", R, states[:, 12:15])
    mb = np.einsum("nji,nj->ni", R, states[:, 15:18])
    nt = offsets.shape[0]
    active = np.arange(nt)[None, :] < np.asarray(tendon_counts)[:, None]
    tensions = np.asarray(tensions, dtype=np.float64)
    # one tension per tendon, or one per row and tendon (wire friction: tension varies along s)
    tau = np.where(active, tensions if tensions.ndim == 2 else tensions[None, :], 0.0)  # (n, n_t)
    e3 = np.array([0.0, 0.0, 1.0])
    # first guess: every tendon along the tangent
    v = (nb - tau.sum(axis=1)[:, None] * e3) / kse + e3
    u = (mb - np.einsum("nw,wk->nk", tau, np.cross(offsets, e3))) / kbt
    if nt and np.any(tau):
        counts = np.minimum(np.asarray(tendon_counts, dtype=np.int64), nt)
        v, u = _strain_rows(np.ascontiguousarray(nb), np.ascontiguousarray(mb), np.ascontiguousarray(tau), counts,
                            np.ascontiguousarray(offsets, dtype=np.float64), np.asarray(kse, dtype=np.float64),
                            np.asarray(kbt, dtype=np.float64), np.ascontiguousarray(v), np.ascontiguousarray(u))
    n_b = np.einsum("nij,nj->ni", R, kse * (v - e3))
    m_b = np.einsum("nij,nj->ni", R, kbt * u)
    return n_b, m_b, v, u


def backbone_wrench(y, kse, kbt, offsets, tensions):
    """:func:`backbone_strains` for one state ``y`` (18,): returns (n_b, m_b, v, u), each (3,)."""
    out = backbone_strains(np.asarray(y)[None, :], np.array([offsets.shape[0]]), kse, kbt,
                           offsets, tensions)
    return tuple(a[0] for a in out)
