# TQC hyperparameters (sb3-contrib; rl-baselines3-zoo format, keyed by env id; `default`
# is the fallback). One env step = one walking step. SAC's settings (sac.yml) plus TQC's
# quantile critics: 2 critics x 25 quantiles, the top 2 per critic dropped from the target.
# Used by `toe-walker train --algo tqc` and by
#   python -m rl_zoo3.train --algo tqc --env ToeWalkerPlanar-v1 --gym-packages toe_env \
#       --conf-file agents/hyperparams/tqc.yml
default: &tqc_default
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
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25, log_std_init=-1.0)"

# 3D ids (start on their unstable toe gait, relative action, deviation observation): the
# observation is not normalised, as for PPO (ppo.yml): it is already scaled, and the falling
# step's deviation (hundreds) would dominate VecNormalize's running variance and squash the
# small deviations the policy must see. Exploration is narrow, as for PPO (log_std_init -2.0).
ToeWalker-v1:
  <<: *tqc_default
  normalize: false
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25, log_std_init=-2.0)"

ToeWalkerToeOnly-v1: &tqc_toe_only
  <<: *tqc_default
  normalize: false
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25, log_std_init=-2.0)"

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *tqc_toe_only

# Planar walker: the useful toe band is narrow (docs/agents.md), so the initial policy
# noise is small, as for PPO (log_std_init -2).
# On ToeWalkerPlanar-v0, trained at mid-stance (--env-kwargs decision=mid_stance), it was
# not better than PPO's planar entry, for many times its CPU, and this entry kept deciding
# at the strike; on ToeWalkerPlanar-v1 it decides at mid-stance, the id's own, as every
# policy does (docs/journal/2026-12-16-planar-algorithms-and-search.md has the IQMs,
# budgets and times).
ToeWalkerPlanar-v1: &tqc_planar
  <<: *tqc_default
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25, log_std_init=-2.0)"

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *tqc_planar

TreadmillWalker-v1:
  <<: *tqc_default
