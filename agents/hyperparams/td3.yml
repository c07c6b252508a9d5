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
ToeWalker-v0:
  <<: *td3_default
  normalize: false
  env_kwargs: {init_noise: 0.001, push_prob: 0.05, push_std: 0.002}

ToeWalkerToeOnly-v0:
  <<: *td3_default
  normalize: false
  env_kwargs: {init_noise: 0.001, push_prob: 0.05, push_std: 0.002}

ToeWalkerPlanar-v0:
  <<: *td3_default
  env_kwargs: {init_noise: 0.005, push_prob: 0.1, push_std: 0.02}

TreadmillWalker-v0:
  <<: *td3_default
  env_kwargs: {launch_noise: 0.05}
