"""Behaviour cloning from the experts into masked PPO's own policy network.

The experts' episodes are recorded as (observation, action mask, action, return) rows: only
the steps whose action was feasible (an expert that finds no plan idles on masked-out
actions, which teach nothing). The policy is the one ``MaskablePPO("MultiInputPolicy", env)``
builds, trained by cross-entropy on the experts' actions under the mask, i.e. the
log-likelihood of the masked categorical distribution. Its value head (a separate network
in SB3's actor-critic) is fitted to the expert's discounted returns at the same time, so
that masked PPO fine-tuning (``model.learn``) starts with a critic of the cloned behaviour
instead of a random one, whose first updates would undo the clone.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np


@dataclass
class Demonstrations:
    """Expert steps: observations {key: (N, ...)}, masks (N, n_actions), actions (N,), discounted returns (N,)
    from each step on, episode (N,) indices, and per episode (E,) the seed and whether the expert succeeded."""

    observations: dict
    masks: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episode: np.ndarray
    seeds: np.ndarray
    success: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)

    def save(self, path) -> None:
        """Write as one NPZ."""
        np.savez_compressed(path, masks=self.masks, actions=self.actions, returns=self.returns, episode=self.episode,
                            seeds=self.seeds, success=self.success,
                            **{f"obs_{k}": v for k, v in self.observations.items()})

    @classmethod
    def load(cls, path) -> Demonstrations:
        """Read what ``save`` wrote."""
        with np.load(path, allow_pickle=False) as z:
            obs = {k[4:]: z[k] for k in z.files if k.startswith("obs_")}
            return cls(obs, z["masks"], z["actions"], z["returns"], z["episode"], z["seeds"], z["success"])


def collect_demonstrations(env, expert, seeds, gamma: float = 0.95, successful_only: bool = True) -> Demonstrations:
    """Run an expert on episodes of the given seeds and record its feasible steps with their returns (discount
    gamma), of successful episodes only unless told otherwise."""
    obs_rows: dict[str, list] = {}
    masks, actions, returns, episode, success = [], [], [], [], []
    for e, seed in enumerate(seeds):
        obs, info = env.reset(seed=int(seed))
        rows, rewards, done = [], [], False
        while not done:
            mask = env.unwrapped.action_masks()
            action, _ = expert.predict(obs, deterministic=True)
            rows.append((obs, mask, action) if mask[action] else None)
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(float(reward))
            done = terminated or truncated
        ok = bool(info["is_success"])
        success.append(ok)
        if ok or not successful_only:
            g, running = np.zeros(len(rewards)), 0.0
            for t in reversed(range(len(rewards))):
                running = rewards[t] + gamma * running
                g[t] = running
            for row, ret in zip(rows, g):
                if row is None:
                    continue
                o, m, a = row
                for k, v in o.items():
                    obs_rows.setdefault(k, []).append(np.asarray(v, dtype=np.float32))
                masks.append(m)
                actions.append(a)
                returns.append(ret)
                episode.append(e)
    n = env.unwrapped.actions.n
    observations = {k: np.stack(v) for k, v in obs_rows.items()} or {
        k: np.zeros((0,) + s.shape, np.float32) for k, s in env.observation_space.spaces.items()}
    return Demonstrations(observations, np.array(masks, bool).reshape(-1, n), np.array(actions, np.int64),
                          np.array(returns, np.float32), np.array(episode, np.int64), np.asarray(list(seeds), np.int64),
                          np.array(success, bool))


def behaviour_clone(model, demos: Demonstrations, epochs: int = 100, batch_size: int = 64, lr: float = 1e-3,
                    seed: int = 0) -> list[float]:
    """Train a MaskablePPO model's policy on demonstrations by masked cross-entropy, and its value head on their
    returns (squared error); the mean loss (cross-entropy + squared error) per epoch."""
    import torch

    if not len(demos):
        raise ValueError("no demonstrations to clone: the expert succeeded on none of the episodes")
    policy = model.policy
    policy.set_training_mode(True)
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    obs, _ = policy.obs_to_tensor(demos.observations)
    actions = torch.as_tensor(demos.actions, device=policy.device)
    returns = torch.as_tensor(demos.returns, dtype=torch.float32, device=policy.device)
    rng = np.random.default_rng(seed)
    losses = []
    every = max(1, epochs // 10)
    for epoch in range(epochs):
        order = rng.permutation(len(demos))
        total = 0.0
        for start in range(0, len(order), batch_size):
            b = order[start:start + batch_size]
            batch = {k: v[b] for k, v in obs.items()}
            values, log_prob, _ = policy.evaluate_actions(batch, actions[b], action_masks=demos.masks[b])
            loss = -log_prob.mean() + torch.nn.functional.mse_loss(values.flatten(), returns[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(b)
        losses.append(total / len(demos))
        if epoch % every == every - 1 or epoch == epochs - 1:
            print(f"behaviour cloning: epoch {epoch + 1}/{epochs}, loss {losses[-1]:.3f}", file=sys.stderr, flush=True)
    policy.set_training_mode(False)
    return losses
