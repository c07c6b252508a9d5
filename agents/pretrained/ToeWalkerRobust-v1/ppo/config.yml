algo: ppo
env_id: ToeWalkerRobust-v1
seed: 2
n_timesteps: 150000
n_envs: 4
normalize: false
vec_env: dummy
checkpoint_freq: null
residual: null
curriculum: null
conf_file: agents/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 4
  normalize: false
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)
