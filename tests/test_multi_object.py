"""Environments over several objects: one fixed action space of padded, masked candidates, observations that
describe them, both checkers, determinism, and a shared-weight policy acting on an object it never saw."""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

import regrasp_gym  # noqa: F401
from agents import RandomMaskedPolicy, SingleArmExpert, rollout
from regrasp_gym.actions import Primitive

TRAIN, UNSEEN = ["l_block", "box_part"], "t_tube"
SLOTS = {"grasp_slots": 700, "placement_slots": 8}  # room for the three built-in objects


def _make(env_id: str = "SingleArmRegrasp-v0", objects=TRAIN, **kw):
    return gym.make(env_id, objects=objects, execution="abstract", **SLOTS, **kw)


@pytest.mark.parametrize("env_id", ["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
def test_multi_object_envs_pass_both_checkers(env_id, handovers):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = _make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checkers' advice on unbounded boxes and the like
        gym_check(env.unwrapped, skip_render_check=True)
        sb3_check(env.unwrapped, warn=False)
    spaces = env.observation_space.spaces
    assert spaces["grasps"].shape == (700, 16) and spaces["placements"].shape == (8, 8)
    assert spaces["place_sites"].shape == (8, 9, 1)
    assert ("handovers" in spaces) == (env_id == "DualArmRegrasp-v0")
    env.close()


def test_each_object_fills_its_own_slots_and_the_rest_are_masked_out(handovers):
    env = _make()
    u = env.unwrapped
    A = u.actions
    assert env.action_space.n == A.n == 700 + 8 * 9
    seen = set()
    for seed in range(12):
        obs, info = env.reset(seed=seed)
        seen.add(info["object"])
        G, P = len(u.prepared.grasps), len(u.prepared.placements)
        assert obs["grasps"][:G, 0].all() and not obs["grasps"][G:].any()
        assert obs["placements"][:P, 0].all() and not obs["placements"][P:].any()
        mask = u.action_masks()
        assert mask.any() and not mask[G:700].any()  # picks of padded grasp slots
        for v in obs.values():
            assert np.isfinite(v).all() and env.observation_space.contains(obs)
        # A padded slot is an action of the space: refused, nothing changes.
        before = u.get_state()
        obs2, reward, terminated, truncated, info2 = env.step(A.encode(Primitive("pick", arm="right", grasp=699)))
        # (A start within the goal's tolerance, as seed 6's, is a success whatever is done.)
        assert info2["failure"] == "invalid" and terminated == info2["is_success"]
        assert reward == u.compute_reward(obs2["achieved_goal"], obs2["desired_goal"], {}) - u.failure_penalty
        assert u.get_state()["task"] == before["task"] and u.holder is None
        np.testing.assert_array_equal(obs2["observation"], obs["observation"])
    assert seen == set(TRAIN)
    # The reset option picks an object by name or index; a bad one is refused before anything changes.
    _, info = env.reset(seed=0, options={"object": "box_part"})
    assert info["object"] == "box_part" == u.object_name
    _, info = env.reset(seed=0, options={"object": 0})
    assert info["object"] == "l_block"
    task = u.task
    with pytest.raises(ValueError, match="one of the environment's 2 objects"):
        env.reset(seed=1, options={"object": "t_tube"})
    assert u.task == task and u.object_name == "l_block"
    with pytest.raises(ValueError, match="objects=\\[...\\]"):
        gym.make("SingleArmRegrasp-v0", object="l_block", execution="abstract").reset(options={"object": 0})
    with pytest.raises(ValueError, match="raise grasp_slots"):
        gym.make("SingleArmRegrasp-v0", objects=TRAIN, execution="abstract", grasp_slots=10)
    env.close()


@pytest.mark.parametrize("env_id", ["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
def test_the_goal_reach_features_say_which_grasps_each_arm_reaches_at_the_goal(env_id, handovers):
    from planners.description import ARMS
    from planners.tasks import WORK_SPOT, table_pose

    env = _make(env_id)
    u = env.unwrapped
    try:
        for seed in (0, 1):
            obs, _ = env.reset(seed=seed)
            goal, G, P = u.task["goal_placement"], len(u.prepared.grasps), len(u.prepared.placements)
            g = obs["grasps"]
            reached = g[:G, 12:14] > 0.5
            assert not g[G:, 12:14].any()
            for k, arm in enumerate(ARMS):
                if arm not in u.arms:
                    assert not reached[:, k].any()
                    continue
                mine = np.flatnonzero(reached[:, k])
                assert len(mine) and g[mine, 1].all()  # reached only where the hand clears the table there
                # Each one is a grasp the arm's IK puts its TCP on at the goal pose.
                goal_pose = table_pose(u.prepared.placements.poses[goal], u.task["goal_yaw"], WORK_SPOT)
                tcp = goal_pose @ u.prepared.grasps.poses[mine]
                kin = u.planner.robot.arm(arm)
                assert kin.ik(tcp, np.random.default_rng(0)).success.mean() >= 0.95
            # By hand from the planner's intermediate sites: a site leads on where an arm reaches a grasp there
            # that it reaches at the goal; a grasp leads on where an arm reaches it at such a site.
            between = u.planner.intermediate_sites(WORK_SPOT, arms=u.arms)
            B = u.actions.yaw_bins
            leads = np.zeros((P, B), bool)
            onward = np.zeros((G, 2), bool)
            for n, site in enumerate(between):
                for k, arm in enumerate(ARMS):
                    if arm in u.arms and reached[site.grasps[arm], k].any():
                        leads[n // B, n % B] = True
            for n, site in enumerate(between):
                if leads[n // B, n % B]:
                    for k, arm in enumerate(ARMS):
                        if arm in u.arms:
                            onward[site.grasps[arm], k] = True
            np.testing.assert_array_equal(obs["place_sites"][:P, :B, 0] > 0.5, leads)
            np.testing.assert_array_equal(g[:G, 14:16] > 0.5, onward)
            assert obs["place_sites"][goal, B, 0] == 1.0 and obs["place_sites"][:, B, 0].sum() == 1.0
            assert leads.any() and onward.any()
            either = reached.any(axis=1)
            for p in range(P):
                usable = np.asarray(u.prepared.placements.grasps[p], int)
                assert obs["placements"][p, 7] == pytest.approx(either[usable].mean() if len(usable) else 0.0)
            if "handovers" in obs:
                reach = u.handovers.reach_table(G)
                n = reach.sum(axis=2)
                onward = (reach & reached.T[:, None, :]).sum(axis=2)
                np.testing.assert_allclose(obs["handovers"][:, 4], onward[0] / np.maximum(n[0], 1), atol=1e-6)
                np.testing.assert_allclose(obs["handovers"][:, 5], onward[1] / np.maximum(n[1], 1), atol=1e-6)
    finally:
        env.close()


def test_the_same_seed_gives_the_same_episodes(handovers):
    def run():
        env = _make("DualArmRegrasp-v0")
        policy = RandomMaskedPolicy(env, seed=3)
        out = []
        for seed in range(4):
            obs, info = env.reset(seed=seed)
            out.append((info["object"], env.unwrapped.task))
            for _ in range(4):
                obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
                out.append((reward, info["failure"], {k: v.copy() for k, v in obs.items()}))
                if terminated:
                    break
        env.close()
        return out

    a, b = run(), run()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x[-1], dict):
            assert x[:2] == y[:2]
            for k in x[-1]:
                np.testing.assert_array_equal(x[-1][k], y[-1][k])
        else:
            assert x == y


def test_the_expert_solves_tasks_on_every_object_and_snapshots_cross_objects(handovers):
    env = _make()
    records = rollout(env, SingleArmExpert(env, seed=0), 8, seed=0)
    for name in TRAIN:
        mine = [r for r in records if r["object"] == name]
        assert mine and any(r["success"] for r in mine), name
    # A snapshot taken on one object comes back after an episode on the other.
    u = env.unwrapped
    env.reset(seed=0, options={"object": "box_part"})
    state, mask = u.get_state(), u.action_masks()
    env.reset(seed=1, options={"object": "l_block"})
    u.set_state(state)
    assert u.object_name == "box_part" and u.get_state()["task"] == state["task"]
    np.testing.assert_array_equal(u.action_masks(), mask)
    assert mask.any()
    env.close()


def test_a_shared_weight_policy_acts_on_an_object_it_was_not_trained_on(handovers, tmp_path):
    torch = pytest.importorskip("torch")
    from sb3_contrib import MaskablePPO

    from agents.bc import behaviour_clone, collect_demonstrations
    from agents.candidate_policy import CandidatePolicy

    env = _make()

    def clone():
        model = MaskablePPO(CandidatePolicy, env, seed=0, device="cpu", n_steps=32, batch_size=16)
        demos = collect_demonstrations(env, SingleArmExpert(env, seed=0), range(4))
        losses = behaviour_clone(model, demos, epochs=4, seed=0)
        return model, demos, losses

    model, demos, losses = clone()
    assert len(demos) > 0 and losses[-1] < losses[0]
    model.save(tmp_path / "policy.zip")
    # The same seed, the same weights.
    again, _, _ = clone()
    for p, q in zip(model.policy.parameters(), again.policy.parameters()):
        assert torch.equal(p, q)
    unseen = _make(objects=[UNSEEN])
    loaded = MaskablePPO.load(tmp_path / "policy.zip", env=unseen, device="cpu")
    obs, _ = unseen.reset(seed=0)
    for _ in range(4):
        mask = unseen.unwrapped.action_masks()
        action, _ = loaded.predict(obs, action_masks=mask, deterministic=True)
        assert mask[int(action)]  # a feasible action of the object it never saw
        obs, _, terminated, _, info = unseen.step(int(action))
        assert info["failure"] in ("", "motion", "collision")
        if terminated:
            break
    # Shared weights: a candidate's logit does not depend on how many slots pad the space.
    wider = gym.make("SingleArmRegrasp-v0", objects=[UNSEEN], execution="abstract", grasp_slots=760,
                     placement_slots=8)
    o1, _ = unseen.reset(seed=5)
    o2, _ = wider.reset(seed=5)
    G = len(unseen.unwrapped.prepared.grasps)
    with torch.no_grad():
        l1 = loaded.policy.get_distribution(loaded.policy.obs_to_tensor(o1)[0]).distribution.logits[0]
        policy2 = CandidatePolicy(wider.observation_space, wider.action_space, lambda _: 1e-3)
        policy2.load_state_dict(loaded.policy.state_dict())
        l2 = policy2.get_distribution(policy2.obs_to_tensor(o2)[0]).distribution.logits[0]
    # Logits are log-probabilities: compare the real grasps' picks up to the normalising constant.
    d1, d2 = l1[:G] - l1[0], l2[:G] - l2[0]
    np.testing.assert_allclose(d1.numpy(), d2.numpy(), atol=1e-5)
    # The actor and the critic share no weight: the value loss, at the returns' scale, once
    # unlearned the clone's choices through a shared state embedding within a few PPO updates.
    policy = loaded.policy
    features = policy.extract_features(policy.obs_to_tensor(o1)[0])
    logits, latent_vf = policy.mlp_extractor(features)
    actor = {n for n, p in policy.named_parameters() if torch.autograd.grad(
        logits.sum(), p, retain_graph=True, allow_unused=True)[0] is not None}
    critic = {n for n, p in policy.named_parameters() if torch.autograd.grad(
        policy.value_net(latent_vf).sum(), p, retain_graph=True, allow_unused=True)[0] is not None}
    assert actor and critic and not actor & critic, sorted(actor & critic)
    for e in (env, unseen, wider):
        e.close()


@pytest.mark.slow
def test_the_multi_object_training_script_clones_fine_tunes_and_evaluates_on_held_out_objects(tmp_path, cache,
                                                                                             train_script):
    script = train_script("train_multi_object")
    out = tmp_path / "run"
    results = script.main(["--family", "3", "--held-out", "1", "--episodes", "4", "--epochs", "2", "--finetune",
                           "128", "--eval-episodes", "2", "--eval-execution", "abstract", "--out", str(out),
                           "--no-progress"])
    assert len(results["train_objects"]) == 2 and len(results["held_out"]) == 1
    assert set(results["held_out"]).isdisjoint(results["train_objects"])
    held = results["tables"]["held-out objects"]
    assert set(held) == {"expert", "random", "BC", "BC + masked PPO", "BC, sampled", "BC + masked PPO, sampled"}
    for row in held.values():
        assert row["episodes"] == 2 and 0 <= row["low"] <= row["high"] <= 1
    assert json.loads((out / "results.json").read_text())["tables"]["held-out objects"]["BC"]["episodes"] == 2
    with pytest.raises(SystemExit):
        script.main(["--family", "3", "--held-out", "3", "--out", str(out)])


def test_an_object_loaded_in_the_place_of_another_collides_as_itself(handovers):
    # pybullet caches meshes by file name: a body loaded again under the same name once kept the
    # first object's shapes, and the box part then rested 15 mm lower, on the L block's.
    multi = gym.make("SingleArmRegrasp-v0", objects=["l_block", "box_part"], execution="kinematic")
    alone = gym.make("SingleArmRegrasp-v0", objects=["box_part"], execution="kinematic")
    box = {"init_placement": 2, "init_yaw": 0.5}
    alone.reset(seed=0, options=box)
    # A seeded reset starts a new simulation with the object in it; an unseeded one swaps the body in
    # the running one, whose history (contacts, sleep timers) leaves the settled pose some 1e-5 m apart.
    for seed, atol in ((0, 1e-9), (None, 1e-4)):
        multi.reset(seed=0, options={"object": "l_block"})
        multi.reset(seed=seed, options={"object": "box_part", **box})
        np.testing.assert_allclose(multi.unwrapped.world.pose("object"), alone.unwrapped.world.pose("object"),
                                   atol=atol)
    for e in (multi, alone):
        e.close()
