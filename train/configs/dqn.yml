# DQN on the regrasp environments, RL Zoo style: one entry per environment id.
# No action mask: infeasible actions cost the failure penalty and leave the state as it was.
# rl_zoo3 reads this file as it is: python -m rl_zoo3.train --algo dqn --env SingleArmRegrasp-v0
#   --gym-packages regrasp_gym --conf-file train/configs/dqn.yml
SingleArmRegrasp-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  n_envs: 2
  learning_rate: 1.0e-4
  buffer_size: 20000
  learning_starts: 500
  batch_size: 64
  gamma: 0.95
  train_freq: 4
  target_update_interval: 500
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {object: t_tube}

DualArmRegrasp-v0:
  policy: MultiInputPolicy
  n_timesteps: 20000
  n_envs: 2
  learning_rate: 1.0e-4
  buffer_size: 20000
  learning_starts: 500
  batch_size: 64
  gamma: 0.95
  train_freq: 4
  target_update_interval: 500
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {object: t_tube}
