"""Triangle-mesh zones: files, validation, the python-fcl runtime path against closed forms."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skilltransfer.cli import main
from skilltransfer.errors import DataFormatError, InvalidInputError
from skilltransfer.sim import (
    TROCAR_POINTS, WORKSPACE_BOX, ClearanceMonitor, ForbiddenZone, SurgicalScene, default_zones,
    filter_command_stream, load_mesh, load_zone_file, plan_transition,
)
from skilltransfer.sim._mesh import TriangleMesh, box_mesh, ellipsoid_mesh, icosphere, write_obj, write_stl
from skilltransfer.sim._planning import TransitionPlanner

ARMS = ("left", "right", "assistant", "endoscope")


def _ticks(n, seed=7, arms=ARMS):
    rng = np.random.default_rng(seed)
    f = np.array([TROCAR_POINTS[a] for a in arms])
    for _ in range(n):
        tips = rng.uniform(WORKSPACE_BOX[0], WORKSPACE_BOX[1], size=(len(arms), 3))
        d = tips - f
        yield tips, d / np.linalg.norm(d, axis=1, keepdims=True)


# -- files and validation ------------------------------------------------------------------------
def test_obj_and_stl_round_trip_with_units(tmp_path):
    m = icosphere(0.01, 2)
    write_obj(tmp_path / "a.obj", m, unit="mm")
    write_stl(tmp_path / "a.stl", m, unit="cm")
    (tmp_path / "b.stl").write_text("solid t\n" + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in tri) +
        "endloop\nendfacet\n" for tri in m.triangles() * 1e3) + "endsolid t\n")
    for path, unit, tol in ((tmp_path / "a.obj", "mm", 1e-12), (tmp_path / "a.stl", "cm", 1e-8),
                            (tmp_path / "b.stl", "mm", 1e-12)):
        got = load_mesh(path, unit)
        assert got.n_triangles == 320
        # Same solid: every vertex on the 1 cm sphere, same volume, outward winding.
        assert np.allclose(np.linalg.norm(got.vertices, axis=1), 0.01, atol=tol)
        assert got.signed_volume() == pytest.approx(m.signed_volume(), rel=1e-6)


def test_bad_meshes_are_named(tmp_path):
    with pytest.raises(DataFormatError, match="not found"):
        load_mesh(tmp_path / "none.stl")
    (tmp_path / "empty.obj").write_text("# nothing\nv 0 0 0\n")
    with pytest.raises(DataFormatError, match=r"empty\.obj: empty mesh"):
        load_mesh(tmp_path / "empty.obj")
    b = box_mesh([0.01, 0.01, 0.01])
    with pytest.raises(DataFormatError, match="non-manifold.*open boundary"):
        TriangleMesh(b.vertices, b.faces[:-1], "open_box")
    flipped = b.faces.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(DataFormatError, match="non-manifold"):
        TriangleMesh(b.vertices, flipped, "one_face_flipped")
    write_obj(tmp_path / "ok.obj", b)
    with pytest.raises(InvalidInputError, match="unknown unit 'inch'"):
        load_mesh(tmp_path / "ok.obj", "inch")
    (tmp_path / "x.ply").write_text("ply\n")
    with pytest.raises(DataFormatError, match="unknown mesh format '.ply'"):
        load_mesh(tmp_path / "x.ply")


def test_builtin_zone_files_are_the_mock_up():
    c = np.array([0.01, -0.02, 0.05])
    zones = {z.name: z for z in default_zones(c)}
    assert list(zones) == ["organ", "table", "vessel", "lung_left", "lung_right"]
    assert zones["organ"].center == pytest.approx(c) and zones["organ"].size == pytest.approx((0.06, 0.05, 0.04))
    assert zones["table"].center == pytest.approx((0, 0, -0.01))  # fixed in the world
    assert zones["vessel"].center == pytest.approx(c + [0, 0.075, -0.01])
    assert zones["lung_right"].center == pytest.approx(c + [0.16, 0, 0.02])
    assert zones["vessel"].rotation == pytest.approx(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]]))
    assert [z.name for z in default_zones(scene="two_arm")] == list(zones)


def _write_zone_file(tmp_path, mesh_line='file = "blob.stl"', extra=""):
    write_stl(tmp_path / "blob.stl", icosphere(8.0, 2), unit="m")  # numbers are mm below
    text = f"""
