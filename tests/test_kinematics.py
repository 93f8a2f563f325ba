"""Batched FK, Jacobian and IK of both arms, against pybullet and against known answers."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from planners import kinematics
from planners.kinematics import ArmKinematics, RobotModel, mirror_configuration, shared_robot
from planners.transforms import axis_angle_matrix, make_pose, rotation_angle

HOME = shared_robot().home

ARMS = ("right", "left")
MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])


@pytest.mark.parametrize("arm", ARMS)
def test_fk_matches_pybullet_on_1000_random_configurations(robot, world, arm):
    kin = robot.arm(arm, waist_free=True)
    q = kin.random_configurations(np.random.default_rng(1), 1000)
    ours = kin.link_poses(q)
    tcp = kin.fk(q)
    worst_p = worst_r = 0.0
    for i in range(len(q)):
        full = robot.full(arm, q[i, 1:])[0]
        full[robot.joint_order.index(robot.description.waist_joint)] = q[i, 0]
        world.set_joint_positions(full)
        for link in kin.link_names:
            T = world.link_pose(link)
            worst_p = max(worst_p, float(np.abs(T[:3, 3] - ours[link][i, :3, 3]).max()))
            worst_r = max(worst_r, float(rotation_angle(T[:3, :3], ours[link][i, :3, :3])))
        np.testing.assert_array_equal(tcp[i], ours[kin.tip][i])
    # pybullet reports link states in single precision, hence 1e-6 rather than 1e-12.
    assert worst_p < 1e-6 and worst_r < 1e-6, (worst_p, worst_r)


def test_chain_fk_equals_tree_fk_exactly(robot):
    rng = np.random.default_rng(2)
    q = rng.uniform(robot.lower, robot.upper, size=(200, 15))
    tree = robot.link_poses(q)
    for arm, cols in (("right", slice(3, 9)), ("left", slice(9, 15))):
        chain = robot.arm(arm).link_poses(q[:, cols], waist=q[:, 0])
        for name, T in chain.items():
            np.testing.assert_allclose(T, tree[name], atol=1e-12)


def test_zero_configuration_known_answer(robot):
    # At zero angles the right TCP is the sum of the tabulated offsets: shoulder
    # (0, -0.145, 0.370296) from the waist, then (0, -0.095, -0.25), (-0.03, 0, 0),
    # (0, 0, -0.235), (-0.047, 0, -0.09) turned by the 15-degree shoulder roll, then
    # 0.198 m along -x to the grasp centre.
    c, s = np.cos(0.261799), np.sin(0.261799)
    roll = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    offsets = np.array([0, -0.095, -0.25]) + [-0.03, 0, 0] + [0, 0, -0.235] + [-0.047, 0, -0.09] + [-0.198, 0, 0]
    expected = np.array([0, -0.145, 0.97 + 0.370296]) + roll @ offsets
    np.testing.assert_allclose(robot.arm("right").fk(np.zeros(6))[:3, 3], expected, atol=1e-12)
    np.testing.assert_allclose(robot.arm("right").fk(np.zeros(6))[:3, 0], roll @ [-1, 0, 0], atol=1e-12)


def test_left_arm_is_the_mirror_image_of_the_right(robot):
    right, left = robot.arm("right"), robot.arm("left")
    q = right.random_configurations(np.random.default_rng(3), 500)
    qm = mirror_configuration(q)
    # The mirrored values are inside the left arm's (mirrored) limits.
    assert np.all((qm >= left.lower) & (qm <= left.upper))
    np.testing.assert_allclose(left.fk(qm), MIRROR @ right.fk(q) @ MIRROR, atol=1e-12)
    flip = np.array([-1, 1, 1, -1, 1, -1])
    np.testing.assert_allclose(np.minimum(right.lower * flip, right.upper * flip), left.lower)
    np.testing.assert_allclose(np.maximum(right.lower * flip, right.upper * flip), left.upper)
    # With the waist free too.
    rw, lw = robot.arm("right", True), robot.arm("left", True)
    q7 = rw.random_configurations(np.random.default_rng(4), 200)
    np.testing.assert_allclose(lw.fk(mirror_configuration(q7)), MIRROR @ rw.fk(q7) @ MIRROR, atol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_jacobian_matches_finite_differences(robot, arm):
    kin = robot.arm(arm, waist_free=True)
    q = kin.random_configurations(np.random.default_rng(5), 20)
    J = kin.jacobian(q)
    h = 1e-6
    for k in range(kin.dof):
        dq = np.zeros(kin.dof)
        dq[k] = h
        Tp, Tm = kin.fk(q + dq), kin.fk(q - dq)
        dp = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(kin.fk(q)[:, :3, :3], 1, 2)
        w = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=1)
        np.testing.assert_allclose(J[:, :3, k], dp, atol=1e-7)
        np.testing.assert_allclose(J[:, 3:, k], w, atol=1e-7)


def test_manipulability_is_the_jacobian_volume_and_ignores_the_waist(robot):
    kin = robot.arm("right")
    q = kin.random_configurations(np.random.default_rng(12), 50)
    m = kin.manipulability(q)
    J = kin.jacobian(q)
    np.testing.assert_allclose(m, np.sqrt(np.linalg.det(J @ np.swapaxes(J, 1, 2))), rtol=1e-10)
    # Turning the whole arm about the waist turns J as a whole: its volume stays.
    np.testing.assert_allclose(kin.manipulability(q, waist=0.7), m, rtol=1e-9)
    # Folding the elbow onto its upper arm (J2 at its lower limit) loses volume.
    bent, folded = np.array([0.0, -0.5, -1.5, 0.3, -0.5, 0.0]), np.array([0.0, -0.5, -2.75762, 0.3, -0.5, 0.0])
    assert kin.manipulability(folded) < kin.manipulability(bent)


@pytest.mark.parametrize("arm", ARMS)
def test_ik_round_trip_on_1000_poses(robot, arm):
    kin = robot.arm(arm)
    q = kin.random_configurations(np.random.default_rng(6), 1000)
    targets = kin.fk(q)
    res = kin.ik(targets, np.random.default_rng(7))
    assert res.success.mean() >= 0.99, res.success.mean()
    assert np.all((res.q >= kin.lower) & (res.q <= kin.upper))
    T = kin.fk(res.q[res.success])
    assert np.abs(T[:, :3, 3] - targets[res.success, :3, 3]).max() < 1e-4
    assert rotation_angle(T[:, :3, :3], targets[res.success, :3, :3]).max() < 1e-3
    # The reported residuals are the real ones.
    T_all = kin.fk(res.q)
    np.testing.assert_allclose(np.linalg.norm(T_all[:, :3, 3] - targets[:, :3, 3], axis=1), res.position_error,
                               atol=1e-12)


def test_ik_with_a_turned_waist_and_with_the_waist_free(robot):
    kin = robot.arm("right")
    rng = np.random.default_rng(8)
    q = kin.random_configurations(rng, 200)
    waist = rng.uniform(-1.0, 1.0, 200)
    targets = kin.fk(q, waist=waist)
    res = kin.ik(targets, rng, waist=waist)
    assert res.success.mean() >= 0.99
    free = robot.arm("right", waist_free=True)
    res7 = free.ik(targets, rng)
    assert res7.success.mean() >= 0.95
    ok = res7.success
    assert np.abs(free.fk(res7.q[ok])[:, :3, 3] - targets[ok, :3, 3]).max() < 1e-4


def test_ik_is_deterministic_and_unreachable_targets_fail_quietly(robot):
    kin = robot.arm("right")
    q = kin.random_configurations(np.random.default_rng(9), 50)
    targets = kin.fk(q)
    far = targets[:10].copy()
    far[:, :3, 3] += [3.0, 0.0, 0.0]  # 3 m beyond the arm's reach
    all_targets = np.concatenate([targets, far])
    a = kin.ik(all_targets, np.random.default_rng(10))
    b = kin.ik(all_targets, np.random.default_rng(10))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.success, b.success)
    assert not a.success[50:].any()
    assert np.all(np.isfinite(a.q)) and np.all(a.position_error[50:] > 1.0)
    single = kin.ik(targets[0], np.random.default_rng(11), q0=q[0])
    assert single.success and single.q.shape == (6,)


@pytest.mark.parametrize("arm", ARMS)
def test_the_reach_shell_bounds_the_wrist_point_as_fk_measures_it(robot, arm):
    # The shoulder (first arm joint) to wrist point (fifth joint) distance, measured on FK's own link
    # frames: it depends on the elbow alone, and the shell's near and far are its extremes over the
    # elbow's range.
    kin = robot.arm(arm)
    shell = kin._shell
    shoulder, wrist = (robot.urdf.joints[kin.joint_names[k]].child for k in (0, 4))

    def distance(q):
        poses = kin.link_poses(q)
        return np.linalg.norm(poses[wrist][:, :3, 3] - poses[shoulder][:, :3, 3], axis=1)

    elbow = np.linspace(kin.lower[2], kin.upper[2], 4001)
    q = np.zeros((len(elbow), 6))
    q[:, 2] = elbow
    d = distance(q)
    assert shell.near == pytest.approx(d.min(), abs=1e-7) and shell.far == pytest.approx(d.max(), abs=1e-7)
    other = kin.random_configurations(np.random.default_rng(3), len(q))
    other[:, 2] = elbow
    np.testing.assert_allclose(distance(other), d, rtol=0, atol=1e-12)
    # From hironx.md: upper arm 0.25 m down and 0.095 m in, forearm 0.03 m back and 0.235 m down.
    assert shell.far == pytest.approx(np.hypot(0.095, 0.25 + np.hypot(0.03, 0.235)), abs=1e-9)


@pytest.mark.parametrize("arm", ARMS)
def test_the_reach_shell_turns_away_only_poses_ik_cannot_reach(robot, arm, monkeypatch):
    kin = robot.arm(arm)
    rng = np.random.default_rng(4)
    q = kin.random_configurations(rng, 400)
    for waist in (0.0, 0.6):
        reached = kin.fk(q, waist)
        assert kin.within_reach_shell(reached, waist).all()
        assert kin._shell.possible(reached, waist).all()
    targets = np.concatenate([reached[:200], reached[200:]])
    targets[200:, :3, 3] += rng.normal(0.0, 0.25, (200, 3))
    waist = np.full(len(targets), 0.6)
    kept = kin.within_reach_shell(targets, waist)
    np.testing.assert_array_equal(kept, kin._shell.possible(targets, 0.6))  # compiled and numpy alike
    assert 20 < (~kept).sum() < 200  # it turns some away, not all
    with_shell = kin.ik(targets, np.random.default_rng(5), waist=0.6)  # default rounds: random seeds too
    monkeypatch.setattr(ArmKinematics, "REACH_SHELL", False)
    assert kin.within_reach_shell(targets, waist).all()  # the shell off lets every target through
    without = kin.ik(targets, np.random.default_rng(5), waist=0.6)
    assert not without.success[~kept].any()
    np.testing.assert_array_equal(with_shell.success, without.success)
    np.testing.assert_array_equal(with_shell.q[with_shell.success], without.q[without.success])
    assert with_shell.success[:200].all()
    out = ~kept
    assert np.all((with_shell.q[out] >= kin.lower) & (with_shell.q[out] <= kin.upper))
    T = kin.fk(with_shell.q[out], 0.6)
    np.testing.assert_allclose(with_shell.position_error[out], np.linalg.norm(T[:, :3, 3] - targets[out, :3, 3], axis=1))
    np.testing.assert_allclose(with_shell.rotation_error[out], rotation_angle(T[:, :3, :3], targets[out, :3, :3]),
                               rtol=0, atol=1e-6)


def test_the_planners_tabletop_reach_is_the_same_with_the_reach_shell_and_without(robot, prepared, monkeypatch):
    from planners.registry import make_planner
    from planners.tasks import WORK_SPOT

    planner = make_planner("single", prepared["box_part"], robot=robot)
    wanted = [(k, y) for k in range(len(prepared["box_part"].placements)) for y in (0.0, 2.0, -2.5)]
    candidates = sum(len(prepared["box_part"].placements.grasps[k]) for k, _ in wanted)

    def reach():
        return planner.table_sites(ARMS, wanted, np.random.default_rng(0), WORK_SPOT)

    with_shell = reach()
    monkeypatch.setattr(ArmKinematics, "REACH_SHELL", False)
    without = reach()
    reached = 0
    for a, b in zip(with_shell, without):
        for arm in ARMS:
            np.testing.assert_array_equal(a.grasps[arm], b.grasps[arm])
            for qa, qb in ((a.q_grasp, b.q_grasp), (a.q_pre, b.q_pre), (a.q_lift, b.q_lift)):
                np.testing.assert_array_equal(qa[arm], qb[arm])
            reached += len(a.grasps[arm])
    assert 0.3 < reached / (2 * candidates) < 0.9  # both outcomes are in the set


@pytest.mark.parametrize("bad, message", [
    (np.zeros(5), "shape"),
    (np.full(6, np.nan), "NaN"),
    (np.zeros((3, 7)), "shape"),
])
def test_fk_rejects_bad_input(robot, bad, message):
    with pytest.raises(ValueError, match=message):
        robot.arm("right").fk(bad)


def test_ik_rejects_bad_targets(robot):
    kin = robot.arm("right")
    T = np.eye(4)
    with pytest.raises(ValueError, match="shape"):
        kin.ik(np.eye(3))
    nan = T.copy()
    nan[0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        kin.ik(nan)
    skew = T.copy()
    skew[:3, :3] *= 2.0
    with pytest.raises(ValueError, match="orthonormal"):
        kin.ik(skew)
    with pytest.raises(ValueError, match="arm must be"):
        RobotModel().arm("middle")


def test_joint_order_and_home(robot):
    order = robot.joint_order
    assert order == ("CHEST_JOINT0", "HEAD_JOINT0", "HEAD_JOINT1", *(f"RARM_JOINT{i}" for i in range(6)),
                     *(f"LARM_JOINT{i}" for i in range(6)))
    np.testing.assert_array_equal(HOME, np.deg2rad([0, 0, 0, -15, 0, -143, 0, 0, 0, 15, 0, -143, 0, 0, 0]))  # hironx.md
    assert np.all((HOME >= robot.lower) & (HOME <= robot.upper))
    assert list(robot.columns("right")) == list(range(3, 9)) and list(robot.columns("left")) == list(range(9, 15))
    assert robot.tcp_link("left") == "larm_tcp" and robot.description.part_of("larm_pad1") == "left"
    assert robot.description.part_of("HEAD_JOINT1_Link") == "body"
    with pytest.raises(ValueError, match="arm must be"):
        robot.columns("middle")


def test_both_arms_in_one_ik_batch(robot):
    # Targets of either arm in one call: the left arm's are solved as the right arm's mirror
    # image; a robot that is not symmetric solves each arm on its own chain.
    rng = np.random.default_rng(11)
    right, left = robot.arm("right"), robot.arm("left")
    arms = np.array(["right", "left"] * 100)
    q = np.where((arms == "left")[:, None], mirror_configuration(right.random_configurations(rng, 200)),
                 right.random_configurations(rng, 200))
    targets = np.stack([(right if a == "right" else left).fk(x) for a, x in zip(arms, q)])
    tilted = RobotModel(base_pose=make_pose(axis_angle_matrix(np.array([0, 0, 1.0]), 0.3), (0, 0.05, 0.97)))
    assert robot.mirrored and not tilted.mirrored
    for model in (robot, tilted):
        t = targets if model is robot else np.stack(
            [model.arm(a).fk(x) for a, x in zip(arms, q)])
        res = model.ik(arms, t, np.random.default_rng(0), q0=np.where((arms == "left")[:, None], HOME[robot.columns("left")], HOME[robot.columns("right")]))
        assert res.success.mean() >= 0.97
        for a in ("right", "left"):
            rows = (arms == a) & res.success
            kin = model.arm(a)
            assert np.all((res.q[rows] >= kin.lower) & (res.q[rows] <= kin.upper))
            assert np.abs(kin.fk(res.q[rows])[:, :3, 3] - t[rows, :3, 3]).max() < 1e-4


# -- the compiled fast path for small batches (planners/ik_kernels.py) against the numpy path --------


def _ik_cases(robot):
    """(name, solve) pairs: seeded IK calls, each run by ``solve()``, as the planners make them."""
    kin = robot.arm("right")
    rng = np.random.default_rng(20)
    q = kin.random_configurations(rng, 80)
    T = kin.fk(q)
    far = T[:12].copy()
    far[:6, :3, 3] += [3.0, 0.0, 0.0]  # out of reach
    far[6:, :3, 3] += rng.normal(size=(6, 3)) * 0.4  # mostly out of reach, a few on the edge
    mixed = np.concatenate([T[40:70], far])
    # A straight TCP line seeded on the joint-space line, one round (primitives._straight).
    a, b = q[0], np.clip(q[0] + 0.25, kin.lower, kin.upper)
    t = np.linspace(0.0, 1.0, 12)
    line = np.repeat(kin.fk(b)[None], 12, axis=0)
    line[:, :3, 3] = kin.fk(a)[:3, 3] + t[:, None] * (kin.fk(b)[:3, 3] - kin.fk(a)[:3, 3])
    seeds = a + t[:, None] * (b - a)
    home = robot.home[robot.columns("right")]
    cases = [(f"single {i}", lambda i=i: kin.ik(T[i], np.random.default_rng(i))) for i in range(25)]
    cases += [(f"far {i}", lambda i=i: kin.ik(far[i], np.random.default_rng(i))) for i in range(len(far))]
    cases += [(f"q0 {i}", lambda i=i: kin.ik(T[25 + i], np.random.default_rng(i), q0=home)) for i in range(10)]
    cases += [("mixed batch", lambda: kin.ik(mixed, np.random.default_rng(1))),
              ("straight line", lambda: kin.ik(line, np.random.default_rng(0), q0=seeds, seeds_per_round=(1,))),
              ("turned waist", lambda: kin.ik(kin.fk(q[70:], waist=0.4), np.random.default_rng(2), waist=0.4)),
              ("waist free", lambda: robot.arm("right", True).ik(T[70:], np.random.default_rng(3)))]
    return cases


def _assert_agree(a, b, what, atol=1e-9):
    np.testing.assert_array_equal(a.success, b.success, err_msg=what)
    assert a.iterations == b.iterations, what
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=atol, err_msg=what)
    np.testing.assert_allclose(a.position_error, b.position_error, rtol=0, atol=1e-9, err_msg=what)


def test_ik_fast_path_agrees_with_the_numpy_path(robot, monkeypatch):
    pytest.importorskip("numba")
    cases = _ik_cases(robot)
    fast = [solve() for _, solve in cases]
    monkeypatch.setattr(ArmKinematics, "FAST_PATH_ROWS", 0)
    for (name, solve), a in zip(cases, fast):
        _assert_agree(a, solve(), name)
    # The set holds both outcomes.
    success = np.concatenate([np.atleast_1d(r.success) for r in fast])
    assert success.sum() > 90 and (~success).sum() >= 6


def test_ik_fast_path_agrees_on_the_left_arm_mirrored(robot, monkeypatch):
    pytest.importorskip("numba")
    right, left = robot.arm("right"), robot.arm("left")
    rng = np.random.default_rng(21)
    ql = mirror_configuration(right.random_configurations(rng, 30))
    T = left.fk(ql)
    T[25:, :3, 3] += [0.0, 2.0, 0.0]  # out of reach
    q0 = robot.home[robot.columns("left")]
    arms = np.array(["left", "right"] * 5)
    both = np.empty((10, 4, 4))
    both[0::2], both[1::2] = T[:5], right.fk(mirror_configuration(ql[5:10]))  # left and right targets in turn

    def solve():
        singles = [robot.ik(np.array(["left"]), T[i:i + 1], np.random.default_rng(i), q0=q0) for i in range(0, 30, 3)]
        return singles + [robot.ik(arms, both, np.random.default_rng(5)), left.ik(T, np.random.default_rng(6))]

    fast = solve()
    assert all(np.all((r.q >= left.lower) & (r.q <= left.upper)) for r in fast[:-2])  # mirrored back into its limits
    monkeypatch.setattr(ArmKinematics, "FAST_PATH_ROWS", 0)
    for i, (a, b) in enumerate(zip(fast, solve())):
        _assert_agree(a, b, f"call {i}")
    assert fast[-1].success[:25].mean() > 0.9 and not fast[-1].success[25:].any()


def test_ik_without_numba_falls_back_to_the_numpy_path(robot, monkeypatch):
    cases = _ik_cases(robot)[::4]
    monkeypatch.setattr(ArmKinematics, "FAST_PATH_ROWS", 0)
    numpy_path = [solve() for _, solve in cases]
    monkeypatch.undo()
    monkeypatch.setattr(kinematics, "_ik_kernels", lambda: None)  # as if `import numba` failed
    for (name, solve), b in zip(cases, numpy_path):
        a = solve()
        np.testing.assert_array_equal(a.q, b.q, err_msg=name)
        np.testing.assert_array_equal(a.success, b.success, err_msg=name)


def test_ik_kernels_fk_is_bit_identical_and_import_compiles_nothing(robot):
    ik_kernels = pytest.importorskip("planners.ik_kernels")
    for waist_free in (False, True):
        kin = robot.arm("left", waist_free)
        q = kin.random_configurations(np.random.default_rng(22), 500)
        qf = np.ascontiguousarray(kin._full_q(q, 0.3))
        np.testing.assert_array_equal(ik_kernels.forward(*kin._kernel_chain[:7], qf), kin.fk(q, waist=0.3))
    # Importing the library neither imports numba nor compiles: that waits for the first IK call.
    code = "import sys, planners; assert 'numba' not in sys.modules and 'planners.ik_kernels' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)



# -- the compiled whole-robot FK (planners/collision_kernels.py) against the numpy path ------------


def _link_pose_batches(robot, seed):
    """Seeded (q, jaw) batches of 1 to 64 configurations, about 3,000 in all: every joint within its
    limits, jaws anywhere in the stroke and beyond it (clipped), one (2,) jaw pair, or the default."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(90):
        n = int(rng.integers(1, 65))
        q = rng.uniform(robot.lower, robot.upper, (n, len(robot.lower)))
        jaw = (rng.uniform(-0.01, 0.1, (n, 2)), rng.uniform(0.0, 0.085, 2), None)[i % 3]
        out.append((q, jaw))
    return out


