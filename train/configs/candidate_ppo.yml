# Masked PPO with the shared-weight candidate policy (agents/candidate_policy.py), for environments
# over many objects (env_kwargs.objects, set by train/train_multi_object.py). Abstract execution:
# a learner's steps are then a few milliseconds, and policies are evaluated in kinematic mode.
SingleArmRegrasp-v0:
  policy: agents.candidate_policy.CandidatePolicy
  n_timesteps: 4000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.95
  ent_coef: 0.0
  policy_kwargs: {hidden: 64}
  env_kwargs: {execution: abstract}

DualArmRegrasp-v0:
  policy: agents.candidate_policy.CandidatePolicy
  n_timesteps: 4000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  learning_rate: 1.0e-4
  gamma: 0.95
  ent_coef: 0.0
  policy_kwargs: {hidden: 64}
  env_kwargs: {execution: abstract}
