"""The pybullet world: its own client, robot state, objects, contacts, rendering, closing."""

from __future__ import annotations

import gc

import numpy as np
import pybullet as pb
import pytest
import trimesh

from planners.kinematics import shared_robot
from planners.transforms import make_pose
from regrasp_gym.world import Camera, World, _broadphase_pair, collision_groups

HOME = shared_robot().home


def test_render_has_the_configured_shape_and_is_not_blank():
    with World(camera=Camera(width=96, height=64)) as w:
        img = w.render()
        assert img.shape == (64, 96, 3) and img.dtype == np.uint8
        # Not blank: real contrast, several shades, and the table's brown is in view.
        assert img.std() > 20 and len(np.unique(img.reshape(-1, 3), axis=0)) > 8
        r, g, b = (img[..., k].astype(int) for k in range(3))
        assert np.mean((r - b > 40) & (r > 80)) > 0.05
        wide = w.render(Camera(width=40, height=30, yaw=120))
        assert wide.shape == (30, 40, 3)
    with pytest.raises(ValueError, match="camera size"):
        Camera(width=0)


def test_each_world_owns_its_client_and_closes_cleanly():
    a, b = World(), World(table=False)
    assert a.client != b.client
    assert "table" in a.bodies and "table" not in b.bodies
    q = HOME.copy()
    q[3] = 0.5
    a.set_joint_positions(q)
    np.testing.assert_allclose(a.joint_positions(), q)
    np.testing.assert_allclose(b.joint_positions(), HOME)  # b is untouched
    ca = a.client
    a.close()
    a.close()  # twice is fine
    assert a.closed and not pb.isConnected(ca)
    with pytest.raises(RuntimeError, match="closed"):
        a.render()
    cb = b.client
    del b
    gc.collect()
    assert not pb.isConnected(cb)


def test_no_clients_leak():
    before = _connected()
    for _ in range(5):
        with World():
            pass
    assert _connected() == before


def _connected() -> int:
    return sum(pb.isConnected(i) for i in range(64))


def test_objects_poses_and_contacts(world):
    world.set_joint_positions(HOME)
    box = trimesh.creation.box((0.06, 0.04, 0.03))
    pose = make_pose(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), (0.40, 0.0, 0.915 + 0.015))
    world.load_object("box", box, pose, mass=0.1)
    try:
        np.testing.assert_allclose(world.pose("box"), pose, atol=1e-7)
        # Resting on the table: a contact with the table, none with the robot.
        names = {(c.body_a, c.body_b) for c in world.contacts("box", max_distance=1e-3)}
        assert ("box", "table") in names and not world.contacts("robot", "box")
        world.step(240)  # one second: it stays put
        np.testing.assert_allclose(world.pose("box")[:3, 3], pose[:3, 3], atol=2e-3)
        with pytest.raises(ValueError, match="exists"):
            world.load_object("box", box)
    finally:
        world.remove("box")
    assert "box" not in world.bodies


def test_a_body_loaded_after_another_is_placed_by_its_own_centre_of_mass(world):
    # pybullet gives a removed body's id to the next one, so the inertial frame kept per id must go with it.
    pose = make_pose(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), (0.45, 0.1, 1.2))
    uids = []
    for name, shift in (("a", (0.03, 0.0, 0.0)), ("b", (0.0, -0.05, 0.01))):
        mesh = trimesh.creation.box((0.06, 0.04, 0.03))
        mesh.apply_translation(shift)  # its centre of mass off the body's frame
        world.load_object(name, mesh, pose, mass=0.1)
        try:
            uids.append(world.body_id(name))
            pos, _ = pb.getBasePositionAndOrientation(uids[-1], physicsClientId=world.client)
            np.testing.assert_allclose(pos, pose[:3, :3] @ mesh.center_mass + pose[:3, 3], atol=1e-9)
            np.testing.assert_allclose(world.pose(name), pose, atol=1e-9)
            moved = pose @ make_pose(None, (0.0, 0.02, 0.0))
            world.set_pose(name, moved)
            np.testing.assert_allclose(world.pose(name), moved, atol=1e-9)
        finally:
            world.remove(name)
    assert uids[0] == uids[1]  # the case this test is for