def test_link_poses_fast_path_is_bit_identical(robot, monkeypatch):
    pytest.importorskip("numba")
    batches = _link_pose_batches(robot, 23)
    assert sum(len(q) for q, _ in batches) > 2500
    fast = [robot.link_poses(q, jaw) for q, jaw in batches]
    assert robot._kernel_tree is not None  # the compiled path ran (its self-check passed here)
    monkeypatch.setattr(RobotModel, "FAST_PATH_ROWS", 0)
    for i, ((q, jaw), a) in enumerate(zip(batches, fast)):
        b = robot.link_poses(q, jaw)
        assert a.keys() == b.keys()
        for name in b:
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"batch {i}, {name}")


def test_link_poses_without_numba_fall_back_to_the_numpy_path(robot, monkeypatch):
    batches = _link_pose_batches(robot, 24)[::10]
    monkeypatch.setattr(kinematics, "_collision_kernels", lambda: None)  # as if `import numba` failed
    model = RobotModel(robot.description)  # a fresh model: the kernel tree is cached per model
    monkeypatch.setattr(RobotModel, "FAST_PATH_ROWS", 0)
    reference = [robot.link_poses(q, jaw) for q, jaw in batches]
    monkeypatch.undo()
    monkeypatch.setattr(kinematics, "_collision_kernels", lambda: None)
    for (q, jaw), b in zip(batches, reference):
        a = model.link_poses(q, jaw)
        for name in b:
            np.testing.assert_array_equal(a[name], b[name])


