"""Task-space inverse kinematics (activecath.kinematics.ik): reach, least tension, unreachable targets, paths.

Reachable targets are the tips of forward solves of seeded random tensions; every answer is
checked by an independent forward solve (a fresh model instance, solved cold) of the tensions
it returns. Least tension is checked against an independent optimizer (scipy's SLSQP) on the
linear beam law written out here from the design's numbers, and by the first-order optimality
conditions of min ||tau|| on the solution set. Speed claims live in benchmarks/bench_ik.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize

import activecath as ac
from activecath import Actuation
from activecath.cli import app as cli
from activecath.kinematics import ik
from activecath.models.base import ModelInputError


def _reachable(model, count: int, seed: int, fraction: float = 0.4):
    """Tensions (count, n) and the tips their forward solves give: seeded random tensions up to
    ``fraction`` of the tension that bends the catheter by 180 deg with one wire."""
    cat = model.catheter
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.0, fraction, (count, cat.wire_count)) * 180.0 * cat.tension_per_degree
    return T, np.array([model.solve(Actuation(tensions=t)).tip_position for t in T])


def _independent_tip(name: str, design: str, tensions) -> np.ndarray:
    return ac.get_model(name, design).solve(Actuation(tensions=tensions)).tip_position


def _assert_reached(result, target, name, design, bound):
    assert result.success, result.reason
    assert result.reason == "converged"
    assert result.position_error <= 1e-6
    assert np.all(result.tensions >= 0.0) and np.all(result.tensions <= bound + 1e-12)
    L = ac.load_design(design).length
    # the model's own tolerance (1e-6 L for the rods) on top of the 1 um of the IK
    assert np.linalg.norm(_independent_tip(name, design, result.tensions) - target) <= 1e-6 + 1e-6 * L
    assert result.shape is not None and result.shape.info.converged


CASES = [
    ("constant_curvature", "liu2020", 6),
    ("constant_curvature", "two_section", 6),
    ("constant_curvature", "liu2020_two_units", 4),
    ("cosserat", "liu2020", 3),
    pytest.param("cosserat", "two_section", 2, marks=pytest.mark.slow),
    pytest.param("cosserat", "liu2020_two_units", 1, marks=pytest.mark.slow),
    pytest.param("disk", "liu2020", 1, marks=pytest.mark.slow),
    pytest.param("large_deflection", "liu2020", 1, marks=pytest.mark.slow),
    pytest.param("multibody", "liu2020", 1, marks=pytest.mark.slow),
]


@pytest.mark.parametrize(("name", "design", "count"), CASES)
def test_reaches_seeded_random_reachable_targets(name, design, count):
    model = ac.get_model(name, design)
    _, targets = _reachable(model, count, seed=11)
    bound = ik.default_max_tensions(model.catheter)
    for target in targets:
        result = ik.solve(model, position=target)
        _assert_reached(result, target, name, design, bound)


def _linear_bend_matrix(cat) -> np.ndarray:
    """Bend vector per newton of each wire of a one-section catheter by the linear beam law
    (constant moment tau r over the flexible length, Rucker & Webster 2011), from the design."""
    EI = cat.backbone.material.youngs_modulus * math.pi * cat.backbone.outer_diameter**4 / 64.0
    L_flex = cat.flexible_lengths[0]
    return np.array([[w.routing_radius * L_flex / EI * math.cos(w.angle),
                      w.routing_radius * L_flex / EI * math.sin(w.angle)] for w in cat.wires]).T


def test_single_section_least_tension_against_an_independent_optimizer():
    """One section, three wires at 120 deg: every tip fixes the bend vector b, and the tensions
    that make b form a line (equal tension on all three adds nothing). ik must return the
    smallest ||tau||_2 >= 0 on that line, found here by trying every set of slack wires with
    the beam law written out above (the least-norm solution of each, the best feasible one)."""
    from itertools import combinations

    model = ac.get_model("constant_curvature", "liu2020")
    M = _linear_bend_matrix(model.catheter)
    T, targets = _reachable(model, 5, seed=3)
    for tau, target in zip(T, targets, strict=True):
        result = ik.solve(model, position=target)
        assert result.success, result.reason
        b = M @ tau  # the bend of the generating tensions: the target's
        best = None
        for k in range(3):
            for slack in combinations(range(3), k):
                taut = [i for i in range(3) if i not in slack]
                t = np.zeros(3)
                t[taut] = np.linalg.lstsq(M[:, taut], b, rcond=None)[0]
                if np.all(t >= -1e-12) and np.allclose(M @ t, b, atol=1e-12) and (
                        best is None or t @ t < best @ best):
                    best = t
        np.testing.assert_allclose(result.tensions, best, atol=1e-4)
        assert np.min(result.tensions) <= 1e-9  # the least-tension pair: one wire slack


def _kkt_residual(J: np.ndarray, tau: np.ndarray) -> tuple[float, float]:
    """First-order conditions of min ||tau||^2/2 s.t. p(tau) = target, tau >= 0 at tau:
    tau_F = J_F^T lambda on the taut wires, and -(J^T lambda)_i >= 0 on the slack ones.
    Returns (stationarity residual / ||tau||, largest sign violation / ||tau||)."""
    free = tau > 1e-9
    lam = np.linalg.lstsq(J[:, free].T, tau[free], rcond=None)[0]
    stationarity = np.linalg.norm(tau[free] - J[:, free].T @ lam) / np.linalg.norm(tau)
    violation = max(float(np.max((J[:, ~free].T @ lam), initial=0.0)), 0.0) / np.linalg.norm(tau)
    return stationarity, violation


def test_redundant_wires_take_least_tension_two_sections():
    """Six wires for a tip position: a three-dimensional set of tensions reaches each target;
    ik's answer must meet the first-order conditions of least ||tau||_2 on it (Jacobian from
    the model), and an independent optimizer started there must find no less tension."""
    model = ac.get_model("constant_curvature", "two_section")
    T, targets = _reachable(model, 4, seed=5)
    bound = ik.default_max_tensions(model.catheter)

    def tip(t):
        return model.solve(Actuation(tensions=np.clip(t, 0.0, None))).tip_position

    for tau, target in zip(T, targets, strict=True):
        result = ik.solve(model, position=target)
        assert result.success, result.reason
        assert np.linalg.norm(result.tensions) <= np.linalg.norm(tau) + 1e-9  # no co-contraction kept
        J = model.jacobian(Actuation(tensions=result.tensions), "tensions")[:3]
        stationarity, violation = _kkt_residual(J, result.tensions)
        assert stationarity < 1e-2 and violation < 1e-2
        refined = minimize(lambda t: 0.5 * t @ t, result.tensions, jac=lambda t: t, method="SLSQP",
                           constraints=[{"type": "eq", "fun": lambda t, p=target: (tip(t) - p) * 1e3}],
                           bounds=list(zip(np.zeros(6), bound, strict=True)), options={"ftol": 1e-12})
        if np.linalg.norm(tip(refined.x) - target) < 1e-8:
            assert np.linalg.norm(refined.x) >= np.linalg.norm(result.tensions) * (1 - 1e-3)


def test_rod_model_finds_the_co_contraction_the_target_needs():
    """For the Cosserat rod, equal tension on all three wires of liu2020 shortens the backbone:
    the third tension is not redundant, so a forward-solved target is reached only with the
    generating tensions themselves (the solution is unique)."""
    model = ac.get_model("cosserat", "liu2020")
    T, targets = _reachable(model, 2, seed=8)
    for tau, target in zip(T, targets, strict=True):
        result = ik.solve(model, position=target)
        assert result.success, result.reason
        np.testing.assert_allclose(result.tensions, tau, rtol=2e-3, atol=2e-3)


def test_target_beyond_the_length_returns_the_closest_shape_with_a_reason():
    model = ac.get_model("constant_curvature", "liu2020")
    L = model.catheter.length
    result = ik.solve(model, position=[0.0, 0.0, 1.3 * L])
    assert not result.success
    assert "not reachable" in result.reason and "mm from the target" in result.reason
    # the closest reachable tip to a point on the axis beyond the tip is the straight tip
    np.testing.assert_allclose(result.position, [0.0, 0.0, L], atol=1e-3 * L)
    assert result.position_error == pytest.approx(0.3 * L, rel=1e-3)
    assert result.shape is not None and result.shape.info.converged
    assert np.all(result.tensions >= 0.0)


def test_tension_bound_makes_a_target_unreachable_and_is_named():
    model = ac.get_model("constant_curvature", "liu2020")
    target = model.solve(Actuation(tensions=[8.0, 0.0, 0.0])).tip_position
    result = ik.solve(model, position=target, max_tension=2.0)
    assert not result.success
    assert np.all(result.tensions <= 2.0 + 1e-12)
    assert "wire 1" in result.reason and "maximum tension (2 N)" in result.reason
    assert result.position_error > 1e-3


def test_a_request_above_the_design_max_tension_is_refused_not_capped(two_section, capsys):
    # issue 22 item 8: 200 N against two_section's 125 N was lowered to 125 N without a word
    bound = ik.default_max_tensions(two_section)
    np.testing.assert_allclose(bound, 125.0)  # the design's max_tension_n
    model = ac.get_model("constant_curvature", two_section)
    target = model.solve(Actuation(tensions=[3.0, 0, 0, 0, 1.0, 0])).tip_position
    with pytest.raises(ModelInputError, match=r"max_tension 1e\+06 N for wire 1 is above its max_tension_n 125 N"):
        ik.solve(model, position=target, max_tension=1e6)
    result = ik.solve(model, position=target, max_tension=125.0)  # at the limit: fine
    assert result.success and np.all(result.tensions <= 125.0)
    code = cli.main(["ik", "two_section", "--tip", "0,0,390", "--max-tension-n", "200"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--max-tension-n 200: 200 N is above wire 1's max_tension_n 125 N in design 'two_section'" in err


def test_tip_direction_target_reached_on_two_sections():
    """Position and tangent from one forward solve of two_section: five conditions, four bend
    components per the constant-curvature model, so the pose is reachable exactly where it came
    from (a generic pose would not be)."""
    model = ac.get_model("constant_curvature", "two_section")
    shape = model.solve(Actuation(tensions=[4.0, 0.0, 1.0, 0.0, 2.0, 0.5]))
    target, tangent = shape.tip_position, shape.tip_rotation[:, 2]
    result = ik.solve(model, position=target, direction=3.0 * tangent)  # any length
    assert result.success, result.reason
    assert result.direction_error <= 1e-5
    tip = ac.get_model("constant_curvature", "two_section").solve(Actuation(tensions=result.tensions))
    assert np.arccos(np.clip(tip.tip_rotation[:, 2] @ tangent, -1, 1)) <= 1e-5


def test_unreachable_direction_is_a_weighted_compromise_with_its_error():
    """One section: the tip position fixes the tangent, so a position from one solve with the
    tangent of another cannot be met; the answer says by how much."""
    model = ac.get_model("constant_curvature", "liu2020")
    target = model.solve(Actuation(tensions=[4.0, 0.0, 0.0])).tip_position
    other = model.solve(Actuation(tensions=[0.0, 4.0, 0.0])).tip_rotation[:, 2]
    result = ik.solve(model, position=target, direction=other)
    assert not result.success
    assert result.direction_error > 1e-2 and "tangent" in result.reason


def _smooth_path(model, count: int, turns: float = 1.0) -> np.ndarray:
    """Tips of a smooth tension path: the bend direction turns around, its size breathing."""
    cat = model.catheter
    t = np.linspace(0.0, 2.0 * math.pi * turns, count)
    alpha = np.array([w.angle for w in cat.wires])
    amplitude = 0.3 * 180.0 * cat.tension_per_degree
    T = amplitude * np.maximum(0.0, np.cos(t[:, None] - alpha[None, :])) * (1.0 + 0.3 * np.sin(3 * t))[:, None]
    return np.array([model.solve(Actuation(tensions=row)).tip_position for row in T])


@pytest.mark.parametrize("name", ["constant_curvature", "cosserat"])
def test_track_follows_a_smooth_path_warm_started(name):
    model = ac.get_model(name, "liu2020")
    path = _smooth_path(model, 40, turns=0.25)  # 0.2 mm apart
    results = ik.track(model, path)
    assert len(results) == len(path)
    assert all(r.success for r in results), [r.reason for r in results if not r.success]
    # warm starts: after the first target, a step or two and the check (no cold start, no restart)
    assert max(r.searches for r in results[1:]) == 1
    assert np.median([r.evaluations for r in results[1:]]) <= 4
    for k in (1, 17, 39):
        tip = _independent_tip(name, "liu2020", results[k].tensions)
        assert np.linalg.norm(tip - path[k]) <= 1e-6 + 1e-6 * model.catheter.length


def test_track_in_chunks_side_by_side_matches_single_solves():
    """constant_curvature has a vectorized batch: a long path is solved in chunks side by side
    (ik.CHUNK targets each, warm-started along each chunk). Same answers as one by one."""
    model = ac.get_model("constant_curvature", "liu2020")
    path = _smooth_path(model, 3 * ik.CHUNK, turns=0.5)
    results = ik.track(model, path)
    assert all(r.success for r in results), [r.reason for r in results if not r.success]
    for k in (0, ik.CHUNK - 1, ik.CHUNK, 2 * ik.CHUNK + 5):
        single = ik.solve(model, position=path[k])
        np.testing.assert_allclose(results[k].tensions, single.tensions, atol=2e-3)  # 1 um of tip
        assert np.linalg.norm(_independent_tip("constant_curvature", "liu2020", results[k].tensions)
                              - path[k]) <= 1e-6
        assert results[k].shape.info.converged  # computed on first access


def test_track_recovers_after_an_unreachable_target():
    model = ac.get_model("constant_curvature", "liu2020")
    path = _smooth_path(model, 12)
    path[5] = [0.0, 0.0, 2.0 * model.catheter.length]
    results = ik.track(model, path)
    assert not results[5].success
    assert all(r.success for k, r in enumerate(results) if k != 5)


def test_warm_start_from_a_previous_result():
    model = ac.get_model("constant_curvature", "liu2020")
    _, targets = _reachable(model, 2, seed=2)
    first = ik.solve(model, position=targets[0])
    second = ik.solve(model, position=targets[1], initial=first)
    assert second.success and second.searches == 1
    again = ik.solve(model, position=targets[0], initial=first.tensions)
    assert again.success and again.evaluations <= 2


def test_result_is_one_line_and_its_json_contract():
    model = ac.get_model("constant_curvature", "liu2020")
    result = ik.solve(model, position=[0.0, 0.0, 2.0 * model.catheter.length])
    text = repr(result)
    assert "\n" not in text and text.startswith("IKResult(success=False")
    d = result.as_dict()
    for key in ("success", "wire_tensions_n", "wire_displacements_mm", "tip_position_mm", "position_error_mm",
                "iterations", "solve_time_ms", "reason"):
        assert key in d
    json.dumps(d, allow_nan=False)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"position": [0.0, 0.0]}, "position"),
    ({"position": [0.0, float("nan"), 0.02]}, "position"),
    ({"position": [0.0, 0.0, 0.02], "max_tension": -1.0}, "max_tension"),
    ({"position": [0.0, 0.0, 0.02], "max_tension": [1.0, 2.0]}, "max_tension"),
    ({"position": [0.0, 0.0, 0.02], "tolerance": 0.0}, "tolerance"),
    ({"position": [0.0, 0.0, 0.02], "direction": [0.0, 0.0, 0.0]}, "direction"),
    ({"position": [0.0, 0.0, 0.02], "initial": [1.0, -1.0, 0.0]}, "initial"),
    ({"position": [0.0, 0.0, 0.02], "method": "magic"}, "method"),
    ({"position": [0.0, 0.0, 0.02], "max_iterations": 0}, "max_iterations"),
])
def test_bad_input_names_the_field(kwargs, field):
    model = ac.get_model("constant_curvature", "liu2020")
    with pytest.raises(ModelInputError, match=field):
        ik.solve(model, **kwargs)


def test_track_needs_a_list_of_points():
    model = ac.get_model("constant_curvature", "liu2020")
    with pytest.raises(ModelInputError, match="positions"):
        ik.track(model, [0.0, 0.0, 0.02])
    assert ik.track(model, np.zeros((0, 3))) == []


def test_re_exported_from_the_package():
    import activecath

    assert activecath.kinematics.ik is ik
    assert activecath.IKResult is ik.IKResult


# --- the command ---------------------------------------------------------------------------------
def test_cli_ik_json_contract(capsys):
    model = ac.get_model("constant_curvature", "liu2020")
    target = model.solve(Actuation(tensions=[3.0, 1.0, 0.0])).tip_position * 1e3
    code = cli.main(["ik", "liu2020", "--tip", ",".join(f"{v:.9f}" for v in target), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"]
    for key in ("wire_tensions_n", "wire_displacements_mm", "tip_position_mm", "position_error_mm",
                "iterations", "solve_time_ms", "reason"):
        assert key in out
    assert out["position_error_mm"] <= 1e-3
    np.testing.assert_allclose(out["wire_tensions_n"], [3.0, 1.0, 0.0], atol=2e-3)  # 1 um of tip


def test_cli_ik_unreachable_exits_3_with_the_reason(capsys):
    code = cli.main(["ik", "liu2020", "--tip", "0,0,60"])
    out = capsys.readouterr().out
    assert code == 3 and "NOT REACHED" in out and "reason: target not reachable" in out


@pytest.mark.parametrize("argv", [
    ["ik", "liu2020", "--tip", "1,2"],
    ["ik", "liu2020", "--tip", "0,0,20", "--max-tension-n", "-3"],
    ["ik", "liu2020", "--tip", "0,0,20", "--out", "x.csv"],
    ["ik", "liu2020", "--path", "/nonexistent/path.csv"],
    ["ik", "liu2020", "--tip", "0,0,20", "--direction", "0,0,0"],
])
def test_cli_ik_bad_input_is_one_line_exit_2(argv, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err


def test_cli_ik_path_writes_csv_and_prints_the_rate(tmp_path, capsys):
    model = ac.get_model("constant_curvature", "liu2020")
    path = _smooth_path(model, 6) * 1e3
    csv_in = tmp_path / "path.csv"
    csv_in.write_text("x_mm,y_mm,z_mm\n" + "\n".join(",".join(f"{v:.9f}" for v in p) for p in path) + "\n")
    csv_out = tmp_path / "out.csv"
    code = cli.main(["ik", "liu2020", "--path", str(csv_in), "--out", str(csv_out)])
    printed = capsys.readouterr().out
    assert code == 0 and "6 of 6 targets reached" in printed and "targets/s" in printed
    lines = csv_out.read_text().splitlines()
    assert len(lines) == 7 and lines[0].startswith("target,x_mm,y_mm,z_mm,success,tension_1_n")
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm,z_mm\n1,2,three\n")
    assert cli.main(["ik", "liu2020", "--path", str(bad)]) == 2
    assert "line 2: z_mm = 'three' is not a number" in capsys.readouterr().err


def test_cli_ik_help_lists_the_command(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["ik", "--help"])
    assert exc.value.code == 0
    assert "--tip" in capsys.readouterr().out


# --- issue 22 items 2 and 4: poses made by forward solves are reached; least tension is least ---
def test_tangent_angle_is_accurate_near_zero_for_a_tangent_a_little_off_unit_length():
    from activecath.kinematics._ik_engine import angle_between

    d = np.array([[-0.9240083478953155, 0.0, 0.3823722963549614]])
    z = d * (1.0 - 3.3e-8)  # a solve_tip rotation is orthonormal to its integration's accuracy
    assert np.arccos(np.clip(d @ z.T, -1, 1))[0, 0] > 2e-4  # what arccos(d . z) made of it
    assert angle_between(d, z)[0] < 1e-12
    tilted = np.array([[math.sin(3e-6), 0.0, math.cos(3e-6)]])
    assert angle_between(np.array([[0.0, 0.0, 1.0]]), 2.0 * tilted)[0] == pytest.approx(3e-6, rel=1e-9)


@pytest.mark.parametrize(("design", "tensions"), [
    ("liu2020", [3.0, 0.5, 0.0]),
    pytest.param("two_section", [10.0, 0, 0, 0, 8.0, 0], marks=pytest.mark.slow),  # the pose
])
def test_a_pose_made_by_a_forward_solve_is_reached_by_the_rod(design, tensions):
    model = ac.get_model("cosserat", design)
    shape = model.solve(Actuation(tensions=tensions))
    result = ik.solve(model, position=shape.tip_position, direction=shape.tip_rotation[:, 2])
    assert result.success, result.reason
    assert result.position_error <= 1e-6 and result.direction_error <= 1e-5
    np.testing.assert_allclose(result.tensions, tensions, atol=1e-3)


@pytest.mark.slow
def test_a_path_of_poses_made_by_forward_solves_is_reached_by_the_rod():
    model = ac.get_model("cosserat", "two_section")  # before the fix: 4 of 6 reached
    s = np.linspace(0.0, 1.0, 6)
    T = np.zeros((6, 6))
    T[:, 0], T[:, 2], T[:, 4] = 4.0 + 6.0 * s, 0.5 * s, 8.0 * s
    shapes = [model.solve(Actuation(tensions=t)) for t in T]
    results = ik.track(model, [sh.tip_position for sh in shapes], [sh.tip_rotation[:, 2] for sh in shapes])
    assert [r.success for r in results] == [True] * len(T), [r.reason for r in results if not r.success]


def test_rod_least_tension_lands_on_the_generating_tensions():
    """liu2020, cosserat, the README's target: the tip of 3/1/0 N. Equal tension on the three
    wires only shortens the rod (a few um per N), so 3.22/1.22/0.22 N lies within the 1 um
    tolerance too; least ||tau|| with tau >= 0 puts the smallest tension at 0: 3/1/0 N."""
    model = ac.get_model("cosserat", "liu2020")
    for target in (model.solve(Actuation(tensions=[3.0, 1.0, 0.0])).tip_position,
                   np.array([3.0516, 1.0571, 24.709]) * 1e-3):  # as printed (4 decimals of mm)
        result = ik.solve(model, position=target)
        assert result.success, result.reason
        np.testing.assert_allclose(result.tensions, [3.0, 1.0, 0.0], atol=2e-3)


def test_least_tension_from_a_co_contracted_start():
    """Constant curvature, one section: the bend fixes the tensions up to the same value added
    to all three wires, so from 4/2/1 N the least-tension answer is 3/1/0 N (closed form)."""
    model = ac.get_model("constant_curvature", "liu2020")
    target = model.solve(Actuation(tensions=[3.0, 1.0, 0.0])).tip_position
    result = ik.solve(model, position=target, initial=[4.0, 2.0, 1.0])
    assert result.success, result.reason
    np.testing.assert_allclose(result.tensions, [3.0, 1.0, 0.0], atol=1e-4)


def test_cli_angle_tolerance_option(capsys, monkeypatch):
    seen = {}
    solve = ik.solve

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return solve(*args, **kwargs)

    monkeypatch.setattr(ik, "solve", spy)
    cli.main(["ik", "liu2020", "--tip", "3,1,24.5", "--direction", "0.2,0.1,1", "--angle-tolerance-deg", "0.5"])
    assert seen["direction_tolerance"] == pytest.approx(math.radians(0.5), rel=1e-12)
    cli.main(["ik", "liu2020", "--tip", "3,1,24.5", "--direction", "0.2,0.1,1"])
    assert seen["direction_tolerance"] == pytest.approx(1e-5, rel=1e-12)  # ik.solve's own default
    capsys.readouterr()
    code = cli.main(["ik", "liu2020", "--tip", "3,1,24.5", "--angle-tolerance-deg", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "--angle-tolerance-deg 0.0: must be > 0 and < 180 deg" in err


@pytest.mark.slow
def test_a_pose_past_180_deg_beyond_the_cold_starts_says_so():
    """two_section, wires 2 and 5: section 1 turns by 258 deg (a valid shape, with a warning).
    The cold starts (section turns up to 180 deg) hold no tip tangent near this pose's; an
    unreached solve says so rather than only "no step reduces the tip error any further"."""
    model = ac.get_model("cosserat", "two_section")
    shape = model.solve(Actuation(tensions=[0, 15.8, 0, 0, 10.5, 0]))
    assert any("past 180 deg" in w for w in shape.info.warnings)
    result = ik.solve(model, position=shape.tip_position, direction=shape.tip_rotation[:, 2])
    if not result.success:
        assert "the target lies beyond what the cold starts cover" in result.reason
        assert "start from a shape near the target" in result.reason
    # and started near it, it is reached
    near = ik.solve(model, position=shape.tip_position, direction=shape.tip_rotation[:, 2],
                    initial=[0, 15.9, 0, 0, 10.6, 0])
    assert near.success, near.reason


# --- issue 22 item 9: path files take comments; a partial direction is an error ---------------
def test_cli_ik_path_comments_and_partial_directions(tmp_path, capsys):
    model = ac.get_model("constant_curvature", "liu2020")
    tips = [model.solve(Actuation(tensions=t)).tip_position * 1e3 for t in ([1.0, 0, 0], [2.0, 0.5, 0])]
    rows = "\n".join(",".join(f"{v:.9f}" for v in p) for p in tips)
    commented = tmp_path / "commented.csv"
    commented.write_text(f"# two targets of liu2020, mm\n\nx_mm,y_mm,z_mm\n# the first\n{rows}\n")
    code = cli.main(["ik", "liu2020", "--path", str(commented), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["targets"] == 2 and out["reached"] == 2
    partial = tmp_path / "partial.csv"
    partial.write_text("# a tangent without dy, dz\nx_mm,y_mm,z_mm,dx\n1,2,24,0.1\n")
    assert cli.main(["ik", "liu2020", "--path", str(partial)]) == 2
    err = capsys.readouterr().err
    assert "line 2: direction column dy, dz missing: a direction needs all of dx,dy,dz (or none)" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("# comment\nx_mm,y_mm,z_mm\n1,2,three\n")
    assert cli.main(["ik", "liu2020", "--path", str(bad)]) == 2
    assert "line 3: z_mm = 'three' is not a number" in capsys.readouterr().err
