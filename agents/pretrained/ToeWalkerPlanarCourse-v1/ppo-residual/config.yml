algo: ppo
env_id: ToeWalkerPlanar-v1
seed: 0
n_timesteps: 150000
n_envs: 16
normalize: dict(norm_obs=True, norm_reward=False)
vec_env: dummy
checkpoint_freq: null
residual:
  base: residual_base.json:per-slope
  scale: 0.2
  runs_root: agents/pretrained/ToeWalkerPlanarCourse-v1/ppo-residual
curriculum: null
conf_file: agents/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 16
  normalize: dict(norm_obs=True, norm_reward=False)
  n_steps: 128
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)
