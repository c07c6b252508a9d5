# ARS hyperparameters (sb3-contrib's Augmented Random Search; rl-baselines3-zoo format,
# keyed by env id; `default` is the fallback). One env step = one walking step.
# A linear policy on the normalised observation (VecNormalize: the running mean of the
# observation is about the gait), action = W (obs - mean) / std + b, clipped to [-1, 1]:
# the form of the step-to-step LQR, u = u* + K (x - x*), so ARS can represent it
# exactly (docs/agents.md). Each update evaluates 2 n_delta perturbed policies for one
# episode each (up to 100 walking steps), keeps the best n_top directions.
# Used by `toe-walker train --algo ars` and by
#   python -m rl_zoo3.train --algo ars --env ToeWalkerPlanar-v0 --gym-packages toe_env \
#       --conf-file agents/hyperparams/ars.yml
default: &ars_default
  n_timesteps: !!float 2e5
  policy: 'LinearPolicy'
  n_envs: 1
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_delta: 8
  n_top: 4
  learning_rate: 0.02
  delta_std: 0.05
  zero_policy: true

# 3D ids (start on their unstable toe gait, relative action, deviation observation): the
# observation is not normalised, as for PPO (ppo.yml): it is already scaled, and the falling
# step's deviation (hundreds) would dominate VecNormalize's running variance and squash the
# small deviations the policy must see. The linear policy on the scaled deviation is
# still the LQR's form, u = u* + K (x - x*).
# They decide at mid-stance (decision: mid_stance), where the LQR walks 909.3 held-out
# steps against 144.3 at the heel strike (docs/env.md): a linear policy at the strike can
# at best represent the strike LQR, one at mid-stance the mid-stance LQR. At the quick
# budget (150k steps, seeds 0-2; `toe-walker train --algo ars --env ID --seed S
# --n-timesteps 150000 --env-kwargs decision=strike` for the entry this replaces (on
# ToeWalker-v0 without the override, on that entry itself), then
# `toe-walker evaluate --env ID --policy RUN --n-per-bin 20`, 100 held-out episodes; at
# mid-stance the runs of docs/compare/ID-quick), held-out mean steps per seed, and the
# IQM over seeds x slope bins [95 % stratified-bootstrap CI]:
#   ToeWalker-v0         strike 8.6, 8.8, 10.0: 9.1 [8.7, 9.6]; mid-stance 18.7, 13.7,
#                        15.2: 15.7 [14.3, 17.3]
#   ToeWalkerToeOnly-v0  strike 8.8, 11.5, 9.7: 9.9 [9.2, 10.7]; mid-stance 463.7, 94.0,
#                        161.6: 199.3 [121.3, 330.9]
# Under the long budget (600k steps, seeds 0-4, docs/compare/ToeWalker-v0-long) the
# ToeWalker-v0 entry walks 125.0, 31.8, 816.0, 747.1, 809.1: IQM 533.7 [282.6, 753.2],
# three seeds near the mid-stance LQR (docs/agents.md, "ARS on the 3D gait").
ToeWalker-v0:
  <<: *ars_default
  normalize: false
  env_kwargs: {init_noise: 0.001, push_prob: 0.05, push_std: 0.002, decision: mid_stance}

ToeWalkerToeOnly-v0:
  <<: *ars_default
  normalize: false
  env_kwargs: {init_noise: 0.001, push_prob: 0.05, push_std: 0.002, decision: mid_stance}

# Planar walker: the toe heights that help form a narrow band (docs/agents.md), so the
# perturbations are small.
ToeWalkerPlanar-v0:
  <<: *ars_default
  delta_std: 0.02
  env_kwargs: {init_noise: 0.005, push_prob: 0.1, push_std: 0.02}

TreadmillWalker-v0:
  <<: *ars_default
  env_kwargs: {launch_noise: 0.05}
