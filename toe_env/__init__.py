"""toe_env: passive dynamic walkers stabilised by unactuated toes and lateral arches.

Importing the package registers its Gymnasium environments (string entry points, so
nothing heavy is imported until ``gym.make``). ``gym.make("toe_env:ToeWalker-v0")``
works without importing ``toe_env`` first.

Layout (each layer knows nothing of the one above it):

- :mod:`toe_env.analytic` -- the 3D point-mass walker with toe and lateral arch
  (``docs/model.md``): parameters, symbolic derivation, generated equations,
  compiled hybrid simulator, scipy reference path, periodic-gait search. No Gymnasium.
- :mod:`toe_env.bullet` -- the kneed treadmill walker in PyBullet: URDF generation,
  a simulator layer that owns its client. No Gymnasium.
- :mod:`toe_env.envs` -- thin Gymnasium envs over those two.
- :mod:`agents` (a separate top-level package) -- training, hand-tuned baselines,
  evaluation and the comparison.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

# One place for every id: (id, entry point, max_episode_steps, kwargs).
_ANALYTIC = "toe_env.envs.toe_walker:ToeWalkerEnv"
_BULLET = "toe_env.envs.treadmill_walker:TreadmillWalkerEnv"

#: The 3D ids' task (docs/env.md, "The 3D task"): episodes start 1e-3 (rad, rad/s) off the
#: 3D toe gait of the drawn slope (a precomputed gait family: no search at reset), with
#: rare small pushes; the action is a correction around the gait's heights (0 = the
#: paper's toe, +-1 = +-7.5 mm) and the observation the scaled deviation from the gait.
#: The paper's walker (k = 0.5 m) is kept: its gait's unstable multiplier (about 2.1) makes
#: fixed heights fall within about 10 steps while the heights control it (an LQR walks on).
#: ``initial_state="paper"``, ``action_mode="absolute"``, ``observation="absolute"`` give
#: the paper's Fig. 8-9 start and the absolute forms.
_TASK_3D = {"model": "3d", "initial_state": "gait", "init_noise": 0.001, "push_prob": 0.05,
            "push_std": 0.002, "action_mode": "relative", "observation": "deviation"}

_SPECS: tuple[tuple[str, str, int, dict], ...] = (
    # 3D walker, toe and lateral arch both set by the action (the project's extension).
    ("ToeWalker-v0", _ANALYTIC, 1000, {**_TASK_3D, "use_arch": True}),
    # The paper's own configuration: toe only, arch retracted.
    ("ToeWalkerToeOnly-v0", _ANALYTIC, 1000, {**_TASK_3D, "use_arch": False}),
    # Sagittal (planar) limit: k = 0, no roll, toe only. 1,000 steps (was 100, where the
    # best fixed heights walked about 50 of it), so twice them can be measured.
    ("ToeWalkerPlanar-v0", _ANALYTIC, 1000, {"model": "planar", "use_arch": False}),
    # The kneed treadmill walker in PyBullet (section V of the paper). 300 steps: the
    # paper's walker "continues for many steps"; the tuned pins walk most noisy launches
    # that far (docs/bullet.md), so a limit of 50 let every policy reach it.
    ("TreadmillWalker-v0", _BULLET, 300, {}),
)

ENV_IDS: list[str] = [spec[0] for spec in _SPECS]
"""Every registered id; the tests run over this list."""

ANALYTIC_ENV_IDS: list[str] = [s[0] for s in _SPECS if s[1] == _ANALYTIC]
BULLET_ENV_IDS: list[str] = [s[0] for s in _SPECS if s[1] == _BULLET]

for _id, _entry, _steps, _kwargs in _SPECS:
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=_steps, kwargs=_kwargs)

__all__ = ["ANALYTIC_ENV_IDS", "BULLET_ENV_IDS", "ENV_IDS", "__version__"]
