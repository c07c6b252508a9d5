"""The base layer of the policies: the interface every policy follows, its error, and the
env's height <-> action mapping that the height policies share.

A policy is anything that follows :class:`Policy`: ``name``, ``reset(env)``,
``act(obs, info) -> action``, ``env_kwargs(env_id)`` and ``as_dict()``. ``reset`` is called
after every ``env.reset`` with the (wrapped) env, so a policy can read what a person tuning
pins would know (the slope) or the env's height <-> action mapping; ``act`` returns an
action in the env's Box [-1, 1].

Heights are physical, in metres; ``None`` means retracted (never touches).

This module imports nothing else of :mod:`agents`: every implementation builds on it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


class PolicyError(ValueError):
    """A policy spec or file that cannot be used; the message names the problem."""


@runtime_checkable
class Policy(Protocol):
    """Every hook the evaluator and the comparison call on a policy."""

    name: str

    def reset(self, env) -> None:
        """Called after each ``env.reset`` with the (wrapped) env."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """Action in [-1, 1] for this heel strike."""

    def env_kwargs(self, env_id: str) -> dict:
        """Env constructor arguments this policy needs on ``env_id`` ({} for none)."""

    def as_dict(self) -> dict:
        """JSON-ready description: ``kind``, ``name`` and the policy's settings."""


# --------------------------------------------------------------------------------------
# Height <-> action mapping of the env.

def height_ranges(env) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """(toe range, arch range or None) [m] of the env's action mapping."""
    return env.unwrapped.height_ranges()


def heights_to_action(env, toe: float | None, arch: float | None) -> np.ndarray:
    """The action that sets (toe, arch) [m] on the next landing foot.

    The envs' documented linear map (-1 -> low end of the range, +1 -> high end), or the
    env's own inverse where it has one (``ToeWalkerEnv.action_for_heights``: its
    ``action_mode="relative"`` is a correction around the gait's heights).
    """
    toe_r, arch_r = height_ranges(env)
    toe, arch = physical_heights(env, toe, arch)
    inverse = getattr(env.unwrapped, "action_for_heights", None)
    if inverse is not None:
        return inverse(toe, arch)

    def lin(h, r):
        return 2.0 * (h - r[0]) / (r[1] - r[0]) - 1.0

    vals = [lin(toe, toe_r)] + ([lin(arch, arch_r)] if arch_r is not None else [])
    return np.clip(np.asarray(vals, dtype=np.float32), -1.0, 1.0)


def physical_heights(env, toe: float | None, arch: float | None) -> tuple[float, float | None]:
    """Heights the action can set: ``None`` (retracted) becomes the top of the range.

    No action value retracts a pin; for the analytic envs the evaluator retracts it in the
    env instead (:meth:`FixedHeights.env_kwargs`), and the action is then ignored for that
    pin. The PyBullet env's "retracted" is the top of the pin's travel (flush with the
    sole). Heights above the range are refused.
    """
    toe_r, arch_r = height_ranges(env)
    t = toe_r[1] if toe is None else float(toe)
    if not toe_r[0] <= t <= toe_r[1]:
        raise PolicyError(f"toe height {format_height(t)} is outside the env's range "
                          f"{format_height(toe_r[0])} to {format_height(toe_r[1])}")
    if arch_r is None:
        return t, None
    a = arch_r[1] if arch is None else float(arch)
    if not arch_r[0] <= a <= arch_r[1]:
        raise PolicyError(f"arch height {format_height(a)} is outside the env's range "
                          f"{format_height(arch_r[0])} to {format_height(arch_r[1])}")
    return t, a


def format_height(h: float | None) -> str:
    """A height [m] as people read it: millimetres to 0.01 mm, or "retracted" for None."""
    return "retracted" if h is None else f"{h * 1000:.2f} mm"