def test_bad_input_is_rejected(world):
    with pytest.raises(ValueError, match="15"):
        world.set_joint_positions(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        world.set_joint_positions(np.full(15, np.nan))
    with pytest.raises(KeyError, match="no body"):
        world.pose("nothing")
    with pytest.raises(ValueError, match="4x4"):
        world.set_pose("table", np.eye(3))
    with pytest.raises(ValueError, match="cannot be removed"):
        world.remove("robot")


def test_jaw_and_tcp(world, robot):
    world.set_joint_positions(HOME, jaw=[0.02, 0.085])
    for arm, width in (("right", 0.02), ("left", 0.085)):
        tcp = world.tcp_pose(arm)
        p0, p1 = (np.linalg.inv(tcp) @ world.link_pose(pad) for pad in robot.gripper(arm).pads)
        thickness = robot.urdf.links[robot.gripper(arm).pads[0]].shapes[0].size[1]
        assert p0[1, 3] - p1[1, 3] - thickness == pytest.approx(width, abs=1e-6)  # between the pads' faces
        assert world.jaw_width(arm) == pytest.approx(width, abs=1e-9)
    world.set_joint_positions(HOME, jaw=[0.085, 0.085])


def test_an_unknown_arm_name_is_refused():
    with World() as world:
        with pytest.raises(ValueError, match="arm"):
            world.set_arm_positions("middle", np.zeros(6))


def test_kinematic_playback_sees_self_collisions_after_a_settle():
    # Bullet finds no contacts between two sleeping links: a robot left asleep after an object
    # settled would go on through itself unseen. Configurations the planners' model finds
    # self-colliding must show a self-contact after every settle.
    from planners.collision import CollisionModel
    from regrasp_gym.playback import Player

    robot = shared_robot()
    q = _random_configurations(600, np.random.default_rng(0))
    bad = q[CollisionModel(robot).check(q, table=False, obstacles=False).collides][:20]
    assert len(bad) == 20
    with World() as w:
        w.load_object("object", trimesh.creation.box((0.05, 0.05, 0.05)), make_pose(None, (0.45, 0.0, 0.95)))
        player = Player(w, None, "object")  # kinematic playback; settling needs no grasps
        found = []
        for qi in bad:
            player.settle()
            w.set_joint_positions(qi)
            found.append(any(c.body_b == "robot" for c in w.contacts("robot")))
    assert all(found)


@pytest.mark.parametrize("physics,grasp", [(False, "fixed"), (True, "fixed"), (True, "friction")])
def test_a_reset_settles_the_object_apart_from_the_robot_as_beside_it(prepared, physics, grasp):
    # Bullet solves bodies that touch nothing apart: with the arms home, the object settles at the
    # same pose in a world without the robot as beside it, where a settle costs a tenth as much.
    from planners.tasks import WORK_SPOT, table_pose
    from regrasp_gym.playback import Player

    rng = np.random.default_rng(0)
    for name, p in prepared.items():
        obj = p.object
        with World() as beside, World() as main, World(robot=False) as apart:
            for w in (beside, main, apart):
                w.load_object("object", obj.mesh, pieces=obj.pieces)
            near = Player(beside, p.grasps, "object", physics=physics, grasp=grasp, settle=False)
            far = Player(main, p.grasps, "object", physics=physics, grasp=grasp, settle=False, settle_world=apart)
            for _ in range(4):
                T = table_pose(p.placements.poses[rng.integers(len(p.placements))], rng.uniform(-np.pi, np.pi),
                               WORK_SPOT)
                near.reset(pose=T)
                far.reset(pose=T)
                settled = beside.pose("object")
                assert not np.array_equal(settled, T) and np.abs(settled[:3, 3] - T[:3, 3]).max() < 2e-3, name
                np.testing.assert_allclose(main.pose("object"), settled, rtol=0, atol=1e-12, err_msg=name)
                assert np.array_equal(apart.pose("object"), settled), name


def _random_task(p, rng: np.random.Generator):
    """A task between two of the object's four most stable placements, at random yaws."""
    from planners.tasks import Task

    a, b = rng.integers(min(4, len(p.placements)), size=2)
    return Task(int(a), int(b), rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi))


