"""toe_env: passive dynamic walkers stabilised by unactuated toes and lateral arches.

Importing the package registers its Gymnasium environments (string entry points, so
nothing heavy is imported until ``gym.make``). ``gym.make("toe_env:ToeWalker-v0")``
works without importing ``toe_env`` first. The ids and what each one means are
:mod:`toe_env.tasks`.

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

from .tasks import ANALYTIC_ENTRY, BULLET_ENTRY, TASKS  # noqa: E402  (no heavy imports)

ENV_IDS: list[str] = [t.id for t in TASKS]
"""Every registered id (the tasks of :mod:`toe_env.tasks`); the tests run over this list."""

ANALYTIC_ENV_IDS: list[str] = [t.id for t in TASKS if t.entry_point == ANALYTIC_ENTRY]
BULLET_ENV_IDS: list[str] = [t.id for t in TASKS if t.entry_point == BULLET_ENTRY]

for _task in TASKS:
    if _task.id not in registry:
        register(id=_task.id, entry_point=_task.entry_point,
                 max_episode_steps=_task.max_episode_steps, kwargs=_task.kwargs)

# Transition while agents/, the YAMLs and the tests move to the -v1 ids: the -v0 ids as
# they were registered (removed once nothing uses them).
_TASK_3D_V0 = {"model": "3d", "initial_state": "gait", "init_noise": 0.001, "push_prob": 0.05,
               "push_std": 0.002, "action_mode": "relative", "observation": "deviation"}
for _id, _entry, _steps, _kwargs in (
        ("ToeWalker-v0", ANALYTIC_ENTRY, 1000, {**_TASK_3D_V0, "use_arch": True}),
        ("ToeWalkerToeOnly-v0", ANALYTIC_ENTRY, 1000, {**_TASK_3D_V0, "use_arch": False}),
        ("ToeWalkerPlanar-v0", ANALYTIC_ENTRY, 1000, {"model": "planar", "use_arch": False}),
        ("TreadmillWalker-v0", BULLET_ENTRY, 300, {})):
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=_steps, kwargs=_kwargs)

__all__ = ["ANALYTIC_ENV_IDS", "BULLET_ENV_IDS", "ENV_IDS", "__version__"]
