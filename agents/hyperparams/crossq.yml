# CrossQ hyperparameters (sb3-contrib; rl-baselines3-zoo format, keyed by env id;
# `default` is the fallback). One env step = one walking step. CrossQ drops the target
# networks and batch-normalises the critics (BatchRenorm), so it trains with one gradient
# step per env step and a higher learning rate; the critics are wider than the actor, as
# in the CrossQ paper, but kept small for the envs' short observation vectors (docs/env.md,
# "Observation").
# Used by `toe-walker train --algo crossq` and by
#   python -m rl_zoo3.train --algo crossq --env ToeWalkerPlanar-v1 --gym-packages toe_env \
#       --conf-file agents/hyperparams/crossq.yml
default: &crossq_default
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  n_envs: 1
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_delay: 3
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), log_std_init=-1.0)"

# 3D ids (start on their unstable toe gait, relative action, deviation observation): the
# observation is not normalised, as for PPO (ppo.yml): it is already scaled, and the falling
# step's deviation (hundreds) would dominate VecNormalize's running variance and squash the
# small deviations the policy must see. Exploration is narrow, as for PPO (log_std_init -2.0).
ToeWalker-v1:
  <<: *crossq_default
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), log_std_init=-2.0)"

ToeWalkerToeOnly-v1: &crossq_toe_only
  <<: *crossq_default
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), log_std_init=-2.0)"

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *crossq_toe_only

# Planar walker: the useful toe band is narrow (docs/agents.md): small initial noise.
ToeWalkerPlanar-v1: &crossq_planar
  <<: *crossq_default
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), log_std_init=-2.0)"

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *crossq_planar

TreadmillWalker-v1:
  <<: *crossq_default