def _play_both_ways(p, plan, task):
    """Kinematic playback of a plan beside the robot only, and with a world apart for the settles: per way,
    (final object pose, contacts as (step, waypoint, links), the robot's joints left in the world, the
    player's joints, settles made apart)."""
    from planners.tasks import table_pose
    from regrasp_gym.playback import Player

    init = table_pose(p.placements.poses[task.init_placement], task.init_yaw, task.spot)
    out = []
    for apart_too in (False, True):
        with World() as w, World(robot=False) as apart:
            for x in (w, apart):
                x.load_object("object", p.object.mesh, init, pieces=p.object.pieces)
            player = Player(w, p.grasps, "object", settle_world=apart if apart_too else None)
            found = []
            for k, step in enumerate(plan.steps):
                found += player.execute(step, k)
            player.settle()
            out.append((w.pose("object"), sorted((k, i, c.link_a, c.body_b, c.link_b) for k, i, c in found),
                        w.joint_positions(), player.q.copy(), player.apart_settles))
    return out


def test_kinematic_place_settles_apart_from_a_clear_robot_keep_the_verdicts(prepared, handovers):
    # A place leaves the open fingers millimetres from the object: Bullet keeps contact points there that
    # push nothing, but they put the robot's joint motors into the object's solve. Apart from the robot
    # the object settles within that solve's tolerance of where it settles beside it (3.3e-5 m and
    # 5.7e-4 rad at most over these 12 plans, measured), far inside the judge's 0.01 m and 3 degrees; the
    # contacts found are the same, and the robot ends where the playback put it, to the bit.
    from planners.registry import make_planner
    from planners.transforms import rotation_angle

    rng = np.random.default_rng(3)
    played = 0
    for name, p in prepared.items():
        for kind in ("single", "dual"):
            planner = make_planner(kind, p, handovers=handovers[name])
            for _ in range(2):
                task = _random_task(p, rng)
                plan = planner.plan(task, np.random.default_rng(played))
                if not plan.success:
                    continue
                played += 1
                (near, c_near, q_near, _, n_near), (far, c_far, q_far, q_played, n_far) = _play_both_ways(p, plan, task)
                places = sum(s.kind == "place" for s in plan.steps)
                assert n_near == 0 and n_far == places + 2, (name, kind)  # reset, every place, the end
                assert c_far == c_near, (name, kind)
                assert np.linalg.norm(far[:3, 3] - near[:3, 3]) < 1e-4, (name, kind)
                assert rotation_angle(far[:3, :3], near[:3, :3]) < 1e-3, (name, kind)
                # Put back after settles beside it; never stepped with settles apart.
                np.testing.assert_array_equal(q_far, q_played)
                np.testing.assert_allclose(q_near, q_played, rtol=0, atol=1e-6)
    assert played >= 8


def test_a_settle_the_robot_may_touch_stays_beside_it(prepared):
    # An object let go between the open fingers of a hand at home, millimetres from them, falls farther
    # than that gap, so it cannot settle apart: it settles beside the robot, as without a world apart.
    from regrasp_gym.playback import Player

    p = prepared["box_part"]
    poses = []
    for apart_too in (False, True):
        with World() as w, World(robot=False) as apart:
            for x in (w, apart):
                x.load_object("object", p.object.mesh, pieces=p.object.pieces)
            player = Player(w, p.grasps, "object", settle=False, settle_world=apart if apart_too else None)
            T = make_pose(None, w.tcp_pose("right")[:3, 3] - [0.0, 0.0, 0.02])  # between the open fingers
            w.set_pose("object", T)
            assert 0.0 < w.distance("robot", "object") < 0.01
            player.settle()
            poses.append((w.pose("object"), player.apart_settles))
    (near, n_near), (far, n_far) = poses
    assert n_near == 0 and n_far == 0
    np.testing.assert_array_equal(far, near)
    assert near[2, 3] < T[2, 3] - 0.01  # it fell


