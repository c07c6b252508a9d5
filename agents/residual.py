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

The base is any named policy of :data:`agents.policies.NAMED_POLICIES` (``lqr``,
``hand-tuned``, ...) or the heights of a tune-heights file (``FILE.json[:per-slope]``:
``toe-walker compare`` trains its residual rung on the heights its tuning stage wrote;
``train`` keeps a copy in the run dir, :data:`BASE_FILE`), reset with the env after every
``env.reset`` as the evaluator does.
The observation is the env's own. ``info`` gains ``base_action`` and ``applied_action``.

Used by ``toe-walker train --residual lqr`` (agents/train.py builds every training env
with this wrapper) and by rl-zoo3 through the hyperparameter
``env_wrapper: [{agents.residual.ResidualEnv: {base: lqr}}]``.

A base acts where it was made to decide: the wrapper refuses an env whose ``decision``
differs from the base's (``lqr`` at the heel strike, ``lqr-mid-stance`` at mid-stance),
except for fixed heights (``hand-tuned``, ``hand-tuned-per-slope``, ...), whose action
does not depend on the state and so fits either decision point.

:class:`ResidualPolicy` is the trained result as a policy for the evaluator: the base
policy's action plus the agent's correction, by the same :func:`corrected` as in training
(``load_policy`` builds it for a run dir trained with ``--residual``).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

#: Default bound of the correction, in action units (a tenth of each height range per side).
DEFAULT_SCALE = 0.2


def corrected(base_action: np.ndarray, correction, scale: float) -> np.ndarray:
    """``clip(base_action + scale * clip(correction, -1, 1), -1, 1)`` (float32); a
    correction of 0 returns ``base_action`` unchanged. A non-finite correction is a
    ValueError."""
    a = np.asarray(correction, dtype=np.float32).reshape(np.shape(base_action))
    if not np.all(np.isfinite(a)):
        raise ValueError(f"residual action must be finite, got {correction!r}")
    base = np.asarray(base_action, dtype=np.float32)
    return np.clip(base + np.float32(scale) * np.clip(a, -1.0, 1.0), -1.0, 1.0)


#: Where a run dir keeps a residual base given as a heights file (``train`` copies it
#: there, so the run reloads with the heights it was trained on).
BASE_FILE = "residual_base.json"


def heights_file_spec(base: str) -> tuple[str, bool] | None:
    """``(file, per_slope)`` when ``base`` names a tune-heights JSON file (``FILE.json`` or
    ``FILE.json:per-slope``), else None."""
    per_slope = base.endswith(":per-slope")
    file = base[: -len(":per-slope")] if per_slope else base
    return (file, per_slope) if file.endswith(".json") else None


def make_base(base, env_id: str | None, runs_root: str | Path = "runs"):
    """The base policy: ``base`` itself, the named policy of
    :data:`agents.policies.NAMED_POLICIES`, or the heights of a tune-heights JSON file
    (``FILE.json``, ``FILE.json:per-slope`` for its per-slope schedule; a relative FILE is
    read from ``runs_root``). Anything else is a ValueError naming the known bases."""
    from .policies import NAMED_POLICIES, load_heights_json

    if not isinstance(base, str):
        return base
    spec = heights_file_spec(base)
    if spec is not None:
        return load_heights_json(Path(runs_root) / spec[0], per_slope=spec[1])
    if base not in NAMED_POLICIES:
        raise ValueError(f"unknown residual base {base!r}; known: {', '.join(NAMED_POLICIES)}, "
                         "or a tune-heights file FILE.json[:per-slope]")
    if env_id is None:
        raise ValueError(f"residual base {base!r} needs the env id (this env has no spec)")
    return NAMED_POLICIES[base].make(env_id, Path(runs_root))


def check_scale(scale) -> float:
    if not (isinstance(scale, (int, float)) and 0.0 < float(scale) <= 2.0):
        raise ValueError(f"residual scale must be a number in (0, 2] action units, "
                         f"got {scale!r}")
    return float(scale)


def check_decision(base, env: gym.Env, env_id: str | None) -> None:
    """A ValueError unless ``base`` can act where ``env`` decides: fixed heights (one
    height per slope whatever the state) act anywhere; any other base acts where its own
    ``env_kwargs`` put the decision (the heel strike by default)."""
    from .policies import FixedHeights, SlopeScheduledHeights

    decision = getattr(env.unwrapped, "decision", "strike")
    if isinstance(base, (FixedHeights, SlopeScheduledHeights)):
        return
    wanted = base.env_kwargs(env_id or "").get("decision", "strike")
    if decision != wanted:
        raise ValueError(f"a residual agent corrects its base policy where the base acts; "
                         f"{getattr(base, 'name', base)!r} decides at decision={wanted!r}, "
                         f"the env's decision is {decision!r} (use decision={wanted})")


class ResidualEnv(gym.Wrapper):
    """The env with actions that correct a base policy's action (module docstring).

    Args:
        env: a toe_env env (``gym.make(id)``), Box [-1, 1] actions.
        base: a name of :data:`agents.policies.NAMED_POLICIES` (default ``"lqr"``) or a
            policy object (:class:`agents.policies.Policy`).
        scale: largest correction, in action units (> 0, at most 2).
        runs_root: where named policies find their files (hand-tuned heights).
    """

    def __init__(self, env: gym.Env, base="lqr", scale: float = DEFAULT_SCALE,
                 runs_root: str | Path = "runs"):
        super().__init__(env)
        self.scale = check_scale(scale)
        env_id = env.spec.id if env.spec is not None else None
        base = make_base(base, env_id, runs_root)
        check_decision(base, env, env_id)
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


class ResidualPolicy:
    """A residual agent as a policy (:class:`agents.policies.Policy`): the base policy's
    action corrected by the agent's, as :class:`ResidualEnv` applied them in training.

    Args:
        agent: the trained policy (an :class:`agents.policies.SB3Policy`), whose action
            is the correction in [-1, 1].
        base: the base policy (object or name), e.g. ``"lqr"``.
        scale: the run's correction bound in action units.
        env_id: for a named base.
    """

    def __init__(self, agent, base, scale: float, env_id: str | None = None,
                 runs_root: str | Path = "runs"):
        self.agent = agent
        self.base = make_base(base, env_id, runs_root)
        self.scale = check_scale(scale)
        self.name = f"{agent.name} on {self.base.name}"

    def reset(self, env) -> None:
        self.base.reset(env)
        self.agent.reset(env)

    def act(self, obs, info) -> np.ndarray:
        return corrected(self.base.act(obs, info), self.agent.act(obs, info), self.scale)

    def env_kwargs(self, env_id: str) -> dict:
        return {**self.base.env_kwargs(env_id), **self.agent.env_kwargs(env_id)}

    def as_dict(self) -> dict:
        return {"kind": "residual", "name": self.name, "scale": self.scale,
                "base": self.base.as_dict(), "agent": self.agent.as_dict()}