def test_the_compiled_pose_check_gives_numpys_verdicts():
    # Rotations, then the same perturbed about the 1e-6 tolerance, reflected, and with a non-finite entry.
    from planners.kinematics import _as_poses
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(40, 3, 3)))
    q *= np.sign(np.linalg.det(q))[:, None, None]
    poses = [make_pose(R, rng.normal(size=3)) for R in q]
    for T in list(poses[:10]):
        for eps in (1e-8, 4e-7, 2e-6, 1e-3):
            bad = T.copy()
            bad[:3, :3] *= 1 + eps
            poses.append(bad)
        flipped = T.copy()
        flipped[:3, 2] *= -1
        poses.append(flipped)
        for v in (np.nan, np.inf):
            bad = T.copy()
            bad[3, 3] = v
            poses.append(bad)

    def verdict(T, fast_rows):
        try:
            _as_poses(T, fast_rows)
            return "ok"
        except ValueError as e:
            return str(e)

    verdicts = [verdict(T, np.inf) for T in poses]
    assert verdicts == [verdict(T, 0) for T in poses]
    assert {v.split()[-1] for v in verdicts} == {"ok", "values", "rotations"}
    assert verdict(np.stack(poses[:40]), np.inf) == verdict(np.stack(poses[:40]), 0) == "ok"
    assert verdict(np.stack(poses), np.inf) == verdict(np.stack(poses), 0) != "ok"
