"""The FCL collision model against pybullet's contact queries, and against known cases."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planners.collision import CollisionModel, obb_overlap
from planners.kinematics import RobotModel, shared_robot
from planners.transforms import axis_angle_matrix, make_pose
from regrasp_gym.world import World

HOME = shared_robot().home

OBJECT_POSE = make_pose(None, (0.40, -0.10, 0.915 + 0.04))


def _object():
    return trimesh.creation.cylinder(radius=0.03, height=0.08, sections=24)


@pytest.fixture(scope="module")
def scene(robot):
    model = CollisionModel(robot)
    model.add_obstacle("object", [_object()], OBJECT_POSE)
    world = World()
    world.load_object("object", _object(), OBJECT_POSE, mass=0.0)
    yield model, world
    world.close()


def _random_configurations(robot, n, seed):
    """Both arms random within limits, the waist within +-0.5 rad, jaws anywhere in the stroke."""
    rng = np.random.default_rng(seed)
    q = np.tile(HOME, (n, 1))
    q[:, 0] = rng.uniform(-0.5, 0.5, n)
    q[:, 3:] = rng.uniform(robot.lower[3:], robot.upper[3:], size=(n, 12))
    return q, rng.uniform(0.0, 0.085, size=(n, 2))


def _pybullet_pairs(world, q, jaw):
    world.set_joint_positions(q, jaw)
    pairs = set()
    for c in world.contacts("robot", max_distance=0.0):
        a = c.link_a if c.body_a == "robot" else c.body_a
        b = c.link_b if c.body_b == "robot" else c.body_b
        pairs.add(tuple(sorted((a, b))))
    return pairs


def test_agrees_with_pybullet_on_2000_random_configurations(robot, scene):
    model, world = scene
    q, jaw = _random_configurations(robot, 2000, seed=0)
    ours = model.check(q, jaw, return_pairs=True)
    agree = 0
    band = 0.0
    for i in range(len(q)):
        theirs = _pybullet_pairs(world, q[i], jaw[i])
        if bool(theirs) == bool(ours.collides[i]):
            agree += 1
        else:
            # A disagreement must be a grazing contact: pybullet's distance of the disputed
            # pairs is within a small band around zero.
            for a, b in set(map(tuple, ours.pairs[i])) ^ theirs:
                ba, la = ("robot", a) if a in world.robot_links else (a, a)
                bb, lb = ("robot", b) if b in world.robot_links else (b, b)
                band = max(band, abs(world.closest_points(ba, la, bb, lb, 0.05)))
    print(f"verdicts agree on {agree}/2000; disagreements within {band * 1e3:.2f} mm of contact")
    assert agree / len(q) >= 0.995
    assert band < 2e-3
    # The sample exercises every kind of pair: self, arm-arm, table and object.
    seen = {p for ps in ours.pairs for p in ps}
    assert any("table" in p for p in seen) and any("object" in p for p in seen)
    assert any(p[0].startswith("LARM") and p[1].startswith("RARM") or
               p[0].startswith("larm") and p[1].startswith("rarm") for p in seen)
    assert 0.05 < ours.collides.mean() < 0.98


def test_free_gripper_matches_the_gripper_on_the_robot(robot, scene):
    model, world = scene
    rng = np.random.default_rng(3)
    for k, arm in enumerate(("right", "left")):
        # Grippers in random orientations within 6 cm of the object's centre, reached by IK.
        kin = robot.arm(arm)
        n = 300
        targets = np.tile(np.eye(4), (n, 1, 1))
        targets[:, :3, :3] = axis_angle_matrix(_unit(rng.normal(size=(n, 3))), rng.uniform(0, np.pi, n))
        targets[:, :3, 3] = OBJECT_POSE[:3, 3] + rng.uniform(-0.06, 0.06, (n, 3))
        ik = kin.ik(targets, rng)
        q = shared_robot().full(arm, ik.q[ik.success])
        jaw = np.zeros((len(q), 2))
        jaw[:, k] = rng.uniform(0.0, 0.085, len(q))
        hits, names = model.gripper_collides(kin.fk(ik.q[ik.success]), jaw[:, k], "object", arm=arm,
                                             return_pairs=True)
        full = model.check(q, jaw, return_pairs=True)
        grip = robot.gripper(arm).links
        expected = np.array([any("object" in pair and set(pair) & set(grip) for pair in pairs)
                             for pairs in full.pairs])
        np.testing.assert_array_equal(hits, expected)
        assert 0.1 < hits.mean() < 0.95
        assert all(set(ns) <= set(grip) for ns in names)
        # And pybullet, as the independent judge, sees the same gripper contacts, but for
        # grazing ones (within half a millimetre of touching).
        for i in range(0, len(q), 10):
            seen = {n for pair in _pybullet_pairs(world, q[i], jaw[i]) if "object" in pair
                    for n in pair if n in grip}
            for link in seen ^ set(names[i]):
                assert abs(world.closest_points("robot", link, "object", "object", 0.01)) < 5e-4, (i, link)
    # Known cases: a gripper around the object (jaw wide open, fingers either side) is
    # free; closed onto it, the fingers hit it.
    around = OBJECT_POSE @ make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), (0, 0, 0.02))
    assert not model.gripper_collides(around, 0.085, "object")
    assert model.gripper_collides(around, 0.03, "object")
    with pytest.raises(KeyError, match="no obstacle"):
        model.gripper_collides(around, 0.085, "nothing")


def test_box_test_agrees_with_fcl(robot):
    q, jaw = _random_configurations(robot, 1000, seed=1)
    fast = CollisionModel(robot).check(q, jaw, return_pairs=True)
    exact = CollisionModel(robot, narrow_phase="fcl").check(q, jaw, return_pairs=True)
    assert (fast.collides == exact.collides).mean() >= 0.999
    # And on random box pairs, including touching and deeply nested ones.
    rng = np.random.default_rng(2)
    m = 20000
    hA, hB = rng.uniform(0.01, 0.2, (m, 3)), rng.uniform(0.01, 0.2, (m, 3))
    RA = axis_angle_matrix(_unit(rng.normal(size=(m, 3))), rng.uniform(0, np.pi, m))
    RB = axis_angle_matrix(_unit(rng.normal(size=(m, 3))), rng.uniform(0, np.pi, m))
    cA, cB = rng.uniform(-0.3, 0.3, (m, 3)), rng.uniform(-0.3, 0.3, (m, 3))
    import fcl

    ours = obb_overlap(cA, RA, hA, cB, RB, hB)
    theirs = np.array([fcl.collide(fcl.CollisionObject(fcl.Box(*(2 * hA[i])), fcl.Transform(RA[i], cA[i])),
                                   fcl.CollisionObject(fcl.Box(*(2 * hB[i])), fcl.Transform(RB[i], cB[i])),
                                   fcl.CollisionRequest(), fcl.CollisionResult()) > 0 for i in range(m)])
    assert 0.2 < ours.mean() < 0.8
    assert (ours == theirs).mean() >= 0.9995


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_known_cases(robot, scene):
    model, world = scene
    # The published home pose is free.
    assert not model.check(HOME).collides[0]
    world.set_joint_positions(HOME)
    assert not world.contacts("robot")
    # Reaching straight down through the table top hits the table, and only the table.
    down = HOME.copy()
    below = make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), (0.40, -0.25, 0.915 - 0.01))
    ik = robot.arm("right").ik(below, np.random.default_rng(0))
    assert ik.success
    down[3:9] = ik.q
    r = model.check(down, return_pairs=True)
    assert r.collides[0] and all("table" in p for p in r.pairs[0])
    assert _pybullet_pairs(world, down, None) == set(map(tuple, r.pairs[0]))
    # The table and the object can be left out.
    assert not model.check(down, table=False).collides[0]
    assert not model.check(down, table=False, obstacles=False, self_collision=True).collides[0]


def test_arm_against_arm(robot):
    model = CollisionModel(robot, table=False)
    q = HOME.copy()
    # Both arms reach to the same point in front of the chest.
    right = robot.arm("right")
    target = make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), (0.35, 0.0, 1.10))
    res = right.ik(target, np.random.default_rng(0))
    assert res.success
    from planners.kinematics import mirror_configuration

    q[3:9] = res.q
    q[9:15] = mirror_configuration(res.q)
    r = model.check(q, return_pairs=True)
    assert r.collides[0]
    assert any(a.lower().startswith("larm") and b.lower().startswith("rarm") for a, b in r.pairs[0])


def test_obstacles_move_and_go(robot):
    model = CollisionModel(robot, table=False)
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    tcp = robot.arm("right").fk(HOME[shared_robot().columns("right")])
    model.add_obstacle("box", [box], tcp)
    r = model.check(HOME, return_pairs=True)
    assert r.collides[0] and ("box", "rarm_finger0") in r.pairs[0] or ("box", "rarm_finger1") in r.pairs[0]
    model.set_obstacle_pose("box", make_pose(None, (2.0, 0.0, 0.0)))
    assert not model.check(HOME).collides[0]
    model.set_obstacle_pose("box", tcp)
    assert model.check(HOME).collides[0]
    model.remove_obstacle("box")
    assert not model.check(HOME).collides[0] and model.obstacles == []


def test_moving_one_obstacle_leaves_the_others_and_the_table_where_they_are(robot):
    # The static shapes' world poses are kept per (table, obstacles) set: a move must reach every set that
    # holds the obstacle, and only those may be worked out again.
    model = CollisionModel(robot)
    tcp = robot.arm("right").fk(HOME[shared_robot().columns("right")])
    away = make_pose(None, (2.0, 0.0, 0.0))
    model.add_obstacle("a", [trimesh.creation.box((0.1, 0.1, 0.1))], tcp)
    model.add_obstacle("b", [trimesh.creation.box((0.1, 0.1, 0.1))], away)
    sets = (True, ["a"], ["b"], False)
    assert [model.check(HOME, obstacles=o).collides[0] for o in sets] == [True, True, False, False]
    model.set_obstacle_pose("a", away)
    model.set_obstacle_pose("b", tcp)
    assert [model.check(HOME, obstacles=o).collides[0] for o in sets] == [True, False, True, False]
    model.set_obstacle_pose("b", tcp)  # the same pose again
    model.set_obstacle_pose("b", away)
    assert [model.check(HOME, obstacles=o).collides[0] for o in sets] == [False, False, False, False]
    below = make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), (0.40, -0.25, 0.915 - 0.01))
    ik = robot.arm("right").ik(below, np.random.default_rng(0))
    assert ik.success
    down = HOME.copy()
    down[3:9] = ik.q
    # The table stays in every set, and in none without it.
    assert [model.check(down, obstacles=o).collides[0] for o in sets] == [True, True, True, True]
    assert not model.check(down, table=False).collides[0]


def test_a_held_object_follows_attach_detach_and_its_own_pose(robot):
    # The held shapes' poses are kept between checks: each attach and detach must show at once.
    model = CollisionModel(robot, table=False)
    box = trimesh.creation.box((0.15, 0.15, 0.15))  # wider than the open jaw: it meets the left hand
    right = robot.arm("right").fk(HOME[shared_robot().columns("right")])
    left = robot.arm("left").fk(HOME[shared_robot().columns("left")])
    at_left = np.linalg.inv(right) @ left  # from the right TCP, the box sits in the left hand
    assert not model.check(HOME).collides[0]
    model.attach("held", [box], robot.tcp_link("right"), at_left)
    assert model.check(HOME).collides[0]
    model.detach("held")
    assert not model.check(HOME).collides[0]
    far = make_pose(None, (0.0, 0.0, 2.0))
    model.attach("held", [box], robot.tcp_link("right"), far)
    assert not model.check(HOME).collides[0]
    far[:3, 3] = at_left[:3, 3]  # the caller's array changing afterwards changes nothing
    far[:3, :3] = at_left[:3, :3]
    assert not model.check(HOME).collides[0]
    model.attach("held", [box], robot.tcp_link("right"), at_left)  # replaced
    assert model.check(HOME).collides[0]


def test_concave_obstacles_collide_by_their_surface(robot):
    model = CollisionModel(robot, table=False)
    # An open bin around the right gripper: inside the hollow it touches nothing, though
    # it is well inside the bin's convex hull; moved against a wall, it does.
    tcp = robot.arm("right").fk(HOME[shared_robot().columns("right")])
    bin_mesh = _open_box(0.4, 0.02)
    assert not bin_mesh.is_convex
    model.add_obstacle("bin", [bin_mesh], tcp @ make_pose(None, (-0.11, 0.0, 0.0)))
    assert not model.gripper_collides(tcp, 0.085, "bin")
    model.set_obstacle_pose("bin", tcp @ make_pose(None, (-0.11, 0.16, 0.0)))
    assert model.gripper_collides(tcp, 0.085, "bin")


def _open_box(size: float, wall: float) -> trimesh.Trimesh:
    """An open-top box, size across with walls of the given thickness, as one triangle mesh."""
    h = size / 2 - wall / 2
    parts = [trimesh.creation.box((size, size, wall), transform=make_pose(None, (0, 0, -h)))]
    for x, y, extent in ((h, 0, (wall, size, size)), (-h, 0, (wall, size, size)),
                         (0, h, (size, wall, size)), (0, -h, (size, wall, size))):
        parts.append(trimesh.creation.box(extent, transform=make_pose(None, (x, y, 0))))
    return trimesh.util.concatenate(parts)


def test_bad_input(robot):
    model = CollisionModel(robot)
    with pytest.raises(ValueError, match="shape"):
        model.check(np.zeros(14))
    with pytest.raises(ValueError, match="NaN"):
        model.check(np.full(15, np.nan))
    with pytest.raises(ValueError, match="vertices"):
        model.add_obstacle("bad", [(np.full((4, 3), np.nan), np.zeros((4, 3), int))])
    with pytest.raises(ValueError, match="taken"):
        model.add_obstacle("table", [trimesh.creation.box((0.1, 0.1, 0.1))])
    with pytest.raises(ValueError, match="narrow_phase"):
        CollisionModel(robot, narrow_phase="gjk")


def test_the_body_broad_phase_misses_no_pair(robot, prepared):
    # The T tube is 80 convex pieces, held and lying on the table. Grouping each object's
    # pieces into one body for the broad phase must find exactly the colliding shape pairs
    # that testing every shape pair on its own finds.
    from planners.collision import _group_pairs
    from planners.tasks import table_pose

    p = prepared["t_tube"]
    model = CollisionModel(robot)
    model.add_obstacle("object", list(p.object.pieces), table_pose(p.placements.poses[0], 0.4))
    model.attach("held", "object", shared_robot().tcp_link("right"), np.linalg.inv(p.grasps.poses[0]))
    rng = np.random.default_rng(3)
    q = np.tile(HOME, (300, 1))
    q[:, 3:9] = rng.uniform(robot.arm("right").lower, robot.arm("right").upper, (300, 6))
    q[:, 9:15] = rng.uniform(robot.arm("left").lower, robot.arm("left").upper, (300, 6))
    grouped = model.check(q, return_pairs=True)
    pairs = model._pairs(True, True, ("object",))
    assert len(pairs.starts) < len(pairs.shapes.link)  # the pieces are grouped
    model._pair_cache[(True, True, ("object",))] = _group_pairs(pairs.shapes, pairs.ia, pairs.ib,
                                                                np.arange(len(pairs.shapes.link)))
    alone = model.check(q, return_pairs=True)
    assert grouped.pairs == alone.pairs
    assert 0 < grouped.collides.sum() < len(q)


# -- the compiled broad phase and box test (planners/collision_kernels.py) against the numpy path --


def test_compiled_broad_phase_finds_the_numpy_paths_pairs(robot, prepared, monkeypatch):
    # The T tube's 80 convex pieces on the table and (in turns) held, a cylinder, margins, one arm
    # moving, scenes without the table, self-collision or the obstacles, both narrow phases:
    # verdicts and colliding pairs with the compiled path on and off, on seeded configurations.
    pytest.importorskip("numba")
    from planners.tasks import table_pose

    p = prepared["t_tube"]
    models = []
    for phase in ("auto", "fcl"):
        model = CollisionModel(robot, narrow_phase=phase)
        model.add_obstacle("tube", list(p.object.pieces), table_pose(p.placements.poses[0], 0.4))
        model.add_obstacle("object", [_object()], OBJECT_POSE)
        models.append(model)
    rng = np.random.default_rng(31)
    cases = []
    for i in range(160):
        n = int(rng.integers(1, 41))
        q, jaw = _random_configurations(robot, n, 100 + i)
        near = n // 2  # half of them near home: mostly free of collisions
        q[:near] = np.clip(HOME + rng.normal(0.0, 0.3, (near, len(HOME))), robot.lower, robot.upper)
        if i % 3 == 0:  # one arm's candidates, the rest of the robot as in row 0: the kernels reuse row 0
            arm = ("right", "left")[(i // 3) % 2]
            rest = np.setdiff1d(np.arange(len(HOME)), robot.columns(arm))
            q[:, rest] = q[0, rest]
            other = 1 - ("right", "left").index(arm)
            jaw[:, other] = jaw[0, other]
        kw = {"margin": (0.0, 0.0, 0.01, 0.04)[i % 4], "return_pairs": bool(i % 2),
              "moving": (None, None, "right", "left")[(i // 4) % 4], "table": bool((i // 3) % 4),
              "self_collision": bool((i // 7) % 3), "obstacles": (True, ["tube"], False, ["object"])[(i // 2) % 4]}
        cases.append((i % 7 == 0, (i // 5) % 2 == 1, q, jaw, kw))

    def run():
        out = []
        for fcl_phase, held, q, jaw, kw in cases:
            model = models[fcl_phase]
            if held:
                model.attach("held", "tube", robot.tcp_link("right"), np.linalg.inv(p.grasps.poses[0]))
            out.append(model.check(q, jaw, **kw))
            model.detach("held")
        return out

    fast = run()
    monkeypatch.setattr(CollisionModel, "FAST_PATH_ROWS", 0)
    monkeypatch.setattr(RobotModel, "FAST_PATH_ROWS", 0)
    for i, (a, b) in enumerate(zip(fast, run())):
        np.testing.assert_array_equal(a.collides, b.collides, err_msg=f"case {i}")
        assert a.pairs == b.pairs, f"case {i}"
    verdicts = np.concatenate([r.collides for r in fast])
    assert len(verdicts) > 2500 and 0.2 < verdicts.mean() < 0.8


def test_compiled_broad_phase_agrees_on_the_free_gripper(robot, prepared, monkeypatch):
    pytest.importorskip("numba")
    from planners.tasks import table_pose

    p = prepared["t_tube"]
    model = CollisionModel(robot)
    pose = table_pose(p.placements.poses[0], 0.4)
    model.add_obstacle("tube", list(p.object.pieces), pose)
    rng = np.random.default_rng(32)
    cases = []
    for i in range(60):
        n = int(rng.integers(1, 41))
        T = np.tile(pose, (n, 1, 1))
        T[:, :3, 3] += rng.normal(0.0, 0.08, (n, 3))
        axes = rng.normal(size=(n, 3))
        T[:, :3, :3] = axis_angle_matrix(axes / np.linalg.norm(axes, axis=1, keepdims=True), rng.uniform(-3, 3, n))
        cases.append((T, rng.uniform(0.0, 0.085, n), 0.005 * (i % 3)))
    fast = [model.gripper_collides(T, w, "tube", return_pairs=True, margin=m) for T, w, m in cases]
    monkeypatch.setattr(CollisionModel, "FAST_PATH_ROWS", 0)
    for i, ((T, w, m), (hit, names)) in enumerate(zip(cases, fast)):
        ref_hit, ref_names = model.gripper_collides(T, w, "tube", return_pairs=True, margin=m)
        np.testing.assert_array_equal(hit, ref_hit, err_msg=f"case {i}")
        assert names == ref_names, f"case {i}"
    verdicts = np.concatenate([h for h, _ in fast])
    assert 0.1 < verdicts.mean() < 0.9


def test_compiled_shape_poses_are_the_numpy_paths_bit_for_bit(robot, prepared, monkeypatch):
    # The robot's shapes and a held object's hang from links, the table's are fixed: the kernel
    # must give the numpy path's poses exactly, so that the broad phase sees the same values.
    pytest.importorskip("numba")
    from planners.collision import _mounted_numpy, compiled_kernels

    p = prepared["t_tube"]
    model = CollisionModel(robot)
    model.attach("held", list(p.object.pieces), robot.tcp_link("left"), np.linalg.inv(p.grasps.poses[3]))
    (held, link, T), = model.attachments()
    kernels = compiled_kernels()
    rng = np.random.default_rng(5)
    slot = np.concatenate([model._shape_slot, np.full(len(held.link), model._link_slot[link], dtype=np.int64)])
    origin = np.ascontiguousarray(np.concatenate([model.robot_shapes.origin, T @ held.origin]))
    fixed = np.ascontiguousarray(make_pose(None, (0.1, -0.2, 0.3)) @ model.table_shapes.origin)
    left = robot.columns("left")
    for n in (1, 2, 17, 64):
        for only_left in (False, True):
            q = rng.uniform(robot.lower, robot.upper, (n, len(robot.lower)))
            jaw = rng.uniform(0.0, 0.09, (n, 2))
            if only_left:  # the rest of the robot as in row 0: row 0's poses are copied
                rest = np.setdiff1d(np.arange(q.shape[1]), left)
                q[:, rest], jaw[:, 0] = q[0, rest], jaw[0, 0]
            links = robot.link_pose_array(q, jaw)
            with monkeypatch.context() as m:
                m.setattr(RobotModel, "FAST_PATH_ROWS", 0)
                assert np.array_equal(links, robot.link_pose_array(q, jaw)), (n, only_left)  # FK too
            fast, vary = kernels.shape_poses(links, slot, origin, fixed)
            slow = _mounted_numpy(links, slot, origin, fixed)
            assert fast.shape == (n, len(slot) + len(fixed), 4, 4)
            assert np.array_equal(fast, slow), (n, only_left)
            moved = (slow != slow[:1]).any(axis=(0, 2, 3))
            assert not (moved & ~vary).any()  # a shape that moves is never called unvarying
            if only_left and n > 1:
                on_left = np.isin(model.robot_shapes.link, robot.description.arm("left").links)
                assert vary[:len(on_left)][on_left].all() and not vary[len(slot):].any()
                on_right = np.isin(model.robot_shapes.link, robot.description.arm("right").links)
                assert on_right.any() and not vary[:len(on_right)][on_right].any()
                assert vary[len(model.robot_shapes.link):len(slot)].all()  # the object in the left hand
    # The models' own comparisons at first use found both kernels equal to numpy too.
    assert robot._kernel_tree is not None and model._shape_kernel is not None


def test_importing_planners_compiles_nothing():
    # numba and the kernels wait for the first link_poses or check call.
    import subprocess
    import sys

    code = ("import sys, planners, planners.collision, planners.kinematics, planners.motion; "
            "assert 'numba' not in sys.modules and 'planners.collision_kernels' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_pieces_boxes_kept_on_disk_are_the_ones_worked_out(robot, tmp_path, monkeypatch):
    # The T tube's 80 pieces (a metre away) and a concave bin: worked out, then loaded, then without a cache,
    # the same shapes to the bit, and the same answers.
    from planners.collision import _mesh_shapes
    from planners.objects import load_object

    far = [p.copy().apply_translation((0.0, 0.0, 1.0)) for p in load_object("t_tube").pieces]
    pieces = far + [_open_box(0.4, 0.02)]
    tcp = robot.arm("right").fk(HOME[shared_robot().columns("right")])
    made, answers = [], []
    for where in (tmp_path, tmp_path, "off"):
        monkeypatch.setenv("REGRASP_GYM_CACHE", str(where))
        with monkeypatch.context() as m:
            if len(made) == 1:  # the second time the boxes come from disk: working them out again fails
                m.setattr("trimesh.Trimesh.bounding_box_oriented", property(lambda self: 1 / 0))
            made.append(_mesh_shapes("object", pieces))
        model = CollisionModel(robot, table=False)
        model.add_obstacle("object", pieces, tcp @ make_pose(None, (-0.11, 0.0, 0.0)))
        answers.append([bool(model.gripper_collides(tcp @ make_pose(None, (0.0, dy, 0.0)), 0.085, "object"))
                        for dy in np.linspace(-0.25, 0.25, 21)])
        assert len(list(tmp_path.glob("piece_boxes-*.npz"))) == 1
    for other in made:
        np.testing.assert_array_equal(other.origin, made[0].origin)
        np.testing.assert_array_equal(other.half, made[0].half)
        assert [type(g).__name__ for g in other.geometry] == ["Convex"] * len(far) + ["BVHModel"]
    assert answers[0] == answers[1] == answers[2] and any(answers[0]) and not all(answers[0])
    # Another piece set (one piece moved) is another entry.
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path))
    moved = _mesh_shapes("object", pieces[:-1] + [pieces[-1].copy().apply_translation((0.001, 0.0, 0.0))])
    assert len(list(tmp_path.glob("piece_boxes-*.npz"))) == 2
    np.testing.assert_allclose(moved.origin[-1, :3, 3], made[0].origin[-1, :3, 3] + [0.001, 0.0, 0.0], atol=1e-12)
