"""How often abstract execution agrees with kinematic execution, action by action from the same states.

A policy plays episodes in a reference environment (kinematic execution, say). Before each
of its actions the reference's state is copied into a second environment of another
execution mode (``get_state`` / ``set_state``), the same action is taken in both, and
whether it went through (``info["failure"] == ""``) is recorded for each. The episode goes
on in the reference. ``benchmarks/bench_abstract.py`` reports it, and a test holds it to the
issue's 98%.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .experts import EXPERTS, RandomMaskedPolicy


@dataclass(frozen=True)
class Agreement:
    """Per action taken: whether it went through in the reference and in the other mode (both (N,) bool)."""

    reference: np.ndarray
    other: np.ndarray

    @property
    def other_then_reference(self) -> float:
        """Of the actions that went through in the other mode, the share that went through in the reference."""
        return float(self.reference[self.other].mean()) if self.other.any() else 1.0

    @property
    def reference_then_other(self) -> float:
        """Of the actions that went through in the reference, the share that went through in the other mode."""
        return float(self.other[self.reference].mean()) if self.reference.any() else 1.0

    def __add__(self, more: Agreement) -> Agreement:
        return Agreement(np.r_[self.reference, more.reference], np.r_[self.other, more.other])


def agreement(reference, other, policy: str, episodes: int, seed: int = 0) -> Agreement:
    """Play ``policy`` (an expert name, or 'random' for the random masked policy) in ``reference`` for
    ``episodes`` seeded episodes, taking every action in ``other`` too from the same state."""
    base, copy = reference.unwrapped, other.unwrapped
    agent = RandomMaskedPolicy(reference, seed=seed) if policy == "random" else EXPERTS[policy](reference, seed=seed)
    went, also = [], []
    for k in range(episodes):
        obs, _ = reference.reset(seed=seed + k)
        done = False
        while not done:
            action, _ = agent.predict(obs, deterministic=True)
            copy.set_state(base.get_state())
            _, _, _, _, info_other = copy.step(action)
            obs, _, terminated, truncated, info = reference.step(action)
            went.append(not info["failure"])
            also.append(not info_other["failure"])
            done = terminated or truncated
    return Agreement(np.array(went, bool), np.array(also, bool))
