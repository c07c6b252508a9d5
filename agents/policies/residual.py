"""Residual policy learning, the policy side: the correction rule and a trained residual
agent as a policy.

An agent learns a correction on top of a base policy: its action ``a`` in [-1, 1] is added
to the base's, ``applied = clip(base_action + scale * a, -1, 1)`` (:func:`corrected`), so
``a = 0`` acts exactly as the base does. :class:`ResidualPolicy` is the trained result for
the evaluator (``load_policy`` builds it for a run dir trained with ``--residual``); the
training env that applies the same rule is :class:`agents.residual.ResidualEnv`, where the
method is described.
"""

from __future__ import annotations

import numpy as np

from .base import Policy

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


def check_scale(scale) -> float:
    if not (isinstance(scale, (int, float)) and 0.0 < float(scale) <= 2.0):
        raise ValueError(f"residual scale must be a number in (0, 2] action units, "
                         f"got {scale!r}")
    return float(scale)


class ResidualPolicy:
    """A residual agent as a policy (:class:`agents.policies.base.Policy`): the base
    policy's action corrected by the agent's, as :class:`agents.residual.ResidualEnv`
    applied them in training.

    Args:
        agent: the trained policy (an :class:`agents.policies.sb3.SB3Policy`), whose action
            is the correction in [-1, 1].
        base: the base policy (a :class:`~agents.policies.base.Policy`; from a name or a
            heights file: :func:`agents.policies.registry.make_base`).
        scale: the run's correction bound in action units.
    """

    def __init__(self, agent, base: Policy, scale: float):
        self.agent = agent
        self.base = base
        self.scale = check_scale(scale)
        self.name = f"{agent.name} on {self.base.name}"

    def reset(self, env) -> None:
        """Both reset on ``env``: each raises its :class:`~agents.policies.base.PolicyError`
        if the env cannot serve it (e.g. a base that decides elsewhere)."""
        self.base.reset(env)
        self.agent.reset(env)

    def act(self, obs, info) -> np.ndarray:
        return corrected(self.base.act(obs, info), self.agent.act(obs, info), self.scale)

    def as_dict(self) -> dict:
        return {"kind": "residual", "name": self.name, "scale": self.scale,
                "base": self.base.as_dict(), "agent": self.agent.as_dict()}
