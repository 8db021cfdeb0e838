"""``activecath navigate``: insertion along short phantoms in the multibody model, leaks, bad input.

The phantoms are short (16-17 mm) so that a navigation takes a second or two; the full LAD run of
the done-when check is run by hand (docs/vessels.md reports it). Checks are independent of the
navigation code where they can be: the geometry of a straight insertion is a closed form, the
disk rims are rebuilt here from the replayed shapes and measured against the vessel with its
own wall clearance, and the leak test at model level solves with the model's own static solver.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from activecath import Actuation, get_model, load_design
from activecath.cli.app import main
from activecath.design.files import catheter_to_toml
from activecath.models.multibody import LumenObstacle
from activecath.studies.vessels import Vessel, VesselError, design_for, save_vessel
from activecath.studies.vessels.navigate import NavigationOptions, navigate
from activecath.studies.vessels.navigation_files import FILES, load_navigation

MM = 1e-3
DEG = math.pi / 180
LUMEN_RADIUS = 1.6 * MM
PENETRATION_LIMIT = 0.05 * MM  # the criterion


def _straight() -> Vessel:
    s = np.arange(0.0, 16.0001, 0.5) * MM
    return Vessel(name="straight", points=np.c_[0 * s, 0 * s, s], radii=np.full(len(s), LUMEN_RADIUS))


def _curved(bend_radius: float = 15 * MM, angle_deg: float = 40.0, lead: float = 3 * MM) -> Vessel:
    """Straight lead-in, a circular arc of ``angle_deg`` (radius ``bend_radius``), straight lead-out."""
    points = [(0.0, 0.0, z) for z in np.arange(0.0, lead, 0.5 * MM)]
    theta = angle_deg * DEG
    for a in np.linspace(0.0, theta, int(math.ceil(bend_radius * theta / (0.5 * MM))) + 1):
        points.append((bend_radius * (1 - math.cos(a)), 0.0, lead + bend_radius * math.sin(a)))
    end, t = np.array(points[-1]), np.array([math.sin(theta), 0.0, math.cos(theta)])
    points += [tuple(end + k * 0.5 * MM * t) for k in range(1, int(round(lead / (0.5 * MM))) + 1)]
    pts = np.array(points)
    return Vessel(name="curved", points=pts, radii=np.full(len(pts), LUMEN_RADIUS))


@pytest.fixture(scope="module")
def phantoms(tmp_path_factory):
    """Both phantoms as files, with a design-for design for each (written and read back)."""
    folder = tmp_path_factory.mktemp("phantoms")
    out = {}
    for vessel in (_straight(), _curved()):
        result = design_for(vessel)
        assert result.feasible, result.reasons
        save_vessel(vessel, folder / f"{vessel.name}.json")
        catheter_to_toml(result.catheter, folder / f"{vessel.name}.toml")
        out[vessel.name] = (vessel, folder / f"{vessel.name}.json", folder / f"{vessel.name}.toml")
    return out


def _run(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured


def _rims(cat, shape, n=48):
    """Rim points of both faces of every disk (true cylinders), in the shape's frame."""
    phi = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    points = []
    for c, R, sec, (lo, hi) in zip(shape.disk_positions, shape.disk_rotations, cat.disk_sections, cat.disk_spans,
                                   strict=True):
        r = 0.5 * cat.sections[sec].disk_diameter
        for h in (-0.5 * (hi - lo), 0.5 * (hi - lo)):
            points.append(c + r * np.cos(phi)[:, None] * R[:, 0] + r * np.sin(phi)[:, None] * R[:, 1] + h * R[:, 2])
    return np.concatenate(points)