def test_a_mesh_changed_in_place_loads_as_it_is_now():
    # Worlds keep the OBJ texts they write per process, by the meshes' content: a mesh scaled in place
    # after one load is the scaled mesh at the next, its collision shape and its drawing alike.
    import pybullet as pb

    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    with World(robot=False) as w:
        w.load_object("before", mesh, make_pose(None, (0.0, 0.0, 1.5)), pieces=[mesh])
        mesh.apply_scale(2.0)
        w.load_object("after", mesh, make_pose(None, (0.5, 0.0, 1.5)), pieces=[mesh])
        widths = [np.subtract(*pb.getAABB(w.body_id(n), physicsClientId=w.client)[::-1])
                  for n in ("before", "after")]
        shapes = [pb.getVisualShapeData(w.body_id(n), physicsClientId=w.client)[0][3] for n in ("before", "after")]
    np.testing.assert_allclose(widths[1] - widths[0], 0.05, atol=1e-6)  # a box's bounds, padded alike
    assert shapes[0] == shapes[1]  # both meshes drawn at scale 1: the text holds the size


def _random_configurations(n: int, rng: np.random.Generator) -> np.ndarray:
    """n robot configurations (n, J): home, both arms drawn uniformly within their limits."""
    robot = shared_robot()
    q = np.tile(robot.home, (n, 1))
    for arm in ("right", "left"):
        q[:, robot.columns(arm)] = robot.arm(arm).random_configurations(rng, n)
    return q


def _same_robot_contacts(a: World, b: World, n: int, seed: int) -> int:
    """Assert two worlds' robots touch the same (themselves, the table, ...) at n random configurations of both
    arms; how many of them touch the robot itself."""
    touching = 0
    for qi in _random_configurations(n, np.random.default_rng(seed)):
        for w in (a, b):
            w.set_joint_positions(qi)
        found = a.contacts("robot")
        assert found == b.contacts("robot")
        touching += any(c.body_b == "robot" for c in found)
    return touching


def test_collision_groups_encode_the_allowed_pairs_exactly():
    # A chain 0-1-2-3 under a fixed base -1, links 4 and 5 on link 1; allowed: (0, 2) and (3, 4).
    parents = (-1, 0, 1, 2, 1, 1)
    shaped = (-1, 0, 1, 2, 3, 4, 5)
    allowed = frozenset({frozenset((0, 2)), frozenset((3, 4))})
    groups = {link: (g, m) for link, g, m in collision_groups(shaped, parents, allowed)}

    def parent(i):
        return parents[i] if i >= 0 else None

    dynamic, static = (1, -1), (2, -1 ^ 2)  # pybullet's default filters of other bodies
    for i in shaped:
        for j in shaped:
            if i < j:
                expected = frozenset((i, j)) not in allowed and parent(i) != j and parent(j) != i
                (gi, mi), (gj, mj) = groups[i], groups[j]
                assert bool(gi & mj) == bool(gj & mi) == expected, (i, j)  # both ways alike
        assert _broadphase_pair(groups[i], dynamic)  # every link meets moving bodies
        # Links meet static bodies (the table); the fixed base does not, as by default (static group).
        assert _broadphase_pair(groups[i], static) == (i >= 0)
        assert (groups[i][0] == 2) == (i < 0) and groups[i][0] & 1 == 0
    # 40 links whose relations all differ need more than the 30 free bits: no encoding.
    rng = np.random.default_rng(0)
    pairs = frozenset(frozenset((i, j)) for i in range(40) for j in range(i + 1, 40) if rng.random() < 0.5)
    assert collision_groups(tuple(range(40)), (-1,) * 40, pairs) is None


