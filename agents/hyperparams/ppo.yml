# PPO hyperparameters for the toe_env walkers, in rl-baselines3-zoo's format
# (keyed by env id; `default` is the fallback). One env step = one walking step.
# Used by `toe-walker train --algo ppo` and by
#   python -m rl_zoo3.train --algo ppo --env ToeWalker-v1 --gym-packages toe_env \
#       --conf-file agents/hyperparams/ppo.yml
# No env_kwargs: every entry trains on gym.make(ID), the id's own task (its disturbances
# and decision point: toe_env/tasks.py), the one the held-out set scores.
# Training speed: 16 envs x 128 steps per rollout (one policy forward pass per 16 env
# steps) and minibatches of 128 (10 epochs: 0.08 gradient steps per env step, half of the
# 4 x 256 / 64 used before) train faster on one core and learned as well on
# ToeWalkerPlanar-v1. On ToeWalker-v1 they learned worse, so the 3D ids keep the settings
# of before (their entries below). The throughputs (quiet and loaded machine) and the
# held-out steps of both settings per seed: docs/journal/2026-12-16-training-speed.md.
default: &ppo_default
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_envs: 16
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 128
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-0.5)"

# 3D ids (start on their unstable toe gait, relative action, deviation observation):
# exploration is narrow here too (log_std_init = -2.0), and the observation is not
# normalised: it is already scaled, and the falling step's deviation (hundreds) would
# dominate VecNormalize's running variance and squash the small deviations the policy
# must see (with norm_obs PPO's training episodes did not lengthen in 150k steps, without
# it they did: docs/env.md, "The 3D task", has the episode lengths).
# Rollouts of 4 envs x 256 steps and minibatches of 64, not the faster default's: with
# those PPO learned worse here (docs/journal/2026-12-16-training-speed.md).
ToeWalker-v1:
  <<: *ppo_default
  n_envs: 4
  n_steps: 256
  batch_size: 64
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"

ToeWalkerToeOnly-v1: &ppo_toe_only
  <<: *ppo_default
  n_envs: 4
  n_steps: 256
  batch_size: 64
  normalize: false
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *ppo_toe_only

# Planar walker: the toe heights that help form a narrow band (a lower toe makes the
# walker fall within a few steps, a higher one never touches), so exploration must be
# narrow: with log_std_init = -0.5 PPO settles on a toe out of reach ("no toe"); with -2.0
# it finds the band (docs/journal/2026-12-16-planar-reports.md has the band's heights).
# The id decides at mid-stance (ToeWalkerPlanar-v1's own decision point, half a step less
# delay; under -v0 this entry set decision: mid_stance): at the quick budget PPO walked
# further there than deciding at the heel strike, CIs apart
# (docs/journal/2026-12-16-planar-headroom.md has the IQMs).
# Kept after a search at mid-stance (study ppo_ToeWalkerPlanar-v0_mid_stance, run on the
# -v0 id with the disturbances and decision point ToeWalkerPlanar-v1 now has;
# agents/hyperparams/search/README.md): its two best trials, checked over 3 seeds, did not
# walk as far as this entry; a longer discount (gamma 0.995, 0.998) and a fall penalty
# (fall_penalty 100) did worse too (docs/journal/2026-12-16-planar-algorithms-and-search.md).
ToeWalkerPlanar-v1: &ppo_planar
  <<: *ppo_default
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *ppo_planar

# Treadmill walker: the id's action is relative to the tuned pins over the whole travel
# (0.02 m per unit), where the heights that walk lie within a few mm of the tuned pins
# (docs/bullet.md, "Headroom"), so exploration is narrow as on the analytic ids
# (log_std_init -2.0: a spread of about 2.7 mm around the tuned pins at the start).
TreadmillWalker-v1:
  <<: *ppo_default
  n_envs: 2
  n_steps: 128
  batch_size: 64
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"
