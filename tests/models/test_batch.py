"""solve_batch on every model: each row is the single solve of that row (to 1e-9 m).

The fast paths (cosserat's numba kernel in threads, disk's threads, constant_curvature's closed
form — tested in its own file too) must give what ``Model.solve`` gives, flags and reasons
included; bad input is refused for the whole batch.
"""

from __future__ import annotations

import numpy as np
import pytest

import activecath as ac


def _rows(B, n):
    base = np.zeros(n)
    base[0], base[-1] = 3.0, 1.0
    return base[None, :] * np.linspace(0.2, 1.2, B)[:, None]


@pytest.mark.parametrize("name", ["cosserat", "disk", "large_deflection", "multibody"])
def test_batch_rows_are_single_solves(name):
    model = ac.get_model(name, "two_section" if name != "large_deflection" else "liu2020")
    n = model.catheter.wire_count
    B = 40 if name in ("cosserat", "disk") else 6
    T = _rows(B, n)
    F = np.zeros((B, 3))
    if model.capabilities.tip_force:
        F[:, 1] = np.linspace(0.0, 0.05, B)
    batch = model.solve_batch(tensions=T, tip_forces=F)
    assert len(batch) == B and batch.converged.all()
    for b in range(0, B, max(1, B // 7)):
        single = model.solve(ac.Actuation(tensions=T[b], tip_force=F[b]))
        _row_is_the_single_solve(batch, b, single)


def test_cosserat_batch_flags_and_pull_rows_like_single_solves():
    model = ac.get_model("cosserat", "liu2020")
    # a row the gate refuses (a fold at 1e9 N), a pull row (through solve), a plain row
    T = np.array([[2.0, 0.0, 0.0], [1e9, 0.0, 0.0], [3.0, 0.0, 1.0]])
    batch = model.solve_batch(tensions=T)
    assert batch.converged.tolist() == [True, False, True]
    assert batch.reasons[1] and batch.reasons[0] == batch.reasons[2] == ""
    pulled = model.solve_batch(displacements=[[1e-3, np.nan, np.nan], [1.2e-3, np.nan, np.nan]])
    single = model.solve(ac.Actuation(displacements=[1.2e-3, np.nan, np.nan]))
    np.testing.assert_allclose(pulled.tip_positions[1], single.tip_position, atol=1e-9)
    np.testing.assert_allclose(pulled.tensions[1], single.wire_tensions, rtol=1e-7)


def test_batch_input_is_checked_for_the_whole_batch():
    model = ac.get_model("cosserat", "liu2020")
    with pytest.raises(ac.ModelInputError, match="tensions must be >= 0"):
        model.solve_batch(tensions=[[1.0, -1.0, 0.0]])
    with pytest.raises(ac.ModelInputError, match="shape"):
        model.solve_batch(tensions=[[1.0, 0.0]])
    with pytest.raises(ac.ModelInputError, match="different batch sizes"):
        model.solve_batch(tensions=np.zeros((3, 3)), tip_forces=np.zeros((2, 3)))


def test_cosserat_pull_and_mixed_rows_run_in_the_kernel_and_equal_single_solves(monkeypatch):
    """Pull and mixed control go through the batch kernel (warm-started rows, the strategy's
    slack-wire rules): each row is the single solve of that row to 1e-9 m, slack flags
    included (wire 3 is let out late in the sweep and goes slack), and no row needs the full
    strategy here."""
    model = ac.get_model("cosserat", "two_section")
    n = model.catheter.wire_count
    B = 24
    D = np.full((B, n), np.nan)
    D[:, 0] = np.linspace(0.2e-3, 2.0e-3, B)
    D[:, 2] = np.linspace(0.6e-3, -1.5e-3, B)
    T = np.full((B, n), np.nan)
    T[:, 1] = np.linspace(0.0, 0.3, B)  # mixed: wire 2 under tension control
    T[:, 4] = 0.2
    singles = [model.solve(ac.Actuation(displacements=D[b], tensions=T[b])) for b in range(B)]
    calls = []
    solve = type(model).solve
    monkeypatch.setattr(type(model), "solve", lambda self, *a, **k: calls.append(1) or solve(self, *a, **k))
    batch = model.solve_batch(displacements=D, tensions=T)
    assert not calls  # every row settled in the kernel
    slack = [s.wire_slack[2] for s in singles]
    assert any(slack) and not all(slack)
    for b, single in enumerate(singles):
        assert batch.converged[b] == single.info.converged
        np.testing.assert_array_equal(batch.slack[b], single.wire_slack)
        np.testing.assert_allclose(batch.tensions[b], single.wire_tensions, atol=1e-7)
        _row_is_the_single_solve(batch, b, single)


def _fast_lane_actuations(n, L):
    from activecath.models.actuation import WireFriction

    s = np.linspace(0.0, L, 41)
    fr = WireFriction(sliding=np.where(np.arange(n) % 2 == 0, 1.0, -1.0), coefficients=np.full(n, 0.2), s=s,
                      wrap=0.8 * s / L)
    d = np.full(n, np.nan)
    d[0] = 0.006 * L
    mixed_d = d.copy()
    mixed_d[2] = 0.002 * L
    mixed_t = np.where(np.isnan(mixed_d), 0.0, np.nan)
    mixed_t[1] = 0.4
    t = np.zeros(n)
    t[0] = 1.5
    g = np.array([0.0, -9.81, 0.0])
    return {
        "pull": ac.Actuation(displacements=d),
        "mixed": ac.Actuation(displacements=mixed_d, tensions=mixed_t, tip_force=[0.0, 0.02, 0.0]),
        "tension+gravity": ac.Actuation(tensions=t, gravity=g),
        "pull+gravity": ac.Actuation(displacements=d, gravity=g),
        "tension+friction": ac.Actuation(tensions=t, wire_friction=fr),
        "pull+friction": ac.Actuation(displacements=d, wire_friction=fr),
        "mixed+friction+gravity": ac.Actuation(displacements=mixed_d, tensions=mixed_t, gravity=g, wire_friction=fr),
    }


@pytest.mark.parametrize("case", ["pull", "mixed", "tension+gravity", "pull+gravity", "tension+friction",
                                  "pull+friction", "mixed+friction+gravity"])
def test_cosserat_fast_lane_is_the_full_strategy(monkeypatch, case):
    """Single solves of every control, with gravity and wire friction, go through the
    strategy's numba row driver (one row: the fast lane) and give what the Python strategy
    gives (the lane switched off): to 1e-9 m, same flags, slack wires and tensions; cold and
    warm started (the warm state of one solve starts the next, nearby one)."""
    cat = ac.load_design("two_section")  # its backbone has a density: gravity acts
    model = ac.get_model("cosserat", cat)
    act = _fast_lane_actuations(cat.wire_count, cat.length)[case]
    nearby = ac.Actuation(displacements=None if act.displacements is None else act.displacements * 1.05,
                          tensions=act.tensions if act.displacements is not None else act.tensions * 1.05,
                          tip_force=act.tip_force, gravity=act.gravity, wire_friction=act.wire_friction)
    fast = model.solve(act)
    fast_warm = model.solve(nearby, initial_guess=fast)
    for shape in (fast, fast_warm):
        assert shape.info.extra["attempts"] == ["two levels in one kernel call"]
    monkeypatch.setattr(type(model), "_fast_lane", lambda self, *a, **k: None)
    full = model.solve(act)
    full_warm = model.solve(nearby, initial_guess=full)
    for a, b in ((fast, full), (fast_warm, full_warm)):
        assert a.info.converged == b.info.converged and a.info.converged
        np.testing.assert_array_equal(a.wire_slack, b.wire_slack)
        np.testing.assert_allclose(a.positions, b.positions, atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.wire_displacements, b.wire_displacements, atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.wire_tensions, b.wire_tensions, atol=1e-7, rtol=0)
        assert a.max_strain == pytest.approx(b.max_strain, rel=1e-6)
        assert a.info.warnings == b.info.warnings
        assert a.info.extra["active_set_rounds"] == b.info.extra["active_set_rounds"]


def _row_is_the_single_solve(batch, b, single):
    """Row ``b`` of a batch against the single solve of the same actuation: pose, bends, wire
    lengths and displacements to 1e-9 m (rotations and angles 1e-8), strain and warnings."""
    np.testing.assert_allclose(batch.tip_positions[b], single.tip_position, atol=1e-9)
    np.testing.assert_allclose(batch.tip_rotations[b], single.tip_rotation, atol=1e-8)
    np.testing.assert_allclose(batch.bending_angles[b], single.bending_angles, atol=1e-8)
    np.testing.assert_allclose(batch.wire_lengths[b], single.wire_lengths, atol=1e-9)
    np.testing.assert_allclose(batch.displacements[b], single.wire_displacements, atol=1e-9)
    assert batch.max_strain[b] == pytest.approx(single.max_strain, rel=1e-6)
    assert batch.warnings[b] == single.info.warnings