def test_pybullet_pairs_shapes_when_either_group_is_in_the_others_mask():
    # The filter rule the groups above and the contacts' shortcut stand on: a pair has contact points
    # after a collision detection just when _broadphase_pair says so.
    for ga, ma, gb, mb in [(4, 8, 8, 4), (4, 8, 8, 0), (4, 0, 8, 0), (4, 8, 16, 4), (4, 4, 8, 8), (2, 1, 2, -3)]:
        client = pb.connect(pb.DIRECT)
        try:
            box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.1] * 3, physicsClientId=client)
            a, b = (pb.createMultiBody(1.0, box, basePosition=[x, 0, 0], physicsClientId=client) for x in (0, 0.15))
            pb.setCollisionFilterGroupMask(a, -1, ga, ma, physicsClientId=client)
            pb.setCollisionFilterGroupMask(b, -1, gb, mb, physicsClientId=client)
            pb.performCollisionDetection(physicsClientId=client)
            touching = bool(pb.getContactPoints(a, b, physicsClientId=client))
        finally:
            pb.disconnect(client)
        assert touching == _broadphase_pair((ga, ma), (gb, mb)), (ga, ma, gb, mb)


def test_the_robots_groups_filter_what_its_pair_filters_did(monkeypatch):
    """The world's robot filters its self-collisions by groups and masks; the SRDF's pairs filtered one by
    one (the fallback) give the same contacts with itself and the table at 200 random configurations."""
    grouped = World()
    monkeypatch.setattr("regrasp_gym.world.collision_groups", lambda *a: None)
    paired = World()
    try:
        touching = _same_robot_contacts(grouped, paired, 200, seed=7)
    finally:
        grouped.close()
        paired.close()
    assert touching > 100  # most random configurations fold an arm into the body


def test_contacts_with_other_bodies_are_those_of_every_link_pair():
    """``contacts("robot")`` asks pybullet for the closest points of the link pairs that have contact points
    after a collision detection, and of the fixed pairs the broadphase never pairs (the robot's base and static
    bodies); asked of one other body it asks every link pair. Both give the same contacts with the table, a
    moving object and a static one, at random configurations, and ``ignore`` leaves out just its pairs."""
    rng = np.random.default_rng(11)
    part = trimesh.creation.annulus(0.02, 0.05, 0.08)
    with World() as w:
        w.load_object("object", part, make_pose(None, (0.42, -0.12, 0.96)), mass=0.1)
        w.load_object("fixture", trimesh.creation.box((0.1, 0.1, 0.1)), make_pose(None, (0.35, 0.15, 1.0)), mass=0.0)
        # A static post against the robot's fixed base for the first half, then moved away.
        w.load_object("post", trimesh.creation.box((0.1, 0.1, 0.3)), make_pose(None, (0.05, 0.0, 0.5)), mass=0.0)
        hand = w.gripper("right").links
        hits = dict.fromkeys(("table", "object", "fixture", "post"), 0)
        for k, q in enumerate(_random_configurations(400, rng)):
            if k == 200:
                w.set_pose("post", make_pose(None, (0.05, 0.0, -1.0)))
            w.set_joint_positions(q)
            ignore = [(link, "object") for link in hand] if k % 2 else []
            found = w.contacts("robot", ignore=ignore)
            for other in hits:
                every = [c for c in w.contacts("robot", other) if (c.link_a, other) not in ignore]
                assert [c for c in found if c.body_b == other] == every
                hits[other] += bool(every)
        with pytest.raises(KeyError, match="ignore names links"):
            w.contacts("robot", ignore=[("no_such_link", "object")])
    assert min(hits.values()) >= 5 and hits["post"] == 200, hits


def test_follow_moves_an_arm_and_carries_the_held_body_as_set_pose_would():
    # One waypoint per iteration: the arm at it, and the body where set_pose puts it from the holding
    # hand's TCP (the moving one or the other), to the bit.
    robot, rng = shared_robot(), np.random.default_rng(3)
    box = trimesh.creation.box((0.04, 0.03, 0.02))
    held = make_pose(None, (0.05, 0.0, 0.01))
    with World() as w, World() as ref:
        for world in (w, ref):
            world.load_object("object", box, make_pose(None, (0.45, 0.0, 0.95)))
        for arm, holder in (("right", "right"), ("right", "left"), ("left", None)):
            points = robot.arm(arm).random_configurations(rng, 4)
            for k in w.follow(arm, points, None if holder is None else "object", held, held_by=holder):
                ref.set_arm_positions(arm, points[k])
                if holder is not None:
                    ref.set_pose("object", ref.tcp_pose(holder) @ held)
                np.testing.assert_array_equal(w.joint_positions(), ref.joint_positions())
                np.testing.assert_array_equal(w.pose("object"), ref.pose("object"))
            assert k == len(points) - 1
        for bad in (np.zeros((2, 5)), np.full((2, 6), np.nan)):
            with pytest.raises(ValueError, match="points"):
                next(w.follow("right", bad))
        with pytest.raises(ValueError, match="tcp_to_body"):
            next(w.follow("right", np.zeros((1, 6)), "object", np.eye(3)))


