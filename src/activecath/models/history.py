"""The history-aware row loop: a quasi-static path of commands with wire friction that sticks.

Every model answers one command at a time; a robot's response to a pull depends on the path
that led there, because its wires rub on their routing. This loop is the one place that
carries that history from one row to the next, for every model, around the model's own solve
(warm-started from the previous row's shape).

Friction law (per wire i)
-------------------------
- A sliding wire's tension falls along its routing by the capstan law: at arc length s it is
  ``tau_p exp(-sigma mu theta(s))``, ``tau_p`` at the puller, ``sigma`` = +1 while the wire
  slides toward the puller (is being pulled) and -1 while it slides away (is released), ``mu``
  the wire's ``friction_coefficient`` and ``theta(s)`` the turning of the routing's tangent
  from the base to s. This is distributed Coulomb friction ``d tau / ds = -sigma mu tau
  |kappa|`` along the routing (Till, Aloi & Rucker, IJRR 38(7) 2019, Sec. 5.2.1), and the
  capstan (Euler-Eytelwein) law where a wire wraps. The model integrates the backbone with that
  tension profile (:class:`.base.WireFriction`; ``cosserat``: constant per gap between disks);
  ``theta(s)`` is the previous row's (a row changes it little).
- The wire stretches by ``c tau_p`` (``c`` = ``Catheter.wire_compliances``, the stretch lumped
  at the puller's tension), so a sliding pull-controlled wire is the model's own pull control.
- Stick: where the command reverses (or after a reversal) the wire first sticks in its routing:
  its inside length holds (pull control at the last path shortening with zero compliance,
  ``Actuation.wire_compliances``; the tension profile keeps its last direction) while the
  puller's tension changes by ``delta pull / c``. It slips again, in the direction of the
  change, once ``tau_p`` leaves ``[tau_d exp(-mu theta), tau_d exp(+mu theta)]`` (``tau_d`` its
  tension where it ends, ``theta`` its total wrap): the tension difference overcomes friction.
  A wire without compliance (``c = 0``) cannot stick elastically and always slides.
- With ``mu = 0`` every row is exactly the model's frictionless pull-control solve from the
  previous row's shape.

The loading/unloading loop of one wire follows in closed form where the backbone's response is
linear (``tau_d = k s`` for path shortening ``s``): at equal ``tau_d`` the pull while loading
exceeds the pull while unloading by ``c tau_d (exp(mu theta) - exp(-mu theta)) = 2 c tau_d
sinh(mu theta)`` (the tensions at the puller on the two branches), and a reversal sticks for a
pull change of ``c tau_d (exp(mu theta) - exp(-mu theta))``.

Tension-controlled wires are given at the puller, with the profile of the sign of their last
change.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .base import Actuation, Model, ModelInputError, Shape, WireFriction

__all__ = ["FrictionState", "Row", "replay_rows", "turning", "wrap_angles"]

#: A command change below this (m or N) is a hold.
_HOLD = 1e-12
#: Points of the tension-profile grid over the catheter.
_GRID = 257


@dataclass(frozen=True, slots=True, kw_only=True)
class FrictionState:
    """Every wire's friction state after a row, carried to the next.

    Parameters
    ----------
    sliding : ndarray (n_wires,)
        Direction of the tension profile: +1 toward the puller (pulled), -1 away (released).
    stuck : ndarray of bool (n_wires,)
        The wire sticks in its routing (its inside length holds).
    command : ndarray (n_wires,)
        The row's command (m for pulls, N for tensions; NaN for a free wire or before any row).
    puller_tension, end_tension : ndarray (n_wires,)
        N, at the puller and where the wire ends.
    shortening : ndarray (n_wires,)
        Path shortening inside the catheter, m.
    wrap : ndarray (n_wires,)
        Total wrap angle of each wire's routing, rad.
    s : ndarray (m,)
        Arc lengths, m (a fixed grid over the catheter).
    turning : ndarray (m, n_wires)
        Each wire's routing turning from the base along ``s``, rad, in this row's shape: the
        tension profile of a wire that slides in the next row.
    profile : ndarray (m, n_wires)
        The turning this row's solve used: a wire that sticks in the next row keeps it (the
        shape it stuck in holds).
    """

    sliding: NDArray[np.float64]
    stuck: NDArray[np.bool_]
    command: NDArray[np.float64]
    puller_tension: NDArray[np.float64]
    end_tension: NDArray[np.float64]
    shortening: NDArray[np.float64]
    wrap: NDArray[np.float64]
    s: NDArray[np.float64]
    turning: NDArray[np.float64]
    profile: NDArray[np.float64]

    @classmethod
    def at_rest(cls, catheter) -> FrictionState:
        """Straight, unloaded, every wire about to be pulled (loading from rest)."""
        n = catheter.wire_count
        zero = np.zeros(n)
        return cls(sliding=np.ones(n), stuck=np.zeros(n, dtype=bool), command=np.full(n, np.nan),
                   puller_tension=zero, end_tension=zero, shortening=zero, wrap=zero,
                   s=np.linspace(0.0, catheter.length, _GRID), turning=np.zeros((_GRID, n)),
                   profile=np.zeros((_GRID, n)))


@dataclass(frozen=True, slots=True)
class Row:
    """One solved row: the shape and the friction state it leaves."""

    shape: Shape
    friction: FrictionState


def turning(shape: Shape) -> NDArray[np.float64]:
    """Turning of the backbone's tangent from the base along ``shape.s``, rad (non-decreasing):
    the sum of the angles between consecutive tangents (the rotations' z axes)."""
    t = shape.rotations[:, :, 2]
    step = np.arccos(np.clip(np.einsum("ij,ij->i", t[1:], t[:-1]), -1.0, 1.0))
    return np.concatenate([[0.0], np.cumsum(step)])


def wrap_angles(shape: Shape) -> NDArray[np.float64]:
    """Total turning of each wire's routing from the base to its end disk, rad, shape (n_wires,)
    (the routing's tangent taken as the backbone's)."""
    return np.interp(shape.catheter.wire_inside_lengths, shape.s, turning(shape))


def _directions(delta: NDArray[np.float64], previous: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sliding direction from a command change; a hold keeps the previous one."""
    return np.where(delta > _HOLD, 1.0, np.where(delta < -_HOLD, -1.0, previous))


def replay_rows(
    model: Model,
    pulls: NDArray[np.float64],
    tensions: NDArray[np.float64] | None = None,
    *,
    friction: NDArray[np.float64] | None = None,
    start: FrictionState | None = None,
    initial_guess: Shape | None = None,
    on_row: Callable[[int], None] | None = None,
    gravity: NDArray[np.float64] | None = None,
) -> Iterator[Row]:
    """Solve a path of commands in order, carrying every wire's friction state (module docs).

    Parameters
    ----------
    model : Model
        Any model with pull control; with friction it must accept ``Actuation.wire_friction``
        (``cosserat``, ``disk``); wires stick only in a model that also accepts
        ``Actuation.wire_compliances`` (``cosserat``), elsewhere they always slide.
    pulls : ndarray, shape (n_rows, n_wires)
        Pulls given to the model, m (NaN = not pull-controlled).
    tensions : ndarray, shape (n_rows, n_wires), optional
        Tensions at the puller, N (NaN = not tension-controlled).
    friction : ndarray (n_wires,), optional
        Friction coefficient of each wire; default the design's ``friction_coefficient``.
    start : FrictionState, optional
        The state before the first row (default :meth:`FrictionState.at_rest`).
    initial_guess : Shape, optional
        Warm start of the first row.
    gravity : ndarray (3,), optional
        Gravitational acceleration in the base frame, m/s^2, the same in every row
        (``Actuation.gravity``; the design needs a backbone density).

    Yields
    ------
    Row
        Per row, in order; a row that does not converge is flagged in its ``shape.info`` (the
        next row then starts from the last converged one).
    """
    cat = model.catheter
    n = cat.wire_count
    pulls = np.asarray(pulls, dtype=np.float64)
    tensions = np.full_like(pulls, np.nan) if tensions is None else np.asarray(tensions, dtype=np.float64)
    if pulls.ndim != 2 or pulls.shape[1] != n or tensions.shape != pulls.shape:
        raise ModelInputError(f"replay: pulls and tensions must be (n_rows, {n}) arrays, got {pulls.shape} "
                              f"and {tensions.shape}")
    mu = np.array([w.friction_coefficient for w in cat.wires]) if friction is None else np.asarray(friction, float)
    if mu.shape != (n,) or np.any(~np.isfinite(mu)) or np.any(mu < 0):
        raise ModelInputError(f"replay: friction must be {n} finite numbers >= 0, got {mu!r}")
    comp = cat.wire_compliances
    frictional = bool(np.any(mu > 0))
    caps = model.capabilities
    if frictional and not caps.wire_friction:
        raise ModelInputError(
            f"model {model.name!r} cannot take the replay's wire friction (it does not accept "
            f"Actuation.wire_friction); use model 'cosserat' or 'disk', or friction_coefficient = 0"
        )
    # stick needs a per-solve compliance (the held inside length); without it wires always slide
    can_stick = caps.wire_compliances
    state = FrictionState.at_rest(cat) if start is None else start
    guess = initial_guess
    for k in range(pulls.shape[0]):
        row = _solve_row(model, pulls[k], tensions[k], state, guess, mu, comp, frictional, can_stick, gravity)
        state = row.friction
        if row.shape.info.converged:
            guess = row.shape
        if on_row is not None:
            on_row(k)
        yield row


def _solve_row(model, pull, tension, state: FrictionState, guess, mu, comp, frictional, can_stick=True,
               gravity=None) -> Row:
    held = np.isfinite(pull)
    pulled = np.isfinite(tension)
    command = np.where(held, pull, np.where(pulled, tension, np.nan))
    previous = np.where(np.isfinite(state.command), state.command, command)
    delta = np.nan_to_num(command - previous)
    if not frictional:
        # the frictionless loop is the model's own solve, warm-started, and nothing else
        shape = model.solve(Actuation(displacements=np.where(held, pull, np.nan),
                                      tensions=np.where(pulled, tension, np.nan), gravity=gravity),
                            initial_guess=guess, on_failure="flag")
        tau = np.nan_to_num(shape.wire_tensions)
        return Row(shape, replace(state, sliding=_directions(delta, state.sliding), command=command,
                                  puller_tension=tau, end_tension=tau,
                                  shortening=np.where(held, pull - comp * tau, 0.0)))
    direction = _directions(delta, state.sliding)
    capstan = np.exp(mu * state.wrap)
    elastic = comp > 0
    # a wire that keeps sliding the same way slides on; one that reverses, or was stuck, first
    # tries to stick (its puller tension moves by delta / c; needs c > 0)
    trial = can_stick & held & elastic & (mu > 0) & (state.stuck | (direction != state.sliding))
    tau_p_trial = state.puller_tension + delta / np.where(elastic, comp, 1.0)
    upper, lower = state.end_tension * capstan, state.end_tension / capstan
    slips_up = trial & (tau_p_trial > upper)
    slips_down = trial & (tau_p_trial < lower)
    stuck = trial & ~slips_up & ~slips_down
    sliding = np.where(stuck, state.sliding, np.where(slips_up, 1.0, np.where(slips_down, -1.0, direction)))
    for _ in range(2):  # a stuck wire that the backbone's motion pushes out of its cone slides
        profile = np.where(stuck[None, :], state.profile, state.turning)
        shape = model.solve(
            Actuation(displacements=np.where(stuck, state.shortening, np.where(held, pull, np.nan)),
                      tensions=np.where(pulled, tension, np.nan),
                      wire_compliances=np.where(stuck, 0.0, comp) if np.any(stuck) else None,
                      wire_friction=WireFriction(sliding=sliding, coefficients=mu, s=state.s, wrap=profile),
                      gravity=gravity),
            initial_guess=guess, on_failure="flag")
        tau_m = np.nan_to_num(shape.wire_tensions)
        tau_d = tau_m * np.exp(-sliding * mu * state.wrap)
        tau_p = np.where(stuck, np.maximum(tau_p_trial, 0.0), tau_m)
        above = stuck & (tau_p > tau_d * capstan * (1 + 1e-9))
        below = stuck & (tau_p < tau_d / capstan * (1 - 1e-9))
        if not np.any(above | below):
            break
        sliding = np.where(above, 1.0, np.where(below, -1.0, sliding))
        stuck = stuck & ~(above | below)
    else:
        tau_p = np.where(stuck, np.maximum(tau_p_trial, 0.0), tau_m)
    if shape.info.converged:
        turn = turning(shape)  # once for both: the profile grid and the wraps (wrap_angles' rule)
        fresh = np.interp(state.s, shape.s, turn)
        turn_new = np.repeat(fresh[:, None], len(mu), axis=1)
        wrap_new = np.where(stuck, state.wrap, np.interp(shape.catheter.wire_inside_lengths, shape.s, turn))
    else:
        turn_new, wrap_new = state.turning, state.wrap
    shortening = np.where(stuck, state.shortening, np.where(held, pull - comp * tau_p, 0.0))
    return Row(shape, FrictionState(sliding=sliding, stuck=stuck, command=command, puller_tension=tau_p,
                                    end_tension=tau_d, shortening=shortening, wrap=wrap_new, s=state.s,
                                    turning=turn_new, profile=profile))
