"""Policies over the regrasp environments: the paper's planners as experts, and baselines."""

from .experts import EXPERTS, DualArmExpert, MixedExpert, PlannerExpert, RandomMaskedPolicy, SingleArmExpert, rollout

__all__ = ["EXPERTS", "DualArmExpert", "MixedExpert", "PlannerExpert", "RandomMaskedPolicy", "SingleArmExpert", "rollout"]
from planners import __version__  # noqa: E402  (the one version string)