def test_links_kept_apart_are_neither_collided_nor_reported(prepared):
    # An object held in the right hand, its pads pressed 2 mm into it, carried through random arm motions in two
    # worlds: with the hand kept apart, pybullet makes no contact points between them, and every contact but
    # those is the other world's; let again, even unmoved, or after a renewal, the hand's contacts are back.
    from planners.transforms import invert_pose

    p = prepared["box_part"]
    g = int(np.argmax(p.grasps.jaw))
    held = invert_pose(p.grasps.poses[g])
    hand = shared_robot().gripper("right").links
    rng = np.random.default_rng(5)
    with World() as w, World() as ref:
        for x in (w, ref):
            x.set_jaw("right", float(p.grasps.jaw[g]) - 0.004)
            x.load_object("object", p.object.mesh, x.tcp_pose("right") @ held, pieces=p.object.pieces)
        w.set_collision("robot", hand, "object", False)
        w.set_collision("robot", hand, "object", False)  # twice: as once
        points = shared_robot().arm("right").random_configurations(rng, 40)
        pressed = seen = 0
        for k in w.follow("right", points, "object", held):
            ref.set_arm_positions("right", points[k])
            ref.set_pose("object", ref.tcp_pose("right") @ held)
            pb.performCollisionDetection(physicsClientId=w.client)
            uid = w.body_id("robot")
            touching = {pb.getJointInfo(uid, pt[3], physicsClientId=w.client)[12].decode()
                        for pt in pb.getContactPoints(bodyA=uid, bodyB=w.body_id("object"), physicsClientId=w.client)
                        if pt[3] >= 0}  # the base (-1) is no hand link
            assert not touching & set(hand)
            theirs = ref.contacts("robot")
            in_hand = [c for c in theirs if c.body_b == "object" and c.link_a in hand]
            pressed += bool(in_hand)
            seen += len(theirs) > len(in_hand)
            assert w.contacts("robot") == [c for c in theirs if c not in in_hand]
            assert w.contacts("robot", "object") == [c for c in ref.contacts("robot", "object") if c not in in_hand]
        assert pressed == len(points) and seen > 0  # the pads always pressed; other contacts met too
        w.set_collision("robot", hand, "object", True)
        assert w.contacts("robot") == ref.contacts("robot")
        w.set_collision("robot", hand, "object", False)
        w.renew()
        w.set_jaw("right", float(p.grasps.jaw[g]) - 0.004)
        w.load_object("object", p.object.mesh, w.tcp_pose("right") @ held, pieces=p.object.pieces)
        assert {c.link_a for c in w.contacts("robot", "object")} & set(hand)  # a new world collides them
        with pytest.raises(KeyError, match="no links"):
            w.set_collision("robot", ["no_such_link"], "object", False)
        with pytest.raises(KeyError):
            w.set_collision("robot", hand, "no_such_body", False)


def test_a_kinematic_judge_keeping_the_holding_hand_apart_reports_as_one_that_does_not(prepared, handovers,
                                                                                      monkeypatch):
    # The holding hand and the object are kept apart only where no one asks about them: the same reports, to
    # the bit, as when Bullet collides them at every waypoint.
    from planners.registry import make_planner
    from regrasp_gym.playback import Judge

    rng = np.random.default_rng(11)
    plans = []
    for name, kind in (("t_tube", "single"), ("box_part", "dual"), ("l_block", "single")):
        p = prepared[name]
        planner = make_planner(kind, p, handovers=handovers[name])
        while True:
            task = _random_task(p, rng)
            plan = planner.plan(task, np.random.default_rng(0))
            if plan.success and len(plan.steps) >= 2:
                plans.append((p, task, plan))
                break

    def reports():
        with Judge() as judge:
            return [judge(p, task, plan) for p, task, plan in plans]

    kept = reports()
    monkeypatch.setattr(World, "set_collision", lambda *args: None)
    for a, b in zip(kept, reports()):
        np.testing.assert_array_equal(a.final_pose, b.final_pose)
        assert a.contacts == b.contacts and a.dropped == b.dropped


