"""Wire friction with history: the capstan profile, the loop width, stick, and mu = 0 exactly.

Independent references (derived here, not by the code under test):

- Distributed friction ``d tau / ds = -mu tau |kappa|`` on a wire pulled toward its puller
  integrates to the capstan law ``tau(s) = tau_p exp(-mu theta(s))`` (Euler-Eytelwein; Till,
  Aloi & Rucker, IJRR 38(7) 2019, Sec. 5.2.1).
- A tension-loaded wire parallel to a planar-bending rod stays along the tangent (offset r
  along x, curvature about y: ``u x r`` is along z), so the backbone carries the moment
  ``tau(s) r`` and ``kappa(s) = tau(s) r / EI``: the tip angle is
  ``(r / EI) * integral tau(s) ds``.
- Loop width: with ``theta(s) = theta s / L`` (a constant-curvature wrap) and pull ``u = r theta
  + c tau_p``, loading has ``theta = (r tau_p L / EI) g(mu theta)`` and unloading ``g(-mu theta)``
  with ``g(a) = (1 - exp(-a)) / a``; since ``a / (1 - exp(-a)) - a / (exp(a) - 1) = a``, at equal
  tip angle the pulls differ by ``c mu EI theta^2 / (r L)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import activecath as ac
from activecath.models.base import WireFriction
from activecath.models.history import FrictionState, replay_rows, wrap_angles

DESIGN = Path(__file__).parents[1] / "data" / "one_section_friction.toml"


@pytest.fixture(scope="module")
def cat():
    return ac.load_design(DESIGN)


@pytest.fixture(scope="module")
def model(cat):
    return ac.get_model("cosserat", cat)


def _tip_angle(shape):
    return float(np.arccos(np.clip(shape.rotations[-1][2, 2], -1.0, 1.0)))


def test_capstan_profile_is_the_closed_form():
    # tau(s) / tau_p = exp(-sigma mu theta(s)), theta interpolated in the table
    fr = WireFriction(sliding=[1.0, -1.0], coefficients=[0.2, 0.3], s=[0.0, 0.1], wrap=[0.0, 1.0])
    got = fr.factors(np.array([0.0, 0.05, 0.1]))
    want = np.exp(-np.outer([0.0, 0.5, 1.0], [0.2, -0.3]))
    np.testing.assert_allclose(got, want, rtol=1e-15)


@pytest.mark.parametrize("sliding", [1.0, -1.0])
def test_tip_angle_follows_the_capstan_tension_profile(model, cat, sliding):
    # a given wrap profile theta(s) = 1.2 s / L and mu = 0.3: the tip angle is the integral of
    # kappa = tau(s) r / EI (module docstring), tau_p = 0.05 N (small: extension and shear negligible)
    L, r, EI, mu, tau_p = cat.length, 4e-3, cat.backbone.bending_stiffness, 0.3, 0.05
    s = np.linspace(0.0, L, 201)
    fr = WireFriction(sliding=[sliding, 1.0, 1.0], coefficients=[mu, 0.0, 0.0], s=s, wrap=1.2 * s / L)
    shape = model.solve(ac.Actuation(tensions=[tau_p, 0.0, 0.0], wire_friction=fr))
    a = sliding * mu * 1.2
    want = r * tau_p / EI * L * (1.0 - np.exp(-a)) / a
    # the model takes each gap's tension at its midpoint (2.5 mm gaps): midpoint-rule error ~1e-5
    assert _tip_angle(shape) == pytest.approx(want, rel=2e-4)
    plain = model.solve(ac.Actuation(tensions=[tau_p, 0.0, 0.0]))
    assert _tip_angle(plain) == pytest.approx(r * tau_p / EI * L, rel=2e-4)
    assert (_tip_angle(shape) < _tip_angle(plain)) == (sliding > 0)


def _loop(model, mu, steps=60, top=6e-3):
    up = np.linspace(0.0, top, steps)
    path = np.concatenate([up, up[::-1][1:]])
    pulls = np.column_stack([path, np.full_like(path, -1e-3), np.full_like(path, -1e-3)])
    rows = list(replay_rows(model, pulls, friction=np.array([mu, 0.0, 0.0])))
    assert all(r.shape.info.converged for r in rows)
    return path, rows, steps


def test_zero_friction_is_the_frictionless_model_exactly(model):
    path, rows, _ = _loop(model, 0.0, steps=12)
    guess = None
    for u, row in zip(path, rows, strict=True):
        plain = model.solve(ac.Actuation(displacements=[u, -1e-3, -1e-3]), initial_guess=guess, on_failure="flag")
        guess = plain
        assert np.array_equal(plain.positions, row.shape.positions)
        assert np.array_equal(plain.wire_tensions, row.shape.wire_tensions)


def test_loading_and_unloading_differ_at_equal_pulls(model):
    path, rows, n = _loop(model, 0.2, steps=30)
    k = n // 2  # the same pull on the way up (k) and down (2 n - 2 - k)
    assert path[k] == path[2 * n - 2 - k]
    # unloading: the puller's tension is lower (less stretch), so the bend is larger
    # (about c mu EI theta^2 / (r L) / (r + c EI / (r L)) = 0.017 rad by the module's closed form)
    gap = _tip_angle(rows[2 * n - 2 - k].shape) - _tip_angle(rows[k].shape)
    assert 0.01 < gap < 0.025
    assert np.linalg.norm(rows[k].shape.positions[-1] - rows[2 * n - 2 - k].shape.positions[-1]) > 2e-5
    # and without friction the two are the same shape
    _, rows0, _ = _loop(model, 0.0, steps=30)
    assert abs(_tip_angle(rows0[2 * n - 2 - k].shape) - _tip_angle(rows0[k].shape)) < 1e-9


def test_reversal_sticks_then_slips(model, cat):
    path, rows, n = _loop(model, 0.2, steps=30)
    stuck = [bool(r.friction.stuck[0]) for r in rows]
    assert not any(stuck[:n])  # loading slides
    assert stuck[n]  # the first step back sticks: the shape holds
    np.testing.assert_allclose(rows[n].shape.positions[-1], rows[n - 1].shape.positions[-1], atol=1e-9)
    assert not stuck[-1]  # and the wire slides again further down
    assert rows[-5].friction.sliding[0] == -1.0


def test_loop_width_matches_the_closed_form(model, cat):
    mu, r, EI, L = 0.1, 4e-3, cat.backbone.bending_stiffness, cat.length
    c = cat.wire_compliances[0]
    path, rows, n = _loop(model, mu, steps=80, top=6e-3)
    theta = np.array([_tip_angle(row.shape) for row in rows])
    up_t, up_u = theta[:n], path[:n]
    down = [k for k in range(n, 2 * n - 1) if not rows[k].friction.stuck[0]]
    dn_t, dn_u = theta[down][::-1], path[down][::-1]
    probe = np.linspace(0.35, 0.6, 6) * up_t.max()
    width = np.interp(probe, up_t, up_u) - np.interp(probe, dn_t, dn_u)
    want = c * mu * EI * probe**2 / (r * L)
    # the closed form assumes a constant-curvature wrap and a linear rod; friction makes the
    # curvature vary along s by O(mu theta) ~ 5 %: agreement within 15 %
    np.testing.assert_allclose(width, want, rtol=0.15)


def test_friction_needs_a_model_that_takes_it(cat):
    disk = ac.get_model("constant_curvature", cat)
    with pytest.raises(ac.ModelInputError, match="wire friction"):
        next(replay_rows(disk, np.zeros((1, 3)), friction=np.full(3, 0.1)))
    with pytest.raises(ac.ModelInputError, match="friction must be"):
        next(replay_rows(disk, np.zeros((1, 3)), friction=np.full(3, -0.1)))


def test_wrap_angles_of_a_bent_shape(model, cat):
    shape = model.solve(ac.Actuation(tensions=[0.1, 0.0, 0.0]))
    np.testing.assert_allclose(wrap_angles(shape), _tip_angle(shape), rtol=1e-6)
    assert FrictionState.at_rest(cat).sliding.tolist() == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("name", ["cosserat", "disk"])
def test_series_compliance_takes_up_pull_in_both_models(cat, name):
    # pull = path shortening + series_compliance x tension (design key series_compliance_mm_per_n)
    model = ac.get_model(name, cat)
    shape = model.solve(ac.Actuation(displacements=[3e-3, np.nan, np.nan]))
    shortening = cat.wire_inside_lengths[0] - shape.wire_lengths[0]
    assert shape.wire_tensions[0] > 0.1
    assert 3e-3 - shortening == pytest.approx(2e-3 * shape.wire_tensions[0], rel=1e-6)


@pytest.mark.slow
def test_disk_friction_follows_the_loops_sliding_state(cat):
    # disk's own capstan at every hole, driven by the loop's sliding directions: with friction
    # the unloading branch sits above the loading one at equal pulls, as in cosserat
    disk = ac.get_model("disk", cat)
    up = np.linspace(0.0, 5e-3, 6)
    path = np.concatenate([up, up[::-1][1:]])
    pulls = np.column_stack([path, np.full_like(path, -1e-3), np.full_like(path, -1e-3)])
    rows = list(replay_rows(disk, pulls, friction=np.array([0.2, 0.0, 0.0])))
    assert all(r.shape.info.converged for r in rows)
    assert [r.friction.sliding[0] for r in rows] == [1.0] * 6 + [-1.0] * 5
    assert _tip_angle(rows[8].shape) > _tip_angle(rows[2].shape) + 1e-3  # same pull, 2 mm
