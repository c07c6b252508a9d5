# ARS hyperparameters (sb3-contrib's Augmented Random Search; rl-baselines3-zoo format,
# keyed by env id; `default` is the fallback). One env step = one walking step.
# A linear policy on the normalised observation (VecNormalize: the running mean of the
# observation is about the gait), action = W (obs - mean) / std + b, clipped to [-1, 1]:
# the form of the step-to-step LQR, u = u* + K (x - x*), so ARS can represent it
# exactly (docs/agents.md). Each update evaluates 2 n_delta perturbed policies for one
# episode each (up to the id's step limit), keeps the best n_top directions.
# Used by `toe-walker train --algo ars` and by
#   python -m rl_zoo3.train --algo ars --env ToeWalkerPlanar-v1 --gym-packages toe_env \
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
# The ids decide at mid-stance (their own decision point, toe_env/tasks.py; under -v0 this
# entry set decision: mid_stance), where the LQR walks much further on the held-out
# episodes than the one deciding at the heel strike (docs/env.md, "The 3D task"; the
# "LQR mid-stance" and "LQR step-to-step" rows of the -v0 reports
# docs/compare/ToeWalker-v0-quick and docs/compare/ToeWalkerToeOnly-v0-quick): a linear
# policy at the strike can at best represent the strike LQR, one at mid-stance the
# mid-stance LQR. Deciding at mid-stance helped ARS on both -v0 ids at the quick budget,
# and under the long budget some ToeWalker-v0 seeds came near the mid-stance LQR while
# others stayed short: the held-out steps per seed, the IQMs with their CIs and the
# commands are in docs/journal/2026-12-16-3d-agents.md (strike against mid-stance), and in
# docs/compare/ToeWalker-v0-quick, docs/compare/ToeWalkerToeOnly-v0-quick and
# docs/compare/ToeWalker-v0-long.
ToeWalker-v1:
  <<: *ars_default
  normalize: false

ToeWalkerToeOnly-v1: &ars_toe_only
  <<: *ars_default
  normalize: false

# The robustness task (toe only, sensed and delayed observations): ToeWalkerToeOnly-v1's
# entry, not tuned for it.
ToeWalkerRobust-v1: *ars_toe_only

# Planar walker: the toe heights that help form a narrow band
# (docs/journal/2026-12-16-planar-reports.md), so the perturbations are small.
ToeWalkerPlanar-v1: &ars_planar
  <<: *ars_default
  delta_std: 0.02

# The slope course of the planar walker: the planar entry.
ToeWalkerPlanarCourse-v1: *ars_planar

TreadmillWalker-v1:
  <<: *ars_default