def test_a_renewed_world_reads_the_same_mesh_from_the_same_file():
    # pybullet keeps every mesh file it has read, by name, for the life of its connection, renewals
    # included: a world names its files by their content, so the same mesh loaded again after a renewal
    # is read from the file read before (memory stays put), and another mesh gets files of its own.
    box, other = trimesh.creation.box((0.05, 0.04, 0.03)), trimesh.creation.box((0.06, 0.04, 0.03))
    with World(robot=False) as w:
        def drawn_from(name):  # the mesh file a body's drawing was read from (its pieces' file goes alike)
            return pb.getVisualShapeData(w.body_id(name), physicsClientId=w.client)[0][4].decode()

        w.load_object("object", box)
        first = drawn_from("object")
        w.renew()
        w.load_object("object", box)
        assert drawn_from("object") == first and first.endswith(".obj")
        w.load_object("other", other)
        assert drawn_from("other") != first


def test_a_renewed_world_is_a_new_one():
    # World.renew keeps the connection and makes everything else over: the bodies, the settings a
    # world had changed (friction grasps' solver iterations), the files it wrote.
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    with World() as used, World() as new:
        used.load_object("object", box, make_pose(None, (0.45, 0.0, 0.95)))
        used.enable_friction_grasps("object", 0.9)
        used.set_joint_positions(np.where(np.arange(len(HOME)) == 3, 0.5, HOME))
        used.step(30)
        client = used.client
        assert pb.getPhysicsEngineParameters(physicsClientId=client) != pb.getPhysicsEngineParameters(
            physicsClientId=new.client)
        used.renew()
        assert used.client == client and used.bodies == new.bodies == ["robot", "table"]
        assert pb.getPhysicsEngineParameters(physicsClientId=client) == pb.getPhysicsEngineParameters(
            physicsClientId=new.client)
        np.testing.assert_array_equal(used.joint_positions(), new.joint_positions())
        # The same drop onto the table and the same contacts, to the bit.
        for w in (used, new):
            w.load_object("object", box, make_pose(None, (0.45, 0.0, 0.93)))
            w.step(120)
        np.testing.assert_array_equal(used.pose("object"), new.pose("object"))
        assert used.contacts("object") == new.contacts("object") and used.contacts("object")
        # The SRDF's allowed pairs are filtered out again: the same self-contacts at random configurations.
        assert _same_robot_contacts(used, new, 40, seed=5) >= 5
    with pytest.raises(RuntimeError, match="closed"):
        used.renew()


@pytest.mark.slow
def test_a_judge_that_played_other_plans_gives_a_new_worlds_verdicts(prepared, handovers):
    # The judge renews its worlds for every plan: after physics with friction grasps and other plans, a
    # plan's report is the one of worlds made for it alone (validate), to the bit.
    from planners.registry import make_planner
    from planners.tasks import Task
    from regrasp_gym.playback import Judge, validate

    p = prepared["box_part"]
    plans = [(kind, task, make_planner(kind, p, handovers=handovers["box_part"]).plan(task, np.random.default_rng(1)))
             for kind, task in (("single", Task(0, 2, 0.4, -1.0)), ("dual", Task(1, 3, 2.0, 0.3)))]
    assert all(plan.success for _, _, plan in plans)
    runs = [({"physics": True, "grasp": "friction"}, plans[0]), ({}, plans[1]), ({}, plans[0])]
    with Judge() as judge:
        for kw, (kind, task, plan) in runs:
            a, b = judge(p, task, plan, **kw), validate(p, task, plan, **kw)
            np.testing.assert_array_equal(a.final_pose, b.final_pose, err_msg=f"{kind} {kw}")
            assert a.contacts == b.contacts and a.dropped == b.dropped and a.failure == b.failure, (kind, kw)