# --- navigations that reach -------------------------------------------------------------------
@pytest.mark.slow
def test_straight_phantom_cli_reaches_the_end_without_touching(phantoms, tmp_path, capsys):
    """A straight catheter on the axis of a straight lumen wider than its disks touches nothing,
    and its inextensible backbone puts the tip exactly ``insertion`` along the path."""
    vessel, vessel_file, design_file = phantoms["straight"]
    out = tmp_path / "nav"
    code, captured = _run(["navigate", str(design_file), str(vessel_file), "--out", str(out), "--step-mm", "1",
                           "--json"], capsys)
    assert code == 0, captured.err
    d = json.loads(captured.out)
    for key in ("reached", "insertion_depth_mm", "max_wall_force_n", "max_penetration_mm", "max_strain", "steps",
                "reason"):
        assert key in d
    assert d["reached"] is True
    assert d["target_s_mm"] == pytest.approx(vessel.length / MM)
    assert d["max_wall_force_n"] == 0.0 and d["max_penetration_mm"] == 0.0
    assert d["max_strain"] == pytest.approx(0.0, abs=1e-9)
    assert d["steps"] == int(round(vessel.length / MM)) + 1  # 0, 1, ... 16 mm
    for kind, name in FILES.items():
        assert (out / name).is_file(), kind
    assert (out / FILES["figure"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / FILES["animation"]).read_bytes()[:6] in (b"GIF89a", b"GIF87a")

    replay = load_navigation(out)
    table = replay.table
    assert replay.steps == d["steps"] and len(table["step"]) == d["steps"]
    # Closed form: the tip sits on the axis at arc length = insertion depth.
    assert np.allclose(table["tip_s_mm"], table["insertion_mm"], atol=1e-6)
    assert np.allclose(table["tip_offset_mm"], 0.0, atol=1e-6)
    assert np.all(table["tension_1_n"] == 0.0)
    # Nothing touches: no push at the hub, no wall contacts (per step, in the JSON and the table).
    assert np.allclose(table["insertion_force_n"], 0.0, atol=1e-12) and d["max_insertion_force_n"] == 0.0
    assert all(c == {"s_mm": [], "force_n": []} for c in d["wall_contacts"]) and d["friction"] == 0.1
    import pyarrow.parquet as pq

    lists = pq.read_table(out / FILES["parquet"], columns=["contact_s_mm", "contact_force_n"]).to_pylist()
    assert len(lists) == d["steps"] and all(row == {"contact_s_mm": [], "contact_force_n": []} for row in lists)
    last = replay.shapes[-1]
    assert np.allclose(last.tip_position, vessel.position(vessel.length), atol=1e-9)


@pytest.mark.slow
def test_curved_phantom_reaches_the_end_inside_the_lumen(phantoms, tmp_path):
    vessel, _, design_file = phantoms["curved"]
    cat = load_design(design_file)
    result = navigate(cat, vessel, options=NavigationOptions(step=1 * MM))
    assert result.reached, result.reason
    assert result.tip_s[-1] >= vessel.length - result.options.reach_tolerance
    assert np.max(result.penetration) <= PENETRATION_LIMIT
    assert np.all(result.quasi_static)
    # Independent check of the rims on every step: rebuilt here, placed with the base pose,
    # measured with the vessel's own clearance (all of this phantom's steps past the ostium).
    for k, shape in enumerate(result.shapes):
        rims = result.to_vessel(k, _rims(cat, shape))
        past = vessel.nearest(rims)[0] > 0
        if np.any(past):
            assert float(np.min(vessel.wall_clearance(rims[past]))) >= -PENETRATION_LIMIT
    # The steering bent the catheter: at the end section by section as the path asks.
    assert np.max(result.required_bends[-1]) > 10 * DEG
    assert np.allclose(result.achieved_bends[-1], result.required_bends[-1], atol=3 * DEG)


@pytest.mark.slow
def test_a_catheter_shorter_than_the_path_enters_with_its_base_on_the_centreline(phantoms):
    """Past ``insertion = L`` the base follows the centreline (a passive shaft behind it)."""
    _, _, design_file = phantoms["curved"]
    cat = load_design(design_file)
    longer = _curved(lead=8 * MM)  # 10 mm longer than the design
    result = navigate(cat, longer, options=NavigationOptions(step=1 * MM))
    assert result.reached, result.reason
    assert np.max(result.penetration) <= PENETRATION_LIMIT
    inside = result.insertion > cat.length + 1e-9
    assert np.count_nonzero(inside) >= 8
    s, distance = longer.nearest(result.base_position[inside])
    assert np.allclose(distance, 0.0, atol=1e-9)
    assert np.allclose(s, result.insertion[inside] - cat.length, atol=1e-6)
    tangents = result.base_rotation[inside][:, :, 2]
    assert np.allclose(np.einsum("ij,ij->i", tangents, longer.tangent(s)), 1.0, atol=1e-9)


# --- leaks ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_passive_catheter_pushed_into_the_bend_does_not_pass_the_wall(phantoms):
    """Without steering the straight catheter is rammed into the outside of the bend: the
    frictionless wall must bend it (a real force), and nothing may sink into the wall beyond the
    criterion. (With friction the rammed tip cannot slide along the wall and the catheter jams:
    the next test.)"""
    vessel, _, design_file = phantoms["curved"]
    cat = load_design(design_file)
    passive = navigate(cat, vessel, options=NavigationOptions(step=1 * MM, steering="none", friction=0.0))
    steered = navigate(cat, vessel, options=NavigationOptions(step=1 * MM, friction=0.0))
    assert passive.reached, passive.reason
    assert np.max(passive.wall_force) > 0.1  # N: the wall did the bending
    assert np.max(passive.penetration) <= PENETRATION_LIMIT
    tips = passive.tip_position
    assert float(np.min(vessel.wall_clearance(tips))) >= -PENETRATION_LIMIT
    # Steering along the path spares the wall: at least ten times less force.
    assert np.max(steered.wall_force) < 0.1 * np.max(passive.wall_force)


@pytest.mark.slow
def test_friction_makes_the_rammed_catheter_push_harder_and_says_when_it_sinks(phantoms):
    """A passive catheter rammed into the bend with friction 0.1: the hub must push harder than
    without friction (the wall's friction resists the sliding along it), and a penetration past
    the 0.05 mm criterion is said in the notes with its size, not hidden."""
    vessel, _, design_file = phantoms["curved"]
    cat = load_design(design_file)
    slippery = navigate(cat, vessel, options=NavigationOptions(step=1 * MM, steering="none", friction=0.0))
    rough = navigate(cat, vessel, options=NavigationOptions(step=1 * MM, steering="none", friction=0.1))
    assert np.max(rough.insertion_force) > 2 * np.max(slippery.insertion_force) > 0
    assert rough.as_dict()["friction"] == 0.1 and slippery.as_dict()["max_insertion_force_n"] > 0
    if np.max(rough.penetration) > PENETRATION_LIMIT:
        assert any("sank" in n and f"{np.max(rough.penetration) / MM:.2g} mm" in n for n in rough.notes), rough.notes


def test_lumen_wall_stops_a_catheter_bent_into_it(phantoms):
    """Model level: tensions that would swing the tip far out of a straight lumen; the
    multibody model's own settle solver with a LumenObstacle keeps every disk rim inside."""
    cat = load_design(phantoms["curved"][2])
    radius = 0.5 * max(s.disk_diameter for s in cat.sections) + 0.3 * MM
    z = np.linspace(-1 * MM, cat.length + 3 * MM, 30)
    wall = LumenObstacle(points=np.c_[0 * z, 0 * z, z], radii=np.full(len(z), radius))
    tensions = np.zeros(cat.wire_count)
    tensions[0] = float(cat.tension_per_degree[0]) * 60  # ~60 deg by the linear beam law
    free = get_model("multibody", cat, links_per_gap=2).solve(Actuation(tensions=tensions))
    free_rims = _rims(cat, free)
    assert float(np.max(np.hypot(free_rims[:, 0], free_rims[:, 1]))) > radius + 5 * MM  # would leave it
    walled = get_model("multibody", cat, links_per_gap=2, obstacles=(wall,)).solve(Actuation(tensions=tensions))
    rims = _rims(cat, walled)
    assert float(np.max(np.hypot(rims[:, 0], rims[:, 1]))) <= radius + PENETRATION_LIMIT
    assert 0 < walled.info.extra["max_penetration"] <= PENETRATION_LIMIT  # pressed against it, not through


def test_lumen_tiles_close_the_wall_and_sit_on_the_lumen():
    """The wall's geometry: on a circular arc of centreline, every tile's inner corners lie on
    the lumen circles (distance r from the centreline, in the ring's normal plane), and tiles
    that meet share their corners (no gap between rings or around a ring)."""
    bend, r = 10 * MM, 1.5 * MM
    a = np.linspace(0.0, math.pi / 3, 25)
    centre = np.c_[bend * (1 - np.cos(a)), 0 * a, bend * np.sin(a)]
    wall = LumenObstacle(points=centre, radii=np.full(len(a), r), segments=16)
    tiles = wall.tiles  # (rings - 1, segments, 8, 3)
    inner = tiles[:, :, :4]
    # corners 0, 1 on ring i, 2, 3 on ring i + 1
    for corners, ring in ((inner[:, :, :2], centre[:-1]), (inner[:, :, 2:], centre[1:])):
        assert np.allclose(np.linalg.norm(corners - ring[:, None, None, :], axis=-1), r, atol=1e-12)
    # distance from the arc's axis: the lumen of a torus, |rho - bend| and height give r
    rho = np.hypot(inner[..., 0] - bend, inner[..., 2])
    assert np.all(np.abs(np.hypot(rho - bend, inner[..., 1]) - r) < 1e-3 * r)  # tangent is the chord mean
    assert np.allclose(tiles[1:, :, [0, 1, 4, 5]], tiles[:-1, :, [2, 3, 6, 7]])  # ring to ring
    assert np.allclose(tiles[:, 1:, [0, 2, 4, 6]], tiles[:, :-1, [1, 3, 5, 7]])  # around a ring
    assert np.allclose(tiles[:, 0, [0, 2, 4, 6]], tiles[:, -1, [1, 3, 5, 7]])  # and closed


# --- not reached, bad input ---------------------------------------------------------------------
@pytest.mark.slow
def test_wall_force_limit_stops_the_run_with_exit_3_and_files(phantoms, tmp_path, capsys):
    _, vessel_file, design_file = phantoms["curved"]
    out = tmp_path / "stopped"
    code, captured = _run(["navigate", str(design_file), str(vessel_file), "--out", str(out), "--step-mm", "1",
                           "--steering", "none", "--max-wall-force-n", "0.01", "--json"], capsys)
    assert code == 3
    d = json.loads(captured.out)
    assert d["reached"] is False and "max_wall_force" in d["reason"]
    assert d["max_wall_force_n"] > 0.01
    assert all((out / name).is_file() for name in FILES.values())


@pytest.mark.parametrize("extra, words", [
    (["--model", "cosserat"], "only the 'multibody' model"),
    (["--target", "distal"], "no segment 'distal'"),
    (["--step-mm", "0"], "step must be 0.05..5 mm"),
])
def test_bad_input_exits_2_and_writes_nothing(phantoms, tmp_path, capsys, extra, words):
    _, vessel_file, design_file = phantoms["curved"]
    out = tmp_path / "never"
    code, captured = _run(["navigate", str(design_file), str(vessel_file), "--out", str(out), *extra], capsys)
    assert code == 2
    assert words in captured.err and len(captured.err.strip().splitlines()) == 1
    assert not out.exists()


def test_out_that_is_a_file_is_refused(phantoms, tmp_path, capsys):
    _, vessel_file, design_file = phantoms["curved"]
    target = tmp_path / "a_file"
    target.write_text("keep")
    code, captured = _run(["navigate", str(design_file), str(vessel_file), "--out", str(target)], capsys)
    assert code == 2 and "is a file" in captured.err
    assert target.read_text() == "keep"


def test_a_design_too_wide_for_the_lumen_is_refused(phantoms):
    vessel, _, _ = phantoms["curved"]
    with pytest.raises(VesselError, match="do not fit the lumen"):
        navigate("liu2020", vessel)  # Table I's 6 mm plates in a 3.2 mm lumen


@pytest.mark.parametrize("kwargs, words", [
    ({"steering": "ik"}, "steering must be one of"),
    ({"links_per_gap": 0}, "links_per_gap"),
    ({"max_wall_force": -1.0}, "max_wall_force"),
    ({"friction": -0.1}, "friction must be a number in 0..2"),
    ({"friction": True}, "friction must be a number"),
    ({"wall_thickness": 20 * MM}, "wall_thickness must be 0.01..5 mm"),
    ({"max_insertion_force": 0.0}, "max_insertion_force"),
])
def test_bad_options(kwargs, words):
    with pytest.raises(VesselError, match=words):
        NavigationOptions(**kwargs)


def test_lumen_obstacle_refuses_a_wall_that_folds():
    a = np.linspace(0.0, math.pi / 2, 20)
    bend = 2 * MM  # centreline radius of curvature 2 mm < lumen 1.5 mm + wall 1 mm
    with pytest.raises(ValueError, match="fold over itself"):
        LumenObstacle(points=np.c_[bend * (1 - np.cos(a)), 0 * a, bend * np.sin(a)], radii=np.full(20, 1.5 * MM))
    with pytest.raises(ValueError, match="radii"):
        LumenObstacle(points=np.zeros((3, 3)) + np.arange(3)[:, None], radii=[1.0, -1.0, 1.0])


def test_the_wall_is_thinned_where_the_bend_is_tight_instead_of_refused():
    """A 2.2 mm bend radius with a 1.1 mm lumen radius: 1 mm tiles would fold over on the inside
    of the bend (1.1 + 1 > 2.2 - the chord's sag); they are made thinner, 0.8 of the room left
    (bend radius - lumen radius), and the run says so. The old fold check refused this vessel."""
    from activecath.studies.vessels._insertion_path import InsertionPath
    from activecath.studies.vessels._navigation_run import WALL_FOLD_SHARE, wall_thickness_for

    vessel = _curved(bend_radius=2.2 * MM, angle_deg=60.0)
    vessel = Vessel(name="tight", points=vessel.points, radii=np.full(len(vessel.points), 1.1 * MM))
    path = InsertionPath(vessel, 10 * MM)
    rings = path.ring_positions(path.start, vessel.length)
    thickness = wall_thickness_for(path, rings, 1 * MM)
    assert thickness < 1 * MM
    # The independent fold check of the obstacle accepts exactly this thickness, not the 1 mm.
    points, radii = path.position(rings), path.radius(rings)
    LumenObstacle(points=points, radii=radii, wall_thickness=thickness)
    with pytest.raises(ValueError, match="fold over itself"):
        LumenObstacle(points=points, radii=radii, wall_thickness=1 * MM)
    # At most 0.8 of the arc's room (2.2 - 1.1 mm); less where the spline's join of arc and
    # straight bends a little tighter than the arc itself.
    room = 2.2 * MM - 1.1 * MM
    assert 0.6 * WALL_FOLD_SHARE * room <= thickness <= WALL_FOLD_SHARE * room * 1.01
    assert wall_thickness_for(path, rings, 0.2 * MM) == 0.2 * MM  # thin enough already: as asked


@pytest.mark.slow
def test_an_insertion_blocked_by_the_push_limit_is_not_reached_and_says_where(phantoms):
    """A passive catheter rammed into the bend with friction and a push limit of 0.05 N: the run
    stops as soon as the hub pushes harder, short of the target, and says where the wall pressed
    hardest (a place on the path, inside the bend or its lead-out)."""
    vessel, _, design_file = phantoms["curved"]
    cat = load_design(design_file)
    limit = 0.05
    r = navigate(cat, vessel, options=NavigationOptions(step=1 * MM, steering="none", friction=0.1,
                                                        max_insertion_force=limit))
    assert not r.reached
    assert r.insertion_force[-1] > limit and np.all(r.insertion_force[:-1] <= limit)
    assert r.tip_s[-1] < r.target_s - r.options.reach_tolerance
    k = int(np.argmax(r.contact_force[-1]))
    hardest = float(r.contact_s[-1][k])
    assert 3 * MM - 1 * MM <= hardest <= vessel.length  # past the straight lead-in: the bend
    assert f"{hardest / MM:.1f} mm along the path" in r.reason and f"{r.insertion_force[-1]:.3g} N" in r.reason


def test_wire_colours_are_distinct():
    """One colour per wire, none repeated (the figure's tensions panel; 12 wires used to repeat
    wires 1 and 2 as 11 and 12)."""
    from activecath.studies.vessels._navigation_plots import wire_colours

    for n in (3, 10, 12, 15, 36):
        colours = [tuple(round(c, 6) for c in rgba) for rgba in wire_colours(n)]
        assert len(set(colours)) == n