version = 1
units = "mm"
[[zone]]
name = "organ"
shape = "ellipsoid"
frame = "organ"
center = [0, 0, 0]
size = [60, 50, 40]
margin = 2
[[zone]]
name = "blob"
shape = "mesh"
{mesh_line}
mesh_units = "mm"
center = [0, 30, 110]
margin = 3
{extra}
"""
    (tmp_path / "zones.toml").write_text(text)
    return tmp_path / "zones.toml"


def test_zone_file_with_mesh_and_errors(tmp_path):
    zf = load_zone_file(_write_zone_file(tmp_path), organ_position=(0, 0, 0.04))
    organ, blob = zf.zones
    assert organ.center == pytest.approx((0, 0, 0.04)) and organ.size == pytest.approx((0.06, 0.05, 0.04))
    assert blob.is_mesh and blob.margin == pytest.approx(0.003) and blob.center == pytest.approx((0, 0.03, 0.11))
    assert np.allclose(np.linalg.norm(blob.mesh.vertices, axis=1), 0.008)
    with pytest.raises(DataFormatError, match=r"zone\[1\] 'blob'.*missing\.stl: mesh file not found"):
        load_zone_file(_write_zone_file(tmp_path, 'file = "missing.stl"'))
    with pytest.raises(DataFormatError, match=r"zone\[1\] 'blob'.*unknown field\(s\) \['colour'\]"):
        load_zone_file(_write_zone_file(tmp_path, extra='colour = "red"'))
    (tmp_path / "u.toml").write_text('units = "furlong"\n[[zone]]\nname = "a"\nshape = "sphere"\n'
                                     'center = [0, 0, 0]\nsize = [1, 0, 0]\n')
    with pytest.raises(DataFormatError, match=r"u\.toml\.units: unknown unit 'furlong'"):
        load_zone_file(tmp_path / "u.toml")
    (tmp_path / "s.toml").write_text('[[zone]]\nname = "a"\nshape = "torus"\ncenter = [0, 0, 0]\nsize = [1, 1, 1]\n')
    with pytest.raises(DataFormatError, match=r"zone\[0\] 'a'.*shape"):
        load_zone_file(tmp_path / "s.toml")


# -- point queries -------------------------------------------------------------------------------
def test_mesh_point_distance_matches_closed_forms_inside_and_out():
    rng = np.random.default_rng(3)
    h = np.array([0.02, 0.03, 0.01])
    box = box_mesh(h)  # a box mesh is the exact box
    for p in rng.uniform(-0.05, 0.05, size=(200, 3)):
        q = np.abs(p) - h
        exact = np.linalg.norm(np.maximum(q, 0)) + min(q.max(), 0)
        d, n = box.point_distance(p)
        assert d == pytest.approx(exact, abs=1e-12)
        assert np.linalg.norm(n) == pytest.approx(1.0)
    ico = icosphere(0.05, 3)
    for p in rng.uniform(-0.08, 0.08, size=(100, 3)):
        d, _ = ico.point_distance(p)
        d_ref, _ = ico.point_distance_reference(p)  # brute force over all 1,280 triangles
        assert d == pytest.approx(d_ref, abs=1e-12)


# -- FCL path against the analytic fast path -----------------------------------------------------
def test_fcl_path_agrees_with_analytic_on_primitives():
    zones = default_zones(extra=[ForbiddenZone("flap", "sphere", (0.0, 0.03, 0.11), (0.015, 0, 0))])
    fast, fcl = ClearanceMonitor(zones, backend="fast"), ClearanceMonitor(zones, backend="fcl")
    worst = 0.0
    for tips, dirs in _ticks(30):
        a, b = fast(tips, dirs), fcl(tips, dirs)
        near = a.zone < fcl.exact_within_m
        worst = max(worst, float(np.abs(a.zone - b.zone)[near].max(initial=0.0)))
        # Beyond the exact band the FCL path reports a lower bound that is at least the band.
        assert np.all(b.zone[~near] <= a.zone[~near] + 5e-4) and np.all(b.zone[~near] >= fcl.exact_within_m - 5e-4)
        off = ~np.eye(4, dtype=bool) & (a.pair < fcl.exact_within_m)
        assert np.allclose(a.pair[off], b.pair[off], atol=1e-6)
    assert worst < 5e-4  # FCL's GJK stops at ~1e-4 m on ellipsoids and boxes


def test_fcl_path_agrees_with_analytic_on_tessellated_primitives():
    """Stated tolerance for clearances >= 0: 0.1 mm for ellipsoids tessellated with 5,120
    triangles (subdivision 4), the chordal error of that tessellation; 5e-5 m for boxes (a
    12-triangle box is the exact box; what remains is FCL's GJK tolerance for capsule-triangle
    distances). Penetrations: both negative (depths are FCL contact estimates)."""
    c = np.array([0.0, 0.0, 0.04])
    e = (0.06, 0.05, 0.04)
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)
    prim = [ForbiddenZone("organ", "ellipsoid", tuple(c), e, 0.002),
            ForbiddenZone("pad", "box", (0.05, 0.05, 0.1), (0.01, 0.02, 0.015), 0.003, R_world_zone=R)]
    mesh = [ForbiddenZone("organ", "mesh", tuple(c), (0, 0, 0), 0.002, mesh=ellipsoid_mesh(e, 4)),
            ForbiddenZone("pad", "mesh", (0.05, 0.05, 0.1), (0, 0, 0), 0.003, R_world_zone=R,
                          mesh=box_mesh((0.01, 0.02, 0.015)))]
    fast, fcl = ClearanceMonitor(prim, backend="fast"), ClearanceMonitor(mesh)
    assert fcl.backend == "mixed"  # every zone a mesh: all through the culled python-fcl query
    worst = np.zeros(2)
    n_near = n_pen = 0
    for tips, dirs in _ticks(80, seed=11):
        tips = tips.copy()
        tips[:, 2] -= 0.02  # bring the jaws down towards the organ
        a, b = fast(tips, dirs), fcl(tips, dirs)
        near = (a.zone < fcl.exact_within_m) & (a.zone > 1e-4)
        n_near += int(near.sum())
        worst = np.maximum(worst, np.where(near, np.abs(a.zone - b.zone), 0).max(axis=0))
        deep = a.zone < -1e-4
        n_pen += int(deep.sum())
        assert np.all(b.zone[deep] < 0)
    assert n_near >= 15 and n_pen >= 3
    assert worst[0] < 1e-4 and worst[1] < 5e-5
    # Point queries too (the safety filter's), inside and outside.
    rng = np.random.default_rng(5)
    for p in c + rng.uniform(-0.07, 0.07, size=(60, 3)):
        d_a, _ = fast.point_distance(p)
        d_m, _ = fcl.point_distance(p)
        assert d_m[0] == pytest.approx(d_a[0], abs=1e-4) or min(d_a[0], d_m[0]) >= fcl.exact_within_m


def test_culled_query_equals_exhaustive_below_the_cutoff_and_bounds_it_above():
    """The culled python-fcl query (``"fcl"``, and the mesh columns of ``"mixed"``) against every
    pair queried exactly (``"fcl_pairwise"``): identical where the true clearance is below the
    cutoff, a lower bound at or above the cutoff elsewhere; the bounding-sphere bound itself is
    below every true clearance (and negative for every penetrating pair)."""
    from skilltransfer.sim._fcl import FclClearance
    from skilltransfer.sim._zones import instrument_capsules

    R = np.array([[0.0, -0.6, 0.8], [1.0, 0.0, 0.0], [0.0, 0.8, 0.6]])
    blob = ForbiddenZone("blob", "mesh", (0.0, 0.03, 0.11), (0, 0, 0), 0.003, mesh=icosphere(0.012, 3))
    slab = ForbiddenZone("slab", "mesh", (-0.03, -0.02, 0.09), (0, 0, 0), 0.002, R_world_zone=R,
                         mesh=box_mesh((0.015, 0.004, 0.008)))
    zones = default_zones(extra=[blob, slab])
    culled, exhaustive = ClearanceMonitor(zones, backend="fcl"), ClearanceMonitor(zones, backend="fcl_pairwise")
    mixed, fast = ClearanceMonitor(zones), ClearanceMonitor([z for z in zones if not z.is_mesh])
    assert mixed.backend == "mixed" and fast.backend == "fast"
    cut = culled.exact_within_m
    mesh = [k for k, z in enumerate(zones) if z.is_mesh]
    n_near = n_far = 0
    for tips, dirs in _ticks(40, seed=2):
        a, m, b = culled(tips, dirs), mixed(tips, dirs), exhaustive(tips, dirs)
        near = b.zone < cut
        n_near, n_far = n_near + int(near[:, mesh].sum()), n_far + int((~near[:, mesh]).sum())
        assert np.allclose(a.zone[near], b.zone[near], rtol=0, atol=1e-12)  # capsule frames: ulps apart
        assert np.all(a.zone[~near] <= b.zone[~near] + 1e-12) and np.all(a.zone[~near] >= cut)
        off = ~np.eye(4, dtype=bool)
        pn = off & (b.pair < cut)
        assert np.allclose(a.pair[pn], b.pair[pn], rtol=0, atol=1e-12)
        assert np.all(a.pair[off & ~pn] <= b.pair[off & ~pn] + 1e-12) and np.all(a.pair[off & ~pn] >= cut)
        # mixed: meshes as the culled query (FCL), primitives and instrument pairs as the C++ fast path.
        assert np.allclose(m.zone[:, mesh], a.zone[:, mesh], atol=1e-12)
        f = fast(tips, dirs)
        assert np.array_equal(np.delete(m.zone, mesh, axis=1), f.zone)
        assert np.array_equal(m.pair, f.pair) and np.array_equal(m.jaw, f.jaw)
        # The bound is a true lower bound of every capsule-zone clearance.
        ca, cb, r = instrument_capsules(tips, dirs)
        eng = FclClearance(zones, 8, r, np.linalg.norm(cb - ca, axis=1))
        ref = exhaustive._fcl_clearances(ca, cb, r)[0]
        lb = eng.lower_bounds(ca, cb)
        assert np.all(lb[ref >= 0] <= ref[ref >= 0] + 1e-12)
        assert np.all(lb[ref < 0] < 0)  # penetrating (depths are contact estimates): always queried
    assert n_near >= 10 and n_far >= 100
    # Jaws crossing the mesh surface, and a tip wholly inside it: both negative.
    d = np.array([[0.0, 0.0, -1.0]])
    for mon in (culled, mixed):
        crossing = mon(np.array([[0.0, 0.03, 0.105]]), d).zone[0, -2]
        inside = mon(np.array([[0.0, 0.03, 0.111]]), d).zone[0, -2]
        assert crossing < 0 and inside < 0
    assert exhaustive(np.array([[0.0, 0.03, 0.105]]), d).zone[0, -2] < 0


# -- the same monitor in the filter, the planner and pybullet ------------------------------------
def test_safety_filter_keeps_the_margin_of_a_mesh_zone():
    r, margin = 0.012, 0.003
    c = np.array([0.0, 0.0, 0.11])
    zone = ForbiddenZone("blob", "mesh", tuple(c), (0, 0, 0), margin, mesh=icosphere(r, 4))
    t = np.arange(0, 1.0, 1 / 150)
    push = c + np.column_stack([0.03 - 0.05 * t, 0.002 + 0 * t, 0 * t])  # drives straight through it
    res = filter_command_stream(t, push, zones=[zone])
    kinds = {iv.kind for iv in res.interventions}
    assert "virtual_fixture" in kinds
    dist = np.linalg.norm(res.position - c, axis=1) - r  # sphere closed form
    jaw = 0.0015
    assert dist.min() >= margin + jaw - 2e-5  # tessellation of a 12 mm sphere at subdivision 4: ~6 µm


def test_planner_uses_fcl_for_mesh_zones_and_avoids_the_mesh():
    obstacle = ForbiddenZone("obstacle", "mesh", (0.0, 0.0, 0.12), (0, 0, 0), 0.003, mesh=icosphere(0.012, 2))
    zones = default_zones(extra=[obstacle])
    assert TransitionPlanner("left", zones).monitor.backend == "mixed"
    t, p = plan_transition((-0.035, 0.0, 0.12), (0.035, 0.0, 0.12), scene="two_arm", arm="left", zones=zones,
                           max_time_s=2.0)
    straight = np.linalg.norm(np.array([-0.035, 0, 0.12]) - [0.035, 0, 0.12])
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).sum() > straight
    assert np.min(np.linalg.norm(p - [0.0, 0.0, 0.12], axis=1)) > 0.012 + 0.003


def test_pybullet_scene_carries_the_monitored_collision_geometry():
    import pybullet as pb

    blob = ForbiddenZone("blob", "mesh", (0.03, 0.02, 0.10), (0, 0, 0), 0.003, mesh=icosphere(0.01, 3))
    zones = default_zones(extra=[blob])
    mon = ClearanceMonitor(zones, backend="fcl_pairwise")
    with SurgicalScene("two_arm", zones=zones) as s:
        s.set_tips({"left": [0.015, 0.02, 0.104], "right": [0.03, -0.03, 0.14]})
        assert set(s.zone_bodies) == {z.name for z in zones}
        for arm in ("left", "right"):
            tip, d = s.instrument_pose(arm)
            c = mon(tip[None, :], d[None, :]).zone[0]
            link = s._joints[arm]["roll"]
            for k, z in enumerate(zones):
                if z.name == "table":
                    continue
                pts = pb.getClosestPoints(s.bodies[arm], s.zone_bodies[z.name], 0.05, linkIndexA=link,
                                          physicsClientId=s._cid)
                got = min((q[8] for q in pts), default=np.inf)
                if c[k] < 0.05:
                    # Ellipsoids tessellated with 1,280 triangles in pybullet: within 0.3 mm.
                    assert got == pytest.approx(c[k], abs=3e-4), (arm, z.name)


def test_cli_sim_run_with_a_zone_file(tmp_path, capsys):
    from skilltransfer import ArmRecording, Demonstration
    from skilltransfer.io import save_demonstration

    t = np.arange(0, 1.0, 0.02)
    pos = np.column_stack([-0.03 + 0.02 * t, 0.0 * t, 0.12 + 0 * t])
    save_demonstration(Demonstration({"left": ArmRecording(time=t, position=pos)}, {"task": "t"}),
                       tmp_path / "traj.npz")
    zf = _write_zone_file(tmp_path)
    code = main(["sim", "run", str(tmp_path / "traj.npz"), "--scene", "two_arm", "--zones", str(zf),
                 "--out", str(tmp_path / "out")])
    assert code == 0
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert set(rep["zones"]) == {"organ", "blob"} and rep["collisions"]["total"] == 0
    (tmp_path / "bad.toml").write_text('[[zone]]\nname = "x"\nshape = "mesh"\nfile = "nope.obj"\ncenter = [0, 0, 0]\n')
    capsys.readouterr()
    assert main(["sim", "run", str(tmp_path / "traj.npz"), "--zones", str(tmp_path / "bad.toml"),
                 "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "nope.obj: mesh file not found" in err and "zone[0] 'x'" in err


def test_filter_holds_a_motion_into_another_instrument():
    from skilltransfer import ArmRecording, Demonstration
    from skilltransfer.sim._execute import run_trajectory

    t = np.arange(0, 1.0, 0.02)
    still = np.tile([0.02, 0.0, 0.12], (t.size, 1))
    sweep = np.column_stack([-0.03 + 0.08 * t, 0 * t, 0.12 + 0 * t])  # the left tip drives into the right
    demo = Demonstration({"left": ArmRecording(time=t, position=sweep), "right": ArmRecording(time=t, position=still)},
                         {"task": "t"})
    free = run_trajectory(demo, scene="two_arm", safety=False)
    assert free.report["collisions"]["instrument_contacts"] > 0
    res = run_trajectory(demo, scene="two_arm")
    assert res.report["collisions"]["instrument_contacts"] == 0
    assert res.report["interventions"]["by_kind"].get("instrument_hold", 0) > 0
    assert res.pair_clearance[:, 0, 1].min() >= 0.0
