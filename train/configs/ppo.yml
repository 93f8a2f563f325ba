# PPO (no action mask: infeasible actions cost the failure penalty) on the regrasp environments, RL Zoo style: one entry per environment id.
# Episodes are short (at most 16 primitives) and a step costs tens of milliseconds of planning
# and playback, so rollouts are short and the budget is small for 2 CPU cores.
# rl_zoo3 reads this file as it is: python -m rl_zoo3.train --algo ppo --env SingleArmRegrasp-v0
#   --gym-packages regrasp_gym --conf-file train/configs/ppo.yml
SingleArmRegrasp-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95
  ent_coef: 0.01
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {object: t_tube}

DualArmRegrasp-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95
  ent_coef: 0.01
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {object: t_tube}
