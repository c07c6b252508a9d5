# SAC hyperparameters (rl-baselines3-zoo format, keyed by env id; `default` is the fallback).
default: &sac_default
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  n_envs: 1
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# 3D ids (start on their unstable toe gait, relative action, deviation observation): the
# observation is not normalised, as for PPO (ppo.yml): it is already scaled, and the falling
# step's deviation (hundreds) would dominate VecNormalize's running variance and squash the
# small deviations the policy must see. Exploration is narrow, as for PPO (log_std_init -2.0).
ToeWalker-v1:
  <<: *sac_default
  normalize: false
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"

ToeWalkerToeOnly-v1: &sac_toe_only
  <<: *sac_default
  normalize: false
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *sac_toe_only

# On ToeWalkerPlanar-v0, trained at mid-stance (--env-kwargs decision=mid_stance), it was
# not better than PPO's planar entry, for several times its CPU, and this entry kept deciding
# at the strike; on ToeWalkerPlanar-v1 it decides at mid-stance, the id's own, as every
# policy does (docs/journal/2026-12-16-planar-algorithms-and-search.md has the IQMs,
# budgets and times).
ToeWalkerPlanar-v1: &sac_planar
  <<: *sac_default

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *sac_planar

# Treadmill walker: the id's action is relative to the tuned pins over the whole travel
# (0.02 m per unit), so exploration is narrow, as for PPO (ppo.yml; log_std_init -2.0: a
# spread of about 2.7 mm). A pilot (seed 0, 10,000 steps, 4 min 44 s on a shared 2-core
# machine) walked 53.7 mean steps on the 20 held-out launches, its pins moved to toe 12 mm
# and arch 8 mm, against 99.0 for the tuned pins (docs/journal/2026-12-22-treadmill-agents.md).
TreadmillWalker-v1:
  <<: *sac_default
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
