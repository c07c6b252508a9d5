# TD3 hyperparameters (rl-baselines3-zoo format, keyed by env id; `default` is the fallback).
default: &td3_default
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  n_envs: 1
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  train_freq: 8
  gradient_steps: 8
  noise_type: 'normal'
  noise_std: 0.2
  policy_kwargs: "dict(net_arch=[64, 64])"

# 3D ids (start on their unstable toe gait, relative action, deviation observation): the
# observation is not normalised, as for PPO (ppo.yml): it is already scaled, and the falling
# step's deviation (hundreds) would dominate VecNormalize's running variance and squash the
# small deviations the policy must see. (TD3's policy is deterministic: no log_std_init; its
# exploration is noise_std.)
ToeWalker-v1:
  <<: *td3_default
  normalize: false

ToeWalkerToeOnly-v1: &td3_toe_only
  <<: *td3_default
  normalize: false

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *td3_toe_only

ToeWalkerPlanar-v1: &td3_planar
  <<: *td3_default

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *td3_planar

TreadmillWalker-v1:
  <<: *td3_default
