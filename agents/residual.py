"""Residual policy learning: an agent learns a correction on top of a base controller.

:class:`ResidualEnv` wraps a toe_env env. At each decision point the base policy (by
default the step-to-step LQR, :class:`agents.policies.lqr.LQRPolicy`) computes its action from the
observation; the agent's action ``a`` in [-1, 1] is a correction added to it::

    applied = clip(base_action + scale * a, -1, 1)

so ``a = 0`` walks exactly as the base policy does, and training starts from the LQR's
basin instead of from scratch (Silver et al. 2018, "Residual Policy Learning"; Johannink
et al. 2019). Actions are in the env's action units (docs/env.md: -1 and +1 are the ends
of each pin's height range); ``scale`` bounds the correction, e.g. ``scale = 0.2`` moves a
toe at most 10 % of its height range from the LQR's choice.

The base is any named policy of :data:`agents.policies.registry.NAMED_POLICIES` (``lqr``,
``hand-tuned``, ...) or the heights of a tune-heights file (``FILE.json[:per-slope]``:
``toe-walker compare`` trains its residual rung on the heights its tuning stage wrote;
``train`` keeps a copy in the run dir, :data:`agents.rundir.BASE_FILE`), reset with the env after every
``env.reset`` as the evaluator does.
The observation is the env's own. ``info`` gains ``base_action`` and ``applied_action``.

Used by ``toe-walker train --residual lqr`` (agents/train.py builds every training env
with this wrapper) and by rl-zoo3 through the hyperparameter
``env_wrapper: [{agents.residual.ResidualEnv: {base: lqr}}]``.

A base acts at the env's decision point (the plant's ``decision``): ``lqr`` builds its
controller for either, fixed heights (``hand-tuned``, ``hand-tuned-per-slope``, ...) do
not depend on the state and fit either, and a base that acts at one only (``mpc`` at the
heel strike, ``rollout`` at mid-stance) refuses any other at the first ``reset`` with a
:class:`~agents.policies.base.PolicyError` naming it.

:class:`agents.policies.residual.ResidualPolicy` is the trained result as a policy for
the evaluator: the base policy's action plus the agent's correction, by the same
:func:`~agents.policies.residual.corrected` as in training (``load_policy`` builds it for
a run dir trained with ``--residual``).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from .policies.registry import make_base
from .policies.residual import DEFAULT_SCALE, check_scale, corrected


class ResidualEnv(gym.Wrapper):
    """The env with actions that correct a base policy's action (module docstring).

    Args:
        env: a toe_env env (``gym.make(id)``), Box [-1, 1] actions.
        base: a name of :data:`agents.policies.registry.NAMED_POLICIES` (default
            ``"lqr"``), a tune-heights file ``FILE.json[:per-slope]`` or a policy object
            (:class:`agents.policies.base.Policy`).
        scale: largest correction, in action units (> 0, at most 2).
        runs_root: where named policies find their files (hand-tuned heights).
    """

    def __init__(self, env: gym.Env, base="lqr", scale: float = DEFAULT_SCALE,
                 runs_root: str | Path = "runs"):
        super().__init__(env)
        self.scale = check_scale(scale)
        env_id = env.spec.id if env.spec is not None else None
        base = make_base(base, env_id, runs_root)
        box = env.action_space
        if not (isinstance(box, gym.spaces.Box) and np.all(box.low == -1.0)
                and np.all(box.high == 1.0)):
            raise ValueError(f"a residual env needs Box [-1, 1] actions, got {box}")
        self.base = base
        self._obs: np.ndarray | None = None
        self._info: dict = {}

    def base_action(self) -> np.ndarray:
        """The base policy's action for the current observation (float32, in [-1, 1])."""
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        return np.asarray(self.base.act(self._obs, self._info), dtype=np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.base.reset(self.env)
        self._obs, self._info = obs, info
        return obs, info

    def step(self, action):
        base = self.base_action()
        applied = corrected(base, action, self.scale)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        info = {**info, "base_action": base, "applied_action": applied}
        self._obs, self._info = obs, info
        return obs, reward, terminated, truncated, info
