"""A masked actor-critic that scores every candidate action with shared weights, for policies across objects.

With several objects (``gym.make(..., objects=[...])``) an action is a slot: a grasp slot, a
placement slot and yaw bin, a hand-over configuration. A flat network over padded inputs
ties each output to a slot, and a slot means another grasp on every object. This policy
instead scores each candidate from what the observation says of it
(``regrasp_gym.candidates``) and of the state, with one small network per kind of
primitive whose weights every candidate of that kind shares:

- the state (object pose, holder, held grasp, joints, goals) is embedded once;
- ``pick(arm, g)``: the embedding, grasp g's features and the arm;
- ``place(p, b)``: the embedding, placement p's features, yaw bin b's and the site's (p, b);
- ``present(k)``: the embedding and hand-over k's features;
- ``receive(g)``: the embedding and grasp g's features.

The logits come out in the action space's order (``regrasp_gym.actions``); the mask then
removes what is infeasible, padded slots included. The critic has a state embedding of its
own (as SB3's default networks keep the actor's and the critic's apart) and a pooled summary of
the candidates: through a shared embedding the value loss, whose scale is the episode's
returns, outweighed the policy's under the gradient clip and unlearned the clone's choices in
a few PPO updates. No weight depends on the number of slots, so the
policy acts on any object that fits the environment's slots.

``MaskablePPO(CandidatePolicy, env)`` trains it; behaviour cloning (``agents.bc``) clones
into it; in a configuration, ``policy: agents.candidate_policy.CandidatePolicy``.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

STATE_KEYS = ("observation", "achieved_goal", "desired_goal")
CANDIDATE_KEYS = ("grasps", "placements", "place_yaws", "place_sites", "handovers")


class CandidateExtractor(BaseFeaturesExtractor):
    """Flattens the observation's keys, state first and then the candidates, in a fixed order; ``layout`` says
    where each key sits and its shape."""

    def __init__(self, observation_space):
        missing = [k for k in STATE_KEYS + CANDIDATE_KEYS[:3] if k not in observation_space.spaces]
        if missing:
            raise ValueError(f"the candidate policy needs an environment made with objects=[...] (its observation "
                             f"describes the candidates); this one has no {', '.join(missing)}")
        keys = [k for k in STATE_KEYS + CANDIDATE_KEYS if k in observation_space.spaces]
        layout, start = {}, 0
        for k in keys:
            shape = tuple(observation_space.spaces[k].shape)
            layout[k] = (start, shape)
            start += int(np.prod(shape))
        super().__init__(observation_space, features_dim=start)
        self.layout = layout

    def forward(self, observations: dict) -> torch.Tensor:
        return torch.cat([observations[k].float().flatten(1) for k in self.layout], dim=1)


def _mlp(n_in: int, hidden: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                         nn.Linear(hidden, n_out))


class _Scorer(nn.Module):
    """Scores candidates of one kind: ReLU(state part + candidate part), then an MLP to one logit each. The
    state's part is computed once per observation and added to every candidate's (a first layer over their
    concatenation, without repeating the state per candidate)."""

    def __init__(self, state_dim: int, candidate_dim: int, hidden: int):
        super().__init__()
        self.state = nn.Linear(state_dim, hidden)
        self.candidate = nn.Linear(candidate_dim, hidden, bias=False)
        self.head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, h: torch.Tensor, candidates: torch.Tensor) -> torch.Tensor:
        """h (B, state_dim), candidates (B, ..., candidate_dim) -> logits (B, ...)."""
        s = self.state(h).reshape(h.shape[0], *([1] * (candidates.dim() - 2)), -1)
        return self.head(s + self.candidate(candidates)).squeeze(-1)


class CandidateScorer(nn.Module):
    """The policy's and the value's latents from the flat features: per-action logits (``latent_dim_pi`` is the
    number of actions) and a value latent."""

    def __init__(self, layout: dict, n_actions: int, hidden: int = 64):
        super().__init__()
        self.layout = layout
        G = layout["grasps"][1][0]
        P, (Y, yf) = layout["placements"][1][0], layout["place_yaws"][1]
        H = layout["handovers"][1][0] if "handovers" in layout else 0
        arms, rest = divmod(n_actions - P * Y - H - (G if H else 0), G)
        if rest or arms not in (1, 2):
            raise ValueError(f"{n_actions} actions do not fit {G} grasp slots, {P} x {Y} places and {H} hand-overs")
        self.arms, self.sizes = arms, (G, P, Y, H)
        state_dim = sum(int(np.prod(layout[k][1])) for k in STATE_KEYS)
        self.embed = _mlp(state_dim, hidden, hidden)
        self.critic_embed = _mlp(state_dim, hidden, hidden)
        gf, pf = layout["grasps"][1][1], layout["placements"][1][1]
        self.pick = _Scorer(hidden, gf + 2, hidden)  # the grasp and the arm (one-hot)
        self.site_features = layout["place_sites"][1][-1] if "place_sites" in layout else 0
        self.place = _Scorer(hidden, pf + yf + self.site_features, hidden)
        if H:
            self.present = _Scorer(hidden, layout["handovers"][1][1], hidden)
            self.receive = _Scorer(hidden, gf, hidden)
        self.summary = nn.Linear(gf, hidden)
        self.value = nn.Sequential(nn.Linear(2 * hidden, hidden), nn.ReLU())
        self.latent_dim_pi, self.latent_dim_vf = n_actions, hidden

    def _parts(self, features: torch.Tensor) -> dict:
        out = {}
        for k, (start, shape) in self.layout.items():
            n = int(np.prod(shape))
            out[k] = features[:, start:start + n].reshape(-1, *shape)
        return out

    @staticmethod
    def _state(x: dict) -> torch.Tensor:
        return torch.cat([x[k] for k in STATE_KEYS], dim=1)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        x = self._parts(features)
        h = self.embed(self._state(x))
        B, (G, P, Y, H) = features.shape[0], self.sizes
        grasps = x["grasps"]
        logits = []
        for a in range(self.arms):
            arm = torch.zeros(B, G, 2, dtype=grasps.dtype, device=grasps.device)
            arm[:, :, a] = 1.0
            logits.append(self.pick(h, torch.cat([grasps, arm], dim=2)))
        places = torch.cat([x["placements"][:, :, None, :].expand(B, P, Y, -1),
                            x["place_yaws"][:, None, :, :].expand(B, P, Y, -1)]
                           + ([x["place_sites"]] if self.site_features else []), dim=3)
        logits.append(self.place(h, places).reshape(B, P * Y))
        if H:
            logits.append(self.present(h, x["handovers"]))
            logits.append(self.receive(h, grasps))
        return torch.cat(logits, dim=1)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        x = self._parts(features)
        grasps = x["grasps"]
        present = grasps[:, :, :1]  # the 'present' flag: padded slots leave the mean alone
        pooled = (torch.relu(self.summary(grasps)) * present).sum(1) / present.sum(1).clamp(min=1)
        return self.value(torch.cat([self.critic_embed(self._state(x)), pooled], dim=1))

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)


class CandidatePolicy(MaskableActorCriticPolicy):
    """Masked PPO's actor-critic with the shared-weight candidate scorer (see the module docstring).
    ``policy_kwargs``: ``hidden`` (default 64), and SB3's optimiser and initialisation options."""

    def __init__(self, observation_space, action_space, lr_schedule, hidden: int = 64, **kwargs):
        self.hidden = int(hidden)
        kwargs.setdefault("features_extractor_class", CandidateExtractor)
        kwargs.pop("net_arch", None)  # the scorer is the architecture
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build(self, lr_schedule) -> None:
        self.mlp_extractor = CandidateScorer(self.features_extractor.layout, int(self.action_space.n), self.hidden)
        # The scorer's logits are the distribution's: no layer over all the actions, which would tie
        # weights to slots again.
        self.action_net = nn.Identity()
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)
        if self.ortho_init:
            self.mlp_extractor.apply(partial(self.init_weights, gain=np.sqrt(2)))
            self.value_net.apply(partial(self.init_weights, gain=1.0))
            # Near-uniform choices at first, as SB3's small action-net gain gives.
            heads = [self.mlp_extractor.pick, self.mlp_extractor.place] + (
                [self.mlp_extractor.present, self.mlp_extractor.receive] if self.mlp_extractor.sizes[3] else [])
            for scorer in heads:
                scorer.head[-1].apply(partial(self.init_weights, gain=0.01))
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
